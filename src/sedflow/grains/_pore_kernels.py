"""Numba kernels of the local thickness (arrays in, arrays out, no I/O)."""

from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True)
def maximal_ball_centres(rq):  # pragma: no cover - compiled
    """Flat indices of the voxels whose ball ``B(c, rq[c])`` no face-, edge- or corner-
    neighbour's ball contains (``rq[c'] - rq[c] >= |c - c'|``): only those can set a local
    thickness; ``rq = 0`` is no ball."""
    nx, ny, nz = rq.shape
    keep = np.zeros(rq.size, np.bool_)
    for i in range(nx):
        for j in range(ny):
            for k in range(nz):
                r = rq[i, j, k]
                if r <= 0.0:
                    continue
                inside = False
                for di in range(-1, 2):
                    for dj in range(-1, 2):
                        for dk in range(-1, 2):
                            a, b, c = i + di, j + dj, k + dk
                            if (di == 0 and dj == 0 and dk == 0) or a < 0 or b < 0 or c < 0 \
                                    or a >= nx or b >= ny or c >= nz:
                                continue
                            if rq[a, b, c] - r >= math.sqrt(di * di + dj * dj + dk * dk):
                                inside = True
                if not inside:
                    keep[(i * ny + j) * nz + k] = True
    return np.flatnonzero(keep)


@njit(cache=True)
def paint_balls(out, centres, rq):  # pragma: no cover - compiled
    """``out[x] = max(out[x], 2 r)`` for every voxel x with ``|x - c| < r = rq[c]``, for each
    flat centre ``c`` (the open ball: the distance to the nearest ball centre below r, as
    ``edt(not centres) < r``)."""
    nx, ny, nz = out.shape
    for t in range(centres.size):
        c = centres[t]
        ci = c // (ny * nz)
        cj = (c // nz) % ny
        ck = c % nz
        r = rq[ci, cj, ck]
        d = 2.0 * r
        w = int(math.ceil(r))
        r2 = r * r
        for i in range(max(0, ci - w), min(nx, ci + w + 1)):
            for j in range(max(0, cj - w), min(ny, cj + w + 1)):
                for k in range(max(0, ck - w), min(nz, ck + w + 1)):
                    s = (i - ci) ** 2 + (j - cj) ** 2 + (k - ck) ** 2
                    if s < r2 and out[i, j, k] < d:
                        out[i, j, k] = d
