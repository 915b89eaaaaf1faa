"""Initial state of a flow run from a velocity guess (e.g. the solution of a coarser rung).

A run from rest spends most of its steps building the flow up; started from the equilibrium of a
velocity field close to the answer it only has to remove the difference.  The populations are
set to the linear (Stokes) equilibrium ``h_q = 3 w_q c_q . u`` with no density deviation, written
in the layout the step kernels expect before an even step (natural layout; the bounce-back slot
of an interpolated wall link holds ``P = f_q - kappa f_d``, that of an implicit gap link
``P = f_q - g c_q . u``; the slot of a sign-reversing plane
link holds the negative of its value, :mod:`sedflow.lbm._kernels`).  The steady state does not
depend on the start, so k is the same as from rest to within the stopping tolerance (tested).
"""

from __future__ import annotations

import numpy as np

from ._kernels import B
from .lattice import C, Q, W
from .links import DomainWalls

__all__ = ["node_velocity", "equilibrium_populations"]


def node_velocity(field, nodes, domain_shape, sample_shape, boundary, flow_axis) -> np.ndarray:
    """The sample-grid velocity ``field`` (3, nx, ny, nz) at the domain's pore ``nodes``, (3, n)
    in the field's dtype.  Mirrored copies of a doubled axis get the mirrored field: reflected,
    and reversed when the force is along that axis (the doubled flow's symmetry)."""
    field = np.asarray(field)
    if tuple(domain_shape) == tuple(sample_shape):  # no doubled axis, no wall layer
        return field.reshape(3, -1)[:, nodes]
    coords = list(np.unravel_index(np.asarray(nodes, np.int64), tuple(domain_shape)))
    flips = []
    for a in range(3):
        size = sample_shape[a]
        if boundary[a] == "mirror" and domain_shape[a] == 2 * size:
            copy = coords[a] >= size
            coords[a] = np.where(copy, 2 * size - 1 - coords[a], coords[a])
            # u(R x) = -R u(x) with the force along a (the other two components reverse),
            # u(R x) = R u(x) otherwise (component a reverses)
            comps = [b for b in range(3) if b != a] if a == flow_axis else [a]
            flips.append((copy, comps))
        else:
            coords[a] = np.minimum(coords[a], size - 1)  # appended wall layers hold no node
    u = field[(slice(None), *coords)]
    for copy, comps in flips:
        for c in comps:
            u[c, copy] = -u[c, copy]
    return u


def equilibrium_populations(u: np.ndarray, walls: DomainWalls, flow_axis: int,
                            dtype) -> np.ndarray:
    """Populations ``ff`` (19 n, ``dtype``) at the Stokes equilibrium of node velocities ``u``
    (3, n), ready for an even step."""
    n = u.shape[1]
    u = np.asarray(u, dtype=dtype)
    ff = np.zeros(Q * n + walls.store_size, dtype=dtype)
    cw = (3.0 * W[:, None] * C).astype(dtype)  # 3 w_q c_q, in the storage precision
    for q in range(Q):
        np.dot(cw[q], u, out=ff[q * n:(q + 1) * n])
    tup = walls.kernel_tuple(flow_axis)
    wptr, wa, wb, wkappa = tup[0], tup[1], tup[2], tup[3]
    if len(wa):
        block = np.repeat(np.arange(len(wptr) - 1), np.diff(wptr))
        base = block * B
        ia = (wa // B).astype(np.int64) * n + base + wa % B
        ib = (wb // B).astype(np.int64) * n + base + wb % B
        ff[ia] -= wkappa * ff[ib]
    gaps = getattr(walls, "gaps", None)
    if gaps is not None and len(gaps.gwa):
        gptr, gj, _, glptr, glmid, gwa, gcv, glimp = gaps.node_arrays()
        # implicit gap slots hold P = f_q - g c_q . u, the explicit ones f_q itself
        # (sedflow.lbm.gaps)
        gblock = np.repeat(np.arange(len(gptr) - 1), np.diff(gptr))
        gnode = gblock * B + gj.astype(np.int64)
        count = glmid - glptr[:-1]  # implicit links per gap node
        node = np.repeat(gnode, count)
        first = np.repeat(glptr[:-1] - (np.cumsum(count) - count), count)
        imp = np.arange(int(count.sum()), dtype=np.int64) + first  # their link indices
        q = (gwa[imp] // B).astype(np.int64)
        gu = (gcv.reshape(-1, 3)[imp] * u[:, node].T).sum(axis=1)  # g c_q . u
        ff[q * n + node] -= gu
        # the rest population gives it back when read (gap links; not the gradient rule's)
        back = imp < np.repeat(glimp, count)
        ff[:n] += np.bincount(node[back], weights=gu[back], minlength=n).astype(dtype)
    grad = getattr(walls, "grad", None)
    if grad is not None and grad.n_links:
        rptr, rj, rlptr, rwa, rk, sptr, sj = (grad.rptr, grad.rj, grad.rlptr, grad.rwa, grad.rk,
                                              grad.sptr, grad.sj)
        rnv = grad.second_coefficients(flow_axis)
        # gradient links: the store's half A holds the second nodes' velocities, the slot
        # V = f_q - (second node's part); the implicit part was taken off above
        sblock = np.repeat(np.arange(len(sptr) - 1), np.diff(sptr))
        snode = sblock * B + sj.astype(np.int64)
        ff[Q * n: Q * n + 3 * len(sj)] = u[:, snode].T.reshape(-1)
        rblock = np.repeat(np.arange(len(rptr) - 1), np.diff(rptr))
        rnode = np.repeat(rblock * B + rj.astype(np.int64), np.diff(rlptr))
        q = (rwa // B).astype(np.int64)
        ff[q * n + rnode] -= (rnv.reshape(-1, 3) * u[:, snode[rk]].T).sum(axis=1)
    optr, ooff = tup[4], tup[5]
    if len(ooff):
        block = np.repeat(np.arange(len(optr) - 1), np.diff(optr))
        io = (ooff // B).astype(np.int64) * n + block * B + ooff % B
        ff[io] = -ff[io]
    return ff
