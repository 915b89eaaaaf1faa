"""Resolution ladder of a cemented mixture D plug: how fine the voxels must be for the crystals.

The packing and plug of ``configs/mixtureD.yaml`` (32 x 32 x ``--height`` R50), cemented to
``--fraction`` of the slab's pore volume with crystals of each ``--radii`` (R50, p = 1), each
solved at ``--resolutions`` voxels per R50 with the exact surfaces (CLI, halfway gaps, tunnel
links closed; tau 0.6), and each ladder extrapolated with :func:`sedflow.lbm.extrapolate`.
Prints k, the crystal radius in voxels and each rung's difference from the finest::

    python scripts/cement_resolution.py --radii 0.25 0.5 --resolutions 4 6 8
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from mixtureD_resolution import ROOT, packing_of  # noqa: E402
from sedflow.cement import cemented_grains, grow_cement  # noqa: E402
from sedflow.grains import map_grains, void_indicator, wall_distances  # noqa: E402
from sedflow.lbm import extrapolate, permeability  # noqa: E402
from sedflow.pipeline.cementation import cement_slab  # noqa: E402
from sedflow.pipeline.config import load_config  # noqa: E402


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--fraction", type=float, default=0.10)
    p.add_argument("--radii", type=float, nargs="+", default=[0.25, 0.5])
    p.add_argument("--resolutions", type=float, nargs="+", default=[4, 6, 8])
    p.add_argument("--height", type=float, default=20.0)
    p.add_argument("--tol", type=float, default=2e-5)
    p.add_argument("--run-dir", type=Path, default=Path("runs/mixtureD"))
    args = p.parse_args(argv)
    print(subprocess.run(["uptime"], capture_output=True, text=True).stdout.strip())
    packing = packing_of(args.run_dir)
    r50 = float(np.median(packing.radii))
    print("radius_R50  vpr  a/voxel  image          porosity_vox  k [m^2]        steps  "
          "tunnel/boundary links  s")
    for radius in args.radii:
        cfg = load_config(ROOT / "configs" / "mixtureD.yaml",
                          [f"cement.fraction={args.fraction}", f"cement.radius={radius}"])
        cem = grow_cement(packing, args.fraction, radius * r50, slab=cement_slab(cfg, packing),
                          seed=cfg.seed, progress=False)
        grains = cemented_grains(map_grains(packing, []), cem)
        lo, hi = np.asarray(grains.interior_lo), np.asarray(grains.interior_hi)
        region = (tuple(lo), (hi[0], hi[1], lo[2] + args.height * r50))
        ladder = []
        for vpr in args.resolutions:
            img = void_indicator(grains, voxels_per_radius=vpr, region=region)
            w = wall_distances(grains, img)
            t = time.perf_counter()
            r = permeability(img.alpha, img.voxel_size, "z", boundary=w.boundary, walls=w,
                             tau=0.6, tol=args.tol, progress=False, max_steps=100_000)
            ladder.append((img.voxel_size, r.k_m2, r.convergence_error[0]))
            print(f"{radius:10g} {vpr:4g}  {radius * vpr:7.2f}  {'x'.join(map(str, img.shape)):<13}"
                  f"  {img.alpha.mean():.4f}        {r.k_m2:.6e}  {r.steps[0]:5d}  "
                  f"{w.n_tunnel}/{w.n_links}  {time.perf_counter() - t:6.1f}", flush=True)
        h, k, e = (np.array(v) for v in zip(*ladder, strict=True))
        ex = extrapolate(h, k, k_err=e * k, max_relative_uncertainty=0.05)
        print(f"  radius {radius:g} R50, {cem.n_crystals:,} crystals: k_inf = {ex.k_inf:.4e} +- "
              f"{100 * ex.relative_uncertainty:.2f} % (accepted {ex.accepted}; {ex.reason})")
        print("  against the finest rung: " + "  ".join(
            f"vpr {v:g}: {kk / k[-1] - 1:+.2%}" for v, kk in zip(args.resolutions, k,
                                                                 strict=True)))
    print(subprocess.run(["uptime"], capture_output=True, text=True).stdout.strip())


if __name__ == "__main__":
    main()
