"""Prototype: a flow layout under 100 B per pore node, timed against the shipped AA address table.

Usage: python scripts/bench_lbm_layout.py [--size 128] [--reps 5] [--steps 10]

The shipped odd step reads each node's 18 incoming addresses from a (18, n) uint32 table: 72 B
per node of the 152 B (float32).  The prototype replaces the table by the dense pore-index map of
the domain, padded by one periodic ghost layer (int32, 4 B per voxel: 4 / porosity B per node),
and the node's padded flat index (4 B): the upstream node of population q is
``map[k - offset_q]`` (-1 in a grain voxel: halfway bounce-back into the node's own slot), so
76 + 4 + 4 / porosity ~ 90 B per node at porosity 0.4.  Halfway bounce-back only (no
interpolated walls or symmetry planes in the prototype); the even step is the shipped one (it
needs no table).  Both odd steps run the same collision on the same image and must give the same
populations (checked).  Prints MLUPS of the step pair for both beside the STREAM triad.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import numpy as np
from numba import njit

sys.path.insert(0, str(Path(__file__).parent))

from bench_lbm import porous_image, stream_triad  # noqa: E402
from sedflow._threads import run_blocks  # noqa: E402
from sedflow.lbm import _kernels as K  # noqa: E402
from sedflow.lbm import sparse  # noqa: E402
from sedflow.lbm.lattice import OPP, C  # noqa: E402

B = K.B


@njit(cache=True, nogil=True, fastmath=K._FM)
def _odd_blocks_map(ff, pmap, kpad, offs, opp, n, cst, km, b0, b1):  # pragma: no cover
    buf = np.empty(19 * B, dtype=ff.dtype)
    addr = np.empty(19 * B, dtype=np.int64)
    for b in range(b0, b1):
        i0 = b * B
        m = min(B, n - i0)
        for j in range(m):
            buf[j] = ff[i0 + j]
        for q in range(1, 19):
            o = q * B
            off = offs[q]
            s_fluid = opp[q] * n
            s_own = q * n
            for j in range(m):
                up = pmap[kpad[i0 + j] - off]
                a = s_fluid + up if up >= 0 else s_own + i0 + j
                addr[o + j] = a
                buf[o + j] = ff[a]
        K._collide_block(buf, m, cst, km)
        for j in range(m):
            ff[i0 + j] = buf[j]
        for q in range(1, 19):
            o = q * B
            for j in range(m):
                ff[addr[o + j]] = buf[o + j]


def padded_map(dom: np.ndarray, nodes: np.ndarray):
    """Padded int32 index map (periodic ghost layer), padded flat index per node, offsets."""
    nx, ny, nz = dom.shape
    idx = np.full(dom.shape, -1, np.int32)
    idx.reshape(-1)[nodes] = np.arange(len(nodes), dtype=np.int32)
    pmap = np.pad(idx, 1, mode="wrap")
    py, pz = ny + 2, nz + 2
    x, y, z = np.unravel_index(nodes, dom.shape)
    kpad = (((x + 1) * py + (y + 1)) * pz + (z + 1)).astype(np.int32)
    offs = (C[:, 0] * py * pz + C[:, 1] * pz + C[:, 2]).astype(np.int64)
    return pmap.reshape(-1), kpad, offs


def _time_pair(odd, ff, steps, reps, cst, km, n, walls):
    nblk = (n + B - 1) // B
    times = []
    for _ in range(reps):
        t = time.perf_counter()
        for _ in range(steps // 2):
            run_blocks(K._even_blocks, nblk, ff, n, cst, km, walls)
            odd()
        times.append(time.perf_counter() - t)
    return steps * n / statistics.median(times) / 1e6


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--size", type=int, default=128)
    p.add_argument("--reps", type=int, default=5)
    p.add_argument("--steps", type=int, default=10)
    args = p.parse_args(argv)
    img = porous_image(args.size, 0.4, 6.0, seed=1)
    nodes = sparse.pore_nodes(img)
    n = len(nodes)
    aa = sparse.aa_addresses(img, nodes)
    pmap, kpad, offs = padded_map(img, nodes)
    e64, u16 = np.zeros((n + B - 1) // B + 1, np.int64), np.zeros(0, np.uint16)
    walls = (e64, u16, u16, np.zeros(0, np.float32), e64, u16, e64, u16)
    cst, km = K.make_constants(1.0, 1.0 / 0.875, (0.0, 0.0, 1e-6), "float32")
    nblk = (n + B - 1) // B
    ff_a = np.zeros(19 * n, np.float32)
    ff_b = np.zeros(19 * n, np.float32)

    def odd_table():
        run_blocks(K._odd_blocks, nblk, ff_a, aa, n, cst, km, walls)

    def odd_map():
        run_blocks(_odd_blocks_map, nblk, ff_b, pmap, kpad, offs, OPP, n, cst, km)

    for _ in range(3):  # compile, and the same populations from both layouts
        run_blocks(K._even_blocks, nblk, ff_a, n, cst, km, walls)
        odd_table()
        run_blocks(K._even_blocks, nblk, ff_b, n, cst, km, walls)
        odd_map()
    assert np.array_equal(ff_a, ff_b), "the two layouts disagree"
    bytes_table = 19 * 4 + 18 * 4 + 4
    bytes_map = 19 * 4 + 4 + 4 * pmap.size / n
    print(f"image {args.size}^3, porosity {img.mean():.3f}, {n} pore nodes; populations equal "
          "after 3 step pairs")
    print(f"STREAM triad {stream_triad(2**28, 5):.1f} GB/s")
    a = _time_pair(odd_table, ff_a, args.steps, args.reps, cst, km, n, walls)
    b = _time_pair(odd_map, ff_b, args.steps, args.reps, cst, km, n, walls)
    a2 = _time_pair(odd_table, ff_a, args.steps, args.reps, cst, km, n, walls)
    print(f"address table: {bytes_table} B/node, {a:.1f} / {a2:.1f} MLUPS (before / after)")
    print(f"padded index map: {bytes_map:.1f} B/node, {b:.1f} MLUPS")


if __name__ == "__main__":
    main()
