"""Cached stage products in a run folder: reuse what can be read, recompute what cannot."""

from __future__ import annotations

import contextlib
import os
import socket
import sys
import warnings
from pathlib import Path

from filelock import FileLock, Timeout

__all__ = ["CorruptProductWarning", "cached_product", "run_folder_lock"]

LOCK_NAME = ".sedflow.lock"


class CorruptProductWarning(UserWarning):
    """A cached product could not be read (truncated, a failed checksum): it is recomputed."""


def cached_product(path: Path, load, force: bool):
    """The product cached at ``path``, or None: absent, ``force``, or unreadable (then a
    warning names the file and the caller recomputes the product, which replaces it)."""
    if force or not path.exists():
        return None
    try:
        return load(path)
    except (OSError, KeyError, ValueError) as err:
        # not deleted here: the recomputed product replaces it atomically, and a transient
        # error (a lock held by another reader, EMFILE) must not cost a good file
        warnings.warn(f"{path}: the cached product cannot be read ({err}); recomputing it",
                      CorruptProductWarning, stacklevel=3)
        return None


@contextlib.contextmanager
def run_folder_lock(folder: Path, wait: bool = True):
    """Hold the run folder's lock (``filelock``) for the duration of a run.

    A second run into the same folder waits (saying which process holds it) and then reuses
    what the first computed, instead of computing everything twice; ``wait=False`` raises
    ``filelock.Timeout`` instead.
    """
    lock = FileLock(folder / LOCK_NAME)
    owner = folder / f"{LOCK_NAME}.owner"
    try:
        lock.acquire(timeout=0)
    except Timeout:
        if not wait:
            raise
        try:
            holder = owner.read_text().strip()
        except OSError:  # released meanwhile (or not yet written)
            holder = "another process"
        print(f"{folder}: in use by {holder}; waiting for it to finish", file=sys.stderr)
        lock.acquire()
    try:
        owner.write_text(f"process {os.getpid()} on {socket.gethostname()}\n")
        yield
    finally:
        with contextlib.suppress(OSError):
            owner.unlink()
        lock.release()
