"""Pore-node indexing for the sparse D3Q19 solver: domain, neighbour tables, connectivity.

Everything here works on a uint8 void indicator ``alpha[ix, iy, iz]`` (1 pore, 0 grain).  The
persistent arrays scale with the number of pore nodes ``n``; the builders use box-sized temporaries
(uint8 domain, int32 index map, int32 labels) that are freed before the populations are
allocated.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from .._labels import merge_periodic
from .lattice import OPP, C, Q

__all__ = [
    "BOUNDARIES",
    "AXES",
    "prepare_domain",
    "pore_nodes",
    "pull_table",
    "aa_addresses",
    "percolating_mask",
    "interface_faces",
    "inscribed_radius_bound",
]

#: allowed per-axis domain treatments
BOUNDARIES = ("periodic", "mirror", "walls")
AXES = "xyz"


def prepare_domain(alpha: np.ndarray, boundary: tuple[str, str, str]) -> tuple[np.ndarray, str]:
    """Return the simulation domain (uint8, C order) and a sentence describing the treatment.

    ``boundary[a]`` is ``"periodic"`` (the image wraps onto itself along axis ``a``), ``"mirror"``
    (the image is concatenated with its mirror image along ``a``, doubling that axis, so the
    periodic domain has no jump at the wrap) or ``"walls"`` (one grain layer is appended along
    ``a``, so the sample is closed by solid walls at both ends of that axis).
    """
    dom = np.ascontiguousarray(alpha, dtype=np.uint8)
    notes = []
    for a, kind in enumerate(boundary):
        if kind == "periodic":
            notes.append(f"{AXES[a]}: periodic wrap of the image")
        elif kind == "mirror":
            dom = np.concatenate([dom, np.flip(dom, axis=a)], axis=a)
            notes.append(
                f"{AXES[a]}: image mirrored (domain doubled along {AXES[a]}, then periodic)"
            )
        elif kind == "walls":
            shape = list(dom.shape)
            shape[a] = 1
            dom = np.concatenate([dom, np.zeros(shape, dtype=np.uint8)], axis=a)
            notes.append(f"{AXES[a]}: closed by solid walls (one grain layer appended)")
        else:
            raise ValueError(f"boundary[{a}]={kind!r} is not one of {BOUNDARIES}")
    return np.ascontiguousarray(dom), "; ".join(notes)


def pore_nodes(domain: np.ndarray) -> np.ndarray:
    """Flat C-order indices of the pore voxels (int32 if the box allows, else int64)."""
    idx = np.flatnonzero(domain.reshape(-1))
    if domain.size < 2**31:
        idx = idx.astype(np.int32)
    return idx


@njit(cache=True, parallel=True)
def _build_table(index_map, nodes, nx, ny, nz, cvec, opp, q0, aa, out):  # pragma: no cover
    n = nodes.shape[0]
    nyz = ny * nz
    for i in prange(n):
        k = nodes[i]
        ix = k // nyz
        iy = (k // nz) % ny
        iz = k % nz
        for q in range(q0, 19):
            jx = (ix - cvec[q, 0]) % nx
            jy = (iy - cvec[q, 1]) % ny
            jz = (iz - cvec[q, 2]) % nz
            j = index_map[(jx * ny + jy) * nz + jz]
            if j >= 0:
                slot = opp[q] if aa else q
                node = j
            else:
                slot = q if aa else opp[q]
                node = i
            out[q - q0, i] = slot * n + node


def _table(domain: np.ndarray, nodes: np.ndarray, aa: bool) -> np.ndarray:
    n = len(nodes)
    itype = np.int32 if Q * n < 2**31 else np.int64
    index_map = np.full(domain.size, -1, dtype=itype)
    index_map[nodes] = np.arange(n, dtype=itype)
    q0 = 1 if aa else 0
    # the AA table is unsigned so that Numba indexes it without negative-index wraparound code
    out = np.empty((Q - q0, n), dtype=np.dtype(itype).str.replace("i", "u") if aa else itype)
    nx, ny, nz = domain.shape
    _build_table(index_map, nodes, nx, ny, nz, C, OPP, q0, aa, out)
    return out


def pull_table(domain: np.ndarray, nodes: np.ndarray) -> np.ndarray:
    """Pull table of shape (19, n): flat address ``s * n + j`` of the population that streams into
    population ``q`` of node ``i``.

    For a fluid upstream node ``j`` (at ``x_i - c_q``, periodic wrap on every axis of ``domain``)
    the entry is ``q * n + j``; for a link into a grain voxel it is ``opp(q) * n + i``, the node's
    own opposite population (halfway bounce-back).  int32 while ``19 n < 2**31``, else int64.
    """
    return _table(domain, nodes, aa=False)


def aa_addresses(domain: np.ndarray, nodes: np.ndarray) -> np.ndarray:
    """AA-pattern address table of shape (18, n) for ``q = 1..18`` (row ``q - 1``).

    Same links as :func:`pull_table` with the slot of every entry replaced by its opposite, because
    after an AA even step slot ``s`` holds the post-collision population ``opp(s)``: entry
    ``opp(q) * n + j`` for a fluid upstream node, ``q * n + i`` for a bounce-back link.
    uint32 while ``19 n < 2**31``, else uint64.
    """
    return _table(domain, nodes, aa=True)


def percolating_mask(alpha: np.ndarray, axis: int, periodic_axes) -> np.ndarray:
    """Boolean mask of the pore voxels in face-connected clusters that join the two faces normal
    to ``axis`` (``scipy.ndimage.label``, 6-connectivity; clusters are merged across the faces of
    ``periodic_axes`` other than ``axis``)."""
    from scipy import ndimage

    labels, nlab = ndimage.label(alpha.astype(bool))
    if nlab == 0:
        return np.zeros(alpha.shape, dtype=bool)
    others = [a for a in periodic_axes if a != axis]
    if others:
        periodic = tuple(a in periodic_axes for a in range(3))
        labels = merge_periodic(labels, nlab, others, 6, periodic)[labels]
    lo = np.unique(np.take(labels, 0, axis=axis))
    hi = np.unique(np.take(labels, -1, axis=axis))
    spanning = np.intersect1d(lo[lo > 0], hi[hi > 0])
    return np.isin(labels, spanning)


def interface_faces(domain: np.ndarray) -> int:
    """Number of pore-grain voxel faces of the periodic ``domain`` (wetted area in voxel faces)."""
    a = domain.astype(np.int8)
    return int(sum(np.count_nonzero(a != np.roll(a, 1, axis=ax)) for ax in range(3)))


@njit(cache=True)
def _line_distance(alpha, dist):  # pragma: no cover - compiled
    # along the last axis, periodic: distance (in voxels) from each pore voxel to the nearest grain
    n0, n1, n2 = alpha.shape
    big = 2**30
    for i in range(n0):
        for j in range(n1):
            last = -big
            for k in range(2 * n2):
                if alpha[i, j, k % n2] == 0:
                    last = k
                elif k >= n2:
                    d = k - last
                    if d < dist[i, j, k - n2]:
                        dist[i, j, k - n2] = d
            last = big
            for k in range(2 * n2 - 1, -1, -1):
                if alpha[i, j, k % n2] == 0:
                    last = k
                elif k < n2:
                    d = last - k
                    if d < dist[i, j, k]:
                        dist[i, j, k] = d


def inscribed_radius_bound(domain: np.ndarray) -> float:
    """Upper bound of the largest inscribed pore radius (voxels): max over pore voxels of the
    smallest of the three axis distances to a grain voxel, minus the half voxel of bounce-back.
    Capped at half the largest box side when a voxel sees no grain on any axis line."""
    dist = np.full(domain.shape, 2**30, dtype=np.int32)
    for a in range(3):
        _line_distance(np.moveaxis(domain, a, -1), np.moveaxis(dist, a, -1))
    pore = domain.astype(bool)
    if not pore.any():
        return 0.0
    r = float(dist[pore].max()) - 0.5
    return min(r, 0.5 * max(domain.shape))
