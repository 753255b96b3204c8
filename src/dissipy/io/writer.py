"""The interface of every output writer, and the registry of the ``[output.<name>]`` writers.

A writer is an *operation* (in the sense of HOOMD-blue): it carries a :attr:`Writer.trigger`
(:mod:`dissipy.triggers`) saying at which steps it writes, and it is driven the same way by
the runner (``dissipy run``) and by :meth:`dissipy.Simulation.run`::

    open(directory, units, resume_step)   # once, before the first write
    write(sim)                            # at each step its trigger fires
    flush()                               # files complete up to now (before each checkpoint)
    state_dict() / load_state_dict(d)     # what a checkpoint keeps of it (resume)
    close()

A writer class that declares :attr:`Writer.name` and :attr:`Writer.section` and is decorated
with :func:`register_writer` gets an ``[output.<name>]`` table in the input file, validated by
its ``section`` model; the runner builds it with :meth:`Writer.from_config` and knows nothing
else about it. See ``docs/recipes/writer.md``.
"""

from abc import ABC, abstractmethod
from pathlib import Path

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
        self.is_open = True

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
