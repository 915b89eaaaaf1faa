"""Stage 2: grain mappings (Pilotti 1998, eqs. 6-7), the void indicator alpha(x) (eq. 8) and
the characterisation of the porous medium (section 3)."""

from .mappings import Grains, Inflate, Stretch, Trigonometric, map_grains, mapping_from_dict
from .surface_mesh import SurfaceMesh, exact_grain_surface, image_surface
from .voxelize import VoxelImage, void_indicator
from .walls import WallLinks, wall_distances

__all__ = ["Grains", "Inflate", "Stretch", "SurfaceMesh", "Trigonometric", "VoxelImage",
           "exact_grain_surface", "image_surface", "map_grains", "mapping_from_dict",
           "void_indicator", "WallLinks", "wall_distances"]
