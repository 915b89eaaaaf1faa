"""XDMF 3 + HDF5 pair (ParaView, VisIt): the pore indicator and optional velocity."""

from __future__ import annotations

import json
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

from ._common import _check_image, _fmt, _meta, _paths, _velocity_fields, _write_text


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
    from ..hdf5 import atomic_h5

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
