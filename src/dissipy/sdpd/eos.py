"""Equations of state of SDPD mesoparticles (energy formulation): validation, NumPy, packing.

The user gives the fluid per unit mass (``k_B = 1``): specific free energy ``f(rho, T)``,
energy ``e``, entropy ``s``, pressure ``P_f`` and heat capacity ``c = de/dT|_rho``. A particle of
mass ``m`` carries that mass of fluid; its own centre-of-mass motion is an ideal gas (``1.5 T``
of kinetic energy), which with ``kinetic_correction=True`` (``corr = 1``) is taken out of the
internal state so that totals do not depend on the particle size (Faure, Maillet, Roussel &
Stoltz, Phys. Rev. E 94, 043305 (2016); Espanol & Revenga, Phys. Rev. E 67, 026705 (2003))::

    F_p = m f - 1.5 corr T + corr T (1.5 ln T - ln rho),      P = (rho^2/m) dF_p/drho|_T,
    eps = m e - 1.5 corr T,   S = m s - corr (1.5 ln T - ln rho) = -dF_p/dT,
    P = P_f - corr rho T / m,  C = d eps/dT|_rho = m c - 1.5 corr,
    c_s^2 = (dP/drho)_S = P_rho + P_T^2 T m / (rho^2 C)

(the last from ``dS/drho|_T = -(m/rho^2) P_T``, a Maxwell relation of ``F_p``, and
``dS/dT|_rho = C/T``). ``C > 0`` is required: with the correction ``m c > 1.5``.

:class:`IdealGas`, :class:`Tait` and :class:`MieGruneisen` are closed forms of the separable
family ``f = e_c(rho) + c_v T (1 - ln T) - T phi(rho)`` (``e = e_c + c_v T``,
``s = c_v ln T + phi``, ``P_f = rho^2 (e_c' - T phi')``), so ``T = (eps - m e_c)/C`` and on an
isentrope ``T = exp((S - m phi - corr ln rho)/C)``. :class:`FreeEnergy` takes any ``f`` (a
callable or a table, :mod:`.free_energy`) and tabulates it for the kernels.
:class:`EquationsOfState` maps type names to EOS and compiles them for the kernels.
The NumPy methods raise :class:`~dissipy.errors.InputError` outside the domain; kernels
(:mod:`.eos_kernels`) return NaN.
"""

import numpy as np

from .. import validation as v
from ..errors import InputError
from . import free_energy as fe
from .eos_kernels import (
    KIND_IDEAL,
    KIND_MIE_GRUNEISEN,
    KIND_TABLE,
    KIND_TAIT,
    NEOS,
    NTABLE_COLUMNS,
)


def _flag(name, value):
    if not isinstance(value, (bool, np.bool_)):
        raise InputError(f"{name} = {value!r}: expected True or False")
    return bool(value)


class EquationOfState:
    """Base class: one particle type. Subclasses give ``_particle``, ``_solve`` and ``pack``."""

    kind = -1
    name = ""

    def __init__(self, kinetic_correction=True):
        self.kinetic_correction = _flag(f"{type(self).__name__}.kinetic_correction",
                                        kinetic_correction)
        self.corr = 1.0 if self.kinetic_correction else 0.0

    # -- subclass hooks: NaN where invalid
    def _particle(self, T, rho, m):
        """dict ``F, eps, S, P, C, P_rho, P_T`` at ``(T, rho)``."""
        raise NotImplementedError

    def _solve(self, value, rho, m, quantity):
        """``T`` with particle ``eps`` (quantity ``"eps"``) or ``S`` equal to ``value``."""
        raise NotImplementedError

    def _domain(self):
        raise NotImplementedError

    def min_fluid_heat_capacity(self):
        """Smallest ``c`` [k_B / mass] the kernels can meet (for the ``C > 0`` check)."""
        raise NotImplementedError

    def check_mass(self, m, where=""):
        """Refuse a particle mass for which ``C = m c - 1.5 corr <= 0``; return ``m``."""
        m = np.asarray(m, dtype=float)
        label = f"{type(self).__name__}{where}"
        if m.size == 0 or not np.all(np.isfinite(m) & (m > 0)):
            raise InputError(f"{label}: particle mass m = {m!r}: must be finite and > 0",
                             param="eos")
        c = self.min_fluid_heat_capacity()
        mmin = float(np.min(m))
        if mmin * c - 1.5 * self.corr <= 0.0:
            raise InputError(
                f"{label}: particle heat capacity C = m c - 1.5 = {mmin!r} * {c:.6g} - 1.5 = "
                f"{mmin * c - 1.5:.6g} <= 0 for particle mass m = {mmin!r}: with "
                f"kinetic_correction=True C = m c - 1.5 must be > 0; use larger particles "
                f"(m > {1.5 / c:.6g}) or kinetic_correction=False", param="eos")
        return m

    # -- public NumPy API
    def _finish(self, method, out, args):
        bad = ~np.isfinite(out)
        if bad.any():
            k = int(np.flatnonzero(bad.ravel())[0])
            vals = ", ".join(f"{n} = {float(np.broadcast_to(a, out.shape).ravel()[k])!r}"
                             for n, a in args)
            raise InputError(f"{type(self).__name__}.{method}: {vals} (entry {k}) lies outside "
                             f"the domain of the equation of state ({self._domain()})",
                             param="eos")
        return out

    def _inputs(self, x, rho, m):
        m = self.check_mass(m)
        x, rho, m = np.broadcast_arrays(np.asarray(x, float), np.asarray(rho, float), m)
        return x, rho, m

    def _state(self, method, eps, rho, m):
        eps, rho, m = self._inputs(eps, rho, m)
        T = self._finish(method, self._solve(eps, rho, m, "eps"), (("eps", eps), ("rho", rho)))
        return T, self._particle(T, rho, m)

    def temperature(self, eps, rho, m):
        """``T(eps, rho)`` [energy] of a particle of mass ``m``."""
        return self._state("temperature", eps, rho, m)[0]

    def pressure(self, eps, rho, m):
        """Particle pressure ``P(eps, rho) = P_f - corr rho T / m``."""
        return self._state("pressure", eps, rho, m)[1]["P"]

    def heat_capacity(self, eps, rho, m):
        """``C = d eps/dT|_rho = m c - 1.5 corr`` [k_B]."""
        return self._state("heat_capacity", eps, rho, m)[1]["C"]

    def entropy(self, eps, rho, m):
        """``S(eps, rho) = m s - corr (1.5 ln T - ln rho)`` [k_B]."""
        return self._state("entropy", eps, rho, m)[1]["S"]

    def energy(self, T, rho, m):
        """``eps(T, rho) = m e - 1.5 corr T`` (to initialise particles)."""
        T, rho, m = self._inputs(T, rho, m)
        return self._finish("energy", self._particle(T, rho, m)["eps"], (("T", T), ("rho", rho)))

    def free_energy(self, T, rho, m):
        """Particle free energy ``F_p(T, rho)`` [energy]."""
        T, rho, m = self._inputs(T, rho, m)
        return self._finish("free_energy", self._particle(T, rho, m)["F"],
                            (("T", T), ("rho", rho)))

    def energy_from_entropy(self, S, rho, m):
        """``eps(S, rho)``: the isentropic update."""
        S, rho, m = self._inputs(S, rho, m)
        T = self._finish("energy_from_entropy", self._solve(S, rho, m, "S"),
                         (("S", S), ("rho", rho)))
        return self._eps_on_isentrope(T, rho, m, S)

    def _eps_on_isentrope(self, T, rho, m, S):
        return self._particle(T, rho, m)["eps"]

    def sound_speed(self, eps, rho, m):
        """Particle adiabatic sound speed ``sqrt(P_rho + P_T^2 T m / (rho^2 C))``."""
        T, p = self._state("sound_speed", eps, rho, m)
        c2 = p["P_rho"] + p["P_T"] ** 2 * T * m / (rho ** 2 * p["C"])
        if np.any(c2 < 0):
            k = int(np.flatnonzero(np.ravel(c2 < 0))[0])
            raise InputError(f"{type(self).__name__}.sound_speed: c_s^2 = "
                             f"{float(np.ravel(c2)[k])!r} < 0 (entry {k}): mechanically "
                             "unstable state")
        return np.sqrt(c2)

    def pack(self, m=None):
        """``(row (NEOS,), table (n_rho, n_T, NTABLE_COLUMNS))``; ``m`` checked if given."""
        raise NotImplementedError

    def to_dict(self) -> dict:
        """Plain-data description."""
        raise NotImplementedError


class _Separable(EquationOfState):
    """``f = e_c + c_v T (1 - ln T) - T phi``: Murnaghan ``e_c``, ``phi = -R ln rho + G/rho``."""

    def _set(self, cv, rho0=1.0, k0=0.0, n=1.0, pb=0.0, r=0.0, g=0.0):
        self.cv, self.rho0, self.k0, self.n, self.pb, self.r, self.g = cv, rho0, k0, n, pb, r, g

    def _cold(self, rho):
        """``(e_c, P_c, e_c'')``-free closed forms: ``e_c``, ``P_c``, ``dP_c/drho``."""
        rho = np.asarray(rho, float)
        b, x = self.k0 / self.n, rho / self.rho0
        if self.n == 1.0:
            g = np.log(x) / self.rho0
        else:
            g = (x ** (self.n - 1) - 1.0) / ((self.n - 1) * self.rho0)
        e_c = b * g + (b - self.pb) * (1.0 / rho - 1.0 / self.rho0)
        return e_c, b * (x ** self.n - 1.0) + self.pb, self.k0 * x ** (self.n - 1) / self.rho0

    def _phi(self, rho):
        return -self.r * np.log(rho) + self.g / rho

    def fluid(self, rho, T):
        """Per unit mass ``f, e, s, P, c`` (dict), closed forms."""
        rho, T = np.broadcast_arrays(np.asarray(rho, float), np.asarray(T, float))
        e_c, p_c, _ = self._cold(rho)
        phi = self._phi(rho)
        return {"f": e_c + self.cv * T * (1 - np.log(T)) - T * phi, "e": e_c + self.cv * T,
                "s": self.cv * np.log(T) + phi, "P": p_c + T * (self.r * rho + self.g),
                "c": np.full(rho.shape, self.cv)}

    def min_fluid_heat_capacity(self):
        return self.cv

    def _domain(self):
        return "rho > 0 and T = (eps - m e_c(rho)) / C > 0"

    def _particle(self, T, rho, m):
        ok = (T > 0) & (rho > 0)
        T, rho = np.where(ok, T, np.nan), np.where(ok, rho, np.nan)
        e_c, p_c, dp_c = self._cold(rho)
        cap = m * self.cv - 1.5 * self.corr
        f = e_c + self.cv * T * (1 - np.log(T)) - T * self._phi(rho)
        p_t = self.r * rho + self.g - self.corr * rho / m
        return {"F": m * f - 1.5 * self.corr * T + self.corr * T * (1.5 * np.log(T) - np.log(rho)),
                "eps": m * e_c + cap * T,
                "S": cap * np.log(T) + m * self._phi(rho) + self.corr * np.log(rho),
                "P": p_c + T * p_t, "C": cap + 0 * T,
                "P_rho": dp_c + T * self.r - self.corr * T / m, "P_T": p_t}

    def _solve(self, value, rho, m, quantity):
        rho = np.where(rho > 0, rho, np.nan)
        cap = m * self.cv - 1.5 * self.corr
        if quantity == "eps":
            T = (value - m * self._cold(rho)[0]) / cap
        else:
            T = np.exp((value - m * self._phi(rho) - self.corr * np.log(rho)) / cap)
        return np.where(T > 0, T, np.nan)

    def pack(self, m=None):
        """``row = [corr, c_v, rho0, K0, n, P_b, R, G]``, an empty table."""
        if m is not None:
            self.check_mass(m)
        row = np.zeros(NEOS)
        row[:8] = [self.corr, self.cv, self.rho0, self.k0, self.n, self.pb, self.r, self.g]
        return row, np.zeros((1, 1, NTABLE_COLUMNS))


class IdealGas(_Separable):
    """Ideal gas: ``P_f = rho R T``, ``e = c_v T``, ``s = c_v ln T - R ln rho``.

    Parameters
    ----------
    heat_capacity : float
        ``c_v`` [k_B / mass] (> 0).
    gas_constant : float
        ``R = k_B / (molecular mass)`` [k_B / mass] (> 0).
    kinetic_correction : bool
        Subtract the particle's own ideal-gas part (module docstring).
    """

    kind = KIND_IDEAL
    name = "ideal_gas"

    def __init__(self, heat_capacity, gas_constant, *, kinetic_correction=True):
        super().__init__(kinetic_correction)
        self._set(v.positive_real("IdealGas.heat_capacity", heat_capacity),
                  r=v.positive_real("IdealGas.gas_constant", gas_constant))

    def to_dict(self):
        return {"eos": self.name, "heat_capacity": self.cv, "gas_constant": self.r,
                "kinetic_correction": self.kinetic_correction}


class Tait(_Separable):
    """Tait (weakly compressible) fluid with a thermal energy but no thermal pressure.

    ``P_f = (rho0 c0^2 / n) [(rho/rho0)^n - 1] + P_b``, ``e = e_c(rho) + c_v T`` with
    ``e_c = int_{rho0}^{rho} P_f / rho^2``, ``s = c_v ln T``.

    Parameters
    ----------
    density, sound_speed : float
        ``rho0`` [mass/volume] and ``c0`` [length/time] (> 0).
    exponent : float
        ``n >= 1`` (7 for water; 1 is a linear law).
    heat_capacity : float
        ``c_v`` [k_B / mass] (> 0), required.
    background_pressure : float
        ``P_b`` [pressure].
    """

    kind = KIND_TAIT
    name = "tait"

    def __init__(self, density, sound_speed, exponent=7.0, heat_capacity=None,
                 background_pressure=0.0, *, kinetic_correction=True):
        super().__init__(kinetic_correction)
        if heat_capacity is None:
            raise InputError("Tait.heat_capacity is required: c_v [k_B / mass] > 0")
        rho0 = v.positive_real("Tait.density", density)
        c0 = v.positive_real("Tait.sound_speed", sound_speed)
        n = _exponent("Tait.exponent", exponent)
        self._set(v.positive_real("Tait.heat_capacity", heat_capacity), rho0=rho0,
                  k0=rho0 * c0 * c0, n=n, pb=v.real("Tait.background_pressure",
                                                    background_pressure))
        self.c0 = c0

    def to_dict(self):
        return {"eos": self.name, "density": self.rho0, "sound_speed": self.c0,
                "exponent": self.n, "heat_capacity": self.cv, "background_pressure": self.pb,
                "kinetic_correction": self.kinetic_correction}


class MieGruneisen(_Separable):
    """Mie-Gruneisen: Murnaghan cold curve, thermal pressure with ``Gamma rho = Gamma0 rho0``.

    ``P_f = (K0/n) [(rho/rho0)^n - 1] + Gamma0 rho0 c_v T``, ``e = e_c(rho) + c_v T``,
    ``s = c_v ln T + c_v Gamma0 rho0 / rho``.

    Parameters
    ----------
    density : float
        ``rho0`` (> 0).
    bulk_modulus : float
        ``K0`` [pressure] (> 0).
    exponent : float
        Murnaghan ``n = K0' >= 1``.
    gruneisen : float
        ``Gamma0`` (finite).
    heat_capacity : float
        ``c_v`` [k_B / mass] (> 0).
    """

    kind = KIND_MIE_GRUNEISEN
    name = "mie_gruneisen"

    def __init__(self, density, bulk_modulus, exponent, gruneisen, heat_capacity, *,
                 kinetic_correction=True):
        super().__init__(kinetic_correction)
        rho0 = v.positive_real("MieGruneisen.density", density)
        cv = v.positive_real("MieGruneisen.heat_capacity", heat_capacity)
        self.gamma0 = v.real("MieGruneisen.gruneisen", gruneisen)
        self._set(cv, rho0=rho0, k0=v.positive_real("MieGruneisen.bulk_modulus", bulk_modulus),
                  n=_exponent("MieGruneisen.exponent", exponent), g=self.gamma0 * rho0 * cv)

    def to_dict(self):
        return {"eos": self.name, "density": self.rho0, "bulk_modulus": self.k0,
                "exponent": self.n, "gruneisen": self.gamma0, "heat_capacity": self.cv,
                "kinetic_correction": self.kinetic_correction}


def _exponent(name, value):
    n = v.real(name, value)
    if n < 1.0:
        raise InputError(f"{name} = {value!r}: must be >= 1")
    return n


class FreeEnergy(EquationOfState):
    """Any fluid from its specific free energy ``f(rho, T)``, tabulated for the kernels.

    Give either a vectorised callable ``f(rho, T)`` (with ``rho_range`` and ``T_range``) or a
    table ``rho_grid`` (increasing), ``T_grid`` (increasing), ``f_values`` (len(rho), len(T)),
    interpolated by a degree-5 spline (domain: the table's by default). The free energy is
    checked on the kernel grid (finite, ``c > 0``, ``(dP/drho)_T > 0``), then replaced by a
    bicubic Hermite interpolant of its node values and first derivatives
    (:func:`~dissipy.sdpd.free_energy.hermite_table`); kernels and the NumPy methods use that
    interpolant, :meth:`fluid` the original source.

    Parameters
    ----------
    f : callable, optional
        ``f(rho, T)`` [energy / mass].
    rho_grid, T_grid, f_values : array_like, optional
        The table (at least 6 points per axis).
    rho_range, T_range : (float, float), optional
        Kernel domain (required with a callable unless the nodes are given).
    resolution : (int, int)
        Kernel nodes ``(n_rho, n_T)``, default ``(128, 128)`` (at least 4 each).
    spacing : {"linear", "log"}
        Node spacing on both axes.
    rho_nodes, T_nodes : array_like, optional
        Explicit increasing kernel nodes (instead of range, resolution and spacing).
    step : float
        First relative step of the numerical derivatives of a callable (default 0.02).

    Notes
    -----
    ``to_dict`` stores the nodes and the user table if one was given; a callable is not
    serialisable, so its kernel node values are stored instead (4 n_rho n_T numbers) and
    :func:`eos_from_dict` rebuilds it as that interpolant (identical kernel table; ``fluid``
    then evaluates the interpolant). Either way the rebuilt kernel table is bit-identical.
    """

    kind = KIND_TABLE
    name = "free_energy"

    def __init__(self, f=None, *, rho_grid=None, T_grid=None, f_values=None, rho_range=None,
                 T_range=None, resolution=(128, 128), spacing="linear", rho_nodes=None,
                 T_nodes=None, step=0.02, kinetic_correction=True, check=True):
        super().__init__(kinetic_correction)
        table_given = rho_grid is not None or T_grid is not None or f_values is not None
        if (f is None) == (not table_given):
            raise InputError("FreeEnergy: give either f (a callable f(rho, T)) or the table "
                             "rho_grid, T_grid, f_values, not both")
        if table_given:
            self.source = fe.SplineSource(rho_grid, T_grid, f_values)
            rho_range = rho_range or (self.source.rho_grid[0], self.source.rho_grid[-1])
            T_range = T_range or (self.source.T_grid[0], self.source.T_grid[-1])
        else:
            self.source = (f if isinstance(f, fe.HermiteSource)
                           else fe.CallableSource(f, v.positive_real("FreeEnergy.step", step)))
        self.rho_nodes = fe.node_grid("rho", rho_nodes, rho_range, resolution, spacing)
        self.T_nodes = fe.node_grid("T", T_nodes, T_range, resolution, spacing)
        if check:
            fe.check_consistency(self.source, self.rho_nodes, self.T_nodes)
        self.table = fe.hermite_table(self.source, self.rho_nodes, self.T_nodes)
        self.c_min, rho_c, T_c = fe.interpolant_heat_capacity(self.table)
        if not self.c_min > 0:
            raise InputError(f"FreeEnergy: the interpolated heat capacity c = {self.c_min!r} "
                             f"<= 0 at rho = {rho_c:.6g}, T = {T_c:.6g}; refine the grid "
                             "(resolution) or check f")

    def fluid(self, rho, T, interpolated=False):
        """Per unit mass ``f, e, s, P, c, P_rho, P_T`` from the source (or the interpolant)."""
        return fe.derive(fe.HermiteSource(self.table) if interpolated else self.source, rho, T)

    def maxwell_residual(self, points=17):
        """Max relative residual of ``(de/drho)_T = (P - T dP/dT)/rho^2`` on a sample grid."""
        r = self.rho_nodes[np.unique(np.linspace(0, self.rho_nodes.size - 1, points).astype(int))]
        t = self.T_nodes[np.unique(np.linspace(0, self.T_nodes.size - 1, points).astype(int))]
        r, t = np.meshgrid(r[1:-1], t[1:-1], indexing="ij")   # keep the stencils inside
        return fe.maxwell_residual(self.source, r, t)

    def min_fluid_heat_capacity(self):
        return self.c_min

    def _domain(self):
        return (f"rho in [{self.rho_nodes[0]:.6g}, {self.rho_nodes[-1]:.6g}], "
                f"T in [{self.T_nodes[0]:.6g}, {self.T_nodes[-1]:.6g}]")

    def _particle(self, T, rho, m):
        return fe.particle_from_partials(fe.hermite_partials(self.table, rho, T), rho, T, m,
                                         self.corr)

    def _eps_on_isentrope(self, T, rho, m, S):
        return self._particle(T, rho, m)["F"] + T * S      # the kernels' Legendre form

    def _solve(self, value, rho, m, quantity):
        return fe.invert_temperature(self.table, rho, value, m, self.corr, quantity)

    def pack(self, m=None):
        """``row = [corr, n_rho, n_T, rho_min, rho_max, T_min, T_max, 0]`` and the node table."""
        if m is not None:
            self.check_mass(m)
        row = np.zeros(NEOS)
        row[:7] = [self.corr, self.rho_nodes.size, self.T_nodes.size, self.rho_nodes[0],
                   self.rho_nodes[-1], self.T_nodes[0], self.T_nodes[-1]]
        return row, self.table

    def to_dict(self):
        """Plain data: the nodes and the user table, or (a callable or restored interpolant)
        the node values ``f, f_rho, f_T, f_rhoT`` of the kernel table."""
        d = {"eos": self.name, "kinetic_correction": self.kinetic_correction,
             "rho_nodes": self.rho_nodes.tolist(), "T_nodes": self.T_nodes.tolist()}
        if isinstance(self.source, fe.SplineSource):
            d["table"] = {"rho_grid": self.source.rho_grid.tolist(),
                          "T_grid": self.source.T_grid.tolist(),
                          "f_values": self.source.f_values.tolist()}
            return d
        d["nodes"] = {k: self.table[..., c].tolist() for c, k in enumerate(fe.NODE_COLUMNS)}
        if isinstance(self.source, fe.CallableSource):
            d["note"] = ("f was a Python callable (not serialisable): 'nodes' is its bicubic "
                         "Hermite tabulation, which eos_from_dict restores exactly")
        return d


_CLASSES = {c.name: c for c in (IdealGas, Tait, MieGruneisen, FreeEnergy)}


def eos_from_dict(d: dict, where: str = "eos") -> EquationOfState:
    """An EOS from its :meth:`~EquationOfState.to_dict` (a FreeEnergy from its stored nodes)."""
    kind = d.get("eos") if isinstance(d, dict) else None
    if kind not in _CLASSES:
        raise InputError(f"{where}.eos = {kind!r}: must be one of {', '.join(_CLASSES)}")
    args = {k: val for k, val in d.items() if k not in ("eos", "note")}
    try:
        if kind != "free_energy":
            return _CLASSES[kind](**args)
        nodes = {"rho_nodes": args["rho_nodes"], "T_nodes": args["T_nodes"],
                 "kinetic_correction": args.get("kinetic_correction", True)}
        if "table" in args:
            return FreeEnergy(**args["table"], **nodes)
        return FreeEnergy(fe.HermiteSource(fe.table_from_nodes(
            args["rho_nodes"], args["T_nodes"], args["nodes"])), **nodes)
    except (KeyError, TypeError) as exc:
        raise InputError(f"{where}: bad {kind!r} description ({exc})") from None


class EquationsOfState:
    """An equation of state per particle type.

    Parameters
    ----------
    eos : dict
        ``type name -> EquationOfState``.
    """

    def __init__(self, eos: dict):
        if not isinstance(eos, dict) or not eos:
            raise InputError("equations of state: give a dict {type name: EquationOfState}, "
                             "e.g. {'F': IdealGas(heat_capacity=10, gas_constant=1)}")
        for name, law in eos.items():
            if not isinstance(law, EquationOfState):
                raise InputError(f"equation of state for type {name!r}: expected an "
                                 f"EquationOfState, got {type(law).__name__}")
        self.eos = {str(k): val for k, val in eos.items()}

    def __getitem__(self, name):
        return self.eos[name]

    def __contains__(self, name):
        return name in self.eos

    def __iter__(self):
        return iter(self.eos)

    def items(self):
        return self.eos.items()

    def compile(self, type_names, masses_by_type):
        """Dense kernel arrays ``(kind (nt,) int64, row (nt, NEOS), table (nt, NR, NT, 6))``.

        ``masses_by_type``: type name -> particle mass, used to refuse ``C <= 0``; a type
        missing from it (no particles) is packed unchecked. Padding: ``NR, NT`` are the largest
        ``n_rho, n_T`` of all types (at least 1); type ``k``'s node table fills
        ``table[k, :n_rho, :n_T]`` (sizes in ``row[k, 1:3]``), the rest, and the whole slice of
        an analytic type, is zero.
        """
        type_names = [str(t) for t in type_names]
        unknown = set(self.eos) - set(type_names)
        if unknown:
            raise InputError(f"equations of state: unknown particle types {sorted(unknown)}; "
                             f"known: {type_names}")
        missing = [t for t in type_names if t not in self.eos]
        if missing:
            raise InputError(f"equations of state: no EOS for particle types {missing}")
        if not isinstance(masses_by_type, dict):
            raise InputError(f"masses_by_type = {masses_by_type!r}: expected a dict "
                             "{type name: particle mass}")
        packed = []
        for t in type_names:
            m = masses_by_type.get(t)
            if m is not None:
                v.positive_real(f"masses_by_type[{t!r}]", m)
                self.eos[t].check_mass(m, f" (particle type {t!r})")
            packed.append(self.eos[t].pack())
        nr = max(tab.shape[0] for _, tab in packed)
        nt = max(tab.shape[1] for _, tab in packed)
        kind = np.array([self.eos[t].kind for t in type_names], dtype=np.int64)
        rows = np.zeros((len(type_names), NEOS))
        tables = np.zeros((len(type_names), nr, nt, NTABLE_COLUMNS))
        for k, (row, tab) in enumerate(packed):
            rows[k] = row
            if self.eos[type_names[k]].kind == KIND_TABLE:
                tables[k, :tab.shape[0], :tab.shape[1]] = tab
        return kind, rows, tables

    def to_dict(self) -> dict:
        """Plain-data description."""
        return {t: law.to_dict() for t, law in self.eos.items()}

    @classmethod
    def from_dict(cls, d: dict):
        """Inverse of :meth:`to_dict`."""
        if not isinstance(d, dict):
            raise InputError(f"equations of state: expected a dict, got {type(d).__name__}")
        return cls({t: eos_from_dict(x, f"eos.{t}") for t, x in d.items()})
