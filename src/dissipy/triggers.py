"""Triggers: at which steps an operation (a writer, a callback) acts, as in HOOMD-blue.

A trigger is called with a step number and answers whether the operation acts after that
step; :meth:`Trigger.next_after` gives the next such step, so that a driver (the runner)
can advance straight to it::

    from dissipy.triggers import Periodic
    every_100 = Periodic(100)
    every_100(200), every_100(250), every_100.next_after(250)   # True, False, 300
"""

from abc import ABC, abstractmethod

from . import validation as v
from .errors import InputError


class Trigger(ABC):
    """Base of the triggers: ``trigger(step) -> bool`` and :meth:`next_after`."""
    @abstractmethod
    def __call__(self, step: int) -> bool:
        """Whether the operation acts at ``step``."""

    @abstractmethod
    def next_after(self, step: int) -> int | None:
        """The first step after ``step`` at which the trigger fires (``None``: never)."""


class Periodic(Trigger):
    """Fires at ``phase, phase + period, phase + 2 period, ...``.

    Parameters
    ----------
    period : int
        Steps between two firings (>= 1).
    phase : int
        First step at which it fires (default 0: at every multiple of ``period``).
    """

    def __init__(self, period: int, phase: int = 0):
        self.period = v.integer("period", period, minimum=1)
        self.phase = v.integer("phase", phase, minimum=0)

    def __call__(self, step: int) -> bool:
        return step >= self.phase and (step - self.phase) % self.period == 0

    def next_after(self, step: int) -> int:
        if step < self.phase:
            return self.phase
        return self.phase + ((step - self.phase) // self.period + 1) * self.period

    def __repr__(self) -> str:
        phase = f", phase={self.phase}" if self.phase else ""
        return f"Periodic({self.period}{phase})"

    def __eq__(self, other) -> bool:
        return (isinstance(other, Periodic) and other.period == self.period
                and other.phase == self.phase)

    def __hash__(self) -> int:
        return hash((Periodic, self.period, self.phase))


def as_trigger(value, name: str = "trigger") -> Trigger:
    """A :class:`Trigger` from ``value``: a trigger as it is, an int ``n`` as ``Periodic(n)``."""
    if isinstance(value, Trigger):
        return value
    if isinstance(value, (int,)) and not isinstance(value, bool):
        return Periodic(value)
    raise InputError(f"{name} = {value!r}: expected a dissipy.triggers.Trigger (e.g. "
                     "Periodic(100)) or a period in steps")
