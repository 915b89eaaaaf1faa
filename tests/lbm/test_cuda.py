"""The CUDA kernels (lbm/_cuda_kernels.py) against the CPU kernels.

In CI (no GPU) they run under Numba's CUDA simulator in a subprocess (the simulator must be
switched on before numba.cuda is first imported): populations after each of the first steps,
even and odd, the device reductions of the convergence check and the mass shift equal the CPU
kernels' to round-off (float64: 1e-13 of the largest population; float32: 1e-6, a few ulp),
for periodic faces, halfway walls, symmetry planes with and without sign reversal and
interpolated walls; and the whole solver gives the same k, history and velocity on both
devices. On a real GPU the analytic cases of test_flow_analytic.py are run on both devices.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from cuda_sim_cases import CASES

pytestmark = pytest.mark.gpu
HERE = Path(__file__).parent


def _simulator_usable() -> str:
    try:
        import numba.cuda.simulator  # noqa: F401
    except Exception as err:  # pragma: no cover - numba without its CUDA target
        return f"Numba's CUDA simulator cannot be imported ({err})"
    return ""


@pytest.fixture(scope="module")
def simulated():
    why = _simulator_usable()
    if why:
        pytest.skip(why)
    env = dict(os.environ, NUMBA_ENABLE_CUDASIM="1", PYTHONWARNINGS="ignore")
    out = subprocess.run([sys.executable, str(HERE / "cuda_sim_cases.py")], cwd=HERE, env=env,
                         capture_output=True, text=True, timeout=900)
    assert out.returncode == 0, out.stderr[-3000:]
    return json.loads(out.stdout.strip().splitlines()[-1])


@pytest.mark.parametrize("case", list(CASES))
def test_kernels_equal_the_cpu_kernels_step_by_step(simulated, case):
    r = simulated[case]
    tol = 1e-13 if CASES[case][4] == "float64" else 1e-6
    assert len(r["population_diff"]) == 6  # even, odd, even, ... each compared
    assert max(r["population_diff"]) < tol, r["population_diff"]
    assert max(r["stats_diff"]) < 1e-5 if tol == 1e-6 else max(r["stats_diff"]) < 1e-12
    assert r["shift_diff"] < tol
    interpolated = CASES[case][2]
    # the cases exercise what they name (with halfway gaps the gradient rule takes every
    # one-sided link: no CLI link is left)
    assert (r["n_wall_links"] + r["n_grad_links"] > 100) is interpolated
    assert (r["n_gap_links"] > 20) is (CASES[case][5] == "parabolic")
    assert (r["n_grad_links"] > 100) is (CASES[case][6] == "gradient")
    if CASES[case][6] == "gradient":
        assert r["grad_across_planes"] > 10  # reflected second nodes exercised
    if CASES[case][0][2] == "mirror":
        assert r["n_plane_links"] > 100
        assert r["sign_reversing"] is (CASES[case][3] == 2)


@pytest.mark.parametrize("case", list(CASES))
def test_solver_gives_the_same_k_history_and_velocity(simulated, case):
    s = simulated[case]["solver"]
    tol = 1e-12 if CASES[case][4] == "float64" else 1e-6
    assert s["device"].startswith("cuda: Numba CUDA simulator")
    assert s["steps"][0] == s["steps"][1]
    assert s["k_last_rel_diff"] < tol
    assert s["history_rel_diff"] < tol
    assert s["velocity_rel_diff"] < 10 * tol


def test_auto_never_picks_the_simulator_and_cuda_names_its_reason():
    """``device="auto"`` is the CPU without a real GPU; the result says which ran."""
    from sedflow.lbm import permeability
    from sedflow.lbm.cuda import cuda_status, resolve_device

    ok, what = cuda_status()  # the simulator counts as usable; auto never picks it
    img = np.ones((6, 6, 6), np.uint8)
    img[2:4, 2:4, :] = 0
    r = permeability(img, 1.0, "z", boundary="periodic", tol=1e-4, progress=False)
    if _real_gpu():
        assert r.device.startswith("cuda: ")
    else:
        assert r.device == "cpu"
    if not ok:
        with pytest.raises(ValueError, match="device='cuda': "):
            resolve_device("cuda")
    with pytest.raises(ValueError, match="device='gpu' is not one of 'auto', 'cpu', 'cuda'"):
        resolve_device("gpu")


def _real_gpu() -> bool:
    from numba import config

    from sedflow.lbm.cuda import cuda_status

    return cuda_status()[0] and not config.ENABLE_CUDASIM


needs_gpu = pytest.mark.skipif("not _real_gpu()", reason="no CUDA GPU here (CI has none)")


@needs_gpu
@pytest.mark.parametrize("dtype", ["float64", "float32"])
def test_gpu_plane_channel_exact(dtype):
    """On a GPU: the plane channel's TRT solution N^2/12 + 1/24 (float64 to 1e-6), and the
    CPU's k to 1e-5."""
    from analytic import channel, channel_k

    from sedflow.lbm import permeability

    a = channel(16)
    kw = dict(boundary="periodic", progress=False, tau=0.8, dtype=dtype,
              tol=1e-12 if dtype == "float64" else 1e-8)
    ks = {d: permeability(a, 1e-6, "x", device=d, **kw) for d in ("cpu", "cuda")}
    scale = a.size / (16 * a.shape[0] * a.shape[2])
    if dtype == "float64":
        assert abs(ks["cuda"].k_lu * scale / channel_k(16) - 1) < 1e-6
    assert ks["cuda"].k_lu == pytest.approx(ks["cpu"].k_lu, rel=1e-5)


@needs_gpu
@pytest.mark.parametrize("geometry", ["duct", "sphere_0.05", "sphere_0.216"])
def test_gpu_analytic_geometries_give_the_cpu_k(geometry):
    from analytic import duct, sphere_cell

    from sedflow.lbm import permeability

    if geometry == "duct":
        img = duct(32)
    else:
        phi = float(geometry.split("_")[1])
        cell = {0.05: 34, 0.216: 22}[phi]
        img = sphere_cell(cell, cell * (3 * phi / (4 * np.pi)) ** (1 / 3))
    kw = dict(boundary="periodic", tol=1e-7, progress=False)
    k = {d: permeability(img, 1e-6, "x", device=d, **kw).k_lu for d in ("cpu", "cuda")}
    assert k["cuda"] == pytest.approx(k["cpu"], rel=1e-5)


def test_auto_runs_on_the_cpu_when_the_gpu_is_too_small(monkeypatch):
    """device='auto' with a GPU whose free memory is too small runs on the CPU and says so
    (warning and FlowResult.notes); device='cuda' is refused with the numbers."""
    from sedflow.lbm import cuda as lc
    from sedflow.lbm import permeability

    def too_small(need):
        raise MemoryError(f"the flow needs ~{need / 2**30:.2f} GiB on the GPU, which has "
                          "0.00 GiB free")

    monkeypatch.setattr(lc, "resolve_device", lambda d: ("cpu", "CPU") if d == "cpu"
                        else ("cuda", "GPU 0: a small GPU"))
    monkeypatch.setattr(lc, "check_gpu_memory", too_small)
    img = np.ones((6, 6, 6), np.uint8)
    img[2:4, 2:4, :] = 0
    kw = dict(boundary="periodic", tol=1e-4, progress=False)
    with pytest.warns(RuntimeWarning, match="ran on the CPU"):
        r = permeability(img, 1.0, "z", device="auto", **kw)
    assert r.device == "cpu" and "ran on the CPU (device='auto')" in r.notes
    assert r.k_lu == pytest.approx(permeability(img, 1.0, "z", device="cpu", **kw).k_lu)
    with pytest.raises(MemoryError, match="GiB on the GPU"):
        permeability(img, 1.0, "z", device="cuda", **kw)
