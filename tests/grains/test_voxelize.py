"""Voxelisation against exact volumes, a brute-force reference, and periodic wrap-around."""

import math

import numpy as np
import pytest

from conftest import make_packing, sphere_array
from sedflow.grains import Inflate, Stretch, Trigonometric, map_grains, void_indicator


def _brute_alpha(grains, image):
    """Naive reference: test every voxel centre against every grain (small images only)."""
    xs = [image.coordinates(a) for a in range(3)]
    X, Y, Z = np.meshgrid(*xs, indexing="ij")
    pts = np.stack([X.ravel(), Y.ravel(), Z.ravel()], axis=1)
    solid = np.zeros(len(pts), bool)
    for i in range(grains.n_grains):
        solid |= grains.contains(pts, i)
    return np.where(solid, 0, 1).astype(np.uint8).reshape(image.shape)


@pytest.mark.parametrize("maps", [
    [],
    [Stretch(1.3, 1.3, 1.6)],
    [Trigonometric(c_range=(-0.2, 0.2), a=(0, 1, 2, 3)), Inflate(1.1)],
    [Stretch(1.0, 1.0, 1.5), Trigonometric(c_range=(-0.2, 0.2))],
    [Trigonometric(c_range=(-0.2, 0.2)), Stretch(1.2, 1.2, 0.8)],
])
def test_kernel_matches_brute_force(maps):
    rng = np.random.default_rng(4)
    n = 12
    c = rng.random((n, 3)) * [0.01, 0.01, 0.006] + [0, 0, 0.002]
    p = make_packing(c, rng.uniform(6e-4, 1.4e-3, n), 0.01, 0.01, "periodic")
    g = map_grains(p, maps, seed=1)
    im = void_indicator(g, voxel_size=g.lx / 40, region=((0, 0, 0), (g.lx, g.ly, g.top())))
    ref = _brute_alpha(g, im)
    assert im.periodic == (True, True, False)
    assert np.count_nonzero(im.alpha != ref) == 0


@pytest.mark.parametrize("s", [2, 4])
def test_supersampled_fraction_matches_brute_force(s):
    """Partial volume with s^3 sub-voxel centres: the solid fraction of every voxel is the
    brute-force fraction of its sub-centres inside a grain (exact counts), and alpha is the
    majority vote with the voxel centre breaking ties."""
    rng = np.random.default_rng(7)
    n = 10
    c = rng.random((n, 3)) * [0.01, 0.01, 0.005] + [0, 0, 0.002]
    p = make_packing(c, rng.uniform(6e-4, 1.4e-3, n), 0.01, 0.01, "periodic")
    g = map_grains(p, [Trigonometric(c_range=(-0.15, 0.15)), Inflate(1.05)], seed=2)
    im = void_indicator(g, voxel_size=g.lx / 20, region=((0, 0, 0), (g.lx, g.ly, g.top())),
                        supersample=s, return_solid_fraction=True)
    h = im.voxel_size
    sub = (np.arange(s) + 0.5) / s - 0.5  # sub-centre offsets in voxel units
    centres = [im.coordinates(a) for a in range(3)]
    X, Y, Z = np.meshgrid(*centres, indexing="ij")
    count = np.zeros(im.shape, np.int64)
    for ox in sub:
        for oy in sub:
            for oz in sub:
                pts = np.stack([(X + ox * h).ravel(), (Y + oy * h).ravel(),
                                (Z + oz * h).ravel()], axis=1)
                inside = np.zeros(len(pts), bool)
                for i in range(g.n_grains):
                    inside |= g.contains(pts, i)
                count += inside.reshape(im.shape)
    np.testing.assert_array_equal(im.solid_fraction, (count / s**3).astype(np.float32))
    centre_solid = _brute_alpha(g, im) == 0
    majority = np.where(2 * count == s**3, centre_solid, 2 * count > s**3)
    np.testing.assert_array_equal(im.alpha, np.where(majority, 0, 1))


def test_single_sphere_volume_converges():
    r = 1e-3
    p = make_packing([[5.0137e-3, 4.9822e-3, 5.0291e-3]], [r], 0.01, 0.01, "walls")
    g = map_grains(p)
    exact = 4.0 / 3.0 * math.pi * r**3
    errs = []
    for vpr in (4, 8, 16, 32):
        im = void_indicator(g, voxels_per_radius=vpr, region=((3.5e-3,) * 3, (6.5e-3,) * 3))
        errs.append(abs(np.count_nonzero(im.alpha == 0) * im.voxel_size**3 / exact - 1))
    assert errs[-1] < 2e-3
    assert errs[-1] < errs[0] and errs[2] < errs[0]
    # partial volume: the mean solid fraction converges much faster
    im = void_indicator(g, voxels_per_radius=8, region=((3.5e-3,) * 3, (6.5e-3,) * 3),
                        supersample=4, return_solid_fraction=True)
    vol = float(im.solid_fraction.sum(dtype=np.float64)) * im.voxel_size**3
    assert vol == pytest.approx(exact, rel=1.5e-3)


def test_periodic_sphere_array_porosity_converges():
    r, a = 1e-3, 2.5e-3
    p = sphere_array(3, r, a, offset=0.4e-3)  # spheres cross the x and y faces
    g = map_grains(p)
    side = 3 * a
    exact = 1.0 - 27 * 4.0 / 3.0 * math.pi * r**3 / side**3
    errs = []
    for n in (31, 62, 124, 248):  # not commensurate with the lattice: offsets average out
        im = void_indicator(g, voxel_size=side / n, region=((0, 0, 0), (side, side, side)))
        assert im.periodic == (True, True, False)
        errs.append(abs(im.porosity() - exact))
    assert errs[-1] < errs[1] < errs[0]
    assert errs[-1] < 1e-4


def test_periodic_wrap_puts_grain_on_both_sides():
    L, r, n = 0.01, 1e-3, 50
    h = L / n
    # centre 0.3 mm from the x = 0 face and exactly k voxels away from a reference centre
    c_ref = np.array([5e-3 + 0.31 * h, 5e-3 + 0.17 * h, 5e-3 + 0.23 * h])
    k = 23
    c = c_ref.copy()
    c[0] = (c_ref[0] + k * h) % L
    ref = void_indicator(map_grains(make_packing([c_ref], [r], L, L)), voxel_size=h,
                         region=((0, 0, 0), (L, L, L)))
    im = void_indicator(map_grains(make_packing([c], [r], L, L)), voxel_size=h,
                        region=((0, 0, 0), (L, L, L)))
    assert np.any(im.alpha[0] == 0) and np.any(im.alpha[-1] == 0)
    diff = np.count_nonzero(im.alpha != np.roll(ref.alpha, k, axis=0))
    assert diff <= 2  # identical up to round-off at exact boundary voxels


def test_plug_in_periodic_box_sees_images():
    L, r = 0.01, 1e-3
    p = make_packing([[0.2e-3, 5e-3, 5e-3]], [r], L, L)
    g = map_grains(p)
    # a plug hugging the x = L face: only the image shifted by +L... is at x = L + 0.2 mm
    im = void_indicator(g, voxel_size=5e-5, region=((8.5e-3, 3e-3, 3e-3), (L, 7e-3, 7e-3)))
    assert im.periodic == (False, False, False)
    assert np.count_nonzero(im.alpha == 0) > 0


def test_deposited_porosity_matches_exact(small_bed):
    reg = small_bed.interior(margin=4e-3)
    exact = small_bed.porosity(reg)
    im = void_indicator(map_grains(small_bed), voxels_per_radius=8, region=reg)
    # per-sphere relative volume error of the centre rule at 8 voxels/radius has std ~3e-3
    # (zero mean over grid offsets); over ~400 grains the porosity std is ~1e-4: 1e-3 is 10 sd
    assert im.porosity() == pytest.approx(exact, abs=1e-3)


def test_box_and_interior_regions(small_bed):
    g = map_grains(small_bed)
    box = void_indicator(g, voxels_per_radius=4, region="box")
    assert box.periodic == (True, True, False)
    assert box.bounds[1][2] >= g.top()
    inner = void_indicator(g, voxels_per_radius=4, region="interior")
    assert inner.region == "interior"
    assert np.all(inner.bounds[1] <= np.asarray(g.interior_hi) + 1e-12)


@pytest.mark.parametrize("kw, match", [
    ({"voxel_size": 1e-4, "voxels_per_radius": 4}, "exactly one"),
    ({}, "exactly one"),
    ({"voxel_size": 0.012 / 37.5}, "does not divide"),
    ({"voxels_per_radius": 4, "supersample": 3}, "supersample"),
    ({"voxels_per_radius": 4, "region": "plug"}, "region"),
    ({"voxels_per_radius": 4, "region": ((0, 0, 0), (1, 1, -1))}, "hi > lo"),
])
def test_invalid_arguments_raise(small_bed, kw, match):
    with pytest.raises(ValueError, match=match):
        void_indicator(map_grains(small_bed), **kw)


def test_periodic_box_with_unequal_sides_gets_a_voxel_size_dividing_both():
    """The voxel size of ``voxels_per_radius`` was snapped to lx only, so a periodic box with
    lx != ly was refused (ly / h not an integer); both sides are divided exactly now."""
    lx, ly, r = 0.01, 0.015, 1e-3
    g = map_grains(make_packing([[5e-3, 5e-3, 2e-3]], [r], lx, ly))
    im = void_indicator(g, voxels_per_radius=3.3, region=((0, 0, 0), (lx, ly, 4e-3)))
    nx, ny, _ = im.shape
    assert im.periodic == (True, True, False)
    assert nx * im.voxel_size == pytest.approx(lx, rel=1e-12)
    assert ny * im.voxel_size == pytest.approx(ly, rel=1e-12)
    assert 2 * ny == 3 * nx and abs(r / im.voxel_size - 3.3) < 0.2  # nearest even count: 32
    assert nx == 32
    # incommensurate sides (ratio sqrt 2): no cubic grid divides both; a clear refusal
    g2 = map_grains(make_packing([[5e-3, 5e-3, 2e-3]], [r], lx, lx * math.sqrt(2)))
    with pytest.raises(ValueError, match="no voxel size near .* divides both periodic box "
                                         "sides"):
        void_indicator(g2, voxels_per_radius=3.3, region=((0, 0, 0), (lx, lx * math.sqrt(2),
                                                                     4e-3)))
