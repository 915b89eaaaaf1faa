"""Shared fixtures of the stage 2 tests: hand-built packings and a small deposited bed."""

import numpy as np
import pytest

from sedflow import Box, Grading, Packing, deposit


def make_packing(centres, radii, lx, ly, boundary="periodic"):
    """A Packing from explicit spheres (no supports), for constructed cases."""
    centres = np.atleast_2d(np.asarray(centres, float))
    radii = np.atleast_1d(np.asarray(radii, float))
    n = len(radii)
    return Packing(centres=centres, radii=radii, supports=np.full((n, 3), -100, np.int32),
                   drop_index=np.arange(n), box=Box(lx, ly, boundary), grading={}, seed=0,
                   stats={}, config={})


def sphere_array(n_side, radius, spacing, offset=0.0):
    """Simple cubic array of ``n_side**3`` spheres in a periodic box of side n_side*spacing;
    ``offset`` shifts the array laterally (spheres then cross the x and y faces; z, never
    periodic, keeps every sphere inside ``[0, side]``)."""
    g = (np.arange(n_side) + 0.5) * spacing
    x, y, z = np.meshgrid(g + offset, g + offset, g, indexing="ij")
    c = np.stack([x.ravel(), y.ravel(), z.ravel()], axis=1)
    side = n_side * spacing
    c[:, 0] %= side
    c[:, 1] %= side
    return make_packing(c, np.full(len(c), radius), side, side)


@pytest.fixture(scope="session")
def small_bed():
    """About 1500 monodisperse grains (r = 1 mm) in a periodic 12 mm box."""
    return deposit(Grading.monodisperse(1e-3), Box(0.012, 0.012, "periodic"), n_grains=1500,
                   seed=3)
