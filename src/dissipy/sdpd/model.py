"""The SDPD model: smoothing kernel, equations of state, viscosities, frozen (wall) types.

Conventions of the SDPD family (stated once here): ``r_ij = q_i - q_j``, ``e_ij = r_ij /
r_ij``, ``v_ij = v_i - v_j``; a particle of type ``A`` has mass ``m = K m*`` (``K`` molecules
of mass ``m*``) and carries an internal energy ``eps_i`` [energy]; k_B = 1 (temperatures in
energy units). The density is the kernel sum ``rho_i = sum_j m_j W(r_ij)`` (self term
included; ``density = "kernel"``) or that sum rescaled so that the particle volumes
``m_i / rho_i`` fill the box exactly (``density = "normalized"``,
:mod:`dissipy.sdpd.density`), and the
energy ``E(q, p, eps) = sum_i eps_i + p_i^2 / (2 m_i)`` is what every scheme conserves
(the conservative part through ``eps_i = eps_i(S_i, rho_i(q))`` at fixed entropies, the
fluctuation/dissipation pair by pair); with walls, frozen particles are a heat bath.
References: Español & Revenga, Phys. Rev. E 67, 026705 (2003); Faure, Maillet, Roussel &
Stoltz, Phys. Rev. E 94, 043305 (2016); Faure & Stoltz, Appl. Math. Mech. 39, 83 (2018).
"""

import numpy as np

from .. import validation as v
from ..errors import InputError
from ..forces.parameters import TypePairParameters
from .eos import EquationsOfState
from .density import density_id
from .reactive import ReactiveEOS
from .smoothing import kernel_id

NVISC = 2


def _viscosity(name, value):
    return v.nonnegative_real(name, value)


class SDPDModel:
    """What an SDPD integrator needs to know about the fluid.

    Parameters
    ----------
    smoothing_length : float
        Support radius ``h`` of the kernel [length] (e.g.
        :func:`dissipy.sdpd.smoothing.smoothing_length`); also the interaction range.
    eos : EquationsOfState or dict
        ``type name -> equation of state`` (:mod:`dissipy.sdpd.eos`).
    viscosity : dict, optional
        Default ``{"eta": ..., "zeta": ...}`` for every pair: shear and bulk viscosities
        [mass/(length time)], ``zeta <= 5 eta/3`` (positive perpendicular friction). Further
        pairs through :attr:`params` (``model.params[("F", "W")] = {...}``).
    kernel : {"lucy", "wendland_c2", "wendland_c4"}
    frozen_types : sequence of str
        Types that never move and keep their internal energy (walls made of particles).
    conductivity : float, optional
        Thermal conductivity ``kappa`` of the fluid, default of every pair [energy/(time
        length temperature)] = [1/(length time)] with k_B = 1 (Fourier's law
        ``q = -kappa grad T``); 0 (the default): no heat conduction. Further pairs through
        :attr:`conduction` (``model.conduction[("F", "W")] = {"kappa": ...}``);
        :mod:`dissipy.sdpd.conduction`.
    density : {"kernel", "normalized"}
        The density estimator (:mod:`dissipy.sdpd.density`): ``"kernel"``, the kernel sum
        ``rho_i = sum_j m_j W(r_ij)``, whose mean over a disordered configuration exceeds
        the mass density ``M/V`` (by an amount that depends on the particle size ``K``:
        the pressure is then not size-consistent); ``"normalized"``, the kernel sums times
        ``g = sum_j (m_j/rho_j) / V``, so that ``sum_i m_i/rho_i = V`` exactly (fully
        periodic boxes only). ``"kernel"`` is the default (older inputs and checkpoints).
    """

    def __init__(self, smoothing_length, eos, viscosity=None, kernel="lucy",
                 frozen_types=(), conductivity=0.0, density="kernel",
                 product_eos=None):
        try:
            self.h = v.positive_real("SDPDModel.smoothing_length", smoothing_length)
        except InputError as exc:
            exc.param = "smoothing_length"
            raise
        self.kernel_name = kernel
        self.kernel = kernel_id(kernel, "SDPDModel.kernel")
        self.density_name = density
        self.density = density_id(density, "SDPDModel.density")
        self.eos = eos if isinstance(eos, EquationsOfState) else EquationsOfState(eos)
        self.product_eos = None if product_eos is None else ReactiveEOS(self.eos, product_eos)
        self.params = TypePairParameters({"eta": (_viscosity, None),
                                          "zeta": (_viscosity, 0.0)}, "SDPDModel")
        if viscosity is not None:
            self.params.default = dict(viscosity)
        if isinstance(frozen_types, str):
            frozen_types = (frozen_types,)
        self.frozen_types = tuple(str(t) for t in frozen_types)
        self.conduction = TypePairParameters({"kappa": (_viscosity, 0.0)}, "SDPDModel.conduction")
        self.conduction.default = {"kappa": conductivity}

    @staticmethod
    def _pack(values, where):
        eta, zeta = values["eta"], values["zeta"]
        if zeta > 5.0 * eta / 3.0:
            raise InputError(f"{where}.zeta = {zeta!r}: must be <= 5 eta/3 = {5 * eta / 3!r} "
                             "(the perpendicular friction 5 eta/3 - zeta would be negative)")
        return [eta, zeta]

    def compile(self, state, viscosity=True):
        """Kernel arrays for ``state``: a dict with ``kind, row, table`` (equations of state),
        ``visc`` (nt, nt, 2), ``frozen_type`` (nt,) bool, ``cut`` (nt, nt), ``kappa`` (nt, nt)
        (thermal conductivities); with ``product_eos`` also ``reactive`` (nt,) bool,
        ``row_reactant`` and ``row_product`` (nt, NEOS) (:mod:`dissipy.sdpd.reactive`).

        With ``viscosity=False`` (SPH, which has no fluctuation/dissipation) unset
        viscosities are not an error (zeros).
        """
        names = state.type_names
        for t in self.frozen_types:
            if t not in names:
                raise InputError(f"SDPDModel.frozen_types: unknown type {t!r}; the state has "
                                 f"types {names}")
        masses = {}
        for k, name in enumerate(names):
            m = state.masses[state.typeid == k]
            if m.size == 0:
                continue
            if not np.all(m == m[0]):
                raise InputError(f"SDPD: the particles of type {name!r} have different masses "
                                 f"({float(m.min())!r} to {float(m.max())!r}); one mass per type is required "
                                 "(the equation of state is per particle of that mass)")
            masses[name] = float(m[0])
        kind, row, table = self.eos.compile(names, masses)
        if viscosity or self.params.default is not None or any(True for _ in self.params.items()):
            visc = self.params.dense(names, NVISC, self._pack)
        else:
            visc = np.zeros((len(names), len(names), NVISC))
        frozen = np.array([n in self.frozen_types for n in names], dtype=np.bool_)
        kappa = np.ascontiguousarray(
            self.conduction.dense(names, 1, lambda p, where: [p["kappa"]])[:, :, 0])
        out = {"kind": kind, "row": row, "table": table, "visc": visc, "frozen_type": frozen,
               "cut": np.full((len(names), len(names)), self.h), "kappa": kappa}
        if self.product_eos is not None:
            unknown = [t for t in self.product_eos.product if t not in names]
            if unknown:
                raise InputError(f"SDPDModel.product_eos: unknown particle types {unknown}; the "
                                 f"state has types {names}", param="eos")
            self.product_eos.check_masses(masses)
            (out["reactive"], out["row_reactant"],
             out["row_product"]) = self.product_eos.compile(names, kind, row)
        return out

    @property
    def reactive(self) -> bool:
        """Whether some type has a product law (reactive SDPD)."""
        return self.product_eos is not None

    def has_conduction(self) -> bool:
        """Whether some type pair has a thermal conductivity > 0."""
        return (self.conduction.default["kappa"] > 0.0
                or any(p["kappa"] > 0.0 for _, p in self.conduction.items()))

    def to_dict(self) -> dict:
        """Plain-data description (``conduction`` only when some pair conducts)."""
        d = {"smoothing_length": self.h, "kernel": self.kernel_name,
             "density": self.density_name,
             "eos": self.eos.to_dict(), "viscosity": self.params.to_dict(),
             "frozen_types": list(self.frozen_types)}
        if self.has_conduction():
            d["conduction"] = self.conduction.to_dict()
        if self.product_eos is not None:
            d["product_eos"] = self.product_eos.to_dict()
        return d


__all__ = ["SDPDModel"]
