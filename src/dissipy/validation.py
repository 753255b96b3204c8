"""Small declarative checks for user input (in the spirit of HOOMD's typeconverter).

Each check returns the converted value or raises :class:`~dissipy.errors.InputError` whose
message names the field, the value received and what would be valid.
"""

import math

import numpy as np
from collections.abc import Iterable

from .errors import InputError


def real(name: str, value) -> float:
    """Return ``value`` as a finite float."""
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise InputError(f"{name} = {value!r}: expected a real number") from None
    if not math.isfinite(x):
        raise InputError(f"{name} = {value!r}: expected a finite real number")
    return x


def positive_real(name: str, value) -> float:
    """Return ``value`` as a float > 0."""
    x = real(name, value)
    if x <= 0.0:
        raise InputError(f"{name} = {value!r}: must be > 0")
    return x


def nonnegative_real(name: str, value) -> float:
    """Return ``value`` as a float >= 0."""
    x = real(name, value)
    if x < 0.0:
        raise InputError(f"{name} = {value!r}: must be >= 0")
    return x


def integer(name: str, value, minimum: int | None = None) -> int:
    """Return ``value`` as an int (bools refused), optionally >= ``minimum``."""
    if isinstance(value, bool) or not isinstance(value, (int,)) and not (
        hasattr(value, "__index__")
    ):
        raise InputError(f"{name} = {value!r}: expected an integer")
    v = int(value)
    if minimum is not None and v < minimum:
        raise InputError(f"{name} = {value!r}: must be an integer >= {minimum}")
    return v


def seed(name: str, value) -> int:
    """Return a random seed: an integer in [0, 2**32)."""
    if value is None:
        raise InputError(
            f"{name} is not set: dissipy never uses implicit random state; "
            "give an integer seed in [0, 4294967295]"
        )
    v = integer(name, value, minimum=0)
    if v >= 2**32:
        raise InputError(f"{name} = {value!r}: must be < 2**32 = 4294967296")
    return v


def one_of(name: str, value, allowed: Iterable):
    """Return ``value`` if it is one of ``allowed``."""
    allowed = list(allowed)
    if value not in allowed:
        raise InputError(f"{name} = {value!r}: must be one of {', '.join(map(repr, allowed))}")
    return value


def real_vector(name: str, values, positive: bool = False, allow_scalar: bool = False,
                hint: str = "") -> np.ndarray:
    """Return ``values`` as a non-empty 1-D float array of finite (optionally > 0) numbers.

    The error names the first bad entry (``name[k] = value``); ``hint`` is appended to the
    shape error.
    """
    try:
        a = np.asarray(values, dtype=float)
    except (TypeError, ValueError):
        raise InputError(f"{name} = {values!r}: expected a list of real numbers") from None
    if allow_scalar and a.ndim == 0:
        a = a.reshape(1)
    if a.ndim != 1 or a.size == 0:
        raise InputError(f"{name}: expected a non-empty 1-D list, got shape {a.shape}{hint}")
    ok = np.isfinite(a) & (a > 0.0) if positive else np.isfinite(a)
    bad = np.flatnonzero(~ok)
    if bad.size:
        k = int(bad[0])
        need = "a finite real number > 0" if positive else "a finite real number"
        raise InputError(f"{name}[{k}] = {float(a[k])!r}: must be {need}")
    return a
