"""Multi-page TIFF stack (one z-slice a page) with its voxel size in the metadata."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from ._common import _atomic, _check_image, _meta, _paths, _require, labelled


def export_tiff(image, path, pore_value: int = 1, solid_value: int = 0) -> list[Path]:
    """Write a multi-page TIFF stack: page ``k`` is the z-slice ``iz = k`` as (rows y, cols x).

    Parameters
    ----------
    image : VoxelImage
    path : path
        ``X.tif`` / ``X.tiff`` or ``X``.
    pore_value, solid_value : int
        Labels written for pore and grain voxels.

    Returns
    -------
    list of Path
        ``[X.tif]``.

    Notes
    -----
    The stack is the array ``stack[iz, iy, ix]`` (tifffile axes ``ZYX``), uint8, written in
    the machine's byte order (a TIFF reader honours the ``II``/``MM`` marker), as an ImageJ
    hyperstack so that Fiji opens it calibrated: the resolution tags hold pixels per
    micrometre, the ImageJ description ``spacing`` (z step) and ``unit=um``. Its ``Info``
    entry holds sedflow's JSON (voxel size [m], origin, axis order, labels).
    """
    tifffile = _require("tifffile", "tiff")
    alpha = _check_image(image)
    (out,) = _paths(path, "tiff")
    stack = np.ascontiguousarray(labelled(alpha, pore_value, solid_value).transpose(2, 1, 0))
    meta = dict(_meta(image), axes="ZYX", axis_order="page = z, row = y, column = x",
                pore_value=int(pore_value), solid_value=int(solid_value),
                byte_order="uint8 (byte order irrelevant)", source="sedflow alpha")
    h_um = image.voxel_size * 1e6
    with _atomic(out) as tmp:
        tifffile.imwrite(tmp, stack, imagej=True, resolution=(1.0 / h_um, 1.0 / h_um),
                         metadata={"spacing": h_um, "unit": "um", "axes": "ZYX",
                                   "Info": json.dumps(meta)})
    return [out]
