"""sedflow: realistic granular porous media by grain sedimentation, voxelisation and
lattice-Boltzmann permeability (after Pilotti 1998).

The stages, each callable on its own::

    Grading --deposit--> Packing --map_grains--> Grains --void_indicator--> VoxelImage
            --permeability--> FlowResult
"""

from __future__ import annotations

import importlib
from importlib.metadata import PackageNotFoundError, version

from . import _numba_cache

_numba_cache.configure()

try:
    __version__ = version("sedflow")
except PackageNotFoundError:  # running from a source tree that is not installed
    __version__ = "0+unknown"

#: public name -> defining module; loaded on first access (PEP 562), so that ``import sedflow``
#: does not import numba, scipy or pydantic
_PUBLIC = {
    "Box": "deposition", "Packing": "deposition", "deposit": "deposition",
    "Cement": "cement", "cemented_grains": "cement", "grow_cement": "cement",
    "Grading": "grading",
    "Grains": "grains", "VoxelImage": "grains", "WallLinks": "grains", "map_grains": "grains",
    "void_indicator": "grains", "wall_distances": "grains",
    "load_flow": "io.flow_h5", "save_flow": "io.flow_h5",
    "load_packing": "io.hdf5", "save_packing": "io.hdf5",
    "load_grains": "io.voxels_h5", "load_voxels": "io.voxels_h5", "save_grains": "io.voxels_h5",
    "save_voxels": "io.voxels_h5", "load_cement": "io.cement_h5", "save_cement": "io.cement_h5",
    "FlowResult": "lbm", "permeability": "lbm",
    "load_config": "pipeline.config", "run": "pipeline.run",
}

__all__ = sorted(_PUBLIC) + ["__version__"]


def __getattr__(name: str):
    module = _PUBLIC.get(name)
    if module is None:
        raise AttributeError(f"module 'sedflow' has no attribute {name!r}")
    value = getattr(importlib.import_module(f".{module}", __name__), name)
    globals()[name] = value
    return value


def __dir__():
    return sorted(set(globals()) | set(_PUBLIC))
