"""``trajectory.gsd``: HOOMD-schema frames that OVITO and the ``gsd`` package read.

Each frame holds the particles in tag order (so a particle keeps its index across frames
although dissipy reorders its rows), in the input's units:

* ``configuration/box`` (HOOMD convention, centred on the origin: positions are shifted by
  ``-(lo + L/2)`` and periodic axes wrapped into ``[-L/2, L/2)``; ``particles/image`` counts
  the crossings), ``configuration/step``;
* ``particles/position``, ``velocity``, ``mass``, ``typeid``, ``image`` and ``types``;
* every other trajectory field of :data:`dissipy.state.fields.FIELDS` present on the state
  under its ``log/particles/...`` name (tags, forces, internal energy, density, ...), written
  in every frame;
* DPDE and SDPD (:func:`dissipy.analysis.thermo.has_internal_temperatures`): the internal
  temperature ``T_i`` of every particle (``1/s_i'(eps_i)``, or the equation of state at
  ``(eps_i, rho_i)``) under ``log/particles/internal_temperature``
  [temperature], computed at write time (beside
  ``log/particles/internal_energy``), in every frame;
* ``log/dissipy/units`` (the unit system as JSON bytes), ``log/dissipy/box_lo`` and
  ``log/dissipy/time``.

Positions and other floats are stored in single precision, as HOOMD does; checkpoints hold
the exact state.
"""

import json
import os
from pathlib import Path

import numpy as np

from ..analysis.thermo import has_internal_temperatures, internal_temperatures
from .sections import TrajectoryOutput
from ..state.fields import FIELDS
from .outdir import TRAJECTORY
from .writer import Writer, register_writer

_STANDARD = {"positions", "velocities", "masses", "typeid", "image"}
#: GSD name of the per-particle internal temperature of DPDE (derived, not a state field)
INTERNAL_TEMPERATURE = "log/particles/internal_temperature"


def _frame(sim, units):
    import gsd.hoomd  # lazy: gsd is needed only when a GSD file is read or written

    s = sim.state
    order = np.argsort(s.tags, kind="stable")
    L = sim.box.L
    lo = sim.box.lo_array
    pos = s.positions[order] - lo - 0.5 * L
    image = s.image[order].copy()
    for d in range(3):
        if sim.box.periodic[d]:
            k = np.floor((pos[:, d] + 0.5 * L[d]) / L[d])
            pos[:, d] -= k * L[d]
            image[:, d] += k.astype(np.int32)
    f = gsd.hoomd.Frame()
    f.configuration.step = int(sim.step)
    f.configuration.dimensions = 3
    Lu = units.from_internal(L, "length")
    f.configuration.box = [Lu[0], Lu[1], Lu[2], 0.0, 0.0, 0.0]
    p = f.particles
    p.N = s.n
    p.types = list(s.type_names)
    p.typeid = s.typeid[order].astype(np.uint32)
    p.position = units.from_internal(pos, "length")
    p.velocity = units.from_internal(s.velocities[order], "velocity")
    p.mass = units.from_internal(s.masses[order], "mass")
    p.image = image
    for name in s.field_names():
        spec = FIELDS[name]
        if name in _STANDARD or not spec.trajectory or not spec.gsd_name:
            continue
        value = getattr(s, name)[order]
        if spec.dtype == np.float64:
            value = units.from_internal(value, spec.units)
        f.log[spec.gsd_name[len("log/"):]] = np.ascontiguousarray(value)
    if has_internal_temperatures(sim):
        t_i = units.from_internal(internal_temperatures(sim)[order], "temperature")
        f.log[INTERNAL_TEMPERATURE[len("log/"):]] = np.ascontiguousarray(t_i)
    f.log["dissipy/units"] = np.frombuffer(json.dumps(units.describe()).encode(), np.uint8)
    f.log["dissipy/box_lo"] = units.from_internal(lo, "length")
    f.log["dissipy/time"] = np.array([units.from_internal(sim.time, "time")])
    return f


def truncate_after(path, step: int) -> None:
    """Keep only the frames with ``configuration.step <= step`` (rewritten atomically)."""
    import gsd.hoomd  # lazy: gsd is needed only when a GSD file is read or written

    path = Path(path)
    with gsd.hoomd.open(str(path), "r") as t:
        n = len(t)
        if n == 0 or int(t[n - 1].configuration.step) <= step:
            return
        tmp = path.with_name(path.name + ".tmp")
        with gsd.hoomd.open(str(tmp), "w") as out:
            for frame in t:
                if int(frame.configuration.step) <= step:
                    out.append(frame)
    os.replace(tmp, path)


@register_writer
class GSDWriter(Writer):
    """Append frames of a simulation to a GSD file (``[output.trajectory]``,
    ``trajectory.gsd``).

    Parameters
    ----------
    path : path-like, optional
        Default ``trajectory.gsd`` in the directory given to :meth:`open`.
    units : UnitSystem, optional
    append_after : int, optional
        Continue an existing file; frames after this step are dropped first (resume); the
        same as ``open(resume_step=...)``.
    trigger : Trigger or int, optional
        When :meth:`Simulation.run <dissipy.Simulation.run>` writes a frame (default every
        step).
    """

    name = "trajectory"
    section = TrajectoryOutput
    filename = TRAJECTORY

    def __init__(self, path=None, units=None, append_after: int | None = None, *,
                 trigger=None):
        super().__init__(path, units, trigger)
        self.resume_step = append_after
        self._traj = None

    def open(self, directory=None, units=None, resume_step=None) -> None:
        """Create the file, or continue it after ``resume_step``."""
        import gsd.hoomd  # lazy: gsd is needed only when a GSD file is read or written

        super().open(directory, units, resume_step)
        mode = "w"
        if resume_step is not None and self.path.exists():
            truncate_after(self.path, resume_step)
            mode = "r+"
        self._traj = gsd.hoomd.open(str(self.path), mode)

    def write(self, sim) -> None:
        """Append the current frame of ``sim`` and flush it to disk."""
        self.ensure_open()
        self._traj.append(_frame(sim, self.units))
        self._traj.flush()

    def close(self) -> None:
        """Close the file."""
        if self._traj is not None:
            self._traj.close()
