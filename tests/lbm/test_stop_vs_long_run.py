"""A run stopped by the error-bounding rule against a much longer run of the same image: the
stopped k is within its own convergence-error estimate (and within tol) of the long run's."""

import sys
from pathlib import Path

import pytest

from sedflow.lbm import permeability

sys.path.insert(0, str(Path(__file__).parent))
from test_tau_independence import _bed  # noqa: E402


@pytest.mark.parametrize("tau", [0.6, 1.0])
@pytest.mark.parametrize("tol", [1e-3, 1e-4, 1e-5])
def test_stopped_k_is_within_its_error_estimate_of_a_long_run(tau, tol):
    a = _bed(porosity=0.4, seed=11)
    kw = dict(tau=tau, dtype="float64", boundary="periodic", progress=False, window=50)
    long = permeability(a, 1.0, "z", tol=1e-11, max_steps=400_000, **kw)
    short = permeability(a, 1.0, "z", tol=tol, **kw)
    assert short.converged and short.steps[0] < long.steps[0]
    err = abs(short.k_lu / long.k_lu - 1)
    est = max(short.convergence_error)
    # measured (tau 0.6 / 1.0, tol 1e-3..1e-5): err / est = 0.27, 0.27, 0.28 / 0.05, 0.05, 0.03
    # and err / tol <= 0.21: the estimate bounds the true error with a 3x margin
    assert err <= tol and err <= est, (err, est, short.steps, long.steps)
