"""LBPM: raw uint8 labels and the ``Domain`` block of its input database."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from ._common import (
    _check_image,
    _check_labels,
    _fmt,
    _paths,
    _raw_bytes,
    _write_bytes,
    _write_text,
    labelled,
)


def export_lbpm(image, path, pore_value: int = 1, solid_value: int = 0,
                nproc=(1, 1, 1), bc: int = 0, mirror: bool = True) -> list[Path]:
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
    mirror : bool
        Write every axis that is not periodic in the sedflow image as the image followed by
        its reflection (twice the voxels along it), so that LBPM's periodic ``BC = 0`` solves
        exactly sedflow's mirror problem (the same k); ``False`` writes the image as it is,
        and LBPM then wraps those axes, a different problem. ``N`` and ``nproc`` refer to the
        written (mirrored) array. Only with ``bc = 0``: LBPM's pressure/velocity boundaries
        (``bc`` 3, 4, ...) act on the plain image's z faces.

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
    mirrored = [ax for ax in range(3) if mirror and bc == 0 and not image.periodic[ax]]
    for ax in mirrored:  # the image and its reflection: LBPM's periodic wrap = sedflow's mirror
        alpha = np.concatenate([alpha, np.flip(alpha, axis=ax)], axis=ax)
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
        + (f"// mirrored along {', '.join('xyz'[a] for a in mirrored)}: the image then its "
           "reflection, so BC = 0 (periodic) solves sedflow's mirror boundary (same k)\n"
           if mirrored else "") +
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
