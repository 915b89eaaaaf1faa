"""HDF5 packing files: round trip, plain-h5py readability, provenance; checkpoint resume."""

import h5py
import numpy as np
import pytest

from sedflow import Box, Grading, deposit
from sedflow.deposition import _settle
from sedflow.io.hdf5 import load_packing, save_packing


def test_round_trip_and_plain_h5py(tmp_path):
    p = deposit(Grading.monodisperse(1.0), Box(8.0, 8.0), n_grains=400, seed=4,
                config={"deposition": {"n_grains": 400}})
    path = save_packing(p, tmp_path / "p.h5")
    q = load_packing(path)
    assert np.array_equal(p.centres, q.centres) and np.array_equal(p.supports, q.supports)
    assert q.box == p.box and q.seed == 4 and q.config == p.config
    with h5py.File(path) as f:
        g = f["packing"]
        assert g.attrs["format"] == "sedflow.packing/1"
        assert "sedflow_version" in g.attrs and g.attrs["seed"] == 4
        con = g["contacts"][:]
        assert con.shape[1] == 2 and np.all(con[:, 1] < con[:, 0])
    assert not list(tmp_path.glob(".*tmp*"))  # atomic write leaves no temporary


def test_interrupted_run_resumes_identically(tmp_path, monkeypatch):
    g = Grading.lognormal(1.0, 0.2)
    box = Box(12.0, 12.0)
    ref = deposit(g, box, n_grains=20000, seed=8)
    calls = {"n": 0}
    real = _settle.deposit_batch

    def interrupted(*args):
        calls["n"] += 1
        if calls["n"] == 2:
            raise KeyboardInterrupt
        return real(*args)

    ck = tmp_path / "ck.h5"
    monkeypatch.setattr(_settle, "deposit_batch", interrupted)
    with pytest.raises(KeyboardInterrupt):
        deposit(g, box, n_grains=20000, seed=8, checkpoint=ck)
    monkeypatch.setattr(_settle, "deposit_batch", real)
    assert ck.exists()
    resumed = deposit(g, box, n_grains=20000, seed=8, checkpoint=ck)
    assert not ck.exists()
    assert resumed.centres.tobytes() == ref.centres.tobytes()
    assert np.array_equal(resumed.drop_index, ref.drop_index)
