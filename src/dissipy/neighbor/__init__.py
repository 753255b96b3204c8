"""Neighbour search: cell lists and Verlet half lists with a skin."""

from .verlet import NeighborList

__all__ = ["NeighborList"]
