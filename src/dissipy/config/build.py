"""Build the API objects of a validated input: Box, State, pair forces, integrator, Simulation.

This is the only place where input values are converted to internal units
(:class:`~dissipy.config.units.UnitSystem`); the objects built are exactly those a Python
user would create (``dp.Box``, ``dp.random_state``, ``dp.forces.pair_style(name)``,
``dp.dynamics.INTEGRATORS[name]``, ``dp.Simulation``), so the file and the API reach the
same features. Errors raised by the objects' own checks (:class:`~dissipy.InputError`) are
collected with the key they came from and raised together as a
:class:`~dissipy.config.errors.ConfigError`.
"""

import inspect

import numpy as np

from ..dynamics import INTEGRATORS
from ..errors import InputError, SimulationError
from ..forces import DPDThermostat, pair_style
from ..simulation import Simulation
from ..state.box import Box
from ..state.builders import lattice_state, maxwell_boltzmann, random_state
from .checks import expand_types
from .errors import ConfigError, Problem
from .schema import (THERMOSTAT_PARAMETER_KINDS, FileFill, LangevinDynamics, LatticeFill,
                     given_parameters, pair_entries, pair_parameter_kinds)
from .units import UnitSystem


def convert(value, kind: str, units: UnitSystem):
    """``value`` of ``kind`` (a dimension, ``dim[]``, bool, int, str, path) in internal units."""
    if kind in ("bool", "int", "str", "path") or value is None:
        return value
    if kind.endswith("[]"):
        return [units.to_internal(float(x), kind[:-2]) for x in value]
    return units.to_internal(float(value), kind)


def build_box(cfg, units: UnitSystem) -> Box:
    """The box of ``cfg.system`` (not for ``fill.method = "file"`` without ``box``)."""
    s = cfg.system
    lo = s.lo if s.lo is not None else [0.0, 0.0, 0.0]
    return Box(tuple(units.to_internal(x, "length") for x in s.box), periodic=tuple(s.periodic),
               lo=tuple(units.to_internal(x, "length") for x in lo))


def _masses(cfg, units):
    return [units.to_internal(cfg.system.masses.get(t, 1.0), "mass") for t in cfg.system.types]


def _seed_and_temperature(cfg, fill, units):
    seed = fill.seed if fill.seed is not None else cfg.dynamics.seed
    t = fill.temperature if fill.temperature is not None else cfg.dynamics.temperature
    return seed, None if t is None else units.to_internal(t, "temperature")


def build_state(cfg, units: UnitSystem):
    """``(State, Box)`` filled as ``cfg.system.fill`` says."""
    from ..io.readers import read_checkpoint_state, read_gsd_state

    s = cfg.system
    fill = s.fill
    names = list(s.types)
    if isinstance(fill, FileFill):
        if fill.path.endswith((".h5", ".hdf5")):
            state, box = read_checkpoint_state(fill.path, names, units)
        else:
            state, box = read_gsd_state(fill.path, fill.frame, names, units, s.periodic)
        if s.box is not None:
            box = build_box(cfg, units)
        if s.masses:
            state.masses[:] = np.asarray(_masses(cfg, units))[state.typeid]
        if fill.temperature is not None:
            seed, t = _seed_and_temperature(cfg, fill, units)
            if seed is None:
                raise InputError("system.fill.seed (or dynamics.seed) is needed to draw "
                                 "velocities at system.fill.temperature")
            rng = np.random.Generator(np.random.Philox(seed))
            state.velocities[:] = maxwell_boltzmann(state.masses, t, rng)
        return state, box
    box = build_box(cfg, units)
    seed, t = _seed_and_temperature(cfg, fill, units)
    fractions = None if fill.fractions is None else [fill.fractions.get(x, 0.0) for x in names]
    common = dict(types=names, fractions=fractions, masses=_masses(cfg, units), temperature=t,
                  seed=seed)
    if isinstance(fill, LatticeFill):
        return lattice_state(box, fill.cells, fill.lattice, **common), box
    density = None if fill.density is None else units.to_internal(fill.density, "1/length^3")
    return random_state(box, n=fill.n, density=density, **common), box


def _set_pairs(obj, where, entries, names, kinds, units, problems):
    for k, e in enumerate(entries):
        values = {p: convert(x, kinds[p], units) for p, x in given_parameters(e).items()}
        key = (expand_types(e.types[0], names), expand_types(e.types[1], names))
        try:
            obj.params[key] = values
        except InputError as exc:
            problems.append(Problem(f"{where}[{k}]", str(exc)))


def build_forces(cfg, units: UnitSystem, problems: list) -> list:
    """One pair-force object per style used, with every entry's parameters set."""
    names = list(cfg.system.types)
    forces = []
    for style, entries in pair_entries(cfg).items():
        obj = pair_style(style)(types=names)
        _set_pairs(obj, f"pair.{style}", entries, names, pair_parameter_kinds(style), units,
                   problems)
        forces.append(obj)
    return forces


def build_integrator(cfg, units: UnitSystem, problems: list):
    """The integrator (with its DPD thermostat, if any) of ``cfg.dynamics``."""
    dyn = cfg.dynamics
    names = list(cfg.system.types)
    cls = INTEGRATORS[dyn.integrator]
    kw = {"timestep": units.to_internal(dyn.timestep, "time")}
    kT = None if dyn.temperature is None else units.to_internal(dyn.temperature, "temperature")
    if isinstance(dyn, LangevinDynamics):
        g = dyn.gamma
        kw.update(kT=kT, noise=dyn.noise,
                  gamma=({t: units.to_internal(x, "mass/time") for t, x in g.items()}
                         if isinstance(g, dict) else units.to_internal(g, "mass/time")))
    else:
        thermostat = None
        if dyn.thermostat:
            thermostat = DPDThermostat(types=names, kT=kT, noise=dyn.noise)
            _set_pairs(thermostat, "dynamics.thermostat", dyn.thermostat, names,
                       THERMOSTAT_PARAMETER_KINDS, units, problems)
        kw["thermostat"] = thermostat
        accepted = inspect.signature(cls).parameters
        for extra in ("lam", "splitting"):
            if hasattr(dyn, extra) and extra in accepted:
                kw[extra] = getattr(dyn, extra)
    try:
        return cls(**kw)
    except InputError as exc:
        problems.append(Problem("dynamics", str(exc)))
        return None


def build_simulation(cfg, state=None, box=None) -> Simulation:
    """A ready :class:`~dissipy.Simulation` for ``cfg``; ``state``/``box`` replace the fill.

    Raises
    ------
    ConfigError
        With every problem the API objects reported.
    """
    units = UnitSystem(cfg.units)
    problems = []
    if state is None:
        try:
            state, box = build_state(cfg, units)
        except InputError as exc:
            problems.append(Problem("system", str(exc)))
    forces = build_forces(cfg, units, problems)
    integrator = build_integrator(cfg, units, problems)
    if problems:
        raise ConfigError(problems, cfg.source)
    seed = cfg.dynamics.seed
    try:
        return Simulation(state, box, forces=forces, integrator=integrator, seed=seed,
                          skin=units.to_internal(cfg.neighbor.skin, "length"))
    except (InputError, SimulationError) as exc:
        where = "system.box" if "cut-off" in str(exc) else "system" if isinstance(
            exc, SimulationError) else ""
        raise ConfigError([Problem(where, str(exc))], cfg.source) from None
