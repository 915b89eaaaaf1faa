"""Numba kernels that read the node moments of the populations with every wall rule applied
(arrays and scalars in, no I/O): the velocity field and the slice sums of the interior
permeability (:mod:`sedflow.lbm.interior`).  They use the step kernels' block helpers of
:mod:`sedflow.lbm._kernels` (same package)."""

from __future__ import annotations

import numpy as np
from numba import njit

from .._threads import run_blocks
from ._block import B
from ._gap_kernels import _gaps_pre
from ._grad_kernels import _grad_implicit, _grad_in
from ._kernels import _buf_moments, _nblk, _negate, _walls_pre

__all__ = ["velocity_field", "slice_profile"]


@njit(cache=True, inline="always")
def _load_completed(buf, ub, rb, ff, n, b, hfx, hfy, hfz, walls):  # pragma: no cover - compiled
    """Block ``b`` of the natural-layout populations into ``buf``, with every wall rule applied
    (the populations a collision would see): the moments of the nodes are then exact."""
    i0 = b * B
    m = min(B, n - i0)
    for q in range(19):
        for j in range(m):
            buf[q * B + j] = ff[q * n + i0 + j]
    _negate(buf, b, walls[4], walls[5])
    _walls_pre(buf, b, walls)
    _grad_in(buf, b, walls, ff, 19 * n)
    _gaps_pre(buf, b, m, walls, hfx, hfy, hfz, ub, rb)
    _grad_implicit(buf, b, walls, ub)
    return i0, m


@njit(cache=True, nogil=True)
def _field_blocks(ff, n, hfx, hfy, hfz, nodes, out, walls, b0, b1):  # pragma: no cover
    buf = np.empty(19 * B)
    ub = np.empty(3 * B)
    rb = np.empty(B)
    for b in range(b0, b1):
        i0, m = _load_completed(buf, ub, rb, ff, n, b, hfx, hfy, hfz, walls)
        for j in range(m):
            _, ux, uy, uz = _buf_moments(buf, j)
            k = nodes[i0 + j]
            out[0, k] = ux + hfx
            out[1, k] = uy + hfy
            out[2, k] = uz + hfz


@njit(cache=True, nogil=True)
def _profile_blocks(ff, n, hfx, hfy, hfz, nodes, stride, nslice, ax, acc, walls, b0,
                    b1):  # pragma: no cover - compiled
    """Per slice of axis ``ax`` (slice ``(node // stride) % nslice``): ``acc[0]`` += density
    deviation, ``acc[1]`` += velocity along ``ax``, ``acc[2]`` += 1 (serial: ``acc`` is shared)."""
    buf = np.empty(19 * B)
    ub = np.empty(3 * B)
    rb = np.empty(B)
    hf = (hfx, hfy, hfz)[ax]
    for b in range(b0, b1):
        i0, m = _load_completed(buf, ub, rb, ff, n, b, hfx, hfy, hfz, walls)
        for j in range(m):
            rho, ux, uy, uz = _buf_moments(buf, j)
            s = (nodes[i0 + j] // stride) % nslice
            acc[0, s] += rho
            acc[1, s] += (ux, uy, uz)[ax] + hf
            acc[2, s] += 1.0


def velocity_field(ff, n, hfx, hfy, hfz, nodes, out, walls):
    """Scatter the node velocities into ``out`` (float32, shape (3, nvox)) at flat ``nodes``
    (natural layout, wall links corrected)."""
    run_blocks(_field_blocks, _nblk(n), ff, n, float(hfx), float(hfy), float(hfz), nodes, out,
               walls)


def slice_profile(ff, n, hfx, hfy, hfz, nodes, shape, ax, walls) -> np.ndarray:
    """Sums over the slices normal to axis ``ax`` of the domain ``shape`` (natural layout, wall
    links corrected): ``(3, shape[ax])`` float64 rows density deviation, velocity along ``ax``
    and node count.  One serial pass (about one step's cost on one thread)."""
    stride = int(np.prod(shape[ax + 1:]))
    acc = np.zeros((3, int(shape[ax])))
    _profile_blocks(ff, n, float(hfx), float(hfy), float(hfz), nodes, stride, int(shape[ax]),
                    int(ax), acc, walls, 0, _nblk(n))
    return acc
