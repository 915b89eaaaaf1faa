"""The cementation stage of a run (``cement:`` section): cached, in the voxels and the flow, in
the summary; and the configuration checks."""

import json
from pathlib import Path

import numpy as np
import pytest

from sedflow.pipeline.config import ConfigError, load_config
from sedflow.pipeline.run import run, stage_hashes

QUICK = Path(__file__).resolve().parents[2] / "configs" / "quick.yaml"
FAST = ["voxels.max_height=18", "flow.tol=1e-4", "output.report=false"]
CEM = FAST + ["cement.radius=0.34"]  # 1.02 voxels at quick.yaml's 3 voxels per R50


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    out = tmp_path_factory.mktemp("cement_run")
    plain = run(load_config(QUICK, FAST), out_dir=out)
    cemented = run(load_config(QUICK, CEM + ["cement.fraction=0.15"]), out_dir=out)
    return out, plain, cemented


def test_cement_fills_the_pores_and_lowers_k(runs):
    out, plain, cem = runs
    c = cem.summary["cement"]
    assert cem.reused["packing"] and not cem.reused["cement"]
    assert c["fraction_of_pore_volume"] == pytest.approx(0.15, abs=2 / c["n_crystals"])
    # exact porosity of the slab: the crystals' volume, less the caps beyond the slab planes
    lost = c["porosity_slab_before"] - c["porosity_slab_after"]
    assert 0.97 * 0.15 * c["porosity_slab_before"] < lost <= 0.15 * c["porosity_slab_before"]
    # the voxel image and the flow see the crystals (3 voxels per R50, crystals of R50 / 4:
    # the image loses part of the cement, the solver's exact surfaces all of it)
    pv, cv = plain.summary["voxels"], cem.summary["voxels"]
    assert cv["porosity_voxels"] < pv["porosity_voxels"] - 0.02
    assert cem.summary["flow"]["k_m2"] < 0.85 * plain.summary["flow"]["k_m2"]
    assert cem.grains.n_crystals == c["n_crystals"]
    from sedflow.cement import cement_mask

    mask = cement_mask(cem.grains, cem.image)  # the report's orange voxels
    assert mask is not None and mask.any() and not np.any(mask & (cem.image.alpha == 1))
    # solid voxels that the plain image has as pore: the cement's, and no others
    new_solid = (plain.image.alpha == 1) & (cem.image.alpha == 0)
    assert np.array_equal(new_solid, mask & (plain.image.alpha == 1))
    assert cem.grains.median_radius() == pytest.approx(plain.grains.median_radius(), rel=1e-12)
    s = json.loads((out / "summary.json").read_text())
    assert s["cement"]["n_crystals"] == c["n_crystals"]


def test_cement_is_cached_and_hashed_with_its_inputs(runs):
    out, _, cem = runs
    again = run(load_config(QUICK, CEM + ["cement.fraction=0.15"]), out_dir=out)
    assert again.reused["cement"] and again.reused["voxels"]
    assert np.array_equal(again.cement.centres, cem.cement.centres)
    h = stage_hashes(load_config(QUICK, CEM + ["cement.fraction=0.15"]))
    h2 = stage_hashes(load_config(QUICK, CEM + ["cement.fraction=0.10"]))
    h3 = stage_hashes(load_config(QUICK, CEM + ["cement.fraction=0.15",
                                                 "cement.progress=true"]))
    assert h["packing"] == h2["packing"] and h["cement"] != h2["cement"]
    assert h["voxels"] != h2["voxels"] and h == h3
    plain = stage_hashes(load_config(QUICK, FAST))
    assert "cement" not in plain and plain["voxels"] != h["voxels"]


@pytest.mark.parametrize("extra, match", [
    (["cement.fraction=0.7"], r"cement.fraction"),
    (["cement.radius=0"], r"cement.radius"),
    (["cement.fraction=0.1", "cement.radius=0.3"],
     r"cement.radius: 0.3 R50 is 0.9 voxels at 3 voxels per R50; crystals need a radius of at "
     r"least one voxel"),
    (["cement.fraction=0.1", "cement.sticking_probabilty=0.5"], r"sticking_probability"),
    (["cement.fraction=0.1", "mapping=[{inflate: {factor: 1.05}}]"], r"'inflate' would make"),
])
def test_cement_config_errors_name_the_key(extra, match):
    with pytest.raises(ConfigError, match=match):
        load_config(QUICK, extra)
