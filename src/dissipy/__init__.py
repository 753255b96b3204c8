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
"""

from ._numba_setup import ensure_numba_cache_dir

ensure_numba_cache_dir()

from . import analysis, dynamics, forces  # noqa: E402
from .errors import InputError, SimulationError  # noqa: E402
from .simulation import Simulation  # noqa: E402
from .state import Box, State, lattice_state, random_state, state_from_arrays  # noqa: E402

__version__ = "0.1.0"

__all__ = ["Box", "State", "Simulation", "InputError", "SimulationError", "random_state",
           "lattice_state", "state_from_arrays", "forces", "dynamics", "analysis", "__version__"]
