"""Numba kernels of the parabolic gap rule (two-sided links, :mod:`sedflow.lbm.gaps`): arrays
and scalars in, no I/O; called per block by the step and moment kernels of
:mod:`sedflow.lbm._kernels` (read its module docstring for the buffer layout and the ``walls``
tuple: entries 8 .. 14 are ``gptr, gj, gmat, gmv, gbl, gwa, gcv``, the links per block and
class, :meth:`sedflow.lbm.gaps.GapLinks.kernel_arrays`).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ._block import _FM, B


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
def _block_rho_u(buf, m, hfx, hfy, hfz, rb, ub):  # pragma: no cover - compiled
    """Density deviations (``rb[j]``) and velocities ``sum_q c_q h_q + F/2`` (``ub[a B + j]``,
    component ``a``) of the ``m`` buffered nodes: constant strides, vectorised over the nodes,
    so cheaper than a per-node gather once a few nodes of the block need them."""
    # one loop with the sums written out: a nested loop over q here brought Numba's reference
    # counts back to the block level (about 0.4 us per block, with or without links)
    bu, bu2 = np.uint64(B), np.uint64(2 * B)
    h = buf
    for j in range(m):
        jj = np.uint64(j)
        ux, uy, uz = _buf_velocity(buf, jj, hfx, hfy, hfz)
        ub[jj] = ux
        ub[bu + jj] = uy
        ub[bu2 + jj] = uz
        rb[jj] = (h[jj] + h[B + jj] + h[2 * B + jj] + h[3 * B + jj] + h[4 * B + jj]
                  + h[5 * B + jj] + h[6 * B + jj] + h[7 * B + jj] + h[8 * B + jj]
                  + h[9 * B + jj] + h[10 * B + jj] + h[11 * B + jj] + h[12 * B + jj]
                  + h[13 * B + jj] + h[14 * B + jj] + h[15 * B + jj] + h[16 * B + jj]
                  + h[17 * B + jj] + h[18 * B + jj])


@njit(cache=True, inline="always", fastmath=_FM)
def _slot_add(buf, t0, t1, walls, ub, back):  # pragma: no cover - compiled
    """Slots of gap links ``t0 .. t1`` (any nodes of the block: the node is the slot's offset
    modulo ``B``): ``+= g c_q . u`` with the node's velocity from ``ub``; with ``back`` the
    node's rest population gives the mass back (the gap rule conserves mass node by node).
    The link arrays are taken from ``walls`` here, as in the other helpers."""
    gwa = walls[13]
    gcv = walls[14]
    mask = np.uint64(B - 1)
    bu, bu2 = np.uint64(B), np.uint64(2 * B)
    for t in range(t0, t1):
        a = np.uint64(gwa[t])
        j = a & mask
        d = gcv[3 * t] * ub[j] + gcv[3 * t + 1] * ub[bu + j] + gcv[3 * t + 2] * ub[bu2 + j]
        buf[a] += d
        if back:
            buf[j] -= d


@njit(cache=True, inline="always", fastmath=_FM)
def _gaps_pre(buf, b, m, walls, hfx, hfy, hfz, ub, rb):  # pragma: no cover - compiled
    """Incoming populations of the two-sided links of block ``b`` (``buf`` pre-collision, CLI,
    plane corrections and the gradient rule's second-node part done): ``f_q = ft_d + g c_q . u``
    on the implicit links, ``u = (I - G)^-1 U*``, and the rest population lowered by the sum of
    the corrections (:mod:`sedflow.lbm.gaps`).

    When the block has gap nodes, gradient nodes or second nodes of the gradient rule, ``ub``
    and ``rb`` get the velocities and density deviations of all its ``m`` nodes
    (:func:`_block_rho_u`): a solved node's velocity is ``u = U* + G u`` (also the velocity
    its explicit links need after the collision: momentum is conserved but for the force,
    ``sum_k c_k ft_k - F/2 = u``), and its density includes the implicit links without mass
    return, ``gmv . u``, which the gradient kernels add to the slots
    (:func:`sedflow.lbm._grad_kernels._grad_capture`); otherwise ``ub``, ``rb`` are untouched.
    The per-node part is the solve only; the links are applied in one flat loop per class, so
    that varying link counts per node do not cost a mispredicted branch per node."""
    # no early return and no packed tuple of arrays here: either defeats Numba's reference
    # count pruning in an inlined helper and costs about 0.3 us per block
    g0, g1 = walls[8][b], walls[8][b + 1]
    if g0 < g1 or walls[24][b] < walls[24][b + 1] or walls[15][b] < walls[15][b + 1]:
        _block_rho_u(buf, m, hfx, hfy, hfz, rb, ub)
    gj = walls[9]
    gmat = walls[10]
    gmv = walls[11]
    bu, bu2 = np.uint64(B), np.uint64(2 * B)
    for g in range(g0, g1):
        j = np.uint64(gj[g])
        sx, sy, sz = ub[j], ub[bu + j], ub[bu2 + j]
        mo = 6 * g
        ux = gmat[mo] * sx + gmat[mo + 3] * sy + gmat[mo + 4] * sz
        uy = gmat[mo + 3] * sx + gmat[mo + 1] * sy + gmat[mo + 5] * sz
        uz = gmat[mo + 4] * sx + gmat[mo + 5] * sy + gmat[mo + 2] * sz
        ub[j] = ux
        ub[bu + j] = uy
        ub[bu2 + j] = uz
        rb[j] += gmv[3 * g] * ux + gmv[3 * g + 1] * uy + gmv[3 * g + 2] * uz
    c = 2 * b
    _slot_add(buf, walls[12][c], walls[12][c + 1], walls, ub, True)


@njit(cache=True, inline="always", fastmath=_FM)
def _gaps_post(buf, b, walls, ub):  # pragma: no cover - compiled
    """Outgoing, block ``b`` (``buf`` AA-swapped post-collision, before :func:`_walls_post`):
    the explicit links add ``g c_q . u`` with the velocity of this step (``ub`` from
    :func:`_gaps_pre`; explicit part of the gap rule, :mod:`sedflow.lbm.gaps`)."""
    c = 2 * b
    _slot_add(buf, walls[12][c + 1], walls[12][c + 2], walls, ub, True)
