"""Truncated (optionally shifted) Lennard-Jones.

``U(r) = 4 eps [(sigma/r)^12 - (sigma/r)^6] - U_shift`` for ``r < r_c``, with
``U_shift = U_LJ(r_c)`` when ``shift`` is true (energy continuous at the cut-off; forces are
unchanged) and 0 otherwise.
"""

import numba as nb
import numpy as np

from ... import validation as v
from ..pair import NPARAM, PairForce


@nb.njit(cache=True, inline="always")
def evaluate(r, prm, tables):
    """``(U, F, d2U/dr2)`` at ``r < r_c``; ``prm = [r_c, eps, sigma, U_shift]``."""
    eps = prm[1]
    sig = prm[2]
    inv = sig / r
    s6 = inv * inv * inv
    s6 = s6 * s6
    s12 = s6 * s6
    u = 4.0 * eps * (s12 - s6) - prm[3]
    f = 24.0 * eps * (2.0 * s12 - s6) / r
    d2u = 4.0 * eps * (156.0 * s12 - 42.0 * s6) / (r * r)
    return u, f, d2u


class LennardJones(PairForce):
    """Lennard-Jones ``4 eps [(sigma/r)^12 - (sigma/r)^6]``, truncated at ``r_cut``.

    Per-pair parameters: ``epsilon`` [energy] (>= 0), ``sigma`` [length] (> 0),
    ``r_cut`` [length] (default 2.5 sigma), ``shift`` (bool, default True).
    """

    name = "lj"
    style_id = 1
    param_spec = {
        "epsilon": (v.nonnegative_real, None),
        "sigma": (v.positive_real, None),
        "r_cut": (v.positive_real, -1.0),
        "shift": (lambda name, x: bool(x), True),
    }

    def pack(self, values, where):
        rc = values["r_cut"] if values["r_cut"] > 0 else 2.5 * values["sigma"]
        row = np.zeros(NPARAM)
        row[0] = rc
        row[1] = values["epsilon"]
        row[2] = values["sigma"]
        if values["shift"]:
            s6 = (values["sigma"] / rc) ** 6
            row[3] = 4.0 * values["epsilon"] * (s6 * s6 - s6)
        return row
