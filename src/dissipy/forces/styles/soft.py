"""Groot–Warren soft repulsion.

``U(r) = (a r_c / 2) (1 - r/r_c)^2``, ``F(r) = a (1 - r/r_c)`` for ``r < r_c``.

Reference: R. D. Groot and P. B. Warren, J. Chem. Phys. 107, 4423 (1997).
"""

import numba as nb

from ... import validation as v
from ..declare import Param, indices
from ..pair import PairForce

PARAMS = (
    Param("a", v.nonnegative_real, "force", type_doc="number ≥ 0", doc="Repulsion amplitude"),
    Param("r_cut", v.positive_real, "length", 1.0, type_doc="number > 0", doc="Cut-off r_c"),
)
#: the kernel row
COLUMNS = ("r_cut", "a")
RC, A = indices(COLUMNS, "r_cut", "a")


@nb.njit(cache=True, inline="always")
def evaluate(r, prm, tables):
    """``(U, F, d2U/dr2)`` at ``r < r_c``; ``prm = [r_c, a]``."""
    rc = prm[RC]
    a = prm[A]
    x = 1.0 - r / rc
    return 0.5 * a * rc * x * x, a * x, a / rc


class SoftRepulsion(PairForce):
    """Groot–Warren soft repulsion, ``F = a (1 - r/r_c) e_ij``.

    Per-pair parameters: ``a`` [energy/length] (>= 0), ``r_cut`` [length] (default 1).
    Zero at the cut-off; no shift needed.
    """

    name = "soft"
    summary = "`F = a (1 - r/r_c)`"
    PARAMS = PARAMS
    COLUMNS = COLUMNS


STYLE = SoftRepulsion
