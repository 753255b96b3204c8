"""Groot–Warren soft repulsion.

``U(r) = (a r_c / 2) (1 - r/r_c)^2``, ``F(r) = a (1 - r/r_c)`` for ``r < r_c``.

Reference: R. D. Groot and P. B. Warren, J. Chem. Phys. 107, 4423 (1997).
"""

import numba as nb

from ... import validation as v
from ..pair import NPARAM, PairForce
import numpy as np


@nb.njit(cache=True, inline="always")
def evaluate(r, prm, tables):
    """``(U, F, d2U/dr2)`` at ``r < r_c``; ``prm = [r_c, a]``."""
    rc = prm[0]
    a = prm[1]
    x = 1.0 - r / rc
    return 0.5 * a * rc * x * x, a * x, a / rc


class SoftRepulsion(PairForce):
    """Groot–Warren soft repulsion, ``F = a (1 - r/r_c) e_ij``.

    Per-pair parameters: ``a`` [energy/length] (>= 0), ``r_cut`` [length] (default 1).
    Zero at the cut-off; no shift needed.
    """

    name = "soft"
    style_id = 0
    param_spec = {"a": (v.nonnegative_real, None), "r_cut": (v.positive_real, 1.0)}

    def pack(self, values, where):
        row = np.zeros(NPARAM)
        row[0] = values["r_cut"]
        row[1] = values["a"]
        return row
