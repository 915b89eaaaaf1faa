"""Stage 1: sedimentation of spheres (Pilotti 1998, section 2)."""

from .engine import DepositionStats, deposit, settle_sequence
from .packing import Box, Packing, Region

__all__ = ["Box", "DepositionStats", "Packing", "Region", "deposit", "settle_sequence"]
