"""Observables: temperatures, pressure, energies, momentum, radial distribution function."""

from . import thermo
from .thermo import configurational_temperature, kinetic_temperature

__all__ = ["thermo", "kinetic_temperature", "configurational_temperature"]
