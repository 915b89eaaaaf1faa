"""Sphere list (x, y, z, r) [m] for DEM codes."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from ._common import _paths, _write_text


def export_csv(centres, radii, path, box=None, note: str = "") -> list[Path]:
    """Write the sphere list as CSV ``x,y,z,r`` [m], one grain per line, for DEM codes.

    Parameters
    ----------
    centres : (N, 3) float
        Sphere centres [m] (not modified).
    radii : (N,) float
        Radii [m].
    path : path
        ``X.csv`` or ``X``.
    box : dict, optional
        Box description (lx, ly [m], boundary), the second ``#`` line ("not given" if absent).
    note : str
        Source description, the third ``#`` line (one line; "not given" if empty). The header
        always has these three comment lines and then ``x,y,z,r``.

    Returns
    -------
    list of Path
        ``[X.csv]``.
    """
    c = np.asarray(centres, float)
    r = np.asarray(radii, float)
    if c.ndim != 2 or c.shape[1] != 3 or r.shape != (c.shape[0],):
        raise ValueError(f"centres, radii: shapes {c.shape}, {r.shape} must be (N, 3) and (N,)")
    if not (np.all(np.isfinite(c)) and np.all(np.isfinite(r)) and np.all(r > 0)):
        raise ValueError("centres, radii: must be finite, radii > 0 [m]")
    (out,) = _paths(path, "csv")
    # a fixed shape, whatever is given: 3 comment lines, then the column names
    # (np.loadtxt(..., skiprows=4), np.genfromtxt(..., skip_header=3, names=True),
    # pd.read_csv(comment="#"))
    note = " ".join(str(note).split()) or "not given"
    head = ["# sedflow sphere list: one grain per row, x y z = centre, r = radius, metres",
            "# box: " + (json.dumps(box, default=float) if box else "not given"),
            "# source: " + note.removeprefix("source: ")]
    lines = head + ["x,y,z,r"]
    rows = np.column_stack([c, r])
    body = "\n".join(",".join(f"{v:.17g}" for v in row) for row in rows)
    _write_text(out, "\n".join(lines) + "\n" + body + ("\n" if len(rows) else ""))
    return [out]


def spheres_of(grains) -> tuple[np.ndarray, np.ndarray]:
    """Centres and radii [m] of mapped grains that are still spheres (inflation only).

    Raises ValueError for stretched or trigonometric grains, which are not spheres.
    """
    if not grains.is_spheres:
        raise ValueError(f"grains: the mapping chain {[m.get('kind') for m in grains.chain]} "
                         f"(scale {np.asarray(grains.scale).tolist()}, trigonometric terms "
                         f"{grains.trig_c.shape[1]}) makes the grains non-spherical; --format "
                         "csv needs spheres: export the packing (run folder or packing-*.h5), "
                         "or the grain surface with --format stl")
    return np.asarray(grains.centres, float), np.asarray(grains.radii, float) * grains.inflation
