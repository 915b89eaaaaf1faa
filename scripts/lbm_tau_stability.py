"""Stability and step counts of the D3Q19 TRT flow solver at low relaxation time tau.

Usage
-----
NUMBA_NUM_THREADS=1 python scripts/lbm_tau_stability.py [--n 48] [--radius 4] [--seed 1]
    [--taus 0.505 0.51 0.52 0.55 0.6 0.7 1.0] [--tol 1e-4] [--max-steps 20000]
    [--dense 0.33] [--loose 0.60]

Builds two beds of random overlapping spheres (radius ``--radius`` voxels, centres from a seeded
numpy RNG) in a box of ``--n``^3 voxels, periodic on all three axes: a DENSE one (porosity about
``--dense``) and a LOOSE one (about ``--loose``).  For each bed and each tau it runs
``sedflow.lbm.permeability(alpha, h, "z", tau=tau, tol=..., boundary="periodic")`` with the
default TRT magic Lambda = 3/16 (tau_minus = 1/2 + Lambda / (tau - 1/2)), halfway bounce-back,
float32, the automatic force, and a ``--max-steps`` cap; divergence (FloatingPointError) is caught.

Prints one row per run: bed, porosity, tau, tau_minus, status (converged / diverged / max_steps),
steps, wall seconds, k (lattice units, voxel^2, and m^2 for voxel size ``--h``), the relative
difference of k from the tau = 0.6 value of the same bed, and max |u| in lattice units
(``FlowResult.mach * c_s``, c_s = 1/sqrt(3)).  ``uptime`` is printed at start and end (the
wall times depend on the machine's load); the thread count is NUMBA_NUM_THREADS from the
environment.
"""

from __future__ import annotations

import argparse
import math
import os
import subprocess
import sys
import time
import warnings

import numpy as np

from sedflow.lbm import permeability

MAGIC = 3.0 / 16.0


def sphere_bed(n: int, radius: float, target: float, seed: int) -> np.ndarray:
    """Void indicator (uint8, 1 pore) of random overlapping spheres in a periodic n^3 box, adding
    spheres one at a time until the porosity is at or below ``target``."""
    rng = np.random.default_rng(seed)
    alpha = np.ones((n, n, n), np.uint8)
    r = int(math.ceil(radius))
    off = np.arange(-r, r + 1)
    dx, dy, dz = np.meshgrid(off, off, off, indexing="ij")
    ball = dx**2 + dy**2 + dz**2 <= radius**2
    dx, dy, dz = dx[ball], dy[ball], dz[ball]
    while alpha.mean() > target:
        c = rng.integers(0, n, 3)
        alpha[(c[0] + dx) % n, (c[1] + dy) % n, (c[2] + dz) % n] = 0
    return alpha


def uptime() -> str:
    try:
        return subprocess.run(["uptime"], capture_output=True, text=True).stdout.strip()
    except OSError:
        return "uptime unavailable"


def run_one(alpha, h, tau, args) -> dict:
    t0 = time.perf_counter()
    row = dict(tau=tau, tau_minus=0.5 + MAGIC / (tau - 0.5), steps=-1, k_lu=math.nan,
               umax=math.nan)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            res = permeability(alpha, h, "z", tau=tau, tol=args.tol, max_steps=args.max_steps,
                               boundary="periodic", progress=False)
    except FloatingPointError as exc:
        row.update(status="diverged", note=str(exc))
    else:
        row.update(status="converged" if res.converged else "max_steps", steps=res.steps[0],
                   k_lu=res.k_lu if res.converged else res.tensor_last_lu[2, 2],
                   umax=res.mach / math.sqrt(3.0), note="")
    row["wall"] = time.perf_counter() - t0
    return row


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--n", type=int, default=48)
    p.add_argument("--radius", type=float, default=4.0)
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--h", type=float, default=1e-4, help="voxel size (m) for k in m^2")
    p.add_argument("--taus", type=float, nargs="+", default=[0.505, 0.51, 0.52, 0.55, 0.6, 0.7,
                                                             1.0])
    p.add_argument("--tol", type=float, default=1e-4)
    p.add_argument("--max-steps", type=int, default=20000)
    p.add_argument("--dense", type=float, default=0.33)
    p.add_argument("--loose", type=float, default=0.60)
    args = p.parse_args()

    print("uptime (start):", uptime())
    print(f"NUMBA_NUM_THREADS={os.environ.get('NUMBA_NUM_THREADS', '(unset)')}  n={args.n}  "
          f"radius={args.radius}  seed={args.seed}  tol={args.tol}  max_steps={args.max_steps}  "
          f"boundary=periodic  walls=halfway  dtype=float32  Lambda=3/16", flush=True)
    beds = {"dense": sphere_bed(args.n, args.radius, args.dense, args.seed),
            "loose": sphere_bed(args.n, args.radius, args.loose, args.seed + 1)}
    # warm-up (JIT compilation) on a tiny image, excluded from the timings
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        permeability(beds["loose"][:16, :16, :16], args.h, "z", tau=1.0, tol=1e-2,
                     max_steps=200, boundary="periodic", progress=False)

    rows = []
    for name, alpha in beds.items():
        for tau in args.taus:
            r = run_one(alpha, args.h, tau, args)
            r.update(bed=name, porosity=float(alpha.mean()))
            rows.append(r)
            print(f"  done {name} tau={tau}: {r['status']} {r['steps']} steps "
                  f"{r['wall']:.1f} s", file=sys.stderr, flush=True)

    hdr = (f"{'bed':6} {'poros':>6} {'tau':>6} {'tau_-':>7} {'status':>9} {'steps':>6} "
           f"{'wall_s':>7} {'k_lu':>11} {'k_m2':>11} {'dk/k0.6':>10} {'max|u|_lu':>10}")
    print(hdr)
    print("-" * len(hdr))
    for r in rows:
        ref = [q for q in rows if q["bed"] == r["bed"] and abs(q["tau"] - 0.6) < 1e-12
               and q["status"] == "converged"]
        dk = r["k_lu"] / ref[0]["k_lu"] - 1.0 if ref else math.nan
        print(f"{r['bed']:6} {r['porosity']:6.3f} {r['tau']:6.3f} {r['tau_minus']:7.3f} "
              f"{r['status']:>9} {r['steps']:6d} {r['wall']:7.1f} {r['k_lu']:11.4e} "
              f"{r['k_lu'] * args.h**2:11.4e} {dk:10.2e} {r['umax']:10.3e}")
    for r in rows:
        if r["note"]:
            print(f"note {r['bed']} tau={r['tau']}: {r['note']}")
    print("(k of a max_steps row is the last, unconverged estimate)")
    print("uptime (end):", uptime())


if __name__ == "__main__":
    main()
