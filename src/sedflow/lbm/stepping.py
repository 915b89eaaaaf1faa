"""The step loop of one force direction: AA step pairs, window measurements, stopping rule,
interrupts and checkpoints (arrays in, a result dict out; called by
:func:`sedflow.lbm.permeability`).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from .._interrupt import StopFlag
from .._progress import bar as progress_bar
from .._progress import show_progress
from . import _kernels as K
from .checkpoint import save_checkpoint
from .convergence import TailEstimate
from .initial import equilibrium_populations
from .lattice import CS2, Q, W
from .links import DomainWalls

__all__ = ["Problem", "make_stepper", "run_direction"]

#: test hook: called as ``hook(steps)`` after every completed step pair (None in production)
_after_pair_hook = None


@dataclass
class Problem:
    """Everything the step loop of one force direction needs (arrays and scalars)."""

    aa: np.ndarray
    n: int
    n_sample: int
    nu: float
    tau: float
    tau_minus: float
    dtype: str
    walls: DomainWalls
    tol: float
    window: int
    max_steps: int
    progress: bool | None
    initial: np.ndarray | None = None  # (3, n) node velocities of the start (None: rest)
    symmetric: tuple = (False, False, False)  # axes solved as symmetry planes (mirror="half")
    device: str = "cpu"  # "cpu" or "cuda" (resolved: lbm.cuda.resolve_device)
    device_note: str = ""  # why the run is not on the requested device, if it is not
    keep_populations: bool = True  # return the final populations (velocity field, resume)




class _Stepper:
    """The AA step pair and the window measurements of one force direction."""

    def __init__(self, prob: Problem, fvec, ff, ax: int, cst, km, shift: bool):
        self.p = prob
        self.ff = ff
        self.cst, self.km = cst, km
        self.hf = 0.5 * np.asarray(fvec, dtype=np.float64)
        self.wargs = (prob.walls.kernel_tuple(ax),)
        self.shift = shift
        self.w = W.astype(prob.dtype)
        self.pending_odd = False

    def even(self):
        K.step_even(self.ff, self.p.n, self.cst, self.km, *self.wargs)
        self.pending_odd = True

    def odd(self):
        K.step_odd(self.ff, self.p.aa, self.p.n, self.cst, self.km, *self.wargs)
        self.pending_odd = False

    def stats(self, swapped: bool) -> np.ndarray:
        """(sum u (3), max |u|^2, total density deviation) of the current state."""
        h = self.hf
        return K.velocity_stats(self.ff, self.p.aa, self.p.n, h[0], h[1], h[2], swapped,
                                *self.wargs)

    def correct_mass(self, mass: float) -> None:
        """Remove the total density deviation (natural layout; interpolated walls only)."""
        if self.shift:
            K.shift_mass(self.ff, self.p.n, self.w, mass / self.p.n, *self.wargs)

    def populations(self) -> np.ndarray:
        return self.ff


def make_stepper(prob: Problem, fvec, ff, ax: int):
    """The stepper of ``prob.device``: :class:`_Stepper` (CPU kernels) or
    :class:`sedflow.lbm.cuda.CudaStepper` (the same scheme on the GPU)."""
    cst, km = K.make_constants(1.0 / prob.tau, 1.0 / prob.tau_minus, fvec, prob.dtype)
    # sign-reversing symmetry planes fix the density level: no mass correction there
    shift = prob.walls.mass_source and not prob.walls.reverses_sign(ax)
    if prob.device == "cuda":
        from .cuda import CudaStepper

        return CudaStepper(prob, fvec, ff, ax, cst, km, shift)
    return _Stepper(prob, fvec, ff, ax, cst, km, shift)


def _check_finite(s, steps):
    if not np.all(np.isfinite(s)):
        raise FloatingPointError(
            f"LBM run diverged (NaN/Inf in the populations) at step {steps}; lower force or "
            "raise tau"
        )
    ma = math.sqrt(s[3] / CS2)
    if ma > 0.5:
        raise FloatingPointError(
            f"LBM run diverged: Mach number {ma:.3g} at step {steps}; lower force"
        )
    return ma


def mirrored_mean_mask(symmetric, ax: int) -> np.ndarray:
    """1 for the components of the mean velocity that survive the mirror images, 0 for those
    that cancel over them (force along ``ax``).

    The doubled domain's flow obeys u(Rx) = -R u(x) for the force along the mirrored axis m
    (every component but m flips in the image) and u(Rx) = R u(x) across it (component m
    flips), so over the mirrored medium those components average to zero. Solving the half
    domain (symmetry planes) must report the same mean, in the tensor and in the stopping rule.
    """
    keep = np.ones(3)
    for m, sym in enumerate(symmetric):
        if sym:
            if m == ax:
                keep[[i for i in range(3) if i != m]] = 0.0
            else:
                keep[m] = 0.0
    return keep


def run_direction(prob: Problem, fvec, ax, st, checkpoint, fp, state) -> dict:
    """Step one force direction until the estimated error is below tol (or max_steps).

    Returns U (mean velocity, 3), steps, res (last window change), conv, ma, err (estimate),
    ff (populations, natural layout), dt (stepping seconds) and hist (rows of the history)."""
    name = "xyz"[ax]
    if "f" in st:
        ff = np.ascontiguousarray(st["f"], dtype=prob.dtype)
        if ff.shape != (Q * prob.n + prob.walls.store_size,):
            raise ValueError("checkpoint population array does not match the image")
        steps = int(st["steps"])
        prev = np.asarray(st["prev"]) if bool(st.get("has_prev", False)) else None
        tail = TailEstimate(st.get("deltas", ()), prob.tol, st.get("peaks", ()))
        hist = [tuple(r) for r in np.asarray(st.get("hist", np.zeros((0, 4)))).reshape(-1, 4)]
    else:
        if prob.initial is None:
            ff = np.zeros(Q * prob.n + prob.walls.store_size, dtype=prob.dtype)
        else:
            ff = equilibrium_populations(prob.initial, prob.walls, ax, prob.dtype)
        steps, prev, tail, hist = 0, None, TailEstimate(tol=prob.tol), []
    stp = make_stepper(prob, fvec, ff, ax)
    del ff  # the stepper holds it (on the GPU: a device copy; the host array can go)
    keep = mirrored_mean_mask(prob.symmetric, ax)
    bar = None
    if show_progress(prob.progress):
        bar = progress_bar(total=prob.max_steps, initial=steps, desc=f"LBM {name}", unit="step",
                           leave=False)
    res, err, conv, ma = math.inf, math.inf, False, 0.0
    U = np.asarray(prev) if prev is not None else np.zeros(3)
    t0 = time.perf_counter()
    start_steps = steps
    u_even = None
    try:
        with StopFlag() as flag:
            while steps < prob.max_steps and not conv:
                stp.even()
                if (steps + 2) % prob.window == 0:
                    u_even = stp.stats(swapped=True)
                stp.odd()
                steps += 2
                if _after_pair_hook is not None:
                    _after_pair_hook(steps)
                if steps % prob.window == 0:
                    s = stp.stats(swapped=False)
                    ma = _check_finite(s, steps)
                    _check_finite(u_even, steps)
                    U = 0.5 * (s[:3] + u_even[:3]) / prob.n_sample * keep
                    tail.add_peak(math.sqrt(max(s[3], u_even[3])))
                    stp.correct_mass(s[4])
                    if prev is not None:
                        norm = float(np.linalg.norm(U))
                        res = float(np.linalg.norm(U - prev)) / norm if norm > 0 else math.inf
                        err = tail.update(res)
                        conv = err < prob.tol
                    hist.append((ax, steps, res, float(U[ax])))
                    prev = U
                    if bar is not None:
                        el = time.perf_counter() - t0
                        bar.update(prob.window)
                        bar.set_postfix(error=f"{err:.2e}",
                                        MLUPS=f"{(steps - start_steps) * prob.n / el / 1e6:.1f}")
                flag.check()
    except KeyboardInterrupt:
        if stp.pending_odd:  # an exception between the two steps of a pair (test hooks only)
            stp.odd()
            steps += 2
        if checkpoint is not None:
            state[name] = dict(f=stp.populations(), steps=steps,
                               prev=prev if prev is not None else np.zeros(3),
                               has_prev=prev is not None, done=False, deltas=tail.as_array(),
                               peaks=tail.peak_array(),
                               hist=np.asarray(hist, np.float64).reshape(-1, 4))
            save_checkpoint(checkpoint, fp, state)
        raise
    finally:
        if bar is not None:
            bar.close()
    dt = time.perf_counter() - t0  # stats() synchronise the device once per window
    ff = stp.populations() if prob.keep_populations else None
    return dict(U=U, steps=steps, res=res, conv=conv, ma=ma, err=err, ff=ff, dt=dt, hist=hist)
