"""Ideal (harmonic, classical) law: ``T = eps / C_v``, ``s = C_v ln eps`` (LAMMPS ``fix eos/cv``).

In the canonical ensemble at temperature T a particle's internal energy then follows
``Gamma(shape C_v + 1, scale k_B T)``: the factor ``exp(s(eps))`` makes the shape ``C_v + 1``.
"""

import numpy as np

from .. import validation as v
from .base import NLAW, NTABLE_COLUMNS, StateLaw

IDEAL = 0


class IdealLaw(StateLaw):
    """``T(eps) = eps / C_v``.

    Parameters
    ----------
    heat_capacity : float
        ``C_v`` [k_B] (> 0).
    """

    kind = IDEAL
    name = "ideal"

    def __init__(self, heat_capacity: float):
        self.heat_capacity_value = v.positive_real("IdealLaw.heat_capacity", heat_capacity)

    def temperature(self, eps):
        """``eps / C_v``."""
        return np.asarray(eps, dtype=float) / self.heat_capacity_value

    def energy(self, temperature):
        """``C_v T``."""
        return self.heat_capacity_value * np.asarray(temperature, dtype=float)

    def entropy(self, eps):
        """``C_v ln eps``."""
        return self.heat_capacity_value * np.log(np.asarray(eps, dtype=float))

    def heat_capacity(self, temperature):
        """``C_v`` (constant)."""
        return np.full_like(np.asarray(temperature, dtype=float), self.heat_capacity_value)

    def pack(self):
        """``row = [C_v]``, no table."""
        row = np.zeros(NLAW)
        row[0] = self.heat_capacity_value
        return row, np.zeros((0, NTABLE_COLUMNS))

    def to_dict(self):
        """Plain-data description."""
        return {"law": self.name, "heat_capacity": self.heat_capacity_value}
