"""A run started from a coarser rung's solution reaches the k of a run from rest.

The steady state of the scheme does not depend on the initial populations (the iteration is a
contraction towards a unique fixed point once the density level is fixed), so the started run's
k must equal the plain run's within the stopping tolerance; and, started close, it must need
fewer steps.  Independent check: both runs' k are compared with each other, not with a stored
number.
"""

import numpy as np
import pytest
from beds import random_spheres

from sedflow.grains import void_indicator, wall_distances
from sedflow.lbm import permeability
from sedflow.lbm.initial import equilibrium_populations, node_velocity
from sedflow.pipeline.ladder import resample_velocity


def _grains(seed=4, n=12):
    return random_spheres(seed, n, 0.14, 0.2)


def _rung(g, per_unit):
    img = void_indicator(g, voxel_size=1 / per_unit, region=((0, 0, 0.1), (1, 1, 0.85)))
    return img, wall_distances(g, img)


@pytest.mark.parametrize("mirror", ["half", "doubled"])
def test_start_from_coarse_rung_gives_the_same_k(mirror):
    g = _grains()
    tol = 1e-6
    run = dict(tau=0.6, tol=tol, window=20, progress=False, mirror=mirror)
    coarse, wc = _rung(g, 12)
    rc = permeability(coarse.alpha, coarse.voxel_size, "z", walls=wc, boundary=wc.boundary,
                      return_velocity=True, **run)
    fine, wf = _rung(g, 20)
    rest = permeability(fine.alpha, fine.voxel_size, "z", walls=wf, boundary=wf.boundary, **run)
    u0 = resample_velocity(rc.velocity, fine.shape, fine.periodic)
    assert u0.shape == (3, *fine.shape)
    started = permeability(fine.alpha, fine.voxel_size, "z", walls=wf, boundary=wf.boundary,
                           initial_velocity=u0, initial_k=rc.k_m2, **run)
    assert rest.converged and started.converged
    # both are within ~tol of the same steady state
    assert started.k_m2 == pytest.approx(rest.k_m2, rel=4 * tol)
    assert started.steps[0] < rest.steps[0]


def test_equilibrium_start_reads_back_through_walls_and_planes():
    # the populations built from u, encoded for interpolated walls and sign-reversing planes,
    # give back exactly u when the kernels read their moments (natural layout)
    from sedflow.lbm import _field_kernels as F
    from sedflow.lbm import sparse
    from sedflow.lbm.links import domain_walls

    g = _grains(5)
    img, w = _rung(g, 10)
    sym = (False, False, True)
    dom, _ = sparse.prepare_domain(img.alpha, w.boundary, "half")
    nodes = sparse.pore_nodes(dom)
    aa = sparse.aa_addresses(dom, nodes, sym)
    planes = sparse.plane_links(dom, nodes, sym)
    dw = domain_walls(w, img.shape, w.boundary, dom.shape, nodes, aa, "float64", planes,
                      gap_scheme="parabolic")
    assert dw.n_interpolated > 0 and dw.reverses_sign(2)
    # implicit and explicit gap links both present
    g = dw.gaps
    assert (g.glmid > g.glptr[:-1]).any() and (g.glmid < g.glptr[1:]).any()
    u = np.random.default_rng(0).normal(size=(3, len(nodes)))
    ff = equilibrium_populations(u, dw, 2, "float64")
    out = np.zeros((3, dom.size), np.float32)
    F.velocity_field(ff, len(nodes), 0.0, 0.0, 0.0, nodes, out, dw.kernel_tuple(2))
    np.testing.assert_allclose(out[:, nodes], u, rtol=1e-6, atol=1e-6)


def test_node_velocity_mirrors_the_doubled_copy():
    field = np.arange(3 * 2 * 1 * 2, dtype=float).reshape(3, 2, 1, 2) + 1
    shape = (2, 1, 4)  # z doubled
    nodes = np.arange(8)
    u = node_velocity(field, nodes, shape, (2, 1, 2), ("periodic", "periodic", "mirror"), 2)
    # node (0, 0, 3) is the mirror of (0, 0, 0): u_z kept, u_x, u_y reversed (force along z)
    assert u[2, 3] == field[2, 0, 0, 0] and u[0, 3] == -field[0, 0, 0, 0]
    u = node_velocity(field, nodes, shape, (2, 1, 2), ("periodic", "periodic", "mirror"), 0)
    assert u[2, 3] == -field[2, 0, 0, 0] and u[0, 3] == field[0, 0, 0, 0]


def test_equilibrium_populations_moments_without_links():
    from types import SimpleNamespace

    from sedflow.lbm.gaps import GapLinks
    from sedflow.lbm.gradient import GradLinks
    from sedflow.lbm.lattice import C

    n = 5
    u = np.random.default_rng(1).normal(size=(3, n))
    arrays = (np.zeros(2, np.int64), np.zeros(0), np.zeros(0), np.zeros(0),
              np.zeros(2, np.int64), np.zeros(0), np.zeros(2, np.int64), np.zeros(0),
              *GapLinks.empty(1, "float64").kernel_arrays(),
              *GradLinks.empty(1, "float64").kernel_arrays())
    empty = SimpleNamespace(store_size=0, gaps=None, grad=None, kernel_tuple=lambda ax: arrays)
    ff = equilibrium_populations(u, empty, 2, "float64").reshape(19, n)
    np.testing.assert_allclose(ff.sum(axis=0), 0, atol=1e-15)
    np.testing.assert_allclose(C.T @ ff, u, rtol=1e-13)
