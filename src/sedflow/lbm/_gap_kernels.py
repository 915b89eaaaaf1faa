"""Numba kernels of the parabolic gap rule (two-sided links, :mod:`sedflow.lbm.gaps`): arrays
and scalars in, no I/O; called per block by the step and moment kernels of
:mod:`sedflow.lbm._kernels` (read its module docstring for the buffer layout and the ``walls``
tuple: entries 8 .. 15 are ``gptr, gj, gmat, glptr, glmid, gwa, gcv, glimp``).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ._block import _FM, B


@njit(cache=True, inline="always", fastmath=_FM)
def _gap_apply(buf, j, t0, t1, gwa, gcv, ux, uy, uz):  # pragma: no cover - compiled
    """Slots of gap links ``t0 .. t1``: ``+= g c_q . u`` (``gcv`` holds ``g c_q``); the node's
    rest population gives the mass back (the rule conserves mass node by node)."""
    dm = buf[j] - buf[j]  # zero in the buffer's precision
    for t in range(t0, t1):
        d = gcv[3 * t] * ux + gcv[3 * t + 1] * uy + gcv[3 * t + 2] * uz
        buf[gwa[t]] += d
        dm += d
    buf[j] -= dm



@njit(cache=True, inline="always", fastmath=_FM)
def _buf_velocity(h, j, hfx, hfy, hfz):  # pragma: no cover - compiled
    """Velocity ``sum_q c_q h_q + F/2`` of buffered node ``j`` (uint64 offset), in the
    buffer's precision."""
    ux = (h[B + j] + h[7 * B + j] + h[9 * B + j] + h[11 * B + j] + h[13 * B + j]) - (
        h[2 * B + j] + h[8 * B + j] + h[10 * B + j] + h[12 * B + j] + h[14 * B + j]) + hfx
    uy = (h[3 * B + j] + h[7 * B + j] + h[10 * B + j] + h[15 * B + j] + h[17 * B + j]) - (
        h[4 * B + j] + h[8 * B + j] + h[9 * B + j] + h[16 * B + j] + h[18 * B + j]) + hfy
    uz = (h[5 * B + j] + h[11 * B + j] + h[14 * B + j] + h[15 * B + j] + h[18 * B + j]) - (
        h[6 * B + j] + h[12 * B + j] + h[13 * B + j] + h[16 * B + j] + h[17 * B + j]) + hfz
    return ux, uy, uz


@njit(cache=True, inline="always", fastmath=_FM)
def _slot_add(buf, t0, t1, gwa, gcv, ux, uy, uz):  # pragma: no cover - compiled
    """Slots of links ``t0 .. t1``: ``+= g c_q . u`` without mass return."""
    for t in range(t0, t1):
        buf[gwa[t]] += gcv[3 * t] * ux + gcv[3 * t + 1] * uy + gcv[3 * t + 2] * uz


@njit(cache=True, inline="always", fastmath=_FM)
def _block_velocity(buf, m, hfx, hfy, hfz, ub):  # pragma: no cover - compiled
    """Velocities ``sum_q c_q h_q + F/2`` of the ``m`` buffered nodes into ``ub`` (``ub[a B +
    j]``, component ``a`` of node ``j``): constant strides, vectorised over the nodes, so
    cheaper than a per-node gather once a few nodes of the block need it."""
    bu, bu2 = np.uint64(B), np.uint64(2 * B)
    for j in range(m):
        jj = np.uint64(j)
        ux, uy, uz = _buf_velocity(buf, jj, hfx, hfy, hfz)
        ub[jj] = ux
        ub[bu + jj] = uy
        ub[bu2 + jj] = uz


@njit(cache=True, inline="always", fastmath=_FM)
def _gaps_pre(buf, b, m, walls, hfx, hfy, hfz, ug, ub):  # pragma: no cover - compiled
    """Incoming populations of the two-sided links of block ``b`` (``buf`` pre-collision, CLI
    and plane corrections done): ``f_q = ft_d + g c_q . u`` on the implicit links,
    ``u = (I - G)^-1 U*``, and the rest population lowered by the sum of the corrections
    (:mod:`sedflow.lbm.gaps`).  ``u`` of gap node ``g`` is left in ``ug[3 (g - gptr[b]):]``:
    it is also the velocity the explicit links need after the collision (momentum is
    conserved but for the force: sum_k c_k ft_k - F/2 = u).

    When the block has gap nodes or second nodes of the gradient rule, ``ub`` gets the
    velocities of all its ``m`` nodes after these corrections (:func:`_block_velocity`; a gap
    node's is ``u = U* + G u``); otherwise ``ub`` is untouched."""
    # no early return and no packed tuple of arrays here: either defeats Numba's reference
    # count pruning in an inlined helper and costs about 0.3 us per block
    g0, g1 = walls[8][b], walls[8][b + 1]
    if g0 < g1 or walls[24][b] < walls[24][b + 1]:
        _block_velocity(buf, m, hfx, hfy, hfz, ub)
    gj = walls[9]
    gmat = walls[10]
    glptr = walls[11]
    gwa = walls[13]
    gcv = walls[14]
    bu, bu2 = np.uint64(B), np.uint64(2 * B)
    for g in range(g0, g1):
        j = np.uint64(gj[g])
        sx, sy, sz = ub[j], ub[bu + j], ub[bu2 + j]
        mo = 6 * g
        ux = gmat[mo] * sx + gmat[mo + 3] * sy + gmat[mo + 4] * sz
        uy = gmat[mo + 3] * sx + gmat[mo + 1] * sy + gmat[mo + 5] * sz
        uz = gmat[mo + 4] * sx + gmat[mo + 5] * sy + gmat[mo + 2] * sz
        _gap_apply(buf, j, glptr[g], walls[15][g], gwa, gcv, ux, uy, uz)
        _slot_add(buf, walls[15][g], walls[12][g], gwa, gcv, ux, uy, uz)
        k = 3 * (g - g0)
        ug[k] = ux
        ug[k + 1] = uy
        ug[k + 2] = uz
        ub[j] = ux
        ub[bu + j] = uy
        ub[bu2 + j] = uz


@njit(cache=True, inline="always", fastmath=_FM)
def _gaps_post(buf, b, walls, ug):  # pragma: no cover - compiled
    """Outgoing, block ``b`` (``buf`` AA-swapped post-collision, before :func:`_walls_post`):
    the explicit links add ``g c_q . u`` with the velocity of this step (from
    :func:`_gaps_pre`; explicit part of the gap rule, :mod:`sedflow.lbm.gaps`)."""
    gptr = walls[8]
    gj = walls[9]
    glptr = walls[11]
    glmid = walls[12]
    gwa = walls[13]
    gcv = walls[14]
    g0 = gptr[b]
    for g in range(g0, gptr[b + 1]):
        k = 3 * (g - g0)
        _gap_apply(buf, np.uint64(gj[g]), glmid[g], glptr[g + 1], gwa, gcv, ug[k], ug[k + 1],
                   ug[k + 2])
