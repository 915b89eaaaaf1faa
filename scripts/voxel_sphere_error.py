"""Spread of the voxelised volume of one sphere over random grid offsets (centre rule).

Usage: ``python scripts/voxel_sphere_error.py`` — prints, for 4, 8 and 16 voxels per radius,
the mean and standard deviation of (voxel volume / exact volume - 1) over 30 random offsets.
"""

import numpy as np

from sedflow import Box, Packing, map_grains, void_indicator


def main():
    rng = np.random.default_rng(0)
    r = 1e-3
    for vpr in (4, 8, 16):
        err = []
        for _ in range(30):
            c = np.array([[5e-3, 5e-3, 5e-3]]) + rng.uniform(0, r / vpr, (1, 3))
            p = Packing(centres=c, radii=np.array([r]), supports=np.full((1, 3), -100),
                        drop_index=np.zeros(1, dtype=np.int64), box=Box(1e-2, 1e-2), grading={},
                        seed=0, stats={}, config={})
            img = void_indicator(map_grains(p), voxel_size=r / vpr,
                                 region=((0, 0, 0), (1e-2, 1e-2, 1e-2)))
            v = np.count_nonzero(img.alpha == 0) * img.voxel_size**3
            err.append(v / (4 / 3 * np.pi * r**3) - 1)
        print(f"{vpr:3d} voxels/radius: mean {np.mean(err):+.4%}, std {np.std(err):.3%}")


if __name__ == "__main__":
    main()
