"""Interrupt a pipeline run at several points of each stage, rerun it: every stored dataset is
the uninterrupted run's, bit for bit (issue 12); ``--force`` after a resumed run recomputes.

Interrupts are real signals sent from test hooks at fixed points (after the k-th deposition
kernel call, the k-th LBM step pair), not timers, so the tests are deterministic.
"""

import os
import signal

import h5py
import numpy as np
import pytest

import sedflow.io.voxels_h5 as voxels_h5
from sedflow.deposition import _settle
from sedflow.lbm import stepping
from sedflow.pipeline.config import load_config
from sedflow.pipeline.run import run

CONFIG = "configs/quick.yaml"
ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def _cfg():
    return load_config(os.path.join(ROOT, CONFIG), ["output.report=false"])


def _datasets(out):
    """{file prefix/dataset path: array} of every HDF5 product in a run folder."""
    data = {}
    for path in sorted(out.glob("*.h5")):
        prefix = path.name.split("-")[0]
        with h5py.File(path) as f:
            def visit(name, obj, prefix=prefix):
                if isinstance(obj, h5py.Dataset) and "time" not in name:
                    data[f"{prefix}/{name}"] = obj[()]
            f.visititems(visit)
    return data


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    out = tmp_path_factory.mktemp("ref")
    run(_cfg(), out_dir=out)
    return _datasets(out)


def _assert_same(out, reference):
    got = _datasets(out)
    assert sorted(got) == sorted(reference)
    for key, ref in reference.items():
        assert np.array_equal(got[key], ref), key
    assert not list(out.glob("*checkpoint*")) and not list(out.glob(".*tmp*"))


def _signal_once():
    os.kill(os.getpid(), signal.SIGINT)


@pytest.mark.parametrize("after_call", [1, 2])
def test_deposition_interrupt(tmp_path, monkeypatch, reference, after_call):
    """Call 1 is the compile warm-up (nothing settled: the interrupt is immediate, nothing to
    save); call 2 settles quick.yaml's grains (checkpointed). Multi-batch resumes:
    tests/deposition/test_engine_resume.py."""
    real, calls = _settle.deposit_batch, {"n": 0}

    def hooked(*args):
        out = real(*args)
        calls["n"] += 1
        if calls["n"] == after_call:
            _signal_once()
        return out

    monkeypatch.setattr(_settle, "deposit_batch", hooked)
    with pytest.raises(KeyboardInterrupt):
        run(_cfg(), out_dir=tmp_path)
    monkeypatch.setattr(_settle, "deposit_batch", real)
    assert bool(list(tmp_path.glob("packing-*.checkpoint.h5"))) == (after_call == 2)
    run(_cfg(), out_dir=tmp_path)
    _assert_same(tmp_path, reference)


def test_voxels_interrupt_while_saving(tmp_path, monkeypatch, reference):
    real = voxels_h5.save_voxels

    def hooked(*args, **kw):
        raise KeyboardInterrupt

    monkeypatch.setattr(voxels_h5, "save_voxels", hooked)
    with pytest.raises(KeyboardInterrupt):
        run(_cfg(), out_dir=tmp_path)
    monkeypatch.setattr(voxels_h5, "save_voxels", real)
    assert not list(tmp_path.glob("voxels-*"))
    run(_cfg(), out_dir=tmp_path)
    _assert_same(tmp_path, reference)


def _interrupt_flow_at(at, monkeypatch, out):
    """Run until a real SIGINT after flow step pair ``at``; the flow checkpoint is left."""
    def hook(steps):
        if steps == at:
            _signal_once()

    monkeypatch.setattr(stepping, "_after_pair_hook", hook)
    with pytest.raises(KeyboardInterrupt):
        run(_cfg(), out_dir=out)
    monkeypatch.setattr(stepping, "_after_pair_hook", None)
    assert list(out.glob("flow-*.checkpoint.h5"))


@pytest.mark.parametrize("at_steps", [(40,), (200, 600)])
def test_flow_interrupts(tmp_path, monkeypatch, reference, at_steps):
    """One or two interrupts of the flow stage, each resumed from its checkpoint."""
    for at in at_steps:
        _interrupt_flow_at(at, monkeypatch, tmp_path)
    run(_cfg(), out_dir=tmp_path)
    _assert_same(tmp_path, reference)


def test_force_after_a_resumed_run_recomputes(tmp_path, monkeypatch, reference):
    _interrupt_flow_at(100, monkeypatch, tmp_path)
    first = run(_cfg(), out_dir=tmp_path)
    assert first.reused == {"packing": True, "voxels": True, "flow": False}
    steps = []
    monkeypatch.setattr(stepping, "_after_pair_hook", steps.append)
    forced = run(_cfg(), out_dir=tmp_path, force=True)
    assert not any(forced.reused.values())
    assert steps[0] == 2  # the flow started from step 0, not from a checkpoint
    _assert_same(tmp_path, reference)


def test_a_failed_save_keeps_the_resumed_checkpoints(tmp_path, monkeypatch, reference):
    """An interrupted flow, then a resumed run whose save fails (a full disk):
    the checkpoints survive until the products are on disk, and the next run still gives the
    uninterrupted result (the checkpoints used to go before the product was saved)."""
    import errno

    import sedflow.io.flow_h5 as flow_h5

    _interrupt_flow_at(40, monkeypatch, tmp_path)

    def full(*args, **kw):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(flow_h5, "save_flow", full)  # the stage imports it at call time
    with pytest.raises(OSError):
        run(_cfg(), out_dir=tmp_path)
    assert list(tmp_path.glob("flow-*.checkpoint.h5"))  # kept: the product was not saved
    monkeypatch.undo()
    run(_cfg(), out_dir=tmp_path)
    _assert_same(tmp_path, reference)
