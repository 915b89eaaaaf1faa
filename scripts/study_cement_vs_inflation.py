"""Permeability against porosity of mixture D for the two diagenesis models: radius inflation
(pressure solution) and crystal growth (cement, p = 1 and a small p), with Kozeny-Carman.

Reads the results tables of the studies ``configs/studies/inflation.yaml``,
``inflation_matched.yaml`` and ``cementation.yaml`` (run them first with ``pipeline sweep``),
prints one row per point (voxel porosity and k_inf, mean +- std over the seeds whose ladder
was accepted, ``n`` = accepted / run, and the mean extrapolation uncertainty) and plots k_inf
against the voxel porosity::

    python scripts/study_cement_vs_inflation.py --out docs/figures/study_cement_vs_inflation.png
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np


def _points(path: Path, keys: list[str]):
    import pandas as pd

    t = pd.read_csv(path)
    t = t[t["status"] == "ok"]
    rows = []
    for vals, g in t.groupby(keys, sort=True):
        vals = vals if isinstance(vals, tuple) else (vals,)
        acc = g[np.isfinite(g["k_inf_m2"])]  # ladders that extrapolate refuses have no k_inf
        rows.append(dict(zip(keys, vals, strict=True), n=f"{len(acc)}/{len(g)}",
                         phi=g["porosity_voxels"].mean(), phi_std=g["porosity_voxels"].std(),
                         k=acc["k_inf_m2"].mean(), k_std=acc["k_inf_m2"].std(),
                         k_unc=acc["k_inf_uncertainty_m2"].mean(),
                         kc=g["kozeny_carman_m2"].mean()))
    return rows


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--studies", type=Path, default=Path("runs/studies"))
    p.add_argument("--out", type=Path, default=Path("study_cement_vs_inflation.png"))
    args = p.parse_args(argv)
    infl = []
    for name in ("inflation", "inflation_matched"):
        f = args.studies / name / "results.csv"
        if f.exists():
            infl += _points(f, ["mapping.0.inflate.factor"])
    cem = _points(args.studies / "cementation" / "results.csv",
                  ["cement.fraction", "cement.sticking_probability"])
    print("model                      n    voxel porosity     k_inf [1e-8 m^2] (std; mean +-)   "
          "Kozeny-Carman")
    for r in sorted(infl, key=lambda r: -r["phi"]):
        print(f"inflation x{r['mapping.0.inflate.factor']:<5g}           {r['n']}  "
              f"{r['phi']:.4f} +- {r['phi_std']:.4f}  {r['k'] / 1e-8:.4f} ({r['k_std'] / 1e-8:.4f};"
              f" {r['k_unc'] / 1e-8:.4f})        {r['kc'] / 1e-8:.4f}")
    for r in sorted(cem, key=lambda r: (-r["cement.sticking_probability"], -r["phi"])):
        print(f"cement {r['cement.fraction']:.0%}, p = {r['cement.sticking_probability']:<5g}"
              f"      {r['n']}  {r['phi']:.4f} +- {r['phi_std']:.4f}  {r['k'] / 1e-8:.4f} "
              f"({r['k_std'] / 1e-8:.4f}; {r['k_unc'] / 1e-8:.4f})        {r['kc'] / 1e-8:.4f}")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.4, 4.6))
    series = [("inflation (pressure solution)", sorted(infl, key=lambda r: r["phi"]), "o-",
               "C0")]
    for pstick, mk, col in ((1.0, "s-", "C3"), (0.05, "^-", "C2")):
        pts = sorted([r for r in cem if r["cement.sticking_probability"] == pstick],
                     key=lambda r: r["phi"])
        base = [r for r in infl if r["mapping.0.inflate.factor"] == 1.0]
        series.append((f"cement, crystals R50/2, p = {pstick:g}", base + pts, mk, col))
    for label, pts, mk, col in series:
        ax.errorbar([r["phi"] for r in pts], [r["k"] for r in pts],
                    yerr=[np.hypot(r["k_std"], r["k_unc"]) for r in pts], fmt=mk, color=col,
                    label=label, capsize=3, ms=5)
    # Kozeny-Carman through the uncemented point: k = C phi^3 / (1 - phi)^2 (grains' Sauter
    # diameter, as the run summaries use it)
    base = [r for r in infl if r["mapping.0.inflate.factor"] == 1.0]
    if base:
        b = base[0]
        c = b["kc"] * (1 - b["phi"]) ** 2 / b["phi"] ** 3
        phi = np.linspace(0.14, 0.40, 100)
        ax.plot(phi, c * phi**3 / (1 - phi) ** 2, "k--", lw=1, label="Kozeny-Carman")
    ax.set_yscale("log")
    ax.set_xlabel("voxel porosity")
    ax.set_ylabel("k_inf [m$^2$]")
    ax.set_title("mixture D: permeability against porosity, two diagenesis models")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3, which="both")
    args.out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(args.out, dpi=130, bbox_inches="tight")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
