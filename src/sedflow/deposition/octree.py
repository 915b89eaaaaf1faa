"""Loose octree over settled grains, held in flat NumPy arrays and walked by Numba kernels.

Layout
------
The deposition box ``[0, Lx) x [0, Ly) x [0, inf)`` is covered by a column of cubic root
cells of side ``S0 = max(Lx, Ly)`` stacked along z (``layer_root[k]`` covers
``k*S0 <= z < (k+1)*S0``). A node at depth ``D`` has cell side ``s_D = S0 / 2**D``.

A grain of radius ``r`` is stored in exactly one node: the one containing its centre at the
deepest depth with ``s_D >= 2 r`` (a *loose* octree: each grain lives at the level that
matches its size, so a wide grading does not crowd the fine levels with large grains nor
the coarse levels with small ones). Every grain of a subtree then has its centre inside the
subtree's cell and a radius ``<= rmax[node] <= s/2``: :func:`query_capsule` skips a subtree when
its cell is farther than ``reach + rmax[node]`` from the ball centre.

Arrays (``int32`` unless noted)
-------------------------------
``child[node, 8]``   child node index per octant, ``-1`` if absent;
``head[node]``       first grain stored in the node, ``-1`` if none;
``nxt[grain]``       next grain in the same node's list, ``-1`` at the end;
``layer_root[k]``    root node of layer ``k``, ``-1`` if not created;
``rmax[node]``       (float64) largest radius stored in the node's subtree (pruning bound);
``n_nodes[0]``       (int64) number of nodes in use.

Memory: 44 bytes per node plus 4 bytes per grain; a packing creates at most about one node
per grain (plus 1/7 for the ancestors), so below ~45 bytes per grain.
"""

from __future__ import annotations

import numpy as np
from numba import njit

MAX_DEPTH = 24


@njit(cache=True, inline="always")
def depth_for_radius(radius, s0):
    """Deepest depth ``D <= MAX_DEPTH`` whose cell side ``s0 / 2**D`` is ``>= 2 * radius``."""
    d = 0
    s = s0
    while d < MAX_DEPTH and 0.5 * s >= 2.0 * radius:
        s *= 0.5
        d += 1
    return d


@njit(cache=True)
def insert(grain, x, y, z, radius, s0, child, head, nxt, layer_root, rmax, n_nodes):
    """Store ``grain`` (centre ``x, y, z`` inside the box, radius ``radius``).

    Returns ``False`` (and stores nothing) when ``child``/``head`` or ``layer_root`` lack the
    capacity for the nodes this insertion may create; the caller grows them and retries.
    """
    layer = int(z // s0)
    if layer >= layer_root.shape[0] or n_nodes[0] + MAX_DEPTH + 2 > child.shape[0]:
        return False
    if layer_root[layer] < 0:
        layer_root[layer] = n_nodes[0]
        n_nodes[0] += 1
    node = layer_root[layer]
    if radius > rmax[node]:
        rmax[node] = radius
    depth = depth_for_radius(radius, s0)
    x0, y0, z0, s = 0.0, 0.0, layer * s0, s0
    for _ in range(depth):
        s *= 0.5
        ix = 1 if x >= x0 + s else 0
        iy = 1 if y >= y0 + s else 0
        iz = 1 if z >= z0 + s else 0
        x0 += ix * s
        y0 += iy * s
        z0 += iz * s
        octant = ix + 2 * iy + 4 * iz
        nxt_node = child[node, octant]
        if nxt_node < 0:
            nxt_node = n_nodes[0]
            n_nodes[0] += 1
            child[node, octant] = nxt_node
        node = nxt_node
        if radius > rmax[node]:
            rmax[node] = radius
    nxt[grain] = head[node]
    head[node] = grain
    return True


@njit(cache=True)
def query_capsule(qx, qy, z_lo, z_hi, reach, s0, lx, ly, periodic, r_max_stored, centres,
                  radii, child, head, nxt, layer_root, rmax, stack_node, stack_box,
                  out_idx, out_sx, out_sy, n_out, counters):
    """Append to ``out_*`` every stored grain ``b`` (or periodic image of it) whose centre
    lies within ``reach + r_b`` of the vertical segment ``(qx, qy, z_lo .. z_hi)``.

    A ball query is the case ``z_lo == z_hi``; a falling grain queries the segment it is
    about to travel (with ``reach`` its radius), which returns exactly the grains whose
    contact sphere comes within reach of the path.

    Parameters
    ----------
    qx, qy, z_lo, z_hi : float
        The segment [m], in unwrapped coordinates (may lie outside the box laterally).
    reach : float
        Capsule radius [m] before adding the stored grain's radius.
    periodic : bool
        When true, images shifted by multiples of ``lx`` and ``ly`` are searched; the
        shift of each hit goes to ``out_sx``/``out_sy`` (add it to the stored centre).
    r_max_stored : float
        Largest stored radius [m] (bounds the image shifts to visit).
    stack_node, stack_box : work arrays of length ``>= 8 * (MAX_DEPTH + 1)``.
    n_out : int
        Number of entries already in ``out_*``.
    counters : int64 array
        ``counters[0]`` += grains tested, ``counters[1]`` += nodes visited.

    Returns
    -------
    int
        New number of entries, or ``-1`` when ``out_*`` is full (results incomplete).
    """
    pad = reach + r_max_stored
    if periodic:
        nx0, nx1 = int(np.floor((qx - pad) / lx)), int(np.floor((qx + pad) / lx))
        ny0, ny1 = int(np.floor((qy - pad) / ly)), int(np.floor((qy + pad) / ly))
    else:
        nx0, nx1, ny0, ny1 = 0, 0, 0, 0
    n_layers = layer_root.shape[0]
    k0 = max(0, int(np.floor((z_lo - pad - 0.5 * s0) / s0)))
    k1 = min(n_layers - 1, int(np.floor((z_hi + pad + 0.5 * s0) / s0)))
    cap = out_idx.shape[0]
    tested = 0
    visited = 0
    for nxs in range(nx0, nx1 + 1):
        for nys in range(ny0, ny1 + 1):
            sx = nxs * lx
            sy = nys * ly
            px = qx - sx
            py = qy - sy
            for k in range(k0, k1 + 1):
                root = layer_root[k]
                if root < 0:
                    continue
                top = 0
                stack_node[0] = root
                stack_box[0, 0] = 0.0
                stack_box[0, 1] = 0.0
                stack_box[0, 2] = k * s0
                stack_box[0, 3] = s0
                top = 1
                while top > 0:
                    top -= 1
                    node = stack_node[top]
                    bx = stack_box[top, 0]
                    by = stack_box[top, 1]
                    bz = stack_box[top, 2]
                    s = stack_box[top, 3]
                    # distance from the ball centre to the node's cell
                    dx = max(bx - px, 0.0, px - (bx + s))
                    dy = max(by - py, 0.0, py - (by + s))
                    dz = max(bz - z_hi, 0.0, z_lo - (bz + s))
                    lim = reach + rmax[node]
                    if dx * dx + dy * dy + dz * dz > lim * lim:
                        continue
                    visited += 1
                    g = head[node]
                    while g >= 0:
                        tested += 1
                        ex = centres[g, 0] - px
                        ey = centres[g, 1] - py
                        zg = centres[g, 2]
                        ez = max(z_lo - zg, 0.0, zg - z_hi)
                        rr = reach + radii[g]
                        if ex * ex + ey * ey + ez * ez <= rr * rr:
                            if n_out >= cap:
                                counters[0] += tested
                                counters[1] += visited
                                return -1
                            out_idx[n_out] = g
                            out_sx[n_out] = sx
                            out_sy[n_out] = sy
                            n_out += 1
                        g = nxt[g]
                    h = 0.5 * s
                    for octant in range(8):
                        c = child[node, octant]
                        if c >= 0:
                            stack_node[top] = c
                            stack_box[top, 0] = bx + (octant & 1) * h
                            stack_box[top, 1] = by + ((octant >> 1) & 1) * h
                            stack_box[top, 2] = bz + ((octant >> 2) & 1) * h
                            stack_box[top, 3] = h
                            top += 1
    counters[0] += tested
    counters[1] += visited
    return n_out


@njit(cache=True)
def insert_range(i0, i1, centres, radii, s0, child, head, nxt, layer_root, rmax, n_nodes):
    """Insert grains ``i0 .. i1-1``; returns the first index not inserted (capacity short)."""
    for i in range(i0, i1):
        if not insert(i, centres[i, 0], centres[i, 1], centres[i, 2], radii[i], s0, child,
                      head, nxt, layer_root, rmax, n_nodes):
            return i
    return i1


def _spread_bits(v: np.ndarray) -> np.ndarray:
    """Spread the low 21 bits of ``v`` to every third bit (Morton interleaving)."""
    v = v.astype(np.uint64) & np.uint64(0x1FFFFF)
    for shift, mask in ((32, 0x1F00000000FFFF), (16, 0x1F0000FF0000FF), (8, 0x100F00F00F00F00F),
                        (4, 0x10C30C30C30C30C3), (2, 0x1249249249249249)):
        v = (v | (v << np.uint64(shift))) & np.uint64(mask)
    return v


def morton_order(centres: np.ndarray, s0: float) -> np.ndarray:
    """Permutation sorting grains by root layer, then Morton (Z-order) code inside it.

    Grains close in space then sit close in memory, and a tree rebuilt in this order
    allocates its nodes depth-first: a query that wanders (a small grain sieving deep into
    the bed) touches far fewer cache lines.
    """
    layer = np.floor(centres[:, 2] / s0)
    q = np.clip(((centres / s0) - np.stack([np.zeros_like(layer)] * 2 + [layer], 1))
                * (1 << 21), 0, (1 << 21) - 1).astype(np.uint64)
    code = _spread_bits(q[:, 0]) | (_spread_bits(q[:, 1]) << np.uint64(1)) \
        | (_spread_bits(q[:, 2]) << np.uint64(2))
    return np.lexsort((code, layer))


class LooseOctree:
    """Python owner of the octree arrays: allocation, growth and bulk (re)building.

    Parameters
    ----------
    lx, ly : float
        Lateral box size [m].
    node_capacity, layer_capacity, grain_capacity : int
        Initial capacities; :meth:`grow` doubles them on demand.
    """

    def __init__(self, lx: float, ly: float, node_capacity: int = 1 << 14,
                 layer_capacity: int = 16, grain_capacity: int = 1 << 14):
        self.s0 = float(max(lx, ly))
        self.child = np.full((node_capacity, 8), -1, dtype=np.int32)
        self.head = np.full(node_capacity, -1, dtype=np.int32)
        self.nxt = np.full(grain_capacity, -1, dtype=np.int32)
        self.layer_root = np.full(layer_capacity, -1, dtype=np.int32)
        self.rmax = np.zeros(node_capacity)
        self.n_nodes = np.zeros(1, dtype=np.int64)

    def ensure(self, n_grains: int, z_max: float) -> None:
        """Grow the arrays so that ``n_grains`` grains up to height ``z_max`` fit."""
        need_layers = int(z_max // self.s0) + 2
        if need_layers > self.layer_root.shape[0]:
            new = max(need_layers, 2 * self.layer_root.shape[0])
            self.layer_root = _grown(self.layer_root, new, -1)
        if n_grains > self.nxt.shape[0]:
            self.nxt = _grown(self.nxt, max(n_grains, 2 * self.nxt.shape[0]), -1)
        if self.n_nodes[0] + 4 * MAX_DEPTH > self.child.shape[0] // 2:
            self.grow_nodes()

    def grow_nodes(self) -> None:
        """Double the node capacity."""
        n = 2 * self.child.shape[0]
        child = np.full((n, 8), -1, dtype=np.int32)
        child[: self.child.shape[0]] = self.child
        self.child = child
        self.head = _grown(self.head, n, -1)
        self.rmax = _grown(self.rmax, n, 0.0)

    def nbytes(self) -> int:
        """Bytes held by the tree arrays."""
        return sum(a.nbytes for a in (self.child, self.head, self.nxt, self.layer_root,
                                      self.rmax))

    def insert_all(self, centres: np.ndarray, radii: np.ndarray) -> None:
        """Insert grains ``0 .. len(radii)-1`` (used to rebuild from a checkpoint)."""
        n = len(radii)
        self.ensure(n, float(centres[:n, 2].max()) if n else 0.0)
        i = 0
        while i < n:
            i = insert_range(i, n, centres, radii, self.s0, self.child, self.head, self.nxt,
                             self.layer_root, self.rmax, self.n_nodes)
            if i < n:
                self.grow_nodes()


def _grown(a: np.ndarray, n: int, fill) -> np.ndarray:
    out = np.full((n,) + a.shape[1:], fill, dtype=a.dtype)
    out[: a.shape[0]] = a
    return out
