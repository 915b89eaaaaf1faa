"""HDF5 writing primitives shared by the products (io) and the stages' checkpoints:
atomic files, checksummed datasets, readable errors (no sedflow schema here)."""

from __future__ import annotations

import contextlib
import errno
import os
from pathlib import Path

import h5py
import numpy as np

__all__ = ["atomic_h5", "open_product", "remove_stale_temporaries", "store"]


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
