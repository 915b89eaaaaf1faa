"""Checks of the naive TRT/CLI steady-state reference (tests/lbm/naive_trt.py).

All cases are tiny (<= 6^3 nodes); the direct sparse solves take about a second each.
"""

from __future__ import annotations

import numpy as np
import pytest
from naive_trt import _boundary_links, collide_dev, steady_state, stream_dev

from sedflow.lbm.lattice import C, W

N = 8          # fluid nodes across the channel
FORCE = 1e-6   # small: the quadratic terms stay < 1e-10 relative


def _channel():
    solid = np.zeros((1, N + 2, 1), dtype=bool)
    solid[:, 0] = solid[:, -1] = True
    return solid


def _sphere(n, centre, radius):
    """Solid ball on an n^3 periodic box, with delta from the exact ray-sphere intersection."""
    centre = np.asarray(centre, dtype=float)
    idx = np.indices((n, n, n)).reshape(3, -1).T
    solid = (np.linalg.norm(idx - centre, axis=1) < radius).reshape(n, n, n)

    def delta(x, d):
        p = np.asarray(x, dtype=float) - centre
        c = C[d].astype(float)
        a, b, cc = c @ c, 2.0 * (p @ c), p @ p - radius ** 2
        t = (-b - np.sqrt(b * b - 4.0 * a * cc)) / (2.0 * a)   # first crossing from outside
        assert 0.0 < t <= 1.0
        return t

    return solid, delta


def _node_average_k(res):
    return res["k"] * (N + 2) / N


@pytest.mark.parametrize("tau", [0.8, 1.5])
def test_channel_halfway_trt_magic(tau):
    """TRT, Lambda = 3/16, halfway walls at y = 1/2 and N + 1/2: exact parabola, H = N."""
    res = steady_state(_channel(), {}, (FORCE, 0, 0), tau=tau)
    assert res["picard_converged"]
    assert res["residual"] < 1e-18 and abs(res["mass_defect"]) < 1e-18
    assert _node_average_k(res) == pytest.approx(N ** 2 / 12 + 1 / 24, rel=0, abs=1e-10)
    # explicit delta = 1/2 (kappa = 0) is plain halfway bounce-back
    res2 = steady_state(_channel(), lambda x, d: 0.5, (FORCE, 0, 0), tau=tau)
    assert res2["k"] == pytest.approx(res["k"], rel=1e-13)


@pytest.mark.parametrize("tau", [0.8, 1.5])
def test_channel_halfway_bgk_like(tau):
    """tau_minus = tau (Lambda = (tau - 1/2)^2): the halfway wall slips by a Lambda-dependent
    amount."""
    lam = (tau - 0.5) ** 2
    res = steady_state(_channel(), {}, (FORCE, 0, 0), tau=tau, Lambda=lam)
    assert res["tau_minus"] == pytest.approx(tau, rel=1e-14)
    expected = N ** 2 / 12 + 1 / 24 + (16 * lam - 3) / 24
    assert _node_average_k(res) == pytest.approx(expected, rel=0, abs=1e-10)


def test_channel_cli_delta_03():
    """CLI walls at delta = 0.3 (walls at y = 0.7 and N + 0.3, H = N - 1 + 0.6 = 7.6).

    Measured (N = 8, Lambda = 3/16):
      node-averaged k = nu <u>_nodes / F = 4.675 (all three tau), vs the continuum parabola with
      the true walls sampled at the nodes 4.595 and its channel average H^2/12 = 4.8133;
      the fitted parabola vanishes at y = 0.679005 and 8.320995 (true 0.7, 8.3: 0.021 outside);
      relative spread of k over tau = 0.6, 1, 1.5: 1.4e-14; parabola fit residual ~1e-15 u_max.
    """
    y = np.arange(1, N + 1, dtype=float)
    lo, hi = 0.7, N + 0.3
    ks = []
    for tau in (0.6, 1.0, 1.5):
        res = steady_state(_channel(), lambda x, d: 0.3, (FORCE, 0, 0), tau=tau)
        assert res["picard_converged"]
        assert res["residual"] < 1e-18 and abs(res["mass_defect"]) < 1e-18
        u = res["u"][0, 0, 1:-1, 0]
        assert np.abs(res["u"][1:]).max() < 1e-12 * u.max()
        p = np.polyfit(y, u, 2)
        fit_err = np.abs(np.polyval(p, y) - u).max() / u.max()
        assert fit_err < 1e-12                                  # a parabola at the fluid nodes
        assert p[0] == pytest.approx(-FORCE / (2 * res["nu"]), rel=1e-10)   # bulk curvature
        walls = np.sort(np.roots(p).real)
        assert abs(walls[0] - lo) < 0.05 and abs(walls[1] - hi) < 0.05
        assert walls[0] + walls[1] == pytest.approx(N + 1, abs=1e-9)   # symmetric
        k_node = _node_average_k(res)
        ks.append(k_node)
        cont_nodes = np.mean((y - lo) * (hi - y)) / 2.0
        H = hi - lo
        print(f"\nCLI delta=0.3 tau={tau}: node-averaged k={k_node:.12f}  continuum at nodes="
              f"{cont_nodes:.12f}  H^2/12={H * H / 12:.12f}  fitted walls={walls[0]:.6f},"
              f"{walls[1]:.6f} (true {lo}, {hi})  fit residual/u_max={fit_err:.2e}")
    spread = (max(ks) - min(ks)) / np.mean(ks)
    print(f"relative spread of k over tau: {spread:.2e}")
    assert spread < 1e-10
    assert ks[0] == pytest.approx(4.675, abs=1e-9)


def test_sphere_cubic_symmetry():
    """6^3 periodic box, solid ball r = 1.7 at the box centre (2.5, 2.5, 2.5), CLI from ray hits.

    Measured: k = 1.648845984... (tau = 1); with the Stokes scheme the mass defect is round-off
    (~1e-20: a first-order term is forbidden by the reflection symmetry); with the full scheme
    (``stokes=False``) it is -4.77e-11 at F = 1e-6, second order in F.
    """
    solid, delta = _sphere(6, (2.5, 2.5, 2.5), 1.7)
    assert solid.sum() == 32
    ks, defects = [], []
    for axis in range(3):
        F = np.zeros(3)
        F[axis] = FORCE
        res = steady_state(solid, delta, F, tau=1.0)
        assert res["picard_converged"]
        # full residual = |alpha| / 3 (uniform density drift, O(F^2) here), 8.6e-14 at F = 1e-6
        assert res["residual"] < 1e-12
        assert res["residual_modulo_mass"] < 1e-12 * FORCE
        other = np.delete(res["mean_u"], axis)
        assert np.abs(other).max() < 1e-12 * res["mean_u"][axis]
        ks.append(res["k"])
        defects.append(res["mass_defect"])
    print(f"\nsphere k_x, k_y, k_z = {ks}, mass defects {defects}")
    assert min(ks) > 0
    assert (max(ks) - min(ks)) / ks[0] < 1e-10
    assert np.abs(defects).max() < 1e-18
    # full scheme: the mass defect scales as F^2 (cached factorisation: cheap)
    full = [steady_state(solid, delta, (m * FORCE, 0, 0), tau=1.0, stokes=False)
            for m in (1, 2)]
    assert full[1]["mass_defect"] / full[0]["mass_defect"] == pytest.approx(4.0, rel=1e-4)
    assert full[1]["k"] == pytest.approx(ks[0], rel=1e-8)


def test_cli_mass_drift_is_exact():
    """Off-centre ball: CLI does not conserve mass at first order in F.  The returned state drifts
    uniformly, B(f) - f = alpha w, and its velocity is stationary under actual time stepping."""
    solid, delta = _sphere(5, (2.3, 2.0, 2.0), 1.3)
    F = np.array([FORCE, 0.0, 0.0])
    tau = 1.0
    res = steady_state(solid, delta, F, tau=tau)
    res2 = steady_state(solid, delta, 2 * F, tau=tau)
    nf = res["n_fluid"]
    # measured: mass_defect = 6.10e-6 per step at F = 1e-6 (linear in F)
    assert abs(res["mass_defect"]) > 1e-7
    assert res2["mass_defect"] / res["mass_defect"] == pytest.approx(2.0, rel=1e-4)
    assert res["mass_defect"] == pytest.approx(res["alpha"] * nf, rel=1e-10)
    assert res["residual"] == pytest.approx(abs(res["alpha"]) * W.max(), rel=1e-8)
    assert res["residual_modulo_mass"] < 1e-12 * FORCE
    # time stepping from the returned state with the full nonlinear scheme
    fluid = ~solid
    links = _boundary_links(solid, delta)
    g0 = res["f_minus_w"][:, fluid]
    assert np.abs(g0 + W[:, None] - res["f"][:, fluid]).max() < 1e-15
    g = g0
    u0 = res["u"][:, fluid]
    for step in range(1, 4):
        gt = np.full(res["f"].shape, np.nan)
        gt[:, fluid] = collide_dev(g, F, tau, res["tau_minus"])
        g = stream_dev(gt, solid, links)[:, fluid]
        u = C.T.astype(float) @ g + 0.5 * F[:, None]
        assert np.abs(u - u0).max() < 1e-12 * np.abs(u0).max()
        drift = g - g0
        assert np.abs(drift - step * res["alpha"] * W[:, None]).max() < 1e-12 * FORCE


def test_delta_dict_rejects_non_boundary_links():
    with pytest.raises(ValueError):
        steady_state(_channel(), {(0, 4, 0, 3): 0.3}, (FORCE, 0, 0))
