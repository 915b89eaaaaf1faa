"""sedflow: realistic granular porous media by grain sedimentation, voxelisation and
lattice-Boltzmann permeability (after Pilotti 1998)."""

from .deposition import Box, Packing, deposit
from .grading import Grading

__all__ = ["Box", "Grading", "Packing", "deposit"]
