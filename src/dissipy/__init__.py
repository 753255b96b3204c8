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

import importlib

from ._numba_setup import ensure_numba_cache_dir

ensure_numba_cache_dir()

__version__ = "0.1.0"

#: public names, loaded on first use (PEP 562): ``import dissipy`` stays light (no numba), so
#: the command line starts at once and an interrupt during start-up is handled by ``main``
_LAZY = {
    "Box": "state", "State": "state", "random_state": "state", "lattice_state": "state",
    "state_from_arrays": "state", "set_internal_temperature": "state",
    "Simulation": "simulation", "InputError": "errors", "SimulationError": "errors",
}
_SUBMODULES = ("forces", "dynamics", "analysis", "statelaws")

__all__ = ["Box", "State", "Simulation", "InputError", "SimulationError", "random_state",
           "lattice_state", "state_from_arrays", "set_internal_temperature", "forces",
           "dynamics", "analysis", "statelaws", "__version__"]


def __getattr__(name):
    if name in _SUBMODULES:
        module = importlib.import_module(f".{name}", __name__)
    elif name in _LAZY:
        module = getattr(importlib.import_module(f".{_LAZY[name]}", __name__), name)
    else:
        raise AttributeError(f"module 'dissipy' has no attribute {name!r}")
    globals()[name] = module
    return module


def __dir__():
    return sorted(set(globals()) | set(__all__))
