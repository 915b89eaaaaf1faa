"""Numba kernels of the gradient rule (one-sided links, :mod:`sedflow.lbm.gradient`): arrays and
scalars in, no I/O; called per block by the step and moment kernels of
:mod:`sedflow.lbm._kernels` (``walls`` tuple entries 15 .. 26: ``rptr, rj, rlptr, rwa, rwb, rw,
rk, rnv, rnu, sptr, sj, beta``).  The velocity store of the second nodes follows the ``19 n``
populations in ``ff``: half A at ``19 n`` (written by odd steps), half B at ``19 n + 3 S`` (even
steps).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ._block import _FM, B


@njit(cache=True, inline="always", fastmath=_FM)
def _grad_in(buf, b, walls, ff, rd):  # pragma: no cover - compiled
    """Incoming, block ``b``: the slot of every gradient link (holding ``V``) gets the second
    node's part ``(beta / omega+) 3 w a1 c_q . u(x + c_q)`` (``rnv``), read from the store half
    at ``rd``.  One flat loop over the block's links (no per-node loop to mispredict)."""
    rptr = walls[15]
    rlptr = walls[17]
    rwa = walls[18]
    rk = walls[21]
    rnv = walls[22]
    urd = np.uint64(rd)
    for t in range(rlptr[rptr[b]], rlptr[rptr[b + 1]]):
        k = urd + np.uint64(3) * np.uint64(rk[t])
        buf[rwa[t]] += rnv[3 * t] * ff[k] + rnv[3 * t + 1] * ff[k + np.uint64(1)] + rnv[
            3 * t + 2] * ff[k + np.uint64(2)]


@njit(cache=True, inline="always", fastmath=_FM)
def _grad_implicit(buf, b, walls, ub):  # pragma: no cover - compiled
    """Block ``b``: the node part ``(beta / omega+) 3 w a0 c_q . u(x)`` (``rnu``) into the slot of
    every gradient link, ``u`` the node's solved velocity in ``ub``
    (:func:`sedflow.lbm._gap_kernels._gaps_pre`); the moment kernels' form of what
    :func:`_grad_capture` does in the step."""
    rptr = walls[15]
    rlptr = walls[17]
    rwa = walls[18]
    rnu = walls[23]
    mask = np.uint64(B - 1)
    bu, bu2 = np.uint64(B), np.uint64(2 * B)
    for t in range(rlptr[rptr[b]], rlptr[rptr[b + 1]]):
        a = np.uint64(rwa[t])
        j = a & mask
        buf[a] += rnu[3 * t] * ub[j] + rnu[3 * t + 1] * ub[bu + j] + rnu[3 * t + 2] * ub[bu2 + j]


@njit(cache=True, inline="always", fastmath=_FM)
def _grad_capture(buf, b, walls, ff, wr, ub, vtmp, rb):  # pragma: no cover - compiled
    """Pre-collision, block ``b`` (``ub`` and ``rb`` the velocities and density deviations of
    its nodes after every other rule, the node part of this one included in ``rb``:
    :func:`sedflow.lbm._gap_kernels._gaps_pre`): one flat pass over the block's gradient links
    adds the node part ``rnu . u`` to the slot (completing ``buf``) and puts
    ``V = f_q - beta n+_q`` into ``vtmp``; then the velocity of the block's second nodes goes
    into the store half at ``wr``.  A link's node is its slot offset ``q B + j`` modulo
    ``B``."""
    rptr = walls[15]
    rlptr = walls[17]
    rwa = walls[18]
    rwb = walls[19]
    rw = walls[20]
    rnu = walls[23]
    sptr = walls[24]
    sj = walls[25]
    op = walls[26][0]
    t0, t1 = rlptr[rptr[b]], rlptr[rptr[b + 1]]
    mask = np.uint64(B - 1)
    bu, bu2 = np.uint64(B), np.uint64(2 * B)
    for t in range(t0, t1):
        a = np.uint64(rwa[t])
        j = a & mask
        fq = buf[a] + (rnu[3 * t] * ub[j] + rnu[3 * t + 1] * ub[bu + j]
                       + rnu[3 * t + 2] * ub[bu2 + j])
        buf[a] = fq
        fd = buf[rwb[t]]
        vtmp[t - t0] = fq - op * (0.5 * (fq + fd) - rw[t] * rb[j])
    uwr = np.uint64(wr)
    for s in range(sptr[b], sptr[b + 1]):
        j = np.uint64(sj[s])
        k = uwr + np.uint64(3) * np.uint64(s)
        ff[k] = ub[j]
        ff[k + np.uint64(1)] = ub[bu + j]
        ff[k + np.uint64(2)] = ub[bu2 + j]


@njit(cache=True, inline="always")
def _grad_out(buf, b, walls, vtmp):  # pragma: no cover - compiled
    """Outgoing, block ``b`` (``buf`` AA-swapped post-collision): the bounce-back slot of every
    gradient link gets its ``V``."""
    rptr = walls[15]
    rlptr = walls[17]
    rwa = walls[18]
    t0 = rlptr[rptr[b]]
    for t in range(t0, rlptr[rptr[b + 1]]):
        buf[rwa[t]] = vtmp[t - t0]
