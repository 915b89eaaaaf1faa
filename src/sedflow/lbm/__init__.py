"""D3Q19 lattice-Boltzmann Stokes-flow permeability (sparse pore-node storage, AA pattern, TRT)."""

from .solver import DARCY, FlowResult, memory_estimate, permeability

__all__ = ["DARCY", "FlowResult", "memory_estimate", "permeability"]
