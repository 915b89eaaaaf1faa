"""Numba kernels of the wall distances: where each boundary link meets the exact grain surface.

Arrays and scalars only, no I/O. A *boundary link* ``(v, d)`` joins the centre ``x_v`` of a pore
voxel to the centre ``x_v + h c_d`` of a grain voxel (D3Q19 direction ``d``); its wall fraction
``q`` in (0, 1] is the smallest ``t`` at which the segment ``x_v + t h c_d`` enters a grain.

Faces of the image. Along a periodic axis the segment simply continues (the periodic images of
the grains are painted). Along a *mirror* axis the flow domain is the image followed by its
reflection, so a link that leaves the image through that face is folded: the voxel centres lie
half a voxel from the face, the fold is at ``t = 1/2`` exactly, and the second half runs back
into the image with that component of ``c_d`` negated. Along a *walls* axis the domain is closed
by a solid layer whose surface is the image face, met at ``t = 1/2``.

Race freedom: as in the voxel painter (:mod:`._voxel_kernels`), the parallel loop runs over x
slabs of whole voxel planes and a slab's thread updates only the links that start in it.

Entry point of one grain. Spheres and spheroids (no trigonometric map): in the unstretched
coordinates ``u = d / scale`` the grain is the ball ``|u| <= R`` and the segment stays a segment
with the same parameter ``t``, so the entry is the smaller root of a quadratic (exact).
Trigonometric grains: the inside function ``|u| - R S(phi, theta)`` is sampled at 16 points per
half link and the first sign change is refined by 50 bisections (``t`` to 1e-15 of the link);
a protrusion thinner than 1/16 of a link along the ray could be stepped over, never the crossing
that leads into the grain voxel at the end of the link (its sign change is always bracketed).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from ._voxel_kernels import _inside

#: samples per half link of the root bracketing for trigonometric grains
TRIG_SAMPLES = 16
_BISECT = 50


@njit(cache=True, inline="always")
def _axis_target(i, n, kind):
    """Voxel index along one axis of the link target: wrapped (periodic), the face voxel
    (mirror: the reflected copy of the face voxel), or -1 (walls: the appended solid layer)."""
    if 0 <= i < n:
        return i
    if kind == 0:
        return i % n
    if kind == 1:
        return 0 if i < 0 else n - 1
    return -1


@njit(cache=True, inline="always")
def _target_solid(alpha, i, j, k, cx, cy, cz, kind):
    nx, ny, nz = alpha.shape
    a = _axis_target(i + cx, nx, kind[0])
    b = _axis_target(j + cy, ny, kind[1])
    c = _axis_target(k + cz, nz, kind[2])
    if a < 0 or b < 0 or c < 0:
        return True
    return alpha[a, b, c] == 0


@njit(cache=True, parallel=True)
def scan_links(alpha, cvec, kind, offsets, node, direction, write):  # pragma: no cover
    """Boundary links of every x plane: counted into ``offsets[i + 1]`` (``write`` False), or
    written (flat voxel index, direction; sorted by voxel then direction) from ``offsets[i]``
    on (``write`` True, ``offsets`` the prefix sums of the counts).

    ``kind[a]``: 0 periodic, 1 mirror, 2 walls (treatment of axis ``a`` beyond the image)."""
    nx, ny, nz = alpha.shape
    for i in prange(nx):
        p = offsets[i] if write else 0
        for j in range(ny):
            for k in range(nz):
                if alpha[i, j, k] == 0:
                    continue
                for d in range(1, 19):
                    if _target_solid(alpha, i, j, k, cvec[d, 0], cvec[d, 1], cvec[d, 2], kind):
                        if write:
                            node[p] = (i * ny + j) * nz + k
                            direction[p] = d
                        p += 1
        if not write:
            offsets[i + 1] = p


@njit(cache=True, inline="always")
def _ball_entry(ax, ay, az, bx, by, bz, R, t0, t1):
    """Smallest t in [t0, t1] with |a + (t - t0) b| <= R, or 2.0 (a, b in unstretched units)."""
    aa = ax * ax + ay * ay + az * az
    if aa <= R * R:
        return t0
    bb = bx * bx + by * by + bz * bz
    ab = ax * bx + ay * by + az * bz
    disc = ab * ab - bb * (aa - R * R)
    if disc < 0.0 or bb == 0.0:
        return 2.0
    s = (-ab - math.sqrt(disc)) / bb
    if s < 0.0 or t0 + s > t1:
        return 2.0
    return t0 + s


@njit(cache=True)
def _trig_entry(g, px, py, pz, bx, by, bz, R, sx, sy, sz, trig_after, trig_c, trig_omega,
                trig_a, trig_phase, t0, t1):
    """First entry in [t0, t1] of the segment p + (t - t0) b (metres) into trigonometric grain
    ``g`` centred at the origin of ``p``, or 2.0."""
    if _inside(g, px, py, pz, R, sx, sy, sz, True, trig_after, trig_c, trig_omega, trig_a,
               trig_phase):
        return t0
    dt = (t1 - t0) / TRIG_SAMPLES
    lo = 0.0
    for m in range(1, TRIG_SAMPLES + 1):
        s = m * dt
        if _inside(g, px + s * bx, py + s * by, pz + s * bz, R, sx, sy, sz, True, trig_after,
                   trig_c, trig_omega, trig_a, trig_phase):
            hi = s
            for _ in range(_BISECT):
                mid = 0.5 * (lo + hi)
                if _inside(g, px + mid * bx, py + mid * by, pz + mid * bz, R, sx, sy, sz, True,
                           trig_after, trig_c, trig_omega, trig_a, trig_phase):
                    hi = mid
                else:
                    lo = mid
            return t0 + hi
        lo = s
    return 2.0


@njit(cache=True)
def _half_entry(g, px, py, pz, bx, by, bz, R, slo, shi, scale, has_trig, trig_after, trig_c,
                trig_omega, trig_a, trig_phase, t0, t1):
    """Entry of grain ``g`` on one straight half of a link: start ``p`` relative to the grain
    centre [m], direction ``b`` [m per unit t], parameter range [t0, t1]."""
    sx, sy, sz = scale[0], scale[1], scale[2]
    ax, ay, az = px / sx, py / sy, pz / sz
    ux, uy, uz = bx / sx, by / sy, bz / sz
    if not has_trig:
        return _ball_entry(ax, ay, az, ux, uy, uz, R, t0, t1)
    # quick rejection with the bounding ball of S_max
    if _ball_entry(ax, ay, az, ux, uy, uz, R * shi, t0, t1) > 1.5:
        return 2.0
    return _trig_entry(g, px, py, pz, bx, by, bz, R, sx, sy, sz, trig_after, trig_c,
                       trig_omega, trig_a, trig_phase, t0, t1)


@njit(cache=True)
def _link_grain(q_old, i, j, k, d, cvec, kind, shape, cx, cy, cz, g, R, slo, shi, lo, h, scale,
                has_trig, trig_after, trig_c, trig_omega, trig_a, trig_phase):
    """Update the wall fraction of link (voxel (i, j, k), direction d) with grain image g."""
    ex, ey, ez = cvec[d, 0], cvec[d, 1], cvec[d, 2]
    # the second half's direction: negated along an axis whose face the link crosses (mirror);
    # the link ends at the face (t = 1/2) along a walls axis
    fx, fy, fz = ex, ey, ez
    t_end = 1.0
    idx = (i + ex, j + ey, k + ez)
    for a in range(3):
        if idx[a] < 0 or idx[a] >= shape[a]:
            if kind[a] == 1:
                if a == 0:
                    fx = -ex
                elif a == 1:
                    fy = -ey
                else:
                    fz = -ez
            elif kind[a] == 2:
                t_end = 0.5
    px = lo[0] + (i + 0.5) * h - cx
    py = lo[1] + (j + 0.5) * h - cy
    pz = lo[2] + (k + 0.5) * h - cz
    best = q_old
    t = _half_entry(g, px, py, pz, ex * h, ey * h, ez * h, R, slo, shi, scale, has_trig,
                    trig_after, trig_c, trig_omega, trig_a, trig_phase, 0.0, 0.5)
    if t < best:
        best = t
    if t_end > 0.5 and best > 0.5:
        mx = px + 0.5 * ex * h
        my = py + 0.5 * ey * h
        mz = pz + 0.5 * ez * h
        t = _half_entry(g, mx, my, mz, fx * h, fy * h, fz * h, R, slo, shi, scale, has_trig,
                        trig_after, trig_c, trig_omega, trig_a, trig_phase, 0.5, 1.0)
        if t < best:
            best = t
    return best


@njit(cache=True, inline="always")
def _box_voxels(cx, cy, cz, r_out, scale, lo, h, xa, xb, ny, nz):  # pragma: no cover
    """Index ranges (inclusive) of the voxels of x slab [xa, xb) whose centre lies within one
    voxel of the bounding box of a grain of outer radius ``r_out`` centred at (cx, cy, cz)."""
    i0 = max(xa, int(math.ceil((cx - r_out * scale[0] - lo[0]) / h - 0.5)) - 1)
    i1 = min(xb - 1, int(math.floor((cx + r_out * scale[0] - lo[0]) / h - 0.5)) + 1)
    j0 = max(0, int(math.ceil((cy - r_out * scale[1] - lo[1]) / h - 0.5)) - 1)
    j1 = min(ny - 1, int(math.floor((cy + r_out * scale[1] - lo[1]) / h - 0.5)) + 1)
    k0 = max(0, int(math.ceil((cz - r_out * scale[2] - lo[2]) / h - 0.5)) - 1)
    k1 = min(nz - 1, int(math.floor((cz + r_out * scale[2] - lo[2]) / h - 0.5)) + 1)
    return i0, i1, j0, j1, k0, k1


@njit(cache=True, nogil=True)
def wall_fractions(qlink, dirs, ptr, shape, cvec, kind, slab_edges, slab_ptr, slab_img, img_c,
                   img_g, radius, s_lo, s_hi, lo, h, scale, has_trig, trig_after, trig_c,
                   trig_omega, trig_a, trig_phase, s0, s1):  # pragma: no cover - compiled
    """Lower ``qlink`` (preset to 2, or 1/2 on links that end at a walls face) to the first grain
    entry of every link, over the grain images of the x slabs ``s0 .. s1`` (threads take
    disjoint slab ranges, :func:`sedflow._threads.run_blocks`: a slab owns its voxels' links).

    ``ptr`` (nvox + 1) is the CSR index of the links by flat voxel; ``dirs`` their directions.
    """
    ny, nz = shape[1], shape[2]
    for s in range(s0, s1):
        xa = slab_edges[s]
        xb = slab_edges[s + 1]
        for t in range(slab_ptr[s], slab_ptr[s + 1]):
            m = slab_img[t]
            g = img_g[m]
            R = radius[g]
            cx, cy, cz = img_c[m, 0], img_c[m, 1], img_c[m, 2]
            r_out = R * s_hi[g]
            # voxels whose centre is within one voxel of the grain's bounding box
            i0, i1, j0, j1, k0, k1 = _box_voxels(cx, cy, cz, r_out, scale, lo, h, xa, xb, ny,
                                                 nz)
            for i in range(i0, i1 + 1):
                for j in range(j0, j1 + 1):
                    for k in range(k0, k1 + 1):
                        v = (i * ny + j) * nz + k
                        for p in range(ptr[v], ptr[v + 1]):
                            qlink[p] = _link_grain(
                                qlink[p], i, j, k, dirs[p], cvec, kind, shape, cx, cy, cz, g,
                                R, s_lo[g], s_hi[g], lo, h, scale, has_trig, trig_after, trig_c,
                                trig_omega, trig_a, trig_phase)


@njit(cache=True, nogil=True)
def tunnel_mask(alpha, mask, cvec, kind, slab_edges, slab_ptr, slab_img, img_c, img_g, radius,
                s_lo, s_hi, lo, h, scale, has_trig, trig_after, trig_c, trig_omega, trig_a,
                trig_phase, s0, s1):  # pragma: no cover - compiled
    """Set bit ``d`` of ``mask[i, j, k]`` for every *tunnel link*: a link from a pore voxel
    centre to another pore voxel centre (wrapped along periodic axes) whose segment enters a
    grain image of the x slabs ``s0 .. s1`` (a cap or a contact between the two centres).

    Links that leave the image along a mirror or walls axis are not tested (the fold and the
    appended wall make them boundary links or mirror links). Race freedom as in
    :func:`wall_fractions`: a slab's thread writes only the voxels of its slab.
    """
    nx, ny, nz = alpha.shape
    shape = (nx, ny, nz)
    for s in range(s0, s1):
        xa = slab_edges[s]
        xb = slab_edges[s + 1]
        for t in range(slab_ptr[s], slab_ptr[s + 1]):
            m = slab_img[t]
            g = img_g[m]
            R = radius[g]
            cx, cy, cz = img_c[m, 0], img_c[m, 1], img_c[m, 2]
            r_out = R * s_hi[g]
            # both ends of a link that meets the grain lie within one voxel of its bounding box
            i0, i1, j0, j1, k0, k1 = _box_voxels(cx, cy, cz, r_out, scale, lo, h, xa, xb, ny,
                                                 nz)
            # quick rejection in the unstretched frame, where the grain lies inside the ball of
            # radius r_out: the voxel centre must be within r_out + one diagonal link of it, and
            # the link's segment must come within r_out of the centre
            sx, sy, sz = scale[0], scale[1], scale[2]
            reach = r_out + 1.4142135623730951 * h / min(sx, sy, sz)
            for i in range(i0, i1 + 1):
                ux = (lo[0] + (i + 0.5) * h - cx) / sx
                for j in range(j0, j1 + 1):
                    uy = (lo[1] + (j + 0.5) * h - cy) / sy
                    for k in range(k0, k1 + 1):
                        if alpha[i, j, k] == 0:
                            continue
                        uz = (lo[2] + (k + 0.5) * h - cz) / sz
                        if ux * ux + uy * uy + uz * uz > reach * reach:
                            continue
                        for d in range(1, 19):
                            if mask[i, j, k] & (1 << d):
                                continue
                            bx, by, bz = cvec[d, 0] * h / sx, cvec[d, 1] * h / sy, \
                                cvec[d, 2] * h / sz
                            tb = -(ux * bx + uy * by + uz * bz) / (bx * bx + by * by + bz * bz)
                            tb = min(max(tb, 0.0), 1.0)
                            mx, my, mz = ux + tb * bx, uy + tb * by, uz + tb * bz
                            if mx * mx + my * my + mz * mz >= r_out * r_out:
                                continue
                            idx = (i + cvec[d, 0], j + cvec[d, 1], k + cvec[d, 2])
                            inside = True
                            for a in range(3):
                                if (idx[a] < 0 or idx[a] >= shape[a]) and kind[a] != 0:
                                    inside = False
                            if not inside or _target_solid(alpha, i, j, k, cvec[d, 0],
                                                           cvec[d, 1], cvec[d, 2], kind):
                                continue
                            q = _link_grain(2.0, i, j, k, d, cvec, kind, shape, cx, cy, cz, g,
                                            R, s_lo[g], s_hi[g], lo, h, scale, has_trig,
                                            trig_after, trig_c, trig_omega, trig_a,
                                            trig_phase)
                            if q <= 1.0:
                                mask[i, j, k] |= np.uint32(1 << d)
