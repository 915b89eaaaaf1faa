"""Resolution study of the LBM permeability of simple cubic sphere arrays.

Usage: python scripts/lbm_resolution_study.py [--diameters 16 24 32] [--phis 0.05 0.1 0.125 0.216]

For each solid fraction phi and nominal sphere diameter D (voxels) the periodic cell of side
L = round(D / 2 * (4 pi / (3 phi))^(1/3)) holds one sphere (centre-of-voxel voxelisation, centre at
the cell centre).  Prints the dimensionless drag K = 2 a^2 / (9 phi k) with the voxelised solid
fraction and the equal-volume radius, its error against the Sangani-Acrivos series at that solid
fraction, and the error of the drag shifted to the nominal phi against Zick & Homsy (where
tabulated).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "lbm"))
from analytic import ZICK_HOMSY, sangani_acrivos, sphere_cell, sphere_drag  # noqa: E402

from sedflow.lbm import permeability  # noqa: E402


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--diameters", type=float, nargs="+", default=[16, 24, 32])
    p.add_argument("--phis", type=float, nargs="+", default=[0.05, 0.1, 0.125, 0.216])
    p.add_argument("--tol", type=float, default=1e-6)
    p.add_argument("--dtype", default="float32")
    args = p.parse_args(argv)
    print("phi    D_nom  L   phi_vox  K_lbm    K_SA(phi_vox)  err_SA   err_ZH   steps   time_s")
    for phi in args.phis:
        for d in args.diameters:
            cell = int(round(d / 2 * (4 * np.pi / (3 * phi)) ** (1 / 3)))
            radius = cell * (3 * phi / (4 * np.pi)) ** (1 / 3)
            img = sphere_cell(cell, radius)
            t = time.perf_counter()
            r = permeability(
                img, 1.0, "x", boundary="periodic", tol=args.tol, dtype=args.dtype, progress=False
            )
            dt = time.perf_counter() - t
            K, phv = sphere_drag(r.k_lu, img)
            ksa = sangani_acrivos(phv)
            zh = ""
            if phi in ZICK_HOMSY:
                zh = f"{K * sangani_acrivos(phi) / ksa / ZICK_HOMSY[phi] - 1:+.4f}"
            print(
                f"{phi:<6} {2 * radius:5.1f} {cell:3d} {phv:.5f}  {K:.4f}   {ksa:.4f}         "
                f"{K / ksa - 1:+.4f}  {zh:>7}  {r.steps[0]:6d}  {dt:6.1f}"
                + ("" if r.converged else "  NOT CONVERGED"),
                flush=True,
            )


if __name__ == "__main__":
    main()
