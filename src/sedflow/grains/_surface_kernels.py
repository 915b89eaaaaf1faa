"""Numba kernel of the exact sphere surface area inside an axis-aligned box (no I/O).

Archimedes: on a sphere of radius ``r`` the area element is ``r dtheta dz``, so the area
inside the box is ``r * int L(z) dz`` with ``L(z)`` the angle of the circle of latitude ``z``
that lies inside the lateral rectangle; ``L`` is computed exactly from the circle's crossings
with the four sides, and the z integral by Gauss-Legendre between the heights where the
circle touches a side or passes a corner (where ``L`` has square-root kinks); accurate to
~1e-5 relative for spheres crossing a lateral side, exact for spheres cut only by
horizontal planes.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .._sphere_volumes import sort_prefix

TWO_PI = 2.0 * math.pi


@njit(cache=True)
def _arc_inside(cx, cy, rho, x0, x1, y0, y1):
    """Angle [rad] of the circle ``(cx, cy, rho)`` inside ``[x0, x1] x [y0, y1]``."""
    if cx - rho >= x0 and cx + rho <= x1 and cy - rho >= y0 and cy + rho <= y1:
        return TWO_PI
    ang = np.empty(10)
    n = 0
    ang[n] = 0.0
    n += 1
    ang[n] = TWO_PI
    n += 1
    for k in range(4):
        if k == 0:
            d = x0 - cx
        elif k == 1:
            d = x1 - cx
        elif k == 2:
            d = y0 - cy
        else:
            d = y1 - cy
        if abs(d) < rho:
            if k < 2:
                t = math.acos(d / rho)  # cos(t) = d / rho
                ang[n] = t
                ang[n + 1] = TWO_PI - t
            else:
                t = math.asin(d / rho)  # sin(t) = d / rho
                ang[n] = t if t >= 0.0 else t + TWO_PI
                ang[n + 1] = math.pi - t
            n += 2
    sort_prefix(ang, n)
    a = ang
    total = 0.0
    for i in range(n - 1):
        if a[i + 1] <= a[i]:
            continue
        m = 0.5 * (a[i] + a[i + 1])
        px = cx + rho * math.cos(m)
        py = cy + rho * math.sin(m)
        if x0 <= px <= x1 and y0 <= py <= y1:
            total += a[i + 1] - a[i]
    return total


@njit(cache=True)
def sphere_box_area(centres, radii, lo, hi, lx, ly, periodic, glx, glw):
    """Total area [m^2] of the spheres' surfaces inside the box ``lo <= x <= hi``.

    Overlaps between spheres are not removed (valid for non-overlapping spheres). With
    ``periodic`` the lateral images (shifts ``-L, 0, +L``) are included.
    """
    total = 0.0
    ns = 3 if periodic else 1
    for i in range(radii.shape[0]):
        r = radii[i]
        z0 = max(lo[2], centres[i, 2] - r)
        z1 = min(hi[2], centres[i, 2] + r)
        if z1 <= z0:
            continue
        for a in range(ns):
            sx = (a - 1) * lx if periodic else 0.0
            cx = centres[i, 0] + sx
            if cx + r <= lo[0] or cx - r >= hi[0]:
                continue
            for b in range(ns):
                sy = (b - 1) * ly if periodic else 0.0
                cy = centres[i, 1] + sy
                if cy + r <= lo[1] or cy - r >= hi[1]:
                    continue
                if cx - r >= lo[0] and cx + r <= hi[0] and cy - r >= lo[1] and \
                        cy + r <= hi[1]:
                    total += TWO_PI * r * (z1 - z0)
                    continue
                # L(z) has kinks where the circle touches a side or passes a corner:
                # integrate piecewise between them
                bp = np.empty(20)
                nb = 0
                bp[nb] = z0
                nb += 1
                bp[nb] = z1
                nb += 1
                for k in range(8):
                    if k < 4:
                        if k == 0:
                            d = lo[0] - cx
                        elif k == 1:
                            d = hi[0] - cx
                        elif k == 2:
                            d = lo[1] - cy
                        else:
                            d = hi[1] - cy
                        d2 = d * d
                    else:
                        ex = lo[0] - cx if k % 2 == 0 else hi[0] - cx
                        ey = lo[1] - cy if k < 6 else hi[1] - cy
                        d2 = ex * ex + ey * ey
                    if d2 < r * r:
                        w = math.sqrt(r * r - d2)
                        za = centres[i, 2] - w
                        zb = centres[i, 2] + w
                        if z0 < za < z1:
                            bp[nb] = za
                            nb += 1
                        if z0 < zb < z1:
                            bp[nb] = zb
                            nb += 1
                sort_prefix(bp, nb)
                zs = bp
                for m in range(nb - 1):
                    za = zs[m]
                    zb = zs[m + 1]
                    if zb <= za:
                        continue
                    acc = 0.0
                    for q in range(glx.shape[0]):
                        z = 0.5 * (za + zb) + 0.5 * (zb - za) * glx[q]
                        dz = z - centres[i, 2]
                        rho = math.sqrt(max(r * r - dz * dz, 0.0))
                        acc += glw[q] * _arc_inside(cx, cy, rho, lo[0], hi[0], lo[1], hi[1])
                    total += r * 0.5 * (zb - za) * acc
    return total
