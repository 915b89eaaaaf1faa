"""Numba kernels of crystal growth in the pore space of a packing (arrays and scalars in, no I/O).

Crystals are spheres of radius ``a``.  A walker (a crystal not yet attached) does Brownian motion
in the pore space of a slab ``z0 <= z <= z1`` of walker-centre heights, periodic in x and y with
periods ``lx``, ``ly`` (or reflected at lateral walls) and reflected at the slab's planes.  On
contact with a grain (centre distance ``R + a``) or a crystal (``2 a``) it sticks with
probability ``p`` (with nucleation sites only crystals are sticky: a grain contact is a
reflection), else it walks on from the contact point.

The walk, as in the free cluster (:mod:`._dla_kernels`): where the nearest contact is ``d >
s_min`` away, a first-passage jump to a uniform point on the sphere of radius ``d`` (exact in
distribution); a jump that crosses a reflecting plane is folded back (reflected Brownian motion
is the folded free one, and the fold only brings points nearer, so the folded ball holds no
obstacle either); nearer, straight steps of ``s_min`` with the exact segment-sphere contact,
cut at a reflecting plane.

Neighbour search.  Grains: a uniform grid of cells of edge ``gh`` over the slab; each cell lists
the grain images (periodic copies included) whose sphere of radius ``R + a + cap`` meets the
cell, so one cell's list gives every contact within ``cap`` of a point in it (CSR ``gptr``,
``glist``).  Crystals: a grid of cells of edges ``ch`` (3,) >= 2 a + the step, periodic in x
and y like the domain (the cells tile the period), as a linked list (``head``, ``nxt``): the 27
cells around a point hold every crystal within ``min(ch)`` of it, so jumps are capped at
``min(ch) - 2 a``.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ._dla_kernels import _unit


@njit(cache=True)
def grain_cell_lists(gc, gr, a, cap, lo, gh, dims, count_only, gptr, glist):  # pragma: no cover
    """Per grid cell, the grain images ``m`` (rows of ``gc``/``gr``) whose sphere of radius
    ``gr[m] + a + cap`` meets the cell.  ``count_only``: write the counts to ``gptr[c + 1]``;
    else fill ``glist`` from ``gptr[c]`` on (``gptr`` the prefix sums, copied as a cursor)."""
    nx, ny, nz = dims[0], dims[1], dims[2]
    cur = gptr.copy()
    for m in range(gc.shape[0]):
        reach = gr[m] + a + cap
        i0 = max(int(math.floor((gc[m, 0] - reach - lo[0]) / gh)), 0)
        i1 = min(int(math.floor((gc[m, 0] + reach - lo[0]) / gh)), nx - 1)
        j0 = max(int(math.floor((gc[m, 1] - reach - lo[1]) / gh)), 0)
        j1 = min(int(math.floor((gc[m, 1] + reach - lo[1]) / gh)), ny - 1)
        k0 = max(int(math.floor((gc[m, 2] - reach - lo[2]) / gh)), 0)
        k1 = min(int(math.floor((gc[m, 2] + reach - lo[2]) / gh)), nz - 1)
        for i in range(i0, i1 + 1):
            # distance from the centre to the cell box, per axis
            bx = lo[0] + i * gh
            dx = max(bx - gc[m, 0], 0.0, gc[m, 0] - bx - gh)
            for j in range(j0, j1 + 1):
                by = lo[1] + j * gh
                dy = max(by - gc[m, 1], 0.0, gc[m, 1] - by - gh)
                for k in range(k0, k1 + 1):
                    bz = lo[2] + k * gh
                    dz = max(bz - gc[m, 2], 0.0, gc[m, 2] - bz - gh)
                    if dx * dx + dy * dy + dz * dz > reach * reach:
                        continue
                    c = (i * ny + j) * nz + k
                    if count_only:
                        gptr[c + 1] += 1
                    else:
                        glist[cur[c]] = m
                        cur[c] += 1


@njit(cache=True, inline="always")
def _gcell(x, y, z, lo, gh, dims):  # pragma: no cover - compiled
    i = min(max(int((x - lo[0]) / gh), 0), dims[0] - 1)
    j = min(max(int((y - lo[1]) / gh), 0), dims[1] - 1)
    k = min(max(int((z - lo[2]) / gh), 0), dims[2] - 1)
    return (i * dims[1] + j) * dims[2] + k


@njit(cache=True)
def _grain_gap(x, y, z, gc, gr, a, cap, gptr, glist, lo, gh, dims):  # pragma: no cover
    """Distance from the walker to its nearest grain contact (negative inside one), at most
    ``cap``; and that grain image (-1 when none within ``cap``)."""
    c = _gcell(x, y, z, lo, gh, dims)
    best, who = cap, -1
    for p in range(gptr[c], gptr[c + 1]):
        m = glist[p]
        dx, dy, dz = x - gc[m, 0], y - gc[m, 1], z - gc[m, 2]
        d = math.sqrt(dx * dx + dy * dy + dz * dz) - gr[m] - a
        if d < best:
            best, who = d, m
    return best, who


@njit(cache=True, inline="always")
def _ccell(v, lo, ch, n, periodic):  # pragma: no cover - compiled
    i = int(math.floor((v - lo) / ch))
    if periodic:
        return i % n
    return min(max(i, 0), n - 1)


@njit(cache=True, inline="always")
def _wrap(d, period, periodic):  # pragma: no cover - compiled
    """Minimal-image displacement along a periodic axis."""
    if periodic:
        return d - period * math.floor(d / period + 0.5)
    return d


@njit(cache=True)
def _crystal_scan(x, y, z, ux, uy, uz, s, pos, head, nxt, clo, ch, cdims, period, periodic, a,
                  along):  # pragma: no cover - compiled
    """Over the 27 cells around the walker (every crystal within ``min(ch)`` of it): with
    ``along`` False, the distance to its nearest crystal contact (centre distance - 2 a) or
    ``inf``; with ``along`` True, the first contact along the step ``t u``, t in [0, s], or
    -1 (:func:`_segment_entry`)."""
    ci = _ccell(x, clo[0], ch[0], cdims[0], periodic)
    cj = _ccell(y, clo[1], ch[1], cdims[1], periodic)
    ck = _ccell(z, clo[2], ch[2], cdims[2], False)
    best = -1.0 if along else np.inf
    for di in range(-1, 2):
        i = ci + di
        if periodic:
            i %= cdims[0]
        elif i < 0 or i >= cdims[0]:
            continue
        for dj in range(-1, 2):
            j = cj + dj
            if periodic:
                j %= cdims[1]
            elif j < 0 or j >= cdims[1]:
                continue
            for k in range(max(ck - 1, 0), min(ck + 2, cdims[2])):
                q = head[(i * cdims[1] + j) * cdims[2] + k]
                while q >= 0:
                    wx = _wrap(x - pos[q, 0], period[0], periodic)
                    wy = _wrap(y - pos[q, 1], period[1], periodic)
                    wz = z - pos[q, 2]
                    if along:
                        t = _segment_entry(wx, wy, wz, ux, uy, uz, s, 2.0 * a)
                        if t >= 0.0 and (best < 0.0 or t < best):
                            best = t
                    else:
                        d = math.sqrt(wx * wx + wy * wy + wz * wz) - 2.0 * a
                        if d < best:
                            best = d
                    q = nxt[q]
    return best


@njit(cache=True, inline="always")
def _crystal_gap(x, y, z, pos, head, nxt, clo, ch, cdims, period, periodic,
                 a):  # pragma: no cover - compiled
    """Distance from the walker to its nearest crystal contact, or ``inf``."""
    return _crystal_scan(x, y, z, 0.0, 0.0, 0.0, 0.0, pos, head, nxt, clo, ch, cdims, period,
                         periodic, a, False)


@njit(cache=True, inline="always")
def _segment_entry(wx, wy, wz, ux, uy, uz, s, contact):  # pragma: no cover - compiled
    """Smallest t in [0, s] with |w + t u| = contact (w = walker - centre), or -1; a walker
    touching (|w| <= contact) meets it at t = 0 only when moving in."""
    b = wx * ux + wy * uy + wz * uz
    cc = wx * wx + wy * wy + wz * wz - contact * contact
    if cc <= 0.0:
        return 0.0 if b < 0.0 else -1.0
    disc = b * b - cc
    if disc < 0.0:
        return -1.0
    t = -b - math.sqrt(disc)
    return t if 0.0 <= t <= s else -1.0


@njit(cache=True)
def _insert(q, pos, head, nxt, clo, ch, cdims, periodic):  # pragma: no cover - compiled
    i = _ccell(pos[q, 0], clo[0], ch[0], cdims[0], periodic)
    j = _ccell(pos[q, 1], clo[1], ch[1], cdims[1], periodic)
    k = _ccell(pos[q, 2], clo[2], ch[2], cdims[2], False)
    c = (i * cdims[1] + j) * cdims[2] + k
    nxt[q] = head[c]
    head[c] = q


@njit(cache=True)
def insert_all(pos, count, head, nxt, clo, ch, cdims, periodic):  # pragma: no cover - compiled
    """Put the first ``count`` crystals in the crystal grid (after a resume)."""
    for q in range(count):
        _insert(q, pos, head, nxt, clo, ch, cdims, periodic)


@njit(cache=True, inline="always")
def _fold(v, lo, hi):  # pragma: no cover - compiled
    """Reflect a coordinate into [lo, hi] (one fold each side is enough: steps < hi - lo)."""
    if v < lo:
        v = 2.0 * lo - v
    if v > hi:
        v = 2.0 * hi - v
    return min(max(v, lo), hi)


@njit(cache=True)
def _boundaries(x, y, z, box, periodic):  # pragma: no cover - compiled
    """Wrap (periodic) or fold (walls) x and y, fold z, into the walker domain ``box`` =
    (x0, x1, y0, y1, z0, z1)."""
    if periodic:
        lx, ly = box[1] - box[0], box[3] - box[2]
        x = box[0] + (x - box[0]) % lx
        y = box[2] + (y - box[2]) % ly
    else:
        x = _fold(x, box[0], box[1])
        y = _fold(y, box[2], box[3])
    return x, y, _fold(z, box[4], box[5])


@njit(cache=True)
def _to_plane(x, y, z, ux, uy, uz, s, box, periodic):  # pragma: no cover - compiled
    """Length of the step along u up to the first reflecting plane it would cross (<= s)."""
    lim = s
    first = 0 if not periodic else 2
    for ax in range(first, 3):
        v = (x, y, z)[ax]
        u = (ux, uy, uz)[ax]
        if u > 0.0:
            lim = min(lim, (box[2 * ax + 1] - v) / u)
        elif u < 0.0:
            lim = min(lim, (box[2 * ax] - v) / u)
    return max(lim, 0.0)


@njit(cache=True)
def grow_in_pores(pos, count, n_target, a, p_stick, grains_sticky, s_min, cap, rng, gc, gr,
                  gptr, glist, glo, gh, gdims, head, nxt, clo, ch, cdims, box, periodic,
                  stats, max_steps, walker_moves):  # pragma: no cover - compiled
    """Grow crystals until ``count == n_target``, returning early after the first crystal that
    sticks once ``max_steps`` walker moves were made in this call (progress and interrupts
    between whole walkers: ``rng`` continues its stream, so the result does not depend on the
    batching).

    ``pos`` (n_target, 3) holds the crystals (the first ``count`` present and in the grid).
    A walker that has not stuck after ``walker_moves`` moves is abandoned (``stats[4]``) and a
    new one released: with nucleation sites a walker released in a pocket of the pore space
    that holds no crystal (closed to a walker of radius ``a`` by narrow throats) would walk
    for ever.  ``stats`` (5,) int64 accumulate moves, contacts, crystal contacts, releases
    rejected, walkers abandoned.  Returns the new count.
    """
    period = np.array([box[1] - box[0], box[3] - box[2]])
    cap_c = min(ch[0], ch[1], ch[2]) - 2.0 * a
    moves = 0
    while count < n_target:
        # release a walker uniformly in the pore space of the slab
        while True:
            x = box[0] + (box[1] - box[0]) * rng.random()
            y = box[2] + (box[3] - box[2]) * rng.random()
            z = box[4] + (box[5] - box[4]) * rng.random()
            dg, _ = _grain_gap(x, y, z, gc, gr, a, cap, gptr, glist, glo, gh, gdims)
            if dg > 0.0 and _crystal_gap(x, y, z, pos, head, nxt, clo, ch, cdims, period,
                                         periodic, a) > 0.0:
                break
            stats[3] += 1
        own = 0
        while True:
            moves += 1
            own += 1
            stats[0] += 1
            if own > walker_moves:
                stats[4] += 1
                break
            dg, _ = _grain_gap(x, y, z, gc, gr, a, cap, gptr, glist, glo, gh, gdims)
            dc = _crystal_gap(x, y, z, pos, head, nxt, clo, ch, cdims, period, periodic, a)
            d = min(dg, dc, cap_c)
            if d > s_min:
                ux, uy, uz = _unit(rng)
                x, y, z = _boundaries(x + d * ux, y + d * uy, z + d * uz, box, periodic)
                continue
            ux, uy, uz = _unit(rng)
            s = _to_plane(x, y, z, ux, uy, uz, s_min, box, periodic)
            # first contact along the step: grains of this cell's list, crystals of 27 cells
            t_best, kind = -1.0, 0
            c = _gcell(x, y, z, glo, gh, gdims)
            for p in range(gptr[c], gptr[c + 1]):
                m = glist[p]
                t = _segment_entry(x - gc[m, 0], y - gc[m, 1], z - gc[m, 2], ux, uy, uz, s,
                                   gr[m] + a)
                if t >= 0.0 and (t_best < 0.0 or t < t_best):
                    t_best, kind = t, 1
            t = _crystal_scan(x, y, z, ux, uy, uz, s, pos, head, nxt, clo, ch, cdims, period,
                              periodic, a, True)
            if t >= 0.0 and (t_best < 0.0 or t < t_best):
                t_best, kind = t, 2
            if t_best < 0.0:
                x, y, z = _boundaries(x + s * ux, y + s * uy, z + s * uz, box, periodic)
                continue
            x, y, z = _boundaries(x + t_best * ux, y + t_best * uy, z + t_best * uz, box,
                                  periodic)
            stats[1] += 1
            if kind == 2:
                stats[2] += 1
            if (kind == 2 or grains_sticky) and rng.random() < p_stick:
                pos[count, 0], pos[count, 1], pos[count, 2] = x, y, z
                _insert(count, pos, head, nxt, clo, ch, cdims, periodic)
                count += 1
                break
        if moves >= max_steps:
            break
    return count


@njit(cache=True)
def nucleation_sites(pos, count, n_sites, a, rng, gc, gr, gidx, area_cdf, gptr, glist, glo, gh,
                     gdims, cap, head, nxt, clo, ch, cdims, box, periodic,
                     stats):  # pragma: no cover - compiled
    """Place ``n_sites`` seed crystals touching the grains (grain image ``gidx[m]``, one per
    grain, drawn by its area, ``area_cdf`` the cumulative weights; a uniform point of its
    surface, wrapped into the period), rejecting sites that overlap another grain or crystal
    or leave the box (``stats[3]`` counts them).  Returns the new count."""
    period = np.array([box[1] - box[0], box[3] - box[2]])
    placed = 0
    while placed < n_sites:
        m = gidx[np.searchsorted(area_cdf, rng.random() * area_cdf[-1])]
        ux, uy, uz = _unit(rng)
        r = gr[m] + a
        x, y, z = gc[m, 0] + r * ux, gc[m, 1] + r * uy, gc[m, 2] + r * uz
        if periodic:
            x = box[0] + (x - box[0]) % (box[1] - box[0])
            y = box[2] + (y - box[2]) % (box[3] - box[2])
        if not (box[0] <= x <= box[1] and box[2] <= y <= box[3] and box[4] <= z <= box[5]):
            stats[3] += 1
            continue
        dg, _ = _grain_gap(x, y, z, gc, gr, a, cap, gptr, glist, glo, gh, gdims)
        if dg < -1e-9 * r or _crystal_gap(x, y, z, pos, head, nxt, clo, ch, cdims, period,
                                          periodic, a) < 0.0:
            stats[3] += 1
            continue
        pos[count, 0], pos[count, 1], pos[count, 2] = x, y, z
        _insert(count, pos, head, nxt, clo, ch, cdims, periodic)
        count += 1
        placed += 1
    return count
