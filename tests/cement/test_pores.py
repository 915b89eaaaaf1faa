"""Crystal growth in the pores of a deposited bed, against brute force and Monte Carlo.

Each test asserts something the kernels could get wrong: overlaps (a brute-force pair check over
every grain image), the cement volume against the porosity a Monte Carlo count gives, the
reproducibility of the walk under batching and interrupts, and what the sticking probability
and the nucleation sites do to where the crystals go."""

import math

import numpy as np
import pytest
from scipy.spatial import cKDTree

from sedflow import Box, Grading, Packing, deposit
from sedflow.cement import grow_cement
from sedflow.cement import pores as P
from sedflow.deposition.packing import Region


@pytest.fixture(scope="module")
def bed():
    """About 900 grains, radii 0.8-1.25 mm (uniform in r), periodic 10 mm box."""
    return deposit(Grading.uniform(0.8e-3, 1.25e-3), Box(0.010, 0.010, "periodic"),
                   n_grains=900, seed=5)


@pytest.fixture(scope="module")
def walled():
    return deposit(Grading.monodisperse(1e-3), Box(0.010, 0.010, "walls"), n_grains=700,
                   seed=2)


def _slab(packing, height=6e-3):
    z0 = 10 * float(np.median(packing.radii))  # the interior's margin from the floor
    return (z0, z0 + height)


def _images(packing):
    c, r = packing.centres, packing.radii
    if not packing.box.periodic:
        return c, r
    lx, ly = packing.box.lx, packing.box.ly
    shifts = np.array([[sx * lx, sy * ly, 0] for sx in (-1, 0, 1) for sy in (-1, 0, 1)])
    return (c[None] + shifts[:, None]).reshape(-1, 3), np.tile(r, 9)


def _gaps(packing, cem):
    """(gap to the nearest grain, gap to the nearest other crystal) per crystal [m], brute
    force over every grain image and crystal image."""
    gc, gr = _images(packing)
    x = cem.centres
    d_grain = np.min(np.linalg.norm(x[:, None, :] - gc[None, :, :], axis=2) - gr[None, :]
                     - cem.radius, axis=1)
    cc, _ = _images(Packing(x, np.full(len(x), cem.radius), np.zeros((len(x), 3), np.int32),
                            np.arange(len(x)), packing.box, {}, 0, {}, {}))
    tree = cKDTree(cc)
    dist, _ = tree.query(x, k=2)  # the first neighbour is the crystal itself
    return d_grain, dist[:, 1] - 2 * cem.radius


@pytest.mark.parametrize("p", [1.0, 0.05])
def test_crystals_touch_and_never_overlap(bed, p):
    cem = grow_cement(bed, 0.08, 0.2e-3, sticking_probability=p, slab=_slab(bed), seed=1,
                      progress=False)
    assert cem.n_crystals > 500
    dg, dc = _gaps(bed, cem)
    a = cem.radius
    # contact tolerance: the round-off of the contact point
    assert dg.min() > -1e-9 * a and dc.min() > -1e-9 * a
    # every crystal touches what it stuck to: a grain or an earlier (or later) crystal
    assert np.all(np.minimum(dg, dc) < 1e-9 * a)
    # inside the slab and the lateral period
    assert np.all((cem.centres[:, 2] >= cem.slab[0]) & (cem.centres[:, 2] <= cem.slab[1]))
    assert np.all((cem.centres[:, :2] >= 0) & (cem.centres[:, :2] < bed.box.lx))


def test_cement_volume_is_the_porosity_lost(bed):
    # the slab's porosity after cementation, exact (clipped spheres, no overlaps) and by a
    # Monte Carlo count (2e5 points, independent of every volume formula), against the
    # porosity before minus the crystals' clipped volume
    cem = grow_cement(bed, 0.12, 0.25e-3, slab=_slab(bed), seed=3, progress=False)
    z0, z1 = cem.slab
    reg = Region((0.0, 0.0, z0), (bed.box.lx, bed.box.ly, z1))
    before = bed.porosity(reg)
    assert cem.fraction == pytest.approx(0.12, abs=4.2 / cem.n_crystals)
    both = Packing(np.concatenate([bed.centres, cem.centres]),
                   np.concatenate([bed.radii, cem.radii]),
                   np.zeros((bed.n_grains + cem.n_crystals, 3), np.int32),
                   np.arange(bed.n_grains + cem.n_crystals), bed.box, {}, 0, {}, {})
    after = both.porosity(reg)
    # the crystal centres lie in the slab, their caps may cross its planes: the porosity lost is
    # the crystals' volume inside the slab, between N v (1 - share outside) and N v
    lost = (before - after) * reg.volume
    assert 0.97 * cem.volume < lost <= cem.volume * (1 + 1e-9)
    rng = np.random.default_rng(0)
    n = 200_000
    pts = rng.uniform([0, 0, z0], [bed.box.lx, bed.box.ly, z1], size=(n, 3))
    gc, gr = _images(both)
    solid = np.zeros(n, bool)
    for r in np.unique(gr):
        sel = gr == r
        sub = cKDTree(gc[sel])
        solid |= np.isfinite(sub.query(pts, distance_upper_bound=r)[0])
    mc = 1 - solid.mean()
    sigma = math.sqrt(after * (1 - after) / n)
    assert abs(mc - after) < 4 * sigma, (mc, after, sigma)
    # and the loss is resolved by the count: 12 % of the pore volume
    assert before - mc > 0.10 * before


def test_same_seed_same_crystals_however_batched_or_interrupted(bed, monkeypatch, tmp_path):
    kw = dict(slab=_slab(bed), seed=7, progress=False)
    ref = grow_cement(bed, 0.05, 0.2e-3, **kw)
    monkeypatch.setattr(P, "BATCH_MOVES", 500)
    small = grow_cement(bed, 0.05, 0.2e-3, **kw)
    assert np.array_equal(small.centres, ref.centres)
    # interrupted after the third batch, then resumed from the checkpoint
    calls = {"n": 0}
    real = P.K.grow_in_pores

    def interrupting(*args):
        calls["n"] += 1
        if calls["n"] == 4:
            raise KeyboardInterrupt
        return real(*args)

    ck = tmp_path / "cement.ck.h5"
    monkeypatch.setattr(P.K, "grow_in_pores", interrupting)
    with pytest.raises(KeyboardInterrupt):
        grow_cement(bed, 0.05, 0.2e-3, checkpoint=ck, **kw)
    assert ck.exists()
    monkeypatch.setattr(P.K, "grow_in_pores", real)
    resumed = grow_cement(bed, 0.05, 0.2e-3, checkpoint=ck, **kw)
    assert np.array_equal(resumed.centres, ref.centres) and not ck.exists()
    other = grow_cement(bed, 0.05, 0.2e-3, slab=_slab(bed), seed=8, progress=False)
    assert not np.array_equal(other.centres[:10], ref.centres[:10])


def _neck_share(p, seeds=6):
    """Two touching grains (R = 1 mm) in a periodic box; crystals of a = R / 10: the share of
    the crystals on the grains that sit in the neck zone (axial coordinate within w = 0.3 R of
    the contact plane), over ``seeds`` growths of 1.5 % of the pore volume (~300 crystals)."""
    R, a, w = 1e-3, 1e-4, 0.3e-3
    c = np.array([[1.5 * R, 2 * R, 2 * R], [3.5 * R, 2 * R, 2 * R]])
    pk = Packing(c, np.array([R, R]), np.full((2, 3), -100, np.int32), np.arange(2),
                 Box(6 * R, 4 * R, "periodic"), {}, 0, {}, {})
    zone = on = 0
    for seed in range(seeds):
        x = grow_cement(pk, 0.015, a, sticking_probability=p, slab=(a, 4 * R), seed=seed,
                        progress=False).centres
        for g, sign in ((0, 1.0), (1, -1.0)):
            touch = np.abs(np.linalg.norm(x - c[g], axis=1) - R - a) < 1e-9 * a
            on += touch.sum()
            zone += (touch & (sign * (x[:, 0] - c[g, 0]) > R - w)).sum()
    # reaction-limited limit: sticking sites uniform on the contact surface that the walkers
    # reach, the (R + a) spheres outside each other; by Archimedes' zone law its share is
    # w / (R + R + a)
    return zone / on, on, w / (2 * R + a)


def test_sticking_probability_moves_crystals_into_the_neck():
    # diffusion limited (p = 1): the neck between two grains is screened, fewer crystals there
    # than its share of the surface; reaction limited (p -> 0): a walker makes many contacts
    # before it sticks and the sites approach the surface measure, the neck's area share
    # (measured 0.080 and 0.139 against 0.143, about 530 and 750 crystals on the grains)
    share1, n1, uniform = _neck_share(1.0)
    share0, n0, _ = _neck_share(0.001)
    sigma = lambda n: math.sqrt(uniform * (1 - uniform) / n)  # noqa: E731
    assert share1 < uniform - 3 * sigma(n1), (share1, uniform)
    assert abs(share0 - uniform) < 3 * sigma(n0), (share0, uniform)


def test_nucleation_sites_seed_every_crystal(bed):
    # with sites, walkers stick on crystals only: every crystal after the sites touches a
    # crystal; the sites touch the grains; their number is Poisson in the site density
    a = 0.2e-3
    density = 5.0e4  # per m^2 of grain surface: ~0.15 sites per grain
    cem = grow_cement(bed, 0.10, a, nucleation_density=density, slab=_slab(bed), seed=4,
                      progress=False)
    assert 30 < cem.n_sites < cem.n_crystals / 2
    dg, dc = _gaps(bed, cem)
    sites = slice(0, cem.n_sites)
    assert np.all(np.abs(dg[sites]) < 1e-9 * a)
    assert np.all(dc[cem.n_sites:] < 1e-9 * a)
    assert cem.stats["crystal_contacts"] >= cem.n_crystals - cem.n_sites
    # expected sites: density x the area of the (R + a) spheres inside the slab
    z0, z1 = cem.slab
    gc, gr = _images(bed)
    zc, rr = gc[:, 2], gr + a
    zone = np.clip(z1, zc - rr, zc + rr) - np.clip(z0, zc - rr, zc + rr)
    inside = (gc[:, 0] >= 0) & (gc[:, 0] < bed.box.lx) & (gc[:, 1] >= 0) & (gc[:, 1] < bed.box.ly)
    expect = density * np.sum(2 * np.pi * rr[inside] * zone[inside])
    assert abs(cem.n_sites - expect) < 4 * math.sqrt(expect) + 0.05 * expect


def test_walls_keep_the_crystals_inside(walled):
    cem = grow_cement(walled, 0.05, 0.2e-3, slab=_slab(walled), seed=1, progress=False)
    a, c = cem.radius, cem.centres
    assert np.all((c[:, :2] >= a - 1e-12) & (c[:, :2] <= walled.box.lx - a + 1e-12))
    dg, dc = _gaps(walled, cem)
    assert dg.min() > -1e-9 * a and dc.min() > -1e-9 * a


@pytest.mark.parametrize("kw, match", [
    (dict(fraction=0.0), r"cement.fraction: 0.0 must be a fraction of the pore volume"),
    (dict(fraction=0.7), r"cement.fraction: 0.7"),
    (dict(radius=-1e-4), r"cement.radius: -0.0001 must be a crystal radius in \(0, R50"),
    (dict(radius=5e-3), r"cement.radius: 0.005"),
    (dict(sticking_probability=1.5), r"cement.sticking_probability: 1.5 must be a probability"),
    (dict(nucleation_density=-2.0), r"cement.nucleation_density: -2.0"),
    (dict(slab=(0.0, 0.001)), r"cement.slab: \(0.0, 0.001\) must be heights"),
])
def test_bad_input_names_the_key_and_the_value(bed, kw, match):
    args = dict(fraction=0.05, radius=0.2e-3)
    args.update(kw)
    with pytest.raises(ValueError, match=match):
        grow_cement(bed, progress=False, **args)
