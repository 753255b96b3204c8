"""Extended XYZ trajectories (``trajectory.xyz``), as OVITO and ASE read them.

Per frame: the particle count; a comment line with ``Lattice``, ``Origin``, ``pbc``,
``Properties`` (``species:S:1:pos:R:3:velo:R:3:...``, one entry per trajectory field),
``Step``, ``Time`` and ``units``; then one line per particle, in tag order, in the input's
units. Positions are as stored (in ``[lo, lo + L)`` after each list rebuild). DPDE runs add
``internal_temperature:R:1`` (``T_i`` from the state laws, computed at write time) after
``internal_energy``.

Resuming (:func:`check_resume`), the file is compared with the checkpoint's record of the
frames written: a frame cut mid-write, frames after the checkpoint's step and repeated steps
are removed, missing frames are reported.
"""

import os
from pathlib import Path

import numpy as np

from ..analysis.thermo import has_internal_temperatures, internal_temperatures
from .sections import EverySection
from ..state.fields import FIELDS
from .outdir import XYZ
from .writer import (StepRecord, Writer, dropped_and_compared, register_writer,
                     saved_steps)

_NAMES = {"positions": "pos", "velocities": "velo", "masses": "mass", "tags": "id",
          "forces": "forces"}
_SKIP = {"typeid"}


#: the derived per-particle column of DPDE runs (not a state field)
INTERNAL_TEMPERATURE = "internal_temperature"


def _columns(state, dpde=False):
    cols = []
    for name in state.field_names():
        spec = FIELDS[name]
        if not spec.trajectory or name in _SKIP:
            continue
        width = int(np.prod(spec.shape)) if spec.shape else 1
        kind = "R" if spec.dtype == np.float64 else "I"
        cols.append((name, _NAMES.get(name, name), kind, width, spec.units))
        if dpde and name == "internal_energy":
            cols.append((INTERNAL_TEMPERATURE, INTERNAL_TEMPERATURE, "R", 1, "temperature"))
    return cols


@register_writer
class XYZWriter(Writer):
    """Append extended-XYZ frames (``[output.xyz]``, ``trajectory.xyz``).

    Parameters
    ----------
    path : path-like, optional
        Default ``trajectory.xyz`` in the directory given to :meth:`open`.
    units : UnitSystem, optional
    append_after : int, optional
        Continue an existing file; frames after this step are dropped first (resume); the
        same as ``open(resume_step=...)``.
    trigger : Trigger or int, optional
        When :meth:`Simulation.run <dissipy.Simulation.run>` writes a frame (default every
        step).
    """

    name = "xyz"
    section = EverySection
    filename = XYZ

    def __init__(self, path=None, units=None, append_after: int | None = None, *,
                 trigger=None):
        super().__init__(path, units, trigger)
        self.resume_step = append_after
        self._file = None
        #: the steps of the frames in the file (:meth:`state_dict`)
        self.record = StepRecord()

    def open(self, directory=None, units=None, resume_step=None) -> None:
        """Create the file, or continue it after ``resume_step`` (checked against
        :attr:`saved_state`, see :func:`check_resume`; what was done goes to :attr:`notes`)."""
        super().open(directory, units, resume_step)
        self.record = StepRecord()
        expected = saved_steps(self.saved_state)
        if resume_step is not None and self.path.exists():
            steps, notes = check_resume(self.path, resume_step, expected)
            self.notes.extend(notes)
            self.record = StepRecord(steps)
            self._file = open(self.path, "a", encoding="utf-8")
        else:
            if resume_step is not None:
                self.note_missing(expected, resume_step, "frames", "started a new one")
            self._file = open(self.path, "w", encoding="utf-8")

    def write(self, sim) -> None:
        """Append the current frame of ``sim`` and flush."""
        self.ensure_open()
        s, u, box = sim.state, self.units, sim.box
        order = np.argsort(s.tags, kind="stable")
        dpde = has_internal_temperatures(sim)
        cols = _columns(s, dpde)
        derived = {INTERNAL_TEMPERATURE: internal_temperatures(sim)} if dpde else {}
        L = [float(x) for x in u.from_internal(box.L, "length")]
        lo = [float(x) for x in u.from_internal(box.lo_array, "length")]
        props = "species:S:1:" + ":".join(f"{short}:{k}:{w}" for _, short, k, w, _ in cols)
        pbc = " ".join("T" if p else "F" for p in box.periodic)
        head = (f'Lattice="{L[0]!r} 0.0 0.0 0.0 {L[1]!r} 0.0 0.0 0.0 {L[2]!r}" '
                f'Origin="{lo[0]!r} {lo[1]!r} {lo[2]!r}" pbc="{pbc}" Properties={props} '
                f"Step={sim.step} Time={float(u.from_internal(sim.time, 'time'))!r} units={u.name}")
        blocks = [np.asarray(s.type_names, dtype=object)[s.typeid[order]].reshape(-1, 1)]
        for name, _, kind, width, dim in cols:
            a = (derived[name] if name in derived else getattr(s, name))[order].reshape(s.n, width)
            if kind == "R":
                a = u.from_internal(a, dim)
            blocks.append(a.astype(object))
        table = np.hstack(blocks)
        lines = [" ".join(str(x) if not isinstance(x, float) else repr(x) for x in row)
                 for row in table]
        self._file.write(f"{s.n}\n{head}\n" + "\n".join(lines) + "\n")
        self._file.flush()
        self.record.add(sim.step)

    def state_dict(self) -> dict:
        """The steps of the frames written (``attrs`` ``frames``, ``last_step``; ``arrays``
        ``steps``), which a resumed run checks the file against."""
        return self.record.state("frames")

    def close(self) -> None:
        """Close the file."""
        if self._file is not None:
            self._file.close()


def frame_steps(path) -> list:
    """``[(start, end, step), ...]`` byte ranges and steps of the complete frames of ``path``."""
    out = []
    with open(path, "rb") as f:
        while True:
            start = f.tell()
            first = f.readline()
            if not first.strip():
                return out
            try:
                n = int(first)
            except ValueError:
                return out
            comment = f.readline().decode(errors="replace")
            step = next((int(t[5:]) for t in comment.split() if t.startswith("Step=")), -1)
            for _ in range(n):
                line = f.readline()
                if not line.endswith(b"\n"):
                    return out  # a torn last frame
            out.append((start, f.tell(), step))


def truncate_after(path, step: int) -> None:
    """Keep the complete frames with ``Step <= step``; drop the rest (and a torn tail)."""
    frames = frame_steps(path)
    cut = next((start for start, _, s in frames if s > step), frames[-1][1] if frames else 0)
    if cut < os.path.getsize(path):
        with open(path, "r+b") as f:
            f.truncate(cut)


def check_resume(path, resume_step: int, expected=None) -> tuple:
    """Make ``path`` hold the complete frames of steps ``<= resume_step``, once each.

    ``expected``: the steps the checkpoint says were written (``None``: no record). Returns
    ``(steps, notes)``: the steps of the frames kept and what was found and done.
    """
    path = Path(path)
    label = path.name
    frames = frame_steps(path)
    size = os.path.getsize(path)
    end = frames[-1][1] if frames else 0
    keep, steps, late, repeated = [], [], [], []
    seen = set()
    for start, stop, step in frames:
        if step > resume_step:
            late.append(step)
        elif step in seen:
            repeated.append(step)
        else:
            keep.append((start, stop))
            steps.append(step)
            seen.add(step)
    prefix = keep == [(a, b) for a, b, _ in frames[:len(keep)]]
    if prefix:
        cut = keep[-1][1] if keep else 0
        if cut < size:
            with open(path, "r+b") as f:
                f.truncate(cut)
    else:
        tmp = path.with_name(path.name + ".tmp")
        with open(path, "rb") as src, open(tmp, "wb") as out:
            for start, stop in keep:
                src.seek(start)
                out.write(src.read(stop - start))
        os.replace(tmp, path)
    notes = []
    if end < size:
        after = f"after step {frames[-1][2]} " if frames else ""
        notes.append(f"{label}: the frame {after}was cut mid-write (a run killed while "
                     "writing); removed it and whatever followed")
    notes += dropped_and_compared(label, "frame", late, repeated, expected, steps,
                                  resume_step)
    return steps, notes
