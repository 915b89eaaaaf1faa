"""Benchmark of the sedflow D3Q19 kernels against the machine's memory bandwidth.

Usage: python scripts/bench_lbm.py [--size 256] [--reps 5] [--steps 10] [--threads 1 2]
       python scripts/bench_lbm.py --device cuda [--size 256 512] [--steps 40]

Measures, in one run: a STREAM-like triad in Numba (same thread counts), then the MLUPS of the AA
step pair of the solver on a random overlapping-sphere image (porosity ~0.4), float32 and float64,
median of ``--reps`` repetitions after a warm-up (JIT excluded).  Bytes per update count the
compulsory traffic: populations read + written every step, plus the 32-bit address table on
odd steps.  Each precision is timed with halfway bounce-back, with interpolated walls on every
boundary link (central linear interpolation, the two-sided links halfway; wall fractions drawn
at random, the cost does not depend on their values) and with the parabolic gap rule on the
two-sided links as well (``--radius`` sets their share: small grains, more contacts), and with
the gradient rule on every one-sided link (``link_scheme="gradient"``, two-sided links halfway),
side by side in the same run.

``--device cuda``: the same on the GPU (lbm/_cuda_kernels.py; halfway, interpolated, gap rule
and gradient rule unless ``--no-walls``). The reference is the GPU's
device-to-device copy bandwidth (cudaMemcpy of 1 GiB, read + write counted), measured in the
same run; each size and precision prints MLUPS of the step pair, bytes per update and the
percentage of the copy-bandwidth limit, timed with CUDA events after a warm-up (JIT excluded).
"""

from __future__ import annotations

import argparse
import statistics
import time

import numba
import numpy as np
from numba import njit, prange

from sedflow.grains.walls import boundary_links
from sedflow.lbm import _kernels as K
from sedflow.lbm import sparse
from sedflow.lbm.links import domain_walls
from sedflow.lbm.memory import bytes_per_node


@njit(parallel=True, cache=True)
def _triad(a, b, c, s):
    for i in prange(a.shape[0]):
        a[i] = b[i] + s * c[i]


def stream_triad(nbytes_each: int, reps: int) -> float:
    """Best triad bandwidth (GB/s, counting 3 arrays: 2 reads + 1 write, no write-allocate)."""
    n = nbytes_each // 8
    a, b, c = np.zeros(n), np.ones(n), np.ones(n)
    _triad(a, b, c, 3.0)
    times = []
    for _ in range(reps):
        t = time.perf_counter()
        _triad(a, b, c, 3.0)
        times.append(time.perf_counter() - t)
    return 3 * n * 8 / min(times) / 1e9


def porous_image(size: int, porosity: float, radius: float, seed: int) -> np.ndarray:
    """Random overlapping spheres (grains) in a periodic box with the given target porosity."""
    rng = np.random.default_rng(seed)
    n_sph = int(round(-np.log(porosity) * size**3 / (4 / 3 * np.pi * radius**3)))
    centres = rng.uniform(0, size, size=(n_sph, 3))
    solid = np.zeros((size, size, size), dtype=bool)
    r = int(np.ceil(radius))
    off = np.arange(-r, r + 1)
    dx, dy, dz = np.meshgrid(off, off, off, indexing="ij")
    for cx, cy, cz in centres:
        ix, iy, iz = int(cx), int(cy), int(cz)
        fx, fy, fz = ix + 0.5 - cx, iy + 0.5 - cy, iz + 0.5 - cz
        inside = (dx + fx) ** 2 + (dy + fy) ** 2 + (dz + fz) ** 2 <= radius**2
        solid[(ix + dx[inside]) % size, (iy + dy[inside]) % size, (iz + dz[inside]) % size] = True
    return (~solid).astype(np.uint8)


def image_walls(img, nodes, aa, dtype, seed=2, gap_scheme="halfway", link_scheme="cli"):
    """Interpolated-wall arrays on every boundary link of ``img`` (random fractions)."""
    from types import SimpleNamespace

    node, d = boundary_links(img, ("periodic",) * 3)
    q = np.random.default_rng(seed).uniform(0.05, 1.0, len(node)).astype(np.float32)
    w = SimpleNamespace(node=node, direction=d, q=q)
    return domain_walls(w, img.shape, ("periodic",) * 3, img.shape, nodes, aa, dtype,
                        gap_scheme=gap_scheme, link_scheme=link_scheme)


def bench_lbm(aa, n, dtype, steps, reps, walls):
    ff = np.zeros(19 * n + walls.store_size, dtype=dtype)
    cst, km = K.make_constants(1.0, 1.0 / 0.875, (0.0, 0.0, 1e-6), dtype)
    wt = walls.kernel_tuple()
    K.step_even(ff, n, cst, km, wt)  # warm-up / JIT
    K.step_odd(ff, aa, n, cst, km, wt)
    times = []
    for _ in range(reps):
        t = time.perf_counter()
        for _ in range(steps // 2):
            K.step_even(ff, n, cst, km, wt)
            K.step_odd(ff, aa, n, cst, km, wt)
        times.append(time.perf_counter() - t)
    return steps * n / statistics.median(times) / 1e6


def copy_bandwidth(nbytes: int, reps: int) -> float:
    """Best device-to-device copy bandwidth of the GPU [GB/s] (bytes read + written)."""
    from numba import cuda

    a = cuda.device_array(nbytes // 4, np.float32)
    b = cuda.device_array(nbytes // 4, np.float32)
    b.copy_to_device(a)
    best = float("inf")
    for _ in range(reps):
        start, stop = cuda.event(), cuda.event()
        start.record()
        b.copy_to_device(a)
        stop.record()
        stop.synchronize()
        best = min(best, start.elapsed_time(stop) / 1e3)
    return 2 * nbytes / best / 1e9 if best > 0 else float("nan")  # simulator: no clock


def bench_cuda(aa, n, dtype, steps, reps, walls) -> float:
    """MLUPS of the CUDA step pair (CUDA events, median of ``reps``)."""
    from types import SimpleNamespace

    from numba import cuda

    from sedflow.lbm.cuda import CudaStepper

    prob = SimpleNamespace(n=n, aa=aa, walls=walls, dtype=dtype, _device_tables=None)
    cst, km = K.make_constants(1.0, 1.0 / 0.875, (0.0, 0.0, 1e-6), dtype)
    stp = CudaStepper(prob, (0.0, 0.0, 1e-6), np.zeros(19 * n + walls.store_size, dtype), 2,
                      cst, km, False)
    stp.even()  # warm-up / JIT
    stp.odd()
    cuda.synchronize()
    times = []
    for _ in range(reps):
        start, stop = cuda.event(), cuda.event()
        start.record()
        for _ in range(steps // 2):
            stp.even()
            stp.odd()
        stop.record()
        stop.synchronize()
        times.append(start.elapsed_time(stop) / 1e3)
    del stp
    prob._device_tables = None
    med = statistics.median(times)
    return steps * n / med / 1e6 if med > 0 else float("nan")


def main_cuda(args) -> None:
    from sedflow.lbm.cuda import cuda_status

    ok, what = cuda_status()
    print(f"device: {what}")
    if not ok:
        raise SystemExit("no usable CUDA device")
    bw = copy_bandwidth(1 << 30, max(3, args.reps))
    print(f"device-to-device copy: {bw:.0f} GB/s (reference)")
    for size in args.size:
        t = time.perf_counter()
        img = porous_image(size, args.porosity, 8.0, seed=1)
        nodes = sparse.pore_nodes(img)
        n = len(nodes)
        aa = sparse.aa_addresses(img, nodes)
        print(f"image {size}^3, porosity {n / img.size:.3f}, {n} pore nodes, address table "
              f"{aa.dtype} (built in {time.perf_counter() - t:.1f} s)")
        for dtype in ("float32", "float64"):
            item = np.dtype(dtype).itemsize
            bpu = 2 * 19 * item + 18 * aa.dtype.itemsize / 2
            limit = bw * 1e9 / bpu / 1e6
            cases = [("halfway", domain_walls(None, img.shape, ("periodic",) * 3, img.shape,
                                              nodes, aa, dtype))]
            if not args.no_walls:
                cases.append(("interpolated", image_walls(img, nodes, aa, dtype)))
                cases.append(("+ gap rule", image_walls(img, nodes, aa, dtype,
                                                        gap_scheme="parabolic")))
                cases.append(("gradient", image_walls(img, nodes, aa, dtype,
                                                      link_scheme="gradient")))
            for label, wl in cases:
                mlups = bench_cuda(aa, n, dtype, args.steps, args.reps, wl)
                print(f"  {dtype} {label:>12}: {mlups:8.0f} MLUPS, {bpu:.0f} B per update, "
                      f"copy-bandwidth limit {limit:.0f} MLUPS, achieved "
                      f"{100 * mlups / limit:.0f}%", flush=True)
        del img, nodes, aa


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--device", choices=("cpu", "cuda"), default="cpu")
    p.add_argument("--no-walls", action="store_true",
                   help="cuda: halfway walls only (skips building the interpolated links)")
    p.add_argument("--size", type=int, nargs="+", default=None,
                   help="image edge(s) (default 256 on the CPU, 256 512 on the GPU)")
    p.add_argument("--reps", type=int, default=5)
    p.add_argument("--steps", type=int, default=10)
    p.add_argument("--threads", type=int, nargs="+", default=[1, 2])
    p.add_argument("--porosity", type=float, default=0.4)
    p.add_argument("--radius", type=float, default=8.0, help="grain radius [voxels]")
    args = p.parse_args(argv)
    if args.device == "cuda":
        args.size = args.size or [256, 512]
        return main_cuda(args)
    args.size = (args.size or [256])[0]

    print(f"numba {numba.__version__}, {numba.config.NUMBA_NUM_THREADS} threads available")
    t = time.perf_counter()
    img = porous_image(args.size, args.porosity, args.radius, seed=1)
    nodes = sparse.pore_nodes(img)
    n = len(nodes)
    aa = sparse.aa_addresses(img, nodes)
    walls = {dt: image_walls(img, nodes, aa, dt) for dt in ("float32", "float64")}
    gaps = {dt: image_walls(img, nodes, aa, dt, gap_scheme="parabolic")
            for dt in ("float32", "float64")}
    grad = {dt: image_walls(img, nodes, aa, dt, link_scheme="gradient")
            for dt in ("float32", "float64")}
    nowalls = {dt: domain_walls(None, img.shape, ("periodic",) * 3, img.shape, nodes, aa, dt)
               for dt in ("float32", "float64")}
    del nodes
    print(f"boundary links {walls['float32'].n_boundary} ({walls['float32'].n_boundary / n:.2f} "
          f"per pore node), interpolated {walls['float32'].n_interpolated}, "
          "8 B per interpolated link in float32 (2 uint16 offsets + kappa), 12 B in float64; "
          f"two-sided {gaps['float32'].n_gap} "
          f"({100 * gaps['float32'].n_gap / walls['float32'].n_boundary:.1f} % of the boundary "
          "links)")
    print(
        f"image {args.size}^3, porosity {n / img.size:.3f}, {n} pore nodes "
        f"(built in {time.perf_counter() - t:.1f} s)"
    )
    idx = aa.dtype.itemsize
    for dtype in ("float32", "float64"):
        item = np.dtype(dtype).itemsize
        # even step: 19 reads + 19 writes; odd step: same + 18 address reads
        bpu = 2 * 19 * item + 18 * idx / 2
        print(
            f"{dtype}: {bpu:.0f} bytes per update (average of the AA step pair), "
            f"{bytes_per_node(n, dtype)} bytes per pore node (populations + addresses + index)"
        )
    for th in args.threads:
        numba.set_num_threads(th)
        bw = stream_triad(512 * 2**20, args.reps)
        print(f"threads={th}: STREAM triad {bw:.1f} GB/s")
        for dtype in ("float32", "float64"):
            item = np.dtype(dtype).itemsize
            bpu = 2 * 19 * item + 18 * idx / 2
            limit = bw * 1e9 / bpu / 1e6
            for label, wl in (("halfway", nowalls[dtype]), ("interpolated", walls[dtype]),
                              ("+ gap rule", gaps[dtype]), ("gradient", grad[dtype])):
                mlups = bench_lbm(aa, n, dtype, args.steps, args.reps, wl)
                print(
                    f"  {dtype} {label:>12}: {mlups:6.1f} MLUPS (median of {args.reps} x "
                    f"{args.steps} steps), bandwidth limit {limit:.1f} MLUPS, achieved "
                    f"{100 * mlups / limit:.0f}%"
                )


if __name__ == "__main__":
    main()
