"""Recorded settling paths of ``_settle.settle_grain`` checked geometrically (issue 12, sec. 5).

Hundreds of grains are dropped, one at a time and with their paths recorded, on a fixed small
polydisperse bed (the kernel does not insert the grain, so every drop sees the same bed). Every
recorded motion is identified as a vertical segment or as an arc of the circle fixed by the
contacts both of its ends touch (one sphere: a meridian; two spheres, or a sphere and a wall: the
circle of their intersection); points sampled along it must stay outside every settled grain.
The vertical segments end where a brute-force search over all grains says. Constructed cases: an
unstable three-contact position rolls on; a nest across the periodic boundary is found through
the images.
"""

import numpy as np
import pytest
from naive import landing_height, min_image, periodic_images

from sedflow import Box, Grading, deposit
from sedflow.deposition import _settle, settle_sequence
from sedflow.deposition.engine import _Depositor

GRADING = Grading.lognormal(1.0, 0.35, r_min=0.5, r_max=2.0)
L = 10.0
N_DROPS = 250
N_SAMPLES = 48  # points per recorded motion (spacing < 0.07 R50 on the longest arcs)

# Measured on these beds (seed 4, 250 drops each): largest penetration of a sampled point into a
# settled grain 4.6e-15 (periodic) and 8.9e-15 (walls) of R + r, i.e. 1-3 ulps of coordinates
# up to ~36 m over a contact distance ~2 m. The kernel's own touching tolerance is GAP_TOL =
# 1e-9 d; 5e-14 (about 5 x the measured value) is what the paths actually achieve.
PENETRATION_TOL = 5e-14
# Free-fall landing heights against the brute-force search: measured 6.1e-15 R (periodic) and
# 1.2e-14 R (walls); tolerance 4 x.
LANDING_TOL = 5e-14


def _depositor(bed):
    dep = _Depositor(bed.box, bed.n_grains + 16, 2.0 * float(bed.radii.max()),
                     2.0 * float(bed.radii.min()))
    dep.load(bed.centres, bed.radii, bed.supports, bed.drop_index)
    return dep


def _drop(dep, R, x, y, tie):
    """One drop from above the bed, as ``deposit_batch`` does it, with the path recorded.

    Returns (status, resting centre (unwrapped), support ids, path (K, 3), lengths (K,))."""
    b = dep.box
    path = np.zeros((_settle.MAX_EVENTS + 2, 3))
    seg = np.zeros(_settle.MAX_EVENTS + 2)
    while True:
        bufs = _settle.work_buffers()
        z0 = dep.state[1] + R * (1.0 + 1e-6)
        st, ncon, n = _settle.settle_grain(
            R, x, y, z0, tie, min(R, dep.eps_abs), dep.tree.s0, b.lx, b.ly, b.periodic,
            b.boundary == "walls", dep.state[2], dep.centres, dep.radii, dep.tree.child,
            dep.tree.head, dep.tree.nxt, dep.tree.layer_root, dep.tree.rmax, dep.stack_node,
            dep.stack_box, dep.cand_idx, dep.cand_sx, dep.cand_sy, dep.counters, *bufs, path, seg)
        if st != _settle.OVERFLOW:
            return st, bufs[0].copy(), bufs[1][:ncon].copy(), path[:n].copy(), seg[:n].copy()
        dep._cand(2 * dep.cand_idx.shape[0])


def _walls(box, R):
    """Wall planes (inward normal n, offset h: the centre satisfies p . n >= h)."""
    if box.periodic:
        return []
    return [(np.array(n, float), h) for n, h in
            (((1, 0, 0), R), ((-1, 0, 0), R - box.lx), ((0, 1, 0), R), ((0, -1, 0), R - box.ly))]


def _arc(q, p, length, R, C, r, walls, tol=1e-9):
    """The circle arc from q to p: (length error, centre, unit vectors u, v of its plane, angle,
    radius) with q = centre + rho u, the arc running towards v. The candidate circles are those
    of the contacts touched at both ends; a circle of two contacts is preferred to a meridian of
    one (on a short arc both fit the recorded length to round-off, but only the first keeps
    both contacts), then the one whose arc length best matches the recorded one."""
    d = R + r
    both = (np.abs(np.linalg.norm(q - C, axis=1) - d) < tol * d) & \
           (np.abs(np.linalg.norm(p - C, axis=1) - d) < tol * d)
    cons = [("sphere", C[i], d[i]) for i in np.flatnonzero(both)]
    cons += [("plane", n, h) for n, h in walls
             if abs(q @ n - h) < tol * R and abs(p @ n - h) < tol * R]
    circles = []
    for a, ka in enumerate(cons):
        if ka[0] == "sphere":  # rolling on one grain: the great circle through q and p
            nrm = np.cross(q - ka[1], p - ka[1])
            if np.linalg.norm(nrm) > 1e-12 * ka[2] ** 2:
                circles.append((ka[1], nrm / np.linalg.norm(nrm), 1))
        for kb in cons[a + 1:]:
            if ka[0] == kb[0] == "plane":
                continue
            if ka[0] == kb[0] == "sphere":
                o, ax = ka[1], kb[1] - ka[1]
            else:
                s, pl = (ka, kb) if ka[0] == "sphere" else (kb, ka)
                o, ax = s[1], pl[1]
            ax = ax / np.linalg.norm(ax)
            circles.append((o + ((q - o) @ ax) * ax, ax, 2))
    best = None
    for o, ax, n_con in circles:
        c = o + ((q - o) @ ax) * ax  # centre of the circle through q
        rho = np.linalg.norm(q - c)
        w = p - c
        if abs(w @ ax) > tol * rho or abs(np.linalg.norm(w) - rho) > tol * rho:
            continue  # p is not on this circle
        u, w = (q - c) / rho, w / np.linalg.norm(w)
        ang = np.arctan2(np.linalg.norm(np.cross(u, w)), u @ w)
        v = np.cross(ax, u)
        if np.cross(u, w) @ np.cross(u, v) < 0:
            v = -v
        err = abs(rho * ang - length)
        if err > 1e-9 * length + 1e-7 * rho:
            # the kernel records an arc's length with acos of the end points' cosine, which
            # loses half the digits near 0: zero-length arcs (immediate contacts) read up to
            # ~4e-8 rho (measured); longer arcs match to 8e-11 rho
            continue
        if best is None or (-n_con, err) < (-best[0], best[1]):
            best = (n_con, err, c, u, v, ang, rho)
    return None if best is None else best[1:]


def _sample(path, seg, R, C, r, walls):
    """Points along every recorded motion; also returns the vertical segments (start, end)."""
    pts, falls = [path[:1]], []
    s = np.linspace(0.0, 1.0, N_SAMPLES)[:, None]
    for k in range(1, len(path)):
        q, p, length = path[k - 1], path[k], seg[k]
        if (abs(q[0] - p[0]) <= 1e-12 * R and abs(q[1] - p[1]) <= 1e-12 * R
                and abs(q[2] - p[2] - length) <= 1e-12 * (R + length)):
            pts.append(q + s * (p - q))
            falls.append((q, p))
            continue
        arc = _arc(q, p, length, R, C, r, walls)
        assert arc is not None, ("no circle of the touched contacts fits", k, q, p, length)
        _, c, u, v, ang, rho = arc
        t = s * ang
        pts.append(c + rho * (np.cos(t) * u + np.sin(t) * v))
        assert np.linalg.norm(pts[-1][-1] - p) <= 1e-9 * R
    return np.concatenate(pts), falls


@pytest.fixture(scope="module", params=["periodic", "walls"])
def drops(request):
    box = Box(L, L, request.param)
    bed = deposit(GRADING, box, n_grains=250, seed=4)
    dep = _depositor(bed)
    rng = np.random.default_rng(1)
    out = []
    for _ in range(N_DROPS):
        R = float(GRADING.sample(1, rng)[0])
        x, y = rng.uniform(R, L - R, 2) if box.boundary == "walls" else rng.uniform(0, L, 2)
        tie = rng.random()
        st, p, sup, path, seg = _drop(dep, R, x, y, tie)
        out.append((R, x, y, tie, st, p, sup, path, seg))
    return bed, dep, out


def test_recorded_paths_never_pass_through_a_settled_grain(drops):
    bed, dep, out = drops
    C, r = periodic_images(bed.centres, bed.radii, L, L, bed.box.periodic)
    worst = 0.0
    beyond = 0.0  # largest excursion beyond a wall
    n_arcs = 0
    for R, x, y, _, st, p, _, path, seg in out:
        assert st == _settle.SETTLED
        assert np.array_equal(path[0], [x, y, dep.state[1] + R * (1.0 + 1e-6)])
        assert np.array_equal(path[-1], p)
        pts, falls = _sample(path, seg, R, C, r, _walls(bed.box, R))
        n_arcs += len(path) - 1 - len(falls)
        dist = np.linalg.norm(pts[:, None, :] - C[None], axis=2)
        worst = max(worst, float((((R + r)[None] - dist) / (R + r)[None]).max()))
        # quasi-static motion under gravity only goes down: measured rise 3.6e-15 (1 ulp)
        assert np.diff(pts[:, 2]).max() <= 4 * np.spacing(pts[:, 2].max())
        if not bed.box.periodic:
            beyond = max(beyond, R - pts[:, :2].min(), pts[:, :2].max() - (L - R))
    assert worst < PENETRATION_TOL, worst
    # on a wall the centre stays at R from it: measured 3.6e-15 beyond (2 ulps)
    assert beyond <= 1e-14, beyond
    assert n_arcs > 2 * len(out)  # rolling, not only falling, was exercised


def test_driver_matches_settle_sequence(drops):
    # the recording driver above is the production one: same resting places as settle_sequence
    bed, dep, out = drops
    for R, x, y, tie, _, p, sup, _, _ in out[:15]:
        got = settle_sequence([R], [x], [y], bed.box, tie=[tie], bed=bed,
                              search_step=dep.eps_abs)
        want = p.copy()
        if bed.box.periodic:
            want[:2] %= L
        assert np.array_equal(got.centres[-1], want)
        assert sorted(got.supports[-1][got.supports[-1] != -100]) == sorted(sup)


def test_free_fall_lands_where_brute_force_says(drops):
    bed, _, out = drops
    n = 0
    for R, *_, path, seg in out:
        C, r = bed.centres, bed.radii
        _, falls = _sample(path, seg, R, *periodic_images(C, r, L, L, bed.box.periodic),
                           _walls(bed.box, R))
        for q, p in falls:
            want = landing_height(C, r, q, R, L, L, bed.box.periodic)
            assert abs(p[2] - want) <= LANDING_TOL * R, (q, p, want)
            n += 1
    assert n >= len(out)


def _floor_triangle(apex_angle_deg):
    """Three floor grains (R = 1) A, B, C, |AB| = 3.6, isosceles with the given angle at C, and
    the circumcentre (x, y) of their centres: the one point 2 R from all three at one height."""
    half = np.deg2rad(apex_angle_deg / 2)
    yc = 1.8 / np.tan(half)
    xs, ys = [8.2, 11.8, 10.0], [10.0, 10.0, 10.0 + yc]
    k = (yc**2 - 1.8**2) / (2 * yc)
    return xs, ys, np.array([10.0, 10.0 + k])


def test_unstable_three_contact_position_rolls_on():
    # Obtuse triangle (100 deg at C): circumradius 1.83 < 2 R, so a grain dropped on the
    # circumcentre lands touching A, B and C at once; the circumcentre lies outside the
    # triangle (beyond AB), so the weight is not in the cone of the three normals and the grain
    # must roll on, down the groove of A and B (away from C) to the floor, where its centre is
    # on the axis height: (10, 10 - sqrt(4 - 1.8^2), 1).
    box = Box(20.0, 20.0, "walls")
    xs, ys, cc = _floor_triangle(100.0)
    bed = settle_sequence([1.0] * 3, xs, ys, box)
    c3 = bed.centres
    # independent: barycentric coordinates of the circumcentre in the triangle ABC
    T = np.column_stack([c3[0, :2] - c3[2, :2], c3[1, :2] - c3[2, :2]])
    lam = np.linalg.solve(T, cc - c3[2, :2])
    assert min(lam[0], lam[1], 1 - lam.sum()) < -0.1  # -0.21 for C
    st, p, sup, path, seg = _drop(_depositor(bed), 1.0, cc[0], cc[1], 0.3)
    assert st == _settle.SETTLED
    touching = [np.flatnonzero(np.abs(np.linalg.norm(c3 - q, axis=1) - 2.0) < 1e-9) for q in path]
    at_three = [k for k, t in enumerate(touching) if len(t) == 3]
    assert at_three, "the grain never touched the three grains at once"
    q3 = path[at_three[0]]
    assert q3[:2] == pytest.approx(cc, abs=1e-12)
    # unstable there: the reactions balancing the weight are not all >= 0 (-0.52 for C)
    n3 = (q3 - c3) / 2.0
    reactions = np.linalg.solve(n3.T, [0.0, 0.0, 1.0])
    assert reactions.min() < -0.1
    # ... and it did not stop there
    assert at_three[-1] < len(path) - 1
    assert p == pytest.approx([10.0, 10.0 - np.sqrt(4.0 - 1.8**2), 1.0], abs=1e-12)
    assert 2 not in sup and -1 in sup
    # contrast: the acute triangle (80 deg at C) holds the grain where it lands
    xs, ys, cc = _floor_triangle(80.0)
    bed = settle_sequence([1.0] * 3, xs, ys, box)
    st, p, sup, path, _ = _drop(_depositor(bed), 1.0, cc[0], cc[1], 0.3)
    assert p[:2] == pytest.approx(cc, abs=1e-12)
    assert p[2] == pytest.approx(1.0 + np.sqrt(4.0 - np.sum((cc - [8.2, 10.0]) ** 2)), abs=1e-12)
    assert sorted(sup) == [0, 1, 2]


@pytest.mark.parametrize("centre", [(0.3, 9.8), (9.9, 0.2)])
def test_nest_across_the_periodic_boundary(centre):
    # Three touching floor grains around a corner of the periodic box (each in another image
    # cell); a fourth nests on them at R + 2 R sqrt(2/3) above the triangle's centre. Measured:
    # position 7e-16, contact distances 4e-16 of 2 R off; tolerance 1e-14 (coordinates ~10:
    # an ulp is 1.8e-15).
    R = 1.0
    box = Box(L, L, "periodic")
    cx, cy = centre
    ang = np.deg2rad([90.0, 210.0, 330.0])
    rc = 2 * R / np.sqrt(3)
    xs = (cx + rc * np.cos(ang)) % L
    ys = (cy + rc * np.sin(ang)) % L
    p = settle_sequence([R] * 4, [*xs, cx + 0.05], [*ys, cy - 0.03], box)
    c = p.centres
    assert c[3] == pytest.approx([cx, cy, R + 2 * R * np.sqrt(2 / 3)], abs=1e-14)
    assert sorted(p.supports[3]) == [0, 1, 2]
    raw = np.linalg.norm(c[3] - c[:3], axis=1)
    img = np.linalg.norm(min_image(c[3] - c[:3], L, L), axis=1)
    np.testing.assert_allclose(img, 2 * R, rtol=0, atol=1e-14 * 2 * R)
    assert np.sum(raw > 4 * R) >= 2  # at least two supports are touched through an image
