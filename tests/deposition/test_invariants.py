"""Geometric invariants of deposited packings and the bulk statistics of Pilotti (1998)."""

import numpy as np
import pytest
from naive import max_overlap, min_image, support_reactions

from sedflow import Box, Grading, deposit

OVERLAP_TOL = 1e-9  # relative; settling positions are closed-form roots (round-off ~1e-13)
GAP_TOL = 1e-9


def _check_invariants(p):
    assert max_overlap(p) < OVERLAP_TOL
    c, r, b = p.centres, p.radii, p.box
    assert np.all(c[:, 2] >= r * (1 - 1e-12))
    if b.periodic:
        assert np.all((c[:, 0] >= 0) & (c[:, 0] < b.lx) & (c[:, 1] >= 0) & (c[:, 1] < b.ly))
    else:
        assert np.all((c[:, 0] >= r - 1e-12) & (c[:, 0] <= b.lx - r + 1e-12))
        assert np.all((c[:, 1] >= r - 1e-12) & (c[:, 1] <= b.ly - r + 1e-12))
    for i in range(p.n_grains):
        s = p.supports[i]
        assert np.all((s < i) | (s == -100)), "supports are earlier grains, floor or walls"
        for j in s[s >= 0]:
            d = c[i] - c[j]
            if b.periodic:
                d = min_image(d, b.lx, b.ly)
            gap = np.linalg.norm(d) - r[i] - r[j]
            assert abs(gap) < GAP_TOL * (r[i] + r[j])
        if -1 in s:
            assert c[i, 2] == pytest.approx(r[i], rel=1e-12)
            continue
        lam, resid = support_reactions(p, i)
        # stable on its supports: the weight lies in the cone of the contact normals
        assert resid < 1e-8 and lam.min() > -1e-8, (i, lam, resid)


@pytest.mark.parametrize("boundary", ["periodic", "walls"])
def test_invariants_mixture_d(table1, boundary):
    g = Grading.tabulated(*table1["D"])
    p = deposit(g, Box(0.05, 0.04, boundary), n_grains=3000, seed=11)
    _check_invariants(p)
    assert p.stats["n_cycling_discarded"] == 0


def test_invariants_wide_fractal_ratio_100():
    g = Grading.fractal(1e-5, 1e-3, 1.6)
    p = deposit(g, Box(5e-3, 5e-3, "periodic"), n_grains=4000, seed=5)
    _check_invariants(p)
    assert p.radii.max() / p.radii.min() > 20


def test_same_seed_identical_other_seed_different():
    g = Grading.lognormal(1e-3, 0.25)
    a = deposit(g, Box(0.02, 0.02), n_grains=1500, seed=3)
    b = deposit(g, Box(0.02, 0.02), n_grains=1500, seed=3)
    c = deposit(g, Box(0.02, 0.02), n_grains=1500, seed=4)
    assert a.centres.tobytes() == b.centres.tobytes()
    assert a.supports.tobytes() == b.supports.tobytes()
    assert not np.array_equal(a.radii, c.radii)


def test_prefix_property_n_grains():
    # the drop sequence depends only on the seed: a shorter run is a prefix of a longer one
    g = Grading.monodisperse(1.0)
    a = deposit(g, Box(10.0, 10.0), n_grains=300, seed=9)
    b = deposit(g, Box(10.0, 10.0), n_grains=600, seed=9)
    assert np.array_equal(a.centres, b.centres[:300])


def test_fill_height_stops_at_the_first_grain_reaching_it():
    g = Grading.monodisperse(1.0)
    p = deposit(g, Box(10.0, 10.0), fill_height=15.0, seed=2)
    tops = p.centres[:, 2] + p.radii
    assert tops[-1] >= 15.0 and np.all(tops[:-1] < 15.0)


def _naive_pairs(p, gap_tol):
    """Every pair i < j with |c_i - c_j| <= (r_i + r_j)(1 + gap_tol), O(N^2), minimum image."""
    c, r, b = p.centres, p.radii, p.box
    pairs = set()
    for j in range(1, p.n_grains):
        d = c[:j] - c[j]
        if b.periodic:
            d = min_image(d, b.lx, b.ly)
        rs = r[:j] + r[j]
        pairs |= {(int(i), j) for i in np.flatnonzero(np.linalg.norm(d, axis=1) - rs
                                                       <= gap_tol * rs)}
    return pairs


def test_monodisperse_bulk_porosity_and_coordination():
    # Pilotti (1998) Table II: 0.418; Visscher & Bolsterli (1972) sequential deposition ~0.42.
    # Each grain adds three supports, so exact-contact coordination is 6 in the bulk: measured
    # 6.00024 on this packing; 1e-3 is 4 x that deviation.
    p = deposit(Grading.monodisperse(1.0), Box(16.0, 16.0), n_grains=9000, seed=1)
    s = p.summary()
    assert 0.41 <= s["porosity"] <= 0.43
    assert s["coordination_exact"] == pytest.approx(6.0, abs=1e-3)
    # The gap coordination (cKDTree search) against a naive O(N^2) count of the pairs within
    # gap_tol on the same packing: the same pair set (26951 pairs here) and the same mean over
    # the interior grains, exactly.
    gap = s["gap_tol"]
    naive = _naive_pairs(p, gap)
    assert set(map(tuple, p.contact_pairs(gap).tolist())) == naive
    count = np.bincount(np.array(sorted(naive)).ravel(), minlength=p.n_grains)
    inside = p._in_region(p.interior())
    assert s["coordination_gap"] == count[inside].mean()  # 6.0133
    assert s["max_contacts_gap"] == count[inside].max()
    # every exact contact (a recorded support) is a pair at zero gap: measured 2.5e-14 of
    # r_i + r_j (round-off of heights up to 250 R), so 1e-13
    exact = set(map(tuple, p.contact_pairs(0.0).tolist()))
    assert exact <= _naive_pairs(p, 1e-13)


def test_mixtures_match_pilotti_table2(table1, table2):
    # Table II porosities within 3 % (the tolerance; run-to-run spread at this size
    # is ~0.5 %), and porosity decreasing from A to F.
    phis = {}
    for name in "ABCDEF":
        g = Grading.tabulated(*table1[name])
        L = 16 * 2 * g.quantile(0.5)
        p = deposit(g, Box(L, L), n_grains=9000, seed=21)
        phis[name] = p.porosity()
        assert phis[name] == pytest.approx(table2[name]["porosity"], rel=0.03), name
    vals = [phis[k] for k in "BCDEF"]
    assert all(x > y for x, y in zip(vals, vals[1:], strict=False)), phis


def test_bad_arguments():
    g = Grading.monodisperse(1.0)
    with pytest.raises(ValueError, match="n_grains or fill_height"):
        deposit(g, Box(10.0, 10.0))
    with pytest.raises(ValueError, match="smaller than 4 x the largest radius"):
        deposit(g, Box(3.0, 10.0), n_grains=10)
    with pytest.raises(ValueError, match="'period' is not one of periodic, walls"):
        Box(10.0, 10.0, "period")


def test_morton_reordering_does_not_change_the_packing(monkeypatch):
    # The engine re-stores grains in Morton order (and rebuilds the octree) at every doubling
    # of the count; the packing, in deposition order, must be the same byte for byte.
    from sedflow.deposition import engine

    g = Grading.fractal(1e-4, 1e-3, 1.6)
    box = Box(6e-3, 6e-3, "periodic")
    monkeypatch.setattr(engine, "REORDER_FIRST", 1 << 40)
    plain = deposit(g, box, n_grains=5000, seed=6)
    monkeypatch.setattr(engine, "REORDER_FIRST", 300)
    sorted_ = deposit(g, box, n_grains=5000, seed=6)
    assert sorted_.centres.tobytes() == plain.centres.tobytes()
    assert np.array_equal(sorted_.supports, plain.supports)
    assert np.array_equal(sorted_.drop_index, plain.drop_index)
    _check_invariants(sorted_)
