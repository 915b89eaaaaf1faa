"""Numba kernels of the voxelisation: paint each grain over its bounding box.

Arrays and scalars only, no I/O. The image ``alpha[ix, iy, iz]`` (uint8, 1 pore, 0 grain) has
voxel centres ``lo + (i + 1/2) h``.

Race freedom: the x axis is cut into slabs of whole voxel planes; the parallel loop runs over
slabs, and a slab's thread paints, clipped to its own planes, every grain image whose bounding
box reaches into it. No two threads ever touch the same voxel, whatever the per-voxel
operation (plain stores, bit masks for supersampling).

Inside test (exact for the analytic shapes of :class:`sedflow.grains.mappings.Grains`): with
``d = x - c`` and ``u = d / scale``, the point is inside when ``|u| <= R S(phi, theta)``
(``R = inflation * r``), the angles taken from ``d`` (``trig_after``) or ``u``. Spheres and
spheroids (``S = 1``) are painted by rows: along z, the voxels inside form one run whose ends
come from a square root and are then corrected by the exact per-voxel test, so the result is
identical to testing every voxel. Trigonometric grains: the runs inside the ellipsoid of the
lower bound ``S_min`` are painted directly, the shell up to ``S_max`` voxel by voxel.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

HALF_PI = 0.5 * math.pi


@njit(cache=True, inline="always")
def _shape(g, vx, vy, vz, trig_c, trig_omega, trig_a, trig_phase):
    """``S_g`` in the direction ``v`` (any length > 0)."""
    nv = math.sqrt(vx * vx + vy * vy + vz * vz)
    if nv == 0.0:
        return 1.0
    s = vz / nv
    if s > 1.0:
        s = 1.0
    elif s < -1.0:
        s = -1.0
    phi = math.asin(s)
    theta = math.atan2(vy, vx) - trig_phase[g]
    pert = 0.0
    a = trig_a[g]
    for j in range(trig_c.shape[1]):
        wt = trig_omega[g, j] * theta
        pert += trig_c[g, j] * math.cos(wt) ** a * math.sin(wt)
    return 1.0 + (HALF_PI - abs(phi)) * pert


@njit(cache=True, inline="always")
def _inside(g, dx, dy, dz, R, sx, sy, sz, has_trig, trig_after, trig_c, trig_omega, trig_a,
            trig_phase):
    ux = dx / sx
    uy = dy / sy
    uz = dz / sz
    q2 = ux * ux + uy * uy + uz * uz
    if not has_trig:
        return q2 <= R * R
    if trig_after:
        S = _shape(g, dx, dy, dz, trig_c, trig_omega, trig_a, trig_phase)
    else:
        S = _shape(g, ux, uy, uz, trig_c, trig_omega, trig_a, trig_phase)
    return math.sqrt(q2) <= R * S


@njit(cache=True)
def _paint_centres(alpha, xa, xb, cx, cy, cz, g, R, slo, shi, lo, h, scale, has_trig,
                   trig_after, trig_c, trig_omega, trig_a, trig_phase):
    """Set ``alpha = 0`` at the voxel centres (planes ``xa <= ix < xb``) inside grain image
    ``g`` centred at ``(cx, cy, cz)`` [m]."""
    nx, ny, nz = alpha.shape
    sx, sy, sz = scale[0], scale[1], scale[2]
    r_out = R * shi
    r_in = R * slo * (1.0 - 1e-9)
    i0 = max(xa, int(math.ceil((cx - r_out * sx - lo[0]) / h - 0.5)))
    i1 = min(xb - 1, int(math.floor((cx + r_out * sx - lo[0]) / h - 0.5)))
    j0 = max(0, int(math.ceil((cy - r_out * sy - lo[1]) / h - 0.5)))
    j1 = min(ny - 1, int(math.floor((cy + r_out * sy - lo[1]) / h - 0.5)))
    ro2 = r_out * r_out
    ri2 = r_in * r_in
    for i in range(i0, i1 + 1):
        dx = lo[0] + (i + 0.5) * h - cx
        ux = dx / sx
        for j in range(j0, j1 + 1):
            dy = lo[1] + (j + 0.5) * h - cy
            uy = dy / sy
            rem = ro2 - ux * ux - uy * uy
            if rem < 0.0:
                continue
            half = sz * math.sqrt(rem)
            k0 = max(0, int(math.ceil((cz - half - lo[2]) / h - 0.5)))
            k1 = min(nz - 1, int(math.floor((cz + half - lo[2]) / h - 0.5)))
            if not has_trig:
                # make the run agree exactly with the per-voxel test
                while k0 > 0 and _inside(g, dx, dy, lo[2] + (k0 - 0.5) * h - cz, R, sx, sy,
                                         sz, False, False, trig_c, trig_omega, trig_a,
                                         trig_phase):
                    k0 -= 1
                while k0 <= k1 and not _inside(g, dx, dy, lo[2] + (k0 + 0.5) * h - cz, R, sx,
                                               sy, sz, False, False, trig_c, trig_omega,
                                               trig_a, trig_phase):
                    k0 += 1
                while k1 >= k0 and not _inside(g, dx, dy, lo[2] + (k1 + 0.5) * h - cz, R, sx,
                                               sy, sz, False, False, trig_c, trig_omega,
                                               trig_a, trig_phase):
                    k1 -= 1
                while k1 < nz - 1 and k1 >= k0 and _inside(
                        g, dx, dy, lo[2] + (k1 + 1.5) * h - cz, R, sx, sy, sz, False, False,
                        trig_c, trig_omega, trig_a, trig_phase):
                    k1 += 1
                for k in range(k0, k1 + 1):
                    alpha[i, j, k] = 0
                continue
            remi = ri2 - ux * ux - uy * uy
            m0 = k1 + 1
            m1 = k1
            if remi > 0.0:
                hi_ = sz * math.sqrt(remi)
                m0 = int(math.ceil((cz - hi_ - lo[2]) / h - 0.5))
                m1 = int(math.floor((cz + hi_ - lo[2]) / h - 0.5))
            for k in range(k0, k1 + 1):
                if m0 <= k <= m1:
                    alpha[i, j, k] = 0
                elif alpha[i, j, k] != 0:
                    dz = lo[2] + (k + 0.5) * h - cz
                    if _inside(g, dx, dy, dz, R, sx, sy, sz, True, trig_after, trig_c,
                               trig_omega, trig_a, trig_phase):
                        alpha[i, j, k] = 0


@njit(cache=True)
def _paint_supersampled(mask, ctr, xa, xb, cx, cy, cz, g, R, slo, shi, lo, h, scale, ss, has_trig,
                        trig_after, trig_c, trig_omega, trig_a, trig_phase):
    """OR into ``mask[ix - xa, iy, iz]`` (uint64) the bits of the ``ss**3`` sub-voxel centres
    inside grain image ``g``; set ``ctr`` (uint8) where the voxel centre is inside."""
    nxs, ny, nz = mask.shape
    sx, sy, sz = scale[0], scale[1], scale[2]
    r_out = R * shi
    r_in = R * slo
    full = (~np.uint64(0)) >> np.uint64(64 - ss * ss * ss)
    # half-diagonal of a voxel in the unstretched frame (|u| is 1-Lipschitz there)
    hd = 0.5 * h * math.sqrt(1.0 / (sx * sx) + 1.0 / (sy * sy) + 1.0 / (sz * sz))
    i0 = max(xa, int(math.floor((cx - r_out * sx - lo[0]) / h)))
    i1 = min(xb - 1, int(math.floor((cx + r_out * sx - lo[0]) / h)))
    j0 = max(0, int(math.floor((cy - r_out * sy - lo[1]) / h)))
    j1 = min(ny - 1, int(math.floor((cy + r_out * sy - lo[1]) / h)))
    k0 = max(0, int(math.floor((cz - r_out * sz - lo[2]) / h)))
    k1 = min(nz - 1, int(math.floor((cz + r_out * sz - lo[2]) / h)))
    inv = 1.0 / ss
    for i in range(i0, i1 + 1):
        dx = lo[0] + (i + 0.5) * h - cx
        for j in range(j0, j1 + 1):
            dy = lo[1] + (j + 0.5) * h - cy
            for k in range(k0, k1 + 1):
                cur = mask[i - xa, j, k]
                if cur == full:
                    continue
                dz = lo[2] + (k + 0.5) * h - cz
                ux = dx / sx
                uy = dy / sy
                uz = dz / sz
                q = math.sqrt(ux * ux + uy * uy + uz * uz)
                if q + hd <= r_in:
                    mask[i - xa, j, k] = full
                    ctr[i - xa, j, k] = 1
                    continue
                if q - hd > r_out:
                    continue
                if ctr[i - xa, j, k] == 0 and _inside(g, dx, dy, dz, R, sx, sy, sz, has_trig,
                                                      trig_after, trig_c, trig_omega, trig_a,
                                                      trig_phase):
                    ctr[i - xa, j, k] = 1
                b = 0
                for a in range(ss):
                    ddx = dx + ((a + 0.5) * inv - 0.5) * h
                    for bb in range(ss):
                        ddy = dy + ((bb + 0.5) * inv - 0.5) * h
                        for c in range(ss):
                            bit = np.uint64(1) << np.uint64(b)
                            b += 1
                            if cur & bit:
                                continue
                            ddz = dz + ((c + 0.5) * inv - 0.5) * h
                            if _inside(g, ddx, ddy, ddz, R, sx, sy, sz, has_trig, trig_after,
                                       trig_c, trig_omega, trig_a, trig_phase):
                                cur |= bit
                mask[i - xa, j, k] = cur


@njit(cache=True, inline="always")
def _popcount(v):
    c = 0
    while v:
        v &= v - np.uint64(1)
        c += 1
    return c


@njit(cache=True, nogil=True)
def paint_centres(alpha, slab_edges, slab_ptr, slab_img, img_c, img_g, radius, s_lo, s_hi,
                  lo, h, scale, has_trig, trig_after, trig_c, trig_omega, trig_a, trig_phase,
                  s0, s1):
    """Classify voxel centres: ``alpha = 0`` inside any grain image (``alpha`` preset to 1).

    Parameters
    ----------
    alpha : (nx, ny, nz) uint8
    slab_edges : (ns + 1,) int64
        x-plane boundaries of the slabs.
    slab_ptr, slab_img : int64
        CSR list of the grain images reaching into each slab.
    img_c : (M, 3) float64
        Image centres [m] (periodic shifts applied); ``img_g`` (M,) their grain index.
    radius, s_lo, s_hi : (N,) float64
        ``inflation * r`` [m] and bounds of the shape function per grain.
    lo : (3,) float64
        Image origin [m]; ``h`` voxel size [m]; ``scale`` (3,) stretch factors.
    s0, s1 : int
        The slabs painted by this call (threads paint disjoint slab ranges,
        :func:`sedflow._threads.run_blocks`; a slab owns its x planes: race free).
    """
    for s in range(s0, s1):
        xa = slab_edges[s]
        xb = slab_edges[s + 1]
        for t in range(slab_ptr[s], slab_ptr[s + 1]):
            m = slab_img[t]
            g = img_g[m]
            _paint_centres(alpha, xa, xb, img_c[m, 0], img_c[m, 1], img_c[m, 2], g, radius[g],
                           s_lo[g], s_hi[g], lo, h, scale, has_trig, trig_after, trig_c,
                           trig_omega, trig_a, trig_phase)


@njit(cache=True, parallel=True)
def paint_supersampled(alpha, count, ss, slab_edges, slab_ptr, slab_img, img_c, img_g, radius,
                       s_lo, s_hi, lo, h, scale, has_trig, trig_after, trig_c, trig_omega,
                       trig_a, trig_phase):
    """Partial-volume classification with ``ss**3`` sub-voxel samples (``ss`` in 1..4).

    ``count`` (uint8, like ``alpha``) receives the number of sub-samples inside the union of
    the grains; ``alpha = 0`` (grain) where more than half are, and at a tie (exactly half)
    where the voxel centre is in a grain (an unbiased tie-break; "grain at >= 1/2" biases the
    porosity low by ~5 % at ``ss = 2``).
    """
    ns = slab_edges.shape[0] - 1
    nx, ny, nz = alpha.shape
    n3 = ss * ss * ss
    for s in prange(ns):
        xa = slab_edges[s]
        xb = slab_edges[s + 1]
        mask = np.zeros((xb - xa, ny, nz), dtype=np.uint64)
        ctr = np.zeros((xb - xa, ny, nz), dtype=np.uint8)
        for t in range(slab_ptr[s], slab_ptr[s + 1]):
            m = slab_img[t]
            g = img_g[m]
            _paint_supersampled(mask, ctr, xa, xb, img_c[m, 0], img_c[m, 1], img_c[m, 2], g,
                                radius[g], s_lo[g], s_hi[g], lo, h, scale, ss, has_trig,
                                trig_after, trig_c, trig_omega, trig_a, trig_phase)
        for i in range(xb - xa):
            for j in range(ny):
                for k in range(nz):
                    c = _popcount(mask[i, j, k])
                    count[xa + i, j, k] = c
                    grain = 2 * c > n3 or (2 * c == n3 and ctr[i, j, k] != 0)
                    alpha[xa + i, j, k] = 0 if grain else 1
