"""Stopping rule of the flow solver: an estimate of the remaining error, not a rate.

After the start-up transient, the approach of a lattice-Boltzmann Stokes run to its steady state
is dominated by its slowest decaying mode, so successive window changes of the mean velocity
``Delta_n = |U_n - U_{n-1}| / |U_n|`` decay geometrically, ``Delta_{n+1} ~ rho Delta_n``.  The
change still to come is then the geometric tail ``sum_{m > n} Delta_m = Delta_n rho / (1 - rho)``;
we report the slightly larger ``Delta_n / (1 - rho)`` (the tail plus the last change) as the
estimated relative error of the permeability, with ``rho`` the *largest* of the last three
ratios (a transient that is not yet geometric, or an oscillating approach, gives a ratio near or
above 1 and no stop).  A run stops when this estimate is below ``tol``.  At the round-off floor
the window changes are noise and their ratios scatter around 1; four successive changes all
below ``tol / 1000`` are therefore taken as converged (the estimate is then reported as the
largest of them times 1000, i.e. assuming a decay ratio of up to 0.999 per window).

The mean velocity of a window is the average over two consecutive steps (the last even and odd
steps of the window): nodes bounced back on both sides of a link pair carry an undamped period-2
mode that makes the velocity of one step parity depend on tau.

A local instability (a few nodes whose velocity grows geometrically, as a boundary rule beside a
nearly enclosed node can make) leaves the mean velocity settled for hundreds of steps: a run of
the mixture D plug at 4 voxels per R50 with the gradient rule on the one-sided links of gap
nodes reached an estimate of 8.7e-5 at step 500 while the largest node velocity grew by 10 % in
that window and then doubled in every window of 100 steps, up to Mach 0.87 at step 2500
(docs/lbm.md, "Two-sided links").  So the largest velocity of each window (the *peak*) is
watched too: while its relative change exceeds the tolerance (and 1e-6, the float32 round-off
of a single value) and is larger than in the window before, the estimate is infinite and the
run does not stop.  A healthy approach has peak changes that decay like the mean's.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["TailEstimate", "RATIOS"]

#: number of successive window ratios that must all be below 1
RATIOS = 3


class TailEstimate:
    """Running estimate of the remaining relative change of the mean velocity.

    Parameters
    ----------
    deltas : sequence of float, optional
        Window changes of an interrupted run (resume with the same estimate).
    """

    #: smallest relative change of the peak velocity taken as growth (float32 round-off)
    PEAK_FLOOR = 1e-6

    def __init__(self, deltas=(), tol: float = 0.0, peaks=()):
        self.deltas = [float(d) for d in deltas]
        self.peaks = [float(p) for p in peaks]
        self.floor = 1e-3 * float(tol)
        self.growth = max(float(tol), self.PEAK_FLOOR)

    def add_peak(self, peak: float) -> None:
        """Record the largest node velocity of a window (every window, before :meth:`update`)."""
        self.peaks.append(float(peak))

    def local_growth(self) -> bool:
        """True when the peak velocity's relative change over the last window exceeds the
        tolerance and the change of the window before (module docstring)."""
        p = self.peaks[-3:]
        if len(p) < 3 or not all(v > 0 and math.isfinite(v) for v in p):
            return False
        before = abs(p[1] - p[0]) / p[1]
        last = abs(p[2] - p[1]) / p[2]
        return last > self.growth and last > before

    def update(self, delta: float) -> float:
        """Add the window change ``delta`` (relative) and return the error estimate (inf while
        the decay is not yet geometric)."""
        self.deltas.append(float(delta))
        return self.estimate()

    def estimate(self) -> float:
        if self.local_growth():
            return math.inf
        d = self.deltas[-(RATIOS + 1):]
        if d and d[-1] == 0.0:
            return 0.0
        if len(d) == RATIOS + 1 and all(math.isfinite(v) for v in d) and max(d) < self.floor:
            return 1e3 * max(d)
        if len(d) < RATIOS + 1 or not all(v > 0 and math.isfinite(v) for v in d):
            return math.inf
        rho = max(d[k + 1] / d[k] for k in range(RATIOS))
        if not rho < 1.0:
            return math.inf
        return d[-1] / (1.0 - rho)

    def ratio(self) -> float:
        """The decay ratio per window used by the last estimate (NaN when undefined)."""
        d = self.deltas[-(RATIOS + 1):]
        if len(d) < RATIOS + 1 or not all(v > 0 for v in d):
            return math.nan
        return max(d[k + 1] / d[k] for k in range(RATIOS))

    def as_array(self) -> np.ndarray:
        return np.asarray(self.deltas, dtype=np.float64)

    def peak_array(self) -> np.ndarray:
        return np.asarray(self.peaks, dtype=np.float64)
