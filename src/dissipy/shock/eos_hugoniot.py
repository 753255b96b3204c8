"""Rankine–Hugoniot predictions from an equation of state.

A planar shock moving at ``U_s`` into material in the state ``(rho_0, T_0, u_0)`` leaves it in
the state ``(rho_1, T_1, u_1 = u_0 + u_p)``. With ``D = U_s - u_0`` the shock speed relative to
the unshocked material, ``V = 1/rho`` the specific volume and ``e`` the specific internal
energy (per unit mass, in the material's frame), conservation of mass, momentum and energy
across the front gives (see the Derivations page of the documentation, section
"Rankine–Hugoniot jump conditions")::

    rho_0 D = rho_1 (D - u_p)                               (mass)
    P_1 - P_0 = rho_0 D u_p                                 (momentum)
    e_1 - e_0 = 1/2 (P_1 + P_0) (V_0 - V_1)                 (energy: the Hugoniot relation)

Given an equation of state ``P(rho, T)``, ``e(rho, T)`` and ``u_p``, these are three equations
for ``(rho_1, T_1, D)``. :func:`hugoniot_state` writes them in terms of the compression
``x = 1 - V_1/V_0 = u_p / D`` (in ``(0, 1)``): for a trial ``x``,
``rho_1 = rho_0 / (1 - x)``, ``e_1 = e_0 + P_0 x / rho_0 + u_p^2 / 2`` (energy and momentum
combined), ``T_1`` solves ``e(rho_1, T_1) = e_1`` (one-dimensional, ``e`` increasing in
``T``), and the momentum equation is the remaining scalar root
``g(x) = (P(rho_1, T_1) - P_0) x / (rho_0 u_p^2) - 1 = 0``. ``g -> -1`` as ``x -> 0``; the
compressions are scanned upwards and the first sign change is refined with Brent's method
(:func:`scipy.optimize.brentq`), so the weakest (lowest-compression) solution is returned. As
``u_p -> 0``, ``g ~ c^2 x^2 / u_p^2 - 1`` and ``D -> c``, the adiabatic sound speed
(:func:`sound_speed`).

Units: dissipy's (``k_B = 1``, temperatures in energy units). ``rho`` is a *mass* density
[mass/length^3], ``P`` a pressure [energy/length^3], ``e`` a specific energy [energy/mass],
velocities [length/time].

:class:`DPDFluidEOS` is the equation of state of the Groot–Warren soft-repulsion fluid.
"""

from dataclasses import asdict, dataclass

import numpy as np

from .. import validation as v
from ..errors import InputError

#: Groot & Warren's fitted coefficient of ``P_ex = alpha a rho^2`` (r_c = 1, rho > 2)
GROOT_WARREN_ALPHA = 0.101


# ----------------------------------------------------------------------------- generic EOS
def sound_speed(pressure, energy, rho: float, T: float, rel_step: float = 1e-5) -> float:
    """Adiabatic sound speed ``c = sqrt((dP/drho)_s)`` of a ``P(rho, T)``, ``e(rho, T)`` EOS.

    Along an isentrope ``T ds = de - P/rho^2 drho = 0``, hence
    ``(dT/drho)_s = (P/rho^2 - e_rho) / e_T`` and::

        c^2 = P_rho + P_T (P/rho^2 - e_rho) / e_T

    (subscripts: partial derivatives at constant ``T`` or ``rho``), evaluated here with central
    differences of relative step ``rel_step`` (truncation error ~``rel_step^2``).

    Parameters
    ----------
    pressure, energy : callable
        ``P(rho, T)`` [energy/length^3] and specific energy ``e(rho, T)`` [energy/mass].
    rho, T : float
        Mass density [mass/length^3] and temperature [energy].

    Returns
    -------
    float
        ``c`` [length/time]; NaN if ``c^2 <= 0`` (mechanically unstable state).
    """
    hr, ht = rel_step * rho, rel_step * T
    p = pressure(rho, T)
    p_rho = (pressure(rho + hr, T) - pressure(rho - hr, T)) / (2 * hr)
    p_t = (pressure(rho, T + ht) - pressure(rho, T - ht)) / (2 * ht)
    e_rho = (energy(rho + hr, T) - energy(rho - hr, T)) / (2 * hr)
    e_t = (energy(rho, T + ht) - energy(rho, T - ht)) / (2 * ht)
    c2 = p_rho + p_t * (p / rho**2 - e_rho) / e_t
    return float(np.sqrt(c2)) if c2 > 0 else float("nan")


@dataclass
class HugoniotState:
    """The shocked state predicted for a particle velocity ``u_p``.

    Attributes
    ----------
    u_p : float
        Particle-velocity jump ``u_1 - u_0`` [length/time].
    U_s : float
        Shock speed in the frame in which the unshocked material moves at ``u_0``
        (``U_s = u_0 + D``) [length/time].
    rho, T, P, e : float
        Shocked mass density, temperature, pressure and specific energy.
    rho0, T0, P0, e0, u0 : float
        The initial state.
    """

    u_p: float
    U_s: float
    rho: float
    T: float
    P: float
    e: float
    rho0: float
    T0: float
    P0: float
    e0: float
    u0: float = 0.0

    @property
    def compression(self) -> float:
        """``rho / rho0 = V0 / V``."""
        return self.rho / self.rho0

    def residuals(self) -> dict:
        """The three jump conditions evaluated on this state (zero up to round-off)."""
        d = self.U_s - self.u0
        return {
            "mass": self.rho0 * d - self.rho * (d - self.u_p),
            "momentum": self.P - self.P0 - self.rho0 * d * self.u_p,
            "energy": self.e - self.e0 - 0.5 * (self.P + self.P0) * (1 / self.rho0 - 1 / self.rho),
        }

    def to_dict(self) -> dict:
        """Plain floats (json-ready)."""
        return {k: float(x) for k, x in asdict(self).items()}


def _temperature_for_energy(energy, rho, e_target, T_guess, T_min):
    """``T >= T_min`` with ``e(rho, T) = e_target``, or None if ``e(rho, T_min) > e_target``."""
    f = lambda T: energy(rho, T) - e_target
    f_lo = f(T_min)
    if f_lo > 0:
        return None
    if f_lo == 0:
        return T_min
    hi = max(T_guess, T_min + 1e-300, abs(T_min)) * 2.0
    for _ in range(2000):
        if f(hi) >= 0:
            break
        hi = T_min + 2.0 * (hi - T_min)
    else:  # pragma: no cover - e bounded in T
        raise InputError(f"energy(rho={rho}, T) never reaches {e_target}: e must grow with T")
    from scipy.optimize import brentq  # on use: scipy.optimize costs 0.4 s of import time

    return brentq(f, T_min, hi, xtol=1e-300, rtol=4 * np.finfo(float).eps, maxiter=500)


def hugoniot_state(pressure, energy, rho0: float, T0: float, u_p: float, u0: float = 0.0,
                   T_min: float = 0.0) -> HugoniotState:
    """Shocked state ``(rho_1, T_1, U_s)`` for a particle velocity ``u_p`` (module docstring).

    Parameters
    ----------
    pressure, energy : callable
        ``P(rho, T)`` [energy/length^3] and the specific internal energy ``e(rho, T)``
        [energy/mass], with ``e`` strictly increasing in ``T``.
    rho0, T0 : float
        Initial mass density [mass/length^3] (> 0) and temperature [energy] (> T_min).
    u_p : float
        Particle-velocity jump ``u_1 - u_0`` [length/time] (>= 0; a compression). ``u_p = 0``
        gives the acoustic limit: ``rho_1 = rho_0``, ``T_1 = T_0``,
        ``U_s = u_0 + sound_speed(rho0, T0)``.
    u0 : float
        Velocity of the unshocked material [length/time] (``U_s`` is returned in the same
        frame).
    T_min : float
        Lowest admissible temperature (default 0): where ``e(rho_1, T_min) > e_1`` the
        compression is too strong for the available energy and is rejected.

    Returns
    -------
    HugoniotState

    Raises
    ------
    InputError
        Bad arguments, or no admissible compression in ``(0, 1)``.

    Notes
    -----
    ``P_1 - P_0`` is a difference of nearly equal numbers for weak shocks: the relative
    precision of ``U_s`` is about ``1e-16 P_0 / (rho_0 c u_p)``, e.g. ``1e-10`` at
    ``u_p = 1e-6 c`` for the ideal gas. With several roots (a non-convex EOS) the one of
    lowest compression is returned.
    """
    rho0 = v.positive_real("hugoniot_state.rho0", rho0)
    T0 = v.real("hugoniot_state.T0", T0)
    u_p = v.nonnegative_real("hugoniot_state.u_p", u_p)
    u0 = v.real("hugoniot_state.u0", u0)
    if T0 <= T_min:
        raise InputError(f"hugoniot_state.T0 = {T0}: must be > T_min = {T_min}")
    P0, e0 = float(pressure(rho0, T0)), float(energy(rho0, T0))
    if u_p == 0.0:
        c0 = sound_speed(pressure, energy, rho0, T0)
        return HugoniotState(0.0, u0 + c0, rho0, T0, P0, e0, rho0, T0, P0, e0, u0)

    def solve(x):
        rho1 = rho0 / (1.0 - x)
        e1 = e0 + P0 * x / rho0 + 0.5 * u_p * u_p
        T1 = _temperature_for_energy(energy, rho1, e1, T0, T_min)
        return rho1, T1, e1

    def g(x):
        rho1, T1, _ = solve(x)
        if T1 is None:
            return np.inf
        return (pressure(rho1, T1) - P0) * x / (rho0 * u_p * u_p) - 1.0

    # compressions 2^-60 ... 1/2, then 1 - 2^-k towards 1
    grid = [2.0**-k for k in range(60, 0, -1)] + [1.0 - 2.0**-k for k in range(2, 52)]
    x_prev = None
    for x in grid:
        gx = g(x)
        if gx > 0:
            break
        x_prev = x
    else:
        raise InputError(f"hugoniot_state: no shocked state for u_p = {u_p} (the Hugoniot "
                         "pressure stays above the EOS pressure at every compression)")
    if x_prev is None:
        raise InputError(f"hugoniot_state: u_p = {u_p} is too small to resolve "
                         "(compression below 2^-60); use u_p = 0 for the acoustic limit")
    if not np.isfinite(gx):
        # the first positive value is the energy limit: find where g first becomes positive
        lo, hi = x_prev, x
        for _ in range(200):
            mid = 0.5 * (lo + hi)
            gm = g(mid)
            if gm > 0 and not np.isfinite(gm):
                hi = mid
            elif gm > 0:
                x, gx = mid, gm
                break
            else:
                lo = mid
            if hi - lo <= 4 * np.finfo(float).eps * hi:
                raise InputError(f"hugoniot_state: no shocked state for u_p = {u_p}: every "
                                 "compression needs T < T_min")
        x_prev = lo
    # lazy: scipy takes ~0.3 s to import; only this function needs it
    from scipy.optimize import brentq

    x = brentq(g, x_prev, x, xtol=1e-300, rtol=4 * np.finfo(float).eps, maxiter=500)
    rho1, T1, e1 = solve(x)
    return HugoniotState(u_p, u0 + u_p / x, rho1, T1, float(pressure(rho1, T1)), e1,
                         rho0, T0, P0, e0, u0)


def hugoniot_curve(pressure, energy, rho0: float, T0: float, u_p, **kw) -> dict:
    """:func:`hugoniot_state` for each particle velocity in ``u_p``.

    Returns
    -------
    dict
        Arrays ``u_p``, ``U_s``, ``rho``, ``T``, ``P``, ``e`` (same length as ``u_p``).
    """
    states = [hugoniot_state(pressure, energy, rho0, T0, float(u), **kw)
              for u in np.atleast_1d(u_p)]
    return {k: np.array([getattr(s, k) for s in states]) for k in ("u_p", "U_s", "rho", "T",
                                                                    "P", "e")}


# ----------------------------------------------------------------------------- DPD fluid
class DPDFluidEOS:
    """Equation of state of the Groot–Warren soft-repulsion fluid (optionally DPDE).

    Groot & Warren (J. Chem. Phys. 107, 4423 (1997)) found for ``F = a (1 - r/r_c)``, at
    number densities ``n r_c^3 > 2``::

        P = n k_B T + alpha a r_c^4 n^2 ,      alpha ~ 0.101

    (the mean-field value is ``pi/30 = 0.105``). The excess free energy per particle,
    ``f_ex = alpha a r_c^4 n``, does not depend on ``T``, so it is also the excess energy
    (``u_ex = f_ex - T df_ex/dT``), and ``P_ex = n^2 df_ex/dn`` as required. The specific
    internal energy (per unit mass, ``m`` the particle mass, ``n = rho / m``) is::

        e = [3/2 k_B T + alpha a r_c^4 n + e_int(T)] / m

    with, for DPDE particles of ideal state law ``s(eps) = C ln eps`` (``internal_heat_capacity
    = C > 0``), ``e_int = <eps> = (C + 1) k_B T`` (the equilibrium law of ``eps`` is
    Gamma(C + 1, k_B T); see the Derivations page of the documentation, section "The
    invariant law, and the equilibrium law of one internal energy"); ``C = 0`` means plain
    DPD (no internal energy). Heat capacity per particle at constant volume:
    ``c_v = 3/2 + (C + 1)`` [k_B] (``3/2`` for DPD). ``a = 0`` or ``alpha = 0`` is the ideal
    monatomic gas (gamma = 5/3).

    Parameters
    ----------
    a : float
        Repulsion parameter [energy/length] (>= 0).
    alpha : float
        Coefficient of the excess pressure (default 0.101).
    internal_heat_capacity : float
        ``C`` of the DPDE ideal law [k_B] (0: no internal energy).
    mass : float
        Particle mass [mass] (> 0).
    r_cut : float
        Cut-off ``r_c`` [length] (> 0).

    Notes
    -----
    All methods take the *mass* density ``rho`` [mass/length^3] and the temperature ``T``
    [energy], as :func:`hugoniot_state` expects; ``rho = n`` for ``m = 1``.

    The model's energy is only as good as the assumption that ``f_ex`` does not depend on
    ``T``. In a soft fluid with ``a = 25``, ``n = 2.9 - 3.2`` the measured pair energy per
    particle is about ``0.06 a n``, not ``0.101 a n``. In a piston run at ``u_p = 1``
    (``n_0 = 2.9``, ``T_0 = 1``, no thermostat) this EOS gave ``U_s`` within 1 % and
    ``rho_1`` within 1 %, but ``T_1 = 1.23`` against 1.17 measured.
    """

    def __init__(self, a: float, alpha: float = GROOT_WARREN_ALPHA,
                 internal_heat_capacity: float = 0.0, mass: float = 1.0, r_cut: float = 1.0):
        self.a = v.nonnegative_real("DPDFluidEOS.a", a)
        self.alpha = v.nonnegative_real("DPDFluidEOS.alpha", alpha)
        self.internal_heat_capacity = v.nonnegative_real("DPDFluidEOS.internal_heat_capacity",
                                                         internal_heat_capacity)
        self.mass = v.positive_real("DPDFluidEOS.mass", mass)
        self.r_cut = v.positive_real("DPDFluidEOS.r_cut", r_cut)

    @property
    def b(self) -> float:
        """``alpha a r_c^4`` [energy length^3]: ``P_ex = b n^2``, ``f_ex = b n``."""
        return self.alpha * self.a * self.r_cut**4

    @property
    def heat_capacity(self) -> float:
        """``c_v`` per particle [k_B]: ``3/2`` (+ ``C + 1`` for DPDE)."""
        c = self.internal_heat_capacity
        return 1.5 + (c + 1.0 if c > 0 else 0.0)

    def number_density(self, rho):
        """``n = rho / m`` [1/length^3]."""
        return np.asarray(rho, dtype=float) / self.mass

    def pressure(self, rho, T):
        """``P = n T + alpha a r_c^4 n^2`` [energy/length^3]."""
        n = self.number_density(rho)
        return n * np.asarray(T, dtype=float) + self.b * n * n

    def energy(self, rho, T):
        """Specific internal energy ``e = (c_v T + alpha a r_c^4 n) / m`` [energy/mass]."""
        n = self.number_density(rho)
        return (self.heat_capacity * np.asarray(T, dtype=float) + self.b * n) / self.mass

    def temperature(self, rho, e):
        """Inverse of :meth:`energy`: ``T = (m e - alpha a r_c^4 n) / c_v`` [energy]."""
        n = self.number_density(rho)
        return (self.mass * np.asarray(e, dtype=float) - self.b * n) / self.heat_capacity

    def sound_speed(self, rho, T):
        """Adiabatic sound speed, in closed form [length/time].

        ``c^2 = P_rho + P_T (P/rho^2 - e_rho) / e_T`` (:func:`sound_speed`) with
        ``P_rho = (T + 2 b n)/m``, ``P_T = n``, ``e_rho = b/m^2``, ``e_T = c_v/m``, i.e.::

            c^2 = [T (1 + 1/c_v) + 2 b n] / m ,    b = alpha a r_c^4

        (``5/3 T/m`` for the ideal gas).
        """
        n = self.number_density(rho)
        T = np.asarray(T, dtype=float)
        return np.sqrt((T * (1.0 + 1.0 / self.heat_capacity) + 2.0 * self.b * n) / self.mass)

    def hugoniot(self, rho0: float, T0: float, u_p, **kw):
        """:func:`hugoniot_state` (scalar ``u_p``) or :func:`hugoniot_curve` (array)."""
        if np.ndim(u_p) == 0:
            return hugoniot_state(self.pressure, self.energy, rho0, T0, float(u_p), **kw)
        return hugoniot_curve(self.pressure, self.energy, rho0, T0, u_p, **kw)

    def to_dict(self) -> dict:
        """Plain-data description."""
        return {"eos": "dpd_fluid", "a": self.a, "alpha": self.alpha,
                "internal_heat_capacity": self.internal_heat_capacity, "mass": self.mass,
                "r_cut": self.r_cut}


__all__ = [
    "GROOT_WARREN_ALPHA",
    "DPDFluidEOS",
    "HugoniotState",
    "hugoniot_curve",
    "hugoniot_state",
    "sound_speed",
]
