"""Rmax/rmin = 100 at the same bed height for every N (the box area grows with N).

Separates the data structure's scaling from the physics of a deeper bed (in a taller bed
the smallest grains sieve further down). Prints grains/s beside the machine reference of
``bench_deposition.py`` (dependent random reads/s), measured around each run.

Usage: ``python scripts/bench_deposition_wide.py``
"""

import math
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_deposition import random_access_rate  # noqa: E402
from sedflow import Box, Grading, deposit  # noqa: E402

g = Grading.fractal(1e-5, 1e-3, 1.6)
L0 = 6e-3
deposit(g, Box(L0, L0), n_grains=100, seed=0)
for n in (100000, 1000000):
    L = L0 * math.sqrt(n / 100000)
    ref = random_access_rate()
    p = deposit(g, Box(L, L), n_grains=n, seed=1)
    ref = 0.5 * (ref + random_access_rate())
    st = p.stats
    N = st["n_settled"]
    rate = N / st["seconds"]
    print(f"N={n} box={L*1e3:.1f} mm height={p.height*1e3:.1f} mm {rate:.0f} grains/s "
          f"ref {ref/1e6:.1f} M/s reads/grain {ref/rate:.0f} motions/g {st['motions']/N:.2f} "
          f"cand/g {st['candidates_tested']/N:.0f} q/g {st['queries']/N:.1f}", flush=True)
