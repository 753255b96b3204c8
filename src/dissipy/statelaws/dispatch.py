"""Kernel side of the state laws: select the law by kind id (the one place that lists them).

Every function takes ``(kind, row, table, eps)`` for one particle (``row``: the type's
``NLAW`` floats, ``table``: its ``(npoints, NTABLE_COLUMNS)`` table) and returns NaN when
``eps`` lies outside the law's domain; callers turn NaN into a flag, never an exception.

Kinds: ``IDEAL = 0`` (:mod:`.ideal`), ``TABULATED = 1`` (:mod:`.tabulated`),
``BOSE_EINSTEIN = 2`` (:mod:`.bose_einstein`), ``GRIDDED = 3`` (:mod:`.gridded`: one of the
others tabulated in ``ln eps`` at set-up); each module documents its row and table.
"""

import math

import numba as nb

from .bose_einstein import (
    BOSE_EINSTEIN,
    bose_einstein_entropy,
    bose_einstein_temperature,
)
from .gridded import (GRIDDED, gridded_entropy, gridded_entropy_and_inverse_temperature,
                      gridded_inverse_temperature)
from .ideal import IDEAL
from .tabulated import TABULATED, tabulated_entropy, tabulated_temperature


@nb.njit(cache=True, inline="always")
def inverse_temperature(kind, row, table, eps):
    """``s'(eps) = 1 / T(eps)`` [1/energy]."""
    if kind == IDEAL:
        if eps > 0.0:
            return row[0] / eps
        return math.nan
    if kind == GRIDDED:
        return gridded_inverse_temperature(row, table, eps)
    if kind == TABULATED:
        return 1.0 / tabulated_temperature(row, table, eps)
    if kind == BOSE_EINSTEIN:
        return 1.0 / bose_einstein_temperature(row, table, eps)
    return math.nan


@nb.njit(cache=True, inline="always")
def entropy(kind, row, table, eps):
    """``s(eps)`` [k_B] (additive constant per law)."""
    if kind == IDEAL:
        if eps > 0.0:
            return row[0] * math.log(eps)
        return math.nan
    if kind == GRIDDED:
        return gridded_entropy(row, table, eps)
    if kind == TABULATED:
        return tabulated_entropy(row, table, eps)
    if kind == BOSE_EINSTEIN:
        return bose_einstein_entropy(row, table, eps)
    return math.nan


@nb.njit(cache=True, inline="always")
def temperature(kind, row, table, eps):
    """``T(eps)`` [energy]."""
    if kind == GRIDDED:
        return 1.0 / gridded_inverse_temperature(row, table, eps)
    if kind == TABULATED:
        return tabulated_temperature(row, table, eps)
    if kind == BOSE_EINSTEIN:
        return bose_einstein_temperature(row, table, eps)
    return 1.0 / inverse_temperature(kind, row, table, eps)


@nb.njit(cache=True, inline="always")
def entropy_and_inverse_temperature(kind, row, table, eps):
    """``(s(eps), 1/T(eps))``, the bits of :func:`entropy` and :func:`inverse_temperature`
    (a tabulated law locates ``eps`` once for both)."""
    if kind == GRIDDED:
        return gridded_entropy_and_inverse_temperature(row, table, eps)
    return entropy(kind, row, table, eps), inverse_temperature(kind, row, table, eps)
