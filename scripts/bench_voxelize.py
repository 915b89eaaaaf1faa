"""Benchmark of the void indicator: a 512^3 image from 1e5 deposited grains.

Prints voxels/s (median of runs) and, measured in the same run, a machine reference: the
time to fill and to copy a 512^3 uint8 array with numpy (memory bandwidth), so that numbers
from different machines can be compared.

    python scripts/bench_voxelize.py [--n 512] [--grains 100000] [--runs 3] [--supersample 1]
"""

from __future__ import annotations

import argparse
import statistics
import time

import numba
import numpy as np

from sedflow import Box, Grading, deposit
from sedflow.grains import map_grains, void_indicator


def _median_time(fn, runs):
    ts = []
    for _ in range(runs):
        t0 = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t0)
    return statistics.median(ts), ts


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=512, help="voxels per side")
    ap.add_argument("--grains", type=int, default=100_000)
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--supersample", type=int, default=1)
    ap.add_argument("--seed", type=int, default=7)
    args = ap.parse_args(argv)

    r = 1e-3
    # lateral side so that the bed is about as high as it is wide (porosity ~0.42)
    side = (args.grains * 4.0 / 3.0 * np.pi * r**3 / 0.58) ** (1.0 / 3.0)
    side = round(side, 4)
    t0 = time.perf_counter()
    packing = deposit(Grading.monodisperse(r), Box(side, side, "periodic"),
                      n_grains=args.grains, seed=args.seed)
    t_dep = time.perf_counter() - t0
    grains = map_grains(packing)
    h = side / args.n
    region = ((0.0, 0.0, 0.0), (side, side, args.n * h))
    n_vox = args.n**3

    def run():
        return void_indicator(grains, voxel_size=h, region=region,
                              supersample=args.supersample)

    t0 = time.perf_counter()
    im = run()  # includes JIT compilation or cache load
    t_first = time.perf_counter() - t0
    med, ts = _median_time(run, args.runs)

    ref = np.empty((args.n,) * 3, dtype=np.uint8)
    t_fill, _ = _median_time(lambda: ref.fill(1), 5)
    dst = np.empty_like(ref)
    t_copy, _ = _median_time(lambda: np.copyto(dst, ref), 5)

    print(f"grains: {packing.n_grains} (deposited in {t_dep:.2f} s), box {side} m, "
          f"bed height {packing.height:.4f} m")
    print(f"image: {im.shape}, voxel {h:.4g} m = {r / h:.2f} voxels/radius, "
          f"supersample {args.supersample}, porosity {im.porosity():.4f}, "
          f"images painted {im.provenance['n_images_painted']}")
    print(f"threads: {numba.get_num_threads()}")
    print(f"first call (JIT/cache load): {t_first:.3f} s")
    print(f"void_indicator runs: {', '.join(f'{t:.3f}' for t in ts)} s; "
          f"median {med:.3f} s = {n_vox / med / 1e6:.1f} Mvoxel/s")
    print(f"machine reference ({args.n}^3 uint8): fill {t_fill * 1e3:.1f} ms "
          f"({n_vox / t_fill / 1e9:.2f} GB/s), copy {t_copy * 1e3:.1f} ms "
          f"({2 * n_vox / t_copy / 1e9:.2f} GB/s read+write); "
          f"void_indicator = {med / t_fill:.1f} fills")


if __name__ == "__main__":
    main()
