"""VTK ImageData (``.vti``): the pore indicator and an optional velocity field."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from ._common import _atomic, _check_image, _meta, _paths, _require, _velocity_fields


def export_vti(image, path, velocity: np.ndarray | None = None) -> list[Path]:
    """Write a VTK ImageData ``.vti`` file (cell data) for ParaView.

    Parameters
    ----------
    image : VoxelImage
    path : path
        ``X.vti`` or ``X``.
    velocity : ndarray, optional
        Velocity in lattice units, ``(3, nx, ny, nz)`` or ``(3, 3, nx, ny, nz)`` (first index
        the force direction), as stored in a flow file; exported as vector cell arrays
        ``velocity`` or ``velocity_force_x/y/z``.

    Returns
    -------
    list of Path
        ``[X.vti]``.

    Notes
    -----
    One VTK cell per voxel: ``dimensions = (nx + 1, ny + 1, nz + 1)`` points, ``origin`` the
    corner of voxel 0 and ``spacing`` the voxel size, in metres. Cell array ``alpha`` (uint8,
    1 pore, 0 grain). Field data ``sedflow_meta`` (JSON) states shape, axes, units and labels.
    The XML file is written by VTK (binary appended data, byte order recorded in the file).
    """
    pv = _require("pyvista", "vti")
    alpha = _check_image(image)
    (out,) = _paths(path, "vti")
    fields = _velocity_fields(velocity, alpha.shape)
    grid = pv.ImageData(dimensions=tuple(n + 1 for n in alpha.shape),
                        spacing=(image.voxel_size,) * 3, origin=tuple(image.origin))
    grid.cell_data["alpha"] = alpha.ravel(order="F")
    for name, v in fields.items():
        grid.cell_data[name] = np.stack([v[c].ravel(order="F") for c in range(3)], axis=1)
    meta = dict(_meta(image), alpha="1 pore, 0 grain", cells="one VTK cell per voxel",
                velocity_units="lattice units (voxel / time step)" if fields else "none")
    grid.field_data["sedflow_meta"] = [json.dumps(meta)]
    with _atomic(out) as tmp:
        grid.save(str(tmp), binary=True)
    return [out]
