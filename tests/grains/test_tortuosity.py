"""Test-sphere tortuosity: fidelity to the stage 1 kernel, an analytic path, a real bed."""

import math

import numpy as np
import pytest

from conftest import make_packing
from sedflow.deposition import _settle
from sedflow.deposition.octree import MAX_DEPTH, LooseOctree
from sedflow.grains.tortuosity import falling_sphere_tortuosity


def test_recorded_path_does_not_change_the_settling(small_bed):
    """Recording the path (stage 1 kernel with a path buffer) ends where it does without."""
    p, box = small_bed, small_bed.box
    tree = LooseOctree(box.lx, box.ly, grain_capacity=p.n_grains + 16)
    tree.insert_all(p.centres, p.radii)
    rng = np.random.default_rng(0)
    bufs = lambda: (np.zeros(8 * (MAX_DEPTH + 2), np.int32),  # noqa: E731
                    np.zeros((8 * (MAX_DEPTH + 2), 4)), np.zeros(8192, np.int32),
                    np.zeros(8192), np.zeros(8192), np.zeros(_settle.N_COUNTERS, np.int64),
                    np.empty(3), np.empty(4, np.int64), np.empty((4, 3)), np.empty(4),
                    np.empty(17), np.empty((2, 3)), np.empty(3, np.int64), np.zeros(3),
                    np.zeros(3), np.zeros(2))
    for R in (2e-5, 3e-4, 1e-3):
        for _ in range(10):
            x, y, tie = rng.random(3) * [box.lx, box.ly, 1.0]
            z0 = p.height + R
            common = (R, x, y, z0, tie, 1e-3, tree.s0, box.lx, box.ly, True, False,
                      float(p.radii.max()), p.centres, p.radii, tree.child, tree.head,
                      tree.nxt, tree.layer_root, tree.rmax)
            a = bufs()
            b = bufs()
            st_a, nc_a, _ = _settle.settle_grain(*common, *a, np.empty((0, 3)), np.empty(0))
            path = np.zeros((_settle.MAX_EVENTS + 2, 3))
            seg = np.zeros(_settle.MAX_EVENTS + 2)
            st_b, nc_b, n_path = _settle.settle_grain(*common, *b, path, seg)
            assert (st_a, nc_a) == (st_b, nc_b)
            assert np.array_equal(a[6], b[6])  # resting centre
            assert np.array_equal(a[7][:nc_a], b[7][:nc_b])  # supports
            assert np.array_equal(path[n_path - 1], b[6])
            chords = np.linalg.norm(np.diff(path[:n_path], axis=0), axis=1)
            assert np.all(chords <= seg[1:n_path] * (1 + 1e-9) + 1e-15)
            assert np.all(np.diff(path[:n_path, 2]) <= 1e-12)  # never climbs


def test_single_grain_analytic_path():
    r, L = 1e-3, 0.01
    c = np.array([5e-3, 5e-3, 1e-3])
    pk = make_packing([c], [r], L, L)
    b = 0.4e-3
    res = falling_sphere_tortuosity(pk, radius_fraction=0.02, entry_points=[[c[0] + b, c[1]],
                                                                         [1e-3, 1e-3]])
    R = 0.02 * r
    d = R + r
    alpha = math.asin(b / d)  # contact angle from the top; roll down the meridian to the equator
    z0 = pk.height + R * (1 + 1e-6)
    drop = z0 - R
    length = drop - d * math.cos(alpha) + d * (0.5 * math.pi - alpha)
    assert res.n_reached == 2 and res.n_trapped == 0
    np.testing.assert_allclose(sorted(res.tortuosity), [drop / length, 1.0], rtol=1e-9)


def test_bed_tortuosity(small_bed):
    res = falling_sphere_tortuosity(small_bed, n_spheres=40, radius_fraction=0.1, seed=2)
    assert res.n_reached + res.n_trapped + res.n_cycling == 40
    assert 0.8 < res.tortuosity_mean < 0.98
    assert res.example_path.shape[1] == 3
    with pytest.raises(ValueError, match="radius_fraction"):
        falling_sphere_tortuosity(small_bed, radius_fraction=2.0)
