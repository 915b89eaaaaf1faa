"""The memory estimate made before a run against the measured peak (tracemalloc: numpy reports
its buffers to it).  The estimate is an upper bound model of the three phases (tables, wall-link
mapping, stepping); measured within 0.90-1.05 of the peak on 128^3 (scripts/lbm_memory.py).
Here on a smaller image, where fixed costs weigh more: within 15 %."""

import tracemalloc
import warnings
from types import SimpleNamespace

import numpy as np
import pytest

from sedflow.grains.walls import boundary_links
from sedflow.lbm import memory_estimate, permeability


def _image(n=96, seed=1):
    """Random overlapping balls of radius 6 (distance transform of random centres), porosity
    ~0.4."""
    from scipy import ndimage

    rng = np.random.default_rng(seed)
    seeds = np.ones((n,) * 3, bool)
    seeds[tuple(rng.integers(0, n, (3, int(0.92 * n**3 / (4 / 3 * np.pi * 216)))))] = False
    return (ndimage.distance_transform_edt(seeds) > 6.0).astype(np.uint8)


@pytest.mark.parametrize("interpolated", [False, True])
@pytest.mark.parametrize("mirror", ["half", "doubled"])
def test_estimate_matches_peak(interpolated, mirror):
    a = _image()
    assert 0.3 < a.mean() < 0.5
    bnd = ("periodic", "periodic", "mirror")
    walls = None
    if interpolated:
        node, d = boundary_links(a, bnd)
        walls = SimpleNamespace(node=node, direction=d, shape=a.shape, boundary=bnd,
                                q=np.full(len(node), 0.4, np.float32))
    run = dict(boundary=bnd, walls=walls, mirror=mirror, max_steps=4, window=4, progress=False)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        permeability(a, 1.0, "z", **run)  # compile and import outside the measurement
        tracemalloc.start()
        permeability(a, 1.0, "z", **run)
        peak = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
    est = memory_estimate(a, bnd, "float32", False, walls=walls, mirror=mirror)
    assert 0.85 < peak / est < 1.15
