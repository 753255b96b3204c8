"""Float64 checkpoints (HDF5): everything needed to continue a run exactly.

Layout of ``checkpoint.h5`` (format ``"dissipy-checkpoint"``, version 1)::

    /                 attrs: format, version, dissipy_version, step, noise_step, seed, units,
                             type_names (JSON), box (JSON), integrator (JSON), threads,
                             input (the resolved input file, TOML), created
    /state/<field>    every field of dissipy.state.fields.FIELDS on the state whose
                      ``checkpoint`` flag is set, in the current row order (internal units)
    /neighbor         reference (N, 3): positions of the last list build; attrs capacity, builds
    /simulation       virial (2, 6); attrs potential_energy, virial_has_thermostat
    /integrator       arrays of ``integrator.state_dict()`` where an integrator has one
    /extra/<name>     writer state (e.g. the g(r) accumulator), arrays and attrs

The DPD integrators of :mod:`dissipy.dynamics` keep nothing between steps except
``state.forces`` (Groot–Warren's predicted velocities are scratch, rewritten before use), so
with the state, the step, the seed (the noise is keyed on seed and step) and the list this is
the whole dynamical state. The DPDE integrators (:mod:`dissipy.dynamics.dpde`) also carry

* ``state.internal_energy`` (and, for ``dpde_verlet``, ``state.internal_energy_rate``, the
  ``d eps/dt`` of the last force evaluation): state fields, saved under ``/state``;
* their pair-move counters (rejected and would-be-negative moves, cumulative), the reference
  total energy ``E_0`` of step 0 (for ``E_drift``) and the projection sums: the arrays of
  ``integrator.state_dict()`` (``counters``, ``energy_reference``, ``projection``), saved
  under ``/integrator`` and given back by ``integrator.load_state_dict`` after the state is
  restored (so the ``E_0`` a resumed simulation computes when it is built is replaced by the
  saved one).

Their compiled parameters and state laws are rebuilt from the saved input; the per-step
scratch arrays (the SER work arrays) are rewritten before use.

Files are written to ``<name>.tmp`` and renamed over the old one (:func:`os.replace`), so a
checkpoint on disk is always complete.
"""

import json
import os
import time
from dataclasses import dataclass, field
from pathlib import Path

import h5py
import numpy as np

from .. import __version__
from ..errors import InputError
from ..state.box import Box
from ..state.fields import FIELDS
from ..state.readers import type_ids
from ..state.state import State

FORMAT = "dissipy-checkpoint"
VERSION = 1


@dataclass
class Checkpoint:
    """Contents of a checkpoint file (see the module docstring)."""
    step: int
    noise_step: int
    seed: int
    units: str
    type_names: list
    box: Box
    fields: dict
    reference: np.ndarray
    capacity: int
    input_text: str
    potential_energy: float = 0.0
    virial: np.ndarray = field(default_factory=lambda: np.zeros((2, 6)))
    virial_has_thermostat: bool = False
    integrator: dict = field(default_factory=dict)
    integrator_state: dict = field(default_factory=dict)
    extra: dict = field(default_factory=dict)
    threads: int = 0

    def state(self) -> State:
        """A new :class:`State` holding the saved fields (rows in the saved order)."""
        f = {k: v.copy() for k, v in self.fields.items()}
        core = {k: f.pop(k) for k in ("positions", "velocities", "masses", "typeid")}
        return State(core["positions"], core["velocities"], core["masses"], core["typeid"],
                     self.type_names, **f)


def _fsync_dir(path: Path) -> None:
    try:
        fd = os.open(path, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def write_checkpoint(path, sim, input_text: str, units: str, extra: dict | None = None) -> Path:
    """Write ``sim`` to ``path`` atomically (temporary file, then rename).

    Parameters
    ----------
    path : path-like
    sim : Simulation
    input_text : str
        The resolved input (TOML) the run was built from.
    units : str
        The unit system of the input.
    extra : dict, optional
        ``{name: {"arrays": {...}, "attrs": {...}}}`` of writer state.
    """
    path = Path(path)
    tmp = path.with_name(path.name + ".tmp")
    try:
        _write(tmp, sim, input_text, units, extra)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    os.replace(tmp, path)
    _fsync_dir(path.parent)
    return path


def _write(tmp, sim, input_text, units, extra):
    import numba  # lazy: numba takes ~0.5 s to import; keeps this module light

    s = sim.state
    with h5py.File(tmp, "w") as f:
        f.attrs.update({
            "format": FORMAT, "version": VERSION, "dissipy_version": __version__,
            "step": int(sim.step), "noise_step": int(sim.noise_step), "seed": int(sim.seed),
            "units": units, "type_names": json.dumps(s.type_names),
            "box": json.dumps(sim.box.to_dict()),
            "integrator": json.dumps(sim.integrator.to_dict(), default=str),
            "threads": int(numba.get_num_threads()), "input": input_text,
            "created": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
        })
        g = f.create_group("state")
        for name in s.field_names():
            if FIELDS[name].checkpoint:
                g.create_dataset(name, data=getattr(s, name))
        nl = f.create_group("neighbor")
        nl.create_dataset("reference", data=sim.nlist.reference)
        nl.attrs.update({"capacity": int(sim.nlist.capacity), "builds": int(sim.nlist.builds)})
        sm = f.create_group("simulation")
        sm.create_dataset("virial", data=sim.virial)
        sm.attrs.update({"potential_energy": float(sim.potential_energy),
                         "virial_has_thermostat": bool(sim.virial_has_thermostat)})
        ig = f.create_group("integrator")
        if hasattr(sim.integrator, "state_dict"):
            for k, a in sim.integrator.state_dict().items():
                ig.create_dataset(k, data=np.asarray(a))
        eg = f.create_group("extra")
        for name, content in (extra or {}).items():
            sub = eg.create_group(name)
            for k, a in content.get("arrays", {}).items():
                sub.create_dataset(k, data=np.asarray(a))
            sub.attrs.update(content.get("attrs", {}))
        f.flush()
        try:
            os.fsync(f.id.get_vfd_handle())
        except (OSError, ValueError, TypeError):  # a driver without a plain descriptor
            pass


def read_checkpoint(path) -> Checkpoint:
    """Read a checkpoint written by :func:`write_checkpoint`; :class:`InputError` if invalid."""
    path = Path(path)
    try:
        f = h5py.File(path, "r")
    except (OSError, ValueError) as exc:
        raise InputError(f"{path}: cannot open as a dissipy checkpoint ({exc})") from None
    with f:
        if f.attrs.get("format") != FORMAT:
            raise InputError(f"{path}: not a dissipy checkpoint (no format attribute {FORMAT!r})")
        if int(f.attrs["version"]) > VERSION:
            raise InputError(f"{path}: checkpoint version {int(f.attrs['version'])} is newer "
                             f"than this dissipy reads ({VERSION}); upgrade dissipy")
        a = f.attrs
        fields = {k: f["state"][k][()] for k in f["state"]}
        missing = {"positions", "velocities", "masses", "typeid"} - set(fields)
        if missing:
            raise InputError(f"{path}: checkpoint lacks fields {sorted(missing)}")
        sm = f["simulation"]
        return Checkpoint(
            step=int(a["step"]), noise_step=int(a["noise_step"]), seed=int(a["seed"]),
            units=str(a["units"]), type_names=json.loads(a["type_names"]),
            box=Box(**json.loads(a["box"])), fields=fields,
            reference=f["neighbor"]["reference"][()],
            capacity=int(f["neighbor"].attrs["capacity"]), input_text=str(a["input"]),
            potential_energy=float(sm.attrs["potential_energy"]), virial=sm["virial"][()],
            virial_has_thermostat=bool(sm.attrs["virial_has_thermostat"]),
            integrator=json.loads(a["integrator"]),
            integrator_state={k: f["integrator"][k][()] for k in f["integrator"]},
            extra={name: {"arrays": {k: g[k][()] for k in g}, "attrs": dict(g.attrs)}
                   for name, g in f["extra"].items()},
            threads=int(a.get("threads", 0)))


def restore(sim, ck: Checkpoint) -> None:
    """Continue ``sim`` (built from the same input) from checkpoint ``ck``.

    Raises :class:`InputError` when the checkpoint lacks what the integrator carries between
    steps (the internal energies or the integrator state of a DPDE run).
    """
    integ = sim.integrator
    if getattr(integ, "laws", None) is not None and "internal_energy" not in ck.fields:
        raise InputError("the checkpoint has no internal energies: it was not written by a "
                         f"DPDE run, and {type(integ).__name__} cannot continue it")
    if hasattr(integ, "state_dict"):
        missing = sorted(set(integ.state_dict()) - set(ck.integrator_state))
        if missing:
            raise InputError(f"the checkpoint lacks the integrator state {missing} of "
                             f"{type(integ).__name__}: the run cannot continue exactly")
    sim.restore_state(ck.state(), ck.step, ck.reference, noise_step=ck.noise_step,
                      capacity=ck.capacity, potential_energy=ck.potential_energy,
                      virial=ck.virial,
                      virial_has_thermostat=ck.virial_has_thermostat)
    if ck.integrator_state and hasattr(sim.integrator, "load_state_dict"):
        sim.integrator.load_state_dict(ck.integrator_state)


def read_checkpoint_state(path, type_names, units):
    """``(State, Box)`` saved in a dissipy checkpoint, in the input's internal units."""
    ck = read_checkpoint(path)
    if ck.units != units.name:
        raise InputError(f"{path}: written in units = {ck.units!r}, but the input has "
                         f"units = {units.name!r}")
    fields = dict(ck.fields)
    fields.pop("forces", None)
    file_types = list(ck.type_names)
    typeid = type_ids(file_types, list(type_names), path)[fields.pop("typeid")]

    out = dict(fields)
    box = ck.box
    core = {k: out.pop(k) for k in ("positions", "velocities", "masses")}
    state = State(core["positions"], core["velocities"], core["masses"], typeid,
                  list(type_names), **out)
    return state, box
