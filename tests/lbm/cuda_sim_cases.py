"""CUDA kernels against the CPU kernels on tiny domains (run by test_cuda.py in a subprocess).

Run with ``NUMBA_ENABLE_CUDASIM=1`` (Numba's CUDA simulator: the kernels execute as Python,
thread by thread) or on a GPU. Prints one JSON object: for each case, the largest difference of
the populations after each of the first steps (even and odd), of the window statistics and of
the mass shift, relative to the largest population; and the whole solver's k, history and
velocity on both devices after a fixed number of steps.
"""

from __future__ import annotations

import json
import sys

import numpy as np
from beds import random_spheres

from sedflow.grains import void_indicator, wall_distances
from sedflow.lbm import permeability
from sedflow.lbm import solver as S
from sedflow.lbm.stepping import make_stepper

P, M, W = "periodic", "mirror", "walls"
CASES = {
    # name: (boundary, mirror, interpolated walls, force axis, dtype, gap scheme, link scheme)
    "periodic_halfway_f64": ((P, P, P), "half", False, 2, "float64", "halfway", "cli"),
    "walls_halfway_f32": ((P, W, P), "half", False, 0, "float32", "halfway", "cli"),
    "mirror_planes_along_f64": ((P, P, M), "half", True, 2, "float64", "halfway", "cli"),
    "mirror_planes_across_f64": ((P, P, M), "half", True, 0, "float64", "halfway", "cli"),
    "mirror_interpolated_f32": ((P, P, M), "half", True, 2, "float32", "halfway", "cli"),
    "mirror_gaps_along_f64": ((P, P, M), "half", True, 2, "float64", "parabolic", "cli"),
    "mirror_gaps_across_f32": ((P, P, M), "half", True, 0, "float32", "parabolic", "cli"),
    # the gradient rule: every one-sided link (halfway gaps), and beside the gap rule (the
    # main job's pair), second nodes across the symmetry planes with reflected velocities
    "mirror_gradient_along_f64": ((P, P, M), "half", True, 2, "float64", "halfway",
                                  "gradient"),
    "mirror_gradient_gaps_across_f64": ((P, P, M), "half", True, 0, "float64", "parabolic",
                                        "gradient"),
    "mirror_gradient_gaps_along_f32": ((P, P, M), "half", True, 2, "float32", "parabolic",
                                       "gradient"),
}
STEPS = 6  # three AA pairs, the statistics after every step


def _image(interpolated):
    g = random_spheres(3, 10, 0.14, 0.22)
    img = void_indicator(g, voxel_size=1 / 7, region=((0, 0, 0.1), (1, 1, 0.83)))
    walls = wall_distances(g, img) if interpolated else None
    return img.alpha, walls


def _problem(alpha, bnd, mirror, walls, dtype, device, gap_scheme, link_scheme):
    keep, _, _, _ = S._percolation(alpha, [0, 1, 2], bnd)
    nu = (0.8 - 0.5) / 3.0
    return S.prepare_problem(keep, bnd, mirror, walls, alpha.shape, None, n_sample=alpha.size,
                             nu=nu, tau=0.8, tau_minus=0.5 + (3 / 16) / 0.3, dtype=dtype,
                             tol=1e-8, window=2, max_steps=STEPS, progress=False,
                             device=device, gap_scheme=gap_scheme, link_scheme=link_scheme)


def kernels_case(bnd, mirror, interpolated, ax, dtype, gap_scheme, link_scheme) -> dict:
    alpha, walls = _image(interpolated)
    if walls is not None and walls.boundary != bnd:
        walls = None
    out = {}
    probs = {d: _problem(alpha, bnd, mirror, walls, dtype, d, gap_scheme, link_scheme)
             for d in ("cpu", "cuda")}
    prob_cpu, _, _, _, g, _ = probs["cpu"]
    prob_gpu = probs["cuda"][0]
    fvec = np.zeros(3)
    fvec[ax] = 100 * g  # a visible flow after a few steps
    rng = np.random.default_rng(7)
    # not a rest state (the gradient rule's velocity store included)
    ff0 = (rng.standard_normal(19 * prob_cpu.n + prob_cpu.walls.store_size) * 1e-3).astype(dtype)
    cpu = make_stepper(prob_cpu, fvec, ff0.copy(), ax)
    gpu = make_stepper(prob_gpu, fvec, ff0.copy(), ax)
    scale = float(np.abs(ff0).max())
    diffs, stats = [], []
    for step in range(STEPS):
        if step % 2 == 0:
            cpu.even()
            gpu.even()
        else:
            cpu.odd()
            gpu.odd()
        diffs.append(float(np.abs(cpu.populations() - gpu.populations()).max()) / scale)
        sc, sg = cpu.stats(swapped=step % 2 == 0), gpu.stats(swapped=step % 2 == 0)
        stats.append(float(np.abs(sc - sg).max() / max(np.abs(sc).max(), 1e-300)))
    mass = float(cpu.stats(False)[4])
    cpu.correct_mass(mass)
    gpu.correct_mass(mass)
    out["population_diff"] = diffs
    out["stats_diff"] = stats
    out["shift_diff"] = float(np.abs(cpu.populations() - gpu.populations()).max()) / scale
    out["shifted"] = bool(cpu.shift)
    out["n_nodes"] = int(prob_cpu.n)
    out["n_wall_links"] = int(prob_cpu.walls.n_interpolated)
    out["n_gap_links"] = int(prob_cpu.walls.n_gap)
    out["n_grad_links"] = int(prob_cpu.walls.n_grad)
    out["grad_across_planes"] = int(0 if prob_cpu.walls.grad is None
                                    else np.count_nonzero(prob_cpu.walls.grad.planes))
    out["n_plane_links"] = int(0 if prob_cpu.walls.planes is None
                               else len(prob_cpu.walls.planes))
    out["sign_reversing"] = bool(prob_cpu.walls.reverses_sign(ax))
    return out


def solver_case(bnd, mirror, interpolated, ax, dtype, gap_scheme, link_scheme) -> dict:
    alpha, walls = _image(interpolated)
    if walls is not None and walls.boundary != bnd:
        walls = None
    run = dict(tau=0.8, dtype=dtype, tol=1e-12, window=4, max_steps=12, progress=False,
               boundary=bnd, walls=walls, mirror=mirror, return_velocity=True,
               gap_scheme=gap_scheme, link_scheme=link_scheme)
    r = {d: permeability(alpha, 1.0, "xyz"[ax], device=d, **run) for d in ("cpu", "cuda")}
    c, q = r["cpu"], r["cuda"]
    vs = float(np.abs(c.velocity).max())
    return {"k_last_rel_diff": float(abs(q.tensor_last_lu[ax, ax] / c.tensor_last_lu[ax, ax]
                                         - 1)),
            "history_rel_diff": float(np.abs(q.history[:, 3] / c.history[:, 3] - 1).max()),
            "velocity_rel_diff": float(np.abs(q.velocity - c.velocity).max() / vs),
            "steps": [list(c.steps), list(q.steps)], "device": q.device}


def main() -> None:
    names = sys.argv[1:] or list(CASES)
    res = {}
    for name in names:
        res[name] = kernels_case(*CASES[name])
        res[name]["solver"] = solver_case(*CASES[name])
    print(json.dumps(res))


if __name__ == "__main__":
    main()
