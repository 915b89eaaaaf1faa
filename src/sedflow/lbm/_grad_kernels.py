"""Numba kernels of the gradient rule (one-sided links, :mod:`sedflow.lbm.gradient`): arrays and
scalars in, no I/O; called per block by the step and moment kernels of
:mod:`sedflow.lbm._kernels` (``walls`` tuple entries 16 .. 25: ``rptr, rj, rlptr, rwa, rwb, rw,
rk, rnv, sptr, sj``).  The velocity store of the second nodes follows the ``19 n`` populations in
``ff``: half A at ``19 n`` (written by odd steps), half B at ``19 n + 3 S`` (even steps).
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
    rptr = walls[16]
    rlptr = walls[18]
    rwa = walls[19]
    rk = walls[22]
    rnv = walls[23]
    urd = np.uint64(rd)
    for t in range(rlptr[rptr[b]], rlptr[rptr[b + 1]]):
        k = urd + np.uint64(3 * rk[t])
        buf[rwa[t]] += rnv[3 * t] * ff[k] + rnv[3 * t + 1] * ff[k + np.uint64(1)] + rnv[
            3 * t + 2] * ff[k + np.uint64(2)]


@njit(cache=True, inline="always", fastmath=_FM)
def _grad_capture(buf, b, m, walls, ff, wr, ub, vtmp, rb):  # pragma: no cover - compiled
    """Pre-collision, block ``b`` (``buf`` complete, ``ub`` its nodes' velocities from
    :func:`sedflow.lbm._gap_kernels._gaps_pre`): ``V = f_q - beta n+_q`` of every gradient link
    into ``vtmp``, and the velocity of the block's second nodes into the store half at ``wr``.
    The density deviations of the ``m`` nodes go to ``rb`` first (vectorised over the nodes);
    a link's node is its partner offset ``d B + j`` modulo ``B``."""
    rptr = walls[16]
    rlptr = walls[18]
    rwa = walls[19]
    rwb = walls[20]
    rw = walls[21]
    sptr = walls[24]
    sj = walls[25]
    op = walls[26][0]
    t0, t1 = rlptr[rptr[b]], rlptr[rptr[b + 1]]
    if t1 > t0:
        for j in range(m):
            rb[j] = buf[j]
        for q in range(1, 19):
            o = np.uint64(q * B)
            for j in range(m):
                rb[j] += buf[o + np.uint64(j)]
        mask = np.uint64(B - 1)
        for t in range(t0, t1):
            fq = buf[rwa[t]]
            fd = buf[rwb[t]]
            vtmp[t - t0] = fq - op * (0.5 * (fq + fd) - rw[t] * rb[np.uint64(rwb[t]) & mask])
    bu, bu2 = np.uint64(B), np.uint64(2 * B)
    uwr = np.uint64(wr)
    for s in range(sptr[b], sptr[b + 1]):
        j = np.uint64(sj[s])
        k = uwr + np.uint64(3 * s)
        ff[k] = ub[j]
        ff[k + np.uint64(1)] = ub[bu + j]
        ff[k + np.uint64(2)] = ub[bu2 + j]


@njit(cache=True, inline="always")
def _grad_out(buf, b, walls, vtmp):  # pragma: no cover - compiled
    """Outgoing, block ``b`` (``buf`` AA-swapped post-collision): the bounce-back slot of every
    gradient link gets its ``V``."""
    rptr = walls[16]
    rlptr = walls[18]
    rwa = walls[19]
    t0 = rlptr[rptr[b]]
    for t in range(t0, rlptr[rptr[b + 1]]):
        buf[rwa[t]] = vtmp[t - t0]
