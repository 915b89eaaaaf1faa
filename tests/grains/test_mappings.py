"""Mapping invariants: stretch tangency and porosity, trig identity and volume, inflation."""

import math

import numpy as np
import pytest

from conftest import make_packing
from sedflow.grains import Inflate, Stretch, Trigonometric, map_grains, void_indicator
from sedflow.grains.mappings import trig_volume_factor


def _contact_points(packing):
    """Contact points of the recorded grain-grain supports (unwrapped, periodic)."""
    s = packing.supports
    i = np.repeat(np.arange(packing.n_grains), 3)
    j = s.ravel()
    keep = j >= 0
    i, j = i[keep], j[keep]
    d = packing.centres[j] - packing.centres[i]
    d[:, 0] -= packing.box.lx * np.round(d[:, 0] / packing.box.lx)
    d[:, 1] -= packing.box.ly * np.round(d[:, 1] / packing.box.ly)
    dist = np.linalg.norm(d, axis=1)
    x = packing.centres[i] + d * (packing.radii[i] / dist)[:, None]
    return i, j, x, d


def test_stretch_preserves_tangency(small_bed):
    scale = np.array([1.0, 0.8, 1.6])
    g = map_grains(small_bed, [Stretch(*scale)])
    i, j, x, d = _contact_points(small_bed)
    assert len(i) > 1000
    X = x * scale  # the contact point, mapped
    ci = g.centres[i]
    cj = g.centres[i] + d * scale  # unwrapped image of j next to i
    Fi = np.linalg.norm((X - ci) / scale, axis=1) / g.radii[i]
    Fj = np.linalg.norm((X - cj) / scale, axis=1) / g.radii[j]
    np.testing.assert_allclose(Fi, 1.0, atol=1e-9)  # on both surfaces ...
    np.testing.assert_allclose(Fj, 1.0, atol=1e-6)  # (settling tolerance ~1e-9 d)
    ni = (X - ci) / scale**2
    nj = (X - cj) / scale**2
    ni /= np.linalg.norm(ni, axis=1)[:, None]
    nj /= np.linalg.norm(nj, axis=1)[:, None]
    np.testing.assert_allclose(np.sum(ni * nj, axis=1), -1.0, atol=1e-9)  # ... and tangent
    np.testing.assert_allclose(g.lx, small_bed.box.lx * scale[0])
    np.testing.assert_allclose(g.ly, small_bed.box.ly * scale[1])


def test_porosity_invariant_under_stretch(small_bed):
    reg = small_bed.interior(margin=4e-3)
    base = map_grains(small_bed)
    h = 1e-3 / 8
    im0 = void_indicator(base, voxel_size=h, region=reg)
    # uniform stretch: the same voxel classification at the stretched voxel size
    s = 1.7
    gu = map_grains(small_bed, [Stretch(s, s, s)])
    im1 = void_indicator(gu, voxel_size=h * s, region=(np.multiply(reg.lo, s),
                                                       np.multiply(reg.hi, s)))
    assert im1.shape == im0.shape
    assert np.count_nonzero(im1.alpha != im0.alpha) <= 1e-6 * im0.alpha.size
    # any stretch keeps the exact porosity of the mapped region
    scale = np.array([1.0, 1.0, 1.5])
    gs = map_grains(small_bed, [Stretch(*scale)])
    lo, hi = np.multiply(reg.lo, scale), np.multiply(reg.hi, scale)
    exact = small_bed.porosity(reg)
    assert gs.exact_porosity(lo, hi) == pytest.approx(exact, abs=1e-12)
    im2 = void_indicator(gs, voxel_size=h, region=(lo, hi))
    assert im2.porosity() == pytest.approx(exact, abs=2e-3)


def test_trig_with_zero_amplitude_is_identity(small_bed):
    reg = small_bed.interior(margin=4e-3)
    g0 = map_grains(small_bed)
    gt = map_grains(small_bed, [Trigonometric(c_range=(0.0, 0.0))], seed=5)
    assert gt.has_trig
    a0 = void_indicator(g0, voxels_per_radius=6, region=reg).alpha
    a1 = void_indicator(gt, voxels_per_radius=6, region=reg).alpha
    assert np.array_equal(a0, a1)
    np.testing.assert_allclose(gt.volumes(), g0.volumes(), rtol=1e-12)


def test_inflation_of_isolated_sphere_volume():
    r, f = 1e-3, 1.15
    # a generic position (a centre on a voxel corner is a worst case of the centre rule)
    p = make_packing([[5.0123e-3, 4.9871e-3, 5.0311e-3]], [r], 0.01, 0.01, "walls")
    g = map_grains(p, [Inflate(f)])
    exact = 4.0 / 3.0 * math.pi * (f * r) ** 3
    assert g.volumes()[0] == pytest.approx(exact, rel=1e-12)
    im = void_indicator(g, voxels_per_radius=20, region=((2e-3,) * 3, (8e-3,) * 3))
    vox = np.count_nonzero(im.alpha == 0) * im.voxel_size**3
    # centre rule at 23 voxels per radius: relative std ~1e-3 over random offsets
    assert vox == pytest.approx(exact, rel=3e-3)


def test_trig_volume_formula_against_quadrature_and_voxels():
    p = make_packing([[5e-3, 5e-3, 5e-3]], [1e-3], 0.01, 0.01, "walls")
    tr = Trigonometric(c_range=(-0.25, 0.25), omega=(2, 3, 5), a=(1, 2, 3), phase=(0.0, 0.0))
    g = map_grains(p, [tr], seed=11)
    vf = trig_volume_factor(g.trig_c, g.trig_omega, g.trig_a)[0]
    assert vf > 1.0
    # independent check: product quadrature of (r S)^3 / 3 over the sphere
    x, w = np.polynomial.legendre.leggauss(200)
    phi = np.concatenate([0.25 * np.pi * (x - 1), 0.25 * np.pi * (x + 1)])
    wphi = np.concatenate([w, w]) * 0.25 * np.pi
    th = np.linspace(0, 2 * np.pi, 720, endpoint=False)
    S = g.shape_function(0, phi[:, None], th[None, :])
    quad = np.sum(wphi[:, None] * np.cos(phi)[:, None] * S**3) * (2 * np.pi / 720) / 3
    assert vf == pytest.approx(quad / (4 * np.pi / 3), rel=1e-10)
    im = void_indicator(g, voxels_per_radius=40, region=((3e-3,) * 3, (7e-3,) * 3))
    vox = np.count_nonzero(im.alpha == 0) * im.voxel_size**3
    assert vox == pytest.approx(g.volumes()[0], rel=2e-3)


def test_trig_after_stretch_volume_quadrature():
    p = make_packing([[5e-3, 5e-3, 5e-3]], [1e-3], 0.01, 0.01, "walls")
    g = map_grains(p, [Stretch(1.0, 1.0, 1.5), Trigonometric(c_range=(-0.2, 0.2))], seed=2)
    assert g.trig_after_stretch
    im = void_indicator(g, voxels_per_radius=30, region=((2.5e-3, 2.5e-3, 5e-3),
                                                         (7.5e-3, 7.5e-3, 10e-3)))
    vox = np.count_nonzero(im.alpha == 0) * im.voxel_size**3
    assert vox == pytest.approx(g.volumes()[0], rel=2e-3)


def test_default_trig_keeps_mean_volume_within_one_percent(small_bed):
    g = map_grains(small_bed, [Trigonometric()], seed=1)
    vf = g.chain[0]["mean_volume_factor"]
    assert abs(vf - 1.0) < 0.01
    s_lo, _ = g.shape_bounds()
    assert s_lo.min() > 0.5
    # seeded: same seed, same grains
    g2 = map_grains(small_bed, [Trigonometric()], seed=1)
    assert np.array_equal(g.trig_c, g2.trig_c) and np.array_equal(g.trig_omega, g2.trig_omega)


def test_mapping_order_is_recorded(small_bed):
    a = map_grains(small_bed, [Trigonometric(), Stretch(1, 1, 2)], seed=0)
    b = map_grains(small_bed, [Stretch(1, 1, 2), Trigonometric()], seed=0)
    assert not a.trig_after_stretch and b.trig_after_stretch
    assert [m["kind"] for m in a.chain] == ["trigonometric", "stretch"]


@pytest.mark.parametrize("bad, match", [
    ({"kind": "trigonometric", "omega": [2.5]}, "omega"),
    ({"kind": "trigonometric", "a": [-1]}, "a"),
    ({"kind": "trigonometric", "c_range": [-0.5, 0.5]}, "c_range"),
    ({"kind": "stretch", "p": 0}, "stretch.p"),
    ({"kind": "inflate", "factor": -1.0}, "factor"),
    ({"kind": "twist"}, "kind"),
    ({"kind": "stretch", "q": 2}, "unknown parameter"),
])
def test_invalid_mappings_raise(small_bed, bad, match):
    with pytest.raises(ValueError, match=match):
        map_grains(small_bed, [bad])


def test_repeated_kind_raises(small_bed):
    with pytest.raises(ValueError, match="at most once"):
        map_grains(small_bed, [Inflate(1.1), Inflate(1.1)])
