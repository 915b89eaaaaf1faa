"""Reproduce Pilotti (1998) Table II (mixtures A-F of Table I) and the fractal series of
Table III (n = 0.5 ... 3, Rmax/rmin = 10), four realisations each, and write Markdown tables
beside the published values.

As in the paper, grains settle in a rectangular vessel with walls (``--boundary walls``,
default) of side L = 90 R50 (Fig. 3: L/R50 ~ 90) and the statistics are taken on the plug
five median diameters away from the walls, the floor and the free top. ``--boundary
periodic`` removes the wall effect instead (the whole cross-section is usable).

Usage: ``python scripts/reproduce_pilotti1998.py [--out docs/reproduction.md] [--seeds 4]``
"""

from __future__ import annotations

import argparse
import csv
import statistics
import time
from pathlib import Path

import numpy as np

from sedflow import Box, Grading, deposit
from sedflow.pipeline.config import table1_mixture

HERE = Path(__file__).resolve().parent
REFERENCE = HERE.parent.parent / "shared" / "reference"


def published():
    path = REFERENCE / "table2_pilotti.csv"
    if not path.exists():
        return {}
    rows = list(csv.reader(ln for ln in path.open() if not ln.startswith("#")))
    return {r[0]: [float(x) for x in r[1:]] for r in rows[1:]}


def measured():
    path = REFERENCE / "table1_measured.csv"
    if not path.exists():
        return {}
    rows = list(csv.reader(ln for ln in path.open() if not ln.startswith("#")))
    return {r[0]: [float(x) for x in r[1:]] for r in rows[1:]}


def realisations(g: Grading, boundary: str, side_r50: float, height_r50: float, seeds):
    r50 = g.quantile(0.5)
    L = side_r50 * r50
    # grains for a bed of the requested height at solid fraction ~0.6
    r3 = float(np.mean(g.sample(200_000, np.random.default_rng(0)) ** 3))
    n = int(L * L * height_r50 * r50 * 0.6 / (4.0 / 3.0 * np.pi * r3))
    out = []
    for seed in seeds:
        t = time.perf_counter()
        p = deposit(g, Box(L, L, boundary), n_grains=n, seed=seed)
        s = p.summary()
        s["seconds"] = time.perf_counter() - t
        out.append(s)
    return out


def fmt(vals, digits):
    m = statistics.mean(vals)
    sd = statistics.stdev(vals) if len(vals) > 1 else 0.0
    return f"{m:.{digits}f} ± {sd:.{digits}f}"


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=HERE.parent / "docs" / "reproduction.md")
    ap.add_argument("--seeds", type=int, default=4)
    ap.add_argument("--boundary", choices=("walls", "periodic"), default="walls")
    ap.add_argument("--side", type=float, default=90.0, help="box side in median radii")
    ap.add_argument("--height", type=float, default=90.0,
                    help="bed height in median radii (sets the number of grains)")
    ap.add_argument("--gap", type=float, default=1e-3,
                    help="near-contact gap tolerance (relative) for C and M")
    args = ap.parse_args()
    seeds = range(1, args.seeds + 1)
    pub, meas = published(), measured()
    lines = [
        "# Reproduction of Pilotti (1998), Tables II and III",
        "",
        f"Command: `python scripts/reproduce_pilotti1998.py --boundary {args.boundary} "
        f"--side {args.side:g} --height {args.height:g} --seeds {args.seeds}`",
        "",
        f"Box {args.side:g} R50 square, {args.boundary} lateral boundaries, with the number "
        f"of grains of a bed {args.height:g} R50 high; statistics on the plug 5 median diameters from floor, free top"
        + (" and walls" if args.boundary == "walls" else "")
        + f"; mean ± standard deviation over {args.seeds} realisations (seeds 1..{args.seeds}). "
        "Porosity exact on the spheres; S = 3(1-φ)Σr²/Σr³ over the plug's grains; C and M "
        f"exact (recorded supports) and with a near-contact gap of {args.gap:g}·(r_i+r_j).",
        "",
        "## Table II: mixtures A–F of Table I",
        "",
        "| mixture | grains | φ (sedflow) | φ Pilotti | Δφ | φ measured | S [1/m] | S Pilotti "
        "| C exact | C gap | C Pilotti | M exact | M gap | M Pilotti |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for name in "ABCDEF":
        g = Grading.tabulated(*table1_mixture(name))
        rs = realisations(g, args.boundary, args.side, args.height, seeds)
        phi = [r["porosity"] for r in rs]
        pp = pub.get(name, [np.nan] * 4)
        lines.append(
            f"| {name} | {int(statistics.mean(r['n_grains'] for r in rs))} | {fmt(phi, 4)} | "
            f"{pp[0]:.3f} | {100 * (statistics.mean(phi) / pp[0] - 1):+.1f} % | "
            f"{meas.get(name, [np.nan])[0]:.4f} | "
            f"{fmt([r['specific_surface_per_m'] for r in rs], 1)} | {pp[1]:.1f} | "
            f"{fmt([r['coordination_exact'] for r in rs], 2)} | "
            f"{fmt([r['coordination_gap'] for r in rs], 2)} | {pp[2]:.2f} | "
            f"{max(r['max_contacts_exact'] for r in rs)} | "
            f"{max(r['max_contacts_gap'] for r in rs)} | {int(pp[3])} |")
        print(lines[-1], flush=True)
    lines += [
        "",
        "## Table III conditions: fractal grading, eq. (9), Rmax/rmin = 10",
        "",
        "(The paper's Table III values are not in the available copy; these are ours.)",
        "",
        "| n | grains | φ | S [1/m] | C exact | C gap | M exact | M gap |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for n in (0.5, 1.0, 1.5, 2.0, 2.5, 3.0):
        g = Grading.fractal(1e-4, 1e-3, n)
        rs = realisations(g, args.boundary, args.side, args.height, seeds)
        lines.append(
            f"| {n:g} | {int(statistics.mean(r['n_grains'] for r in rs))} | "
            f"{fmt([r['porosity'] for r in rs], 4)} | "
            f"{fmt([r['specific_surface_per_m'] for r in rs], 0)} | "
            f"{fmt([r['coordination_exact'] for r in rs], 2)} | "
            f"{fmt([r['coordination_gap'] for r in rs], 2)} | "
            f"{max(r['max_contacts_exact'] for r in rs)} | "
            f"{max(r['max_contacts_gap'] for r in rs)} |")
        print(lines[-1], flush=True)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text("\n".join(lines) + "\n")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
