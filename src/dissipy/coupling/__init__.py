"""Adaptive resolution: DPDE and SDPD particles in one box (force interpolation, ``K = 1``).

Pieces: the resolution weight (:mod:`.weight`), the model and a mean-field equation of state
(:mod:`.model`), a random fluid of one soft-DPD material with its model (:mod:`.setup`), the pair loops (:mod:`.loops`) and the coupled Verlet step
(:mod:`.integrator`), the thermodynamic force of the buffers (:mod:`.thermoforce`).
Derivation and limits: the documentation page "Adaptive resolution".
"""

from .integrator import CoupledVerlet, CoupledVerletIntegrator
from .model import GROOT_WARREN_ALPHA, CoupledModel, mean_field_eos
from .setup import mean_field_fluid, mean_field_model
from .thermoforce import (ThermodynamicForce, folded_density, iterate_thermodynamic_force,
                          smoothed_density_gradient, smoothed_force_update,
                          thermodynamic_force_update)
from .weight import ResolutionWeight

__all__ = ["CoupledModel", "CoupledVerlet", "CoupledVerletIntegrator", "GROOT_WARREN_ALPHA", "ResolutionWeight",
           "ThermodynamicForce", "folded_density", "iterate_thermodynamic_force",
           "mean_field_eos", "mean_field_fluid", "mean_field_model", "smoothed_density_gradient", "smoothed_force_update",
           "thermodynamic_force_update"]
