"""Tunnel links (pore to pore through a grain, ``WallLinks.tunnel``) in the flow solver: the
lattice line is cut and the link takes the wall rule, against the naive direct solve of the same
scheme (tests/lbm/naive_trt.py with ``cut=``) and against plane Poiseuille flow."""

from types import SimpleNamespace

import numpy as np
import pytest
from analytic import periodic_links, sphere_cell_links
from naive_trt import steady_state

from sedflow.lbm import permeability
from sedflow.lbm.lattice import OPP, C

FORCE = 1e-6
RUN = dict(boundary="periodic", dtype="float64", progress=False, force=FORCE, max_steps=400_000)


def _plate_channel(n, row, q_plate, lo=0.5, hi=0.5):
    """Channel along x of ``n`` fluid rows (y = 1 .. n) between grain rows, walls met at ``lo``
    and ``hi`` of the crossing links, and a plate of zero thickness between rows ``row`` and
    ``row + 1`` met at ``q_plate`` of every link that crosses it from ``row`` (every such link
    has c_y = +1, so one fraction holds for all; 1 - q_plate from the other side)."""
    a = np.ones((1, n + 2, 1), dtype=np.uint8)
    a[:, 0] = a[:, -1] = 0
    w = periodic_links(a, lambda x, c: lo if c[1] < 0 else hi)
    up = [d for d in range(1, 19) if C[d, 1] == 1]
    node = [np.ravel_multi_index((0, row, 0), a.shape)] * len(up) + \
        [np.ravel_multi_index((0, row + 1, 0), a.shape)] * len(up)
    direction = up + [OPP[d] for d in up]
    q = [q_plate] * len(up) + [1.0 - q_plate] * len(up)
    key = np.concatenate([w.node * 19 + w.direction, np.array(node) * 19 + direction])
    order = np.argsort(key)
    walls = SimpleNamespace(node=(key // 19)[order], direction=(key % 19)[order].astype(np.uint8),
                            q=np.concatenate([w.q, q])[order], shape=a.shape,
                            boundary=w.boundary,
                            tunnel=np.concatenate([np.zeros(len(w.q), bool),
                                                   np.ones(len(q), bool)])[order])
    return a, walls


def _naive(a, walls):
    delta, cut = {}, set()
    for v, d, q, t in zip(walls.node, walls.direction, walls.q, walls.tunnel, strict=True):
        x = tuple(int(i) for i in np.unravel_index(int(v), a.shape))
        delta[(*x, int(d))] = float(q)
        if t:
            cut.add((*x, int(d)))
    return steady_state(a == 0, delta, (FORCE, 0, 0), cut=cut)


@pytest.mark.parametrize("q_plate", [0.5, 0.2, 0.85])
def test_plate_of_tunnel_links_matches_the_scheme_exactly(q_plate):
    # a wall of zero thickness between two fluid rows: the time-stepped AA kernels against the
    # direct solve of the same scheme with the cut links, float64
    a, walls = _plate_channel(8, 4, q_plate, lo=0.3, hi=0.7)
    ref = _naive(a, walls)
    r = permeability(a, 1.0, "x", walls=walls, tol=1e-12, **RUN)
    assert r.converged and r.links["n_tunnel_links"] == 10
    assert r.k_lu == pytest.approx(ref["k"], rel=1e-9)
    # the plate takes flux: without it the channel is one
    open_ = permeability(a, 1.0, "x", walls=periodic_links(a, lambda x, c: 0.3 if c[1] < 0
                                                             else 0.7), tol=1e-12, **RUN)
    assert r.k_lu < 0.5 * open_.k_lu


def test_plate_midway_splits_the_channel_into_two_poiseuille_flows():
    # halfway walls and a plate at q = 1/2: channels of 3 and 5 rows, walls midway between
    # nodes; TRT with Lambda = 3/16 puts a halfway wall exactly there for Poiseuille flow, so
    # the nodes carry the exact parabola u = g (y - y0)(y1 - y) / (2 nu), whose nodal sum over
    # m rows is g (m^3 + m / 2) / (12 nu) (the midpoint rule's exact error for a quadratic):
    # superficial k = sum (m^3 + m / 2) / (12 (n + 2)) in lattice units
    a, walls = _plate_channel(8, 3, 0.5)
    r = permeability(a, 1.0, "x", walls=walls, tol=1e-13, **RUN)
    assert r.k_lu == pytest.approx((3**3 + 1.5 + 5**3 + 2.5) / (12 * 10), rel=1e-9)


def test_sphere_cell_with_tunnel_links_matches_the_scheme():
    # nearly touching sphere off the cell centre: caps between voxel centres cut diagonal links
    n, radius = 6, 2.999
    centre = np.array([3.31, 2.87, 3.12])
    img, w = sphere_cell_links(n, radius, centre, tunnels=True)
    assert 0 < int(w.tunnel.sum())
    ref = _naive(img, w)
    r = permeability(img, 1.0, "x", walls=w, tol=1e-12, **RUN)
    assert r.links["n_tunnel_links"] == int(w.tunnel.sum())
    # CLI does not conserve mass: the solver removes the drift (as in
    # test_off_centre_sphere_matches_the_scheme), so the match is to the drift-free velocity
    assert r.k_lu == pytest.approx(ref["k"], rel=1e-7)
    _, plain = sphere_cell_links(n, radius, centre)
    r_open = permeability(img, 1.0, "x", walls=plain, tol=1e-12, **RUN)
    assert r_open.k_lu > r.k_lu * (1 + 1e-3)  # the open links leaked flow through the caps


def test_wall_distances_tunnels_reach_the_solver_on_mirrored_domains():
    # tunnel links from the analytic grains map onto the doubled mirror domain and onto the
    # half domain between symmetry planes alike
    from beds import random_spheres

    from sedflow.grains import void_indicator, wall_distances

    g = random_spheres(2, 14, 0.12, 0.2)
    img = void_indicator(g, voxel_size=1 / 12, region=((0, 0, 0.1), (1, 1, 0.85)))
    w = wall_distances(g, img)
    assert w.n_tunnel > 0
    run = dict(RUN, boundary=w.boundary, walls=w, tol=1e-9)
    rh = permeability(img.alpha, 1.0, "z", mirror="half", **run)
    rd = permeability(img.alpha, 1.0, "z", mirror="doubled", **run)
    assert rh.links["n_tunnel_links"] == w.n_tunnel
    assert rd.links["n_tunnel_links"] == 2 * w.n_tunnel
    assert rh.k_lu == pytest.approx(rd.k_lu, rel=1e-7)
    ro = permeability(img.alpha, 1.0, "z", **dict(run, walls=wall_distances(g, img,
                                                                             tunnels=False)))
    assert ro.links["n_tunnel_links"] == 0 and ro.k_lu > rh.k_lu
