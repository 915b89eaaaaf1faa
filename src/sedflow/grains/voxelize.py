"""The void indicator alpha(x) (Pilotti 1998, eq. 8) on a regular grid: ``void_indicator``.

Convention: ``alpha[ix, iy, iz]`` (uint8) is 1 in the pores and 0 in the grains; voxel
``(ix, iy, iz)`` is the cube ``origin + [i, i + 1) * voxel_size`` with its centre at
``origin + (i + 1/2) * voxel_size`` [m].

Classification: by the voxel centre (``supersample=1``), or by partial volume with
``supersample**3`` sub-voxel centres, the voxel being grain when more than half of them are in
a grain (ties broken by the voxel centre; ``supersample`` 2 or 4); the solid fraction field
(float32) is returned on request.

Work is per grain over its bounding box (:mod:`._voxel_kernels`), parallel over x slabs of the
image so that no two threads write the same voxel. Periodic boxes: each grain is painted at
its lateral images (shifts of ``-L, 0, +L``), so a grain crossing a face appears on both
sides; an axis of the image is *periodic* when the box is and the region spans the whole
period (the voxel size must then divide the period exactly). z is never periodic.
"""

from __future__ import annotations

import dataclasses
import math
import time

import numba
import numpy as np

from .._repr import html_table, text_line
from .._threads import run_blocks
from . import _voxel_kernels as _k
from .mappings import Grains

REGION_NAMES = ("box", "interior")
SUPERSAMPLE = (1, 2, 4)


@dataclasses.dataclass(frozen=True, eq=False)
class VoxelImage:
    """Void indicator on a regular grid.

    Attributes
    ----------
    alpha : (nx, ny, nz) uint8
        1 in the pores, 0 in the grains, indexed ``alpha[ix, iy, iz]``.
    voxel_size : float
        Edge of the cubic voxels [m].
    origin : tuple of 3 float
        Corner of voxel ``(0, 0, 0)`` [m] (in the mapped coordinates of the grains).
    region : str
        ``"box"``, ``"interior"`` or ``"explicit"`` (how the bounds were chosen).
    periodic : tuple of 3 bool
        Axes along which the image is periodic (x, y only; z never).
    mappings : tuple of dict
        The mapping chain of the grains.
    provenance : dict
        How the image was made (method, supersample, seeds, timing, grain source).
    solid_fraction : (nx, ny, nz) float32 or None
        Sub-voxel solid fraction, when requested.
    """

    alpha: np.ndarray
    voxel_size: float
    origin: tuple
    region: str
    periodic: tuple
    mappings: tuple = ()
    provenance: dict = dataclasses.field(default_factory=dict)
    solid_fraction: np.ndarray | None = None

    def __post_init__(self):
        a = self.alpha
        if not isinstance(a, np.ndarray) or a.dtype != np.uint8 or a.ndim != 3:
            raise ValueError(f"VoxelImage.alpha: must be a 3-D uint8 array, got "
                             f"{getattr(a, 'dtype', type(a))} with ndim {getattr(a, 'ndim', '?')}")
        if not (self.voxel_size > 0 and math.isfinite(self.voxel_size)):
            raise ValueError(f"VoxelImage.voxel_size: {self.voxel_size!r} must be > 0 [m]")
        if len(self.periodic) != 3 or bool(self.periodic[2]):
            raise ValueError(f"VoxelImage.periodic: {self.periodic!r} must be 3 flags with z "
                             "False")

    @property
    def shape(self) -> tuple:
        return tuple(int(v) for v in self.alpha.shape)

    @property
    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """``(lo, hi)`` [m] of the imaged box."""
        lo = np.asarray(self.origin, float)
        return lo, lo + np.asarray(self.shape) * self.voxel_size

    def coordinates(self, axis: int) -> np.ndarray:
        """Voxel-centre coordinates [m] along ``axis`` (0, 1, 2)."""
        return self.origin[axis] + (np.arange(self.shape[axis]) + 0.5) * self.voxel_size

    def _rows(self) -> list[tuple[str, str]]:
        nx, ny, nz = self.shape
        per = " ".join("xyz"[a] for a in range(3) if self.periodic[a]) or "none"
        return [("voxels", f"{nx} x {ny} x {nz}"), ("voxel size", f"{self.voxel_size:.4g} m"),
                ("porosity", f"{self.porosity():.4f}"), ("region", str(self.region)),
                ("periodic", per)]

    def __repr__(self) -> str:
        return text_line("VoxelImage", self._rows())

    def _repr_html_(self) -> str:
        return html_table("VoxelImage", self._rows())

    def porosity(self) -> float:
        """Voxel porosity: fraction of pore voxels."""
        return float(np.count_nonzero(self.alpha)) / self.alpha.size


def _resolve_region(grains: Grains, region):
    if isinstance(region, str):
        if region == "box":
            return "box", np.zeros(3), np.array([grains.lx, grains.ly, grains.top()])
        if region == "interior":
            if grains.interior_lo is None:
                raise ValueError(
                    "region: 'interior' is not available: the packing is too thin for the "
                    "default margins (see Packing.interior); give explicit bounds ((x0, y0, z0),"
                    " (x1, y1, z1)) in metres")
            return "interior", np.asarray(grains.interior_lo), np.asarray(grains.interior_hi)
        raise ValueError(f"region: {region!r} is not one of {', '.join(REGION_NAMES)} or "
                         "explicit bounds ((x0, y0, z0), (x1, y1, z1)) [m]")
    if hasattr(region, "lo") and hasattr(region, "hi"):
        lo, hi = region.lo, region.hi
    else:
        try:
            lo, hi = region
        except (TypeError, ValueError):
            raise ValueError(f"region: {region!r} must be 'box', 'interior' or "
                             "((x0, y0, z0), (x1, y1, z1)) [m]") from None
    lo = np.asarray(lo, float).reshape(-1)
    hi = np.asarray(hi, float).reshape(-1)
    if lo.shape != (3,) or hi.shape != (3,) or not np.all(np.isfinite(lo) & np.isfinite(hi)) \
            or np.any(hi <= lo):
        raise ValueError(f"region: bounds {region!r} must be two finite 3-vectors with hi > lo")
    return "explicit", lo, hi


def _snap_to_periods(h0: float, periods: list[float]) -> float:
    """The voxel size nearest ``h0`` that divides every periodic side exactly.

    With one periodic side, ``side / round(side / h0)``; with two, the voxel counts must also
    be in the sides' ratio, so counts within -20/+25 % of ``side / h0`` are searched for one
    whose partner count is an integer (to 1e-6).
    """
    if not periods:
        return h0
    first = periods[0]
    n0 = max(1, round(first / h0))
    if len(periods) == 1:
        return first / n0
    ratio = periods[1] / first
    lo, hi = max(1, math.floor(0.8 * first / h0)), max(1, math.ceil(1.25 * first / h0))
    for n in sorted(range(lo, hi + 1), key=lambda k: abs(k - first / h0)):
        m = ratio * n
        if abs(m - round(m)) <= 1e-6 * m:
            return first / n
    raise ValueError(
        f"voxels_per_radius: no voxel size near {h0:.6g} m divides both periodic box sides "
        f"({periods[0]:.6g} m and {periods[1]:.6g} m; cubic voxels need their ratio to be a "
        "ratio of voxel counts): make the sides commensurate (e.g. 10 and 15 median radii), "
        "or give voxels.voxel_size with a region that is not the whole period")


def _grid(grains, kind, lo, hi, voxel_size, voxels_per_radius):
    """Voxel size, image shape and periodic flags for the region."""
    if (voxel_size is None) == (voxels_per_radius is None):
        raise ValueError("void_indicator: give exactly one of voxel_size [m] and "
                         f"voxels_per_radius (got {voxel_size!r}, {voxels_per_radius!r})")
    period = (grains.lx, grains.ly)
    tol = 1e-9
    periodic = [grains.periodic and abs(lo[a]) <= tol * period[a]
                and abs(hi[a] - period[a]) <= tol * period[a] for a in (0, 1)] + [False]
    if voxel_size is not None:
        if not (isinstance(voxel_size, (int, float)) and voxel_size > 0):
            raise ValueError(f"voxel_size: {voxel_size!r} must be a positive length [m]")
        h = float(voxel_size)
    else:
        if not (isinstance(voxels_per_radius, (int, float)) and voxels_per_radius > 0):
            raise ValueError(f"voxels_per_radius: {voxels_per_radius!r} must be > 0")
        h = _snap_to_periods(grains.median_radius() / float(voxels_per_radius),
                             [period[a] for a in (0, 1) if periodic[a]])
    shape = []
    for a in range(3):
        ext = hi[a] - lo[a]
        if periodic[a]:
            n = round(ext / h)
            if n < 1 or abs(n * h - ext) > 1e-6 * h:
                raise ValueError(
                    f"voxel_size: {h:.6g} m does not divide the periodic box side "
                    f"{ext:.6g} m ({ext / h:.4f} voxels); use {ext / max(1, round(ext / h)):.9g}"
                    " m, or a region that is not the whole period")
        elif kind == "box" and a == 2:
            n = math.ceil(ext / h - 1e-9)
        else:
            n = math.floor(ext / h + 1e-9)
        if n < 1:
            raise ValueError(f"voxel_size: {h:.4g} m is larger than the region ({ext:.4g} m "
                             f"along axis {'xyz'[a]})")
        shape.append(int(n))
    return h, tuple(shape), tuple(bool(p) for p in periodic)


def _images(grains, lo, h, shape):
    """Grain images (periodic shifts) whose bounding box meets the image."""
    e = grains.extents()
    c = grains.centres
    shifts_x = (-grains.lx, 0.0, grains.lx) if grains.periodic else (0.0,)
    shifts_y = (-grains.ly, 0.0, grains.ly) if grains.periodic else (0.0,)
    hi = lo + np.asarray(shape) * h
    cs, gs = [], []
    g_all = np.arange(grains.n_grains)
    zok = (c[:, 2] + e[:, 2] > lo[2]) & (c[:, 2] - e[:, 2] < hi[2])
    for sx in shifts_x:
        xok = zok & (c[:, 0] + sx + e[:, 0] > lo[0]) & (c[:, 0] + sx - e[:, 0] < hi[0])
        for sy in shifts_y:
            ok = xok & (c[:, 1] + sy + e[:, 1] > lo[1]) & (c[:, 1] + sy - e[:, 1] < hi[1])
            cc = c[ok].copy()
            cc[:, 0] += sx
            cc[:, 1] += sy
            cs.append(cc)
            gs.append(g_all[ok])
    img_c = np.ascontiguousarray(np.concatenate(cs)) if cs else np.zeros((0, 3))
    img_g = np.concatenate(gs).astype(np.int64) if gs else np.zeros(0, np.int64)
    return img_c, img_g, e


def _slabs(img_c, img_g, ext, lo, h, nx, n_slabs):
    """CSR lists of the images reaching into each x slab."""
    edges = np.linspace(0, nx, n_slabs + 1).round().astype(np.int64)
    edges = np.unique(edges)
    n_slabs = edges.shape[0] - 1
    ex = ext[img_g, 0]
    i0 = np.clip(np.floor((img_c[:, 0] - ex - lo[0]) / h).astype(np.int64), 0, nx - 1)
    i1 = np.clip(np.floor((img_c[:, 0] + ex - lo[0]) / h).astype(np.int64), 0, nx - 1)
    s0 = np.searchsorted(edges, i0, side="right") - 1
    s1 = np.searchsorted(edges, i1, side="right") - 1
    cnt = s1 - s0 + 1
    img = np.repeat(np.arange(img_c.shape[0], dtype=np.int64), cnt)
    start = np.repeat(np.cumsum(cnt) - cnt, cnt)
    slab = np.repeat(s0, cnt) + (np.arange(img.shape[0]) - start)
    order = np.argsort(slab, kind="stable")
    ptr = np.zeros(n_slabs + 1, np.int64)
    np.cumsum(np.bincount(slab, minlength=n_slabs), out=ptr[1:])
    return edges, ptr, img[order]


def void_indicator(grains: Grains, voxel_size: float | None = None,
                   voxels_per_radius: float | None = None, region="box", supersample: int = 1,
                   return_solid_fraction: bool = False) -> VoxelImage:
    """Resample the grains onto a regular grid: ``alpha = 1`` in pores, 0 in grains (eq. 8).

    Parameters
    ----------
    grains : Grains
        Output of :func:`~sedflow.grains.map_grains`.
    voxel_size : float, optional
        Voxel edge [m]. Exactly one of ``voxel_size`` and ``voxels_per_radius``.
    voxels_per_radius : float, optional
        Voxels per median radius ``R50`` of the settled spheres (before the mappings). For a
        periodic region the voxel size is then adjusted to divide the period.
    region : "box", "interior" or ((x0, y0, z0), (x1, y1, z1))
        ``"box"``: the whole lateral box from the floor to the highest grain point;
        ``"interior"``: the packing's interior (:meth:`Packing.interior`: away from floor,
        free top and walls by five median diameters), mapped; or explicit bounds [m] in the
        mapped coordinates (a ``Region`` works too). Along an axis that is not periodic the
        image holds the whole voxels inside the bounds (``"box"``: it covers the top).
    supersample : {1, 2, 4}
        1: classify by the voxel centre; 2 or 4: by the fraction of ``supersample**3``
        sub-voxel centres in grains: grain above 1/2, and at exactly 1/2 when the voxel
        centre is in a grain.
    return_solid_fraction : bool
        Also return the solid fraction field (float32, ``1 - alpha`` when ``supersample=1``).

    Returns
    -------
    VoxelImage
    """
    if not isinstance(grains, Grains):
        raise ValueError(f"void_indicator: grains must be a Grains (from map_grains), got "
                         f"{type(grains).__name__}")
    if supersample not in SUPERSAMPLE:
        raise ValueError(f"supersample: {supersample!r} is not one of 1, 2, 4")
    t0 = time.perf_counter()
    kind, lo, hi = _resolve_region(grains, region)
    h, shape, periodic = _grid(grains, kind, lo, hi, voxel_size, voxels_per_radius)
    nx, ny, nz = shape
    for a in (0, 1):
        if grains.periodic and 2.0 * grains.extents()[:, a].max(initial=0.0) >= \
                (grains.lx, grains.ly)[a]:
            raise ValueError("void_indicator: a grain is wider than the periodic box; the "
                             "periodic images would overlap themselves")
    img_c, img_g, ext = _images(grains, lo, h, shape)
    s_lo, s_hi = grains.shape_bounds()
    radius = grains.inflation * grains.radii
    nthreads = numba.get_num_threads()
    alpha = np.ones(shape, dtype=np.uint8)
    count = None
    tc = np.ascontiguousarray(grains.trig_c, dtype=np.float64)
    to = np.ascontiguousarray(grains.trig_omega, dtype=np.float64)
    ta = np.ascontiguousarray(grains.trig_a, dtype=np.int64)
    tp = np.ascontiguousarray(grains.trig_phase, dtype=np.float64)
    scale = np.ascontiguousarray(grains.scale, dtype=np.float64)
    if supersample == 1:
        n_slabs = min(nx, 8 * nthreads)
        edges, ptr, lst = _slabs(img_c, img_g, ext, lo, h, nx, n_slabs)
        run_blocks(_k.paint_centres, len(edges) - 1, alpha, edges, ptr, lst, img_c, img_g,
                   radius, s_lo, s_hi, lo, h, scale, grains.has_trig,
                   grains.trig_after_stretch, tc, to, ta, tp)
    else:
        # the slab bit masks (8 bytes per voxel) stay below ~64 MB each
        thick = max(1, min(math.ceil(nx / (4 * nthreads)), (64 << 20) // (8 * ny * nz)))
        n_slabs = max(1, math.ceil(nx / thick))
        edges, ptr, lst = _slabs(img_c, img_g, ext, lo, h, nx, n_slabs)
        count = np.zeros(shape, dtype=np.uint8)
        _k.paint_supersampled(alpha, count, supersample, edges, ptr, lst, img_c, img_g, radius,
                              s_lo, s_hi, lo, h, scale, grains.has_trig,
                              grains.trig_after_stretch, tc, to, ta, tp)
    solid = None
    if return_solid_fraction:
        if count is None:
            solid = (1 - alpha).astype(np.float32)
        else:
            solid = count.astype(np.float32) / np.float32(supersample**3)
    prov = {
        "method": "centre" if supersample == 1 else "partial_volume",
        "supersample": int(supersample),
        "voxels_per_radius": grains.median_radius() / h,
        "median_radius_m": grains.median_radius(),
        "requested_bounds": [list(map(float, lo)), list(map(float, hi))],
        "grains_seed": grains.seed,
        "n_grains": grains.n_grains,
        "n_crystals": int(grains.n_crystals),
        "n_images_painted": int(img_c.shape[0]),
        "seconds": time.perf_counter() - t0,
        "threads": int(nthreads),
        "source": grains.source,
    }
    return VoxelImage(alpha=alpha, voxel_size=h, origin=tuple(float(v) for v in lo),
                      region=kind, periodic=periodic, mappings=grains.chain, provenance=prov,
                      solid_fraction=solid)
