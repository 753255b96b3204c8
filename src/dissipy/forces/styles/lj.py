"""Truncated (optionally shifted) Lennard-Jones.

``U(r) = 4 eps [(sigma/r)^12 - (sigma/r)^6] - U_shift`` for ``r < r_c``, with
``U_shift = U_LJ(r_c)`` when ``shift`` is true (energy continuous at the cut-off; forces are
unchanged) and 0 otherwise.
"""

import numba as nb

from ... import validation as v
from ..declare import Param, indices
from ..pair import PairForce

PARAMS = (
    Param("epsilon", v.nonnegative_real, "energy", type_doc="number ≥ 0", doc="Well depth ε"),
    Param("sigma", v.positive_real, "length", type_doc="number > 0", doc="Diameter σ"),
    Param("r_cut", v.positive_real, "length", -1.0, type_doc="number > 0", default_doc="2.5 σ",
          doc="Cut-off"),
    Param("shift", lambda name, x: bool(x), "bool", True, type_doc="bool",
          doc="Shift the energy to 0 at `r_cut`"),
)
#: the kernel row (``u_shift``: derived from the parameters)
COLUMNS = ("r_cut", "epsilon", "sigma", "u_shift")
EPS, SIG, USHIFT = indices(COLUMNS, "epsilon", "sigma", "u_shift")


@nb.njit(cache=True, inline="always")
def evaluate(r, prm, tables):
    """``(U, F, d2U/dr2)`` at ``r < r_c``; ``prm = [r_c, eps, sigma, U_shift]``."""
    eps = prm[EPS]
    sig = prm[SIG]
    inv = sig / r
    s6 = inv * inv * inv
    s6 = s6 * s6
    s12 = s6 * s6
    u = 4.0 * eps * (s12 - s6) - prm[USHIFT]
    f = 24.0 * eps * (2.0 * s12 - s6) / r
    d2u = 4.0 * eps * (156.0 * s12 - 42.0 * s6) / (r * r)
    return u, f, d2u


class LennardJones(PairForce):
    """Lennard-Jones ``4 eps [(sigma/r)^12 - (sigma/r)^6]``, truncated at ``r_cut``.

    Per-pair parameters: ``epsilon`` [energy] (>= 0), ``sigma`` [length] (> 0),
    ``r_cut`` [length] (default 2.5 sigma), ``shift`` (bool, default True).
    """

    name = "lj"
    summary = "`4ε[(σ/r)¹² − (σ/r)⁶]`"
    PARAMS = PARAMS
    COLUMNS = COLUMNS

    def derive(self, values, where):
        rc = values["r_cut"] if values["r_cut"] > 0 else 2.5 * values["sigma"]
        u_shift = 0.0
        if values["shift"]:
            s6 = (values["sigma"] / rc) ** 6
            u_shift = 4.0 * values["epsilon"] * (s6 * s6 - s6)
        return {"r_cut": rc, "u_shift": u_shift}


STYLE = LennardJones
