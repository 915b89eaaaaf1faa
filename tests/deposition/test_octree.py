"""The loose octree against a brute-force O(N^2) search."""

import numpy as np
import pytest
from naive import brute_force_capsule

from sedflow.deposition.octree import MAX_DEPTH, LooseOctree, query_capsule


@pytest.mark.parametrize("periodic", [True, False])
def test_query_capsule_equals_brute_force(periodic):
    rng = np.random.default_rng(7)
    lx, ly = 10.0, 7.0
    n = 1500
    # radii over two decades (Rmax/rmin = 100): every grain sits at its own level
    radii = 0.02 * 100 ** rng.random(n)
    centres = np.column_stack([rng.random(n) * lx, rng.random(n) * ly, rng.random(n) * 25.0])
    tree = LooseOctree(lx, ly, node_capacity=64, layer_capacity=2, grain_capacity=n)
    tree.insert_all(centres, radii)
    stack_node = np.zeros(8 * (MAX_DEPTH + 2), dtype=np.int32)
    stack_box = np.zeros((8 * (MAX_DEPTH + 2), 4))
    cap = 20000
    idx, sx, sy = np.zeros(cap, np.int32), np.zeros(cap), np.zeros(cap)
    counters = np.zeros(8, dtype=np.int64)
    for _ in range(200):
        q = np.array([rng.uniform(-2, lx + 2), rng.uniform(-2, ly + 2), rng.uniform(-1, 26)])
        reach = rng.uniform(0.01, 3.0)
        z_hi = q[2] + (rng.uniform(0, 4) if rng.random() < 0.5 else 0.0)  # ball or segment
        m = query_capsule(q[0], q[1], q[2], z_hi, reach, tree.s0, lx, ly, periodic, radii.max(),
                       centres, radii, tree.child, tree.head, tree.nxt, tree.layer_root, tree.rmax,
                       stack_node, stack_box, idx, sx, sy, 0, counters)
        got = {(int(idx[k]), float(sx[k]), float(sy[k])) for k in range(m)}
        assert got == brute_force_capsule(centres, radii, q, z_hi, reach, lx, ly, periodic)
    # pruning works: far fewer grains tested than 200 full scans of all images
    assert counters[0] < 0.2 * 200 * n


def test_each_grain_stored_at_the_level_of_its_size():
    from sedflow.deposition.octree import depth_for_radius

    s0 = 16.0
    for r in (0.01, 0.1, 1.0, 3.9):
        d = depth_for_radius(r, s0)
        s = s0 / 2**d
        assert s >= 2 * r and (d == MAX_DEPTH or s / 2 < 2 * r)
