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
import statistics
import time
from pathlib import Path

import numpy as np

from sedflow import Box, Grading, deposit
from sedflow.data import read_table
from sedflow.pipeline.config import table1_mixture

HERE = Path(__file__).resolve().parent
NOTES = """\
Notes. Porosity agrees with Pilotti's Table II within 1 % for every mixture (his own comparison
with Dexter & Tanner's measurements allowed 3 %), and falls from A to F as his does; S is 1–2.5
% below his values (his S presumably from the same formula on his plugs; ours is within 1.5 % of
Dexter & Tanner's measured S for B–F). Exact-contact coordination is 6.0 by construction (each
grain adds three supports); Pilotti's 6.4–6.7 need a near-contact tolerance of a few per cent of
the diameter, which he does not state (`--gap` sets ours; for mixture A, 20,000 grains, seed 1:
C = 6.00 / 6.13 / 6.26 / 6.39 / 6.66 at gaps 0 / 1 / 2 / 3 / 5 % of r_i + r_j, so his 6.43
matches a ~3 % tolerance). For the fractal series Pilotti writes that at fixed Rmax/rmin,
increasing n "does not lead to a decrease of φ"; here φ falls from n = 0.5 to n = 2 and then
levels off. The plug margin (5 median diameters) is small compared with the largest grains at
large n (10 R50 ≈ 1.3 Rmax at n = 3), so the wall effect of the large grains is not fully
excluded there.
"""
def reference_table(name: str) -> dict:
    """Rows of a packaged reference CSV (``sedflow.data``) keyed by mixture."""
    _, rows = read_table(name)
    return {r[0]: [float(x) for x in r[1:]] for r in rows}


def realisations(g: Grading, boundary: str, side_r50: float, height_r50: float, seeds,
                 keep_first: list | None = None):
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
        if keep_first is not None and not keep_first:
            keep_first.append(p)
    return out


def figures(fig_dir: Path, table2_rows: dict, pub: dict, meas: dict, beds: dict,
            vpr: float = 4.0) -> list[str]:
    """Figures analogous to Pilotti's 4 (computed vs measured), 5 and 7 (vertical
    cross-sections of the plugs) and 8 (porosity against radius around the plug centre)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from sedflow.grains import map_grains, void_indicator
    from sedflow.grains.characterize import radial_porosity

    fig_dir.mkdir(parents=True, exist_ok=True)
    made = []
    # Figure 4: porosity and S against the measured values, C and M against porosity
    names = [k for k in "ABCDEF" if k in table2_rows]
    phi = np.array([statistics.mean(r["porosity"] for r in table2_rows[k]) for k in names])
    S = np.array([statistics.mean(r["specific_surface_per_m"] for r in table2_rows[k])
                  for k in names])
    C = np.array([statistics.mean(r["coordination_gap"] for r in table2_rows[k]) for k in names])
    M = np.array([max(r["max_contacts_exact"] for r in table2_rows[k]) for k in names])
    fig, ax = plt.subplots(1, 4, figsize=(14, 3.4))
    pm = np.array([meas[k][0] for k in names]) if meas else phi
    sm = np.array([meas[k][1] for k in names]) if meas else S
    for a, x, y, py, lab in ((ax[0], pm, phi, [pub[k][0] for k in names], "φ"),
                             (ax[1], sm, S, [pub[k][1] for k in names], "S [1/m]")):
        lim = [min(x.min(), y.min()) * 0.97, max(x.max(), y.max()) * 1.03]
        a.plot(lim, lim, "k-", lw=0.8)
        a.fill_between(lim, np.array(lim) * 0.97, np.array(lim) * 1.03, color="0.9")
        a.plot(x, y, "o", label="sedflow")
        a.plot(x, py, "s", mfc="none", label="Pilotti 1998")
        a.set_xlabel(f"{lab} measured (Dexter & Tanner)")
        a.set_ylabel(f"{lab} computed")
        a.legend(fontsize=7)
    ax[2].plot(phi, C, "o", label="sedflow (gap tol.)")
    ax[2].plot([pub[k][0] for k in names], [pub[k][2] for k in names], "s", mfc="none",
               label="Pilotti 1998")
    ax[2].set_xlabel("φ")
    ax[2].set_ylabel("coordination C")
    ax[2].legend(fontsize=7)
    ax[3].plot(phi, M, "o", label="sedflow")
    ax[3].plot([pub[k][0] for k in names], [pub[k][3] for k in names], "s", mfc="none",
               label="Pilotti 1998")
    ax[3].set_xlabel("φ")
    ax[3].set_ylabel("max contacts M")
    ax[3].legend(fontsize=7)
    for a, t in zip(ax, "abcd", strict=True):
        a.set_title(f"(4{t})")
    fig.tight_layout()
    fig.savefig(fig_dir / "fig4_table2.png", dpi=110)
    plt.close(fig)
    made.append("fig4_table2.png")
    # Figures 5 and 7: vertical cross-sections through the plugs; Figure 8: REV curve
    keys = list(beds)
    fig, ax = plt.subplots(1, len(keys), figsize=(2.3 * len(keys), 3.6))
    rev = {}
    for a, key in zip(np.atleast_1d(ax), keys, strict=True):
        p = beds[key]
        img = void_indicator(map_grains(p), voxels_per_radius=vpr, region="interior")
        mid = img.alpha.shape[1] // 2
        h = img.voxel_size * 1e3
        a.imshow(img.alpha[:, mid, :].T, origin="lower", cmap="gray",
                 extent=(0, img.alpha.shape[0] * h, 0, img.alpha.shape[2] * h))
        a.set_title(key, fontsize=9)
        a.set_xticks([])
        a.set_yticks([])
        rev[key] = radial_porosity(img, r50=float(np.median(p.radii)))
    fig.tight_layout()
    fig.savefig(fig_dir / "fig5_7_sections.png", dpi=110)
    plt.close(fig)
    made.append("fig5_7_sections.png")
    fig, a = plt.subplots(figsize=(5, 3.5))
    for key, r in rev.items():
        a.plot(r["r_over_r50"], r["porosity"], label=key)
    a.set_xlabel("r / R50")
    a.set_ylabel("porosity of the ball")
    a.set_ylim(0, 1)
    a.legend(fontsize=7, ncol=2)
    a.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(fig_dir / "fig8_rev.png", dpi=110)
    plt.close(fig)
    made.append("fig8_rev.png")
    return made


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
    ap.add_argument("--no-figures", action="store_true")
    args = ap.parse_args()
    seeds = range(1, args.seeds + 1)
    pub = reference_table("table2_pilotti.csv")
    meas = reference_table("table1_measured.csv")
    lines = [
        "# Reproduction of Pilotti (1998), Tables II and III",
        "",
        f"Command: `python scripts/reproduce_pilotti1998.py --boundary {args.boundary} "
        f"--side {args.side:g} --height {args.height:g} --seeds {args.seeds}`",
        "",
        f"Box {args.side:g} R50 square, {args.boundary} lateral boundaries, with the number "
        f"of grains of a bed {args.height:g} R50 high; statistics on the plug 5 median "
        "diameters from floor, free top"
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
    table2_rows, beds = {}, {}
    for name in "ABCDEF":
        g = Grading.tabulated(*table1_mixture(name))
        keep: list = []
        rs = realisations(g, args.boundary, args.side, args.height, seeds, keep)
        table2_rows[name], beds[f"mixture {name}"] = rs, keep[0]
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
        keep = []
        rs = realisations(g, args.boundary, args.side, args.height, seeds, keep)
        if n in (0.5, 1.5, 3.0):
            beds[f"fractal n={n:g}"] = keep[0]
        lines.append(
            f"| {n:g} | {int(statistics.mean(r['n_grains'] for r in rs))} | "
            f"{fmt([r['porosity'] for r in rs], 4)} | "
            f"{fmt([r['specific_surface_per_m'] for r in rs], 0)} | "
            f"{fmt([r['coordination_exact'] for r in rs], 2)} | "
            f"{fmt([r['coordination_gap'] for r in rs], 2)} | "
            f"{max(r['max_contacts_exact'] for r in rs)} | "
            f"{max(r['max_contacts_gap'] for r in rs)} |")
        print(lines[-1], flush=True)
    lines += ["", NOTES]
    if not args.no_figures:
        fig_dir = args.out.parent / "figures"
        made = figures(fig_dir, table2_rows, pub, meas, beds)
        lines += ["", "## Figures", ""] + [f"![{m}](figures/{m})" for m in made]
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text("\n".join(lines) + "\n")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
