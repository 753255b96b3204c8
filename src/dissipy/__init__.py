"""dissipy: coarse-grained stochastic particle dynamics (DPD, DPDE, SDPD) with numba kernels.

Quick start::

    import dissipy as dp
    box = dp.Box.cubic(10.0)
    state = dp.random_state(box, density=3.0, types=["A"], temperature=1.0, seed=1)
    soft = dp.forces.SoftRepulsion(); soft.params[("A", "A")] = dict(a=25.0, r_cut=1.0)
    dpd = dp.forces.DPDThermostat(kT=1.0); dpd.params[("A", "A")] = dict(gamma=4.5, r_cut=1.0)
    sim = dp.Simulation(state, box, forces=[soft],
                        integrator=dp.dynamics.Shardlow(timestep=0.04, thermostat=dpd), seed=7)
    sim.run(1000)
    print(sim.thermo())

DPD with energy conservation (internal energies, a state law per type)::

    laws = dp.statelaws.StateLaws({"A": dp.statelaws.IdealLaw(heat_capacity=10)})
    dp.set_internal_temperature(state, laws, 2.0)          # T_int = 2, T_ext = 1
    dpde = dp.forces.DPDEThermostat(); dpde.params[("A", "A")] = dict(sigma=3.0, kappa=1.0)
    sim = dp.Simulation(state, box, forces=[soft], seed=7,
                        integrator=dp.dynamics.DPDEMetropolis(0.04, dpde, laws))
    sim.run(1000)
    print(sim.thermo()["T_kin"], sim.thermo()["T_int"])
"""

from ._numba_setup import ensure_numba_cache_dir

ensure_numba_cache_dir()

from . import analysis, dynamics, forces, statelaws  # noqa: E402
from .errors import InputError, SimulationError  # noqa: E402
from .simulation import Simulation  # noqa: E402
from .state import (Box, State, lattice_state, random_state, set_internal_temperature,  # noqa: E402
                    state_from_arrays)

__version__ = "0.1.0"

__all__ = ["Box", "State", "Simulation", "InputError", "SimulationError", "random_state",
           "lattice_state", "state_from_arrays", "set_internal_temperature", "forces",
           "dynamics", "analysis", "statelaws", "__version__"]
