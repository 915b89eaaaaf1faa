"""HDF5 storage of a flow result (``format = "sedflow.flow/1"``), group ``/flow``.

Attributes: every scalar, string and small array of :meth:`FlowResult.to_attrs` (k in lattice
units, m^2 and darcy, the tensor, convergence, Re, Ma, tau, boundary treatment, definitions),
plus ``config``, ``seed`` and provenance. Dataset ``history`` (rows ``axis, steps,
residual, mean velocity``: the convergence history); dataset ``velocity`` (float32,
(3, nx, ny, nz) per force direction) when the result holds the velocity field.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from .hdf5 import artifact_group, atomic_h5, open_product, store, write_provenance

FLOW_FORMAT = "sedflow.flow/1"


def save_flow(result, path: str | Path, config: dict | None = None,
              seed: int | None = None, extra: dict | None = None) -> Path:
    """Write a :class:`~sedflow.lbm.FlowResult` to ``path`` (atomic).

    ``extra``: more attributes (numbers, strings, arrays; dicts are stored as JSON strings),
    e.g. the resolution ladder and its extrapolation."""
    path = Path(path)
    attrs = dict(result.to_attrs())
    for key, val in (extra or {}).items():
        attrs[key] = json.dumps(val, default=float) if isinstance(val, (dict, list)) else val
    with atomic_h5(path) as f:
        g = f.create_group("flow")
        write_provenance(g, FLOW_FORMAT, config, seed)
        for key, val in attrs.items():
            g.attrs[key] = val if not isinstance(val, (list, tuple)) else np.asarray(val)
        if getattr(result, "history", None) is not None:
            store(g, "history", np.asarray(result.history))
        if getattr(result, "velocity", None) is not None:
            store(g, "velocity", np.asarray(result.velocity, np.float32), compress=True)
    return path


def load_flow(path: str | Path) -> dict:
    """Read the attributes of a flow file as a dict (numbers, strings, arrays)."""
    path = Path(path)
    with open_product(path) as f:
        g = artifact_group(f, path, "flow", FLOW_FORMAT, "flow file")
        out = {}
        for k, v in g.attrs.items():
            out[k] = v.item() if isinstance(v, np.generic) else v
        out["config"] = json.loads(out.get("config", "{}"))
        if "history" in g:
            out["history"] = g["history"][:]
        if "velocity" in g:
            out["velocity"] = g["velocity"][:]
    return out
