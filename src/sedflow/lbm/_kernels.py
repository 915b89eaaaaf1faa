"""Numba kernels of the D3Q19 TRT/BGK solver: arrays and scalars in, arrays out, no I/O.

Storage
-------
Populations are stored as deviations ``h_q = f_q - w_q`` in one flat array ``ff`` of length ``19 n``
(structure of arrays: population ``q`` of pore node ``i`` is ``ff[q * n + i]``), updated in place
with the AA pattern (Bailey et al. 2009):

* even step: every node reads its 19 populations from its own slots, collides, and writes the
  post-collision population ``opp(q)`` into slot ``q`` (no neighbour access);
* odd step: node ``i`` reads incoming population ``q`` from address ``aa[q - 1, i]`` and writes its
  post-collision population ``opp(q)`` back to the same address.  ``aa`` (int32 or int64, shape
  (18, n)) already encodes streaming, periodic wrap and halfway bounce-back
  (see :func:`sedflow.lbm.sparse.aa_addresses`).

Each node reads and writes exactly the addresses it owns in a step, so the update is race free and
needs one population array only.  After an odd step the layout is the natural one (slot ``q`` holds
the pre-collision population ``q``).

Interpolated walls (central linear interpolation, CLI; Ginzburg, Verhaeghe & d'Humieres 2008,
Commun. Comput. Phys. 3, 427).  For a wall link of node ``i`` whose population ``d`` leaves towards
a wall met at the fraction ``delta`` of the link, the population ``q = opp(d)`` entering ``i`` is

    f_q(i, t+1) = ft_d(i) + kappa [ft_d(i + c_q) - ft_q(i)],   kappa = (1 - 2 delta)/(1 + 2 delta)

(``ft`` post-collision, ``i + c_q`` the second fluid node).  In the AA pattern the halfway
bounce-back slot of the link (the address node ``i`` reads its incoming ``q`` from) holds
``ft_d(i)``, and the second node's ``ft_d(i + c_q)`` arrives as node ``i``'s own regular incoming
population ``d``.  So node ``i`` stores ``P = ft_d(i) - kappa ft_q(i)`` in the bounce-back slot
after its collision (:func:`_walls_post`) and, when it reads the slot at the next step, adds
``kappa f_d(i)`` (:func:`_walls_pre`): only addresses the node already owns are touched, the update
stays race free and in place.  The bounce-back slot of a wall link therefore holds ``P``, not
``f_q``: moments must add ``kappa f_d`` (:func:`velocity_stats`, :func:`velocity_field` do).  The
wall links of block ``b`` are ``wptr[b] <= l < wptr[b + 1]``, given by their offsets in the block
buffer, ``wa[l] = q B + j`` (incoming population ``q`` of the block's node ``j``) and
``wb[l] = opp(q) B + j`` (uint16: no index arithmetic in the kernels), and the coefficient
``wkappa[l]`` (storage precision): 8 bytes per link in float32.  With deviations ``h = f - w``
the rule is unchanged because ``w_d = w_q``.

Symmetry planes (a mirrored axis solved on the image alone, :func:`sedflow.lbm.sparse.plane_links`):
the address table already points a link that crosses a plane at its reflected partner; with the
force along that axis the partner's deviation enters with the opposite sign.  Each such slot is
written raw by one node and read by another, so the sign is applied on reading: in the even
step by the slot's owner (offsets ``nown`` of block ``b``: ``nown_ptr[b] <= l < nown_ptr[b +
1]``), in the odd step by the reader that gathers it (``nread``), before the wall correction.
Two-sided links (narrow gaps, :mod:`sedflow.lbm.gaps`): the slot holds the halfway value
``ft_d``; when the node reads its slots it adds ``g_l c_q . u`` with the node's implicit velocity
``u = (I - G)^-1 U*`` (:func:`_gaps_pre`, after the CLI and plane corrections, which ``U*``
includes).  Gap nodes of block ``b``: ``gptr[b] <= g < gptr[b + 1]``, offset ``gj[g]``, matrix
``gmat[6 g: 6 g + 6]``, ``gmv[3 g: 3 g + 3]`` its density change per unit velocity (the
gradient rule's node part); the block's implicit links at ``gbl[2 b] <= l < gbl[2 b + 1]``
(:func:`_gaps_pre`), its explicit ones at ``gbl[2 b + 1] <= l < gbl[2 b + 2]``
(:func:`_gaps_post`), slot ``gwa[l]`` (its node is the offset modulo ``B``), ``g c_q`` in
``gcv[3 l: 3 l + 3]``.
Gradient links (one-sided, ``link_scheme="gradient"``, :mod:`sedflow.lbm.gradient`): the
slot holds ``V = f_q - omega+ n+_q`` of the step before; on reading the second node's part is added
from the velocity store that follows the ``19 n`` populations in ``ff`` (:func:`_grad_in`); the
node's velocity is solved with the gap nodes' (:func:`_gaps_pre`); the node part and ``V`` are
computed in one pass before the collision (:func:`_grad_capture`), ``V`` stored after it
(:func:`_grad_out`).
The kernels take everything as one tuple ``walls = (wptr, wa, wb, wkappa, nown_ptr, nown,
nread_ptr, nread, gptr, gj, gmat, gmv, gbl, gwa, gcv, rptr, rj, rlptr, rwa, rk, rc1, rd1,
rc0, rlat, sptr, sj, beta)`` (all empty: halfway bounce-back, no planes;
:meth:`sedflow.lbm.links.DomainWalls.kernel_tuple`).

Collision: two-relaxation-time with rates ``omega_plus`` (viscosity) and ``omega_minus``; BGK is
``omega_minus == omega_plus``.  Forcing: Guo et al. (2002), its first-order (antisymmetric) part;
velocity ``u = sum_q c_q f_q + F / 2`` (incompressible equilibrium, rho0 = 1).
The equilibrium and the source are linear in ``u`` (Stokes flow: no inertia): the steady k does
not depend on the force, and a mirrored domain is exactly antisymmetric (symmetry planes).

The collision loop is unrolled for the lattice order of :mod:`sedflow.lbm.lattice` and works on a
block of ``B`` nodes copied to a thread-local buffer, so that LLVM sees constant strides and
vectorises the loop over nodes (unsigned indices avoid Numba's negative-index wraparound
code).  Arithmetic runs in the storage precision (float32 or float64).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .._threads import run_blocks
from ._block import _FM, B
from ._gap_kernels import _gaps_post, _gaps_pre
from ._grad_kernels import _grad_capture, _grad_implicit, _grad_in, _grad_out

__all__ = [
    "B",
    "step_even",
    "step_odd",
    "velocity_stats",
    "shift_mass",
    "make_constants",
]



def make_constants(omega_plus: float, omega_minus: float, force, dtype) -> tuple:
    """Return ``(cst, km)`` arrays (``dtype``) consumed by the step kernels.

    ``force`` is the body-force density (lattice units, 3 components).  ``km[q]`` is the Guo
    source of population ``q``: ``(1 - omega_minus / 2) 3 w_q c_q . F``, antisymmetric (the
    symmetric part of the source is second order in ``u F`` and dropped with the equilibrium's
    ``u u`` terms: Stokes flow).
    """
    from .lattice import C, W

    f = np.asarray(force, dtype=np.float64)
    op, om = float(omega_plus), float(omega_minus)
    gm = 1.0 - 0.5 * om
    cst = np.array(
        [0.5 * op, 0.5 * om, op, 0.5 * f[0], 0.5 * f[1], 0.5 * f[2], om * 3.0 * W[1],
         om * 3.0 * W[7], op * W[0], op * W[1], op * W[7]],
        dtype=dtype,
    )
    km = (gm * 3.0 * W * (C @ f)).astype(dtype)
    return cst, km


@njit(cache=True, fastmath=_FM)
def _collide_block(buf, m, cst, km):  # pragma: no cover - compiled
    """Collide ``m`` nodes held in ``buf`` (layout ``buf[q * B + j]``) and store them AA-swapped.

    TRT with the linear (Stokes) equilibrium ``h_eq = w_q (drho + 3 c_q . u)``: the even part of
    every opposite pair relaxes with ``omega_plus`` towards ``w_q drho``, the odd part with
    ``omega_minus`` towards ``3 w_q c_q . u``, plus the Guo source ``km``.
    """
    hp, hm, op = cst[0], cst[1], cst[2]
    hfx, hfy, hfz = cst[3], cst[4], cst[5]
    m1, m2, wp0, wp1, wp2 = cst[6], cst[7], cst[8], cst[9], cst[10]
    km1, km3, km5, km7, km9, km11, km13, km15, km17 = (
        km[1], km[3], km[5], km[7], km[9], km[11], km[13], km[15], km[17],
    )
    # buffer offsets as compile-time constants: constant strides let LLVM vectorise over nodes
    u0, u1, u2, u3, u4 = (np.uint64(0), np.uint64(B), np.uint64(2 * B), np.uint64(3 * B),
                          np.uint64(4 * B))
    u5, u6, u7, u8, u9 = (np.uint64(5 * B), np.uint64(6 * B), np.uint64(7 * B), np.uint64(8 * B),
                          np.uint64(9 * B))
    u10, u11, u12, u13, u14 = (np.uint64(10 * B), np.uint64(11 * B), np.uint64(12 * B),
                               np.uint64(13 * B), np.uint64(14 * B))
    u15, u16, u17, u18 = np.uint64(15 * B), np.uint64(16 * B), np.uint64(17 * B), np.uint64(18 * B)
    for j in range(m):
        jj = np.uint64(j)
        h0 = buf[u0 + jj]
        h1 = buf[u1 + jj]
        h2 = buf[u2 + jj]
        h3 = buf[u3 + jj]
        h4 = buf[u4 + jj]
        h5 = buf[u5 + jj]
        h6 = buf[u6 + jj]
        h7 = buf[u7 + jj]
        h8 = buf[u8 + jj]
        h9 = buf[u9 + jj]
        h10 = buf[u10 + jj]
        h11 = buf[u11 + jj]
        h12 = buf[u12 + jj]
        h13 = buf[u13 + jj]
        h14 = buf[u14 + jj]
        h15 = buf[u15 + jj]
        h16 = buf[u16 + jj]
        h17 = buf[u17 + jj]
        h18 = buf[u18 + jj]
        drho = (h0 + h1 + h2 + h3 + h4 + h5 + h6 + h7 + h8 + h9 + h10 + h11 + h12 + h13 + h14
                + h15 + h16 + h17 + h18)
        ux = (h1 + h7 + h9 + h11 + h13) - (h2 + h8 + h10 + h12 + h14) + hfx
        uy = (h3 + h7 + h10 + h15 + h17) - (h4 + h8 + h9 + h16 + h18) + hfy
        uz = (h5 + h11 + h14 + h15 + h18) - (h6 + h12 + h13 + h16 + h17) + hfz
        a1 = wp1 * drho
        a2 = wp2 * drho
        buf[u0 + jj] = h0 - op * h0 + wp0 * drho
        pp = hp * (h1 + h2) - a1
        mm = hm * (h1 - h2) - m1 * ux - km1
        buf[u1 + jj] = h2 - pp + mm
        buf[u2 + jj] = h1 - pp - mm
        pp = hp * (h3 + h4) - a1
        mm = hm * (h3 - h4) - m1 * uy - km3
        buf[u3 + jj] = h4 - pp + mm
        buf[u4 + jj] = h3 - pp - mm
        pp = hp * (h5 + h6) - a1
        mm = hm * (h5 - h6) - m1 * uz - km5
        buf[u5 + jj] = h6 - pp + mm
        buf[u6 + jj] = h5 - pp - mm
        pp = hp * (h7 + h8) - a2
        mm = hm * (h7 - h8) - m2 * (ux + uy) - km7
        buf[u7 + jj] = h8 - pp + mm
        buf[u8 + jj] = h7 - pp - mm
        pp = hp * (h9 + h10) - a2
        mm = hm * (h9 - h10) - m2 * (ux - uy) - km9
        buf[u9 + jj] = h10 - pp + mm
        buf[u10 + jj] = h9 - pp - mm
        pp = hp * (h11 + h12) - a2
        mm = hm * (h11 - h12) - m2 * (ux + uz) - km11
        buf[u11 + jj] = h12 - pp + mm
        buf[u12 + jj] = h11 - pp - mm
        pp = hp * (h13 + h14) - a2
        mm = hm * (h13 - h14) - m2 * (ux - uz) - km13
        buf[u13 + jj] = h14 - pp + mm
        buf[u14 + jj] = h13 - pp - mm
        pp = hp * (h15 + h16) - a2
        mm = hm * (h15 - h16) - m2 * (uy + uz) - km15
        buf[u15 + jj] = h16 - pp + mm
        buf[u16 + jj] = h15 - pp - mm
        pp = hp * (h17 + h18) - a2
        mm = hm * (h17 - h18) - m2 * (uy - uz) - km17
        buf[u17 + jj] = h18 - pp + mm
        buf[u18 + jj] = h17 - pp - mm


@njit(cache=True, inline="always")
def _opp(q):  # pragma: no cover - compiled
    # lattice order: opposite pairs (2p - 1, 2p)
    return q + 1 if q % 2 == 1 else q - 1


@njit(cache=True, inline="always", fastmath=_FM)
def _walls_pre(buf, b, walls):  # pragma: no cover - compiled
    """Incoming wall populations of block ``b``: ``f_q = P + kappa f_d`` (``buf``
    pre-collision; ``wa``/``wb`` are the buffer offsets ``q B + j`` / ``d B + j``)."""
    wptr = walls[0]
    wa = walls[1]
    wb = walls[2]
    wkappa = walls[3]
    for t in range(wptr[b], wptr[b + 1]):
        buf[wa[t]] += wkappa[t] * buf[wb[t]]


@njit(cache=True, inline="always", fastmath=_FM)
def _walls_post(buf, b, walls):  # pragma: no cover - compiled
    """Outgoing, block ``b``: ``P = ft_d - kappa ft_q`` into the bounce-back slot of every
    interpolated link (``buf`` AA-swapped: offset ``wa`` holds ft_d, ``wb`` holds ft_q)."""
    wptr = walls[0]
    wa = walls[1]
    wb = walls[2]
    wkappa = walls[3]
    for t in range(wptr[b], wptr[b + 1]):
        buf[wa[t]] -= wkappa[t] * buf[wb[t]]


@njit(cache=True, inline="always")
def _negate(buf, b, ptr, off):  # pragma: no cover - compiled
    """Reverse the sign of the buffered populations at offsets ``off[ptr[b]:ptr[b + 1]]``."""
    for t in range(ptr[b], ptr[b + 1]):
        buf[off[t]] = -buf[off[t]]


@njit(cache=True, nogil=True, fastmath=_FM)
def _even_blocks(ff, n, cst, km, walls, b0, b1):  # pragma: no cover - compiled
    """AA even step of blocks ``b0 .. b1``: local collision, post-collision populations stored in
    opposite slots."""
    buf = np.empty(19 * B, dtype=ff.dtype)
    vtmp = np.empty(18 * B, dtype=ff.dtype)  # V of the block's gradient links
    ub = np.empty(3 * B, dtype=ff.dtype)  # velocities of the block's nodes (gap rule, gradient)
    rb = np.empty(B, dtype=ff.dtype)  # density deviations of the block's nodes (gradient)
    rd = 19 * n  # gradient store: read half A (odd steps wrote it), write half B
    wr = rd + 3 * walls[25].shape[0]
    for b in range(b0, b1):
        i0 = b * B
        m = min(B, n - i0)
        for q in range(19):
            s = np.uint64(q * n + i0)
            o = np.uint64(q * B)
            for j in range(m):
                buf[o + np.uint64(j)] = ff[s + np.uint64(j)]
        _negate(buf, b, walls[4], walls[5])
        _walls_pre(buf, b, walls)
        _grad_in(buf, b, walls, ff, rd)
        _gaps_pre(buf, b, m, walls, cst[3], cst[4], cst[5], ub, rb)
        _grad_capture(buf, b, walls, ff, wr, ub, vtmp, rb)
        _collide_block(buf, m, cst, km)
        _gaps_post(buf, b, walls, ub)
        _walls_post(buf, b, walls)
        _grad_out(buf, b, walls, vtmp)
        for q in range(19):
            s = np.uint64(q * n + i0)
            o = np.uint64(q * B)
            for j in range(m):
                ff[s + np.uint64(j)] = buf[o + np.uint64(j)]


@njit(cache=True, inline="always")
def _gather(ff, aa, n, i0, m, buf):  # pragma: no cover - compiled
    """Load the incoming populations of nodes ``i0 .. i0 + m`` through the AA addresses."""
    u0 = np.uint64(i0)
    for j in range(m):
        buf[np.uint64(j)] = ff[u0 + np.uint64(j)]
    for q in range(1, 19):
        row = aa[q - 1]
        o = np.uint64(q * B)
        for j in range(m):
            buf[o + np.uint64(j)] = ff[row[u0 + np.uint64(j)]]


@njit(cache=True, nogil=True, fastmath=_FM)
def _odd_blocks(ff, aa, n, cst, km, walls, b0, b1):  # pragma: no cover - compiled
    """AA odd step of blocks ``b0 .. b1``: gather through the unsigned ``aa`` addresses,
    collide, scatter back."""
    buf = np.empty(19 * B, dtype=ff.dtype)
    vtmp = np.empty(18 * B, dtype=ff.dtype)  # V of the block's gradient links
    ub = np.empty(3 * B, dtype=ff.dtype)  # velocities of the block's nodes (gap rule, gradient)
    rb = np.empty(B, dtype=ff.dtype)  # density deviations of the block's nodes (gradient)
    wr = 19 * n  # gradient store: read half B (the even step wrote it), write half A
    rd = wr + 3 * walls[25].shape[0]
    for b in range(b0, b1):
        i0 = b * B
        m = min(B, n - i0)
        _gather(ff, aa, n, i0, m, buf)
        _negate(buf, b, walls[6], walls[7])
        _walls_pre(buf, b, walls)
        _grad_in(buf, b, walls, ff, rd)
        _gaps_pre(buf, b, m, walls, cst[3], cst[4], cst[5], ub, rb)
        _grad_capture(buf, b, walls, ff, wr, ub, vtmp, rb)
        _collide_block(buf, m, cst, km)
        _gaps_post(buf, b, walls, ub)
        _walls_post(buf, b, walls)
        _grad_out(buf, b, walls, vtmp)
        u0 = np.uint64(i0)
        for j in range(m):
            ff[u0 + np.uint64(j)] = buf[np.uint64(j)]
        for q in range(1, 19):
            row = aa[q - 1]
            o = np.uint64(q * B)
            for j in range(m):
                ff[row[u0 + np.uint64(j)]] = buf[o + np.uint64(j)]


@njit(cache=True, inline="always")
def _buf_moments(buf, j):  # pragma: no cover - compiled
    """Density deviation and first moment sum_q c_q h_q of buffered node ``j`` (float64)."""
    h = buf
    a = j
    rho = 0.0
    for q in range(19):
        rho += h[q * B + a]
    ux = (h[B + a] + h[7 * B + a] + h[9 * B + a] + h[11 * B + a] + h[13 * B + a]) - (
        h[2 * B + a] + h[8 * B + a] + h[10 * B + a] + h[12 * B + a] + h[14 * B + a]
    )
    uy = (h[3 * B + a] + h[7 * B + a] + h[10 * B + a] + h[15 * B + a] + h[17 * B + a]) - (
        h[4 * B + a] + h[8 * B + a] + h[9 * B + a] + h[16 * B + a] + h[18 * B + a]
    )
    uz = (h[5 * B + a] + h[11 * B + a] + h[14 * B + a] + h[15 * B + a] + h[18 * B + a]) - (
        h[6 * B + a] + h[12 * B + a] + h[13 * B + a] + h[16 * B + a] + h[17 * B + a]
    )
    return rho, ux, uy, uz


@njit(cache=True)
def _block_moments(buf, m, hfx, hfy, hfz, out):  # pragma: no cover - compiled
    """Add sum u (3), max |u|^2 and sum rho-deviation of ``m`` buffered nodes to ``out``."""
    for j in range(m):
        rho, ux, uy, uz = _buf_moments(buf, j)
        ux += hfx
        uy += hfy
        uz += hfz
        out[0] += ux
        out[1] += uy
        out[2] += uz
        u2 = ux * ux + uy * uy + uz * uz
        if not u2 <= out[3]:  # also catches NaN
            out[3] = u2
        out[4] += rho


@njit(cache=True, nogil=True)
def _stats_blocks(ff, aa, n, hfx, hfy, hfz, swapped, walls, part, b0, b1):  # pragma: no cover
    """Per-block moments of blocks ``b0 .. b1`` into ``part[b]`` (see :func:`velocity_stats`)."""
    buf = np.empty(19 * B)
    ub = np.empty(3 * B)
    rb = np.empty(B)
    rd = 19 * n + (3 * walls[25].shape[0] if swapped else 0)
    for b in range(b0, b1):
        i0 = b * B
        m = min(B, n - i0)
        if swapped:
            _gather(ff, aa, n, i0, m, buf)
            _negate(buf, b, walls[6], walls[7])
        else:
            for q in range(19):
                for j in range(m):
                    buf[q * B + j] = ff[q * n + i0 + j]
            _negate(buf, b, walls[4], walls[5])
        _walls_pre(buf, b, walls)
        _grad_in(buf, b, walls, ff, rd)
        _gaps_pre(buf, b, m, walls, hfx, hfy, hfz, ub, rb)
        _grad_implicit(buf, b, walls, ub)
        _block_moments(buf, m, hfx, hfy, hfz, part[b])


@njit(cache=True)
def _sum_parts(part):  # pragma: no cover - compiled
    out = np.zeros(5)
    for b in range(part.shape[0]):
        out[0] += part[b, 0]
        out[1] += part[b, 1]
        out[2] += part[b, 2]
        if not part[b, 3] <= out[3]:
            out[3] = part[b, 3]
        out[4] += part[b, 4]
    return out


@njit(cache=True, nogil=True)
def _shift_blocks(ff, n, w, s, walls, b0, b1):  # pragma: no cover - compiled
    for b in range(b0, b1):
        i0 = b * B
        m = min(B, n - i0)
        for q in range(19):
            d = w[q] * s
            for j in range(m):
                ff[q * n + i0 + j] -= d
        wptr, wa, wkappa = walls[0], walls[1], walls[3]
        for t in range(wptr[b], wptr[b + 1]):
            q = np.int64(wa[t]) // B
            j = np.int64(wa[t]) % B
            ff[q * n + b * B + j] += w[q] * s * wkappa[t]


# ----------------------------------------------------------------------------- entry points
# Serial ``nogil`` block-range kernels run on the threads of :mod:`sedflow.lbm._threads`:
# Numba's parfor lowering of the same loops took 5-6x longer to compile (28 s against 5 s for
# the even step, scripts/bench_coldstart.py) for the same machine code in the loop body.


def _nblk(n: int) -> int:
    return (n + B - 1) // B


def step_even(ff, n, cst, km, walls):
    """AA even step: local collision, post-collision populations stored in opposite slots."""
    run_blocks(_even_blocks, _nblk(n), ff, n, cst, km, walls)


def step_odd(ff, aa, n, cst, km, walls):
    """AA odd step: gather through the unsigned ``aa`` addresses, collide, scatter back."""
    run_blocks(_odd_blocks, _nblk(n), ff, aa, n, cst, km, walls)


def velocity_stats(ff, aa, n, hfx, hfy, hfz, swapped, walls):
    """Sum of the velocity over all nodes (3), max |u|^2 and the total density deviation.

    ``swapped`` False: natural layout (after an odd step); True: after an even step, the
    incoming populations are read through ``aa``.  Wall links are corrected (module docstring).
    Accumulated in float64 per block and summed in block order (independent of the threads).
    """
    part = np.zeros((_nblk(n), 5))
    run_blocks(_stats_blocks, _nblk(n), ff, aa, n, float(hfx), float(hfy), float(hfz),
               bool(swapped), walls, part)
    return _sum_parts(part)


def shift_mass(ff, n, w, s, walls):
    """Lower every population by ``s w_q`` (natural layout): a uniform density shift, invisible to
    the velocity with the incompressible equilibrium, that removes the mass drift of interpolated
    walls (not used with sign-reversing symmetry planes, which fix the density level).  The
    bounce-back slot of a wall link holds ``P = f_q - kappa f_d``, so it is lowered by
    ``s w_q (1 - kappa)`` to keep the shift uniform."""
    run_blocks(_shift_blocks, _nblk(n), ff, n, w, float(s), walls)
