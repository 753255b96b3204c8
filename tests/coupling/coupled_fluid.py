"""The small coupled fluid several coupling tests start from (384 particles in 8 x 4 x 4, a
DPDE slab of half-width 1 at x = 4 with buffers of 2.5: 6 of the 8 along x are buffer)."""

from dissipy.coupling import (CoupledVerlet, ResolutionWeight, mean_field_fluid,
                              mean_field_model)
from dissipy.forces.thermostat import DPDThermostat

A, RC, C = 25.0, 1.0, 50.0
L = (8.0, 4.0, 4.0)
WEIGHT = ResolutionWeight(4.0, 1.0, 2.5)          # a = 0.5, buffers 0.5 < s < 3


def coupled_model(h=1.4, weight=None, a=A, rc=RC):
    """Soft DPDE pairs ``a``, ``r_c`` and their mean-field SDPD law (Lucy kernel, ``h``)."""
    return mean_field_model(weight or WEIGHT, a, rc, C, h)


def warm_fluid():
    """The fluid after 150 thermostated coupled steps from random positions (hence
    disordered, k_B T ~ 1): ``(state, box)``."""
    s, box, model = mean_field_fluid(L, WEIGHT, number_density=3.0, kT=1.0, a=A, r_cut=RC,
                                     heat_capacity=C, h=1.4, seed=12)
    th = DPDThermostat(kT=1.0)
    th.params.default = {"gamma": 4.5, "r_cut": 1.0}
    integ = CoupledVerlet(model, 0.01, thermostat=th, seed=3)
    integ.attach(s, box, temperature=1.0)
    integ.step(150)
    return s, box
