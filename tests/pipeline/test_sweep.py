"""Studies on dask.distributed: tables, resume, a failing point, study-file validation.

One LocalCluster (2 workers x 1 thread, 1 Numba thread each) is shared by the module; the
realisations are configs/quick.yaml (about a second each once Numba's cache is warm).
"""

import json
import math
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest

from sedflow.pipeline.sweep import (
    StudyError,
    check_key_path,
    load_study,
    parse_study,
    point_id,
    run_study,
)

ROOT = Path(__file__).resolve().parents[2]
STUDIES = ROOT / "configs" / "studies"
QUICK = str(ROOT / "configs" / "quick.yaml")

pytest.importorskip("distributed")


@pytest.fixture(scope="module")
def client(tmp_path_factory):
    from distributed import Client

    from sedflow.pipeline.sweep import _identity, local_cluster, realise

    # one realisation in this process first: with an empty Numba cache the kernels are then
    # compiled once here (and cached) instead of once per worker
    study = load_study(STUDIES / "tiny.yaml")
    r = study.realisations[0]
    warm = realise({"config": r.config, "out_dir": str(tmp_path_factory.mktemp("warm")),
                    "until": "flow", "hash": r.hash, "row": _identity(study, r)})
    assert warm["status"] == "ok", warm.get("traceback")
    cluster = local_cluster(workers=2, numba_threads=1, dashboard_address=":0")
    c = Client(cluster)
    yield c
    c.close()
    cluster.close()


@pytest.fixture(scope="module")
def tiny(client, tmp_path_factory):
    out = tmp_path_factory.mktemp("tiny")
    study = load_study(STUDIES / "tiny.yaml")
    first = run_study(study, client=client, out_dir=out)
    return study, out, first


def _mtimes(folder: Path) -> dict:
    return {p: p.stat().st_mtime_ns for p in folder.rglob("*")
            if p.is_file() and p.suffix in (".h5", ".json") and p.name != "study.json"}


def test_tiny_study_table(tiny):
    study, out, res = tiny
    t = res.table
    assert res.n_computed == 4 and res.n_resumed == 0 and res.n_failed == 0
    assert len(t) == 4 and (t["status"] == "ok").all()
    assert sorted(t["grading.sigma"].unique()) == [0.15, 0.25]
    assert sorted(t["seed"]) == [1, 1, 2, 2]
    assert t["point"].nunique() == 2
    # physical values of a random loose pack and a converged flow along z
    assert t["porosity"].between(0.36, 0.45).all()
    assert (abs(t["porosity_voxels"] - t["porosity"]) < 0.03).all()
    assert (t["specific_surface_per_m"] > 0).all() and t["coordination"].between(5, 7).all()
    assert (t["max_contacts"] >= 8).all()
    assert t["converged"].all() and (t["steps"] > 0).all()
    assert (t["k_m2"] > 0).all() and (t["k_z_m2"] == t["k_m2"]).all()
    assert t["k_x_m2"].isna().all() and t["k_y_m2"].isna().all()
    assert ((t["k_m2"] / t["kozeny_carman_m2"]).between(0.5, 2.0)).all()
    # every realisation has its interior k (3 R50 from each mirrored face left out): a window of
    # 3.7 R50 in a 10-R50 plug, so beside the faces' end effect (it lowers the interior k by a
    # few %) its own material differs from the plug's (measured 0.93-1.03 of the plug's k)
    assert ((t["k_interior_m2"] / t["k_m2"]).between(0.75, 1.15)).all(), t[["k_m2",
                                                                          "k_interior_m2"]]
    assert (t["total_s"] > 0).all() and (t["flow_s"] > 0).all()
    assert t["error_type"].isna().all()
    # different seeds give different packings, the same seed at another sigma too
    assert t["porosity"].nunique() == 4
    # tables on disk: CSV and Parquet agree with the returned table
    for stem in ("results", "aggregate"):
        csv = pd.read_csv(out / f"{stem}.csv")
        pq = pd.read_parquet(out / f"{stem}.parquet")
        assert list(csv.columns) == list(pq.columns)
        assert len(csv) == len(pq)
    pq = pd.read_parquet(out / "results.parquet")
    pd.testing.assert_series_equal(pq["k_m2"], t["k_m2"])
    # aggregate: one row per point, mean/std/count over the two seeds
    a = res.aggregate
    assert len(a) == 2 and (a["n_ok"] == 2).all() and (a["k_m2_count"] == 2).all()
    g = t[t["grading.sigma"] == 0.15]["k_m2"]
    row = a[a["grading.sigma"] == 0.15].iloc[0]
    assert math.isclose(row["k_m2_mean"], g.mean()) and math.isclose(row["k_m2_std"], g.std())
    # plots
    assert (out / "plots" / "k_vs_porosity.png").stat().st_size > 1000
    assert (out / "plots" / "k_vs_grading.sigma.png").stat().st_size > 1000
    # one folder per realisation with its stage products and its recorded row
    for r in study.realisations:
        sub = out / r.subdir
        assert len(list(sub.glob("flow-*.h5"))) == 1
        assert json.loads((sub / "result.json").read_text())["row"]["status"] == "ok"


def test_second_invocation_computes_nothing(tiny, client):
    study, out, first = tiny
    before = _mtimes(out)
    again = run_study(study, client=client, out_dir=out)
    assert again.n_computed == 0 and again.n_resumed == 4
    assert _mtimes(out) == before
    pd.testing.assert_frame_equal(again.table, first.table)


def test_cli_reads_back_finished_study_without_a_cluster(tiny):
    _, out, _ = tiny
    r = subprocess.run([sys.executable, "-m", "sedflow.cli", "sweep", str(STUDIES / "tiny.yaml"),
                        "--out", str(out), "--no-plots"], capture_output=True, text=True,
                       timeout=120)
    assert r.returncode == 0, r.stderr[-2000:]
    assert "0 run now, 4 read back), 0 failed" in r.stdout
    assert "dashboard" not in r.stderr  # nothing to run: no cluster started
    dry = subprocess.run([sys.executable, "-m", "sedflow.cli", "sweep",
                          str(STUDIES / "tiny.yaml"), "--out", str(out), "--dry-run"],
                         capture_output=True, text=True, timeout=120)
    assert dry.returncode == 0 and "4 realisations (4 already finished)" in dry.stdout


def test_bad_point_is_recorded_and_the_others_finish(client, tmp_path):
    # the bad point validates and fails at run time: with fill_height 8 R50 the bed is too
    # thin for the interior region (5 median diameters from floor and top) once deposited
    data = {"name": "badpoint", "base": QUICK, "until": "flow", "seeds": [1],
            "vary": {"points": [{"deposition.fill_height": 34},
                                {"deposition.fill_height": 8}]}}
    study = parse_study(data, "badpoint.yaml")
    res = run_study(study, client=client, out_dir=tmp_path, plots=False)
    t = res.table
    good, thin = (t.iloc[i] for i in range(2))
    assert res.n_failed == 1 and res.n_computed == 2
    assert good["status"] == "ok" and good["k_m2"] > 0
    assert thin["status"] == "error" and thin["error_type"] == "ValueError"
    assert "too thin" in thin["error_message"]
    # the stage the failed realisation finished is kept
    assert len(list((tmp_path / study.realisations[1].subdir).glob("packing-*.h5"))) == 1
    assert math.isnan(thin["k_m2"])
    a = res.aggregate
    assert list(a["n_failed"]) == [0, 1] and list(a["k_m2_count"]) == [1, 0]
    # a failed realisation is retried by default (the finished one is not), or kept as is
    again = run_study(study, client=client, out_dir=tmp_path, plots=False)
    assert again.n_computed == 1 and again.n_resumed == 1 and again.n_failed == 1
    kept = run_study(study, client=client, out_dir=tmp_path, plots=False, retry_failed=False)
    assert kept.n_computed == 0 and kept.n_failed == 1


def test_point_the_solver_would_refuse_is_refused_before_the_study_runs():
    """flow.max_steps below the convergence window used to fail only at stage 3 of the
    point's run (after deposition and voxels); validation now refuses it up front."""
    data = {"name": "short", "base": QUICK, "until": "flow", "seeds": [1],
            "vary": {"points": [{"deposition.fill_height": 34}, {"flow.max_steps": 50}]}}
    with pytest.raises(StudyError, match=r"max_steps: 50 must be >= window \(100\)"):
        parse_study(data, "short.yaml")


def test_changed_flow_settings_rerun_only_the_flow(client, tmp_path):
    base = {"name": "retol", "base": QUICK, "until": "voxels", "seeds": 1}
    first = run_study(parse_study(base, "a.yaml"), client=client, out_dir=tmp_path,
                      plots=False)
    assert first.n_computed == 1 and first.table.loc[0, "computed_stages"] == "packing,voxels"
    longer = parse_study({**base, "until": "flow", "set": ["flow.tol=1e-4"]}, "b.yaml")
    res = run_study(longer, client=client, out_dir=tmp_path, plots=False)
    assert res.n_computed == 1 and res.table.loc[0, "computed_stages"] == "flow"
    assert res.table.loc[0, "k_m2"] > 0


# ---------------------------------------------------------------- validation (no cluster)


def _errors(data, tmp_path=None) -> str:
    with pytest.raises(StudyError) as info:
        parse_study(data, "s.yaml")
    return str(info.value)


BASE = {"base": QUICK, "vary": {"grid": {"grading.sigma": [0.1, 0.2]}}}


@pytest.mark.parametrize("data, expected", [
    ({**BASE, "seed": 3}, "s.yaml: unknown key 'seed' (did you mean 'seeds'?); allowed keys:"),
    ({**BASE, "vary": {"grid": {"grading.sigmaa": [0.1]}}},
     "s.yaml: vary.grid.grading.sigmaa: 'grading.sigmaa' is not a key of the run "
     "configuration: 'sigmaa' is not a key of grading (did you mean 'sigma'?)"),
    ({**BASE, "vary": {"grid": {"flow.tau.x": [1.0]}}},
     "vary.grid.flow.tau.x: 'flow.tau' is a single value; it has no key 'x'"),
    ({**BASE, "vary": {"grid": {"seed": [1, 2]}}},
     "'seed' cannot be varied: give the realisations with the study's 'seeds'"),
    ({**BASE, "vary": {"grid": {"grading.sigma": 0.1}}},
     "vary.grid.grading.sigma: 0.1 must be a non-empty list of values"),
    ({**BASE, "vary": {"gird": {}}}, "vary: unknown key 'gird' (did you mean 'grid'?)"),
    ({**BASE, "vary": {"grid": {"mapping.inflate.factor": [1.0]}}},
     "'mapping' is a list: address an entry by index, e.g. 'mapping.0.inflate'"),
    ({**BASE, "seeds": 0}, "s.yaml: seeds: 0 must be >= 1"),
    ({**BASE, "seeds": [1, 1]}, "seeds: [1, 1] repeats a seed"),
    ({**BASE, "until": "flw"}, "until: 'flw' is not one of packing, voxels, flow "
                               "(did you mean 'flow'?)"),
    ({"vary": BASE["vary"]}, "give exactly one of 'base'"),
    ({**BASE, "base": "nope.yaml"}, "base: 'nope.yaml': no such file"),
    ({**BASE, "vary": {"grid": {"grading.sigma": [0.1, -0.2]}}},
     "s.yaml (point sigma=-0.2-"),
    ({**BASE, "vary": {"grid": {"deposition.boundary": ["periodic", "period"]}}},
     "deposition.boundary: 'period' is not one of 'periodic' or 'walls' "
     "(did you mean 'periodic'?)"),
    ({**BASE, "vary": {"points": [{"grading.sigma": 0.1}, {"grading.sigma": 0.1}]},
      "seeds": 1}, "repeats point 0"),
])
def test_study_validation_messages(data, expected):
    assert expected in _errors(data)


def test_bad_point_value_names_point_key_and_value():
    msg = _errors({**BASE, "vary": {"grid": {"grading.sigma": [0.1, -0.2]}}})
    assert "grading.sigma: -0.2: Input should be greater than 0" in msg


def test_every_problem_reported_at_once(tmp_path):
    msg = _errors({**BASE, "seeds": -1, "until": "x", "colour": 1})
    assert len(msg.splitlines()) == 3


def test_validation_before_any_work(tmp_path):
    bad = tmp_path / "bad.yaml"
    out = tmp_path / "out"
    bad.write_text(f"base: {QUICK}\nvary:\n  grid:\n    grading.sigmaa: [0.1]\n")
    r = subprocess.run([sys.executable, "-m", "sedflow.cli", "sweep", str(bad), "--out", str(out)],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 2 and "did you mean 'sigma'" in r.stderr
    assert not out.exists()


def test_key_paths_grid_points_and_list_entries():
    assert check_key_path("grading.mixture") is None
    assert check_key_path("mapping.0.inflate.factor") is None
    assert check_key_path("deposition.box.lx") is None
    study = parse_study({
        "base": QUICK, "seeds": [3, 5],
        "vary": {"grid": {"mapping.0.inflate.factor": [1.0, 1.1]},
                 "points": [{"grading.sigma": 0.1}, {"grading.sigma": 0.2,
                                                     "deposition.box.lx": 12}]}}, "s.yaml")
    # every explicit point with every grid value; missing keys filled from the base
    assert len(study.points) == 4 and len(study.realisations) == 8
    assert study.keys == ("mapping.0.inflate.factor", "grading.sigma", "deposition.box.lx")
    assert [p["deposition.box.lx"] for p in study.points] == [10, 10, 12, 12]
    r = study.realisations[-1]
    assert r.seed == 5 and r.config["mapping"] == [{"inflate": {"factor": 1.1}, "stretch": None,
                                                   "trigonometric": None}]
    assert r.config["grading"]["sigma"] == 0.2 and r.config["deposition"]["progress"] is False
    assert len({x.subdir for x in study.realisations}) == 8
    assert point_id({"grading.mixture": "A"}).startswith("mixture=A-")


def test_example_studies_validate():
    sizes = {}
    for path in sorted(STUDIES.glob("*.yaml")):
        s = load_study(path)
        sizes[s.name] = (len(s.points), len(s.seeds))
    assert sizes["table1_mixtures"] == (6, 4)
    assert sizes["fractal_n"] == (6, 4)
    assert sizes["inflation"] == (4, 4)
    assert sizes["inflation_matched"] == (3, 4)
    assert sizes["cementation"] == (6, 4)
    assert sizes["tiny"] == (2, 2)


def test_one_realisation_per_gpu(monkeypatch):
    """With GPUs, a worker whose flow may run on CUDA binds GPU (worker index mod count) and
    the local cluster has one worker per GPU; CPU-only flows and machines bind nothing."""
    from types import SimpleNamespace

    import distributed

    from sedflow.lbm import cuda as lc
    from sedflow.pipeline.study import execute as ex

    chosen = []
    monkeypatch.setattr(lc, "gpu_count", lambda: 2)
    monkeypatch.setattr(lc, "select_gpu", lambda i: chosen.append(i) or f"GPU {i}")
    monkeypatch.setattr(distributed, "get_worker", lambda: SimpleNamespace(name=3))
    flow = SimpleNamespace(flow=SimpleNamespace(device="auto"))
    assert ex._bind_gpu(flow) == "GPU 1" and chosen == [1]
    assert ex._bind_gpu(SimpleNamespace(flow=SimpleNamespace(device="cpu"))) is None
    assert ex._bind_gpu(SimpleNamespace(flow=None)) is None
    def study(*reals):
        return SimpleNamespace(realisations=[SimpleNamespace(config=c, until=u) for c, u in reals])

    assert ex._study_uses_gpus(study(({"flow": {"tol": 1e-4}}, "flow"))) == 2
    assert ex._study_uses_gpus(study(({"flow": {"device": "cpu"}}, "flow"))) == 0
    # packing- or voxels-only studies keep one worker per core
    assert ex._study_uses_gpus(study(({"flow": {"tol": 1e-4}}, "voxels"),
                                     ({"voxels": {}}, "flow"))) == 0
    monkeypatch.setattr(lc, "gpu_count", lambda: 0)
    assert ex._bind_gpu(flow) is None


def test_unconverged_point_is_a_failed_realisation(client, tmp_path):
    # an unconverged k used to count in n_ok ("0 failed") and drop silently out of the plots
    data = {"name": "unconverged", "base": QUICK, "until": "flow", "seeds": [1],
            "vary": {"points": [{"flow.max_steps": 100_000},
                                {"flow.max_steps": 200, "flow.tol": 1e-9}]}}
    study = parse_study(data, "unconverged.yaml")
    res = run_study(study, client=client, out_dir=tmp_path, plots=False)
    t = res.table
    good, short = (t.iloc[i] for i in range(2))
    assert res.n_failed == 1
    assert good["status"] == "ok" and good["converged"]
    assert short["status"] == "error" and short["error_type"] == "NotConverged"
    assert "did not converge" in short["error_message"]
    assert list(res.aggregate["n_failed"]) == [0, 1]


def test_plot_title_counts_the_failed_realisations():
    from sedflow.pipeline.study.plots import failed_note

    t = pd.DataFrame({"status": ["ok", "error", "error", "error"],
                      "error_type": [None, "NotConverged", "NotConverged", "ValueError"]})
    assert failed_note(t) == "; 3 failed, not shown (NotConverged 2, ValueError 1)"
    assert failed_note(t.iloc[:1]) == ""
