"""Exceptions raised by dissipy.

Every check on user input happens in Python, before any kernel runs, and raises
:class:`InputError` with a message naming the field, the value and what would be valid.
Failures detected during a run (NaN, a particle leaving a non-periodic box, a negative
internal energy) raise :class:`SimulationError` with the step at which they happened.
"""


class InputError(ValueError):
    """Invalid user input: a parameter, a type name, a file."""


class SimulationError(RuntimeError):
    """The run cannot continue: the state became invalid at some step."""

    def __init__(self, message: str, step: int | None = None):
        super().__init__(message if step is None else f"step {step}: {message}")
        self.step = step
