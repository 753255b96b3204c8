"""Exceptions raised by dissipy.

Every check on user input happens in Python, before any kernel runs, and raises
:class:`InputError` with a message naming the field, the value and what would be valid.
Failures detected during a run (NaN, a particle leaving a non-periodic box, a negative
internal energy) raise :class:`SimulationError` with the step at which they happened.

Both carry, as data, what they are about, so that callers choose what to do without reading
the message: an :class:`InputError` its ``key`` (an input-file key path, set by
:mod:`dissipy.config`), ``param`` (the Python-API parameter, e.g. ``"r_cut"`` or ``"box"``),
``pair`` (the type pair of a per-pair parameter) and ``owner`` (the name of the modifier that
raised it); a :class:`SimulationError` its ``kind`` (one of :data:`SIMULATION_ERROR_KINDS`).
"""

from dataclasses import dataclass


#: what a :class:`SimulationError` is about
SIMULATION_ERROR_KINDS = (
    "nan",              # positions or velocities became NaN or infinite
    "left_box",         # a particle left the box along a non-periodic axis
    "force",            # a pair force became NaN or infinite (e.g. two particles at r = 0)
    "temperature",      # the kinetic temperature exceeded run.max_temperature
    "internal_energy",  # an internal energy left the domain of its state law (DPDE, SDPD)
    "modifier",         # a wall, a reaction or a Hugoniostat cannot go on
    "other",
)


class InputError(ValueError):
    """Invalid user input: a parameter, a type name, a file.

    ``key``, ``param``, ``pair`` and ``owner`` (keyword-only, optional) say what the error is
    about (module docstring); the message is unchanged by them.
    """

    def __init__(self, message: str = "", *, key: str | None = None, param: str | None = None,
                 pair: tuple | None = None, owner: str | None = None):
        super().__init__(message)
        self.key = key
        self.param = param
        self.pair = pair
        self.owner = owner

    def __reduce__(self):  # keep the data through pickling (worker processes)
        return (_rebuild, (type(self), self.args, self.__dict__))


class SimulationError(RuntimeError):
    """The run cannot continue: the state became invalid at some step (``kind``: what)."""

    def __init__(self, message: str, step: int | None = None, kind: str = "other"):
        super().__init__(message if step is None else f"step {step}: {message}")
        assert kind in SIMULATION_ERROR_KINDS, kind
        self.step = step
        self.kind = kind

    def __reduce__(self):
        return (_rebuild, (type(self), self.args, self.__dict__))


def _rebuild(cls, args, state):
    """Unpickle an error without calling its ``__init__`` again."""
    exc = cls.__new__(cls)
    exc.args = args
    exc.__dict__.update(state)
    return exc


# ------------------------------------------------------------------- input problems
_MISSING = object()
MAX_SHOWN = 20


@dataclass(frozen=True)
class Problem:
    """One thing wrong with the input.

    Parameters
    ----------
    path : str
        Key path, e.g. ``"dynamics.timestep"`` or ``"pair.soft[0].a"`` (empty: the whole file).
    message : str
        What is wrong and what would be valid.
    value : object, optional
        The offending value, shown as ``path = value``.
    """

    path: str
    message: str
    value: object = _MISSING

    def __str__(self) -> str:
        where = self.path or "input"
        if self.value is not _MISSING:
            shown = repr(self.value)
            if len(shown) > 60:
                shown = shown[:57] + "..."
            where = f"{where} = {shown}"
        return f"{where}: {self.message}"


class ConfigError(InputError):
    """The input cannot be run; ``problems`` lists everything found.

    Parameters
    ----------
    problems : list of Problem
    source : str
        The input file (for the heading).
    """

    def __init__(self, problems, source: str = "input"):
        self.problems = list(problems)
        self.source = source
        super().__init__(self.render())

    def render(self) -> str:
        """The one-screen message: a heading, then one line per problem."""
        n = len(self.problems)
        head = f"{self.source}: {n} problem{'s' if n != 1 else ''} found"
        lines = [head] + [f"  {p}" for p in self.problems[:MAX_SHOWN]]
        if n > MAX_SHOWN:
            lines.append(f"  ... and {n - MAX_SHOWN} more")
        return "\n".join(lines)
