"""Numba kernels for exact volumes of spheres clipped by axis-aligned boxes (no I/O).

A sphere clipped only by horizontal planes is a difference of two spherical caps (exact).
Clipped laterally too, the volume is ``int A(z) dz`` with ``A`` the exact area of a disk
cut by a rectangle (inclusion-exclusion of disk-quadrant areas). With ``z = zc - r cos t``
the integrand is smooth at the poles; it is split at every angle where the section's
circle passes an edge or a corner of the rectangle; on each piece a polynomial change of
variable removes the end-point singularities and a 24-point Gauss-Legendre rule reaches
~1e-14 relative (the tests check it against the cap formula and Monte Carlo).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

GL_X, GL_W = np.polynomial.legendre.leggauss(24)


@njit(cache=True)
def sort_prefix(a, n):
    """Sort ``a[:n]`` in place (insertion sort, for the few breakpoints of one grain).

    ``np.sort`` in a kernel compiles Numba's quicksort, ~2 s of every cold start.
    """
    for k in range(1, n):
        v = a[k]
        j = k - 1
        while j >= 0 and a[j] > v:
            a[j + 1] = a[j]
            j -= 1
        a[j + 1] = v


@njit(cache=True, inline="always")
def _below(zc, r, a):
    """Volume of the sphere (centre height zc, radius r) below the plane z = a."""
    h = a - (zc - r)
    if h <= 0.0:
        return 0.0
    if h >= 2.0 * r:
        return 4.0 / 3.0 * math.pi * r**3
    return math.pi * h * h * (3.0 * r - h) / 3.0


@njit(cache=True)
def slab_volume(zc, r, z0, z1):
    """Volume of a sphere between the planes z = z0 and z = z1 (z0 <= z1)."""
    return _below(zc, r, z1) - _below(zc, r, z0)


@njit(cache=True, inline="always")
def _int_sqrt(x, r):
    """Integral of sqrt(r^2 - X^2) from -r to x, for -r <= x <= r."""
    return 0.5 * (x * math.sqrt(max(r * r - x * x, 0.0)) + r * r * math.asin(x / r)) + \
        0.25 * math.pi * r * r


@njit(cache=True)
def _quadrant(x, y, r):
    """Area of the disk |X| <= r centred at 0 with X <= x and Y <= y."""
    if x <= -r or y <= -r:
        return 0.0
    xp = min(x, r)
    if y >= r:
        return 2.0 * _int_sqrt(xp, r)
    w = math.sqrt(r * r - y * y)
    if y >= 0.0:
        a = 2.0 * _int_sqrt(min(xp, -w), r)
        if xp > -w:
            xm = min(xp, w)
            a += y * (xm + w) + _int_sqrt(xm, r) - _int_sqrt(-w, r)
        if xp > w:
            a += 2.0 * (_int_sqrt(xp, r) - _int_sqrt(w, r))
        return a
    if xp <= -w:
        return 0.0
    xm = min(xp, w)
    return y * (xm + w) + _int_sqrt(xm, r) - _int_sqrt(-w, r)


@njit(cache=True)
def disk_rect_area(rho, x0, x1, y0, y1):
    """Area of the disk of radius rho centred at 0 inside [x0, x1] x [y0, y1]."""
    if rho <= 0.0:
        return 0.0
    return (_quadrant(x1, y1, rho) - _quadrant(x0, y1, rho) - _quadrant(x1, y0, rho)
            + _quadrant(x0, y0, rho))


@njit(cache=True)
def sphere_box_volume(xc, yc, zc, r, lo, hi, glx, glw):
    """Exact volume [m^3] of the sphere (xc, yc, zc, r) inside the box [lo, hi]."""
    x0, x1 = lo[0] - xc, hi[0] - xc
    y0, y1 = lo[1] - yc, hi[1] - yc
    if x1 <= -r or x0 >= r or y1 <= -r or y0 >= r or hi[2] <= zc - r or lo[2] >= zc + r:
        return 0.0
    if x0 <= -r and x1 >= r and y0 <= -r and y1 >= r:
        return slab_volume(zc, r, lo[2], hi[2])
    # z = zc - r cos t, t in [t0, t1]
    t0 = math.acos(min(1.0, max(-1.0, (zc - lo[2]) / r)))
    t1 = math.acos(min(1.0, max(-1.0, (zc - hi[2]) / r)))
    br = np.empty(20)
    nb = 0
    br[nb] = t0
    nb += 1
    br[nb] = t1
    nb += 1
    for e in (abs(x0), abs(x1), abs(y0), abs(y1),
              math.hypot(x0, y0), math.hypot(x0, y1), math.hypot(x1, y0), math.hypot(x1, y1)):
        if e < r:
            a = math.asin(e / r)
            for t in (a, math.pi - a):
                if t0 < t < t1:
                    br[nb] = t
                    nb += 1
    sort_prefix(br, nb)
    bs = br
    vol = 0.0
    for k in range(nb - 1):
        a, b = bs[k], bs[k + 1]
        if b <= a:
            continue
        # t = a + (b - a) w(s), w = s^2 (3 - 2 s): the integrand's (t - a)^(3/2) end
        # singularities (a circle passing an edge) become smooth in s
        s = 0.0
        for q in range(glx.shape[0]):
            u = 0.5 * (glx[q] + 1.0)
            t = a + (b - a) * u * u * (3.0 - 2.0 * u)
            st = math.sin(t)
            s += glw[q] * 3.0 * u * (1.0 - u) * disk_rect_area(r * st, x0, x1, y0, y1) * r * st
        vol += (b - a) * s
    return vol


@njit(cache=True)
def solid_volume(centres, radii, lo, hi, lx, ly, periodic, glx, glw):
    """Total grain volume [m^3] inside the box [lo, hi]; periodic images laterally if asked."""
    tot = 0.0
    for i in range(radii.shape[0]):
        r = radii[i]
        if centres[i, 2] + r <= lo[2] or centres[i, 2] - r >= hi[2]:
            continue
        if periodic:
            for sx in (-lx, 0.0, lx):
                for sy in (-ly, 0.0, ly):
                    tot += sphere_box_volume(centres[i, 0] + sx, centres[i, 1] + sy,
                                             centres[i, 2], r, lo, hi, glx, glw)
        else:
            tot += sphere_box_volume(centres[i, 0], centres[i, 1], centres[i, 2], r, lo, hi,
                                     glx, glw)
    return tot


@njit(cache=True)
def z_profile(zc, radii, edges):
    """Grain volume [m^3] in each horizontal slab [edges[k], edges[k+1]] (full lateral)."""
    nb = edges.shape[0] - 1
    out = np.zeros(nb)
    dz = edges[1] - edges[0]
    for i in range(radii.shape[0]):
        r = radii[i]
        k0 = max(0, int((zc[i] - r - edges[0]) // dz))
        k1 = min(nb - 1, int((zc[i] + r - edges[0]) // dz))
        for k in range(k0, k1 + 1):
            out[k] += slab_volume(zc[i], r, edges[k], edges[k + 1])
    return out
