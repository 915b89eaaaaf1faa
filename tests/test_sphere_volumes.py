"""Exact sphere-box volumes against closed forms and Monte Carlo."""

import numpy as np
import pytest

from sedflow import _sphere_volumes as M
from sedflow.deposition import Box, Packing

V = 4.0 / 3.0 * np.pi


def vol(c, r, lo, hi):
    return M.sphere_box_volume(c[0], c[1], c[2], r, np.array(lo, float), np.array(hi, float),
                               M.GL_X, M.GL_W)


def test_whole_half_quarter_eighth():
    c, r = (0.0, 0.0, 0.0), 1.0
    assert vol(c, r, (-2, -2, -2), (2, 2, 2)) == pytest.approx(V, rel=1e-13)
    assert vol(c, r, (0, -2, -2), (2, 2, 2)) == pytest.approx(V / 2, rel=1e-12)
    assert vol(c, r, (0, 0, -2), (2, 2, 2)) == pytest.approx(V / 4, rel=1e-12)
    assert vol(c, r, (0, 0, 0), (2, 2, 2)) == pytest.approx(V / 8, rel=1e-12)


def test_lateral_cut_equals_cap_formula():
    # a cut by the plane x = 0.3 is a spherical cap: rotate the cap formula's axis
    h = 1.0 - 0.3
    cap = np.pi * h * h * (3 - h) / 3
    assert vol((0, 0, 0), 1.0, (0.3, -2, -2), (2, 2, 2)) == pytest.approx(cap, rel=1e-12)


def test_random_boxes_against_monte_carlo():
    rng = np.random.default_rng(0)
    pts = rng.uniform(-1, 1, (2_000_000, 3))
    inside = pts[np.sum(pts**2, axis=1) <= 1]
    for _ in range(5):
        lo = rng.uniform(-1.2, 0.2, 3)
        hi = lo + rng.uniform(0.3, 1.5, 3)
        mc = np.all((inside >= lo) & (inside <= hi), axis=1).mean() * 8 * len(inside) / len(pts)
        # Monte Carlo standard error < 2e-3 in volume
        assert vol((0, 0, 0), 1.0, lo, hi) == pytest.approx(mc, abs=6e-3)


def test_periodic_images_conserve_volume():
    # a sphere crossing the periodic faces: its volume in the full lateral box is whole
    c = np.array([[0.1, 9.95, 3.0]])
    r = np.array([0.5])
    got = M.solid_volume(c, r, np.array([0, 0, 0.0]), np.array([10, 10, 10.0]), 10.0, 10.0,
                         True, M.GL_X, M.GL_W)
    assert got == pytest.approx(V * 0.125, rel=1e-12)


def test_profile_and_porosity_of_a_simple_cubic_lattice():
    # spheres of radius 0.5 on a unit cubic lattice: porosity 1 - pi/6 in any slab of whole
    # layers
    n = 6
    g = np.stack(np.meshgrid(*[np.arange(n) + 0.5] * 3, indexing="ij"), -1).reshape(-1, 3)
    p = Packing(centres=g, radii=np.full(len(g), 0.5), supports=np.full((len(g), 3), -100),
                drop_index=np.arange(len(g)), box=Box(n, n), grading={}, seed=0, stats={},
                config={})
    from sedflow.deposition import Region

    assert p.porosity(Region((0, 0, 1), (n, n, 5))) == pytest.approx(1 - np.pi / 6, rel=1e-12)
    # a sub-box not aligned with the lattice cuts spheres laterally
    assert p.porosity(Region((1, 1, 1), (5, 5, 5))) == pytest.approx(1 - np.pi / 6, rel=1e-12)
    z, phi = p.porosity_profile(dz=0.5)
    assert phi.mean() == pytest.approx(1 - np.pi / 6, rel=1e-12)
