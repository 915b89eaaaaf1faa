"""Wall links of the flow domain: the per-link data of interpolated bounce-back.

The flow stage receives the wall fractions of the *image* as plain arrays (``node``: flat voxel
index, ``direction``: D3Q19 direction towards the wall, ``q``: fraction of the link at which it
meets the wall; e.g. :class:`sedflow.grains.WallLinks`) and maps them onto the domain the solver
runs on (:func:`sedflow.lbm.sparse.prepare_domain`: mirrored copies, appended wall layers, pore
nodes of percolating clusters only).

A link keeps the interpolation when its second fluid node (one lattice vector away from the wall)
exists.  Otherwise (a gap narrower than about two voxels along that lattice line: the node has a
wall on both sides) it keeps halfway bounce-back (``gap_scheme="halfway"``, the default; counted
as a fallback) or gets the two-sided *parabolic gap* rule of :mod:`sedflow.lbm.gaps`
(``gap_scheme="parabolic"``).  With ``link_scheme="gradient"`` the links that have a second
node get the gradient rule of :mod:`sedflow.lbm.gradient` instead of CLI (except at nodes with
two-sided links under the parabolic gap rule; a second node across a symmetry plane is its
partner, the velocity reflected).  Links into pore voxels removed by the percolation filter
have no wall fraction and stay halfway (their wall is taken midway by a gap rule on the other side).

Tunnel links (``walls.tunnel``: a link between two pore nodes that passes through a grain,
:mod:`sedflow.grains.walls`) are closed here: their AA entries become bounce-back entries, at
both ends, and they take the wall rules like every other wall link.

The same record carries the links that cross a symmetry plane (a mirrored axis solved on the
image alone, :func:`sedflow.lbm.sparse.plane_links`) and turns them, per force direction, into
the sign-reversal offsets of the kernels.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import gaps as _gaps
from . import gradient as _grad
from ._kernels import B
from .lattice import OPP, REFL, Q

__all__ = ["DomainWalls", "domain_walls", "cli_kappa", "GAP_SCHEMES", "LINK_SCHEMES"]

LINK_SCHEMES = _grad.LINK_SCHEMES

#: treatments of a link with a wall on both sides of its node (no second fluid node)
GAP_SCHEMES = ("parabolic", "halfway")


def cli_kappa(q: np.ndarray) -> np.ndarray:
    """Central linear interpolation coefficient ``(1 - 2 q) / (1 + 2 q)`` (Ginzburg et al. 2008)."""
    q = np.asarray(q, dtype=np.float64)
    return (1.0 - 2.0 * q) / (1.0 + 2.0 * q)


@dataclass(frozen=True)
class DomainWalls:
    """Kernel arrays of the interpolated links and the counts reported in the result."""

    wptr: np.ndarray  # (nblk + 1,) int64: links of block b are wptr[b] .. wptr[b + 1]
    wa: np.ndarray  # (L,) uint16 buffer offset q B + j of the incoming population q off the wall
    wb: np.ndarray  # (L,) uint16 buffer offset opp(q) B + j of its partner
    wkappa: np.ndarray  # (L,) storage dtype, CLI coefficient
    n_boundary: int  # bounce-back links of the domain
    n_interpolated: int
    n_fallback_no_second_node: int
    n_fallback_no_distance: int
    n_tunnel: int = 0  # links closed by the wall data (pore to pore through a grain)
    planes: np.ndarray | None = None  # (P, 3) int64 rows (i, q, mask) of plane-crossing links
    aa: np.ndarray | None = None  # the address table (to find the owners of the plane slots)
    gaps: _gaps.GapLinks | None = None  # two-sided links (parabolic gap rule), per node
    grad: _grad.GradLinks | None = None  # one-sided links with the gradient rule, per node

    @property
    def n_grad(self) -> int:
        return 0 if self.grad is None else self.grad.n_links

    @property
    def store_size(self) -> int:
        """Entries the gradient rule appends to the population array (0 without it)."""
        return 0 if self.grad is None else self.grad.store_size

    @property
    def n_gap(self) -> int:
        return 0 if self.gaps is None else self.gaps.n_links

    def kernel_tuple(self, flow_axis: int | None = None) -> tuple:
        """The ``walls`` argument of the step kernels for a force along ``flow_axis`` (0, 1, 2):
        the sign-reversing plane links are those crossing an odd number of planes normal to the
        force (:func:`sedflow.lbm.sparse.plane_links`).  Built once per axis (the stepper, the
        initial state and the field exports of a run take the same tuple)."""
        cache = self.__dict__.setdefault("_kernel_tuples", {})
        key = None if flow_axis is None else int(flow_axis)
        if key not in cache:
            cache.clear()  # one axis at a time: a run solves its directions in turn
            cache[key] = self._build_kernel_tuple(key)
        return cache[key]

    def _build_kernel_tuple(self, flow_axis: int | None) -> tuple:
        nblk = len(self.wptr) - 1
        none = np.zeros(0, np.int64)
        own_slot, own_node, read_slot, read_node = none, none, none, none
        if flow_axis is not None and self.reverses_sign(flow_axis):
            rev = self._reversing(flow_axis)
            read_node, read_slot = self.planes[rev, 0], self.planes[rev, 1]
            n = self.aa.shape[1]
            entry = self.aa[read_slot - 1, read_node].astype(np.int64)
            own_slot, own_node = entry // n, entry % n
        g = self.gaps if self.gaps is not None else _gaps.GapLinks.empty(nblk, self.wkappa.dtype)
        r = self.grad if self.grad is not None else _grad.GradLinks.empty(nblk,
                                                                          self.wkappa.dtype)
        return (self.wptr, self.wa, self.wb, self.wkappa,
                *_block_offsets(own_slot, own_node, nblk),
                *_block_offsets(read_slot, read_node, nblk),
                *g.kernel_arrays(), *r.kernel_arrays(flow_axis))

    def _reversing(self, flow_axis: int) -> np.ndarray:
        """Mask of the plane links that cross an odd number of planes normal to the force."""
        if self.planes is None:
            return np.zeros(0, dtype=bool)
        return (self.planes[:, 2] >> int(flow_axis)) & 1 == 1

    def reverses_sign(self, flow_axis: int) -> bool:
        """True when some plane link reverses sign for this force direction (mass not conserved:
        the planes fix the density level)."""
        return bool(self._reversing(flow_axis).any())

    @property
    def n_fallback(self) -> int:
        return self.n_fallback_no_second_node + self.n_fallback_no_distance

    @property
    def mass_source(self) -> bool:
        """True when the wall rules do not conserve mass (the solver then removes the drift)."""
        return bool(self.n_interpolated or self.n_gap or self.n_grad)

    def counts(self) -> dict:
        return {
            "n_boundary_links": self.n_boundary,
            "n_interpolated_links": self.n_interpolated,
            "n_gap_links": self.n_gap,
            "n_gradient_links": self.n_grad,
            "n_fallback_links": self.n_fallback,
            "n_fallback_no_second_node": self.n_fallback_no_second_node,
            "n_fallback_no_distance": self.n_fallback_no_distance,
            "n_tunnel_links": self.n_tunnel,
        }


def _block_offsets(slot: np.ndarray, node: np.ndarray, nblk: int) -> tuple:
    """(ptr, offsets): buffer offsets ``slot B + node % B`` (uint16) grouped by block."""
    order = np.argsort(node, kind="stable")
    slot, node = slot[order], node[order]
    ptr = np.searchsorted(node, np.arange(nblk + 1) * B).astype(np.int64)
    return ptr, (slot * B + node % B).astype(np.uint16)


def _is_bounce_back(aa: np.ndarray, n: int, q: np.ndarray, i: np.ndarray,
                    plane_keys: np.ndarray) -> np.ndarray:
    """True where incoming ``q`` of node ``i`` comes off a wall: AA entry ``q * n + i`` (the
    node's own slot) and not a link normal to a symmetry plane (whose partner is also the node's
    own slot; ``plane_keys`` = ``q * n + i`` of the plane links, sorted)."""
    key = q.astype(np.int64) * n + i
    own = aa[q - 1, i].astype(np.int64) == key
    if len(plane_keys):
        own &= ~np.isin(key, plane_keys, assume_unique=False)
    return own


def _count_bounce_back(aa: np.ndarray, n: int, planes: np.ndarray) -> int:
    """Bounce-back links of the domain: own-slot AA entries that are not plane normals."""
    n_bb = 0
    own = np.arange(n, dtype=aa.dtype)
    for q in range(1, Q):
        own += n  # q * n + i, in the table's own dtype (no int64 copies of the rows)
        n_bb += int(np.count_nonzero(aa[q - 1] == own))
    if len(planes):
        normal = aa[planes[:, 1] - 1, planes[:, 0]].astype(np.int64) == (
            planes[:, 1] * n + planes[:, 0])
        n_bb -= int(np.count_nonzero(normal))
    return n_bb


def domain_walls(walls, image_shape, boundary, domain_shape, nodes, aa, dtype,
                 planes=None, gap_scheme: str = "halfway",
                 link_scheme: str = "cli", tau: float = 1.0,
                 magic: float = 3.0 / 16.0) -> DomainWalls:
    """Map the image's wall fractions onto the solver's domain.

    Parameters
    ----------
    walls : object with ``node``, ``direction``, ``q`` arrays (image links) or None
    image_shape : 3 ints, the sample image
    boundary : 3 of periodic / mirror / walls (as given to the solver)
    domain_shape : 3 ints, after :func:`~sedflow.lbm.sparse.prepare_domain`
    nodes : (n,) flat domain indices of the pore nodes
    aa : (18, n) AA address table; the entries of tunnel links (``walls.tunnel``: pore to
        pore through a grain) are turned into bounce-back entries in place
    dtype : storage precision of the coefficients
    planes : (P, 3) int64 or None
        Links across symmetry planes (:func:`sedflow.lbm.sparse.plane_links`); a mirrored axis
        whose domain is not doubled is solved between such planes.
    gap_scheme : one of :data:`GAP_SCHEMES`
        Rule of the links without a second fluid node (module docstring).
    link_scheme : one of :data:`LINK_SCHEMES`
        Rule of the links with a second fluid node: ``"cli"`` (central linear interpolation)
        or ``"gradient"`` (:mod:`sedflow.lbm.gradient`; a second node reached across symmetry
        planes is its partner, with the velocity reflected).
    tau : relaxation time of the run (the gradient rule's coefficients contain it)
    magic : the run's TRT magic parameter Lambda (the gap rule's coefficients contain it)
    """
    if gap_scheme not in GAP_SCHEMES:
        raise ValueError(f"gap_scheme={gap_scheme!r} is not one of "
                         f"{', '.join(map(repr, GAP_SCHEMES))}")
    if link_scheme not in LINK_SCHEMES:
        raise ValueError(f"link_scheme={link_scheme!r} is not one of "
                         f"{', '.join(map(repr, LINK_SCHEMES))}")
    n = len(nodes)
    nblk = (n + B - 1) // B
    planes = np.zeros((0, 3), np.int64) if planes is None else np.asarray(planes, np.int64)
    plane_order = np.argsort(planes[:, 1] * n + planes[:, 0], kind="stable")
    plane_keys = (planes[:, 1] * n + planes[:, 0])[plane_order]
    extra = dict(planes=planes, aa=aa)
    if walls is None or len(walls.node) == 0:
        n_bb = _count_bounce_back(aa, n, planes)
        empty = (np.zeros(nblk + 1, np.int64), np.zeros(0, np.uint16), np.zeros(0, np.uint16),
                 np.zeros(0, dtype))
        return DomainWalls(*empty, n_bb, 0, 0, 0 if walls is None else n_bb, **extra)
    wnode = np.asarray(walls.node, np.int64)
    d = np.asarray(walls.direction, np.int64)
    q = np.asarray(walls.q, np.float64)
    if np.any((d < 1) | (d >= Q)) or np.any(~(q > 0) | (q > 1)):
        raise ValueError("walls: directions must be 1..18 and q in (0, 1]")
    # the copies of the image in the domain: 2 per mirrored axis that is doubled
    doubled = [a for a, kind in enumerate(boundary)
               if kind == "mirror" and domain_shape[a] == 2 * image_shape[a]]
    same_grid = not doubled and tuple(domain_shape) == tuple(image_shape)
    # the image's flat indices are the domain's when no axis is doubled or padded
    copies = [(None if same_grid else np.stack(np.unravel_index(wnode, tuple(image_shape))),
               d)]
    for a in doubled:
        new = []
        for ci, cd in copies:
            m = ci.copy()
            m[a] = 2 * image_shape[a] - 1 - m[a]
            new.append((m, REFL[a, cd]))
        copies += new
    itype = np.int32 if n < 2**31 else np.int64
    index_map = np.full(int(np.prod(domain_shape)), -1, dtype=itype)
    index_map[nodes] = np.arange(n, dtype=itype)
    tun = getattr(walls, "tunnel", None)
    tun = np.zeros(len(q), bool) if tun is None else np.asarray(tun, bool)
    ii, dd, qq, tt = [], [], [], []
    for ci, cd in copies:
        flat = wnode if ci is None else np.ravel_multi_index(tuple(ci), tuple(domain_shape))
        node = index_map[flat]
        keep = node >= 0  # start voxel removed by the percolation filter
        ii.append(node[keep])
        dd.append(cd[keep])
        qq.append(q[keep])
        tt.append(tun[keep])
    i = np.concatenate(ii)
    dwall = np.concatenate(dd)
    qw = np.concatenate(qq)
    qin = OPP[dwall]  # the population that comes off the wall
    bounced = _is_bounce_back(aa, n, qin, i, plane_keys)
    # tunnel links (pore to pore through a grain): cut the lattice line, both ends are listed
    cut = ~bounced & np.concatenate(tt)
    aa[qin[cut] - 1, i[cut]] = (qin[cut].astype(np.int64) * n + i[cut]).astype(aa.dtype)
    n_tunnel = int(np.count_nonzero(cut))
    bounced |= cut
    if not np.all(bounced):
        bad = int(np.count_nonzero(~bounced))
        raise ValueError(f"walls: {bad} wall links end in a pore node of the domain: the wall "
                         "fractions were computed for another image or face treatment")
    n_bb = _count_bounce_back(aa, n, planes)
    # the second fluid node x_i - c_d must exist (its population d streams into i)
    second = ~_is_bounce_back(aa, n, dwall, i, plane_keys)
    n_no_second = int(np.count_nonzero(~second))
    grad = None
    if link_scheme == "gradient":
        # the second node x + c_q: AA entry of population d is q n + j for a regular link
        entry = aa[dwall - 1, i].astype(np.int64)
        regular = second & (entry // n == qin)
        mask = np.zeros(len(i), np.int64)
        if len(plane_keys):
            # second node across symmetry planes: its partner, the velocity reflected
            # (GradLinks.kernel_arrays)
            key = dwall.astype(np.int64) * n + i
            pos = np.minimum(np.searchsorted(plane_keys, key), len(plane_keys) - 1)
            across = plane_keys[pos] == key
            mask[across] = planes[plane_order[pos[across]], 2]
            regular = (regular & ~across) | (second & across)
        if gap_scheme == "parabolic":
            # nodes with two-sided links keep CLI on their one-sided ones: the gradient rule
            # beside the parabolic gap rule diverged there (lbm.gradient, "Stability")
            regular &= ~np.isin(i, i[~second])
        if regular.any():
            grad = _grad.grad_links(i[regular], qin[regular], qw[regular],
                                    entry[regular] % n, nblk, dtype, tau,
                                    planes=mask[regular])
            second = second & ~regular
    gap_links = None
    if (gap_scheme == "parabolic" and n_no_second) or grad is not None:
        gapset = ~second if gap_scheme == "parabolic" else np.zeros(len(i), bool)
        if grad is not None:
            gapset &= ~regular
        gap_links = _gaps.gap_links(i[gapset], dwall[gapset], qw[gapset], nblk, dtype,
                                    extra=None if grad is None else grad.implicit,
                                    magic=magic)
        n_no_second -= gap_links.n_links
    i, qin, qw = i[second], qin[second], qw[second]
    order = np.lexsort((qin, i))
    i, qin, qw = i[order], qin[order], qw[order]
    kappa = cli_kappa(qw)
    wptr = np.searchsorted(i, np.arange(nblk + 1) * B).astype(np.int64)
    j = i % B
    return DomainWalls(
        wptr=wptr,
        wa=(qin * B + j).astype(np.uint16),
        wb=(OPP[qin] * B + j).astype(np.uint16),
        wkappa=kappa.astype(dtype),
        n_boundary=n_bb,
        n_interpolated=int(len(i)),
        n_fallback_no_second_node=n_no_second,
        n_tunnel=n_tunnel,
        n_fallback_no_distance=n_bb - int(len(i)) - n_no_second
        - (0 if gap_links is None else gap_links.n_links) - (0 if grad is None else grad.n_links),
        gaps=gap_links,
        grad=grad,
        **extra,
    )

