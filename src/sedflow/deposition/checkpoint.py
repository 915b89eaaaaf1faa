"""The deposition checkpoint: the grains settled so far and the position in the drop
sequence, written atomically (stage 1 owns its format; ``sedflow.io.hdf5`` re-exports it)."""

from __future__ import annotations

from .._h5 import atomic_h5, open_product, store

__all__ = ["CHECKPOINT_FORMAT", "read_checkpoint", "write_checkpoint"]

CHECKPOINT_FORMAT = "sedflow.deposition-checkpoint/1"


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
