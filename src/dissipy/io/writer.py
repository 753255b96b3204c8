"""The interface of every output writer, and the registry of the ``[output.<name>]`` writers.

A writer is an *operation* (in the sense of HOOMD-blue): it carries a :attr:`Writer.trigger`
(:mod:`dissipy.triggers`) saying at which steps it writes, and it is driven the same way by
the runner (``dissipy run``) and by :meth:`dissipy.Simulation.run`::

    open(directory, units, resume_step)   # once, before the first write
    write(sim)                            # at each step its trigger fires
    flush()                               # files complete up to now (before each checkpoint)
    state_dict() / load_state_dict(d)     # what a checkpoint keeps of it (resume)
    close()

Resuming, the runner sets :attr:`Writer.saved_state` (the checkpoint's ``state_dict`` of the
writer, ``None`` if it has none) *before* ``open``, so that ``open`` can compare the file on
disk with what had been written when the checkpoint was taken, repair what it can (a row cut
mid-line, frames past the checkpoint's step) and say so in :attr:`Writer.notes`, or raise
:class:`~dissipy.errors.InputError` (naming the file and what to do) when it cannot;
``load_state_dict`` is called after ``open``. The file writers record the steps they wrote
with a :class:`StepRecord` (``state_dict`` attrs ``rows``/``frames`` and ``last_step``,
array ``steps``); a checkpoint without it (older versions) skips the count check.

A writer class that declares :attr:`Writer.name` and :attr:`Writer.section` and is decorated
with :func:`register_writer` gets an ``[output.<name>]`` table in the input file, validated by
its ``section`` model; the runner builds it with :meth:`Writer.from_config` and knows nothing
else about it. See ``docs/recipes/writer.md``.
"""

import os
from abc import ABC, abstractmethod
from pathlib import Path

import numpy as np

from ..errors import InputError
from ..triggers import Periodic, as_trigger
from ..units import UnitSystem

_REGISTRY = {}


class Writer(ABC):
    """Base of the output writers.

    Parameters
    ----------
    path : path-like, optional
        The file written; relative paths are relative to the ``directory`` given to
        :meth:`open` (default: :attr:`filename` in that directory).
    units : UnitSystem, optional
        Units of the file (default: the ones given to :meth:`open`, else reduced).
    trigger : Trigger or int, optional
        When :meth:`Simulation.run <dissipy.Simulation.run>` (or the runner) calls
        :meth:`write`; an int ``n`` means ``Periodic(n)``. Default ``Periodic(1)``.
    """

    #: key of the writer in the registry and of its ``[output.<name>]`` table
    name = None
    #: pydantic model of its ``[output.<name>]`` table (:mod:`dissipy.config.schema`)
    section = None
    #: the file written in the run directory when no ``path`` is given
    filename = None
    #: also written at the last step of a run and when a run is interrupted
    final = True
    #: also written at the step where a run failed (for diagnosis)
    at_failure = False

    def __init__(self, path=None, units=None, trigger=None):
        self.path = None if path is None else Path(path)
        self.units = units
        self.trigger = Periodic(1) if trigger is None else as_trigger(trigger)
        self.resume_step = None
        self.is_open = False
        #: set by the runner before :meth:`open` on a resumed run: the checkpoint's
        #: :meth:`state_dict` of this writer (``None``: none saved)
        self.saved_state = None
        #: what :meth:`open` found and did on a resumed run (damaged or missing rows,
        #: frames dropped), one sentence each; the runner collects them
        self.notes = []

    # ----------------------------------------------------------------------- building
    @classmethod
    def from_config(cls, section, cfg, sim, units):
        """The writer of a validated ``[output.<name>]`` ``section``, or ``None`` when off.

        ``cfg`` is the whole validated input, ``sim`` the built simulation, ``units`` the
        input's :class:`~dissipy.units.UnitSystem`. The default reads
        ``section.every`` (0: off). Raise :class:`~dissipy.config.errors.ConfigError` for
        a value that only the simulation can check.
        """
        if not section.every:
            return None
        return cls(units=units, trigger=Periodic(section.every))

    # ------------------------------------------------------------------------- the run
    def open(self, directory=None, units=None, resume_step=None) -> None:
        """Resolve :attr:`path` in ``directory``, take ``units`` if none were given.

        ``resume_step``: a run continues from a checkpoint of this step; what the writer
        wrote after it belongs to lost steps and is removed. Subclasses open their files
        after calling this.
        """
        if units is not None and self.units is None:
            self.units = units
        if self.units is None:
            self.units = UnitSystem("reduced")
        if self.path is None:
            if self.filename is None:
                raise InputError(f"{type(self).__name__}: give a path")
            self.path = Path(self.filename)
        if directory is not None and not self.path.is_absolute():
            self.path = Path(directory) / self.path
        self.resume_step = resume_step
        self.notes = []
        self.is_open = True

    def note(self, text: str) -> None:
        """Add ``text`` to :attr:`notes` (what :meth:`open` found and did)."""
        self.notes.append(text)

    def note_missing(self, expected, resume_step, noun: str, done: str) -> None:
        """The note of a file that a resumed run found missing: which of the ``expected``
        steps (the checkpoint's record; ``None`` when it has none) up to ``resume_step`` are
        lost. ``noun``: ``"rows"``, ``"frames"``; ``done``: what was done about it."""
        lost = [s for s in (expected or []) if s <= resume_step]
        if lost or expected is None:
            what = (f"{noun} of steps {describe_steps(lost)} are lost" if lost else
                    f"the {noun} it held up to then are lost")
            self.note(f"{self.path.name} was missing: {done}; {what} (the checkpoint is at "
                      f"step {resume_step})")

    def ensure_open(self) -> None:
        """Open with the defaults if :meth:`open` was not called (a writer used directly)."""
        if not self.is_open:
            self.open(resume_step=self.resume_step)

    @abstractmethod
    def write(self, sim) -> None:
        """Write (or accumulate) the current state of ``sim``."""

    def flush(self) -> None:
        """Make the files complete up to now (the runner calls it before each checkpoint)."""

    def state_dict(self) -> dict:
        """What a checkpoint keeps of the writer: ``{"arrays": {...}, "attrs": {...}}``
        (empty: nothing; the file on disk is enough)."""
        return {}

    def load_state_dict(self, state: dict) -> None:
        """Restore :meth:`state_dict` output (continuing a run)."""

    def close(self) -> None:
        """Close the files."""

    def __repr__(self) -> str:
        return f"{type(self).__name__}(path={str(self.path)!r}, trigger={self.trigger!r})"


class StepRecord:
    """The steps a writer wrote, kept compactly as runs of equally spaced steps.

    ``state_dict`` stores :meth:`to_array` (one ``(first, stride, count)`` row per run), so a
    checkpoint of a run writing every 10 steps for a million steps holds one row.
    """

    def __init__(self, steps=()):
        self.runs = []
        for s in steps:
            self.add(s)

    def add(self, step) -> None:
        """Record ``step`` (after the previous ones)."""
        step = int(step)
        if self.runs:
            first, stride, count = self.runs[-1]
            if count == 1 and step > first:
                self.runs[-1] = [first, step - first, 2]
                return
            if count > 1 and step == first + stride * count:
                self.runs[-1][2] += 1
                return
        self.runs.append([step, 0, 1])

    def __len__(self) -> int:
        return sum(r[2] for r in self.runs)

    @property
    def last(self):
        """The last step recorded (``None`` when empty)."""
        if not self.runs:
            return None
        first, stride, count = self.runs[-1]
        return first + stride * (count - 1)

    def steps(self) -> list:
        """Every step recorded, in order."""
        out = []
        for first, stride, count in self.runs:
            out.extend(range(first, first + stride * count, stride) if stride else [first])
        return out

    def to_array(self) -> np.ndarray:
        """``(runs, 3)`` int64 array of ``(first, stride, count)``."""
        return np.array(self.runs, dtype=np.int64).reshape(-1, 3)

    @classmethod
    def from_array(cls, a) -> "StepRecord":
        """The record of :meth:`to_array` output."""
        r = cls()
        r.runs = [[int(x) for x in row] for row in np.asarray(a, dtype=np.int64).reshape(-1, 3)]
        return r

    def state(self, what: str) -> dict:
        """The ``state_dict`` of a file writer: ``{what: n, "last_step": s}`` and the steps."""
        last = self.last
        return {"arrays": {"steps": self.to_array()},
                "attrs": {what: len(self), "last_step": -1 if last is None else last}}


def saved_steps(state):
    """The steps a saved ``state_dict`` says were written (``None``: no record, an older
    checkpoint)."""
    if not state or "steps" not in state.get("arrays", {}):
        return None
    return StepRecord.from_array(state["arrays"]["steps"]).steps()


def describe_steps(steps, limit: int = 6) -> str:
    """``"0–400 (41), 450"``: sorted ``steps`` as runs of equal spacing, at most ``limit``
    runs shown."""
    groups = []
    for s in sorted(int(x) for x in steps):
        g = groups[-1] if groups else None
        if g is not None and (len(g) == 1 or s - g[-1] == g[1] - g[0]):
            g.append(s)
        else:
            groups.append([s])
    parts = [str(g[0]) if len(g) == 1 else f"{g[0]}, {g[1]}" if len(g) == 2
             else f"{g[0]}–{g[-1]} ({len(g)})" for g in groups[:limit]]
    if len(groups) > limit:
        parts.append(f"… ({sum(len(g) for g in groups)} in all)")
    return ", ".join(parts)


def dropped_and_compared(label: str, noun: str, late, repeated, expected, kept,
                         resume_step) -> list:
    """The notes of a repaired file: ``late`` rows or frames (``noun``: ``"row"``,
    ``"frame"``) after the checkpoint's step and ``repeated`` ones dropped, then
    :func:`compare_steps` of the steps ``kept``."""
    notes = []
    if late:
        notes.append(f"{label}: {len(late)} {noun}(s) after the checkpoint's step "
                     f"{resume_step} dropped (steps {describe_steps(late)})")
    if repeated:
        notes.append(f"{label}: {len(repeated)} repeated {noun}(s) of steps "
                     f"{describe_steps(repeated)} dropped (the first of each kept)")
    return notes + compare_steps(label, noun + "s", expected, kept, resume_step)


def compare_steps(label: str, what: str, expected, found, resume_step) -> list:
    """Notes on the steps ``found`` in a file against those ``expected`` by the checkpoint's
    record (both up to ``resume_step``): which are missing, which are not in the record."""
    if expected is None:
        return []
    expected = [s for s in expected if resume_step is None or s <= resume_step]
    have = set(found)
    missing = [s for s in expected if s not in have]
    unknown = sorted(have - set(expected))
    notes = []
    if missing:
        notes.append(f"{label}: {what} of steps {describe_steps(missing)} are missing "
                     f"({len(missing)} of the {len(expected)} written up to the checkpoint's "
                     f"step {resume_step}); they are lost, the file goes on without them")
    if unknown:
        notes.append(f"{label}: {what} of steps {describe_steps(unknown)} are not in the "
                     f"checkpoint's record (another run's?); kept them")
    return notes


def umask_mode(path) -> None:
    """Give ``path`` the permissions a new file gets (``0o666`` less the umask)."""
    mask = os.umask(0)
    os.umask(mask)
    os.chmod(path, 0o666 & ~mask)


def register_writer(cls):
    """Class decorator: make ``cls`` the writer of ``[output.<cls.name>]``."""
    if not (isinstance(cls, type) and issubclass(cls, Writer)):
        raise InputError(f"register_writer: {cls!r} is not a dissipy.io.Writer subclass")
    name = cls.name
    if not isinstance(name, str) or not name.isidentifier() or name in ("directory",
                                                                        "checkpoint"):
        raise InputError(f"{cls.__name__}.name = {name!r}: expected an identifier (not "
                         "'directory' or 'checkpoint')")
    if cls.section is None:
        raise InputError(f"{cls.__name__}.section: the pydantic model of [output.{name}] "
                         "(e.g. dissipy.io.sections.EverySection)")
    old = _REGISTRY.get(name)
    if old is not None and (old.__module__, old.__qualname__) != (cls.__module__,
                                                                   cls.__qualname__):
        raise InputError(f"writer name {name!r} is taken by {old.__module__}.{old.__qualname__}")
    _REGISTRY[name] = cls
    return cls


def registered_writers() -> dict:
    """``{name: Writer class}`` of the ``[output.<name>]`` writers, in registration order."""
    from .. import io  # noqa: F401 - the built-in writers register on import
    return dict(_REGISTRY)
