"""Cementation speed on the mixture D bed: crystals per second to 10 % of the pore volume,
beside the machine's random-access rate and the flow solve of the same plug, measured in the
same run.

The packing of ``configs/mixtureD.yaml`` (deposited, or reused from ``--run-dir``); the walkers'
slab is the one the pipeline uses for that configuration with a ``cement:`` section
(:func:`sedflow.pipeline.cementation.cement_slab`). Usage::

    python scripts/bench_cement.py --fraction 0.10 --radius 0.25
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from dla_fractal_dimension import random_access_rate  # noqa: E402
from mixtureD_resolution import ROOT, packing_of  # noqa: E402
from sedflow.cement import cemented_grains, grow_cement  # noqa: E402
from sedflow.grains import map_grains, void_indicator, wall_distances  # noqa: E402
from sedflow.lbm import permeability  # noqa: E402
from sedflow.pipeline.cementation import cement_slab  # noqa: E402
from sedflow.pipeline.config import load_config  # noqa: E402


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--fraction", type=float, default=0.10)
    p.add_argument("--radius", type=float, default=0.25, help="crystal radius [R50]")
    p.add_argument("--run-dir", type=Path, default=Path("runs/mixtureD"))
    p.add_argument("--reps", type=int, default=3)
    args = p.parse_args(argv)
    print(subprocess.run(["uptime"], capture_output=True, text=True).stdout.strip())
    cfg = load_config(ROOT / "configs" / "mixtureD.yaml",
                      [f"cement.fraction={args.fraction}", f"cement.radius={args.radius}"])
    packing = packing_of(args.run_dir)
    r50 = float(np.median(packing.radii))
    slab = cement_slab(cfg, packing)
    ra = random_access_rate()
    print(f"random access: {ra / 1e6:.1f} M reads/s; slab {slab[0] / r50:.2f} .. "
          f"{slab[1] / r50:.2f} R50, crystals of {args.radius:g} R50, {args.fraction:.0%} of the "
          f"pore volume")
    print("mode                     crystals  walker moves  moves/crystal  best s  crystals/s  "
          "moves per random access")
    modes = [("p = 1", dict()), ("p = 0.05", dict(sticking_probability=0.05)),
             ("sites 0.05 / R50^2", dict(nucleation_density=0.05 / r50**2))]
    last = None
    for label, kw in modes:
        grow_cement(packing, 0.001, args.radius * r50, slab=slab, progress=False, **kw)  # JIT
        times = []
        for _ in range(args.reps):
            t = time.perf_counter()
            c = grow_cement(packing, args.fraction, args.radius * r50, slab=slab, seed=1,
                            progress=False, **kw)
            times.append(time.perf_counter() - t)
        best = min(times)
        moves = c.stats["walker_moves"]
        print(f"{label:<22} {c.n_crystals:9,d}  {moves:12,d}  {moves / c.n_crystals:13.1f}  "
              f"{best:6.2f}  {c.n_crystals / best:10.0f}  {moves / best / ra:8.3f}", flush=True)
        last = last or c
    # the flow solve of the cemented plug's base rung (4 voxels per R50), for scale
    grains = cemented_grains(map_grains(packing, []), last)
    lo, hi = np.asarray(grains.interior_lo), np.asarray(grains.interior_hi)
    top = lo[2] + cfg.voxels.max_height * r50 / cfg.voxels.voxels_per_radius
    img = void_indicator(grains, voxels_per_radius=4, region=(tuple(lo), (hi[0], hi[1], top)))
    w = wall_distances(grains, img)
    t = time.perf_counter()
    r = permeability(img.alpha, img.voxel_size, "z", boundary=w.boundary, walls=w, tau=0.6,
                     tol=1e-4, progress=False)
    print(f"flow solve of the cemented plug at 4 voxels per R50 (p = 1, {img.shape}): "
          f"{time.perf_counter() - t:.1f} s, k = {r.k_m2:.4e} m^2")
    print(subprocess.run(["uptime"], capture_output=True, text=True).stdout.strip())


if __name__ == "__main__":
    main()
