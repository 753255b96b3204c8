"""Fluctuation/dissipation and heat conduction of DPD with energy conservation (DPDE).

Each mesoparticle carries an internal energy ``eps_i`` and an internal temperature
``T_i = 1 / s_i'(eps_i)`` given by the state law of its type (:mod:`dissipy.statelaws`).
For a pair (i, j) within ``r_c`` (conventions of :mod:`dissipy.forces.thermostat`:
``r_ij = q_i - q_j``, ``e_ij = r_ij / r``, ``v_ij = v_i - v_j``, ``u = e_ij . v_ij``,
``chi(r) = (1 - r/r_c)^s``, ``1/mu_ij = 1/m_i + 1/m_j``)::

    dp_i    = [-gamma_ij chi^2 u dt + sigma chi dW_ij] e_ij              (dp_j = -dp_i)
    deps_i  = deps_j = 1/2 [gamma_ij chi^2 u^2 - 1/2 sigma^2 chi^2 / mu_ij] dt
                       - 1/2 sigma chi u dW_ij                          (mechanical part)
    deps_i  = kappa chi^2 (1/T_i - 1/T_j) dt + sqrt(2 kappa) chi dW~_ij  (conduction,
              deps_j = -deps_i, dW~_ji = -dW~_ij)

with the fluctuation-dissipation relation (k_B = 1)::

    sigma fixed,  gamma_ij = sigma^2 beta_ij / 2,  beta_ij = (1/T_i + 1/T_j) / 2.

Optionally a perpendicular part acts on ``w = (I - e e^T) v_ij`` with ``sigma_perp`` and
``gamma_perp,ij = sigma_perp^2 beta_ij / 2`` (transverse DPD, Junghans et al. 2008), and its
heating term ``1/2 [gamma_perp chi^2 |w|^2 - sigma_perp^2 chi^2 / mu_ij] dt
- 1/2 sigma_perp chi w . dW_perp`` (two directions). The mechanical part conserves
``p_i + p_j`` and the pair's energy ``|p_i|^2/2m_i + |p_j|^2/2m_j + eps_i + eps_j``; conduction
conserves ``eps_i + eps_j``. Both leave the measures
``f(H + sum eps) g(sum p) exp(sum_i s_i(eps_i))`` invariant.

References: J. Bonet Avalos and A. D. Mackie, Europhys. Lett. 40, 141 (1997); P. Español,
Europhys. Lett. 40, 631 (1997); G. Stoltz, lecture "A mathematical introduction to
coarse-grained stochastic dynamics" (shared/reference); LAMMPS ``pair dpd/fdt/energy``
(Larentzos et al., Comput. Phys. Commun. 185, 1987 (2014)).

Units: ``sigma`` [force time^(1/2)] (= sqrt(mass energy / time)), ``kappa`` [energy^2/time]
(k_B = 1; it multiplies a difference of inverse temperatures), ``r_cut`` [length].
"""

import numpy as np

from .. import validation as v
from .declare import Param, indices, pack_row
from .thermostat import COLUMNS as TH_COLUMNS
from .thermostat import NTHERMO
from .parameters import TypePairParameters

#: the per-pair parameters of DPDE, declared once
PARAMS = (
    Param("sigma", v.nonnegative_real, "sqrt(mass*energy/time)", type_doc="number ≥ 0",
          doc="Noise amplitude σ (force·time^½); the friction is `σ² (1/T_i + 1/T_j) / 4`"),
    Param("sigma_perp", v.nonnegative_real, "sqrt(mass*energy/time)", 0.0,
          type_doc="number ≥ 0", doc="Perpendicular (transverse) noise amplitude"),
    Param("kappa", v.nonnegative_real, "energy^2/time", 0.0, type_doc="number ≥ 0",
          doc="Heat conduction κ (it multiplies `1/T_i − 1/T_j`, with k_B = 1)"),
    Param("r_cut", v.positive_real, "length", 1.0, type_doc="number > 0",
          doc="Cut-off of the weight function (give it in real/metal)"),
    Param("exponent", v.positive_real, "1", 1.0, type_doc="number > 0",
          doc="s in the weight `(1 − r/r_c)^s`"),
)
#: the kernel row of a type pair (``alpha = sqrt(2 kappa)``: derived). It shares the ``th``
#: array with the DPD thermostat row (:mod:`.thermostat`): r_cut, sigma, sigma_perp and the
#: exponent sit in the same columns, so the loop drivers read the pair geometry and the noise
#: amplitudes the same way for both; the DPD friction columns carry kappa and alpha
COLUMNS = ("r_cut", "kappa", "alpha", "sigma", "sigma_perp", "exponent")
DE_RCUT, DE_KAPPA, DE_ALPHA, DE_SIGMA, DE_SIGMA_PERP, DE_EXPONENT = indices(
    COLUMNS, "r_cut", "kappa", "alpha", "sigma", "sigma_perp", "exponent")
NDPDE = len(COLUMNS)
assert NDPDE == NTHERMO and all(TH_COLUMNS[i] == c for i, c in enumerate(COLUMNS)
                                if c in ("r_cut", "sigma", "sigma_perp", "exponent"))


class DPDEThermostat:
    """Pairwise friction, noise and heat conduction of DPDE (energy-conserving DPD).

    The friction is not given: it follows from ``sigma`` and the internal temperatures of
    the two particles, ``gamma_ij = sigma^2 (1/T_i + 1/T_j) / 4`` (module docstring).

    Parameters
    ----------
    types : sequence of str, optional
        Informative; checked against the state when the simulation starts.
    noise : {"gaussian", "uniform"}
        Gaussian noise, or uniform noise of unit variance (Groot–Warren's choice; refused
        by the Metropolized scheme, whose acceptance test needs the Gaussian density).

    Notes
    -----
    Per-pair parameters (``thermostat.params[("A", "B")] = {...}``):
    ``sigma`` [force time^(1/2)] (>= 0, required), ``sigma_perp`` (>= 0, default 0),
    ``kappa`` [energy^2/time] (>= 0, default 0), ``r_cut`` [length] (default 1),
    ``exponent`` s of the weight (> 0, default 1).

    Examples
    --------
    LAMMPS ``pair_coeff 1 1 25 3.0 1.0 1.0`` of ``dpd/fdt/energy`` (a = 25, sigma = 3,
    kappa = 1, r_c = 1)::

        th = DPDEThermostat()
        th.params[("A", "A")] = dict(sigma=3.0, kappa=1.0, r_cut=1.0)
    """

    #: the per-pair parameters (module :data:`PARAMS`)
    PARAMS = PARAMS

    def __init__(self, types=None, noise: str = "gaussian"):
        self.types = None if types is None else list(types)
        self.noise = v.one_of("DPDEThermostat.noise", noise, ("gaussian", "uniform"))
        self.params = TypePairParameters(PARAMS, "DPDEThermostat")

    @property
    def gaussian(self) -> bool:
        """Whether the noise is Gaussian."""
        return self.noise == "gaussian"

    def compile(self, type_names) -> np.ndarray:
        """Dense symmetric ``(nt, nt, NDPDE)`` kernel rows (layout ``DE_*``)."""
        def pack(p, where):
            return pack_row(COLUMNS, NDPDE, p, {"alpha": np.sqrt(2.0 * p["kappa"])})

        return self.params.dense(type_names, NDPDE, pack)

    def to_dict(self) -> dict:
        """Plain-data description."""
        return {"noise": self.noise, "params": self.params.to_dict()}
