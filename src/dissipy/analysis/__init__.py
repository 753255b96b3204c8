"""Observables: temperatures, pressure, energies, momentum, radial distribution function."""

from . import rdf, thermo
from .rdf import RDFAccumulator, radial_distribution
from .thermo import configurational_temperature, internal_temperatures, kinetic_temperature

__all__ = ["thermo", "rdf", "kinetic_temperature", "configurational_temperature",
           "internal_temperatures",
           "radial_distribution", "RDFAccumulator"]
