"""Two-sided wall links (narrow gaps): the parabolic gap rule and its per-node data.

A boundary link whose node has a wall on *both* sides along one lattice line (a gap narrower
than about two voxels, at every grain contact) has no second fluid node, so central linear
interpolation (CLI, :mod:`sedflow.lbm._kernels`) cannot be used there.  Every one-point
interpolation rule collapses to halfway bounce-back on such a link (with ``D = A - ft_q`` and
``E = B - ft_d`` the two walls' rules give ``D = kappa_a E`` and ``E = kappa_b D``, hence
``D = E = 0``), so the unknown populations are rebuilt from the node's own velocity instead.

The rule
--------
Node ``x``, population ``d`` leaves towards wall A met at the fraction ``delta_a`` of the link;
along the same line the opposite direction ``q = opp(d)`` meets wall B at ``delta_b`` (or, if that
solid has no wall fraction, the halfway point ``1/2``).  The velocity along the line,
``u(x + s c_d)``, vanishes at ``s = delta_a`` and ``s = -delta_b``; its lowest-order model through
the node value ``u(x)`` is the parabola ``u(s) = u(x) (delta_a - s)(delta_b + s) / (delta_a
delta_b)``.  The unknown incoming population is halfway bounce-back plus a closure,

    f_q(x, t+1) = ft_d(x, t) + g_l c_q . u(x),   g_l = 6 w_d phi_a     (c_q = -c_d),
    phi_a = 1 + (delta_a - delta_b) / (2 P) - (4/3) Lambda / P,   P = delta_a delta_b,

which at ``Lambda = 3/16`` is ``phi_a = (delta_a - 1/2)(delta_b + 1/2) / P``: halfway bounce-back
with a moving wall (Ladd 1994) at the parabola's halfway value ``u_w = phi_a u(x)``, as
bounce-back is exact for parabolic profiles at that Lambda (Ginzburg & Adler 1994).

The closure at any Lambda.  Along the line, the exact steady TRT solution for a quadratic
velocity and a linear pressure (``scripts/lbm_gradient_derivation.py`` checks it with sympy)
gives ``f_q = ft_d + X`` at the node with

    X = -2 a0 - a1 - 2 Lambda a2 - 2 Lambda- 3 w c_d . (F - grad p),

``a0 = 3 w c_d . u(x)``, ``a1`` and ``a2`` its first and second derivatives along ``c_d``.  The
parabola gives ``a1 = a0 (delta_a - delta_b) / P`` and ``a2 = -2 a0 / P``; in a slit crossed
normally the momentum balance ``F - grad p = -nu d2u/dn2`` (``nu = Lambda+ / 3``) turns the last
term into ``(2/3) Lambda a2``, hence ``X = -2 a0 phi_a``.  So the rule is exact for plane
Poiseuille flow in a grid-aligned slit of any width ``W = delta_a + delta_b`` that holds one
node (``W`` from 0 to 2, ``W < 1`` included), at every tau and every Lambda (written for 3/16
only before, it was exact there only: k of the mixture D plug at 4 voxels per R50 was -10.3 % /
+1.3 % / +6.0 % off its 10-voxel value at Lambda = 1/12 / 3/16 / 1/4, docs/lbm.md).  For any
smooth flow it is the quadratic interpolation of the velocity between the two wall points and
the node (error of order
``h^3 u'''``).  A slit inclined to the line (unit normal ``n``) needs ``(2/3) Lambda a2 /
(c_d . n)^2`` instead; with ``n`` fitted per node to its two-sided lines that made thin rotated
slits exact, but it diverged on the mixture D plug (docs/lbm.md, "Two-sided links"), so the
rule keeps ``(c_d . n)^2 = 1``.  It uses only the node's own data (its velocity and
post-collision populations) and the two wall fractions, in the spirit of the single-node and
local second-order schemes of Marson et al. (Phys. Rev. E 103, 053308, 2021) and Silva &
Ginzburg (Phil. Trans. R. Soc. A 378, 20190404, 2020); it is derived here, not taken from those
papers (tests/lbm/test_gaps.py checks it).

Mass: the corrections of one node add ``sum_l g_l c_q . u`` to its density, which is not zero
where a wall's links are not all gap links and ``u`` has a component along them (in the plane
slit it vanishes).  A mass source at the wall drives a spurious source-to-sink flow, so the
node's rest population is lowered by the same amount: the rule conserves mass node by node.
On the mixture D plug this lowers k by 1.4 / 0.8 / 0.3 % at 3 / 4 / 6 voxels per R50
(docs/lbm.md).

Which velocity: the steady state is the same for the velocity of the step before (explicit)
and of the same step (implicit), but the stability is not.  The choice is made per lattice line
(the link and its opposite): where ``phi_a + phi_b < 0`` (``delta_a delta_b < 4 Lambda / 3``,
1/4 at Lambda = 3/16: the pair is
a drag, ``phi = -24`` for a centred gap ``W = 0.2``) the explicit rule diverges, so both links
use the velocity of the same step, ``u = U* + sum_l c_q g_l c_q . u`` over those links (``U*``
the velocity with their slots still holding ``ft_d``), i.e. ``u = (I - G)^-1 U*`` with
``G = sum_l g_l c_q c_q^T``, which is negative semi-definite (each line contributes
``(g_a + g_b) c c^T < 0``), so ``I - G`` is never singular (inverted once here).  Where
``phi_a + phi_b > 0`` (walls beyond halfway on both sides, ``W`` near 2) the implicit rule
diverges (``I - G`` tends to singular), so both links are explicit: their slot gets
``ft_d + g_l c_q . u`` after the collision with the node's velocity of this step (equal to
``sum_k c_k ft_k - F/2``: the collision conserves momentum but for the force).  A split by the
sign of each ``g_l`` instead diverged on the mixture D plug (one side of a nearly touching line
has ``phi`` of order ``1 / delta``).  Measured in the one-node slit for ``delta_a, delta_b`` in
0.001 .. 1 and tau 0.51 .. 3: exact and stable everywhere (tests/lbm/test_gaps.py).  The steady
state of every term depends on Lambda only (moments and post-collision populations, as
bounce-back and CLI), so k does not depend on tau at fixed Lambda (spread < 1e-10 measured).

Storage (in place in the AA pattern, no extra population array): the bounce-back slot of a gap
link holds ``ft_d`` (plus the explicit part); when the node reads its slots it adds the
implicit part (:func:`sedflow.lbm._gap_kernels._gaps_pre` and ``_gaps_post``).  Per gap node:
its offset in the block, the 6 entries of ``(I - G)^-1`` and where its explicit links start;
per gap link: its slot offset and ``g_l`` (``g_l c_q`` for the CPU kernels, which take the
links re-sorted per block and class, :meth:`GapLinks.kernel_arrays`).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from ._kernels import B
from .lattice import OPP, C, Q, W

__all__ = ["GapLinks", "gap_links", "gap_phi"]


def gap_phi(delta_a, delta_b, magic=3.0 / 16.0) -> np.ndarray:
    """Velocity factor ``phi_a`` of the gap rule (module docstring, "The closure at any
    Lambda"): ``phi_a = 1 + (delta_a - delta_b) / (2 P) - (4/3) Lambda / P``, ``P = delta_a
    delta_b``; at ``Lambda = 3/16`` it is ``(delta_a - 1/2)(delta_b + 1/2) / P``, the
    parabola's value at the halfway point."""
    da = np.asarray(delta_a, np.float64)
    db = np.asarray(delta_b, np.float64)
    p = da * db
    return 1.0 + (da - db) / (2.0 * p) - (4.0 / 3.0) * float(magic) / p


@dataclass(frozen=True)
class GapLinks:
    """Kernel arrays of the two-sided links, grouped by node and block."""

    gptr: np.ndarray  # (nblk + 1,) int64: gap nodes of block b are gptr[b] .. gptr[b + 1]
    gj: np.ndarray  # (G,) uint16: the node's offset j in its block
    gmat: np.ndarray  # (6 G,) storage dtype: (I - G)^-1 as xx, yy, zz, xy, xz, yz per node
    glptr: np.ndarray  # (G + 1,) int64: links of gap node g are glptr[g] .. glptr[g + 1]
    glmid: np.ndarray  # (G,) int64: implicit links glptr[g] .. glmid[g], explicit the rest
    gwa: np.ndarray  # (L,) uint16: slot offset q B + j of the incoming population q
    gcoef: np.ndarray  # (L,) storage dtype: g_l = 6 w_d phi_a
    n_links: int  # two-sided links with the rule (those with phi = 0 included, not stored)
    glimp: np.ndarray | None = None  # (G,) int64: implicit links glimp[g] .. glmid[g] carry no
    # mass return (the implicit node-velocity part of the gradient rule, lbm.gradient); None:
    # every implicit link returns its mass (glimp == glmid)

    @classmethod
    def empty(cls, nblk: int, dtype) -> GapLinks:
        z = np.zeros(0, np.uint16)
        return cls(np.zeros(nblk + 1, np.int64), z, np.zeros(0, dtype), np.zeros(1, np.int64),
                   np.zeros(0, np.int64), z, np.zeros(0, dtype), 0, np.zeros(0, np.int64))

    @property
    def mass_end(self) -> np.ndarray:
        """(G,) int64: the implicit links with mass return are ``glptr[g] .. mass_end[g]``."""
        return self.glmid if self.glimp is None else self.glimp

    @functools.cached_property
    def gcv(self) -> np.ndarray:
        """(3 L,) storage dtype: ``g_l c_q`` per link, from ``gcoef`` and the slot's population
        ``q = gwa // B`` (derived once: every kernel call of a run takes it)."""
        q = (self.gwa // B).astype(np.int64)
        return (self.gcoef[:, None] * C[q]).reshape(-1).astype(self.gcoef.dtype)

    def node_arrays(self) -> tuple:
        """Per node: ``(gptr, gj, gmat, glptr, glmid, gwa, gcv, mass_end)``, the links of gap
        node ``g`` at ``glptr[g] .. glptr[g + 1]`` (implicit with mass return, implicit without,
        explicit)."""
        return (self.gptr, self.gj, self.gmat, self.glptr, self.glmid, self.gwa, self.gcv,
                self.mass_end)

    @functools.cached_property
    def _block_links(self) -> tuple:
        """The CPU kernels' link lists: ``(gmv, gbl, gwa, gcv)``.  The implicit links with mass
        return (class 0) and the explicit ones (class 2) re-sorted by block, class, node and
        population, class 0 of block ``b`` at ``gbl[2 b] .. gbl[2 b + 1]``, class 2 at
        ``gbl[2 b + 1] .. gbl[2 b + 2]``; the implicit links without mass return (class 1,
        the gradient rule's node part) are left to the gradient kernels, which apply them
        with the same solved velocity; ``gmv[3 g: 3 g + 3]`` is their sum of ``g_l c_q`` per
        node, the density change per unit velocity."""
        nblk = len(self.gptr) - 1
        node = np.repeat(np.arange(len(self.gj), dtype=np.int64), np.diff(self.glptr))
        t = np.arange(len(self.gwa), dtype=np.int64)
        cls_ = np.where(t < self.mass_end[node], 0, np.where(t < self.glmid[node], 1, 2))
        gcv = self.gcv.reshape(-1, 3)
        one = cls_ == 1
        gmv = np.stack([np.bincount(node[one], gcv[one, a], minlength=len(self.gj))
                        for a in range(3)], axis=1).reshape(-1).astype(self.gcv.dtype)
        block = np.repeat(np.arange(nblk, dtype=np.int64), np.diff(self.gptr))[node]
        key = 2 * block + cls_ // 2
        keep = np.flatnonzero(~one)
        o = keep[np.argsort(key[keep], kind="stable")]  # within a class: by node, population
        gbl = np.searchsorted(key[o], np.arange(2 * nblk + 1)).astype(np.int64)
        return gmv, gbl, self.gwa[o], np.ascontiguousarray(gcv[o].reshape(-1))

    def kernel_arrays(self) -> tuple:
        """The CPU kernels' form: ``(gptr, gj, gmat, gmv, gbl, gwa, gcv)``, the nodes as in
        :meth:`node_arrays` and the links per block and class (:attr:`_block_links`: one flat
        loop per class, no per-node loop to mispredict,
        :func:`sedflow.lbm._gap_kernels._gaps_pre`), ``g_l c_q`` per link (:attr:`gcv`)."""
        return (self.gptr, self.gj, self.gmat, *self._block_links)

    def node_index(self) -> np.ndarray:
        """Block-relative node index ``b B + j`` of every stored gap node (int64)."""
        block = np.repeat(np.arange(len(self.gptr) - 1, dtype=np.int64), np.diff(self.gptr))
        return block * B + self.gj.astype(np.int64)


def gap_links(i, dwall, qw, nblk: int, dtype, extra=None,
              magic: float = 3.0 / 16.0) -> GapLinks:
    """Build the gap rule's arrays from the domain's two-sided wall links.

    Parameters
    ----------
    i, dwall, qw : (L,) arrays
        The wall links without a second fluid node: node, direction towards the wall, wall
        fraction.  The opposite link of such a link, if it has a fraction, is one of them too
        (its second node is this link's solid).
    nblk : number of node blocks of the kernels
    dtype : storage precision of the coefficients
    extra : (node, incoming population, coefficient) arrays or None
        Further implicit links without mass return: ``f_q += g c_q . u(x, t + 1)`` with the
        same per-node solve (the node-velocity part of :mod:`sedflow.lbm.gradient`).
    magic : TRT magic parameter Lambda of the run (in the rule's coefficient)
    """
    gi = np.asarray(i, np.int64)
    gd = np.asarray(dwall, np.int64)
    ga = np.asarray(qw, np.float64)
    keys = gi * Q + gd
    order = np.argsort(keys)
    sk = keys[order]
    want = gi * Q + OPP[gd]
    pos = np.minimum(np.searchsorted(sk, want), max(len(sk) - 1, 0))
    found = sk[pos] == want if len(sk) else np.zeros(0, bool)
    del keys, sk, want
    # the opposite solid has no wall fraction (appended wall layer, removed pore voxel): its
    # wall is where bounce-back puts it, midway
    gb = np.where(found, ga[order[pos]], 0.5)
    n_links = len(gi)
    phi_a = gap_phi(ga, gb, magic)
    coef = 6.0 * W[gd] * phi_a
    # a line (the link and its opposite) is a drag when g_a + g_b < 0 (delta_a delta_b <
    # 4 Lambda / 3, 1/4 at Lambda = 3/16): both links implicit; otherwise both explicit
    # (module docstring)
    explicit = phi_a + gap_phi(gb, ga, magic) > 0.0
    qin = OPP[gd]
    # phi = 0 (a wall exactly midway) is halfway bounce-back: nothing to store
    keep = coef != 0.0
    gi, qin, coef, explicit = gi[keep], qin[keep], coef[keep], explicit[keep]
    # per node: implicit gap links (class 0), implicit links without mass return (1), explicit
    # gap links (2)
    cls_ = np.where(explicit, 2, 0)
    if extra is not None and len(extra[0]):
        ei, eq, ec = (np.asarray(a) for a in extra)
        ek = ec != 0.0
        gi = np.concatenate([gi, ei[ek].astype(np.int64)])
        qin = np.concatenate([qin, eq[ek].astype(np.int64)])
        coef = np.concatenate([coef, ec[ek].astype(np.float64)])
        explicit = np.concatenate([explicit, np.zeros(int(ek.sum()), bool)])
        cls_ = np.concatenate([cls_, np.ones(int(ek.sum()), np.int64)])
    # per node, by class, by population: one sort of a combined key (the keys are unique)
    o = np.argsort((gi * 3 + cls_) * Q + qin)
    gi, qin, coef, explicit, cls_ = gi[o], qin[o], coef[o], explicit[o], cls_[o]
    nodes, slot = np.unique(gi, return_inverse=True)
    # implicit part: (I - G) u = U*, G = sum over implicit links of g c_q c_q^T per node
    imp = np.where(explicit, 0.0, coef)
    # G's entries xx, yy, zz, xy, xz, yz per node, then (I - G)^-1 in closed form (symmetric
    # 3 x 3: adjugate over determinant; I - G is positive definite, module docstring)
    gx, gy, gz, gxy, gxz, gyz = (
        np.bincount(slot, imp * C[qin, a] * C[qin, b], minlength=len(nodes))
        for a, b in ((0, 0), (1, 1), (2, 2), (0, 1), (0, 2), (1, 2)))
    axx, ayy, azz, axy, axz, ayz = 1.0 - gx, 1.0 - gy, 1.0 - gz, -gxy, -gxz, -gyz
    cxx = ayy * azz - ayz * ayz
    cyy = axx * azz - axz * axz
    czz = axx * ayy - axy * axy
    cxy = axz * ayz - axy * azz
    cxz = axy * ayz - axz * ayy
    cyz = axy * axz - axx * ayz
    det = axx * cxx + axy * cxy + axz * cxz
    gmat = (np.stack([cxx, cyy, czz, cxy, cxz, cyz], axis=1) / det[:, None]).reshape(-1)
    glptr = np.searchsorted(gi, nodes, side="left")
    # per node the implicit links come first: glmid[g] is the first explicit one
    glmid = glptr + np.bincount(slot, ~explicit, minlength=len(nodes)).astype(np.int64)
    glimp = glptr + np.bincount(slot, cls_ == 0, minlength=len(nodes)).astype(np.int64)
    return GapLinks(
        gptr=np.searchsorted(nodes, np.arange(nblk + 1) * B).astype(np.int64),
        gj=(nodes % B).astype(np.uint16),
        gmat=gmat.astype(dtype),
        glptr=np.append(glptr, len(gi)).astype(np.int64),
        glmid=glmid.astype(np.int64),
        gwa=(qin * B + gi % B).astype(np.uint16),
        gcoef=coef.astype(dtype),
        n_links=n_links,
        glimp=glimp.astype(np.int64),
    )
