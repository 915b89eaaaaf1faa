"""Memory of a flow run: the estimate made before it against the measured peak.

Usage: python scripts/lbm_memory.py [--size 96] [--steps 20]

On a random overlapping-sphere image (porosity ~0.4, z mirrored) the peak of the Python/numpy heap
during ``permeability()`` (``tracemalloc``, which numpy reports its buffers to) is compared with
``memory_estimate()``, for halfway and interpolated walls, half and doubled mirror, with and
without the velocity export and a started run.  The image and walls themselves are the caller's
and are excluded (allocated before the measurement starts).
"""

from __future__ import annotations

import argparse
import sys
import tracemalloc
import warnings
from pathlib import Path
from types import SimpleNamespace

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))

from bench_lbm import porous_image  # noqa: E402
from sedflow.grains.walls import boundary_links  # noqa: E402
from sedflow.lbm import memory_estimate, permeability  # noqa: E402


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--size", type=int, default=96)
    p.add_argument("--steps", type=int, default=20)
    args = p.parse_args(argv)
    img = porous_image(args.size, 0.4, 6.0, seed=1)
    bnd = ("periodic", "periodic", "mirror")
    node, d = boundary_links(img, bnd)
    q = np.random.default_rng(2).uniform(0.05, 1.0, len(node)).astype(np.float32)
    walls = SimpleNamespace(node=node, direction=d, q=q, shape=img.shape, boundary=bnd)
    u0 = np.zeros((3, *img.shape), np.float32)
    u0[2] = img
    warnings.simplefilter("ignore", RuntimeWarning)  # the short runs end unconverged on purpose
    permeability(img[:8, :8, :8], 1.0, "z", max_steps=2, window=2, progress=False)  # JIT
    print(f"image {img.shape}, porosity {img.mean():.3f}, {len(node)} boundary links")
    print("walls         mirror   velocity start   estimate MiB   peak MiB   peak/estimate")
    for w in (None, walls):
        for mirror in ("half", "doubled"):
            for vel, start in ((False, False), (True, False), (False, True)):
                kw = dict(initial_velocity=u0, initial_k=1.0) if start else {}
                est = memory_estimate(img, bnd, "float32", vel, walls=w, mirror=mirror,
                                      started=start)
                peaks = []
                for _ in range(2):  # the smaller of two: the first may include one-off imports
                    tracemalloc.start()
                    permeability(img, 1.0, "z", boundary=bnd, walls=w, mirror=mirror, tol=1e-12,
                                 max_steps=args.steps, window=args.steps, progress=False,
                                 return_velocity=vel, **kw)
                    peaks.append(tracemalloc.get_traced_memory()[1])
                    tracemalloc.stop()
                peak = min(peaks)
                print(f"{'interpolated' if w else 'halfway':<13} {mirror:<8} {vel!s:<8} "
                      f"{start!s:<6} {est / 2**20:12.1f} {peak / 2**20:10.1f}   "
                      f"{peak / est:.3f}", flush=True)


if __name__ == "__main__":
    main()
