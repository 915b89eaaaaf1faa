"""Small constructed beds shared by the flow tests (explicit spheres, no deposition)."""

import numpy as np

from sedflow import Box, Packing
from sedflow.grains import map_grains


def random_spheres(seed, n, r_min, r_max):
    """Grains of ``n`` random overlapping spheres (radii uniform in [r_min, r_max]) in a unit box
    periodic in x and y."""
    rng = np.random.default_rng(seed)
    c = rng.uniform(0, 1, (n, 3))
    r = rng.uniform(r_min, r_max, n)
    p = Packing(centres=c, radii=r, supports=np.full((n, 3), -100, np.int32),
                drop_index=np.arange(n), box=Box(1.0, 1.0, "periodic"), grading={}, seed=0,
                stats={}, config={})
    return map_grains(p, [], seed=0)
