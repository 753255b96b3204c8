"""Particle state, box and the ways to fill a box."""

from .box import Box
from .builders import (lattice_state, maxwell_boltzmann, random_state, set_internal_temperature,
                       state_from_arrays)
from .fields import FIELDS, FieldSpec
from .state import State

__all__ = ["Box", "State", "FIELDS", "FieldSpec", "random_state", "lattice_state",
           "state_from_arrays", "maxwell_boltzmann", "set_internal_temperature"]
