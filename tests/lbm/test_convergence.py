"""The stopping rule (sedflow.lbm.convergence) on window sequences measured on the mixture D plug.

Both sequences are the per-window figures of a real run, 4 voxels per R50, gradient rule, tau 0.6,
windows of 100 steps, printed by a throw-away line in the stepper
(``scripts/mixtureD_resolution.py --resolutions 4 --schemes gradient --tol 1e-4``): the shipped
rules, and the variant with the gradient rule on the one-sided links of gap nodes, which diverged
(Mach 0.87 at step 2500) after its mean velocity had settled (docs/lbm.md, "Two-sided links").
"""

import math

import pytest

from sedflow.lbm.convergence import TailEstimate

# relative window changes of the mean velocity, windows 2..5, and the largest node velocity of
# windows 1..5 (lattice units)
HEALTHY_DELTAS = (3.3314e-02, 2.8879e-03, 4.5307e-04, 7.5846e-05)
HEALTHY_PEAKS = (4.07671e-07, 4.72607e-07, 4.87178e-07, 4.90957e-07, 4.92229e-07)
UNSTABLE_DELTAS = (3.305e-02, 2.669e-03, 3.161e-04, 6.841e-05)
UNSTABLE_PEAKS = (4.0692e-07, 4.7295e-07, 4.8737e-07, 4.9111e-07, 5.4184e-07)


def _run(deltas, peaks, tol=1e-4):
    t = TailEstimate(tol=tol)
    t.add_peak(peaks[0])
    err = math.inf
    for d, p in zip(deltas, peaks[1:], strict=True):
        t.add_peak(p)
        err = t.update(d)
    return t, err


def test_a_settled_run_stops_where_it_did():
    # the geometric tail of the mean's changes: 7.58e-5 / (1 - 0.168) = 9.11e-5 < 1e-4, as the
    # run printed; its peak changes decay (13.7, 3.0, 0.78, 0.26 %), so the guard stays silent
    t, err = _run(HEALTHY_DELTAS, HEALTHY_PEAKS)
    assert not t.local_growth()
    assert err == pytest.approx(9.1095e-05, rel=1e-3)
    assert err < 1e-4


def test_a_growing_local_mode_blocks_the_stop():
    # the mean's tail alone says 8.7e-5 < tol (the run stopped "converged" there before the
    # guard); the peak grew by 9.4 % in the last window against 0.76 % in the one before
    t_mean = TailEstimate(tol=1e-4)  # no peaks recorded: the mean's rule alone
    for d in UNSTABLE_DELTAS:
        e_mean = t_mean.update(d)
    assert e_mean == pytest.approx(8.73e-05, rel=2e-3) and e_mean < 1e-4
    t, err = _run(UNSTABLE_DELTAS, UNSTABLE_PEAKS)
    assert t.local_growth()
    assert err == math.inf


def test_peak_changes_below_the_tolerance_or_shrinking_are_no_growth():
    t = TailEstimate(tol=1e-4)
    for p in (1.0, 1.0 + 2e-5, 1.0 + 6e-5):  # growing changes, but below tol
        t.add_peak(p)
    assert not t.local_growth()
    t = TailEstimate(tol=1e-4)
    for p in (1.0, 1.1, 1.15):  # large but shrinking changes: a transient
        t.add_peak(p)
    assert not t.local_growth()
    t = TailEstimate(tol=1e-9)  # float32 round-off of one value is not growth
    for p in (1.0, 1.0 + 1e-7, 1.0 + 5e-7):
        t.add_peak(p)
    assert not t.local_growth()


def test_the_peaks_survive_a_checkpoint():
    t, _ = _run(UNSTABLE_DELTAS, UNSTABLE_PEAKS)
    resumed = TailEstimate(t.as_array(), 1e-4, t.peak_array())
    assert resumed.estimate() == t.estimate() == math.inf
    assert resumed.peaks == t.peaks
