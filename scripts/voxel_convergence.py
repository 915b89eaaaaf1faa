"""Convergence of the voxelised porosity and specific surface with resolution (docs/grains.md).

Deposits the issue's reference bed (5000 monodisperse grains, r = 1 mm, periodic 20 mm box,
seed 1), voxelises its interior at growing resolution and prints Markdown tables of

1. porosity: centre rule, partial volume (2^3, 4^3 sub-samples) thresholded at 1/2, and the
   mean of the 4^3 solid-fraction field, against the exact sphere-box porosity;
2. specific surface: marching cubes on the raw and Gaussian-smoothed indicator and on the
   4^3 partial-volume field, against the exact sphere area, for the bed and for a periodic
   simple-cubic array of separated spheres (r = 1 mm, spacing 2.5 mm).

    python scripts/voxel_convergence.py [--max-vpr 16]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from sedflow import Box, Grading, Packing, deposit
from sedflow.grains import map_grains, void_indicator
from sedflow.grains.characterize import exact_specific_surface, specific_surface, surface_bounds


def _array_packing(n_side=2, r=1e-3, a=2.5e-3, offset=0.4e-3):
    g = (np.arange(n_side) + 0.5) * a
    x, y, z = np.meshgrid(g + offset, g + offset, g, indexing="ij")
    c = np.stack([x.ravel(), y.ravel(), z.ravel()], axis=1)
    side = n_side * a
    c[:, :2] %= side
    n = len(c)
    return Packing(centres=c, radii=np.full(n, r), supports=np.full((n, 3), -100, np.int32),
                   drop_index=np.arange(n), box=Box(side, side, "periodic"), grading={},
                   seed=0, stats={}, config={}), side


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--max-vpr", type=float, default=16)
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    packing = deposit(Grading.monodisperse(1e-3), Box(0.02, 0.02, "periodic"), n_grains=5000,
                      seed=1)
    grains = map_grains(packing)
    reg = packing.interior()
    exact = packing.porosity(reg)
    vprs = [v for v in (4, 6, 8, 12, 16, 24, 32) if v <= args.max_vpr]
    print(f"bed: {packing.n_grains} grains, interior {reg.lo} .. {reg.hi} m, "
          f"exact porosity {exact:.5f}\n")
    print("| voxels / R50 | image | centre | PV 2^3 | PV 4^3 | mean solid fraction 4^3 |")
    print("|---|---|---|---|---|---|")
    for v in vprs:
        im1 = void_indicator(grains, voxels_per_radius=v, region=reg)
        row = [f"{v:g}", "x".join(map(str, im1.shape)), f"{im1.porosity() - exact:+.5f}"]
        if v <= 12:
            im2 = void_indicator(grains, voxels_per_radius=v, region=reg, supersample=2)
            im4 = void_indicator(grains, voxels_per_radius=v, region=reg, supersample=4,
                                 return_solid_fraction=True)
            mean_sf = float(im4.solid_fraction.mean(dtype=np.float64))
            row += [f"{im2.porosity() - exact:+.5f}", f"{im4.porosity() - exact:+.5f}",
                    f"{1.0 - mean_sf - exact:+.5f}"]
        else:
            row += ["-", "-", "-"]
        print("| " + " | ".join(row) + " |")
    print("\n(voxel porosity minus exact porosity; PV = partial volume thresholded at 1/2)\n")

    arr, side = _array_packing()
    garr = map_grains(arr)
    print("| case | voxels / R50 | exact S [1/m] | MC raw | MC smoothed 1 voxel | "
          "MC PV 4^3 |")
    print("|---|---|---|---|---|---|")
    for name, g, region in (("sphere array", garr, ((0, 0, 0), (side, side, side))),
                            ("bed interior", grains, reg)):
        for v in (5, 10, 20):
            if v > args.max_vpr + 4:
                continue
            if name == "sphere array":
                im = void_indicator(g, voxel_size=side / round(side * v / 1e-3), region=region,
                                    supersample=4, return_solid_fraction=True)
            else:
                im = void_indicator(g, voxels_per_radius=v, region=region, supersample=4,
                                    return_solid_fraction=True)
            ex = exact_specific_surface(g, *surface_bounds(im))
            raw = specific_surface(im, smoothing=0.0) / ex - 1
            smo = specific_surface(im) / ex - 1
            pv = specific_surface(im, field="solid_fraction", smoothing=0.0) / ex - 1
            print(f"| {name} | {v} | {ex:.1f} | {raw:+.3%} | {smo:+.3%} | {pv:+.3%} |")
    print("\n(relative error of the voxel specific surface against the exact sphere area)")
    print(f"\ntotal {time.perf_counter() - t0:.1f} s")


if __name__ == "__main__":
    main()
