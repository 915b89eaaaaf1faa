"""CUDA kernels (numba.cuda) of the D3Q19 TRT solver: the scheme of :mod:`._kernels` on a GPU.

Same storage and arithmetic as the CPU kernels (read their module docstring first): one flat
population array of deviations ``h_q = f_q - w_q`` (``ff[q * n + i]``, structure of arrays),
AA pattern in place, TRT with the linear (Stokes) equilibrium, Guo forcing, the same address
table ``aa`` (18, n), the same sign-reversing symmetry-plane slots and central-linear
interpolated walls, in the storage precision (float32 or float64).

Mapping onto the GPU: one thread per pore node, ``B`` (= the CPU block, 128) threads per
CUDA block. A thread copies its node's 19 populations into its own column ``j`` of a
shared-memory tile ``s[q * B + j]`` (coalesced loads: consecutive threads, consecutive nodes),
applies the plane signs and the wall corrections there, collides and writes back. Every thread
touches only its own column, so no barrier is needed in the step kernels.

Per-node link lists. The CPU kernels walk the wall links of a block in table order; every link
reads and writes slots of its own node only (``wa = q B + j``, ``wb = opp(q) B + j``), so the
order matters only among the links of one node. Here the links are regrouped by node (a CSR
``ptr[i] .. ptr[i + 1]``, stable in table order: :func:`sedflow.lbm.cuda.node_lists`; a list
with no link anywhere has ``ptr = [0]`` and costs no memory traffic) with
their population ``q`` (uint8) and coefficient ``kappa`` as separate arrays (structure of
arrays), and each thread walks its own: the same operations, in the same order, per node.

Two-sided links (the parabolic gap rule, :mod:`sedflow.lbm.gaps`): a per-node index ``gidx``
(length ``n + 1``, -1 for nodes without gap links; ``[-1]`` when the domain has none, skipped
without traffic) into the gap-node arrays of the CPU kernels (the matrix ``(I - G)^-1``, the
implicit links ``glptr[g] .. glmid[g]`` and the explicit ones ``glmid[g] .. glptr[g + 1]``,
their population ``q`` as uint8 and coefficient ``g_l``), walked per thread in the same order.

Mass return: the gap links ``glptr[g] .. glimp[g]`` give their mass back to the rest
population, ``glimp[g] .. glmid[g]`` (the gradient rule's node part) do not.

Gradient links (one-sided, ``link_scheme="gradient"``, :mod:`sedflow.lbm.gradient`): a
per-node index ``ridx`` into the gradient nodes' link lists ``rlptr[r] .. rlptr[r + 1]``
(population ``q`` as uint8, ``w_q``, store index ``rk``, coefficients ``rnv`` of the force
axis), and ``sidx``, the store index of every second node. The velocity store follows the
``19 n`` populations in ``ff`` as on the CPU (``ns`` second nodes, two halves of ``3 ns``:
the even step reads half A and writes half B, the odd step the reverse), so populations,
checkpoints and the velocity field are the same arrays on both devices. Per thread, in the
CPU's order: the slots get the second node's part (``grad_in``), the gap solve adds the node
part, ``V = f_q - beta n+_q`` goes to a thread-local array and the node's velocity to the
store if it is a second node, then the collision, and the slots get ``V`` back.

The reductions of the convergence check (sum of u, max |u|^2, total density deviation) run on
the device in float64 (block partial sums, then one block that sums the partials in a fixed
order): five numbers cross the bus per measurement.

The kernels are built per storage dtype by :func:`build` (a shared array needs its dtype at
compile time) and run unchanged under Numba's CUDA simulator (``NUMBA_ENABLE_CUDASIM=1``),
where the tests compare them with the CPU kernels.
"""

from __future__ import annotations

import functools

# module globals: the simulator swaps ``cuda`` there
from numba import cuda, float32, float64, uint32, uint64

from ._kernels import B

__all__ = ["B", "build"]

#: threads of the block that sums the block partials (the block size: one reduction code)
FINISH_THREADS = B


@functools.lru_cache(maxsize=8)
def build(dtype_name: str, gradient: bool = True, address_bytes: int = 4) -> dict:
    """Compile (lazily, on first launch) the kernels for ``"float32"`` or ``"float64"``.

    ``gradient``: with the gradient rule's code (False: its arguments are taken and ignored,
    so a run without gradient links keeps the kernels' size without it: the float32 even step
    72 registers against 80 and no thread-local array, ptxas 12.9 for sm_90).
    ``address_bytes``: the width of the address table's entries (4: uint32, 8: uint64).

    Returns a dict of kernels: ``even``, ``odd``, ``stats``, ``finish``, ``shift`` (the
    velocity field is computed on the host from the populations copied back once).
    """
    T = float32 if dtype_name == "float32" else float64
    GRAD = bool(gradient)  # a compile-time constant of the kernels
    AT = uint64 if address_bytes == 8 else uint32  # the address table's entries
    NB = B
    NQ = 19
    # shared-array shapes must be compile-time constants: closure values, not expressions
    TILE = NQ * NB
    NA = NQ - 1  # addresses per node in the odd step
    RED = 5 * NB

    @cuda.jit(device=True, inline=True)
    def opp(q):
        return q + 1 if q % 2 == 1 else q - 1

    @cuda.jit(device=True, inline=True)
    def negate(s, j, i, ptr, lq):
        if ptr.shape[0] == 1:  # no such link anywhere: no traffic (node_lists)
            return
        for t in range(ptr[i], ptr[i + 1]):
            o = int(lq[t]) * NB + j
            s[o] = -s[o]

    @cuda.jit(device=True, inline=True)
    def walls_pre(s, j, i, ptr, lq, lk):
        # incoming wall population f_q = P + kappa f_d (see _kernels._walls_pre)
        if ptr.shape[0] == 1:
            return
        for t in range(ptr[i], ptr[i + 1]):
            q = int(lq[t])
            s[uint32(q * NB + j)] += lk[t] * s[uint32(opp(q) * NB + j)]

    @cuda.jit(device=True, inline=True)
    def walls_post(s, j, i, ptr, lq, lk):
        # P = ft_d - kappa ft_q into the bounce-back slot (tile AA-swapped, _kernels._walls_post)
        if ptr.shape[0] == 1:
            return
        for t in range(ptr[i], ptr[i + 1]):
            q = int(lq[t])
            s[uint32(q * NB + j)] -= lk[t] * s[uint32(opp(q) * NB + j)]

    @cuda.jit(device=True, inline=True)
    def lattice_c(q):
        # c_q of the lattice order of lattice.py: pairs (2p - 1, 2p), the odd one positive
        p = (q + 1) // 2
        sg = T(1.0) if q % 2 == 1 else T(-1.0)  # storage precision: no float64 in float32
        cx = T(0.0)
        cy = T(0.0)
        cz = T(0.0)
        if p == 1 or p == 4 or p == 5 or p == 6 or p == 7:
            cx = sg
        if p == 2 or p == 4 or p == 8 or p == 9:
            cy = sg
        if p == 5:
            cy = -sg
        if p == 3 or p == 6 or p == 8:
            cz = sg
        if p == 7 or p == 9:
            cz = -sg
        return cx, cy, cz

    @cuda.jit(device=True, inline=True)
    def gap_apply(s, j, t0, t1, gq, gc, ux, uy, uz):
        # slot q += g c_q . u for links t0 .. t1; the rest population takes the mass back
        dm = T(0.0)
        for t in range(t0, t1):
            q = int(gq[t])
            cx, cy, cz = lattice_c(q)
            d = gc[t] * (cx * ux + cy * uy + cz * uz)
            s[uint32(q * NB + j)] += d
            dm += d
        s[j] -= dm

    @cuda.jit(device=True, inline=True)
    def slot_add(s, j, t0, t1, gq, gc, ux, uy, uz):
        # slot q += g c_q . u for links t0 .. t1, no mass return (_gap_kernels._slot_add)
        for t in range(t0, t1):
            q = int(gq[t])
            cx, cy, cz = lattice_c(q)
            s[uint32(q * NB + j)] += gc[t] * (cx * ux + cy * uy + cz * uz)

    @cuda.jit(device=True, inline=True)
    def entry(i, idx):
        # node i's entry in a per-node index (gap node, gradient node, store slot), -1 for
        # none; an index of length 1 is an absent table, read without traffic
        if idx.shape[0] == 1:
            return -1
        return idx[i]

    @cuda.jit(device=True, inline=True)
    def gaps_pre(s, j, g, gmat, glptr, glmid, glimp, gq, gc, hx, hy, hz):
        # implicit part, u = (I - G)^-1 U* (_gap_kernels._gaps_pre), for gap node g >= 0:
        # links glptr .. glimp with mass return, glimp .. glmid (the gradient rule's node
        # part) without; returns u, which is also the velocity of the explicit part after the
        # collision
        if g < 0:
            return T(0.0), T(0.0), T(0.0)
        drho, jx, jy, jz = density_momentum(s, j)
        sx = jx + hx
        sy = jy + hy
        sz = jz + hz
        m = 6 * g
        ux = gmat[m] * sx + gmat[m + 3] * sy + gmat[m + 4] * sz
        uy = gmat[m + 3] * sx + gmat[m + 1] * sy + gmat[m + 5] * sz
        uz = gmat[m + 4] * sx + gmat[m + 5] * sy + gmat[m + 2] * sz
        if GRAD:
            gap_apply(s, j, glptr[g], glimp[g], gq, gc, ux, uy, uz)
            slot_add(s, j, glimp[g], glmid[g], gq, gc, ux, uy, uz)
        else:  # every implicit link returns its mass (glimp == glmid)
            gap_apply(s, j, glptr[g], glmid[g], gq, gc, ux, uy, uz)
        return ux, uy, uz

    @cuda.jit(device=True, inline=True)
    def gaps_post(s, j, g, glptr, glmid, gq, gc, ux, uy, uz):
        # explicit part on the AA-swapped tile with the velocity from gaps_pre
        if g < 0:
            return
        gap_apply(s, j, glmid[g], glptr[g + 1], gq, gc, ux, uy, uz)

    @cuda.jit(device=True, inline=True)
    def grad_in(s, j, r, rlptr, rq, rk, rnv, ff, rd):
        # gradient links of gradient node r (-1: none): the slot (holding V) gets the second
        # node's part rnv . u(x + c_q) from the store half at rd (_grad_kernels._grad_in)
        if r < 0:
            return
        for t in range(rlptr[r], rlptr[r + 1]):
            k = rd + 3 * rk[t]
            s[at(int(rq[t]), j)] += rnv[3 * t] * ff[k] + rnv[3 * t + 1] * ff[k + 1] + rnv[
                3 * t + 2] * ff[k + 2]

    @cuda.jit(device=True, inline=True)
    def grad_capture(s, j, r, rlptr, rq, rw, beta, v):
        # V = f_q - beta n+_q of gradient node r's links into v, pre-collision
        # (_grad_kernels._grad_capture)
        if r < 0:
            return
        drho = s[j]
        for q in range(1, NQ):
            drho += s[uint32(q * NB + j)]
        op = beta[0]
        t0 = rlptr[r]
        for t in range(t0, rlptr[r + 1]):
            q = int(rq[t])
            fq = s[uint32(q * NB + j)]
            fd = s[uint32(opp(q) * NB + j)]
            v[t - t0] = fq - op * (T(0.5) * (fq + fd) - rw[t] * drho)

    @cuda.jit(device=True, inline=True)
    def grad_store(s, j, sn, g, ff, wr, ux, uy, uz, hx, hy, hz):
        # the velocity of second node sn (-1: none) into the store half at wr: the gap
        # solve's u at a gap node, else the tile's (all pre-collision corrections done)
        if sn < 0:
            return
        if g < 0:
            _, jx, jy, jz = density_momentum(s, j)
            ux = jx + hx
            uy = jy + hy
            uz = jz + hz
        k = wr + 3 * sn
        ff[k] = ux
        ff[k + 1] = uy
        ff[k + 2] = uz

    @cuda.jit(device=True, inline=True)
    def grad_out(s, j, r, rlptr, rq, v):
        # the bounce-back slot of every link of gradient node r gets its V (AA-swapped tile)
        if r < 0:
            return
        t0 = rlptr[r]
        for t in range(t0, rlptr[r + 1]):
            s[at(int(rq[t]), j)] = v[t - t0]

    @cuda.jit(device=True, inline=True)
    def pair(s, j, a, b, hp, hm, aw, mw, u, k):
        # TRT on the opposite pair (a, b = a + 1), stored AA-swapped (_kernels._collide_block)
        ha = s[uint32(a * NB + j)]
        hb = s[uint32(b * NB + j)]
        pp = hp * (ha + hb) - aw
        mm = hm * (ha - hb) - mw * u - k
        s[uint32(a * NB + j)] = hb - pp + mm
        s[uint32(b * NB + j)] = ha - pp - mm

    @cuda.jit(device=True, inline=True)
    def at(q, j):
        # tile offset of population q of column j, unsigned: no negative-index wrap-around
        # code (issue 23, item 3)
        return uint32(q * NB + j)

    @cuda.jit(device=True, inline=True)
    def density_momentum(s, j):
        # sum_q h_q and sum_q c_q h_q of the tile column j, in the tile's precision (lattice
        # order of lattice.py; the CPU kernels' sums, term for term)
        drho = s[j]
        for q in range(1, NQ):
            drho += s[uint32(q * NB + j)]
        h = s
        jx = (h[at(1, j)] + h[at(7, j)] + h[at(9, j)] + h[at(11, j)] + h[at(13, j)]) \
            - (h[at(2, j)] + h[at(8, j)] + h[at(10, j)] + h[at(12, j)] + h[at(14, j)])
        jy = (h[at(3, j)] + h[at(7, j)] + h[at(10, j)] + h[at(15, j)] + h[at(17, j)]) \
            - (h[at(4, j)] + h[at(8, j)] + h[at(9, j)] + h[at(16, j)] + h[at(18, j)])
        jz = (h[at(5, j)] + h[at(11, j)] + h[at(14, j)] + h[at(15, j)] + h[at(18, j)]) \
            - (h[at(6, j)] + h[at(12, j)] + h[at(13, j)] + h[at(16, j)] + h[at(17, j)])
        return drho, jx, jy, jz

    @cuda.jit(device=True, inline=True)
    def collide(s, j, cst, km):
        hp, hm, op = cst[0], cst[1], cst[2]
        m1, m2, wp0, wp1, wp2 = cst[6], cst[7], cst[8], cst[9], cst[10]
        drho, jx, jy, jz = density_momentum(s, j)
        ux = jx + cst[3]
        uy = jy + cst[4]
        uz = jz + cst[5]
        a1 = wp1 * drho
        a2 = wp2 * drho
        s[j] = s[j] - op * s[j] + wp0 * drho
        pair(s, j, 1, 2, hp, hm, a1, m1, ux, km[1])
        pair(s, j, 3, 4, hp, hm, a1, m1, uy, km[3])
        pair(s, j, 5, 6, hp, hm, a1, m1, uz, km[5])
        pair(s, j, 7, 8, hp, hm, a2, m2, ux + uy, km[7])
        pair(s, j, 9, 10, hp, hm, a2, m2, ux - uy, km[9])
        pair(s, j, 11, 12, hp, hm, a2, m2, ux + uz, km[11])
        pair(s, j, 13, 14, hp, hm, a2, m2, ux - uz, km[13])
        pair(s, j, 15, 16, hp, hm, a2, m2, uy + uz, km[15])
        pair(s, j, 17, 18, hp, hm, a2, m2, uy - uz, km[17])

    @cuda.jit(device=True, inline=True)
    def update(s, j, i, ff, cst, km, wptr, wq, wk, gidx, gmat, glptr, glmid, gq, gc, glimp,
               ridx, rlptr, rq, rw, rk, sidx, beta, rnv, rd, wr, sptr, sq):
        # the node's tile column from its incoming populations to its outgoing ones: every
        # wall rule in the order of the CPU block kernels (_kernels._even_blocks)
        negate(s, j, i, sptr, sq)
        walls_pre(s, j, i, wptr, wq, wk)
        r = entry(i, ridx) if GRAD else -1
        if GRAD:
            grad_in(s, j, r, rlptr, rq, rk, rnv, ff, rd)
        g = entry(i, gidx)
        ux, uy, uz = gaps_pre(s, j, g, gmat, glptr, glmid, glimp, gq, gc, cst[3], cst[4],
                              cst[5])
        if GRAD:
            v = cuda.local.array(18, T)
            grad_capture(s, j, r, rlptr, rq, rw, beta, v)
            grad_store(s, j, entry(i, sidx), g, ff, wr, ux, uy, uz, cst[3], cst[4], cst[5])
            collide(s, j, cst, km)
            gaps_post(s, j, g, glptr, glmid, gq, gc, ux, uy, uz)
            walls_post(s, j, i, wptr, wq, wk)
            grad_out(s, j, r, rlptr, rq, v)
        else:
            collide(s, j, cst, km)
            gaps_post(s, j, g, glptr, glmid, gq, gc, ux, uy, uz)
            walls_post(s, j, i, wptr, wq, wk)

    @cuda.jit
    def even(ff, n, cst, km, wptr, wq, wk, gidx, gmat, glptr, glmid, gq, gc, glimp, ridx,
             rlptr, rq, rw, rk, sidx, beta, rnv, ns, optr, oq):
        """AA even step: own slots in, collide, post-collision opp(q) into slot q. The
        gradient store: read half A (19 n), write half B (19 n + 3 ns)."""
        s = cuda.shared.array(TILE, T)
        j = cuda.threadIdx.x
        i = cuda.blockIdx.x * NB + j
        if i < n:
            for q in range(NQ):
                s[uint32(q * NB + j)] = ff[uint64(q * n + i)]
            update(s, j, i, ff, cst, km, wptr, wq, wk, gidx, gmat, glptr, glmid, gq, gc, glimp,
                   ridx, rlptr, rq, rw, rk, sidx, beta, rnv, NQ * n, NQ * n + 3 * ns, optr, oq)
            for q in range(NQ):
                ff[uint64(q * n + i)] = s[uint32(q * NB + j)]

    @cuda.jit
    def odd(ff, aa, n, cst, km, wptr, wq, wk, gidx, gmat, glptr, glmid, gq, gc, glimp, ridx,
            rlptr, rq, rw, rk, sidx, beta, rnv, ns, rptr, rqp):
        """AA odd step: gather through aa, collide, scatter back to the same addresses. The
        gradient store: read half B, write half A."""
        s = cuda.shared.array(TILE, T)
        j = cuda.threadIdx.x
        i = cuda.blockIdx.x * NB + j
        if i < n:
            # without the gradient rule the 18 addresses are kept from the gather, else
            # reloaded after each store (the compiler cannot rule out that ff and aa alias):
            # global loads 130 -> 114 at 72 / 80 registers alike; with the rule, keeping them
            # takes 80 -> 96 registers (scripts/cuda_compile_check.py; issue 23, item 1)
            adr = cuda.local.array(NA, AT)
            s[j] = ff[i]
            for q in range(1, NQ):
                adr[q - 1] = aa[uint32(q - 1), uint64(i)]
                s[uint32(q * NB + j)] = ff[adr[q - 1]]
            update(s, j, i, ff, cst, km, wptr, wq, wk, gidx, gmat, glptr, glmid, gq, gc, glimp,
                   ridx, rlptr, rq, rw, rk, sidx, beta, rnv, NQ * n + 3 * ns, NQ * n, rptr,
                   rqp)
            ff[i] = s[j]
            if GRAD:
                for q in range(1, NQ):
                    ff[aa[uint32(q - 1), uint64(i)]] = s[uint32(q * NB + j)]
            else:
                for q in range(1, NQ):
                    ff[adr[q - 1]] = s[uint32(q * NB + j)]

    @cuda.jit(device=True, inline=True)
    def moments(s, j, hf):
        rho, jx, jy, jz = density_momentum(s, j)
        return rho, jx + hf[0], jy + hf[1], jz + hf[2]

    @cuda.jit(device=True, inline=True)
    def block_reduce(red, j):
        """Tree reduction of ``red[k * NB + j]`` over the block into ``red[k * NB]``: sums for
        k = 0, 1, 2, 4, the maximum for k = 3. A NaN is carried by the sums; the maximum keeps
        one only when it comes from the upper half of a pair (``not b <= a`` is true for a NaN
        ``b``, false for a NaN ``a``), so a diverged state is flagged by the sums, not
        reliably by the maximum. Every thread calls it."""
        cuda.syncthreads()
        half = NB // 2
        while half > 0:
            if j < half:
                for k in (0, 1, 2, 4):
                    red[uint32(k * NB + j)] += red[uint32(k * NB + j + half)]
                b = red[uint32(3 * NB + j + half)]
                if not b <= red[uint32(3 * NB + j)]:
                    red[uint32(3 * NB + j)] = b
            cuda.syncthreads()
            half //= 2

    @cuda.jit
    def stats(ff, aa, n, hf, swapped, wptr, wq, wk, gidx, gmat, glptr, glmid, gq, gc, glimp,
              ridx, rlptr, rq, rw, rk, sidx, beta, rnv, ns, sptr, sq, part):
        """Block partials (sum u (3), max |u|^2, sum rho) of the current state into part[b].

        ``swapped``: after an even step (incoming populations through aa, plane signs of the
        readers ``sptr/sq``); else the natural layout (plane signs of the owners)."""
        s = cuda.shared.array(TILE, float64)
        red = cuda.shared.array(RED, float64)
        j = cuda.threadIdx.x
        i = cuda.blockIdx.x * NB + j
        for k in range(5):
            red[uint32(k * NB + j)] = 0.0
        if i < n:
            if swapped:
                s[j] = ff[i]
                for q in range(1, NQ):
                    s[uint32(q * NB + j)] = ff[aa[uint32(q - 1), uint64(i)]]
            else:
                for q in range(NQ):
                    s[uint32(q * NB + j)] = ff[uint64(q * n + i)]
            negate(s, j, i, sptr, sq)
            walls_pre(s, j, i, wptr, wq, wk)
            if GRAD:
                grad_in(s, j, entry(i, ridx), rlptr, rq, rk, rnv, ff,
                        NQ * n + (3 * ns if swapped else 0))
            gaps_pre(s, j, entry(i, gidx), gmat, glptr, glmid, glimp, gq, gc, hf[0], hf[1],
                     hf[2])
            rho, ux, uy, uz = moments(s, j, hf)
            red[j] = ux
            red[uint32(NB + j)] = uy
            red[uint32(2 * NB + j)] = uz
            red[uint32(3 * NB + j)] = ux * ux + uy * uy + uz * uz
            red[uint32(4 * NB + j)] = rho
        block_reduce(red, j)
        if j == 0:
            for k in range(5):
                part[cuda.blockIdx.x, k] = red[uint32(k * NB)]

    @cuda.jit
    def finish(part, nparts, out):
        """One block: the partials summed in a fixed order (independent of scheduling)."""
        red = cuda.shared.array(RED, float64)
        j = cuda.threadIdx.x
        acc0 = 0.0
        acc1 = 0.0
        acc2 = 0.0
        acc3 = 0.0
        acc4 = 0.0
        for b in range(j, nparts, NB):
            acc0 += part[b, 0]
            acc1 += part[b, 1]
            acc2 += part[b, 2]
            if not part[b, 3] <= acc3:
                acc3 = part[b, 3]
            acc4 += part[b, 4]
        red[j] = acc0
        red[uint32(NB + j)] = acc1
        red[uint32(2 * NB + j)] = acc2
        red[uint32(3 * NB + j)] = acc3
        red[uint32(4 * NB + j)] = acc4
        block_reduce(red, j)
        if j == 0:
            for k in range(5):
                out[k] = red[uint32(k * NB)]

    @cuda.jit
    def shift(ff, n, w, s, wptr, wq, wk):
        """Uniform density shift by ``s w_q`` (natural layout; _kernels.shift_mass)."""
        j = cuda.threadIdx.x
        i = cuda.blockIdx.x * NB + j
        if i < n:
            for q in range(NQ):
                ff[uint64(q * n + i)] -= w[q] * s
            if wptr.shape[0] == 1:
                return
            for t in range(wptr[i], wptr[i + 1]):
                q = int(wq[t])
                ff[uint64(q * n + i)] += w[q] * s * wk[t]

    return {"even": even, "odd": odd, "stats": stats, "finish": finish, "shift": shift}


def n_blocks(n: int) -> int:
    """CUDA blocks of ``B`` threads for ``n`` nodes."""
    return max(1, (int(n) + B - 1) // B)

