"""Tortuosity by a test sphere (Pilotti 1998, section 3, Figure 9).

A tiny sphere falls under gravity through the pore space of a fixed packing, sliding and
rolling on the grains with the stage 1 physics, until it reaches the floor or comes to rest
(trapped). Tortuosity = straight (vertical) length / path length, over the spheres that reach
the floor (Pilotti reports 0.89 for one path in his uniform sample).

Reuse of the stage 1 kernels. ``settle_grain`` (``sedflow.deposition._settle``) returns only
the resting point, not the path. :func:`fall_with_path` is its state machine copied verbatim
(the motions ``free_fall``/``arc_motion`` and every contact helper are imported, not copied),
with a record of the centre and length of every motion added. ``tests/grains/
test_tortuosity.py`` checks that it ends exactly where ``settle_grain`` does for the same
drops, so a change of the stage 1 kernel that is not mirrored here fails loudly. The proper
fix is an optional path buffer in ``settle_grain`` (proposed in the stage report), after
which this copy goes.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
from numba import njit

from ..deposition._settle import (
    C_CYCLING,
    C_EVENTS,
    C_MARGINAL,
    C_TWO_REST,
    CYCLING,
    FLOOR,
    LAMBDA_TOL,
    MAX_EVENTS,
    N_COUNTERS,
    NO_CONTACT,
    OVERFLOW,
    SETTLED,
    _copy_contact,
    _exclude,
    _normal,
    _pair_frame,
    _pair_lambdas,
    _set_contact,
    _stable_three,
    arc_motion,
    free_fall,
)
from ..deposition.octree import MAX_DEPTH, LooseOctree


@njit(cache=True)
def _record(p, path, seg_len, n, rho, c):
    """Append ``p`` to the path; the motion from the last point was a vertical segment
    (``rho < 0``) or an arc of radius ``rho`` about ``c`` (at most half a turn)."""
    if n >= path.shape[0]:
        return n
    q = path[n - 1]
    if rho < 0.0:
        length = math.sqrt((p[0] - q[0]) ** 2 + (p[1] - q[1]) ** 2 + (p[2] - q[2]) ** 2)
    else:
        ax, ay, az = q[0] - c[0], q[1] - c[1], q[2] - c[2]
        bx, by, bz = p[0] - c[0], p[1] - c[1], p[2] - c[2]
        na = math.sqrt(ax * ax + ay * ay + az * az)
        nb = math.sqrt(bx * bx + by * by + bz * bz)
        cosu = (ax * bx + ay * by + az * bz) / max(na * nb, 1e-300)
        length = rho * math.acos(min(1.0, max(-1.0, cosu)))
    path[n, 0], path[n, 1], path[n, 2] = p[0], p[1], p[2]
    seg_len[n] = length
    return n + 1


@njit(cache=True)
def fall_with_path(R, x0, y0, z0, tie, eps, s0, lx, ly, periodic, walls, rmax_stored, centres,
                   radii, child, head, nxt, layer_root, rmax, stack_node, stack_box, cand_idx,
                   cand_sx, cand_sy, counters, p, con_id, con_c, con_d, frame, thr, excl_id,
                   excl_sx, excl_sy, hit, path, seg_len):
    """``settle_grain`` of :mod:`sedflow.deposition._settle`, recording the path.

    Same state machine and kernels (``free_fall``, ``arc_motion``, contact logic), verbatim,
    plus: ``path[k]`` is the centre after motion ``k`` (``path[0]`` the start) and
    ``seg_len[k]`` the length of motion ``k`` (vertical segment or circular arc).

    Returns
    -------
    (status, ncon, n_path)
    """
    p[0], p[1], p[2] = x0, y0, z0
    path[0, 0], path[0, 1], path[0, 2] = x0, y0, z0
    seg_len[0] = 0.0
    n_path = 1
    ncon = 0
    excl_n = 0
    for k in range(3):
        excl_id[k] = NO_CONTACT
    cc0 = np.zeros(3)
    for _ in range(MAX_EVENTS):
        counters[C_EVENTS] += 1
        # ------------------------------------------------------------ stopped?
        for k in range(ncon):
            if con_id[k] == FLOOR:
                return SETTLED, ncon, n_path
        if ncon == 3:
            l0, l1, l2, ok = _stable_three(p, con_id, con_c, con_d, lx, ly, R)
            if ok and l0 >= -LAMBDA_TOL and l1 >= -LAMBDA_TOL and l2 >= -LAMBDA_TOL:
                return SETTLED, 3, n_path
            # Unstable: follow the groove (pair) that maximises the work of the weight;
            # a pair qualifies when its reactions are >= 0 and it moves away from the third.
            best_rate = 1e-12
            drop = -1
            for i in range(3):
                ja = 1 if i == 0 else 0
                jb = 1 if i == 2 else 2
                if not _pair_frame(p, ja, jb, con_id, con_c, con_d, lx, ly, R, tie, frame):
                    continue
                la, lb, _ = _pair_lambdas(frame)
                if la < -LAMBDA_TOL or lb < -LAMBDA_TOL:
                    continue
                nx, ny, nz = _normal(i, p, con_id, con_c, con_d, lx, ly, R)
                if frame[9] * nx + frame[10] * ny + frame[11] * nz <= 1e-12:
                    continue
                if -frame[11] > best_rate:
                    best_rate = -frame[11]
                    drop = i
            if drop < 0:
                # no groove: roll on the single contact that carries the weight
                for i in range(3):
                    if con_id[i] < 0:
                        continue
                    nx, ny, nz = _normal(i, p, con_id, con_c, con_d, lx, ly, R)
                    if nz <= 1e-12:
                        continue
                    vx, vy, vz = nz * nx, nz * ny, nz * nz - 1.0
                    ok = True
                    for j in range(3):
                        if j != i:
                            mx, my, mz = _normal(j, p, con_id, con_c, con_d, lx, ly, R)
                            if vx * mx + vy * my + vz * mz <= 1e-12:
                                ok = False
                    vn = math.sqrt(vx * vx + vy * vy + vz * vz)
                    if ok and vn > 0 and -vz / vn > best_rate:
                        best_rate = -vz / vn
                        drop = 10 + i
            if drop < 0:
                counters[C_MARGINAL] += 1
                return SETTLED, 3, n_path
            if drop >= 10:
                keep = drop - 10
                for j in range(3):
                    if j != keep:
                        excl_n = _exclude(j, con_id, con_c, centres, excl_id, excl_sx, excl_sy,
                                          excl_n)
                _copy_contact(0, keep, con_id, con_c, con_d)
                ncon = 1
            else:
                excl_n = _exclude(drop, con_id, con_c, centres, excl_id, excl_sx, excl_sy,
                                  excl_n)
                if drop != 2:
                    _copy_contact(drop, 2, con_id, con_c, con_d)
                ncon = 2
            continue
        # ------------------------------------------------------------ motions
        if ncon == 0:
            ev = free_fall(p, R, eps, s0, lx, ly, periodic, rmax_stored, centres, radii, child,
                           head, nxt, layer_root, rmax, stack_node, stack_box, cand_idx, cand_sx,
                           cand_sy, counters, excl_id, excl_sx, excl_sy, hit)
            n_path = _record(p, path, seg_len, n_path, -1.0, cc0)
            if ev == -200:
                return OVERFLOW, 0, n_path
            for k in range(3):
                excl_id[k] = NO_CONTACT
            _set_contact(0, ev, hit[0], hit[1], con_id, con_c, con_d, centres, radii, R)
            ncon = 1
            continue
        if ncon == 1:
            if con_id[0] < 0:
                ncon = 0  # a vertical wall carries no weight: fall along it
                continue
            d = con_d[0]
            nx = (p[0] - con_c[0, 0]) / d
            ny = (p[1] - con_c[0, 1]) / d
            nz = (p[2] - con_c[0, 2]) / d
            if nz <= 1e-12:
                excl_n = _exclude(0, con_id, con_c, centres, excl_id, excl_sx, excl_sy, excl_n)
                ncon = 0  # at or below the equator: the constraint releases (lambda = 0)
                continue
            hh = math.sqrt(nx * nx + ny * ny)
            if hh > 1e-12:
                hx, hy = nx / hh, ny / hh
            else:  # dropped exactly on top: the tie-break picks the azimuth
                hx, hy = math.cos(2 * math.pi * tie), math.sin(2 * math.pi * tie)
            e1 = frame[0:3]
            e2 = frame[3:6]
            cc = frame[6:9]
            e1[0], e1[1], e1[2] = nx, ny, nz
            e2[0], e2[1], e2[2] = nz * hx, nz * hy, -hh
            cc[0], cc[1], cc[2] = con_c[0, 0], con_c[0, 1], con_c[0, 2]
            thr[0, 0], thr[0, 1], thr[0, 2] = 0.0, e1[2], e2[2]  # lambda = n . z
            ev = arc_motion(p, cc, d, e1, e2, R, eps, 1, thr, s0, lx, ly, periodic, walls,
                            rmax_stored, centres, radii, child, head, nxt, layer_root,
                            rmax, stack_node, stack_box, cand_idx, cand_sx, cand_sy,
                            counters, excl_id, excl_sx, excl_sy, hit)
            n_path = _record(p, path, seg_len, n_path, d, cc)
            for k in range(3):
                excl_id[k] = NO_CONTACT
            excl_n = 0
            if ev == -200:
                return OVERFLOW, 0, n_path
            if ev <= -10:  # equator (or lowest point): free fall resumes
                excl_n = _exclude(0, con_id, con_c, centres, excl_id, excl_sx, excl_sy, excl_n)
                ncon = 0
            else:
                _set_contact(1, ev, hit[0], hit[1], con_id, con_c, con_d, centres, radii, R)
                ncon = 2
            continue
        # ncon == 2
        if not _pair_frame(p, 0, 1, con_id, con_c, con_d, lx, ly, R, tie, frame):
            if con_id[0] < 0 and con_id[1] < 0:
                ncon = 0  # corner of two walls: fall along it
            else:  # degenerate circle: keep the contact that carries more weight
                nax, nay, naz = _normal(0, p, con_id, con_c, con_d, lx, ly, R)
                nbx, nby, nbz = _normal(1, p, con_id, con_c, con_d, lx, ly, R)
                rel = 1 if naz >= nbz else 0
                excl_n = _exclude(rel, con_id, con_c, centres, excl_id, excl_sx, excl_sy,
                                  excl_n)
                if rel == 0:
                    _copy_contact(0, 1, con_id, con_c, con_d)
                ncon = 1
            continue
        la, lb, det = _pair_lambdas(frame)
        if la < -LAMBDA_TOL or lb < -LAMBDA_TOL:
            rel = 0 if la < lb else 1
            excl_n = _exclude(rel, con_id, con_c, centres, excl_id, excl_sx, excl_sy, excl_n)
            if rel == 0:
                _copy_contact(0, 1, con_id, con_c, con_d)
            ncon = 1
            continue
        if frame[11] > -1e-13 and frame[8] <= 0.0:
            counters[C_TWO_REST] += 1  # bottom of the groove with both reactions >= 0
            return SETTLED, 2, n_path
        # lambda_a(u) = (kz b_b - a_b zr(u)) / det, lambda_b(u) = (a_a zr(u) - b_a kz) / det,
        # zr(u) = z1 cos u + z2 sin u
        kz = frame[5]
        z1 = frame[8]
        z2 = frame[11]
        aa, ba, ab, bb = frame[13], frame[14], frame[15], frame[16]
        thr[0, 0], thr[0, 1], thr[0, 2] = kz * bb / det, -ab * z1 / det, -ab * z2 / det
        thr[1, 0], thr[1, 1], thr[1, 2] = -ba * kz / det, aa * z1 / det, aa * z2 / det
        ev = arc_motion(p, frame[0:3], frame[12], frame[6:9], frame[9:12], R, eps, 2, thr, s0,
                        lx, ly, periodic, walls, rmax_stored, centres, radii, child, head, nxt,
                        layer_root, rmax, stack_node, stack_box, cand_idx, cand_sx, cand_sy,
                        counters, excl_id, excl_sx, excl_sy, hit)
        n_path = _record(p, path, seg_len, n_path, frame[12], frame[0:3])
        for k in range(3):
            excl_id[k] = NO_CONTACT
        excl_n = 0
        if ev == -200:
            return OVERFLOW, 0, n_path
        if ev == -10 or ev == -11:
            rel = 0 if ev == -10 else 1
            excl_n = _exclude(rel, con_id, con_c, centres, excl_id, excl_sx, excl_sy, excl_n)
            if rel == 0:
                _copy_contact(0, 1, con_id, con_c, con_d)
            ncon = 1
        elif ev == -50:
            counters[C_TWO_REST] += 1
            return SETTLED, 2, n_path
        else:
            _set_contact(2, ev, hit[0], hit[1], con_id, con_c, con_d, centres, radii, R)
            ncon = 3
    counters[C_CYCLING] += 1
    return CYCLING, ncon, n_path


@dataclasses.dataclass(frozen=True)
class TortuosityResult:
    """Test-sphere tortuosity over many entry points.

    Attributes
    ----------
    tortuosity_mean, tortuosity_std : float
        Over the spheres that reached the floor (NaN when none did).
    tortuosity : (K,) float64
        Per sphere that reached the floor: vertical drop / path length.
    n_spheres, n_reached, n_trapped, n_cycling : int
        Trapped: came to a stable rest on grains; cycling: exceeded the motion budget.
    trapped_fraction : float
    depth_fraction : (n_spheres,) float64
        Vertical distance fallen / entry height, for every sphere.
    test_radius : float
        [m].
    example_path : (M, 3) float64
        The path of the first sphere that reached the floor (empty if none) [m].
    """

    tortuosity_mean: float
    tortuosity_std: float
    tortuosity: np.ndarray
    n_spheres: int
    n_reached: int
    n_trapped: int
    n_cycling: int
    trapped_fraction: float
    depth_fraction: np.ndarray
    test_radius: float
    example_path: np.ndarray


def falling_sphere_tortuosity(packing, n_spheres: int = 100, radius_fraction: float = 0.02,
                           seed: int = 0, search_step: float | None = None,
                           entry_points=None) -> TortuosityResult:
    """Drop ``n_spheres`` test spheres through ``packing`` and measure their paths.

    Parameters
    ----------
    packing : Packing
        The fixed bed (stage 1).
    n_spheres : int
        Number of test spheres, entering at seeded uniform random points above the bed.
    radius_fraction : float
        Test sphere radius / median grain radius R50 (must be tiny: default 0.02).
    seed : int
        Seed of the entry points and tie-breaks.
    search_step : float, optional
        Length of the path pieces searched at once [m] (speed only); default R50.
    entry_points : (K, 2) array, optional
        Explicit entry points ``(x, y)`` [m] instead of random ones (``n_spheres`` is then K).
    """
    if entry_points is not None:
        entry_points = np.atleast_2d(np.asarray(entry_points, float))
        if entry_points.ndim != 2 or entry_points.shape[1] != 2:
            raise ValueError(f"entry_points: shape {entry_points.shape} must be (K, 2) [m]")
        n_spheres = entry_points.shape[0]
    if not (isinstance(n_spheres, (int, np.integer)) and n_spheres >= 1):
        raise ValueError(f"n_spheres: {n_spheres!r} must be a positive integer")
    if not (0 < radius_fraction < 1):
        raise ValueError(f"radius_fraction: {radius_fraction!r} must be in (0, 1) (a test "
                         "sphere much smaller than the grains)")
    r50 = float(np.median(packing.radii))
    R = radius_fraction * r50
    box = packing.box
    n = packing.n_grains
    tree = LooseOctree(box.lx, box.ly, grain_capacity=n + 16)
    centres = np.ascontiguousarray(packing.centres)
    radii = np.ascontiguousarray(packing.radii)
    tree.insert_all(centres, radii)
    stack_node = np.zeros(8 * (MAX_DEPTH + 2), dtype=np.int32)
    stack_box = np.zeros((8 * (MAX_DEPTH + 2), 4))
    cap = 4096
    cand_idx, cand_sx, cand_sy = np.zeros(cap, np.int32), np.zeros(cap), np.zeros(cap)
    counters = np.zeros(N_COUNTERS, dtype=np.int64)
    p = np.empty(3)
    con_id = np.empty(4, dtype=np.int64)
    con_c = np.empty((4, 3))
    con_d = np.empty(4)
    frame = np.empty(17)
    thr = np.empty((2, 3))
    excl_id = np.empty(3, dtype=np.int64)
    excl_sx = np.zeros(3)
    excl_sy = np.zeros(3)
    hit = np.zeros(2)
    path = np.zeros((MAX_EVENTS + 2, 3))
    seg = np.zeros(MAX_EVENTS + 2)
    rng = np.random.default_rng(seed)
    u = rng.random((n_spheres, 3))
    walls = box.boundary == "walls"
    if entry_points is not None:
        xs, ys = entry_points[:, 0].copy(), entry_points[:, 1].copy()
    elif walls:
        xs, ys = R + u[:, 0] * (box.lx - 2 * R), R + u[:, 1] * (box.ly - 2 * R)
    else:
        xs, ys = u[:, 0] * box.lx, u[:, 1] * box.ly
    z0 = packing.height + R * (1.0 + 1e-6)
    eps = r50 if search_step is None else float(search_step)
    rmax_stored = float(radii.max())
    taus, depth = [], np.zeros(n_spheres)
    n_trapped = n_cycling = 0
    example = np.zeros((0, 3))
    for k in range(n_spheres):
        while True:
            status, ncon, n_path = fall_with_path(
                R, xs[k], ys[k], z0, u[k, 2], eps, tree.s0, box.lx, box.ly, box.periodic,
                walls, rmax_stored, centres, radii, tree.child, tree.head, tree.nxt,
                tree.layer_root, tree.rmax, stack_node, stack_box, cand_idx, cand_sx, cand_sy,
                counters, p, con_id, con_c, con_d, frame, thr, excl_id, excl_sx, excl_sy, hit,
                path, seg)
            if status != OVERFLOW:
                break
            cap *= 2
            cand_idx, cand_sx, cand_sy = np.zeros(cap, np.int32), np.zeros(cap), np.zeros(cap)
        drop = z0 - p[2]
        depth[k] = drop / (z0 - R)
        if status == CYCLING:
            n_cycling += 1
        elif FLOOR in con_id[:ncon]:
            taus.append(drop / float(seg[:n_path].sum()))
            if example.shape[0] == 0:
                example = path[:n_path].copy()
        else:
            n_trapped += 1
    t = np.asarray(taus)
    return TortuosityResult(
        tortuosity_mean=float(t.mean()) if t.size else math.nan,
        tortuosity_std=float(t.std()) if t.size else math.nan, tortuosity=t,
        n_spheres=int(n_spheres), n_reached=int(t.size), n_trapped=n_trapped,
        n_cycling=n_cycling, trapped_fraction=n_trapped / n_spheres, depth_fraction=depth,
        test_radius=R, example_path=example)
