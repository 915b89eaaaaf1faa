"""Local thickness against shapes whose inscribed balls are known."""

import numpy as np
import pytest

from sedflow.grains.pore_size import local_thickness, pore_size_distribution
from sedflow.grains.voxelize import VoxelImage


def test_slit_has_its_width_everywhere_also_across_a_periodic_face():
    a = np.zeros((16, 16, 20), np.uint8)
    a[:, :, 5:15] = 1  # slit of 10 voxels between two grain layers, periodic in x, y
    lt = local_thickness(a, (True, True, False))
    assert np.all(lt[a == 1] == 10.0) and np.all(lt[a == 0] == 0)
    b = np.zeros((20, 16, 16), np.uint8)  # the same slit along x, split by the periodic face
    b[:5] = 1
    b[15:] = 1
    lt = local_thickness(b, (True, True, True))
    assert np.all(lt[b == 1] == 10.0)
    # without periodicity the split halves are two 5-voxel slits against a reflected face
    # (the mirror boundary doubles each): 10 as well
    assert np.all(local_thickness(b, (False, True, True))[b == 1] == 10.0)


@pytest.mark.parametrize("R", [5.0, 8.0])
def test_spherical_pore_is_its_diameter_within_the_voxel_centre_rule(R):
    """A ball-shaped pore of radius R: every voxel gets one diameter, the largest ball that the
    voxel-centre distances admit, 2R - 2 (the centres of the nearest grain voxels sit half a
    voxel to one voxel outside the pore's surface); the outer shell may get less."""
    n = 40
    i = np.indices((n, n, n)) + 0.5 - n / 2
    a = (np.sqrt((i**2).sum(0)) <= R).astype(np.uint8)
    v = local_thickness(a)[a == 1]
    assert np.median(v) == 2 * R - 2
    # measured: 74 % (R = 5) and 85 % (R = 8) of the pore volume at 2R - 2, none above
    assert v.max() == 2 * R - 2 and np.mean(v >= 2 * R - 2) > (0.7 if R < 6 else 0.8)


def test_distribution_is_pore_volume_weighted():
    a = np.zeros((32, 32, 24), np.uint8)
    a[:, :, 2:10] = 1  # 8-voxel slit
    a[:, :, 14:18] = 1  # 4-voxel slit: a third of the pore volume
    img = VoxelImage(alpha=a, voxel_size=1e-4, origin=(0, 0, 0), region="box",
                     periodic=(True, True, False))
    p = pore_size_distribution(img)
    assert p["d10_m"] == pytest.approx(4e-4) and p["d50_m"] == pytest.approx(8e-4)
    assert p["mean_diameter_m"] == pytest.approx((8 * 8e-4 + 4 * 4e-4) / 12)
    assert sum(p["volume_fraction"]) == pytest.approx(1.0)


def _sweep_reference(alpha, periodic, n_radii=24):
    """The plain algorithm: for every grid radius r, the voxels closer than r to a voxel with
    dt >= r get 2r (one distance transform per radius; the implementation before the
    maximal-ball painting)."""
    import math

    from scipy import ndimage

    from sedflow.grains.pore_size import _radii

    pore = alpha.astype(bool)
    r_bound = float(ndimage.distance_transform_edt(pore).max())
    w = int(min(math.ceil(r_bound) + 1, max(1, min(pore.shape) // 2)))
    padded = pore
    for ax in range(3):
        width = [(0, 0)] * 3
        width[ax] = (w, w)
        padded = np.pad(padded, width, mode="wrap" if periodic[ax] else "symmetric")
    dt = ndimage.distance_transform_edt(padded)
    out = np.where(padded, 1.0, 0.0).astype(np.float32)
    for r in _radii(float(dt.max()), n_radii):
        covered = ndimage.distance_transform_edt(~(dt >= r)) < r
        out[covered & padded] = 2.0 * r
    return out[tuple(slice(w, w + n) for n in pore.shape)]


@pytest.mark.parametrize("periodic, n_radii", [((True, True, False), 24), ((False,) * 3, 5)])
def test_maximal_balls_equal_the_radius_sweep(periodic, n_radii):
    """On a random bed of overlapping spheres the painted maximal balls give exactly the
    sweep's local thickness (every grid radius, and a coarse geometric grid)."""
    rng = np.random.default_rng(4)
    n = 40
    i = np.indices((n, n, 32)).astype(float)
    solid = np.zeros((n, n, 32), bool)
    for c, r in zip(rng.uniform(0, n, (30, 3)), rng.uniform(2, 7, 30), strict=True):
        solid |= ((i[0] - c[0]) ** 2 + (i[1] - c[1]) ** 2 + (i[2] - c[2] * 0.8) ** 2) < r * r
    a = (~solid).astype(np.uint8)
    assert 0.3 < a.mean() < 0.8
    ref = _sweep_reference(a, periodic, n_radii)
    got = local_thickness(a, periodic, n_radii)
    assert len(np.unique(ref)) > 4
    np.testing.assert_array_equal(got, ref)


def test_scipy_fallback_gives_the_same_thickness(monkeypatch):
    """Without the edt package the scipy distance transform is used; squared distances are
    integers in both, so the local thickness is identical."""
    import sys

    rng = np.random.default_rng(9)
    a = (rng.random((30, 26, 22)) < 0.7).astype(np.uint8)
    with_edt = local_thickness(a, (True, False, True))
    monkeypatch.setitem(sys.modules, "edt", None)  # import edt -> ImportError
    np.testing.assert_array_equal(local_thickness(a, (True, False, True)), with_edt)
