"""Triangulated grain surfaces for mesh-based flow codes (the ``stl`` export).

Three surfaces of the same grains, from the most to the least faithful:

``exact``
    Every grain meshed from its analytic shape (:class:`~sedflow.grains.Grains`): the
    vertices of a subdivided icosahedron on the unit sphere are mapped onto the grain's
    surface (sphere, stretched spheroid, trigonometric radial graph, inflation), so every
    vertex lies *on* the grain. Grains cut by the region are clipped and capped on its faces
    (VTK's ``vtkClipClosedSurface`` through pyvista), so each grain is a closed shell. Grains
    that touch share a point only; inflated grains overlap as separate shells.
``voxel``
    The 0.5 iso-surface (marching cubes) of the grain indicator ``1 - alpha``: the voxel
    image as an image-based code sees it, corners cut.
``smooth``
    The same surface after Taubin smoothing (non-shrinking), for smooth normals.

A polyhedron inscribed in a convex grain has less area than the grain: the icosphere with
``k`` subdivisions has ``0.9811, 0.9952, 0.9988`` of the sphere's area for ``k = 2, 3, 4``
(``20 * 4**k`` triangles per grain). Image surfaces err both ways: the voxel steps add area,
necks merged at contacts remove it. :meth:`SurfaceMesh.areas` splits the area into the
grain-pore interface and the caps on the box faces; :func:`sphere_interface_area` gives the
interface exactly for spheres. Measured figures: ``docs/exports.md``.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np


def _need(module: str):
    import importlib

    try:
        return importlib.import_module(module)
    except ImportError as err:
        raise ImportError(f"grain surface meshes need the package '{module.split('.')[0]}': "
                          "pip install 'sedflow[viz]'") from err


@dataclasses.dataclass(frozen=True, eq=False)
class SurfaceMesh:
    """A triangulated grain surface in a box.

    Attributes
    ----------
    vertices : (V, 3) float64
        Vertex coordinates [m].
    faces : (F, 3) int64
        Vertex indices of each triangle, counter-clockwise seen from the pore side (normals
        point out of the grains).
    kind : str
        ``"exact"``, ``"voxel"`` or ``"smooth"`` (the module docstring).
    lo, hi : (3,) float64
        The box the surface is clipped (and capped) to [m].
    parameters : dict
        How it was made (subdivisions, smoothing, decimation).
    """

    vertices: np.ndarray
    faces: np.ndarray
    kind: str
    lo: np.ndarray
    hi: np.ndarray
    parameters: dict

    @property
    def n_triangles(self) -> int:
        return int(self.faces.shape[0])

    def triangle_areas(self) -> np.ndarray:
        """(F,) area of each triangle [m^2]."""
        t = self.vertices[self.faces]
        return 0.5 * np.linalg.norm(np.cross(t[:, 1] - t[:, 0], t[:, 2] - t[:, 0]), axis=1)

    def on_box_faces(self) -> np.ndarray:
        """(F,) True for the cap triangles: all three vertices on one face of the box."""
        t = self.vertices[self.faces]
        tol = 1e-6 * float(np.max(self.hi - self.lo))
        cap = np.zeros(self.n_triangles, bool)
        for a in range(3):
            for plane in (self.lo[a], self.hi[a]):
                cap |= np.all(np.abs(t[:, :, a] - plane) <= tol, axis=1)
        return cap

    def areas(self) -> dict:
        """Areas [m^2]: ``total``, ``caps`` (on the box faces) and ``interface`` (the rest)."""
        a = self.triangle_areas()
        cap = float(a[self.on_box_faces()].sum())
        return {"total_m2": float(a.sum()), "caps_m2": cap, "interface_m2": float(a.sum()) - cap}


def sphere_interface_area(grains, lo, hi) -> float | None:
    """Exact grain-pore interface area [m^2] in the box ``lo <= x <= hi``, or None.

    Available for the settled spheres (no stretch, trigonometric map or inflation), which
    touch at points only, so the interface is the part of the sphere surfaces inside the box.
    """
    if not grains.is_spheres or grains.inflation != 1.0:
        return None
    from .._sphere_volumes import GL_W, GL_X
    from ._surface_kernels import sphere_box_area  # numba: imported when first needed

    return float(sphere_box_area(grains.centres, grains.radii, np.asarray(lo, float),
                                 np.asarray(hi, float), grains.lx, grains.ly, grains.periodic,
                                 GL_X, GL_W))


# ------------------------------------------------------------------------------ exact grains
def _unit_icosphere(subdivisions: int) -> tuple[np.ndarray, np.ndarray]:
    pv = _need("pyvista")
    s = pv.Icosphere(radius=1.0, nsub=int(subdivisions))
    u = np.asarray(s.points, np.float64)
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    return u, np.asarray(s.regular_faces, np.int64)


def _grain_offsets(grains, idx: np.ndarray, u: np.ndarray) -> np.ndarray:
    """(n, V, 3) surface points of grains ``idx`` along the unit directions ``u``, relative
    to their centres [m] (the radial graph of :class:`Grains`, exact at every vertex)."""
    f = grains.inflation * grains.radii[idx]
    scale = np.asarray(grains.scale, float)
    if not grains.has_trig:
        return f[:, None, None] * u[None] * scale
    # S(phi, theta) in the directions u: of u itself when the radial map was applied in the
    # stretched space (trig_after_stretch), else of the unstretched direction (stretched after)
    phi = np.arcsin(np.clip(u[:, 2], -1.0, 1.0))
    theta = np.arctan2(u[:, 1], u[:, 0])
    t = theta[None, :] - grains.trig_phase[idx, None]
    pert = np.zeros((idx.size, u.shape[0]))
    a = grains.trig_a[idx, None]
    for j in range(grains.trig_c.shape[1]):
        wt = grains.trig_omega[idx, j, None] * t
        pert += grains.trig_c[idx, j, None] * np.cos(wt) ** a * np.sin(wt)
    s = 1.0 + (0.5 * math.pi - np.abs(phi))[None, :] * pert
    if not grains.trig_after_stretch:
        return (f[:, None] * s)[:, :, None] * u[None] * scale
    # |d / scale| = f S(d): along the unit direction u, |d| = f S(u) / |u / scale|
    rho = 1.0 / np.linalg.norm(u / scale, axis=1)
    return (f[:, None] * s * rho[None, :])[:, :, None] * u[None]


def _candidates(grains, lo, hi) -> tuple[np.ndarray, np.ndarray]:
    """Grain indices and centres (periodic images included) whose bounding box meets the box."""
    ext = grains.extents()
    shifts = [(0.0, 0.0)]
    if grains.periodic:
        shifts = [(i * grains.lx, j * grains.ly) for i in (-1, 0, 1) for j in (-1, 0, 1)]
    idx, centres = [], []
    for sx, sy in shifts:
        c = grains.centres + np.array([sx, sy, 0.0])
        hit = np.all((c + ext > lo) & (c - ext < hi), axis=1)
        idx.append(np.nonzero(hit)[0])
        centres.append(c[hit])
    return np.concatenate(idx), np.concatenate(centres)


def exact_grain_surface(grains, lo, hi, subdivisions: int = 4,
                        chunk: int = 2048) -> SurfaceMesh:
    """Mesh every grain in the box ``lo <= x <= hi`` [m] from its analytic shape.

    Parameters
    ----------
    grains : Grains
    lo, hi : (3,) array_like
        The box [m] (e.g. ``image.bounds``).
    subdivisions : int
        Icosphere subdivisions per grain, 1..6: ``20 * 4**k`` triangles per whole grain
        (5120 for the default 4; area 0.9988 of a sphere's).
    chunk : int
        Grains mapped per vectorised block (memory only).

    Returns
    -------
    SurfaceMesh
        Closed shells, one per grain; grains cut by the box are capped on its faces.
    """
    if not (isinstance(subdivisions, (int, np.integer)) and 1 <= subdivisions <= 6):
        raise ValueError(f"subdivisions: {subdivisions!r} must be an integer in 1..6")
    lo = np.asarray(lo, float)
    hi = np.asarray(hi, float)
    u, tri = _unit_icosphere(subdivisions)
    idx, centres = _candidates(grains, lo, hi)
    ext = grains.extents()[idx]
    inside = np.all((centres - ext >= lo) & (centres + ext <= hi), axis=1)
    verts, faces, nv = [], [], 0
    for i0 in range(0, idx.size, chunk):
        sl = slice(i0, i0 + chunk)
        pts = _grain_offsets(grains, idx[sl], u) + centres[sl, None, :]
        for k in np.nonzero(inside[sl])[0]:
            verts.append(pts[k])
            faces.append(tri + nv)
            nv += u.shape[0]
        for k in np.nonzero(~inside[sl])[0]:
            shell = _clipped_shell(pts[k], tri, centres[i0 + k], ext[i0 + k], lo, hi)
            if shell is None:
                continue
            verts.append(shell[0])
            faces.append(shell[1] + nv)
            nv += shell[0].shape[0]
    if not faces:
        raise ValueError("exact_grain_surface: no grain meets the box; there is no surface")
    mesh = SurfaceMesh(np.concatenate(verts), np.concatenate(faces), "exact", lo, hi,
                       {"subdivisions": int(subdivisions),
                        "triangles_per_grain": int(tri.shape[0])})
    return _snap_caps(mesh)


def _clipped_shell(pts, tri, centre, ext, lo, hi):
    """One grain's shell clipped and capped by the faces of the box it crosses, or None.

    VTK treats points within its tolerance (1e-6, absolute) of a plane as on it; the shell is
    clipped in grain units (centre 0, size 1) so that the tolerance is relative, and points
    within it are then put on the plane exactly.
    """
    pv = _need("pyvista")
    size = float(ext.max())
    plo, phi = (lo - centre) / size, (hi - centre) / size
    shell = pv.PolyData.from_regular_faces((pts - centre) / size, tri)
    for a in range(3):
        normal = np.eye(3)[a]
        for plane, sign, crosses in ((plo, 1.0, -ext[a] < lo[a] - centre[a]),
                                     (phi, -1.0, ext[a] > hi[a] - centre[a])):
            if crosses and shell.n_points:
                shell = shell.clip_closed_surface(normal=sign * normal, origin=plane)
    if not shell.n_points:
        return None
    shell = shell.triangulate()
    p = np.asarray(shell.points, np.float64)
    for a in range(3):
        for plane in (plo[a], phi[a]):
            p[np.abs(p[:, a] - plane) <= 4e-6, a] = plane
    p = p * size + centre
    eps = 1e-12 * (float(np.abs(centre).max()) + size)  # rounding of the change of units
    for a in range(3):
        for plane in (lo[a], hi[a]):
            p[np.abs(p[:, a] - plane) <= eps, a] = plane
    return p, np.asarray(shell.regular_faces, np.int64)


def _snap_caps(mesh: SurfaceMesh) -> SurfaceMesh:
    """Put vertices within rounding of a box face exactly on it (VTK clips in float32)."""
    v = mesh.vertices
    tol = 1e-6 * float(np.max(mesh.hi - mesh.lo))
    for a in range(3):
        for plane in (mesh.lo[a], mesh.hi[a]):
            near = np.abs(v[:, a] - plane) <= tol
            v[near, a] = plane
    return mesh


# ----------------------------------------------------------------------------- image surface
def image_surface(image, smoothing_iterations: int = 0, pass_band: float = 0.1) -> SurfaceMesh:
    """The grain surface of a voxel image: marching cubes of ``1 - alpha`` at 1/2, optionally
    smoothed.

    Parameters
    ----------
    image : VoxelImage
    smoothing_iterations : int
        0 gives the voxel surface (kind ``"voxel"``). Otherwise Taubin's non-shrinking
        windowed-sinc smoothing (VTK ``vtkWindowedSincPolyDataFilter`` through pyvista
        ``smooth_taubin``) with this many iterations (kind ``"smooth"``); the vertices on the
        box faces stay on them, so the caps remain planar and the surface closed.
    pass_band : float
        Pass band of the smoothing filter (0 < pass_band < 2; smaller smooths more).

    Returns
    -------
    SurfaceMesh
        Closed: the indicator is padded with pore, so grains cut by the image box are capped
        on its faces.
    """
    measure = _need("skimage.measure")
    if not (isinstance(smoothing_iterations, (int, np.integer))
            and 0 <= smoothing_iterations <= 1000):
        raise ValueError(f"smoothing_iterations: {smoothing_iterations!r} must be an integer "
                         "in 0..1000")
    if not (math.isfinite(pass_band) and 0.0 < pass_band < 2.0):
        raise ValueError(f"pass_band: {pass_band!r} must be in (0, 2)")
    solid = np.pad(1.0 - image.alpha.astype(np.float32), 1, constant_values=0.0)
    if not np.any(solid):
        raise ValueError("image: has no grain voxels; there is no surface to export")
    h = float(image.voxel_size)
    verts, faces, _, _ = measure.marching_cubes(solid, level=0.5, spacing=(h, h, h),
                                                gradient_direction="ascent")
    verts = verts.astype(np.float64) + np.asarray(image.origin, float) - 0.5 * h
    faces = faces.astype(np.int64)
    lo, hi = (np.asarray(b, float) for b in image.bounds)
    if smoothing_iterations:
        pv = _need("pyvista")
        tol = 1e-6 * h
        on_face = [(np.abs(verts[:, a] - plane) <= tol, a, plane)
                   for a in range(3) for plane in (lo[a], hi[a])]
        poly = pv.PolyData.from_regular_faces(verts, faces).smooth_taubin(
            n_iter=int(smoothing_iterations), pass_band=float(pass_band),
            normalize_coordinates=True)
        verts = np.asarray(poly.points, np.float64)
        for sel, a, plane in on_face:
            verts[sel, a] = plane
    kind = "smooth" if smoothing_iterations else "voxel"
    params = {"smoothing_iterations": int(smoothing_iterations)}
    if smoothing_iterations:
        params["pass_band"] = float(pass_band)
    return _snap_caps(SurfaceMesh(verts, faces, kind, lo, hi, params))
