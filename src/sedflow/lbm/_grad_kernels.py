"""Numba kernels of the gradient rule (one-sided links, :mod:`sedflow.lbm.gradient`): arrays and
scalars in, no I/O; called per block by the step and moment kernels of
:mod:`sedflow.lbm._kernels` (``walls`` tuple entries 15 .. 26: ``rptr, rj, rlptr, rwa, rk, rc1,
rd1, rc0, rlat, sptr, sj, beta``: :meth:`sedflow.lbm.gradient.GradLinks.kernel_arrays`).  A
link's slot offset ``rwa = q B + j`` gives its population ``q`` and its node ``j``; ``c_q`` and
``w_q`` come from the lattice table ``rlat`` (4 entries per direction), ``opp(q)`` from the
lattice order (pairs ``2 p - 1, 2 p``).  The velocity store of the second nodes follows the ``19 n``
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
    node's part ``(beta / omega+) 3 w a1 c_q . u(x + c_q)`` (``rc1``, the direction ``rd1``
    carrying the plane signs), ``u`` read from the store half at ``rd``.  One flat loop over
    the block's links (no per-node loop to mispredict)."""
    rptr = walls[15]
    rlptr = walls[17]
    rwa = walls[18]
    rk = walls[19]
    rc1 = walls[20]
    rd1 = walls[21]
    lat = walls[23]
    urd = np.uint64(rd)
    for t in range(rlptr[rptr[b]], rlptr[rptr[b + 1]]):
        k = urd + np.uint64(3) * np.uint64(rk[t])
        r = np.uint64(4) * np.uint64(rd1[t])
        buf[rwa[t]] += rc1[t] * (lat[r] * ff[k] + lat[r + np.uint64(1)] * ff[k + np.uint64(1)]
                                 + lat[r + np.uint64(2)] * ff[k + np.uint64(2)])


@njit(cache=True, inline="always", fastmath=_FM)
def _grad_implicit(buf, b, walls, ub):  # pragma: no cover - compiled
    """Block ``b``: the node part ``(beta / omega+) 3 w a0 c_q . u(x)`` (``rc0``) into the slot
    of every gradient link, ``u`` the node's solved velocity in ``ub``
    (:func:`sedflow.lbm._gap_kernels._gaps_pre`); the moment kernels' form of what
    :func:`_grad_capture` does in the step."""
    rptr = walls[15]
    rlptr = walls[17]
    rwa = walls[18]
    rc0 = walls[22]
    lat = walls[23]
    mask = np.uint64(B - 1)
    bu, bu2 = np.uint64(B), np.uint64(2 * B)
    for t in range(rlptr[rptr[b]], rlptr[rptr[b + 1]]):
        a = np.uint64(rwa[t])
        j = a & mask
        r = np.uint64(4) * (a // np.uint64(B))
        buf[a] += rc0[t] * (lat[r] * ub[j] + lat[r + np.uint64(1)] * ub[bu + j]
                            + lat[r + np.uint64(2)] * ub[bu2 + j])


@njit(cache=True, inline="always", fastmath=_FM)
def _grad_capture(buf, b, walls, ff, wr, ub, vtmp, rb):  # pragma: no cover - compiled
    """Pre-collision, block ``b`` (``ub`` and ``rb`` the velocities and density deviations of
    its nodes after every other rule, the node part of this one included in ``rb``:
    :func:`sedflow.lbm._gap_kernels._gaps_pre`): one flat pass over the block's gradient links
    adds the node part ``rc0 c_q . u`` to the slot (completing ``buf``) and puts
    ``V = f_q - beta n+_q`` into ``vtmp``; then the velocity of the block's second nodes goes
    into the store half at ``wr``.  A link's node is its slot offset ``q B + j`` modulo
    ``B``."""
    rptr = walls[15]
    rlptr = walls[17]
    rwa = walls[18]
    rc0 = walls[22]
    lat = walls[23]
    sptr = walls[24]
    sj = walls[25]
    op = walls[26][0]
    t0, t1 = rlptr[rptr[b]], rlptr[rptr[b + 1]]
    mask = np.uint64(B - 1)
    one = np.uint64(1)
    bu, bu2 = np.uint64(B), np.uint64(2 * B)
    for t in range(t0, t1):
        a = np.uint64(rwa[t])
        j = a & mask
        q = a // np.uint64(B)
        r = np.uint64(4) * q
        fq = buf[a] + rc0[t] * (lat[r] * ub[j] + lat[r + one] * ub[bu + j]
                                + lat[r + np.uint64(2)] * ub[bu2 + j])
        buf[a] = fq
        fd = buf[(((q - one) ^ one) + one) * np.uint64(B) + j]  # opp(q) of the lattice order
        vtmp[t - t0] = fq - op * (0.5 * (fq + fd) - lat[r + np.uint64(3)] * rb[j])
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
