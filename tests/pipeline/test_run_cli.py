"""End to end through the real CLI (subprocess): quick.yaml, outputs, cache reuse, errors."""

import json
import re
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


@pytest.fixture(scope="module")
def reference_k(quick_run):
    """k [m^2] of the stored voxel image (and its stored wall fractions) computed here with
    ``sedflow.lbm.permeability`` directly, float64 and tol 1e-8, with the exact wall fractions
    ("interpolated") and with halfway bounce-back."""
    from sedflow.io.voxels_h5 import load_voxels, load_walls
    from sedflow.lbm import permeability

    out, _ = quick_run
    vox = next(out.glob("voxels-*.h5"))
    image, walls = load_voxels(vox), load_walls(vox)
    assert walls is not None and walls.n_tunnel > 0  # the tunnel links, through the file
    kw = dict(boundary=tuple("periodic" if p else "mirror" for p in image.periodic),
              dtype="float64", tol=1e-8, progress=False)
    ks = {scheme: permeability(image.alpha, image.voxel_size, "z", walls=w, **kw)
          for scheme, w in (("interpolated", walls), ("halfway", None))}
    assert all(r.converged for r in ks.values())
    return {scheme: r.k_m2 for scheme, r in ks.items()}


def test_quick_run_outputs_are_physical_and_reread(quick_run, reference_k):
    out, first = quick_run
    s = json.loads((out / "summary.json").read_text())
    p, v, f = s["packing"], s["voxels"], s["flow"]
    # a random loose packing: Pilotti/Visscher-Bolsterli porosity ~0.42 for narrow gradings
    assert 0.38 < p["porosity"] < 0.44
    assert abs(v["porosity_voxels"] - p["porosity"]) < 0.02  # 3 voxels per radius
    assert f["converged"] and f["percolates"]
    # Kozeny-Carman: measured packs lie within a factor ~1.5 of it (lbm_analytic.md); a loose
    # physical sanity check only (1.22 here)
    assert 1 / 2 < f["k_m2"] / f["kozeny_carman_m2"] < 2
    # the pipeline's k against an independent permeability() run on the stored image: measured
    # 8.7e-7 (tau 0.6; 3.7e-6 at tau 1.0), within the pipeline's convergence tol (1e-5 in
    # quick.yaml), the tolerance; halfway walls would be 5.7 % off
    assert f["k_m2"] == pytest.approx(reference_k["interpolated"], rel=1e-5)
    assert f["wall_scheme"] == "interpolated"
    assert f["mach"] < 0.05 and f["reynolds"] < 0.1
    for stage in ("packing", "voxels", "flow"):
        files = list(out.glob(f"{stage}-*.h5"))
        assert len(files) == 1
        with h5py.File(files[0]) as h:
            g = h[stage if stage != "voxels" else next(iter(h))]
            assert "sedflow_version" in g.attrs and "config" in g.attrs
    assert "porosity (exact, interior)" in first.stdout


def test_report_html_is_self_contained(quick_run):
    """Every figure is embedded (the HTML survives being moved without its PNGs), has alt
    text, and no raw Markdown backticks reach the HTML."""
    import re

    out, _ = quick_run
    text = (out / "report.html").read_text()
    imgs = re.findall(r"<img [^>]*>", text)
    assert len(imgs) >= 5
    assert all("src='data:image/png;base64," in i and "alt='" in i for i in imgs)
    assert "`" not in text
    assert "pore_size.png" in (out / "report.md").read_text()


def test_summary_has_the_pore_size_distribution(quick_run):
    """Local-thickness diameters of the quick bed: below the grain diameter (pores are the
    spaces between grains) and ordered. Measured d50 / 2 R50: 0.33 here (3 voxels per R50,
    so d50 = 2 voxels: coarse), 0.50 on mixture D at 4 voxels per R50."""
    out, _ = quick_run
    s = json.loads((out / "summary.json").read_text())
    ps = s["pore_size"]
    d_grain = 2 * s["grading"]["nominal"]["median_radius"]
    assert 0 < ps["d10_m"] <= ps["d50_m"] <= ps["d90_m"]
    assert 0.2 * d_grain < ps["d50_m"] < d_grain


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


@pytest.mark.parametrize("scheme", ["interpolated", "halfway"])
def test_flow_command_on_a_voxel_file(quick_run, reference_k, tmp_path, scheme):
    # The CLI's own reading of a voxel file (voxel size, boundaries from the periodic flags,
    # the stored wall fractions unless --wall-scheme halfway) against permeability() called
    # here on the same arrays. (The former check, CLI vs pipeline with the same tolerance,
    # compared two calls of the same solver with the same arguments.) float64, tol 1e-7:
    # measured 1.1e-7 (interpolated: the run stopped at an estimated remaining error of 9.8e-8)
    # and 5.7e-8 (halfway); tolerance 3e-7. The two schemes differ by 5.7 %.
    out, _ = quick_run
    vox = next(out.glob("voxels-*.h5"))
    extra = ["--wall-scheme", "halfway"] if scheme == "halfway" else []
    r = _pipeline("flow", vox, "--dtype", "float64", "--tol", "1e-7", "--out", tmp_path / "f.h5",
                  *extra)
    assert r.returncode == 0, r.stderr[-2000:]
    # the step count reads as a number, not a tuple ("after (2300,) steps")
    assert re.search(r"after \d+ steps;", r.stdout), r.stdout
    from sedflow.io.flow_h5 import load_flow

    f = load_flow(tmp_path / "f.h5")
    assert f["wall_scheme"] == scheme
    assert f["k_m2"] == pytest.approx(reference_k[scheme], rel=3e-7)


def test_unconverged_flow_fails_the_run(tmp_path, capsys):
    # `--set flow.max_steps=200` printed a warning and k = nan with rc 0
    from sedflow.cli import main

    out = tmp_path / "q"
    argv = ["run", str(ROOT / "configs" / "quick.yaml"), "--out", str(out), "--set",
            "flow.max_steps=200", "--set", "flow.tol=1e-9", "--set", "flow.window=100"]
    assert main(argv) == 6
    err = [ln for ln in capsys.readouterr().err.splitlines() if ln.startswith("error:")]
    assert len(err) == 1 and "did not converge" in err[0] and "after 200 steps" in err[0]
    assert "flow.max_steps (now 200)" in err[0] and "products are kept" in err[0]
    assert list(out.glob("flow-*.h5"))  # the products are kept
    # a fixed step count asked for: no failure, the same flow product is reused
    assert main(argv + ["--set", "flow.require_convergence=false"]) == 0


def test_walls_box_too_narrow_for_the_interior_says_so(tmp_path, capsys):
    # a walls box narrower than twice the wall margin was reported as "bed is too thin"
    from sedflow.cli import main

    argv = ["run", str(ROOT / "configs" / "quick.yaml"), "--out", str(tmp_path / "w"),
            "--until", "voxels", "--set", "deposition.boundary=walls",
            "--set", "deposition.box={lx: 12, ly: 12, unit: median_radius}"]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert "too narrow for the wall margin" in err and "too thin" not in err
