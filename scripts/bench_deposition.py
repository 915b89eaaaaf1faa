"""Benchmark of stage 1 (deposition), single thread.

Prints, for monodisperse, mixture D, fractal n = 1.6 with Rmax/rmin = 10 and 100, at each N:
grains/s (median of ``--repeat`` runs, JIT excluded), octree candidates tested per grain,
queries per grain, and peak memory per grain beyond the output arrays (tracemalloc: NumPy
allocations, which hold all of the engine's storage). It also measures, in the same run,

* the JIT compile time, cold (empty Numba cache) and cached, in fresh subprocesses;
* the machine's reference figure: the random-access rate of this core (a dependent
  pointer chase through 256 MiB, in Numba), so that ``grains/s`` can be quoted as a ratio
  ("dependent memory accesses per grain") that survives a noisy or different machine.

Usage: ``python scripts/bench_deposition.py [--n 100000 1000000] [--repeat 3]``
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
import tracemalloc

os.environ.setdefault("NUMBA_NUM_THREADS", "1")

import numba  # noqa: E402
import numpy as np  # noqa: E402

from sedflow import Box, Grading, deposit  # noqa: E402
from sedflow.pipeline.config import table1_mixture  # noqa: E402

OUTPUT_BYTES_PER_GRAIN = 24 + 8 + 12 + 8  # centres, radii, supports, drop_index


@numba.njit(cache=True)
def _chase(nxt, steps):
    i = 0
    for _ in range(steps):
        i = nxt[i]
    return i


def random_access_rate(mib=256, steps=20_000_000) -> float:
    """Dependent random reads per second through a ``mib`` MiB permutation cycle."""
    n = mib * 2**20 // 8
    rng = np.random.default_rng(0)
    perm = rng.permutation(n)
    nxt = np.empty(n, dtype=np.int64)
    nxt[perm] = np.roll(perm, -1)
    _chase(nxt, 10)
    t = time.perf_counter()
    _chase(nxt, steps)
    return steps / (time.perf_counter() - t)


def compile_times() -> list[tuple[float, float]]:
    """(import seconds, first-call seconds) in a fresh process: cold cache, then cached."""
    code = ("import time; t=time.perf_counter(); from sedflow import Box, Grading, deposit; "
            "t1=time.perf_counter(); "
            "deposit(Grading.monodisperse(1.0), Box(8.0, 8.0), n_grains=50, seed=0); "
            "print(t1-t, time.perf_counter()-t1)")
    with tempfile.TemporaryDirectory() as cache:
        env = dict(os.environ, NUMBA_CACHE_DIR=cache)
        out = []
        for _ in range(2):
            r = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                               text=True, check=True)
            a, b = r.stdout.strip().splitlines()[-1].split()
            out.append((float(a), float(b)))
    return out


def cases():
    r, F = table1_mixture("D")
    return {
        "monodisperse": Grading.monodisperse(1e-3),
        "mixture D": Grading.tabulated(r, F),
        "fractal n=1.6 ratio 10": Grading.fractal(1e-4, 1e-3, 1.6),
        "fractal n=1.6 ratio 100": Grading.fractal(1e-5, 1e-3, 1.6),
    }


def one_run(g: Grading, n: int, seed: int):
    # box ~ 30 median diameters wide (at least 6 Rmax)
    L = max(60.0 * g.quantile(0.5), 6.0 * g.r_max)
    tracemalloc.start()
    tracemalloc.reset_peak()
    base = tracemalloc.get_traced_memory()[0]
    p = deposit(g, Box(L, L, "periodic"), n_grains=n, seed=seed)
    peak = tracemalloc.get_traced_memory()[1] - base
    tracemalloc.stop()
    st = p.stats
    return (st["n_settled"] / st["seconds"], st["candidates_tested"] / st["n_settled"],
            st["queries"] / st["n_settled"], peak / n - OUTPUT_BYTES_PER_GRAIN,
            st["n_cycling_discarded"] + st["n_marginal"], st["motions"] / st["n_settled"])


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, nargs="+", default=[100_000, 1_000_000])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--skip-compile", action="store_true")
    args = ap.parse_args()
    numba.set_num_threads(1)
    print(f"sedflow deposition benchmark  (numba {numba.__version__}, 1 thread)")
    if not args.skip_compile:
        (imp0, cold), (imp1, cached) = compile_times()
        print(f"JIT compile (first deposit call in a fresh process): cold {cold:.1f} s, "
              f"cached {cached:.2f} s; import sedflow {imp1:.2f} s")
    deposit(Grading.monodisperse(1.0), Box(8.0, 8.0), n_grains=50, seed=0)  # warm-up
    print("machine reference: dependent random reads/s through 256 MiB, measured before "
          "each row (M/s column)")
    hdr = (f"{'case':<26}{'N':>9}{'grains/s':>11}{'ref M/s':>9}{'reads/grain':>12}"
           f"{'cand/grain':>11}{'queries/gr':>11}{'motions/gr':>11}{'B/grain':>9}{'odd':>5}")
    print(hdr)
    print("-" * len(hdr))
    for name, g in cases().items():
        for n in args.n:
            ref = random_access_rate()
            runs = [one_run(g, n, seed) for seed in range(1, args.repeat + 1)]
            ref = 0.5 * (ref + random_access_rate())
            rate = statistics.median(r[0] for r in runs)
            print(f"{name:<26}{n:>9}{rate:>11.0f}{ref / 1e6:>9.1f}{ref / rate:>12.0f}"
                  f"{statistics.median(r[1] for r in runs):>11.0f}"
                  f"{statistics.median(r[2] for r in runs):>11.1f}"
                  f"{statistics.median(r[5] for r in runs):>11.1f}"
                  f"{max(r[3] for r in runs):>9.0f}{max(r[4] for r in runs):>5}", flush=True)
    print("grains/s: median of runs (seeds 1..repeat), JIT excluded. reads/grain: machine "
          "reference (mean of before and after the row) / grains/s, the cost of a grain in "
          "dependent memory reads. B/grain: peak traced memory per grain beyond the 52 B of "
          "output arrays. odd: grains discarded (cycling) or settled marginally.")


if __name__ == "__main__":
    main()
