"""Initial states from files: a GSD frame (HOOMD schema); a checkpoint's state is read by
:func:`dissipy.io.checkpoint.read_checkpoint_state`.

GSD boxes are centred on the origin (HOOMD's convention); dissipy boxes span
``[lo, lo + L)``. A GSD file written by dissipy records ``lo`` and its unit system in
``log/dissipy/box_lo`` and ``log/dissipy/units``; for other files ``lo = -L/2``.
Values in a GSD file are in the input's unit system (a file recording another one is
refused: there is no conversion between reduced and physical units without chosen scales).
"""

import json
from pathlib import Path

import numpy as np

from ..units import UnitSystem
from ..errors import InputError
from .box import Box
from .fields import FIELDS
from .state import State


def type_ids(file_types, type_names, path):
    """Type ids of the names ``file_types`` in ``type_names`` (refusing names not there)."""
    unknown = [t for t in file_types if t not in type_names]
    if unknown:
        raise InputError(f"{path}: particle types {unknown} are not in system.types "
                         f"{type_names}")
    return np.array([type_names.index(t) for t in file_types], dtype=np.int32)


def read_gsd_state(path, frame: int, type_names, units: UnitSystem, periodic=(True,) * 3):
    """``(State, Box)`` from frame ``frame`` of a GSD file (internal units)."""
    import gsd.hoomd  # lazy: gsd is needed only when a GSD file is read or written

    path = Path(path)
    try:
        traj = gsd.hoomd.open(str(path), "r")
    except Exception as exc:  # gsd raises RuntimeError, OSError, ...
        raise InputError(f"{path}: cannot open as a GSD file ({exc})") from None
    with traj:
        if len(traj) == 0:
            raise InputError(f"{path}: the GSD file has no frames")
        if not -len(traj) <= frame < len(traj):
            raise InputError(f"system.fill.frame = {frame}: the file has {len(traj)} frames")
        f = traj[frame]
    log = f.log
    if "dissipy/units" in log:
        recorded = json.loads(bytes(log["dissipy/units"]).decode())["system"]
        if recorded != units.name:
            raise InputError(f"{path}: written in units = {recorded!r}, but the input has "
                             f"units = {units.name!r}")
    p = f.particles
    lengths = np.asarray(f.configuration.box[:3], float)
    lo = (np.asarray(log["dissipy/box_lo"], float) if "dissipy/box_lo" in log
          else -0.5 * lengths)

    def conv(x, dim):
        return units.to_internal(np.asarray(x, float), dim)

    pos = conv(np.asarray(p.position, float) + 0.5 * lengths + lo, "length")
    box = Box(tuple(conv(lengths, "length")), periodic=tuple(periodic),
              lo=tuple(conv(lo, "length")))
    typeid = type_ids(list(p.types), list(type_names), path)[np.asarray(p.typeid)]
    extra = {}
    for name, spec in FIELDS.items():
        name_in_file = spec.gsd_name or ""
        key = name_in_file[len("log/"):] if name_in_file.startswith("log/") else None
        if key and key in log and name != "forces":
            extra[name] = conv(log[key], spec.units) if spec.dtype == np.float64 else log[key]
    tags = extra.pop("tags", None)
    state = State(pos, conv(p.velocity, "velocity"), conv(p.mass, "mass"), typeid,
                  list(type_names), tags=tags, image=np.asarray(p.image), **extra)
    return state, box
