"""deposit(): the Python driver around the settling kernels.

It draws every random number (radii, entry points, tie-breaks) with a seeded
``numpy.random.Generator`` in fixed blocks (block ``k`` uses the seed sequence ``(seed, k)``),
so the packing depends only on the seed: the same seed gives the same packing byte for
byte, however the run was batched, interrupted or resumed. It grows the octree and output
arrays on demand, shows a progress bar, and writes a checkpoint when interrupted.
"""

from __future__ import annotations

import dataclasses
import math
import time
from pathlib import Path

import numpy as np

from ..grading import Grading
from . import _settle
from .octree import MAX_DEPTH, LooseOctree
from .packing import Box, Packing

BLOCK = 1 << 16  # grains drawn per random block
BATCH = 1 << 13  # drops per kernel call (progress / Ctrl-C granularity)


@dataclasses.dataclass(frozen=True)
class DepositionStats:
    """Counters of one deposition (see :mod:`sedflow.deposition._settle`)."""

    n_dropped: int
    n_settled: int
    n_cycling_discarded: int
    n_marginal: int
    n_two_contact_rest: int
    n_on_floor: int
    candidates_tested: int
    nodes_visited: int
    queries: int
    motions: int
    seconds: float
    tree_bytes: int

    def to_attrs(self) -> dict:
        return dataclasses.asdict(self)


def _draw_block(grading: Grading, box: Box, seed: int, k: int, r_max: float):
    rng = np.random.default_rng([seed, k])
    r = grading.sample(BLOCK, rng)
    u = rng.random((BLOCK, 3))
    if box.boundary == "walls":
        x = r + u[:, 0] * (box.lx - 2 * r)
        y = r + u[:, 1] * (box.ly - 2 * r)
    else:
        x = u[:, 0] * box.lx
        y = u[:, 1] * box.ly
    return r, x, y, u[:, 2].copy()


def deposit(grading: Grading, box: Box, n_grains: int | None = None,
            fill_height: float | None = None, seed: int = 0, progress: bool = False,
            checkpoint: str | Path | None = None, resume: bool = True,
            config: dict | None = None, search_step: float | None = None) -> Packing:
    """Sediment grains of the given grading into ``box`` (Pilotti 1998, section 2).

    Parameters
    ----------
    grading : Grading
        Grain-size distribution by number (radii in metres).
    box : Box
        Lateral size ``lx, ly`` [m] and lateral boundary (``"periodic"`` or ``"walls"``).
    n_grains : int, optional
        Stop after this many settled grains.
    fill_height : float, optional
        Stop once a settled grain's top reaches this height [m]. One of ``n_grains`` and
        ``fill_height`` is required; with both, the first reached stops.
    seed : int
        Seed of all random numbers.
    progress : bool
        Show a progress bar (tqdm).
    checkpoint : path, optional
        HDF5 file written when the run is interrupted (Ctrl-C) and read on the next call with
        the same arguments when ``resume`` is true; removed once the run completes.
    config : dict, optional
        Resolved configuration stored as provenance in the packing.
    search_step : float, optional
        Length [m] of the path pieces searched at once; default ``2 x`` the 5 % radius quantile.
        It changes speed only, never the result.

    Returns
    -------
    Packing
    """
    if n_grains is None and fill_height is None:
        raise ValueError("deposition: give n_grains or fill_height (how much to deposit)")
    if n_grains is not None and (not isinstance(n_grains, (int, np.integer)) or n_grains < 1):
        raise ValueError(f"deposition.n_grains: {n_grains!r} must be a positive integer")
    if fill_height is not None and not (fill_height > 0):
        raise ValueError(f"deposition.fill_height: {fill_height!r} must be > 0 (metres)")
    r_max = grading.r_max
    if min(box.lx, box.ly) < 4.0 * r_max:
        raise ValueError(
            f"deposition.box: lateral size {min(box.lx, box.ly):.4g} m is smaller than 4 x the "
            f"largest radius ({4 * r_max:.4g} m); enlarge the box")
    periodic = box.boundary == "periodic"
    walls = box.boundary == "walls"
    eps_abs = search_step if search_step is not None else 2.0 * grading.quantile(0.05)
    target = n_grains if n_grains is not None else np.iinfo(np.int64).max
    z_stop = fill_height if fill_height is not None else math.inf

    cap = int(min(target, 1 << 16)) + 16
    centres = np.zeros((cap, 3))
    radii = np.zeros(cap)
    contacts = np.full((cap, 3), _settle.NO_CONTACT, dtype=np.int32)
    drop_index = np.zeros(cap, dtype=np.int64)
    tree = LooseOctree(box.lx, box.ly, grain_capacity=cap)
    state = np.zeros(3)  # n_settled, top, r_max stored
    counters = np.zeros(_settle.N_COUNTERS, dtype=np.int64)
    n_dropped = 0
    elapsed0 = 0.0

    ckpt = Path(checkpoint) if checkpoint is not None else None
    if ckpt is not None and resume and ckpt.exists():
        from ..io.hdf5 import read_checkpoint

        ck = read_checkpoint(ckpt)
        n = ck["n_settled"]
        cap = max(cap, n + 16)
        centres = np.zeros((cap, 3))
        radii = np.zeros(cap)
        contacts = np.full((cap, 3), _settle.NO_CONTACT, dtype=np.int32)
        drop_index = np.zeros(cap, dtype=np.int64)
        centres[:n], radii[:n] = ck["centres"], ck["radii"]
        contacts[:n], drop_index[:n] = ck["contacts"], ck["drop_index"]
        counters[:] = ck["counters"]
        n_dropped = ck["n_dropped"]
        elapsed0 = ck["seconds"]
        tree = LooseOctree(box.lx, box.ly, grain_capacity=cap)
        tree.insert_all(centres[:n], radii[:n])
        state[:] = (n, float((centres[:n, 2] + radii[:n]).max()) if n else 0.0,
                    float(radii[:n].max()) if n else 0.0)

    stack_node = np.zeros(8 * (MAX_DEPTH + 2), dtype=np.int32)
    stack_box = np.zeros((8 * (MAX_DEPTH + 2), 4))
    cand_cap = 4096
    cand_idx = np.zeros(cand_cap, dtype=np.int32)
    cand_sx = np.zeros(cand_cap)
    cand_sy = np.zeros(cand_cap)

    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=n_grains, initial=int(state[0]), unit="grain", desc="deposition",
                   dynamic_ncols=True)
    t0 = time.perf_counter()
    block_k = -1
    try:
        while int(state[0]) < target and state[1] < z_stop:
            k = n_dropped // BLOCK
            if k != block_k:
                dr, dx, dy, dt = _draw_block(grading, box, seed, k, r_max)
                block_k = k
            j0 = n_dropped - k * BLOCK
            j1 = min(BLOCK, j0 + BATCH, j0 + (target - int(state[0])))
            n_before = int(state[0])
            j, code = _settle.deposit_batch(
                j0, j1, dr, dx, dy, dt, eps_abs, tree.s0, box.lx, box.ly, periodic, walls,
                z_stop, state, centres, radii, contacts, drop_index, tree.child, tree.head,
                tree.nxt, tree.layer_root, tree.n_nodes, stack_node, stack_box, cand_idx, cand_sx,
                cand_sy, counters)
            # drop_index is local to the block: make it global
            n_after = int(state[0])
            drop_index[n_before:n_after] += k * BLOCK
            n_dropped = k * BLOCK + j
            if bar is not None:
                bar.update(n_after - n_before)
            if code == 1:
                if n_after >= centres.shape[0]:
                    new = 2 * centres.shape[0]
                    centres = _grow(centres, new, 0.0)
                    radii = _grow(radii, new, 0.0)
                    contacts = _grow(contacts, new, _settle.NO_CONTACT)
                    drop_index = _grow(drop_index, new, 0)
                tree.ensure(centres.shape[0], state[1] + 4 * r_max)
                if tree.n_nodes[0] + 64 > tree.child.shape[0]:
                    tree.grow_nodes()
            elif code == 2:
                cand_cap *= 2
                cand_idx = np.zeros(cand_cap, dtype=np.int32)
                cand_sx = np.zeros(cand_cap)
                cand_sy = np.zeros(cand_cap)
    except KeyboardInterrupt:
        if ckpt is not None:
            from ..io.hdf5 import write_checkpoint

            n = int(state[0])
            write_checkpoint(ckpt, centres[:n], radii[:n], contacts[:n], drop_index[:n],
                             counters, n_dropped, elapsed0 + time.perf_counter() - t0)
        raise
    finally:
        if bar is not None:
            bar.close()
    seconds = elapsed0 + time.perf_counter() - t0
    n = int(state[0])
    stats = DepositionStats(
        n_dropped=n_dropped, n_settled=n,
        n_cycling_discarded=int(counters[_settle.C_CYCLING]),
        n_marginal=int(counters[_settle.C_MARGINAL]),
        n_two_contact_rest=int(counters[_settle.C_TWO_REST]),
        n_on_floor=int(counters[_settle.C_FLOOR]),
        candidates_tested=int(counters[_settle.C_TESTED]),
        nodes_visited=int(counters[_settle.C_NODES]),
        queries=int(counters[_settle.C_QUERIES]),
        motions=int(counters[_settle.C_EVENTS]),
        seconds=seconds, tree_bytes=tree.nbytes())
    if ckpt is not None and ckpt.exists():
        ckpt.unlink()
    return Packing(centres=centres[:n].copy(), radii=radii[:n].copy(),
                   supports=contacts[:n].copy(), drop_index=drop_index[:n].copy(), box=box,
                   grading=grading.to_attrs(), seed=int(seed), stats=stats.to_attrs(),
                   config=config or {})


def _grow(a: np.ndarray, n: int, fill) -> np.ndarray:
    out = np.full((n,) + a.shape[1:], fill, dtype=a.dtype)
    out[: a.shape[0]] = a
    return out
