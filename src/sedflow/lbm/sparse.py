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
from .lattice import OPP, REFL, C, Q

__all__ = [
    "BOUNDARIES",
    "DEFAULT_BOUNDARY",
    "normalise_boundary",
    "AXES",
    "prepare_domain",
    "pore_nodes",
    "pull_table",
    "aa_addresses",
    "plane_links",
    "MIRROR_MODES",
    "percolating_mask",
    "interface_faces",
    "inscribed_radius_bound",
]

#: allowed per-axis domain treatments
BOUNDARIES = ("periodic", "mirror", "walls")
#: the solver's default: periodic sides, the flow axis z mirrored
DEFAULT_BOUNDARY = ("periodic", "periodic", "mirror")
#: how a mirrored axis is solved: on the image alone between symmetry planes, or doubled
MIRROR_MODES = ("half", "doubled")
AXES = "xyz"


def _check_choice(name, value, allowed):
    """``value`` if it is one of the strings ``allowed``, else a ValueError naming ``name``."""
    if not isinstance(value, str) or value not in allowed:
        raise ValueError(f"{name}={value!r} is not one of {', '.join(map(repr, allowed))}")
    return value


def normalise_boundary(boundary) -> tuple:
    """The per-axis boundary kinds ``(x, y, z)`` from the solver's ``boundary`` argument: None
    (the default, :data:`DEFAULT_BOUNDARY`), one kind for all axes, a 3-tuple or a dict of the
    axes to change (``{'z': 'mirror'}``); refuses anything else with the key and the value."""
    if boundary is None:
        return DEFAULT_BOUNDARY
    if isinstance(boundary, str):
        _check_choice("boundary", boundary, BOUNDARIES)
        return (boundary,) * 3
    if isinstance(boundary, dict):
        bad = set(boundary) - set("xyz")
        if bad:
            raise ValueError(f"boundary keys {sorted(bad)} are not axes; use 'x', 'y', 'z'")
        out = list(DEFAULT_BOUNDARY)
        for a, kind in boundary.items():
            out["xyz".index(a)] = _check_choice(f"boundary[{a!r}]", kind, BOUNDARIES)
        return tuple(out)
    if isinstance(boundary, (tuple, list)) and len(boundary) == 3:
        return tuple(
            _check_choice(f"boundary[{a!r}]", k, BOUNDARIES)
            for a, k in zip("xyz", boundary, strict=True)
        )
    raise ValueError(
        f"boundary={boundary!r} must be None, one of {BOUNDARIES}, a 3-tuple of them "
        "(x, y, z) or a dict such as {'z': 'mirror'}"
    )


def prepare_domain(
    alpha: np.ndarray, boundary: tuple[str, str, str], mirror: str = "doubled"
) -> tuple[np.ndarray, str]:
    """Return the simulation domain (uint8, C order) and a sentence describing the treatment.

    ``boundary[a]`` is ``"periodic"`` (the image wraps onto itself along axis ``a``), ``"mirror"``
    (the image followed by its mirror image along ``a``, made periodic, so that the domain has no
    jump at the wrap) or ``"walls"`` (one grain layer is appended along ``a``, so the sample is
    closed by solid walls at both ends of that axis).  ``mirror="doubled"`` stores the mirrored
    copy (the axis doubles); ``mirror="half"`` keeps the image only: the two faces normal to
    ``a`` are then symmetry planes of the doubled domain, handled by the address table
    (:func:`aa_addresses` with ``symmetric``) and :func:`plane_links`, for the same flow in half
    the nodes.
    """
    if mirror not in MIRROR_MODES:
        raise ValueError(f"mirror={mirror!r} is not one of {MIRROR_MODES}")
    dom = np.ascontiguousarray(alpha, dtype=np.uint8)
    notes = []
    for a, kind in enumerate(boundary):
        if kind == "periodic":
            notes.append(f"{AXES[a]}: periodic wrap of the image")
        elif kind == "mirror" and mirror == "half":
            notes.append(
                f"{AXES[a]}: image mirrored and made periodic, solved on the image alone "
                "(both faces are symmetry planes of the doubled domain)"
            )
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


@njit(cache=True, inline="always")
def _upstream(ix, iy, iz, q, nx, ny, nz, cvec, sym, refl):  # pragma: no cover - compiled
    """Upstream voxel of population ``q`` entering ``(ix, iy, iz)``: periodic wrap, or, across a
    symmetry plane (``sym[a]``), the mirror voxel's image, which is the node's own coordinate on
    that axis, with the population reflected on that axis.  Returns (jx, jy, jz, q', crossed
    axes as a bit mask)."""
    jx, jy, jz = ix - cvec[q, 0], iy - cvec[q, 1], iz - cvec[q, 2]
    qq, mask = q, 0
    if sym[0] and (jx < 0 or jx >= nx):
        jx, qq, mask = ix, refl[0, qq], mask | 1
    if sym[1] and (jy < 0 or jy >= ny):
        jy, qq, mask = iy, refl[1, qq], mask | 2
    if sym[2] and (jz < 0 or jz >= nz):
        jz, qq, mask = iz, refl[2, qq], mask | 4
    return jx % nx, jy % ny, jz % nz, qq, mask


@njit(cache=True, parallel=True)
def _build_table(index_map, nodes, nx, ny, nz, cvec, opp, q0, aa, sym, refl,
                 out):  # pragma: no cover - compiled
    n = nodes.shape[0]
    nyz = ny * nz
    for i in prange(n):
        k = nodes[i]
        ix = k // nyz
        iy = (k // nz) % ny
        iz = k % nz
        for q in range(q0, 19):
            jx, jy, jz, qq, _ = _upstream(ix, iy, iz, q, nx, ny, nz, cvec, sym, refl)
            j = index_map[(jx * ny + jy) * nz + jz]
            if j >= 0:
                slot = opp[qq] if aa else qq
                node = j
            else:
                slot = q if aa else opp[q]
                node = i
            out[q - q0, i] = slot * n + node


@njit(cache=True)
def _plane_links(index_map, nodes, cand, nx, ny, nz, cvec, sym, refl, out):  # pragma: no cover
    nyz = ny * nz
    m = 0
    for c in range(cand.shape[0]):
        i = cand[c]
        k = nodes[i]
        ix = k // nyz
        iy = (k // nz) % ny
        iz = k % nz
        for q in range(1, 19):
            jx, jy, jz, _, mask = _upstream(ix, iy, iz, q, nx, ny, nz, cvec, sym, refl)
            if mask and index_map[(jx * ny + jy) * nz + jz] >= 0:
                out[m, 0] = i
                out[m, 1] = q
                out[m, 2] = mask
                m += 1
    return m


def _index_map(domain: np.ndarray, nodes: np.ndarray, itype) -> np.ndarray:
    index_map = np.full(domain.size, -1, dtype=itype)
    index_map[nodes] = np.arange(len(nodes), dtype=itype)
    return index_map


def _symmetric(symmetric) -> np.ndarray:
    sym = np.zeros(3, dtype=np.int64)
    if symmetric is not None:
        sym[:] = [bool(v) for v in symmetric]
    return sym


def address_dtype(n: int) -> np.dtype:
    """Entry type of the AA address table of ``n`` pore nodes.  Entries are ``q n + i < 19 n``:
    uint32 while ``19 n < 2**32`` (n below 226 M nodes), else uint64.  Unsigned, so that Numba
    indexes with it without negative-index wrap-around code."""
    return np.dtype(np.uint32 if Q * int(n) < 2**32 else np.uint64)


def _table(domain: np.ndarray, nodes: np.ndarray, aa: bool, symmetric) -> np.ndarray:
    n = len(nodes)
    # the index map holds node indices (< n); the pull table's signed entries go to 19 n
    index_map = _index_map(domain, nodes, np.int32 if n < 2**31 else np.int64)
    q0 = 1 if aa else 0
    out = np.empty((Q - q0, n), dtype=address_dtype(n) if aa else
                   (np.int32 if Q * n < 2**31 else np.int64))
    nx, ny, nz = domain.shape
    _build_table(index_map, nodes, nx, ny, nz, C, OPP, q0, aa, _symmetric(symmetric), REFL,
                 out)
    return out


def pull_table(domain: np.ndarray, nodes: np.ndarray, symmetric=None) -> np.ndarray:
    """Pull table of shape (19, n): flat address ``s * n + j`` of the population that streams into
    population ``q`` of node ``i``.

    For a fluid upstream node ``j`` (at ``x_i - c_q``, periodic wrap on every axis of ``domain``)
    the entry is ``q * n + j``; for a link into a grain voxel it is ``opp(q) * n + i``, the node's
    own opposite population (halfway bounce-back).  Along an axis ``a`` with ``symmetric[a]``
    the faces are symmetry planes: an upstream position beyond a face is replaced by its mirror
    image and ``q`` by its reflection (the sign of the population, when the flow is along ``a``,
    is given by :func:`plane_links`).  int32 while ``19 n < 2**31``, else int64.
    """
    return _table(domain, nodes, False, symmetric)


def aa_addresses(domain: np.ndarray, nodes: np.ndarray, symmetric=None) -> np.ndarray:
    """AA-pattern address table of shape (18, n) for ``q = 1..18`` (row ``q - 1``).

    Same links as :func:`pull_table` with the slot of every entry replaced by its opposite, because
    after an AA even step slot ``s`` holds the post-collision population ``opp(s)``: entry
    ``opp(q) * n + j`` for a fluid upstream node, ``q * n + i`` for a bounce-back link.
    Entries of :func:`address_dtype` (uint32 while ``19 n < 2**32``, else uint64).
    """
    return _table(domain, nodes, True, symmetric)


def plane_links(domain: np.ndarray, nodes: np.ndarray, symmetric) -> np.ndarray:
    """Links that cross a symmetry plane into a fluid node: (L, 3) int64 rows ``(i, q, mask)``.

    Incoming population ``q`` of node ``i`` comes from the mirror image of a node across the
    planes of the axes in the bit mask ``mask`` (bit ``a`` for axis ``a``).  With the force along
    a mirrored axis ``a`` the doubled domain's flow obeys ``u(R x) = -R u(x)`` (``R`` the
    reflection; Stokes flow is linear and the reflected force is reversed), so such a population
    is the *negative* deviation of its reflected partner (the plane is a pressure plane with no
    tangential velocity); with the force normal to ``a`` it is the partner itself (a free-slip
    plane) and needs nothing beyond the address table.
    """
    n = len(nodes)
    sym = _symmetric(symmetric)
    if not sym.any() or n == 0:
        return np.zeros((0, 3), dtype=np.int64)
    on_plane = np.zeros(n, dtype=bool)
    strides = (domain.shape[1] * domain.shape[2], domain.shape[2], 1)
    for a in range(3):
        if sym[a]:  # coordinate a of every node, one axis at a time in the nodes' int type
            coord = (nodes // strides[a]) % domain.shape[a]
            on_plane |= (coord == 0) | (coord == domain.shape[a] - 1)
            del coord
    cand = np.flatnonzero(on_plane)
    index_map = _index_map(domain, nodes, np.int32 if n < 2**31 else np.int64)
    out = np.empty((len(cand) * (Q - 1), 3), dtype=np.int64)
    m = _plane_links(index_map, nodes, cand, *domain.shape, C, sym, REFL, out)
    return out[:m].copy()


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
def _line_distance(alpha, dist, mirror):  # pragma: no cover - compiled
    # along the last axis, periodic (mirror: the line followed by its mirror image, periodic):
    # distance (in voxels) from each pore voxel to the nearest grain
    n0, n1, n2 = alpha.shape
    period = 2 * n2 if mirror else n2
    big = 2**30
    for i in range(n0):
        for j in range(n1):
            last = -big
            for k in range(2 * period):
                p = k % period
                v = p if p < n2 else 2 * n2 - 1 - p
                if alpha[i, j, v] == 0:
                    last = k
                elif k >= period and p < n2:
                    d = k - last
                    if d < dist[i, j, p]:
                        dist[i, j, p] = d
            last = big
            for k in range(2 * period - 1, -1, -1):
                p = k % period
                v = p if p < n2 else 2 * n2 - 1 - p
                if alpha[i, j, v] == 0:
                    last = k
                elif k < period and p < n2:
                    d = last - k
                    if d < dist[i, j, p]:
                        dist[i, j, p] = d


def inscribed_radius_bound(domain: np.ndarray, symmetric=None) -> float:
    """Upper bound of the largest inscribed pore radius (voxels): max over pore voxels of the
    smallest of the three axis distances to a grain voxel, minus the half voxel of bounce-back.
    Axes with ``symmetric[a]`` are measured on the mirrored, periodic line (the doubled domain).
    Capped at half the largest box side (of the doubled domain) when a voxel sees no grain on
    any axis line."""
    sym = _symmetric(symmetric)
    dist = np.full(domain.shape, 2**30, dtype=np.int32)
    for a in range(3):
        _line_distance(np.moveaxis(domain, a, -1), np.moveaxis(dist, a, -1), bool(sym[a]))
    pore = domain.astype(bool)
    if not pore.any():
        return 0.0
    r = float(dist[pore].max()) - 0.5
    return min(r, 0.5 * max(s * (2 if m else 1) for s, m in zip(domain.shape, sym, strict=True)))
