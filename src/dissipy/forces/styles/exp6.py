"""Exp-6 (modified Buckingham) potential with a repulsive inner guard.

For ``r_inner < r < r_c``::

    U(r) = eps / (alpha - 6) * { 6 exp[alpha (1 - r/R_m)] - alpha (R_m/r)^6 } - U_shift
    F(r) = -dU/dr = 6 alpha eps / (alpha - 6) * { exp[alpha (1 - r/R_m)] / R_m - R_m^6 / r^7 }

``U`` has its minimum ``-eps`` at ``R_m`` (for ``alpha > 7``; see below) and ``U_shift = U(r_c)``
when ``shift`` is true (energy continuous at the cut-off; forces unchanged), else 0.

The small-r turnover and the guard
----------------------------------
The ``-(R_m/r)^6`` term eventually beats the exponential: below ``R_m`` the potential rises to a
maximum at ``r_max`` (the root of ``F(r) = 0`` in ``(0, R_m)``, i.e. of
``alpha (1 - x) + 7 ln x = 0`` with ``x = r/R_m``) and then falls to ``-inf`` as ``r -> 0``, with an
*attractive* force. A pair pushed inside ``r_max`` (which happens in shock and other
high-compression simulations, and with a large time step) would collapse onto itself. So for
``r <= r_inner`` the potential is replaced by the quadratic wall::

    d = r_inner - r
    U(r) = U_i + F_i d + k d^2,   F(r) = F_i + 2 k d,   d2U/dr2 = 2 k

where ``U_i = U(r_inner)`` and ``F_i = max(F(r_inner), 0)`` are those of the (shifted) Exp-6 at
``r_inner``. Hence ``U`` and ``F`` are continuous at ``r_inner`` (C1; ``d2U/dr2`` jumps there),
``F >= F_i >= 0`` and grows linearly as ``r -> 0`` (``F > 0`` on ``(0, r_inner)``), and
``U(0) = U_i + F_i r_inner + k r_inner^2`` and ``F(0)`` are finite. ``F_i`` is clamped at zero
only to absorb the rounding in ``F(r_max)``, which is 0 up to the root finder's tolerance.

* ``r_inner`` (default: ``r_max``, located with :func:`scipy.optimize.brentq` in :meth:`Exp6.pack`)
  may be set by the user to any value in ``[r_max, R_m]``, where ``F >= 0``.
* ``inner_stiffness`` ``k`` [energy/length^2] (default: ``3 alpha^2 eps / ((alpha - 6) R_m^2)
  * exp[alpha (1 - r_inner/R_m)]``, half the curvature of the repulsive exponential term
  ``6 eps/(alpha - 6) exp[alpha (1 - r/R_m)]`` at ``r_inner``): inside ``r_inner`` the wall keeps
  the stiffness that the physical (Born-Mayer) repulsion has there, without the spurious
  ``-r^-6`` collapse. The energy at ``r_max`` is already very large (about ``7e3 eps`` for
  ``alpha = 13``), so pairs reach the wall only in extreme events; the wall is there to keep them
  apart with a finite, repulsive force, not to be physically accurate.

``alpha`` must exceed 7: for ``6 < alpha <= 7``, ``d2U/dr2(R_m) = 6 alpha (alpha - 7) eps /
((alpha - 6) R_m^2) <= 0``, so ``R_m`` is not a minimum and there is no repulsive wall to guard.

Parameter row (``NPARAM = 8``): ``[r_c, eps, alpha, R_m, U_shift, r_inner, k, r_max]``
(``r_max`` is informative; the kernel does not use it).
"""

import math

import numba as nb
import numpy as np

from ... import validation as v
from ...errors import InputError
from ..declare import Param, indices
from ..pair import PairForce

#: the kernel row (``u_shift``, ``r_max`` derived; ``r_cut``, ``r_inner``, ``inner_stiffness``
#: replaced by their defaults when not given)
COLUMNS = ("r_cut", "epsilon", "alpha", "r_m", "u_shift", "r_inner", "inner_stiffness", "r_max")
EPS, ALPHA, RM, USHIFT, RI, K = indices(COLUMNS, "epsilon", "alpha", "r_m", "u_shift", "r_inner",
                                        "inner_stiffness")


@nb.njit(cache=True, inline="always")
def _raw(r, eps, alpha, rm):
    """Unshifted Exp-6 ``(U, F, d2U/dr2)``."""
    pre = eps / (alpha - 6.0)
    ex = math.exp(alpha * (1.0 - r / rm))
    q = rm / r
    q6 = q * q * q
    q6 = q6 * q6
    u = pre * (6.0 * ex - alpha * q6)
    f = 6.0 * alpha * pre * (ex / rm - q6 / r)
    d2u = 6.0 * alpha * pre * (alpha * ex / (rm * rm) - 7.0 * q6 / (r * r))
    return u, f, d2u


@nb.njit(cache=True, inline="always")
def evaluate(r, prm, tables):
    """``(U, F, d2U/dr2)`` at ``r < r_c``; ``prm = [r_c, eps, alpha, R_m, U_shift, r_inner, k, r_max]``."""
    eps = prm[EPS]
    alpha = prm[ALPHA]
    rm = prm[RM]
    ushift = prm[USHIFT]
    ri = prm[RI]
    if r <= ri:
        k = prm[K]
        ui, fi, _ = _raw(ri, eps, alpha, rm)
        if fi < 0.0:
            fi = 0.0
        d = ri - r
        return ui - ushift + (fi + k * d) * d, fi + 2.0 * k * d, 2.0 * k
    u, f, d2u = _raw(r, eps, alpha, rm)
    return u - ushift, f, d2u


def _u_raw(r, eps, alpha, rm):
    return eps / (alpha - 6.0) * (6.0 * math.exp(alpha * (1.0 - r / rm)) - alpha * (rm / r) ** 6)


def turnover_radius(alpha: float, r_m: float) -> float:
    """``r_max``: where the Exp-6 has its maximum (``F = 0``) below ``R_m``; needs ``alpha > 7``."""
    # lazy: scipy takes ~0.3 s to import; only this function needs it
    from scipy.optimize import brentq

    def h(x):  # log of (exponential force term / r^-7 force term); zero where F = 0
        return alpha * (1.0 - x) + 7.0 * math.log(x)

    x_hi = 7.0 / alpha                    # h is concave with its maximum (> 0) here
    x_lo = 0.5 * math.exp(-alpha / 7.0)   # h(x_lo) = -alpha x_lo - 7 ln 2 < 0
    x = brentq(h, x_lo, x_hi, xtol=1e-300, rtol=4.0 * np.finfo(float).eps, maxiter=200)
    return x * r_m


def _alpha(name, value):
    x = v.real(name, value)
    if x <= 7.0:
        raise InputError(f"{name} = {value!r}: must be > 7 (for 6 < alpha <= 7 the Exp-6 has "
                         "no minimum at r_m; typical values are 11 to 15)")
    return x


def _auto_positive(name, value):
    """A length or stiffness > 0, or ``None``/-1 for the automatic default."""
    if value is None:
        return -1.0
    return v.positive_real(name, value)


def _boolean(name, value):
    if isinstance(value, (bool, np.bool_)) or (isinstance(value, (int, np.integer)) and value in (0, 1)):
        return bool(value)
    raise InputError(f"{name} = {value!r}: expected True or False")


PARAMS = (
    Param("epsilon", v.nonnegative_real, "energy", type_doc="number ≥ 0", doc="Well depth ε"),
    Param("alpha", _alpha, "1", type_doc="number > 7", doc="Steepness α"),
    Param("r_m", v.positive_real, "length", type_doc="number > 0", doc="Position of the minimum"),
    Param("r_cut", _auto_positive, "length", -1.0, type_doc="number > 0", default_doc="2.5 `r_m`",
          doc="Cut-off"),
    Param("shift", _boolean, "bool", True, type_doc="bool", doc="Subtract `U(r_cut)`"),
    Param("r_inner", _auto_positive, "length", -1.0, type_doc="number in [r_max, r_m]",
          default_doc="turnover radius r_max", doc="Start of the inner quadratic wall"),
    Param("inner_stiffness", _auto_positive, "energy/length^2", -1.0, type_doc="number > 0",
          default_doc="see `exp6.py`", doc="Stiffness k of the inner wall"),
)


class Exp6(PairForce):
    """Exp-6 ``eps/(alpha-6) {6 exp[alpha(1 - r/R_m)] - alpha (R_m/r)^6}`` with a repulsive inner wall.

    Per-pair parameters: ``epsilon`` [energy] (>= 0, well depth), ``alpha`` (> 7, steepness),
    ``r_m`` [length] (> 0, position of the minimum), ``r_cut`` [length] (default ``2.5 r_m``),
    ``shift`` (bool, default True: subtract ``U(r_cut)``), ``r_inner`` [length] (default: the
    turnover radius ``r_max``; a user value must lie in ``[r_max, r_m]``), ``inner_stiffness``
    [energy/length^2] (default: half the curvature of the exponential term at ``r_inner``).
    Below ``r_inner`` the potential is the C1 quadratic wall described in the module docstring.
    """

    name = "exp6"
    summary = "modified Buckingham"
    PARAMS = PARAMS
    COLUMNS = COLUMNS

    def derive(self, values, where):
        eps, alpha, rm = values["epsilon"], values["alpha"], values["r_m"]
        rmax = turnover_radius(alpha, rm)
        ri = values["r_inner"]
        if ri <= 0.0:
            ri = rmax
        elif ri < rmax * (1.0 - 1e-12) or ri > rm:
            raise InputError(f"{where}.r_inner = {values['r_inner']!r}: must lie in [r_max, r_m] = "
                             f"[{rmax:.10g}, {rm:.10g}] (r_max: where U has its maximum; F >= 0 there)",
                             param="r_inner")
        rc = values["r_cut"] if values["r_cut"] > 0.0 else 2.5 * rm
        if rc <= ri:
            raise InputError(f"{where}.r_cut = {rc!r}: must be > r_inner = {ri:.10g}", param="r_cut")
        k = values["inner_stiffness"]
        if k <= 0.0:
            k = 3.0 * alpha * alpha * eps / ((alpha - 6.0) * rm * rm) * math.exp(alpha * (1.0 - ri / rm))
        return {"r_cut": rc, "u_shift": _u_raw(rc, eps, alpha, rm) if values["shift"] else 0.0,
                "r_inner": ri, "inner_stiffness": k, "r_max": rmax}


STYLE = Exp6
