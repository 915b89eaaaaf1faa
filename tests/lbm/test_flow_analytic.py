"""Flow solver against the analytic references of docs/reference/lbm_analytic.md."""

import numpy as np
import pytest
from analytic import (
    SQUARE_DUCT,
    ZICK_HOMSY,
    channel,
    channel_k,
    duct,
    sangani_acrivos,
    sphere_cell,
    sphere_drag,
)

from sedflow.lbm import permeability


def _channel_k(n, **kw):
    a = channel(n)
    r = permeability(a, 1e-6, "x", boundary="periodic", progress=False, **kw)
    assert r.converged
    return r.k_lu * a.size / (n * a.shape[0] * a.shape[2]), r  # node average over the channel


@pytest.mark.parametrize("tau", [0.8, 1.5])
def test_plane_channel_trt_exact(tau):
    # float64: the discrete TRT solution with Lambda = 3/16 is N^2/12 + 1/24 to round-off
    k, r = _channel_k(16, tau=tau, dtype="float64", tol=1e-12)
    assert abs(k / channel_k(16) - 1) < 1e-6
    assert r.mach < 0.05 and r.reynolds < 0.1


def test_plane_channel_float32():
    # float32 (deviation storage) reaches the exact value to a few 1e-6
    k, _ = _channel_k(16, tau=1.0, dtype="float32", tol=1e-8)
    assert abs(k / channel_k(16) - 1) < 2e-5


def test_plane_channel_bgk_depends_on_tau():
    k1, _ = _channel_k(16, tau=1.5, collision="bgk", dtype="float64", tol=1e-12)
    # BGK: Lambda = (tau - 1/2)^2, wall slip term g (16 Lambda - 3) / (24 nu) of the reference
    lam = 1.0**2
    expect = channel_k(16) + (16 * lam - 3) / 24
    assert abs(k1 / expect - 1) < 1e-6


def test_square_duct():
    # a = 32 is cheap here: the duct is one voxel long (periodic), 1024 fluid nodes
    a = 32
    r = permeability(duct(a), 1e-6, "x", boundary="periodic", tol=1e-7, progress=False)
    k = r.k_lu * (a + 2) ** 2 / a**2
    assert r.converged
    # measured +9.1e-4 (tau 0.6) and +9.3e-4 (tau 1.0): halfway bounce-back at 32 nodes across
    # (the corner flow is not resolved); the reference is given to 1.4e-5. Tolerance 3e-3.
    assert abs(k / (SQUARE_DUCT * a**2) - 1) < 3e-3


# one-sphere periodic cells at sphere diameter ~16 voxels (the D >= 32 study runs in
# scripts/lbm_resolution_study.py); measured errors at this resolution are +1.5..+2.1 % against
# Sangani-Acrivos at the voxelised solid fraction, so the CI tolerance is 3 %.
CELLS = {0.05: 34, 0.1: 28, 0.125: 26, 0.216: 22}


def _sphere(phi):
    cell = CELLS[phi]
    return sphere_cell(cell, cell * (3 * phi / (4 * np.pi)) ** (1 / 3))


@pytest.mark.parametrize("phi", [0.05, 0.1, 0.125, 0.216])
def test_sphere_array_sangani_acrivos(phi):
    img = _sphere(phi)
    r = permeability(img, 1e-6, "x", boundary="periodic", tol=1e-7, progress=False)
    assert r.converged
    K, phi_vox = sphere_drag(r.k_lu, img)
    assert abs(K / sangani_acrivos(phi_vox) - 1) < 0.03
    if phi in ZICK_HOMSY:
        # the series reproduces Zick & Homsy's table to 0.2 %
        assert abs(sangani_acrivos(phi) / ZICK_HOMSY[phi] - 1) < 2e-3
        # drag shifted from the voxelised to the nominal solid fraction with the series
        K_nom = K * sangani_acrivos(phi) / sangani_acrivos(phi_vox)
        assert abs(K_nom / ZICK_HOMSY[phi] - 1) < 0.03


def test_isotropy_of_tensor():
    # centred sphere: the voxel image has cubic symmetry, so the tensor must be isotropic. In
    # float64 the three runs are the same computation up to the axis permutation: measured
    # diagonal spread 0 (bit for bit, same steps) and off-diagonal 4.9e-18 of k, round-off;
    # tolerances 1e-15 and 2e-17. (float32 spreads the diagonal by 2.5e-7 at tau 0.6 and 6.8e-8
    # at tau 1.0: storage round-off, which also makes each direction stop at other steps.)
    r = permeability(_sphere(0.216), 1e-6, "xyz", boundary="periodic", tol=1e-7, progress=False,
                     dtype="float64")
    t = r.tensor_lu
    d = np.diag(t)
    assert r.converged and t.shape == (3, 3)
    assert np.ptp(d) / d.mean() < 1e-15
    assert np.abs(t - np.diag(d)).max() / d.mean() < 2e-17
    assert np.allclose(r.tensor_m2, t * 1e-12)
    assert r.k_lu == pytest.approx(d.mean())


def test_tensor_rotates_with_the_image():
    # off-centre sphere (no cubic symmetry): permuting the image axes permutes the tensor
    cell = 22
    img = sphere_cell(cell, cell * (3 * 0.216 / (4 * np.pi)) ** (1 / 3), centre=(11.3, 10.8, 11.1))
    kw = dict(boundary="periodic", tol=1e-8, progress=False, dtype="float64")
    t = permeability(img, 1.0, "xyz", **kw).tensor_lu
    perm = (1, 2, 0)
    tp = permeability(np.transpose(img, perm), 1.0, "xyz", **kw).tensor_lu
    assert np.allclose(tp, t[np.ix_(perm, perm)], rtol=0, atol=1e-6 * np.trace(t))
    assert np.allclose(t, t.T, rtol=0, atol=1e-6 * np.trace(t))  # Onsager symmetry


def test_viscosity_independence_trt_and_bgk_dependence():
    img = _sphere(0.216)
    kw = dict(boundary="periodic", tol=1e-8, progress=False, dtype="float64")
    trt = [permeability(img, 1.0, "x", tau=t, **kw).k_lu for t in (0.6, 1.0, 1.5)]
    bgk = [permeability(img, 1.0, "x", tau=t, collision="bgk", **kw).k_lu for t in (0.6, 1.5)]
    # TRT at fixed Lambda with halfway bounce-back: k independent of tau; measured spread 6.1e-9,
    # the convergence tol (1e-8) of each run bounds it by 2e-8
    assert (max(trt) - min(trt)) / np.mean(trt) < 2e-8
    # BGK: the wall slip depends on tau; measured 23 % between tau 0.6 and 1.5
    assert abs(bgk[1] / bgk[0] - 1) > 0.1


def test_float32_matches_float64():
    # measured 9.0e-7 at tau 0.6 (the default) and 5.7e-6 at tau 1.0: float32 storage
    # round-off, which depends on tau; tau pinned, tolerance 4e-6 (4.5 x)
    img = _sphere(0.125)
    kw = dict(boundary="periodic", tol=1e-8, progress=False, tau=0.6)
    k32 = permeability(img, 1.0, "x", dtype="float32", **kw).k_lu
    k64 = permeability(img, 1.0, "x", dtype="float64", **kw).k_lu
    assert abs(k32 / k64 - 1) < 4e-6
