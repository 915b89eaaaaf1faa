"""Binary STL of the grain surface of an image (marching cubes)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ._common import _check_image, _paths, _require, _write_bytes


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
