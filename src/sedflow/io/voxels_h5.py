"""HDF5 storage of the stage 2 artifacts: the void indicator image and the mapped grains.

Both are written atomically (:func:`sedflow.io.hdf5.atomic_h5`) and carry the standard
provenance attributes (:func:`sedflow.io.hdf5.write_provenance`: ``format``, ``config``,
``seed``, code and package versions, time, host).

Voxel image schema (``format = "sedflow.voxels/1"``), group ``/voxels``
---------------------------------------------------------------------
==================  ==============  =======================================================
dataset             dtype, shape    meaning
==================  ==============  =======================================================
``alpha``           u1 (nx,ny,nz)   void indicator, 1 pore, 0 grain, ``alpha[ix, iy, iz]``;
                                    chunked (<= 64^3) and gzip-compressed
``solid_fraction``  f4 (nx,ny,nz)   sub-voxel solid fraction (optional), chunked, gzip
==================  ==============  =======================================================

Optional subgroup ``/voxels/walls`` (the exact wall fractions, :class:`~sedflow.grains.WallLinks`):
datasets ``node`` (i4/i8, flat voxel index of the pore voxel), ``direction`` (u1, D3Q19 direction
towards the wall, order of :mod:`sedflow.lbm.lattice`), ``q`` (f4, fraction of the link at the
grain surface), ``tunnel`` (u1, 1 where the link ends in a pore voxel and passes through a
grain, :mod:`sedflow.grains.walls`; absent in files written before tunnel links), all
gzip-compressed; attributes ``boundary`` (comma-separated face treatment per
axis) and ``provenance`` (JSON).

Group attributes: ``voxel_size`` [m], ``origin`` (3,) [m] (corner of voxel 0), ``shape``,
``region`` (box | interior | explicit), ``periodic`` (3,) int (x, y, z), ``mappings``
(JSON list of the mapping chain), ``image_provenance`` (JSON: method, supersample, seeds,
timing, source packing). Read with plain h5py::

    with h5py.File("image.h5") as f:
        alpha = f["voxels/alpha"][:]
        h = f["voxels"].attrs["voxel_size"]

Grains schema (``format = "sedflow.grains/1"``), group ``/grains``
------------------------------------------------------------------
``centres`` f8 (N, 3) [m], ``radii`` f8 (N,) [m], ``trig_c`` f8 (N, J), ``trig_omega`` i8
(N, J), ``trig_a`` i8 (N,), ``trig_phase`` f8 (N,) [rad]; attributes ``scale`` (3,),
``inflation``, ``trig_after_stretch``, ``lx``, ``ly`` [m], ``boundary``, ``interior_lo`` /
``interior_hi`` (absent when none), ``chain`` (JSON), ``source`` (JSON), ``seed``
(-1 for none). See :class:`sedflow.grains.mappings.Grains` for the meaning.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from .hdf5 import artifact_group, atomic_h5, open_product, store, write_provenance

VOXELS_FORMAT = "sedflow.voxels/1"
GRAINS_FORMAT = "sedflow.grains/1"


def _chunks(shape) -> tuple:
    return tuple(int(max(1, min(64, n))) for n in shape)


def save_voxels(image, path: str | Path, config: dict | None = None,
                compression_level: int = 4, walls=None) -> Path:
    """Write a :class:`~sedflow.grains.VoxelImage` to ``path`` (atomic).

    Parameters
    ----------
    image : VoxelImage
    path : path
    config : dict, optional
        Resolved configuration stored as provenance (default: the mapping chain and the
        image's provenance).
    compression_level : int
        gzip level 0..9.
    walls : WallLinks, optional
        Exact wall fractions of the image's boundary links, stored in ``/voxels/walls``.
    """
    path = Path(path)
    seed = image.provenance.get("grains_seed")
    cfg = config if config is not None else {"mappings": list(image.mappings),
                                             "voxelize": image.provenance}
    with atomic_h5(path) as f:
        g = f.create_group("voxels")
        write_provenance(g, VOXELS_FORMAT, cfg, seed)
        g.attrs["voxel_size"] = float(image.voxel_size)
        g.attrs["origin"] = np.asarray(image.origin, float)
        g.attrs["shape"] = np.asarray(image.shape, np.int64)
        g.attrs["region"] = image.region
        g.attrs["periodic"] = np.asarray(image.periodic, np.int8)
        g.attrs["mappings"] = json.dumps(list(image.mappings), default=float)
        g.attrs["image_provenance"] = json.dumps(image.provenance, default=str)
        opts = {"chunks": _chunks(image.shape), "compression": "gzip",
                "compression_opts": int(compression_level)}
        store(g, "alpha", image.alpha, **opts)
        if image.solid_fraction is not None:
            store(g, "solid_fraction", image.solid_fraction.astype(np.float32), shuffle=True,
                  **opts)
        if walls is not None:
            w = g.create_group("walls")
            for name in ("node", "direction", "q"):
                store(w, name, getattr(walls, name), compress=True)
            if walls.tunnel is not None:
                store(w, "tunnel", walls.tunnel.astype(np.uint8), compress=True)
            w.attrs["boundary"] = ",".join(walls.boundary)
            w.attrs["provenance"] = json.dumps(walls.provenance, default=str)
    return path


def load_walls(path: str | Path):
    """The :class:`~sedflow.grains.WallLinks` stored with a voxel image, or None."""
    from ..grains.walls import WallLinks

    path = Path(path)
    with open_product(path) as f:
        g = artifact_group(f, path, "voxels", VOXELS_FORMAT, "voxel image")
        if "walls" not in g:
            return None
        w = g["walls"]
        return WallLinks(node=w["node"][:], direction=w["direction"][:], q=w["q"][:],
                         shape=tuple(int(v) for v in g.attrs["shape"]),
                         boundary=tuple(str(w.attrs["boundary"]).split(",")),
                         provenance=json.loads(w.attrs["provenance"]),
                         tunnel=w["tunnel"][:].astype(bool) if "tunnel" in w else None)


def load_voxels(path: str | Path):
    """Read a voxel image written by :func:`save_voxels`."""
    from ..grains.voxelize import VoxelImage

    path = Path(path)
    with open_product(path) as f:
        g = artifact_group(f, path, "voxels", VOXELS_FORMAT, "voxel image")
        a = g.attrs
        sf = g["solid_fraction"][:] if "solid_fraction" in g else None
        return VoxelImage(
            alpha=g["alpha"][:], voxel_size=float(a["voxel_size"]),
            origin=tuple(float(v) for v in a["origin"]), region=str(a["region"]),
            periodic=tuple(bool(v) for v in a["periodic"]),
            mappings=tuple(json.loads(a["mappings"])),
            provenance=json.loads(a["image_provenance"]), solid_fraction=sf)


def save_grains(grains, path: str | Path, config: dict | None = None) -> Path:
    """Write a :class:`~sedflow.grains.Grains` to ``path`` (atomic)."""
    path = Path(path)
    with atomic_h5(path) as f:
        g = f.create_group("grains")
        write_provenance(g, GRAINS_FORMAT,
                         config if config is not None else {"mappings": list(grains.chain)},
                         grains.seed)
        big = grains.n_grains > 1000
        for name in ("centres", "radii", "trig_c", "trig_phase"):
            store(g, name, np.asarray(getattr(grains, name), np.float64), big)
        store(g, "trig_omega", np.asarray(grains.trig_omega, np.int64), big)
        store(g, "trig_a", np.asarray(grains.trig_a, np.int64), big)
        g.attrs["scale"] = np.asarray(grains.scale, float)
        g.attrs["inflation"] = float(grains.inflation)
        g.attrs["trig_after_stretch"] = bool(grains.trig_after_stretch)
        g.attrs["lx"] = float(grains.lx)
        g.attrs["ly"] = float(grains.ly)
        g.attrs["boundary"] = grains.boundary
        if grains.interior_lo is not None:
            g.attrs["interior_lo"] = np.asarray(grains.interior_lo, float)
            g.attrs["interior_hi"] = np.asarray(grains.interior_hi, float)
        g.attrs["chain"] = json.dumps(list(grains.chain), default=float)
        g.attrs["source"] = json.dumps(grains.source, default=str)
        g.attrs["grains_seed"] = -1 if grains.seed is None else int(grains.seed)
        g.attrs["n_crystals"] = int(grains.n_crystals)
    return path


def load_grains(path: str | Path):
    """Read grains written by :func:`save_grains`."""
    from ..grains.mappings import Grains

    path = Path(path)
    with open_product(path) as f:
        g = artifact_group(f, path, "grains", GRAINS_FORMAT, "grains file")
        a = g.attrs
        seed = int(a["grains_seed"])
        return Grains(
            centres=g["centres"][:], radii=g["radii"][:], scale=np.asarray(a["scale"], float),
            inflation=float(a["inflation"]), trig_c=g["trig_c"][:],
            trig_omega=g["trig_omega"][:], trig_a=g["trig_a"][:],
            trig_phase=g["trig_phase"][:], trig_after_stretch=bool(a["trig_after_stretch"]),
            lx=float(a["lx"]), ly=float(a["ly"]), boundary=str(a["boundary"]),
            interior_lo=tuple(float(v) for v in a["interior_lo"]) if "interior_lo" in a
            else None,
            interior_hi=tuple(float(v) for v in a["interior_hi"]) if "interior_hi" in a
            else None,
            chain=tuple(json.loads(a["chain"])), seed=None if seed < 0 else seed,
            source=json.loads(a["source"]), n_crystals=int(a.get("n_crystals", 0)))
