"""Raw uint8 voxels (x fastest) with a MetaImage ``.mhd`` header; the header reader."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ._common import _check_image, _fmt, _paths, _raw_bytes, _write_bytes, _write_text, labelled


def export_raw(image, path, pore_value: int = 1, solid_value: int = 0) -> list[Path]:
    """Write the image as raw uint8 (x fastest) plus a MetaImage ``.mhd`` header.

    Parameters
    ----------
    image : VoxelImage
        Source image (not modified).
    path : path
        ``X.raw``, ``X.mhd`` or ``X``; both ``X.raw`` and ``X.mhd`` are written.
    pore_value, solid_value : int
        Labels written for pore and grain voxels (0..255; digital-rock data sets use both
        ``1/0`` and ``0/1``).

    Returns
    -------
    list of Path
        ``[X.raw, X.mhd]``.

    Notes
    -----
    The header has the standard MetaImage keys (``DimSize = nx ny nz``, x fastest,
    ``ElementSpacing`` and ``Offset`` in metres, ``ElementType = MET_UCHAR``,
    ``BinaryDataByteOrderMSB = False``) and extra keys ``SedflowPoreValue``,
    ``SedflowSolidValue``, ``SedflowAxisOrder``, ``SedflowUnits``, which MetaIO readers keep
    as metadata.
    """
    alpha = _check_image(image)
    raw, mhd = _paths(path, "raw")
    data = labelled(alpha, pore_value, solid_value)
    _write_bytes(raw, _raw_bytes(data))
    _write_text(mhd, _mhd_header(image, raw.name, pore_value, solid_value))
    return [raw, mhd]


def _mhd_header(image, data_file: str, pore_value: int, solid_value: int) -> str:
    nx, ny, nz = image.alpha.shape
    h = _fmt(image.voxel_size)
    lines = [
        "ObjectType = Image",
        "NDims = 3",
        "BinaryData = True",
        "BinaryDataByteOrderMSB = False",
        "CompressedData = False",
        "TransformMatrix = 1 0 0 0 1 0 0 0 1",
        "Offset = " + " ".join(_fmt(o + 0.5 * image.voxel_size) for o in image.origin),
        "CenterOfRotation = 0 0 0",
        "AnatomicalOrientation = RAI",
        f"ElementSpacing = {h} {h} {h}",
        f"DimSize = {nx} {ny} {nz}",
        "ElementNumberOfChannels = 1",
        f"SedflowPoreValue = {int(pore_value)}",
        f"SedflowSolidValue = {int(solid_value)}",
        "SedflowAxisOrder = x fastest then y then z (sedflow alpha[ix, iy, iz])",
        "SedflowUnits = m (ElementSpacing, Offset = centre of voxel 0)",
        "SedflowPeriodic = " + " ".join(str(int(p)) for p in image.periodic),
        "ElementType = MET_UCHAR",
        f"ElementDataFile = {data_file}",
    ]
    return "\n".join(lines) + "\n"


def read_mhd(path) -> tuple[np.ndarray, dict]:
    """Read a MetaImage header and its uint8 raw file back as ``arr[ix, iy, iz]``.

    A minimal reader for the files :func:`export_raw` writes (uncompressed ``MET_UCHAR``).

    Returns
    -------
    arr : (nx, ny, nz) uint8
    header : dict of str
    """
    path = Path(path)
    header = {}
    for line in path.read_text().splitlines():
        if "=" in line:
            k, v = line.split("=", 1)
            header[k.strip()] = v.strip()
    if header.get("ElementType") != "MET_UCHAR" or header.get("CompressedData") == "True":
        raise ValueError(f"{path}: only uncompressed MET_UCHAR images are supported")
    shape = tuple(int(n) for n in header["DimSize"].split())
    data = np.fromfile(path.parent / header["ElementDataFile"], dtype=np.uint8)
    if data.size != int(np.prod(shape)):
        raise ValueError(f"{path}: raw file has {data.size} bytes, DimSize {shape} needs "
                         f"{int(np.prod(shape))}")
    return data.reshape(shape, order="F"), header
