"""Pairwise DPD fluctuation/dissipation (the DPD thermostat): parameters and pair kernels.

Conventions (see :mod:`dissipy.state.geometry` for the sign of ``r_ij``):

* weight ``chi(r) = (1 - r/r_c)^s`` for ``r < r_c`` (``s = 1``: Groot–Warren); the friction
  acts with ``chi^2`` and the noise with ``chi``;
* parallel friction ``gamma`` on ``e_ij e_ij^T v_ij`` and, optionally, perpendicular friction
  ``gamma_perp`` on ``(I - e_ij e_ij^T) v_ij`` (transverse DPD, Junghans et al. 2008);
* fluctuation–dissipation: ``sigma^2 = 2 gamma k_B T`` and ``sigma_perp^2 = 2 gamma_perp k_B T``
  (k_B = 1), so the dynamics leaves ``exp(-H/k_B T)`` (at fixed total momentum) invariant;
* the noise of a pair is drawn from Philox keyed on (seed, stream, step) and counted by the
  pair's tags (:mod:`dissipy.random.philox`): ``xi_ij = xi_ji``.

References: P. J. Hoogerbrugge and J. M. V. A. Koelman, Europhys. Lett. 19, 155 (1992);
P. Español and P. Warren, Europhys. Lett. 30, 191 (1995); R. D. Groot and P. B. Warren,
J. Chem. Phys. 107, 4423 (1997).
"""

import numba as nb
import numpy as np

from .. import validation as v
from .declare import Param, indices, pack_row
from .parameters import TypePairParameters

#: the per-pair parameters of the DPD thermostat, declared once
PARAMS = (
    Param("gamma", v.nonnegative_real, "mass/time", type_doc="number ≥ 0",
          doc="Parallel friction γ; σ = √(2 γ k_B T)"),
    Param("gamma_perp", v.nonnegative_real, "mass/time", 0.0, type_doc="number ≥ 0",
          doc="Perpendicular (transverse) friction"),
    Param("r_cut", v.positive_real, "length", 1.0, type_doc="number > 0",
          doc="Cut-off of the weight function (give it in real/metal)"),
    Param("exponent", v.positive_real, "1", 1.0, type_doc="number > 0",
          doc="s in the weight `(1 − r/r_c)^s`"),
)
#: the kernel row of a type pair (``sigma``, ``sigma_perp``: derived, ``sqrt(2 gamma kT)``)
COLUMNS = ("r_cut", "gamma", "gamma_perp", "sigma", "sigma_perp", "exponent")
TH_RCUT, TH_GAMMA, TH_GAMMA_PERP, TH_SIGMA, TH_SIGMA_PERP, TH_EXPONENT = indices(
    COLUMNS, "r_cut", "gamma", "gamma_perp", "sigma", "sigma_perp", "exponent")
NTHERMO = len(COLUMNS)


@nb.njit(cache=True, inline="always")
def weight(r, rc, s):
    """``chi(r) = (1 - r/r_c)^s`` (valid for ``r < r_c``)."""
    x = 1.0 - r / rc
    if s == 1.0:
        return x
    return x ** s


class DPDThermostat:
    """Pairwise friction and noise of DPD at temperature ``kT``.

    Parameters
    ----------
    types : sequence of str, optional
        Informative; checked against the state when the simulation starts.
    kT : float
        Thermostat temperature [energy] (k_B = 1).
    noise : {"gaussian", "uniform"}
        Gaussian noise, or uniform noise of unit variance (Groot–Warren's choice).

    Notes
    -----
    Per-pair parameters (``thermostat.params[("A", "B")] = {...}``):
    ``gamma`` [mass/time] (>= 0), ``gamma_perp`` [mass/time] (>= 0, default 0),
    ``r_cut`` [length] (default 1), ``exponent`` s of the weight (> 0, default 1).
    """

    #: the per-pair parameters (module :data:`PARAMS`)
    PARAMS = PARAMS

    def __init__(self, types=None, kT: float = 1.0, noise: str = "gaussian"):
        self.types = None if types is None else list(types)
        self.kT = v.positive_real("DPDThermostat.kT", kT)
        self.noise = v.one_of("DPDThermostat.noise", noise, ("gaussian", "uniform"))
        self.params = TypePairParameters(PARAMS, "DPDThermostat")

    @property
    def gaussian(self) -> bool:
        """Whether the noise is Gaussian."""
        return self.noise == "gaussian"

    def compile(self, type_names) -> np.ndarray:
        """Dense ``(nt, nt, NTHERMO)`` kernel parameters, with ``sigma`` derived from ``gamma``."""
        def pack(p, where):
            return pack_row(COLUMNS, NTHERMO, p, {
                "sigma": np.sqrt(2.0 * p["gamma"] * self.kT),
                "sigma_perp": np.sqrt(2.0 * p["gamma_perp"] * self.kT)})

        return self.params.dense(type_names, NTHERMO, pack)

    def to_dict(self) -> dict:
        """Plain-data description."""
        return {"kT": self.kT, "noise": self.noise, "params": self.params.to_dict()}
