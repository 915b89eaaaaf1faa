"""Tortuosity by a test sphere (Pilotti 1998, section 3, Figure 9).

A tiny sphere falls under gravity through the pore space of a fixed packing, sliding and
rolling on the grains with the stage 1 physics, until it reaches the floor or comes to rest
(trapped). Tortuosity = straight (vertical) length / path length, over the spheres that reach
the floor (Pilotti reports 0.89 for one path in his uniform sample).

The path is recorded by the stage 1 kernel itself (``settle_grain`` of
:mod:`sedflow.deposition.settling` with a path buffer): the test sphere obeys exactly the
physics the packing was built with.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from ..deposition.octree import MAX_DEPTH, LooseOctree
from ..deposition.settling import (
    CYCLING,
    FLOOR,
    MAX_EVENTS,
    N_COUNTERS,
    OVERFLOW,
    settle_grain,
    work_buffers,
)


@dataclasses.dataclass(frozen=True)
class TortuosityResult:
    """Test-sphere tortuosity over many entry points.

    Attributes
    ----------
    tortuosity_mean, tortuosity_std : float
        Over the spheres that reached the floor (NaN when none did).
    tortuosity : (K,) float64
        Per sphere that reached the floor: vertical drop / path length.
    n_spheres, n_reached, n_trapped, n_cycling : int
        Trapped: came to a stable rest on grains; cycling: exceeded the motion budget.
    trapped_fraction : float
    depth_fraction : (n_spheres,) float64
        Vertical distance fallen / entry height, for every sphere.
    test_radius : float
        [m].
    example_path : (M, 3) float64
        The path of the first sphere that reached the floor (empty if none) [m].
    """

    tortuosity_mean: float
    tortuosity_std: float
    tortuosity: np.ndarray
    n_spheres: int
    n_reached: int
    n_trapped: int
    n_cycling: int
    trapped_fraction: float
    depth_fraction: np.ndarray
    test_radius: float
    example_path: np.ndarray


def falling_sphere_tortuosity(packing, n_spheres: int = 100, radius_fraction: float = 0.02,
                           seed: int = 0, search_step: float | None = None,
                           entry_points=None) -> TortuosityResult:
    """Drop ``n_spheres`` test spheres through ``packing`` and measure their paths.

    Parameters
    ----------
    packing : Packing
        The fixed bed (stage 1).
    n_spheres : int
        Number of test spheres, entering at seeded uniform random points above the bed.
    radius_fraction : float
        Test sphere radius / median grain radius R50 (must be tiny: default 0.02).
    seed : int
        Seed of the entry points and tie-breaks.
    search_step : float, optional
        Length of the path pieces searched at once [m] (speed only); default R50.
    entry_points : (K, 2) array, optional
        Explicit entry points ``(x, y)`` [m] instead of random ones (``n_spheres`` is then K).
    """
    if entry_points is not None:
        entry_points = np.atleast_2d(np.asarray(entry_points, float))
        if entry_points.ndim != 2 or entry_points.shape[1] != 2:
            raise ValueError(f"entry_points: shape {entry_points.shape} must be (K, 2) [m]")
        n_spheres = entry_points.shape[0]
    if not (isinstance(n_spheres, (int, np.integer)) and n_spheres >= 1):
        raise ValueError(f"n_spheres: {n_spheres!r} must be a positive integer")
    if not (0 < radius_fraction < 1):
        raise ValueError(f"radius_fraction: {radius_fraction!r} must be in (0, 1) (a test "
                         "sphere much smaller than the grains)")
    r50 = float(np.median(packing.radii))
    R = radius_fraction * r50
    box = packing.box
    n = packing.n_grains
    tree = LooseOctree(box.lx, box.ly, grain_capacity=n + 16)
    centres = np.ascontiguousarray(packing.centres)
    radii = np.ascontiguousarray(packing.radii)
    tree.insert_all(centres, radii)
    stack_node = np.zeros(8 * (MAX_DEPTH + 2), dtype=np.int32)
    stack_box = np.zeros((8 * (MAX_DEPTH + 2), 4))
    cap = 4096
    cand_idx, cand_sx, cand_sy = np.zeros(cap, np.int32), np.zeros(cap), np.zeros(cap)
    counters = np.zeros(N_COUNTERS, dtype=np.int64)
    p, con_id, con_c, con_d, frame, thr, excl_id, excl_sx, excl_sy, hit = work_buffers()
    path = np.zeros((MAX_EVENTS + 2, 3))
    seg = np.zeros(MAX_EVENTS + 2)
    rng = np.random.default_rng(seed)
    u = rng.random((n_spheres, 3))
    walls = box.boundary == "walls"
    if entry_points is not None:
        xs, ys = entry_points[:, 0].copy(), entry_points[:, 1].copy()
    elif walls:
        xs, ys = R + u[:, 0] * (box.lx - 2 * R), R + u[:, 1] * (box.ly - 2 * R)
    else:
        xs, ys = u[:, 0] * box.lx, u[:, 1] * box.ly
    z0 = packing.height + R * (1.0 + 1e-6)
    eps = r50 if search_step is None else float(search_step)
    rmax_stored = float(radii.max())
    taus, depth = [], np.zeros(n_spheres)
    n_trapped = n_cycling = 0
    example = np.zeros((0, 3))
    for k in range(n_spheres):
        while True:
            status, ncon, n_path = settle_grain(
                R, xs[k], ys[k], z0, u[k, 2], eps, tree.s0, box.lx, box.ly, box.periodic,
                walls, rmax_stored, centres, radii, tree.child, tree.head, tree.nxt,
                tree.layer_root, tree.rmax, stack_node, stack_box, cand_idx, cand_sx, cand_sy,
                counters, p, con_id, con_c, con_d, frame, thr, excl_id, excl_sx, excl_sy, hit,
                path, seg)
            if status != OVERFLOW:
                break
            cap *= 2
            cand_idx, cand_sx, cand_sy = np.zeros(cap, np.int32), np.zeros(cap), np.zeros(cap)
        drop = z0 - p[2]
        depth[k] = drop / (z0 - R)
        if status == CYCLING:
            n_cycling += 1
        elif FLOOR in con_id[:ncon]:
            taus.append(drop / float(seg[:n_path].sum()))
            if example.shape[0] == 0:
                example = path[:n_path].copy()
        else:
            n_trapped += 1
    t = np.asarray(taus)
    return TortuosityResult(
        tortuosity_mean=float(t.mean()) if t.size else math.nan,
        tortuosity_std=float(t.std()) if t.size else math.nan, tortuosity=t,
        n_spheres=int(n_spheres), n_reached=int(t.size), n_trapped=n_trapped,
        n_cycling=n_cycling, trapped_fraction=n_trapped / n_spheres, depth_fraction=depth,
        test_radius=R, example_path=example)
