"""Pore-size distribution by local thickness (no I/O).

The local thickness of a pore voxel is the diameter of the largest ball that contains it and
fits in the pore space (Hildebrand and Rüegsegger 1997; PoreSpy's ``local_thickness``). With the
Euclidean distance ``dt`` of every pore voxel to the nearest grain voxel (the ``edt`` package,
or scipy.ndimage), a
ball of radius ``r`` fits wherever ``dt >= r`` and covers the voxels closer than ``r`` to such
a centre. On a grid of radii (every voxel, or geometric above ``n_radii``), each voxel's ball
radius is rounded down to the grid (``rq``), the balls that a neighbour's ball contains are
dropped (a maximal-ball filter), and the rest are painted, each voxel keeping the largest
diameter that covers it (Numba, :mod:`._pore_kernels`). This equals sweeping the grid radii and
taking ``edt(not (dt >= r)) < r`` for each (the test's reference), at one distance transform
instead of one per radius.
Periodic axes are padded by wrapping, the others by reflection (the mirror boundary of the
flow stage), so balls see across them as the flow does.
"""

from __future__ import annotations

import math

import numpy as np

from . import _pore_kernels
from .voxelize import VoxelImage

__all__ = ["local_thickness", "pore_size_distribution"]


def _radii(r_max: float, n_radii: int) -> np.ndarray:
    """Ball radii [voxels]: every voxel up to ``n_radii``, then geometric up to ``r_max``."""
    if r_max <= n_radii:
        return np.arange(1.0, math.floor(r_max) + 1.0)
    return np.unique(np.round(np.geomspace(1.0, r_max, n_radii), 3))


def _squared_distance(mask: np.ndarray) -> np.ndarray:
    """Exact squared distance [voxels^2] of every True voxel to the nearest False one.

    The ``edt`` package (multi-threaded, 4x scipy's speed on one core) when installed, else
    scipy.ndimage; squared distances between voxel centres are integers, so both give the
    same values (rounded to them), and so the same local thickness.
    """
    try:
        import edt
    except ImportError:
        from scipy import ndimage

        d = ndimage.distance_transform_edt(mask)
        return np.rint(d * d)
    import numba

    d2 = edt.edtsq(np.ascontiguousarray(mask, dtype=np.uint8),
                   parallel=max(1, numba.get_num_threads()))
    return np.rint(d2.astype(np.float64))


def local_thickness(alpha: np.ndarray, periodic=(False, False, False),
                    n_radii: int = 24) -> np.ndarray:
    """Local thickness [voxels] of every pore voxel (0 in grains).

    Parameters
    ----------
    alpha : (nx, ny, nz) array
        Void indicator, 1 pore, 0 grain.
    periodic : 3 bools
        Periodic axes (wrapped); the others are reflected.
    n_radii : int
        Number of ball radii swept (all integer radii when the largest pore is smaller).

    Returns
    -------
    (nx, ny, nz) float32
        Ball diameter ``2 r`` of the largest swept radius covering each pore voxel; a pore
        voxel covered by no ball of radius >= 1 (a one-voxel throat) gets 1.
    """
    pore = np.asarray(alpha).astype(bool)
    if pore.ndim != 3:
        raise ValueError(f"alpha: must be 3-D, got shape {pore.shape}")
    if not pore.any():
        return np.zeros(pore.shape, np.float32)
    if pore.all():
        raise ValueError("alpha: has no grain voxel; the local thickness is unbounded")
    # pad by the largest ball radius: the image's own distance map bounds it from above
    # (outside the image counts as no grain there)
    r_bound = math.sqrt(float(_squared_distance(pore).max()))
    w = int(min(math.ceil(r_bound) + 1, max(1, min(pore.shape) // 2)))
    padded = pore
    for ax in range(3):
        width = [(0, 0)] * 3
        width[ax] = (w, w)
        padded = np.pad(padded, width, mode="wrap" if periodic[ax] else "symmetric")
    dt2 = _squared_distance(padded)
    out = np.where(padded, 1.0, 0.0).astype(np.float32)
    radii = _radii(math.sqrt(float(dt2.max())), n_radii)
    if radii.size:
        # each voxel's ball radius rounded down to the grid, r^2 <= dt^2 (0: no ball >= 1)
        idx = np.searchsorted(radii * radii, dt2, side="right") - 1
        rq = np.where(idx >= 0, radii[np.clip(idx, 0, None)], 0.0)
        centres = _pore_kernels.maximal_ball_centres(rq)
        _pore_kernels.paint_balls(out, centres, rq)
    core = tuple(slice(w, w + n) for n in pore.shape)
    return np.ascontiguousarray(out[core])


def pore_size_distribution(image: VoxelImage, n_radii: int = 24) -> dict:
    """Pore-volume-weighted local-thickness diameters [m] of an image.

    Returns ``mean_diameter_m``, ``d10_m``, ``d50_m``, ``d90_m`` (the diameters below which 10,
    50, 90 % of the pore volume lies), the histogram (``diameters_m``, ``volume_fraction``)
    and the method.
    """
    lt = local_thickness(image.alpha, image.periodic, n_radii)
    d = lt[image.alpha.astype(bool)].astype(np.float64) * image.voxel_size
    if d.size == 0:
        return {"mean_diameter_m": 0.0, "d10_m": 0.0, "d50_m": 0.0, "d90_m": 0.0,
                "diameters_m": [], "volume_fraction": [], "method": "none: no pore voxel"}
    values, counts = np.unique(d, return_counts=True)
    cum = np.cumsum(counts) / d.size
    q = {p: float(values[min(np.searchsorted(cum, p / 100.0), values.size - 1)])
         for p in (10, 50, 90)}
    return {"mean_diameter_m": float(d.mean()), "d10_m": q[10], "d50_m": q[50], "d90_m": q[90],
            "diameters_m": values.tolist(), "volume_fraction": (counts / d.size).tolist(),
            "method": f"local thickness (maximal balls on {n_radii} radii)"}
