"""A mirrored axis solved on the image alone (symmetry planes) against the doubled domain.

The doubled, periodic domain is the reference: it is what "mirror" means and it needs nothing
beyond periodic streaming.  With the linear (Stokes) equilibrium the LBM is linear and the
lattice is symmetric under the reflection, so the doubled domain's evolution from rest keeps the
symmetry exactly and the half-domain run must reproduce it to round-off: k, steps and the
velocity on the sample, for a force along the mirrored axis (sign-reversing pressure planes) and
across it (free-slip planes), with halfway and interpolated walls, and with two mirrored axes.
"""

import numpy as np
import pytest
from beds import random_spheres

from sedflow.grains import void_indicator, wall_distances
from sedflow.lbm import permeability

RUN = dict(tau=0.8, dtype="float64", tol=1e-8, progress=False, return_velocity=True)


def _bed(seed=1, n=14):
    return random_spheres(seed, n, 0.12, 0.2)


def _same(rh, rd):
    """Half vs doubled: equal k (1e-12), steps, and velocity (1e-10 of its largest value)."""
    assert rh.converged and rd.converged
    assert rh.steps == rd.steps
    assert rh.k_lu == pytest.approx(rd.k_lu, rel=1e-12)
    assert rh.velocity.shape == rd.velocity.shape
    scale = np.abs(rd.velocity).max()
    assert np.abs(rh.velocity - rd.velocity).max() < 1e-10 * scale


@pytest.mark.parametrize("direction", ["z", "x"])
def test_halfway_walls(direction):
    g = _bed()
    img = void_indicator(g, voxel_size=1 / 16, region=((0, 0, 0.1), (1, 1, 0.85)))
    a = img.alpha
    assert 0.3 < a.mean() < 0.8
    rh = permeability(a, 1.0, direction, mirror="half", **RUN)
    rd = permeability(a, 1.0, direction, mirror="doubled", **RUN)
    assert rh.n_pore * 2 == rd.n_pore
    _same(rh, rd)


@pytest.mark.parametrize("direction", ["z", "x"])
def test_interpolated_walls(direction):
    g = _bed(2)
    img = void_indicator(g, voxel_size=1 / 16, region=((0, 0, 0.1), (1, 1, 0.85)))
    w = wall_distances(g, img)
    assert w.boundary == ("periodic", "periodic", "mirror")
    rh = permeability(img.alpha, 1.0, direction, walls=w, boundary=w.boundary, mirror="half",
                      **RUN)
    rd = permeability(img.alpha, 1.0, direction, walls=w, boundary=w.boundary,
                      mirror="doubled", **RUN)
    _same(rh, rd)
    # the doubled domain holds every link twice; the planes lose no interpolated link
    for key in ("n_boundary_links", "n_interpolated_links", "n_fallback_links"):
        assert 2 * rh.links[key] == rd.links[key], key


def test_two_mirrored_axes_and_tensor():
    g = _bed(3)
    img = void_indicator(g, voxel_size=1 / 14, region=((0.05, 0, 0.1), (0.9, 1, 0.9)))
    bnd = ("mirror", "periodic", "mirror")
    w = wall_distances(g, img, boundary=bnd)
    run = dict(RUN, return_velocity=False)
    rh = permeability(img.alpha, 1.0, "xyz", walls=w, boundary=bnd, mirror="half", **run)
    rd = permeability(img.alpha, 1.0, "xyz", walls=w, boundary=bnd, mirror="doubled", **run)
    assert rh.n_pore * 4 == rd.n_pore
    np.testing.assert_allclose(np.diag(rh.tensor_lu), np.diag(rd.tensor_lu), rtol=1e-12)
    assert rh.steps == rd.steps
