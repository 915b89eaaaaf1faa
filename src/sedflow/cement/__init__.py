"""Cementation: crystals grown in the pore space (diffusion-limited aggregation)."""

from .dla import Cluster, grow_cluster, radius_of_gyration
from .pores import Cement, cement_mask, cemented_grains, grow_cement

__all__ = ["Cement", "Cluster", "cement_mask", "cemented_grains", "grow_cement", "grow_cluster",
           "radius_of_gyration"]
