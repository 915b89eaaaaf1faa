"""TRT's steady permeability does not depend on tau at fixed Lambda = 3/16, on a porous image;
set-up warnings (BGK far from its exact tau, a very thin image, no percolating path).

Issue 12 measured TRT at tau = 5 +1.2 % above tau = 1 on quick.yaml (a period-2 oscillation of
nodes bounced back on both sides, sampled on one step parity). The step loop now measures <u>
as the mean of two consecutive steps and uses the linear (Stokes) equilibrium; on the quick.yaml
image (tol 1e-7, float32) tau = 0.55 / 5 / 10 differ from tau = 1 by +5.0e-7 / +1.4e-7 /
+1.0e-6 (halfway) and +6.3e-7 / +9.1e-8 / +1.8e-6 (interpolated walls).
"""

import math
import warnings

import numpy as np
import pytest

from sedflow.lbm import permeability


def _bed(n=16, r=3.0, porosity=0.5, seed=4):
    """Overlapping spheres in a periodic n^3 box, added until the porosity is reached."""
    rng = np.random.default_rng(seed)
    idx = np.indices((n, n, n)).reshape(3, -1).T + 0.5
    solid = np.zeros(n**3, bool)
    while 1 - solid.mean() > porosity:
        c = rng.uniform(0, n, 3)
        d = (idx - c + n / 2) % n - n / 2
        solid |= np.einsum("ij,ij->i", d, d) <= r * r
    return (~solid).reshape(n, n, n).astype(np.uint8)


@pytest.mark.parametrize("dtype, tol, bound", [("float64", 1e-8, 5e-8)])
def test_trt_permeability_is_tau_independent_on_a_porous_image(dtype, tol, bound):
    a = _bed()
    k = {}
    for tau in (0.55, 1.0, 5.0, 10.0):
        r = permeability(a, 1.0, "z", tau=tau, tol=tol, dtype=dtype, boundary="periodic",
                         max_steps=400_000, progress=False)
        assert r.converged and r.percolates
        k[tau] = r.k_lu
    spread = max(abs(v / k[1.0] - 1) for v in k.values())
    # measured 7.2e-9 (float64, tol 1e-8; bound 5 tol); the single-parity sampling gave percents
    assert spread < bound, k


def test_bgk_far_from_its_exact_tau_is_flagged():
    a = _bed()
    with pytest.warns(RuntimeWarning, match="BGK at tau=0.51: its permeability depends on tau"):
        r = permeability(a, 1.0, "z", tau=0.51, collision="bgk", tol=1e-4, boundary="periodic",
                         progress=False, max_steps=200_000)
    assert "BGK at tau=0.51" in r.notes
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # tau = 1/2 + sqrt(3)/4: no warning
        permeability(a, 1.0, "z", tau=0.5 + math.sqrt(3) / 4, collision="bgk", tol=1e-4,
                     boundary="periodic", progress=False)


def test_thin_image_is_flagged_and_a_blocked_sample_says_why():
    a = np.ones((12, 2, 12), np.uint8)
    a[4:8, :, 4:8] = 0  # a square rod across a two-node gap between walls along y
    with pytest.warns(RuntimeWarning, match=r"very thin along y \(2 voxels\) between walls"):
        r = permeability(a, 1.0, "z", tol=1e-4, progress=False,
                         boundary={"x": "periodic", "y": "walls", "z": "periodic"})
    assert "thin along y" in r.notes
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # periodic: an extruded 2-D medium, noted only
        r = permeability(a[:, :1], 1.0, "z", tol=1e-4, boundary="periodic", progress=False)
    assert "invariant along that axis" in r.notes
    blocked = _bed()
    blocked[:, :, 8] = 0  # a solid layer across the flow direction
    r = permeability(blocked, 1.0, "z", tol=1e-4, boundary="periodic", progress=False)
    assert not r.percolates and r.k_lu == 0.0 and r.converged
    assert "z" in r.reason and r.reason
