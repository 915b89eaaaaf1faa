"""Checkpoints of the flow solver: the populations and bookkeeping of an interrupted run.

One HDF5 file holds a fingerprint of the image and parameters and one group per force direction
(populations ``f`` and the scalars/arrays of the convergence state as attributes/datasets).
Written to a temporary file and renamed into place (atomic).
"""

from __future__ import annotations

import hashlib
import os

import numpy as np

__all__ = ["fingerprint", "load_checkpoint", "save_checkpoint", "remove_checkpoint"]

_ARRAYS = ("f", "deltas", "peaks", "hist", "profile")


def fingerprint(nodes, shape, params) -> str:
    """SHA-1 of the pore nodes, the domain shape and the run parameters."""
    h = hashlib.sha1(np.ascontiguousarray(nodes).tobytes())
    h.update(repr((tuple(shape), params)).encode())
    return h.hexdigest()


def load_checkpoint(path, fp) -> dict:
    """The per-direction states of ``path`` ({} when there is none); refuses another run's."""
    import h5py

    if path is None or not os.path.exists(path):
        return {}
    with h5py.File(path, "r") as fh:
        if fh.attrs.get("fingerprint") != fp:
            raise ValueError(
                f"checkpoint={os.fspath(path)!r} was written for a different image or parameters; "
                "delete it or pass another checkpoint path"
            )
        out = {}
        for d in fh:
            g = fh[d]
            out[d] = {k: g.attrs[k] for k in g.attrs}
            for name in _ARRAYS:
                if name in g:
                    out[d][name] = g[name][...]
        return out


def save_checkpoint(path, fp, state) -> None:
    """Write ``state`` (direction -> dict) to ``path`` atomically, arrays checksummed."""
    from .._h5 import atomic_h5, store

    with atomic_h5(path) as fh:
        fh.attrs["fingerprint"] = fp
        for d, st in state.items():
            g = fh.create_group(d)
            for k, v in st.items():
                if k in _ARRAYS:
                    store(g, k, np.asarray(v))  # Fletcher-32: a bad bit fails the read
                else:
                    g.attrs[k] = v


def remove_checkpoint(path) -> None:
    """Delete the checkpoint of a completed run (a later run must not resume from it)."""
    if path is not None and os.path.exists(path):
        os.remove(path)
