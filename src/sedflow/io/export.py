"""Exports of voxel images and sphere lists for external codes (``pipeline export``).

Every exporter takes an artifact already in memory (a :class:`~sedflow.grains.VoxelImage`,
sphere centres and radii, a velocity array) and a path, writes each file atomically (a
temporary file in the same folder renamed into place) and returns the paths it wrote. No
exporter modifies its inputs. :func:`export` resolves a run folder or a single HDF5 product
and dispatches to one of them; the ``pipeline export`` sub-command calls :func:`export`.

Formats (see ``docs/exports.md`` for how to load each one in the target code)
-----------------------------------------------------------------------------
=========  =================================  ===========================================
format     files                              for
=========  =================================  ===========================================
raw        ``X.raw`` (uint8) + ``X.mhd``      ITK/SimpleITK, Fiji, PoreSpy, Avizo, any
tiff       ``X.tif`` (one z-slice a page)     Fiji/ImageJ, Dragonfly, tifffile
vti        ``X.vti`` (alpha, velocity)        ParaView, VTK
xdmf       ``X.h5`` + ``X.xdmf``              ParaView, VisIt
palabos    ``X.dat`` (ASCII 0/1/2) + ``.json``  Palabos porous-media examples
lbpm       ``X.raw`` (uint8) + ``X.db``         LBPM (``Domain`` block of the input database)
csv        ``X.csv`` (x, y, z, r) [m]         DEM codes (LIGGGHTS, YADE)
stl        ``X.stl`` (binary, metres)         OpenFOAM snappyHexMesh
=========  =================================  ===========================================

Axis convention of the source: ``alpha[ix, iy, iz]``, 1 pore, 0 grain; voxel ``i`` spans
``origin + [i, i + 1) * voxel_size`` [m]. Raw files are written with x varying fastest (then
y, then z), the layout of MetaImage, LBPM, Fiji and Avizo.

This module reads artifacts through the io loaders only; it never imports physics kernels.
"""

from __future__ import annotations

import contextlib
import errno
import json
import os
import re
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

FORMATS = ("raw", "tiff", "vti", "xdmf", "palabos", "lbpm", "csv", "stl")

#: main suffix and sidecar suffixes of each format (first is the default)
SUFFIXES = {
    "raw": (".raw", ".mhd"),
    "tiff": (".tif", ".tiff"),
    "vti": (".vti",),
    "xdmf": (".h5", ".xdmf"),
    "palabos": (".dat", ".json"),
    "lbpm": (".raw", ".db"),
    "csv": (".csv",),
    "stl": (".stl",),
}
#: formats whose output carries configurable pore/solid label values
LABELLED = ("raw", "tiff", "lbpm")
#: the product each format reads from a run folder
NEEDS = {f: "voxels" for f in FORMATS} | {"csv": "packing"}
KINDS = ("packing", "voxels", "flow", "grains")

_INSTALL = {
    "tifffile": "pip install tifffile  (or: pip install 'sedflow[test]')",
    "pyvista": "pip install pyvista  (or: pip install 'sedflow[test]')",
    "skimage": "pip install scikit-image  (or: pip install 'sedflow[test]')",
}


# ----------------------------------------------------------------------------- helpers

def _require(module: str, fmt: str):
    """Import an optional dependency or raise ImportError with an install hint."""
    import importlib

    try:
        return importlib.import_module(module)
    except ImportError as err:
        raise ImportError(f"export --format {fmt} needs the package '{module}': "
                          f"{_INSTALL[module]}") from err


@contextlib.contextmanager
def _atomic(path: Path):
    """Yield a temporary path next to ``path`` (same suffix); rename it into place on success.

    An error or interruption leaves any previous ``path`` intact and no partial file behind.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.stem}.tmp-{os.getpid()}{path.suffix}")
    try:
        yield tmp
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()


def _write_bytes(path: Path, data: bytes) -> Path:
    with _atomic(path) as tmp:
        tmp.write_bytes(data)
    return Path(path)


def _write_text(path: Path, text: str) -> Path:
    return _write_bytes(path, text.encode())


def _check_image(image) -> np.ndarray:
    alpha = getattr(image, "alpha", None)
    if not (isinstance(alpha, np.ndarray) and alpha.ndim == 3 and alpha.dtype == np.uint8):
        raise ValueError(f"image: expected a VoxelImage with a 3-D uint8 alpha, got "
                         f"{type(image).__name__}")
    if alpha.max(initial=0) > 1:
        raise ValueError(f"image.alpha: values must be 0 (grain) or 1 (pore), found "
                         f"{int(alpha.max())}")
    return alpha


def _check_labels(pore_value, solid_value) -> tuple[int, int]:
    for name, v in (("pore_value", pore_value), ("solid_value", solid_value)):
        if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or not 0 <= v <= 255:
            raise ValueError(f"{name}: {v!r} must be an integer label in 0..255 (uint8)")
    if pore_value == solid_value:
        raise ValueError(f"pore_value, solid_value: both are {pore_value}; they must differ")
    return int(pore_value), int(solid_value)


def labelled(alpha: np.ndarray, pore_value: int = 1, solid_value: int = 0) -> np.ndarray:
    """A new uint8 array with ``pore_value`` where ``alpha == 1`` and ``solid_value`` elsewhere.

    Parameters
    ----------
    alpha : (nx, ny, nz) uint8
        Void indicator, 1 pore, 0 grain (not modified).
    pore_value, solid_value : int
        Labels in 0..255 that must differ.
    """
    p, s = _check_labels(pore_value, solid_value)
    return np.where(alpha.astype(bool), np.uint8(p), np.uint8(s))


def _raw_bytes(arr: np.ndarray) -> bytes:
    """Bytes of ``arr[ix, iy, iz]`` with x varying fastest (Fortran order)."""
    return np.asarray(arr).tobytes(order="F")


def _fmt(v: float) -> str:
    return f"{float(v):.17g}"


def _paths(path, fmt: str) -> list[Path]:
    """The files a format writes for the requested ``path`` (main file first)."""
    path = Path(path)
    sfx = SUFFIXES[fmt]
    if path.suffix.lower() in sfx:
        stem = path.with_suffix("")
    elif path.suffix == "":
        stem = path
    else:
        raise ValueError(f"out: {str(path)!r} has the suffix {path.suffix!r}; --format {fmt} "
                         f"writes {' or '.join(sfx)} (or give a path without a suffix)")
    if fmt == "tiff":
        return [path if path.suffix.lower() in sfx else stem.with_suffix(".tif")]
    return [stem.with_name(stem.name + s) for s in sfx]


def _meta(image) -> dict:
    """Facts every header states."""
    a = image.alpha
    return {"shape_xyz": [int(n) for n in a.shape], "voxel_size_m": float(image.voxel_size),
            "origin_m": [float(v) for v in image.origin],
            "periodic_xyz": [bool(p) for p in image.periodic]}


# ----------------------------------------------------------------------------- raw + mhd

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


# ----------------------------------------------------------------------------- tiff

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
    the machine's byte order (a TIFF reader honours the ``II``/``MM`` marker). The JSON
    image description (tifffile "shaped" metadata) holds the voxel size [m], origin, axis
    order and labels; the TIFF resolution tags hold pixels per centimetre.
    """
    tifffile = _require("tifffile", "tiff")
    alpha = _check_image(image)
    (out,) = _paths(path, "tiff")
    stack = np.ascontiguousarray(labelled(alpha, pore_value, solid_value).transpose(2, 1, 0))
    meta = dict(_meta(image), axes="ZYX", axis_order="page = z, row = y, column = x",
                pore_value=int(pore_value), solid_value=int(solid_value),
                byte_order="uint8 (byte order irrelevant)", source="sedflow alpha")
    px_per_cm = 0.01 / image.voxel_size
    with _atomic(out) as tmp:
        tifffile.imwrite(tmp, stack, photometric="minisblack", metadata=meta,
                         resolution=(px_per_cm, px_per_cm), resolutionunit="CENTIMETER")
    return [out]


# ----------------------------------------------------------------------------- vti

def _velocity_fields(velocity, shape) -> dict:
    """Named (3, nx, ny, nz) vector fields from a flow file's velocity dataset."""
    if velocity is None:
        return {}
    v = np.asarray(velocity)
    if v.ndim == 4 and v.shape[0] == 3 and v.shape[1:] == tuple(shape):
        return {"velocity": v}
    if v.ndim == 5 and v.shape[:2] == (3, 3) and v.shape[2:] == tuple(shape):
        return {f"velocity_force_{ax}": v[i] for i, ax in enumerate("xyz")}
    raise ValueError(f"velocity: shape {v.shape} does not match the image {tuple(shape)}; "
                     "expected (3, nx, ny, nz) or (3, 3, nx, ny, nz)")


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


# ----------------------------------------------------------------------------- xdmf

def export_xdmf(image, path, velocity: np.ndarray | None = None) -> list[Path]:
    """Write an HDF5 file and an XDMF 3 sidecar that describes it (ParaView, VisIt).

    Parameters
    ----------
    image : VoxelImage
    path : path
        ``X.h5``, ``X.xdmf`` or ``X``; both are written.
    velocity : ndarray, optional
        As for :func:`export_vti`; stored as ``/velocity`` (or ``/velocity_force_x`` ...)
        with shape ``(nz, ny, nx, 3)``.

    Returns
    -------
    list of Path
        ``[X.h5, X.xdmf]``.

    Notes
    -----
    XDMF lists dimensions slowest first and its readers map the *last* dimension to x, so
    the datasets are stored transposed: ``/alpha[iz, iy, ix]`` (uint8, 1 pore, 0 grain).
    The ``3DCoRectMesh`` topology has ``nz+1 ny+1 nx+1`` points and the ``ORIGIN_DXDYDZ``
    geometry gives origin and spacing in z, y, x order [m]; the attributes are cell
    centred. The HDF5 file's root attributes repeat shape, axis order, voxel size and labels.
    """
    from .hdf5 import atomic_h5

    alpha = _check_image(image)
    h5, xdmf = _paths(path, "xdmf")
    fields = _velocity_fields(velocity, alpha.shape)
    nx, ny, nz = alpha.shape
    with atomic_h5(h5) as f:
        for k, v in _meta(image).items():
            f.attrs[k] = v
        f.attrs["axis_order"] = "datasets are [iz, iy, ix] (x fastest); sedflow alpha[ix, iy, iz]"
        f.attrs["alpha_labels"] = "1 pore, 0 grain"
        f.create_dataset("alpha", data=alpha.transpose(2, 1, 0), compression="gzip",
                         chunks=True)
        for name, v in fields.items():
            f.create_dataset(name, data=np.asarray(v, np.float32).transpose(3, 2, 1, 0),
                             compression="gzip", chunks=True)
            f[name].attrs["units"] = "lattice units"
    _write_text(xdmf, _xdmf_text(image, h5.name, list(fields)))
    return [h5, xdmf]


def _xdmf_text(image, h5_name: str, vectors: list[str]) -> str:
    nx, ny, nz = image.alpha.shape
    h = _fmt(image.voxel_size)
    ox, oy, oz = (_fmt(v) for v in image.origin)
    root = ET.Element("Xdmf", Version="3.0")
    dom = ET.SubElement(root, "Domain")
    grid = ET.SubElement(dom, "Grid", Name="sedflow_voxels", GridType="Uniform")
    ET.SubElement(grid, "Information", Name="sedflow", Value=json.dumps(dict(
        _meta(image), axis_order="dimensions slowest first: z y x (x fastest)",
        alpha="1 pore, 0 grain", byte_order="HDF5 (self-describing)")))
    ET.SubElement(grid, "Topology", TopologyType="3DCoRectMesh",
                  Dimensions=f"{nz + 1} {ny + 1} {nx + 1}")
    geo = ET.SubElement(grid, "Geometry", GeometryType="ORIGIN_DXDYDZ")
    for name, text in (("Origin", f"{oz} {oy} {ox}"), ("Spacing", f"{h} {h} {h}")):
        item = ET.SubElement(geo, "DataItem", Name=name, Dimensions="3", NumberType="Float",
                             Precision="8", Format="XML")
        item.text = text
    specs = [("alpha", "Scalar", f"{nz} {ny} {nx}", "UChar", "1")]
    specs += [(n, "Vector", f"{nz} {ny} {nx} 3", "Float", "4") for n in vectors]
    for name, kind, dims, ntype, prec in specs:
        att = ET.SubElement(grid, "Attribute", Name=name, AttributeType=kind, Center="Cell")
        item = ET.SubElement(att, "DataItem", Dimensions=dims, NumberType=ntype,
                             Precision=prec, Format="HDF")
        item.text = f"{h5_name}:/{name}"
    ET.indent(root)
    return '<?xml version="1.0" ?>\n' + ET.tostring(root, encoding="unicode") + "\n"


# ----------------------------------------------------------------------------- palabos

def palabos_labels(alpha: np.ndarray, periodic=(False, False, False)) -> np.ndarray:
    """Classify voxels for Palabos: 0 fluid, 1 bounce-back, 2 inert interior solid.

    A solid voxel is 1 when any of its 26 neighbours is fluid, 2 otherwise. Across a
    periodic axis the neighbourhood wraps; beyond a non-periodic face the outside counts as
    fluid, so solid voxels on such a face are bounce-back (the inlet/outlet layers a
    simulation adds there touch them).

    Parameters
    ----------
    alpha : (nx, ny, nz) uint8
        1 pore, 0 grain (not modified).
    periodic : 3 bools
        Periodic axes (x, y, z).

    Returns
    -------
    (nx, ny, nz) uint8
    """
    alpha = np.asarray(alpha)
    if alpha.ndim != 3:
        raise ValueError(f"alpha: must be 3-D, got shape {alpha.shape}")
    if len(tuple(periodic)) != 3:
        raise ValueError(f"periodic: {periodic!r} must be 3 flags (x, y, z)")
    fluid = alpha.astype(bool)
    pad = fluid
    for ax, per in enumerate(periodic):
        width = [(0, 0)] * 3
        width[ax] = (1, 1)
        pad = np.pad(pad, width, mode="wrap") if per else np.pad(pad, width,
                                                                 constant_values=True)
    near = np.zeros_like(fluid)
    nx, ny, nz = fluid.shape
    for dx in range(3):
        for dy in range(3):
            for dz in range(3):
                near |= pad[dx:dx + nx, dy:dy + ny, dz:dz + nz]
    out = np.full(fluid.shape, 2, np.uint8)
    out[near] = 1
    out[fluid] = 0
    return out


def export_palabos(image, path) -> list[Path]:
    """Write the Palabos ASCII geometry (0 fluid, 1 bounce-back, 2 inert solid) + a JSON note.

    Parameters
    ----------
    image : VoxelImage
    path : path
        ``X.dat`` or ``X``; ``X.dat`` and ``X.json`` are written.

    Returns
    -------
    list of Path
        ``[X.dat, X.json]``.

    Notes
    -----
    Palabos reads the file with ``plb_ifstream >> MultiScalarField3D<int>(nx, ny, nz)``,
    which fills the field in its storage order: x slowest, z fastest. The file therefore
    holds ``labels[ix, iy, iz]`` in C order, one whitespace-separated digit per voxel, one
    z-row per line. The format has no header: nx, ny, nz and the voxel size are given to the
    Palabos program (command line or XML); ``X.json`` records them with the labels.
    """
    alpha = _check_image(image)
    dat, note = _paths(path, "palabos")
    labels = palabos_labels(alpha, image.periodic)
    nx, ny, nz = labels.shape
    buf = np.full((nx * ny, 2 * nz), ord(" "), np.uint8)
    buf[:, 0::2] = labels.reshape(nx * ny, nz) + ord("0")
    buf[:, -1] = ord("\n")
    _write_bytes(dat, buf.tobytes())
    meta = dict(_meta(image), format="Palabos ASCII geometry",
                axis_order="x slowest, z fastest (C order of labels[ix, iy, iz])",
                labels={"0": "fluid (pore)", "1": "bounce-back solid (touches fluid, "
                        "26-neighbourhood)", "2": "inert interior solid (no dynamics)"},
                counts={str(k): int(np.count_nonzero(labels == k)) for k in (0, 1, 2)},
                byte_order="ASCII text", data_file=dat.name)
    _write_text(note, json.dumps(meta, indent=2) + "\n")
    return [dat, note]


def read_palabos(path, shape) -> np.ndarray:
    """Read a Palabos ASCII geometry back as ``labels[ix, iy, iz]`` (x slowest in the file)."""
    data = np.array(Path(path).read_text().split(), dtype=np.uint8)
    return data.reshape(tuple(shape))


# ----------------------------------------------------------------------------- lbpm

def export_lbpm(image, path, pore_value: int = 1, solid_value: int = 0,
                nproc=(1, 1, 1), bc: int = 0) -> list[Path]:
    """Write an LBPM 8-bit raw image and the ``Domain`` block of its input database.

    Parameters
    ----------
    image : VoxelImage
    path : path
        ``X.raw``, ``X.db`` or ``X``; ``X.raw`` and ``X.db`` are written.
    pore_value, solid_value : int
        Labels stored in the raw file (listed as ``ReadValues``); LBPM maps them to
        ``WriteValues = 0, 1`` (0 solid, 1 fluid: LBPM treats labels <= 0 as solid).
    nproc : 3 ints
        MPI process grid; each of nx, ny, nz must be divisible by it, with sub-domains of at
        least 3 voxels (``n = N / nproc``).
    bc : int
        LBPM ``BC`` (0 periodic; see the LBPM documentation for pressure/velocity values).

    Returns
    -------
    list of Path
        ``[X.raw, X.db]``.

    Notes
    -----
    The raw file has x varying fastest (numpy ``ID.shape = (Nz, Ny, Nx)`` in LBPM's
    examples), signed-8-bit-compatible labels (< 128). ``voxel_length`` is in micrometres.
    LBPM applies external boundary conditions along z, the vertical axis of sedflow images.
    """
    alpha = _check_image(image)
    pore, solid = _check_labels(pore_value, solid_value)
    for name, v in (("pore_value", pore), ("solid_value", solid)):
        if v > 127:
            raise ValueError(f"{name}: {v} is read by LBPM as signed 8 bit ({v - 256}); use "
                             "0..127")
    try:
        npr = tuple(int(p) for p in nproc)
    except (TypeError, ValueError):
        npr = ()
    shape = alpha.shape
    if len(npr) != 3 or any(p < 1 or n % p or n // p < 3 for p, n in zip(npr, shape, strict=True)):
        raise ValueError(f"nproc: {nproc!r} must be 3 positive integers dividing the image "
                         f"shape {shape} into sub-domains of at least 3 voxels")
    if isinstance(bc, bool) or not isinstance(bc, (int, np.integer)) or bc < 0:
        raise ValueError(f"bc: {bc!r} must be a non-negative integer (LBPM BC code)")
    raw, db = _paths(path, "lbpm")
    _write_bytes(raw, _raw_bytes(labelled(alpha, pore, solid)))
    n = tuple(s // p for s, p in zip(shape, npr, strict=True))
    vl_um = image.voxel_size * 1e6
    read = sorted((solid, pore))
    write = [0 if v == solid else 1 for v in read]
    text = (
        f"// sedflow export: {raw.name} is uint8, x fastest then y then z, "
        f"N = nx, ny, nz; pore {pore}, solid {solid}\n"
        f"// origin [m] = {', '.join(_fmt(o) for o in image.origin)}; periodic (x, y, z) = "
        f"{', '.join(str(int(p)) for p in image.periodic)}\n"
        "Domain {\n"
        f'   Filename = "{raw.name}"\n'
        '   ReadType = "8bit"          // data type of the raw file\n'
        f"   N = {shape[0]}, {shape[1]}, {shape[2]}     // size of the image (x, y, z)\n"
        f"   nproc = {npr[0]}, {npr[1]}, {npr[2]}          // process grid\n"
        f"   n = {n[0]}, {n[1]}, {n[2]}     // sub-domain size, N / nproc\n"
        f"   voxel_length = {vl_um:.10g}   // micrometres\n"
        f"   ReadValues = {read[0]}, {read[1]}      // labels in the raw file\n"
        f"   WriteValues = {write[0]}, {write[1]}     // LBPM labels: 0 solid, 1 fluid\n"
        f"   BC = {int(bc)}                  // boundary condition (0 periodic)\n"
        "}\n")
    _write_text(db, text)
    return [raw, db]


def parse_lbpm_domain(text: str) -> dict:
    """Parse the ``Domain { ... }`` block of an LBPM input database into a dict of strings."""
    m = re.search(r"Domain\s*\{(.*?)\}", text, re.S)
    if m is None:
        raise ValueError("no 'Domain { ... }' block found")
    out = {}
    for line in m.group(1).splitlines():
        line = line.split("//", 1)[0].strip()
        if "=" in line:
            k, v = line.split("=", 1)
            out[k.strip()] = v.strip().strip('"')
    return out


# ----------------------------------------------------------------------------- csv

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
        Box description written as a ``#`` comment line (lx, ly [m], boundary).
    note : str
        Extra ``#`` comment (source file, mapping).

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
    head = ["# sedflow sphere list: one grain per row, x y z = centre, r = radius, metres"]
    if box:
        head.append("# box: " + json.dumps(box, default=float))
    if note:
        head.append("# " + note)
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


# ----------------------------------------------------------------------------- stl

def grain_surface(image) -> tuple[np.ndarray, np.ndarray]:
    """Triangulated grain surface (marching cubes at alpha = 1/2) in metres.

    The solid indicator is padded with one layer of pore on every side, so the surface is
    closed: grains cut by the box are capped on its faces. Normals point out of the grains.

    Returns
    -------
    vertices : (V, 3) float64 [m]
    faces : (F, 3) int
    """
    measure = _require("skimage", "stl").measure
    alpha = _check_image(image)
    solid = np.pad(1.0 - alpha.astype(np.float32), 1, constant_values=0.0)
    if not np.any(solid):
        raise ValueError("image: has no grain voxels; there is no surface to export")
    h = float(image.voxel_size)
    verts, faces, _, _ = measure.marching_cubes(solid, level=0.5, spacing=(h, h, h),
                                                gradient_direction="ascent")
    verts = verts.astype(np.float64) + np.asarray(image.origin, float) - 0.5 * h
    return verts, faces


def export_stl(image, path) -> list[Path]:
    """Write a binary STL (little-endian, metres) of the grain surface for snappyHexMesh.

    Parameters
    ----------
    image : VoxelImage
    path : path
        ``X.stl`` or ``X``.

    Returns
    -------
    list of Path
        ``[X.stl]``.

    Notes
    -----
    See :func:`grain_surface`. The 80-byte header names the source, the unit (m), the voxel
    size and the box; facet normals are unit vectors pointing out of the grains, computed
    from the vertex order (counter-clockwise seen from outside).
    """
    verts, faces = grain_surface(image)
    (out,) = _paths(path, "stl")
    tri = verts[faces]
    normal = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    norm = np.linalg.norm(normal, axis=1, keepdims=True)
    normal = np.divide(normal, norm, out=np.zeros_like(normal), where=norm > 0)
    rec = np.zeros(len(faces), dtype=np.dtype([("n", "<f4", 3), ("v", "<f4", (3, 3)),
                                               ("attr", "<u2")]))
    rec["n"] = normal
    rec["v"] = tri
    lo, hi = image.bounds
    header = (f"sedflow grains, m, h={image.voxel_size:.4g}, box "
              + " ".join(f"{v:.4g}" for v in (*lo, *hi))).encode()[:80].ljust(80, b" ")
    _write_bytes(out, header + np.uint32(len(faces)).astype("<u4").tobytes() + rec.tobytes())
    return [out]


def read_stl(path) -> tuple[np.ndarray, np.ndarray]:
    """Read a binary STL: ``(normals (F, 3), triangles (F, 3, 3))`` as float32."""
    data = Path(path).read_bytes()
    n = int(np.frombuffer(data, "<u4", 1, 80)[0])
    dt = np.dtype([("n", "<f4", 3), ("v", "<f4", (3, 3)), ("attr", "<u2")])
    if len(data) != 84 + n * dt.itemsize:
        raise ValueError(f"{path}: {len(data)} bytes does not match {n} triangles")
    rec = np.frombuffer(data, dt, n, 84)
    return rec["n"].copy(), rec["v"].copy()


# ----------------------------------------------------------------------------- sources

def _kind_of(path: Path) -> str:
    """Which sedflow product an HDF5 file holds (packing, voxels, flow, grains)."""
    from .hdf5 import open_product

    try:
        with open_product(path) as f:
            for kind in KINDS:
                if kind in f and str(f[kind].attrs.get("format", "")).startswith(
                        f"sedflow.{kind}/"):
                    return kind
    except OSError as err:
        raise ValueError(f"source: {str(path)!r} is not a readable HDF5 file ({err})") from None
    raise ValueError(f"source: {str(path)!r} is not a sedflow packing, voxels, flow or grains "
                     "file")


def _products(run_dir: Path) -> dict[str, list[Path]]:
    out = {k: [] for k in ("packing", "voxels", "flow")}
    for p in sorted(run_dir.glob("*.h5")):
        m = re.fullmatch(r"(packing|voxels|flow)-[0-9a-f]+\.h5", p.name)
        if m:
            out[m.group(1)].append(p)
    return out


def _latest(run_dir: Path, kind: str, required: bool = True) -> Path | None:
    """The most recent ``kind`` product of a run folder.

    The product named by ``summary.json`` (the last run) wins; otherwise the newest by
    modification time; equal times are ambiguous.
    """
    prods = _products(run_dir)
    cands = prods[kind]
    there = ", ".join(p.name for ps in prods.values() for p in ps) or "no products"
    if not cands:
        if not required:
            return None
        raise ValueError(f"source: run folder {str(run_dir)!r} has no {kind}-*.h5 (found: "
                         f"{there}); run the pipeline further or give the file")
    if len(cands) == 1:
        return cands[0]
    summary = run_dir / "summary.json"
    if summary.exists():
        try:
            h = json.loads(summary.read_text()).get("hashes", {}).get(kind)
        except (json.JSONDecodeError, AttributeError):
            h = None
        if h and (run_dir / f"{kind}-{h}.h5") in cands:
            return run_dir / f"{kind}-{h}.h5"
    times = sorted(((p.stat().st_mtime_ns, p) for p in cands), reverse=True)
    if times[0][0] == times[1][0]:
        raise ValueError(f"source: run folder {str(run_dir)!r} has several {kind} products "
                         f"and none is the most recent ({', '.join(p.name for p in cands)}); "
                         "give the file to export")
    return times[0][1]


def _resolve(source, fmt: str) -> dict[str, Path]:
    """Files to read for ``fmt``: {'voxels': ..., 'flow': ...} or {'packing'|'grains': ...}."""
    src = Path(source)
    need = NEEDS[fmt]
    if src.is_dir():
        files = {need: _latest(src, need)}
        if fmt in ("vti", "xdmf"):
            flow = _latest(src, "flow", required=False)
            if flow is not None:
                files["flow"] = flow
        return files
    if not src.exists():
        raise ValueError(f"source: {str(src)!r} does not exist (give a run folder or a "
                         "sedflow HDF5 product)")
    kind = _kind_of(src)
    ok = ("packing", "grains") if fmt == "csv" else ("voxels",)
    if kind not in ok:
        raise ValueError(f"source: {src.name} is a {kind} file; --format {fmt} needs a "
                         f"{' or '.join(ok)} file (or the run folder)")
    return {kind: src}


def _read_velocity(path: Path):
    from .flow_h5 import load_flow
    from .hdf5 import open_product

    load_flow(path)  # validates the format
    with open_product(path) as f:
        return f["flow/velocity"][:] if "velocity" in f["flow"] else None


def default_out(source, fmt: str, files: dict) -> Path:
    """Default output: ``RUN_DIR/exports/<product stem>`` or ``<file stem>`` beside the file."""
    src = Path(source)
    stem = next(iter(files.values())).stem + ("_lbpm" if fmt == "lbpm" else "")
    base = src / "exports" / stem if src.is_dir() else src.parent / stem
    return base.with_name(base.name + SUFFIXES[fmt][0])


def export(source, fmt: str, out=None, pore_value: int | None = None,
           solid_value: int | None = None, overwrite: bool = False) -> list[Path]:
    """Export a run folder's product, or one HDF5 product, to ``fmt``.

    Parameters
    ----------
    source : path
        Run folder (the product of the needed kind named by ``summary.json``, else the most
        recent) or a ``voxels-*.h5`` / ``packing-*.h5`` / grains HDF5 file.
    fmt : str
        One of :data:`FORMATS`.
    out : path, optional
        Main output file (its sidecars share the stem). Default: ``RUN_DIR/exports/`` or
        beside the source file, named after the product.
    pore_value, solid_value : int, optional
        Labels for ``raw``, ``tiff`` and ``lbpm`` (default 1 and 0); refused for other
        formats, whose labels are fixed.
    overwrite : bool
        Replace existing output files (``--force``); otherwise an existing file is refused.
        A target that exists but is not a regular file (a device, a socket) is always refused.

    Returns
    -------
    list of Path
        Files written.
    """
    if fmt not in FORMATS:
        import difflib

        near = difflib.get_close_matches(str(fmt), FORMATS, n=1)
        hint = f" (did you mean {near[0]!r}?)" if near else ""
        raise ValueError(f"format: {fmt!r} is not one of {', '.join(FORMATS)}{hint}")
    if fmt not in LABELLED and (pore_value is not None or solid_value is not None):
        raise ValueError(f"pore_value/solid_value: labels are configurable for "
                         f"{', '.join(LABELLED)} only; --format {fmt} has fixed labels "
                         "(see docs/exports.md)")
    labels = {"pore_value": 1 if pore_value is None else pore_value,
              "solid_value": 0 if solid_value is None else solid_value}
    if fmt in LABELLED:
        _check_labels(**labels)
    files = _resolve(source, fmt)
    target = Path(out) if out is not None else default_out(source, fmt, files)
    if target.is_dir():
        target = target / default_out(source, fmt, files).name
    elif target.exists() and not target.is_file():
        raise ValueError(f"out: {str(target)!r} exists and is not a regular file or a folder; "
                         "give a new path")
    planned = _paths(target, fmt)
    inputs = {p.resolve() for p in files.values()}
    clash = [p for p in planned if p.resolve() in inputs]
    if clash:
        raise ValueError(f"out: {str(clash[0])!r} is an input of this export; choose another "
                         "path (exports never overwrite their sources)")
    for p in planned:
        if p.exists() and not p.is_file():
            raise ValueError(f"out: {str(p)!r} exists and is not a regular file; give a new path")
        if p.exists() and not overwrite:
            raise FileExistsError(errno.EEXIST, "exists; pass --force to replace it", str(p))

    if fmt == "csv":
        if "packing" in files:
            from .hdf5 import load_packing

            pk = load_packing(files["packing"])
            box = {"lx": pk.box.lx, "ly": pk.box.ly, "boundary": pk.box.boundary}
            return export_csv(pk.centres, pk.radii, target, box=box,
                              note=f"source: {files['packing'].name} (settled spheres)")
        from .voxels_h5 import load_grains

        g = load_grains(files["grains"])
        c, r = spheres_of(g)
        return export_csv(c, r, target, box={"lx": g.lx, "ly": g.ly, "boundary": g.boundary},
                          note=f"source: {files['grains'].name} (inflation {g.inflation:g})")

    from .voxels_h5 import load_voxels

    image = load_voxels(files["voxels"])
    velocity = _read_velocity(files["flow"]) if "flow" in files else None
    if velocity is not None and velocity.shape[-3:] != image.alpha.shape:
        raise ValueError(f"source: the velocity in {files['flow'].name} has shape "
                         f"{velocity.shape}, which does not match {files['voxels'].name} "
                         f"{image.alpha.shape}; export the voxels file alone")
    writers = {
        "raw": lambda: export_raw(image, target, **labels),
        "tiff": lambda: export_tiff(image, target, **labels),
        "lbpm": lambda: export_lbpm(image, target, **labels),
        "vti": lambda: export_vti(image, target, velocity=velocity),
        "xdmf": lambda: export_xdmf(image, target, velocity=velocity),
        "palabos": lambda: export_palabos(image, target),
        "stl": lambda: export_stl(image, target),
    }
    return writers[fmt]()


# ----------------------------------------------------------------------------- CLI

def add_export_parser(sub) -> None:
    """Register ``pipeline export`` on the CLI's subparsers."""
    e = sub.add_parser(
        "export", help="export a run's voxels or spheres for external codes",
        description="Export a run folder's voxel image (or its sphere list for csv), or a "
        "single sedflow HDF5 product, for an external code. See docs/exports.md.")
    e.add_argument("source", help="run folder or HDF5 product (voxels-*.h5, packing-*.h5)")
    e.add_argument("--format", required=True, choices=FORMATS, dest="format")
    e.add_argument("--out", type=Path,
                   help="main output file or folder (default: RUN_DIR/exports/ or beside "
                   "the source file)")
    e.add_argument("--pore-value", type=int, default=None,
                   help="label of pore voxels for raw, tiff, lbpm (default 1)")
    e.add_argument("--solid-value", type=int, default=None,
                   help="label of grain voxels for raw, tiff, lbpm (default 0)")
    e.add_argument("--force", action="store_true", help="replace existing output files")
    e.set_defaults(func=_cmd_export)


def _cmd_export(args) -> int:
    try:
        written = export(args.source, args.format, out=args.out, pore_value=args.pore_value,
                         solid_value=args.solid_value, overwrite=args.force)
    except ImportError as err:
        raise ValueError(str(err)) from err
    for p in written:
        print(p)
    return 0
