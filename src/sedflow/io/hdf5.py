"""HDF5 storage of sedflow artifacts, with provenance, written atomically.

Every file carries, as attributes of its artifact group: ``format`` (schema name and
version), ``config`` (resolved configuration, JSON), ``seed``, and the provenance record of
:func:`sedflow._provenance.provenance` (code and package versions, time, host).

Packing schema (``format = "sedflow.packing/1"``), group ``/packing``
----------------------------------------------------------------------
=================  =============  ==========================================================
dataset            dtype, shape   meaning
=================  =============  ==========================================================
``centres``        f8 (N, 3)      grain centres [m], deposition order, x, y in [0, L)
``radii``          f8 (N,)        radii [m]
``supports``       i4 (N, 3)      contacts each grain settled on: earlier grain index, -1
                                  floor, -2/-3 walls x=0/x=lx, -4/-5 walls y=0/y=ly,
                                  -100 none
``drop_index``     i8 (N,)        index of the drop in the seeded sequence
``contacts``       i4 (K, 2)      contact list ``(grain, other)`` with ``other`` as in
                                  ``supports`` (grain-grain pairs have grain > other)
=================  =============  ==========================================================

Group attributes: ``box_lx``, ``box_ly`` [m], ``boundary`` (periodic | walls), ``seed``,
``grading`` (JSON), ``stats`` (JSON), ``config`` (JSON), provenance. Read with plain h5py::

    with h5py.File("packing.h5") as f:
        centres = f["packing/centres"][:]
"""

from __future__ import annotations

import contextlib
import errno
import json
import os
from pathlib import Path

import h5py
import numpy as np

from .._provenance import provenance

PACKING_FORMAT = "sedflow.packing/1"
CHECKPOINT_FORMAT = "sedflow.deposition-checkpoint/1"


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except (PermissionError, OSError):
        return True
    return True


def remove_stale_temporaries(path: Path) -> list[Path]:
    """Delete ``.<name>.tmp-<pid>`` files of ``path`` left by processes that no longer run
    (killed while writing; a live writer's temporary is kept). Returns what was removed."""
    removed = []
    for tmp in path.parent.glob(f".{path.name}.tmp-*"):
        pid = tmp.name.rsplit("-", 1)[-1]
        if pid.isdigit() and int(pid) != os.getpid() and not _pid_alive(int(pid)):
            with contextlib.suppress(OSError):
                tmp.unlink()
                removed.append(tmp)
    return removed


@contextlib.contextmanager
def atomic_h5(path: str | Path):
    """Open ``path`` for writing through a temporary file renamed into place on success.

    A crash or interruption leaves any previous file intact and no partial file behind; the
    temporary is removed on every failure path (a full disk included), and temporaries of
    killed writers are removed before writing.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    remove_stale_temporaries(path)
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    try:
        with h5py.File(tmp, "w") as f:
            yield f
        os.replace(tmp, path)
    except OSError as err:
        if err.errno == errno.ENOSPC:
            raise OSError(errno.ENOSPC, f"no space left on the device while writing {path} "
                          "(nothing was kept; free some space and run again)") from None
        raise
    finally:
        with contextlib.suppress(OSError):
            tmp.unlink()


def store(group: h5py.Group, name: str, data, compress: bool = False, **options):
    """Create dataset ``name`` with a Fletcher-32 checksum (chunked), gzip if ``compress``.

    A flipped bit in a stored array then fails the read (``OSError``) instead of loading
    silently; empty and scalar arrays, which cannot be chunked, are stored plainly.
    """
    data = np.asarray(data)
    if data.size == 0 or data.ndim == 0:
        return group.create_dataset(name, data=data)
    options.setdefault("chunks", True)
    if compress:
        options.setdefault("compression", "gzip")
        options.setdefault("shuffle", True)
    return group.create_dataset(name, data=data, fletcher32=True, **options)


def open_product(path: str | Path) -> h5py.File:
    """Open an HDF5 product for reading; a missing path, a directory or a file that is not
    HDF5 raise an ``OSError`` that names the path and says what was expected."""
    path = Path(path)
    if not path.exists():
        raise FileNotFoundError(errno.ENOENT, "no such file (expected a sedflow HDF5 product)",
                                str(path))
    if not path.is_file():
        raise IsADirectoryError(errno.EISDIR, "not a regular file (expected a sedflow HDF5 "
                                "product)", str(path))
    try:
        return h5py.File(path, "r")
    except OSError as err:
        raise OSError(errno.EIO, f"cannot be read as HDF5 ({err}); if it is a cached product, "
                      "rerun with --force to recompute it", str(path)) from None


def write_provenance(group: h5py.Group, fmt: str, config: dict | None, seed: int | None):
    """Attach format, resolved config (JSON), seed and provenance attributes to ``group``."""
    group.attrs["format"] = fmt
    group.attrs["config"] = json.dumps(config or {}, sort_keys=True, default=str)
    if seed is not None:
        group.attrs["seed"] = int(seed)
    for key, val in provenance().items():
        group.attrs[key] = val


def artifact_group(f: h5py.File, path, name: str, fmt: str, what: str) -> h5py.Group:
    """The group ``name`` of an open file, after checking its ``format`` attribute."""
    if name not in f or f[name].attrs.get("format") != fmt:
        raise ValueError(f"{path}: not a sedflow {what} (format {fmt})")
    return f[name]


def contact_list(supports: np.ndarray) -> np.ndarray:
    """``(grain, other)`` rows from the per-grain supports (see module docstring)."""
    i = np.repeat(np.arange(supports.shape[0], dtype=np.int32), supports.shape[1])
    j = supports.ravel().astype(np.int32)
    keep = j > -100
    return np.stack([i[keep], j[keep]], axis=1)


def save_packing(packing, path: str | Path) -> Path:
    """Write a :class:`~sedflow.deposition.Packing` to ``path`` (atomic)."""
    path = Path(path)
    with atomic_h5(path) as f:
        g = f.create_group("packing")
        write_provenance(g, PACKING_FORMAT, packing.config, packing.seed)
        g.attrs["box_lx"] = packing.box.lx
        g.attrs["box_ly"] = packing.box.ly
        g.attrs["boundary"] = packing.box.boundary
        g.attrs["grading"] = json.dumps(packing.grading, default=float)
        g.attrs["stats"] = json.dumps(packing.stats, default=float)
        big = packing.n_grains > 1000
        store(g, "centres", packing.centres, big)
        store(g, "radii", packing.radii, big)
        store(g, "supports", packing.supports.astype(np.int32), big)
        store(g, "drop_index", packing.drop_index, big)
        store(g, "contacts", contact_list(packing.supports), big)
    return path


def load_packing(path: str | Path):
    """Read a packing written by :func:`save_packing`."""
    from ..deposition.packing import Box, Packing

    path = Path(path)
    with open_product(path) as f:
        g = artifact_group(f, path, "packing", PACKING_FORMAT, "packing file")
        a = g.attrs
        return Packing(
            centres=g["centres"][:], radii=g["radii"][:], supports=g["supports"][:],
            drop_index=g["drop_index"][:],
            box=Box(float(a["box_lx"]), float(a["box_ly"]), str(a["boundary"])),
            grading=json.loads(a["grading"]), seed=int(a["seed"]),
            stats=json.loads(a["stats"]), config=json.loads(a["config"]))


def write_checkpoint(path, centres, radii, contacts, drop_index, counters, n_dropped, seconds):
    """Deposition checkpoint (grains settled so far and the position in the drop sequence)."""
    with atomic_h5(path) as f:
        f.attrs["format"] = CHECKPOINT_FORMAT
        f.attrs["n_settled"] = len(radii)
        f.attrs["n_dropped"] = int(n_dropped)
        f.attrs["seconds"] = float(seconds)
        for name, arr in (("centres", centres), ("radii", radii), ("contacts", contacts),
                          ("drop_index", drop_index), ("counters", counters)):
            store(f, name, arr)


def read_checkpoint(path) -> dict:
    """Read a deposition checkpoint written by :func:`write_checkpoint`."""
    with open_product(path) as f:
        if f.attrs.get("format") != CHECKPOINT_FORMAT:
            raise ValueError(f"{path}: not a sedflow deposition checkpoint")
        out = {k: f[k][:] for k in ("centres", "radii", "contacts", "drop_index", "counters")}
        out["n_settled"] = int(f.attrs["n_settled"])
        out["n_dropped"] = int(f.attrs["n_dropped"])
        out["seconds"] = float(f.attrs["seconds"])
    return out
