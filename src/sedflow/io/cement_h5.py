"""HDF5 storage of the cement crystals (:class:`sedflow.cement.Cement`), written atomically.

Group ``/cement`` (format ``sedflow.cement/1``): dataset ``centres`` (f8 (N, 3) [m], the order
the crystals stuck, nucleation sites first); attributes ``radius`` [m], ``n_sites``, ``slab``
(z0, z1) [m], ``pore_volume`` [m^3], ``sticking_probability``, ``nucleation_density``
[1/m^2] (-1: none), ``stats`` (JSON), and the provenance of every product (format, config,
seed, versions)::

    with h5py.File("cement-....h5") as f:
        centres = f["cement/centres"][:]
        a = f["cement"].attrs["radius"]
"""

from __future__ import annotations

import json
from pathlib import Path

from .hdf5 import artifact_group, atomic_h5, open_product, store, write_provenance

CEMENT_FORMAT = "sedflow.cement/1"


def save_cement(cement, path: str | Path, config: dict | None = None) -> Path:
    """Write ``cement`` to ``path`` (atomic), with ``config`` as provenance."""
    path = Path(path)
    with atomic_h5(path) as f:
        g = f.create_group("cement")
        write_provenance(g, CEMENT_FORMAT, config, cement.seed)
        store(g, "centres", cement.centres, cement.n_crystals > 1000)
        g.attrs["radius"] = float(cement.radius)
        g.attrs["n_sites"] = int(cement.n_sites)
        g.attrs["slab"] = [float(v) for v in cement.slab]
        g.attrs["pore_volume"] = float(cement.pore_volume)
        g.attrs["sticking_probability"] = float(cement.sticking_probability)
        g.attrs["nucleation_density"] = -1.0 if cement.nucleation_density is None \
            else float(cement.nucleation_density)
        g.attrs["stats"] = json.dumps(cement.stats, default=float)
    return path


def load_cement(path: str | Path):
    """Read the crystals written by :func:`save_cement`."""
    from ..cement import Cement

    path = Path(path)
    with open_product(path) as f:
        g = artifact_group(f, path, "cement", CEMENT_FORMAT, "cement file")
        a = g.attrs
        nd = float(a["nucleation_density"])
        return Cement(centres=g["centres"][:], radius=float(a["radius"]),
                      n_sites=int(a["n_sites"]), slab=tuple(float(v) for v in a["slab"]),
                      pore_volume=float(a["pore_volume"]),
                      sticking_probability=float(a["sticking_probability"]),
                      nucleation_density=None if nd < 0 else nd, seed=int(a["seed"]),
                      stats=json.loads(a["stats"]))
