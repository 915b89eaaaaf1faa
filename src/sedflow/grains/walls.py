"""Exact wall distances of the voxel image: ``wall_distances(grains, image) -> WallLinks``.

For every *boundary link* of the image -- a D3Q19 link from a pore voxel centre ``x`` to a
grain voxel centre ``x + h c_d`` -- the fraction ``q`` in (0, 1] of the link at which it meets
the analytic grain surface (ray-sphere, ray-ellipsoid exactly; trigonometric grains by bracketed
bisection, :mod:`._wall_kernels`). The image and the links use one rule: a voxel is grain iff its
centre is inside a grain (``supersample=1``), so every link that ends in a grain voxel enters a
grain on the way and ``q`` exists.

*Tunnel links* join two pore voxel centres through a grain: a cap thinner than the link, or the
neck of a contact, passes between the two centres (17,078 links on the mixture D plug at 4
voxels per R50, 0.8 % of its 2.1 M boundary links; about as many at 3 and 8 voxels per R50:
they sit at the contacts). The image alone streams them as open; they are listed too
(``tunnel=True``), from both ends, with the ``q`` of their first grain entry, so that the solver
closes the lattice line and applies the wall rule on the exact surface.

The lattice-Boltzmann solver (:func:`sedflow.lbm.permeability` with ``walls=``) uses ``q`` for
interpolated bounce-back; it receives the plain arrays ``node``, ``direction``, ``q`` and the face
treatment ``boundary`` and imports nothing from this stage.
"""

from __future__ import annotations

import dataclasses
import time

import numba
import numpy as np

from .._threads import run_blocks
from . import _wall_kernels as _k
from .mappings import Grains
from .voxelize import VoxelImage, _images, _slabs

BOUNDARY_KINDS = ("periodic", "mirror", "walls")


@dataclasses.dataclass(frozen=True, eq=False)
class WallLinks:
    """Wall fractions of the boundary links of one voxel image.

    Attributes
    ----------
    node : (L,) int32 or int64
        Flat C-order index ``(ix * ny + iy) * nz + iz`` of the pore voxel where the link starts.
    direction : (L,) uint8
        D3Q19 direction ``d`` (1..18, order of :mod:`sedflow.lbm.lattice`): the link runs from
        the voxel centre along ``c_d`` to a grain voxel centre. Sorted by ``node``, then ``d``.
    q : (L,) float32
        Fraction of the link (0 < q <= 1) at which it meets the grain surface.
    shape : tuple of 3 int
        Shape of the image the links belong to.
    boundary : tuple of 3 str
        Treatment of the image faces used for links that leave the image along each axis
        (``periodic``, ``mirror`` or ``walls``, as in :func:`sedflow.lbm.permeability`).
    provenance : dict
        How the links were computed (method, tolerances, timing).
    tunnel : (L,) bool or None
        True where the link ends in a *pore* voxel and enters a grain on the way (a tunnel
        link, listed from both ends). None: no tunnel links were computed (links made with
        ``tunnels=False`` or read from a file written before they existed).
    """

    node: np.ndarray
    direction: np.ndarray
    q: np.ndarray
    shape: tuple
    boundary: tuple
    provenance: dict = dataclasses.field(default_factory=dict)
    tunnel: np.ndarray | None = None

    def __post_init__(self):
        n = len(self.node)
        if len(self.direction) != n or len(self.q) != n or (
                self.tunnel is not None and len(self.tunnel) != n):
            raise ValueError(f"WallLinks: node, direction, q and tunnel must have one length, "
                             f"got {n}, {len(self.direction)}, {len(self.q)}, "
                             f"{None if self.tunnel is None else len(self.tunnel)}")
        if tuple(self.boundary) != tuple(b for b in self.boundary if b in BOUNDARY_KINDS) \
                or len(self.boundary) != 3:
            raise ValueError(f"WallLinks.boundary: {self.boundary!r} must be 3 of "
                             f"{BOUNDARY_KINDS}")

    @property
    def n_links(self) -> int:
        return int(len(self.node))

    def __repr__(self) -> str:
        from .._repr import text_line

        return text_line("WallLinks", [("links", f"{self.n_links:,}"),
                                       ("image", " x ".join(map(str, self.shape))),
                                       ("boundary", "/".join(self.boundary))])

    @property
    def n_tunnel(self) -> int:
        """Tunnel links (both ends counted)."""
        return 0 if self.tunnel is None else int(np.count_nonzero(self.tunnel))

    @property
    def bytes_per_link(self) -> int:
        """Bytes of one stored link (node index + direction + q)."""
        return self.node.itemsize + self.direction.itemsize + self.q.itemsize

    def summary(self) -> dict:
        """Counts and the distribution of q (for ``pipeline info`` and the run summary)."""
        q = self.q.astype(np.float64)
        n_pore = self.provenance.get("n_pore_voxels", 0)
        return {
            "n_links": self.n_links,
            "n_tunnel_links": self.n_tunnel,
            "links_per_pore_voxel": self.n_links / n_pore if n_pore else 0.0,
            "bytes_per_link": self.bytes_per_link,
            "extra_bytes_per_pore_voxel": self.n_links * self.bytes_per_link / n_pore
            if n_pore else 0.0,
            "q_min": float(q.min()) if q.size else float("nan"),
            "q_mean": float(q.mean()) if q.size else float("nan"),
            "q_max": float(q.max()) if q.size else float("nan"),
            "boundary": list(self.boundary),
        }


def _boundary_kinds(image: VoxelImage, boundary) -> tuple:
    if boundary is None:
        return tuple("periodic" if p else "mirror" for p in image.periodic)
    b = tuple(boundary)
    if len(b) != 3 or any(k not in BOUNDARY_KINDS for k in b):
        raise ValueError(f"wall_distances: boundary={boundary!r} must be 3 of {BOUNDARY_KINDS}")
    for a in range(3):
        if b[a] == "periodic" and not image.periodic[a]:
            raise ValueError(f"wall_distances: boundary[{'xyz'[a]!r}]='periodic' but the image is "
                             "not periodic along that axis (it does not span the box period)")
    return b


def boundary_links(alpha: np.ndarray, boundary: tuple) -> tuple[np.ndarray, np.ndarray]:
    """The boundary links of a void indicator: ``(node, direction)`` sorted by node then
    direction (no grains needed; the same links the flow solver bounces back)."""
    from ..lbm.lattice import C

    a = np.ascontiguousarray(alpha, dtype=np.uint8)
    kind = np.array([BOUNDARY_KINDS.index(b) for b in boundary], dtype=np.int64)
    offsets = np.zeros(a.shape[0] + 1, dtype=np.int64)
    itype = np.int32 if a.size < 2**31 else np.int64
    _k.scan_links(a, C, kind, offsets, np.empty(0, itype), np.empty(0, np.uint8), False)
    np.cumsum(offsets, out=offsets)
    node = np.empty(int(offsets[-1]), dtype=itype)
    direction = np.empty(int(offsets[-1]), dtype=np.uint8)
    _k.scan_links(a, C, kind, offsets, node, direction, True)
    return node, direction


def wall_distances(grains: Grains, image: VoxelImage, boundary=None,
                   tunnels: bool = True) -> WallLinks:
    """Fraction of every boundary link of ``image`` at which it meets the exact grain surface.

    Parameters
    ----------
    grains : Grains
        The analytic grains the image was painted from (:func:`~sedflow.grains.map_grains`).
    image : VoxelImage
        Made from ``grains`` by :func:`~sedflow.grains.void_indicator` with ``supersample=1``
        (classification by the voxel centre, the rule the links use).
    boundary : 3 of "periodic", "mirror", "walls", optional
        Treatment of the image faces by the flow solver. Default: ``periodic`` along the axes
        where the image is periodic, ``mirror`` elsewhere (the pipeline's flow default).
    tunnels : bool
        Also list the tunnel links (module docstring), flagged in ``WallLinks.tunnel``. Links
        that leave the image along a mirror or walls axis are not tested.

    Returns
    -------
    WallLinks
        ``q`` per link (float32); ``provenance["unresolved"]`` counts links whose grain entry
        was not found (set to 1/2; zero for a consistent image and grains).
    """
    if not isinstance(grains, Grains):
        raise ValueError(f"wall_distances: grains must be a Grains, got {type(grains).__name__}")
    if not isinstance(image, VoxelImage):
        raise ValueError(f"wall_distances: image must be a VoxelImage, got "
                         f"{type(image).__name__}")
    if image.provenance.get("supersample", 1) != 1:
        raise ValueError("wall_distances: the image was classified with supersample="
                         f"{image.provenance.get('supersample')}; exact wall distances need the "
                         "voxel-centre rule (supersample=1), so that image and links agree")
    t0 = time.perf_counter()
    bnd = _boundary_kinds(image, boundary)
    from ..lbm.lattice import C

    alpha = np.ascontiguousarray(image.alpha)
    shape = np.asarray(alpha.shape, dtype=np.int64)
    kind = np.array([BOUNDARY_KINDS.index(b) for b in bnd], dtype=np.int64)
    h = float(image.voxel_size)
    lo = np.asarray(image.origin, dtype=np.float64)
    # grain images within one voxel of the image (links reach half a voxel past its faces)
    img_c, img_g, ext = _images(grains, lo - h, h, tuple(s + 2 for s in alpha.shape))
    n_slabs = min(alpha.shape[0], 8 * numba.get_num_threads())
    edges, sptr, lst = _slabs(img_c, img_g, ext + h, lo, h, alpha.shape[0], n_slabs)
    s_lo, s_hi = grains.shape_bounds()
    shape_args = (np.ascontiguousarray(grains.scale, dtype=np.float64), grains.has_trig,
                  grains.trig_after_stretch,
                  np.ascontiguousarray(grains.trig_c, dtype=np.float64),
                  np.ascontiguousarray(grains.trig_omega, dtype=np.float64),
                  np.ascontiguousarray(grains.trig_a, dtype=np.int64),
                  np.ascontiguousarray(grains.trig_phase, dtype=np.float64))
    grain_args = (edges, sptr, lst, img_c, img_g, grains.inflation * grains.radii, s_lo, s_hi,
                  lo, h, *shape_args)
    node, direction = boundary_links(alpha, bnd)
    tunnel = np.zeros(len(node), dtype=bool)
    if tunnels:
        tn, td = _tunnel_links(alpha, kind, grain_args)
        node, direction, tunnel = _merge_links(node, direction, tn, td, node.dtype)
    # links ending beyond a walls face meet the wall at t = 1/2 unless a grain comes first
    qlink = np.full(len(node), 2.0)
    if "walls" in bnd and len(node):
        idx = np.stack(np.unravel_index(node.astype(np.int64), alpha.shape))
        tgt = idx + C[direction.astype(np.int64)].T
        out = np.zeros(len(node), dtype=bool)
        for a in range(3):
            if bnd[a] == "walls":
                out |= (tgt[a] < 0) | (tgt[a] >= alpha.shape[a])
        qlink[out] = 0.5
    ptr = np.zeros(alpha.size + 1, dtype=np.int64)
    np.cumsum(np.bincount(node, minlength=alpha.size), out=ptr[1:])
    run_blocks(_k.wall_fractions, len(edges) - 1, qlink, direction, ptr, shape, C, kind,
               *grain_args)
    unresolved = int(np.count_nonzero(qlink > 1.0))
    qlink[qlink > 1.0] = 0.5
    np.maximum(qlink, 1e-7, out=qlink)
    prov = {
        "method": "ray-sphere/ray-ellipsoid exact" if not grains.has_trig else
                  f"trigonometric: {_k.TRIG_SAMPLES} samples per half link + bisection",
        "n_pore_voxels": int(np.count_nonzero(alpha)),
        "unresolved": unresolved,
        "n_tunnel_links": int(np.count_nonzero(tunnel)),
        "seconds": time.perf_counter() - t0,
        "voxel_size": h,
    }
    return WallLinks(node=node, direction=direction, q=qlink.astype(np.float32),
                     shape=tuple(int(s) for s in alpha.shape), boundary=bnd, provenance=prov,
                     tunnel=tunnel if tunnels else None)


def _tunnel_links(alpha: np.ndarray, kind: np.ndarray, grain_args: tuple) -> tuple:
    """``(node, direction)`` of the tunnel links: pore-to-pore links whose segment enters a
    grain (:func:`._wall_kernels.tunnel_mask`), closed under reversal (a link and its partner
    from the other end are both tunnel links, so that the solver cuts the lattice line in both
    directions and mass is conserved)."""
    from ..lbm.lattice import OPP, C

    mask = np.zeros(alpha.shape, dtype=np.uint32)
    run_blocks(_k.tunnel_mask, len(grain_args[0]) - 1, alpha, mask, C, kind, *grain_args)
    flat = mask.reshape(-1)
    hit = np.flatnonzero(flat)
    nodes, dirs = [], []
    for d in range(1, 19):
        v = hit[(flat[hit] >> np.uint32(d)) & np.uint32(1) == 1]
        if v.size == 0:
            continue
        idx = np.stack(np.unravel_index(v, alpha.shape)) + C[d][:, None]
        partner = np.ravel_multi_index(tuple(idx % np.array(alpha.shape)[:, None]), alpha.shape)
        nodes += [v, partner]
        dirs += [np.full(v.size, d), np.full(v.size, OPP[d])]
    if not nodes:
        return np.zeros(0, np.int64), np.zeros(0, np.int64)
    key = np.unique(np.concatenate(nodes).astype(np.int64) * 19 + np.concatenate(dirs))
    return key // 19, key % 19


def _merge_links(node, direction, tn, td, itype) -> tuple:
    """Boundary and tunnel links in one list sorted by node, then direction; the tunnel flag."""
    key = np.concatenate([node.astype(np.int64) * 19 + direction, tn * 19 + td])
    flag = np.concatenate([np.zeros(len(node), bool), np.ones(len(tn), bool)])
    order = np.argsort(key, kind="stable")
    key, flag = key[order], flag[order]
    return (key // 19).astype(itype), (key % 19).astype(np.uint8), flag
