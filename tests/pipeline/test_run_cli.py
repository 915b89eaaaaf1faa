"""End to end through the real CLI (subprocess): quick.yaml, outputs, cache reuse, errors."""

import json
import subprocess
import sys
from pathlib import Path

import h5py
import pytest

ROOT = Path(__file__).resolve().parents[2]


def _pipeline(*args, cwd=ROOT):
    return subprocess.run([sys.executable, "-m", "sedflow.cli", *map(str, args)], cwd=cwd,
                          capture_output=True, text=True, timeout=900)


@pytest.fixture(scope="module")
def quick_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("quick")
    first = _pipeline("run", "configs/quick.yaml", "--out", out)
    assert first.returncode == 0, first.stderr[-3000:]
    return out, first


def test_quick_run_outputs_are_physical_and_reread(quick_run):
    out, first = quick_run
    s = json.loads((out / "summary.json").read_text())
    p, v, f = s["packing"], s["voxels"], s["flow"]
    # a random loose packing: Pilotti/Visscher-Bolsterli porosity ~0.42 for narrow gradings
    assert 0.38 < p["porosity"] < 0.44
    assert abs(v["porosity_voxels"] - p["porosity"]) < 0.02  # 3 voxels per radius
    assert f["converged"] and f["percolates"]
    # Kozeny-Carman: measured packs lie within a factor ~1.5 of it (lbm_analytic.md)
    assert 1 / 2 < f["k_m2"] / f["kozeny_carman_m2"] < 2
    assert f["mach"] < 0.05 and f["reynolds"] < 0.1
    for stage in ("packing", "voxels", "flow"):
        files = list(out.glob(f"{stage}-*.h5"))
        assert len(files) == 1
        with h5py.File(files[0]) as h:
            g = h[stage if stage != "voxels" else next(iter(h))]
            assert "sedflow_version" in g.attrs and "config" in g.attrs
    assert "porosity (exact, interior)" in first.stdout


def test_second_run_reuses_every_stage(quick_run):
    out, _ = quick_run
    again = _pipeline("run", "configs/quick.yaml", "--out", out)
    assert again.returncode == 0
    assert again.stdout.count("(cached)") == 3


def test_changing_flow_only_reuses_packing_and_voxels(quick_run, tmp_path):
    out, _ = quick_run
    again = _pipeline("run", "configs/quick.yaml", "--out", out, "--until", "voxels",
                      "--set", "flow.tau=0.8")
    assert again.returncode == 0 and again.stdout.count("(cached)") == 2


def test_bad_config_message_and_nothing_written(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text((ROOT / "configs" / "quick.yaml").read_text()
                   .replace("boundary: periodic", "boundary: period"))
    out = tmp_path / "out"
    r = _pipeline("run", bad, "--out", out)
    assert r.returncode == 2
    assert "deposition.boundary: 'period' is not one of 'periodic' or 'walls'" in r.stderr
    assert "did you mean 'periodic'" in r.stderr
    assert not out.exists()


def test_validate(tmp_path):
    r = _pipeline("validate", "configs/mixtureD.yaml")
    assert r.returncode == 0 and "valid" in r.stdout


def test_flow_command_on_a_voxel_file_matches_the_pipeline(quick_run, tmp_path):
    out, _ = quick_run
    vox = next(out.glob("voxels-*.h5"))
    r = _pipeline("flow", vox, "--tol", "1e-5", "--out", tmp_path / "f.h5")
    assert r.returncode == 0, r.stderr[-2000:]
    from sedflow.io.flow_h5 import load_flow

    k_cli = load_flow(tmp_path / "f.h5")["k_m2"]
    k_run = load_flow(next(out.glob("flow-*.h5")))["k_m2"]
    assert k_cli == pytest.approx(k_run, rel=1e-6)  # same image, solver and tolerance
