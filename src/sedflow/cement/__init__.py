"""Cementation: crystals grown in the pore space (diffusion-limited aggregation)."""

from .dla import Cluster, grow_cluster, radius_of_gyration
from .pores import Cement, grow_cement

__all__ = ["Cement", "Cluster", "grow_cement", "grow_cluster", "radius_of_gyration"]
