"""Damaged cached products are recomputed with a warning naming the file; a flipped bit is
caught by the Fletcher-32 checksums; temporaries never outlive a failed or killed write."""

import errno
import json
import os
import subprocess
import sys

import h5py
import numpy as np
import pytest

from sedflow.io import hdf5
from sedflow.pipeline.config import load_config
from sedflow.pipeline.products import CorruptProductWarning
from sedflow.pipeline.run import run

QUICK = "configs/quick.yaml"


def _cfg():
    return load_config(QUICK, ["output.report=false"])


@pytest.fixture(scope="module")
def done(tmp_path_factory):
    out = tmp_path_factory.mktemp("run")
    res = run(_cfg(), out_dir=out)
    return out, json.loads((out / "summary.json").read_text()), res


def _copy(src, dst):
    dst.mkdir(exist_ok=True)
    for p in src.glob("*.h5"):
        (dst / p.name).write_bytes(p.read_bytes())


@pytest.mark.parametrize("stage", ["packing", "voxels", "flow"])
def test_truncated_product_is_recomputed_with_a_warning(tmp_path, done, stage):
    out, summary, _ = done
    _copy(out, tmp_path)
    victim = next(tmp_path.glob(f"{stage}-*.h5"))
    data = victim.read_bytes()
    victim.write_bytes(data[: len(data) // 2])
    with pytest.warns(CorruptProductWarning, match=f"{victim.name}: the cached product cannot "
                                                   "be read"):
        res = run(_cfg(), out_dir=tmp_path)
    assert res.reused[stage] is False
    again = json.loads((tmp_path / "summary.json").read_text())
    assert again["flow"]["k_m2"] == summary["flow"]["k_m2"]


def test_a_flipped_bit_fails_the_checksum(tmp_path, done):
    """One bit of the stored grain centres flipped: the read fails instead of loading a
    silently different packing (it is then recomputed)."""
    out, summary, res = done
    _copy(out, tmp_path)
    path = next(tmp_path.glob("packing-*.h5"))
    with h5py.File(path) as f:
        ds = f["packing/centres"]
        assert ds.fletcher32
        offset = ds.id.get_offset((0, 0)) if ds.chunks is None else \
            ds.id.get_chunk_info(0).byte_offset
    raw = bytearray(path.read_bytes())
    raw[offset + 3] ^= 0x10
    path.write_bytes(bytes(raw))
    with pytest.raises(OSError):
        hdf5.load_packing(path)
    with pytest.warns(CorruptProductWarning):
        again = run(_cfg(), out_dir=tmp_path, until="packing")
    assert np.array_equal(again.packing.centres, res.packing.centres)


def test_disk_full_while_writing_leaves_no_temporary(tmp_path, monkeypatch, done):
    _, _, res = done
    real = hdf5.store

    def full(group, name, data, *a, **kw):
        if name == "radii":
            raise OSError(errno.ENOSPC, "No space left on device")
        return real(group, name, data, *a, **kw)

    monkeypatch.setattr(hdf5, "store", full)
    with pytest.raises(OSError, match="no space left on the device while writing .*p.h5") as e:
        hdf5.save_packing(res.packing, tmp_path / "p.h5")
    assert e.value.errno == errno.ENOSPC
    assert not list(tmp_path.glob(".*tmp*")) and not (tmp_path / "p.h5").exists()


def test_temporaries_of_killed_writers_are_removed(tmp_path, done):
    _, _, res = done
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"],
                          capture_output=True, text=True, check=True).stdout.strip()
    from sedflow._h5 import _host

    stale = tmp_path / f".p.h5.tmp-{_host()}-{dead}"
    live = tmp_path / f".p.h5.tmp-{_host()}-{os.getppid()}"  # a running process: kept
    other_host = tmp_path / f".p.h5.tmp-othernode-{dead}"  # its PID means nothing here: kept
    for p in (stale, live, other_host):
        p.write_bytes(b"x" * 1000)
    hdf5.save_packing(res.packing, tmp_path / "p.h5")
    assert not stale.exists() and live.exists() and other_host.exists()


def test_a_dataset_larger_than_the_free_space_is_refused_before_hdf5_writes(tmp_path, done,
                                                                           monkeypatch):
    """HDF5 2.0 / h5py 3.16 segfault when a chunked write meets a full disk (found on a
    512 KiB tmpfs): store() checks the free space first and raises ENOSPC, one clear line."""
    import shutil

    _, _, res = done
    real = shutil.disk_usage
    monkeypatch.setattr(shutil, "disk_usage",
                        lambda p: real(p)._replace(free=100_000))  # 100 kB left
    with pytest.raises(OSError, match="no space left on the device while writing") as e:
        hdf5.save_packing(res.packing, tmp_path / "p.h5")
    assert e.value.errno == errno.ENOSPC
    assert not list(tmp_path.glob(".*tmp*")) and not (tmp_path / "p.h5").exists()
