"""Quantum harmonic modes (Bose-Einstein) plus optional classical rotations.

A mesoparticle holds harmonic modes of energies ``E_k = hbar omega_k`` [energy] (repeated
entries are degenerate modes) and ``r`` classical rotational degrees of freedom. With
``x_k = E_k / T`` (k_B = 1)::

    eps(T) = sum_k E_k / (exp(x_k) - 1) + (r / 2) T
    C_v(T) = sum_k x_k^2 e^{x_k} / (e^{x_k} - 1)^2 + r/2 = sum_k (x_k / 2 / sinh(x_k / 2))^2 + r/2
    s(T)   = sum_k [x_k / (e^{x_k} - 1) - ln(1 - e^{-x_k})] + (r / 2) ln T,     s(eps) = s(T(eps))

The zero-point energy ``sum_k E_k / 2`` is excluded (``eps -> 0`` as ``T -> 0``). ``C_v`` tends
to the classical value ``n_modes + r/2`` at high T (each mode then contributes k_B; relative
error ``sum_k x_k^2 / 12 / (n_modes + r/2)``) and, without rotations, to 0 as
``sum_k x_k^2 e^{-x_k}`` at low T. ``ds/dT = C_v / T``, so ``ds/deps = 1/T``.

Inversion ``T(eps)``: ``ln eps`` is a smooth increasing function of ``y = ln T`` with slope
``d ln eps / d ln T = T C_v / eps`` (between 1 and ``x_min`` for modes alone). The kernel
locates ``ln eps`` by bisection in a table of ``ln eps`` at log-spaced temperatures (10 per
decade over ``temperature_range``), starts from linear interpolation inside that interval and
runs Newton's method on ``ln eps(e^y) - ln eps = 0``, safeguarded by bisection so that ``y``
never leaves the interval; it stops when a step is below ``1e-14 max(1, |y|)`` (relative
``1e-13`` on T, in practice a few ulp). ``ln eps`` is evaluated with the factor ``e^{-x_min}``
pulled out (``expm1``/``exp(-x)`` forms), so it neither overflows nor loses precision when
``eps`` itself would underflow at low T.

Range of validity: ``temperature_range = (T_min, T_max)`` [energy], by default
``(1e-3 min_k E_k, 1e3 max_k E_k)``. An energy outside ``[eps(T_min), eps(T_max)]`` (to a
relative ``1e-13``, rounding), or ``eps <= 0``, gives NaN in the kernels (the run then stops
with an error) and :class:`~dissipy.errors.InputError` in Python: there is no silent
extrapolation. Without rotations ``eps(T_min)`` may underflow to 0, in which case every
positive double is inside the range.

Kernel layout (kind ``BOSE_EINSTEIN = 2``)
    ``row = [n_nodes, n_distinct_modes, r, ln T_min, ln T_max, ln eps(T_min), ln eps(T_max), 0]``;
    ``table[j, 0:2] = (ln T_j, ln eps(T_j))`` for the ``n_nodes`` log-spaced nodes;
    ``table[k, 2:4] = (E_k, g_k)`` for the distinct mode energies (ascending) and their
    multiplicities; unused entries are 0.
"""

import functools
import math

import numba as nb
import numpy as np

from .. import validation as v
from ..errors import InputError
from .base import NLAW, NTABLE_COLUMNS, StateLaw

BOSE_EINSTEIN = 2

#: nodes of the inversion table per decade of temperature
NODES_PER_DECADE = 10
#: widest temperature_range accepted (the table has NODES_PER_DECADE nodes per decade)
MAX_DECADES = 60
#: tolerance on ln eps at the ends of the range (rounding of eps(T_min), eps(T_max))
_LOG_SLACK = 1e-13
#: Newton stops when |step in ln T| <= _Y_TOL * max(1, |ln T|)
_Y_TOL = 1e-14


# ---------------------------------------------------------------------------------- kernels
@nb.njit(cache=True)
def _log_energy_and_slope(row, table, y):
    """``(ln eps(T), d ln eps / d ln T)`` at ``T = e^y``."""
    nm = int(row[1])
    rot = row[2]
    t = math.exp(y)
    x_min = table[0, 2] / t
    s_e = 0.0  # e^{x_min} sum_k g E / (e^x - 1)
    s_c = 0.0  # e^{x_min} sum_k g T C_v,k = e^{x_min} sum_k g E x e^{-x} / (1 - e^{-x})^2
    for k in range(nm):
        e_k = table[k, 2]
        g = table[k, 3]
        x = e_k / t
        one_minus = -math.expm1(-x)  # 1 - e^{-x}
        f = math.exp(x_min - x)  # e^{-(x - x_min)} <= 1
        term = g * e_k * f / one_minus
        s_e += term
        s_c += term * x / one_minus
    log_modes = math.log(s_e) - x_min
    rho = s_c / s_e  # d ln eps_modes / d ln T
    if rot <= 0.0:
        return log_modes, rho
    log_rot = math.log(0.5 * rot * t)  # eps_rot = T C_v,rot = r T / 2
    if log_modes >= log_rot:
        z = math.exp(log_rot - log_modes)
        return log_modes + math.log1p(z), (rho + z) / (1.0 + z)
    z = math.exp(log_modes - log_rot)
    return log_rot + math.log1p(z), (rho * z + 1.0) / (1.0 + z)


@nb.njit(cache=True)
def bose_einstein_temperature(row, table, eps):
    """``T(eps)`` [energy]: safeguarded Newton in ``ln T``; NaN outside the range."""
    if not (eps > 0.0):
        return math.nan
    le = math.log(eps)
    n = int(row[0])
    lo_l = table[0, 1]
    hi_l = table[n - 1, 1]
    if not (le >= lo_l - _LOG_SLACK * max(1.0, abs(lo_l))
            and le <= hi_l + _LOG_SLACK * max(1.0, abs(hi_l))):
        return math.nan
    if le <= lo_l:
        return math.exp(table[0, 0])
    if le >= hi_l:
        return math.exp(table[n - 1, 0])
    lo = 0
    hi = n - 1
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if table[mid, 1] <= le:
            lo = mid
        else:
            hi = mid
    ya = table[lo, 0]
    yb = table[hi, 0]
    y = ya + (yb - ya) * (le - table[lo, 1]) / (table[hi, 1] - table[lo, 1])
    val, slope = _log_energy_and_slope(row, table, y)
    g = val - le
    dx_old = yb - ya
    dx = dx_old
    for _ in range(200):
        if g == 0.0:
            break
        if g > 0.0:
            yb = y
        else:
            ya = y
        # Newton, or bisection if the step leaves [ya, yb] or does not halve ("rtsafe")
        if (((y - yb) * slope - g) * ((y - ya) * slope - g) > 0.0
                or abs(2.0 * g) > abs(dx_old * slope)):
            dx_old = dx
            dx = 0.5 * (yb - ya)
            y = ya + dx
        else:
            dx_old = dx
            dx = g / slope
            y = y - dx
        if abs(dx) <= _Y_TOL * max(1.0, abs(y)):
            break
        val, slope = _log_energy_and_slope(row, table, y)
        g = val - le
    return math.exp(y)


@nb.njit(cache=True, inline="always")
def _log1mexp(x):
    """``ln(1 - e^{-x})`` for ``x > 0``, to full relative precision (Maechler 2012: the
    ``expm1`` form for ``x <= ln 2``, the ``log1p`` form above, where ``1 - e^{-x}`` rounds
    to 1 and the plain form returns 0 instead of ``-e^{-x}``)."""
    if x <= 0.6931471805599453:
        return math.log(-math.expm1(-x))
    return math.log1p(-math.exp(-x))


@nb.njit(cache=True)
def _entropy_at(row, table, t):
    nm = int(row[1])
    s = 0.0
    for k in range(nm):
        x = table[k, 2] / t
        s += table[k, 3] * (x / math.expm1(x) - _log1mexp(x))
    if row[2] > 0.0:
        s += 0.5 * row[2] * math.log(t)
    return s


@nb.njit(cache=True)
def bose_einstein_entropy(row, table, eps):
    """``s(eps) = s(T(eps))`` [k_B]; NaN outside the range."""
    t = bose_einstein_temperature(row, table, eps)
    if math.isnan(t):
        return math.nan
    return _entropy_at(row, table, t)


# ---------------------------------------------------------------------------- Python layer
def wavenumber_to_energy(wavenumbers_cm, energy_unit="kcal/mol"):
    """``E = h c nu_tilde`` [``energy_unit``] of wavenumbers ``nu_tilde`` [cm^-1].

    Per molecule for a plain energy unit (``"eV"``, ``"J"``), times Avogadro's number for a
    per-mole unit (``"kcal/mol"``, ``"kJ/mol"``); ``h``, ``c`` and ``N_A`` are pint's CODATA
    values (1000 cm^-1 = 0.123984 eV = 2.85914 kcal/mol). The wavenumbers are multiplied by
    the factor of ``energy_unit`` (:func:`_wavenumber_factor`), the same in every run.
    """
    return np.asarray(wavenumbers_cm, dtype=float) * _wavenumber_factor(str(energy_unit))


@functools.lru_cache(maxsize=None)
def _wavenumber_factor(energy_unit: str) -> float:
    """``h c N_A^k`` of 1 cm^-1 in ``energy_unit`` (``k = 1`` for a molar unit), computed on
    a registry of its own: pint's results depend in the last bit on what its registry
    converted before, and a resumed run builds its laws in another order than a fresh one
    (see :func:`dissipy.units._system_factors`)."""
    import pint  # lazy: pint takes ~0.4 s to import; only physical unit systems need it

    ureg = pint.UnitRegistry()
    try:
        unit = ureg.Unit(energy_unit)
    except (pint.errors.PintError, AttributeError, TypeError, ValueError):
        raise InputError(f"energy_unit = {energy_unit!r}: not a unit pint understands; "
                         "try 'kcal/mol', 'kJ/mol' or 'eV'") from None
    energy_dim = ureg.Unit("J").dimensionality
    molar_dim = ureg.Unit("J/mol").dimensionality
    if unit.dimensionality not in (energy_dim, molar_dim):
        raise InputError(f"energy_unit = {energy_unit!r}: not an energy (per molecule, e.g. "
                         "'eV') or a molar energy (e.g. 'kcal/mol')")
    q = ureg.Quantity(1.0, "1/centimeter")
    q = q * ureg.Quantity(1.0, "planck_constant") * ureg.Quantity(1.0, "speed_of_light")
    if unit.dimensionality == molar_dim:
        q = q * ureg.Quantity(1.0, "avogadro_constant")
    return float(q.to(unit).magnitude)


def _positive_array(name, values):
    return v.real_vector(name, values, positive=True, allow_scalar=True,
                         hint=" (for classical degrees of freedom only, use IdealLaw)")


class BoseEinsteinLaw(StateLaw):
    """Quantum harmonic modes plus classical rotations; see the module docstring.

    Parameters
    ----------
    mode_energies : array_like
        ``hbar omega_k`` [energy, simulation units], each ``> 0``; list a degenerate mode
        as many times as its degeneracy.
    rotational_dof : float
        Number ``r >= 0`` of classical rotational degrees of freedom (``C_v += r/2``).
    temperature_range : (float, float), optional
        ``(T_min, T_max)`` [energy] over which ``T(eps)`` is defined; default
        ``(1e-3 min E_k, 1e3 max E_k)``. Energies outside ``[eps(T_min), eps(T_max)]``
        are refused (NaN in the kernels, InputError in Python).
    """

    kind = BOSE_EINSTEIN
    name = "bose_einstein"

    def __init__(self, mode_energies, rotational_dof=0.0, temperature_range=None):
        energies = _positive_array("BoseEinsteinLaw.mode_energies", mode_energies)
        self.mode_energies = np.sort(energies)
        self.rotational_dof = v.nonnegative_real("BoseEinsteinLaw.rotational_dof",
                                                 rotational_dof)
        if temperature_range is None:
            t_lo = 1e-3 * float(self.mode_energies[0])
            t_hi = 1e3 * float(self.mode_energies[-1])
        else:
            try:
                t_lo, t_hi = temperature_range
            except (TypeError, ValueError):
                raise InputError(f"BoseEinsteinLaw.temperature_range = {temperature_range!r}: "
                                 "expected (T_min, T_max)") from None
            t_lo = v.positive_real("BoseEinsteinLaw.temperature_range[0]", t_lo)
            t_hi = v.positive_real("BoseEinsteinLaw.temperature_range[1]", t_hi)
            if not t_hi > t_lo:
                raise InputError(f"BoseEinsteinLaw.temperature_range = {temperature_range!r}: "
                                 "must have T_min < T_max")
        self.temperature_range = (t_lo, t_hi)
        self._unit_info = None
        distinct, counts = np.unique(self.mode_energies, return_counts=True)
        self._modes = distinct
        self._degeneracy = counts.astype(float)
        decades = math.log10(t_hi) - math.log10(t_lo)
        if decades > MAX_DECADES:
            raise InputError(f"BoseEinsteinLaw.temperature_range = {self.temperature_range!r}: "
                             f"too wide ({decades:.3g} decades; at most {MAX_DECADES}); narrow it")
        n = max(2, math.ceil(NODES_PER_DECADE * decades - 1e-9) + 1)
        y = np.linspace(math.log(t_lo), math.log(t_hi), n)
        with np.errstate(all="ignore"):
            log_e, _ = self._log_energy_and_slope(y)
        if not (np.all(np.isfinite(log_e)) and np.all(np.diff(log_e) > 0.0)):
            raise InputError(f"BoseEinsteinLaw.temperature_range = {self.temperature_range!r}: "
                             "too wide for double precision given the mode energies "
                             f"{self.mode_energies.tolist()}; narrow it")
        self._log_t_nodes = y
        self._log_e_nodes = log_e

    @classmethod
    def from_wavenumbers(cls, wavenumbers_cm, energy_unit="kcal/mol", rotational_dof=0.0,
                         temperature_range=None):
        """Build the law from vibrational wavenumbers ``nu_tilde_k`` [cm^-1].

        ``E_k = h c nu_tilde_k`` per molecule (CODATA ``h``, ``c`` from pint), times
        Avogadro's number when ``energy_unit`` is per mole; ``energy_unit`` must be the
        simulation's energy unit (``"kcal/mol"`` for LAMMPS real, ``"eV"`` for metal).
        ``temperature_range`` is in that unit too (``k_B T``).
        """
        wn = _positive_array("BoseEinsteinLaw.from_wavenumbers.wavenumbers_cm", wavenumbers_cm)
        law = cls(wavenumber_to_energy(wn, energy_unit), rotational_dof=rotational_dof,
                  temperature_range=temperature_range)
        law._unit_info = {"wavenumbers_cm": wn.tolist(), "energy_unit": str(energy_unit)}
        return law

    # ------------------------------------------------------------------ NumPy maths
    def _x(self, t):
        return self._modes[None, :] / np.asarray(t, dtype=float).reshape(-1, 1)

    def _log_energy_and_slope(self, y):
        """Vectorised :func:`_log_energy_and_slope` (same formulas)."""
        y = np.asarray(y, dtype=float)
        t = np.exp(y).reshape(-1, 1)
        x = self._modes[None, :] / t
        x_min = x[:, :1]
        one_minus = -np.expm1(-x)
        term = self._degeneracy * self._modes * np.exp(x_min - x) / one_minus
        s_e = term.sum(axis=1)
        rho = (term * x / one_minus).sum(axis=1) / s_e
        log_modes = np.log(s_e) - x_min[:, 0]
        if self.rotational_dof <= 0.0:
            return log_modes.reshape(y.shape), rho.reshape(y.shape)
        log_rot = np.log(0.5 * self.rotational_dof * t[:, 0])
        big = np.maximum(log_modes, log_rot)
        z = np.exp(np.minimum(log_modes, log_rot) - big)
        log_e = big + np.log1p(z)
        slope = np.where(log_modes >= log_rot, (rho + z) / (1.0 + z), (rho * z + 1.0) / (1.0 + z))
        return log_e.reshape(y.shape), slope.reshape(y.shape)

    def _check_t(self, method, temperature):
        t = np.asarray(temperature, dtype=float)
        lo, hi = self.temperature_range
        bad = ~((t >= lo * (1 - 1e-15)) & (t <= hi * (1 + 1e-15)))
        if bad.any():
            raise InputError(
                f"BoseEinsteinLaw.{method}: T = {float(t[bad].flat[0])!r} lies outside "
                f"temperature_range = ({lo!r}, {hi!r}) ({int(bad.sum())} value(s)); "
                "widen temperature_range")
        return t

    def _check_eps(self, method, eps):
        e = np.asarray(eps, dtype=float)
        lo_l, hi_l = self._log_e_nodes[0], self._log_e_nodes[-1]
        with np.errstate(divide="ignore", invalid="ignore"):
            le = np.log(e)
        ok = ((e > 0.0) & (le >= lo_l - _LOG_SLACK * max(1.0, abs(lo_l)))
              & (le <= hi_l + _LOG_SLACK * max(1.0, abs(hi_l))))
        if not ok.all():
            bad = e[~ok].flat[0]
            raise InputError(
                f"BoseEinsteinLaw.{method}: eps = {float(bad)!r} lies outside "
                f"[eps(T_min), eps(T_max)] = [{math.exp(lo_l)!r}, {math.exp(hi_l)!r}] "
                f"(temperature_range = {self.temperature_range!r}; {int((~ok).sum())} "
                "value(s)); the law does not "
                "extrapolate: widen temperature_range")
        return e, le

    def energy(self, temperature):
        """``eps(T)`` [energy] (zero-point energy excluded)."""
        t = self._check_t("energy", temperature)
        x = self._x(t)
        with np.errstate(over="ignore"):
            modes = (self._degeneracy * self._modes / np.expm1(x)).sum(axis=1)
        return (modes + 0.5 * self.rotational_dof * t.reshape(-1)).reshape(t.shape)

    def heat_capacity(self, temperature):
        """``C_v(T)`` [k_B]."""
        t = self._check_t("heat_capacity", temperature)
        x = self._x(t)
        with np.errstate(over="ignore"):
            c = (self._degeneracy * (0.5 * x / np.sinh(0.5 * x)) ** 2).sum(axis=1)
        return (c + 0.5 * self.rotational_dof).reshape(t.shape)

    def entropy_at_temperature(self, temperature):
        """``s(T)`` [k_B]."""
        t = self._check_t("entropy_at_temperature", temperature)
        x = self._x(t)
        with np.errstate(over="ignore"):
            log1mexp = np.where(x <= np.log(2.0), np.log(-np.expm1(-np.minimum(x, 1.0))),
                                np.log1p(-np.exp(-x)))
            s = (self._degeneracy * (x / np.expm1(x) - log1mexp)).sum(axis=1)
        if self.rotational_dof > 0.0:
            s = s + 0.5 * self.rotational_dof * np.log(t.reshape(-1))
        return s.reshape(t.shape)

    def temperature(self, eps):
        """``T(eps)`` [energy]: vectorised safeguarded Newton in ``ln T`` (as the kernel)."""
        e, le = self._check_eps("temperature", eps)
        shape = e.shape
        le = le.reshape(-1)
        nodes_y, nodes_l = self._log_t_nodes, self._log_e_nodes
        le_c = np.clip(le, nodes_l[0], nodes_l[-1])
        j = np.clip(np.searchsorted(nodes_l, le_c, side="right") - 1, 0, nodes_l.size - 2)
        ya, yb = nodes_y[j].copy(), nodes_y[j + 1].copy()
        y = ya + (yb - ya) * (le_c - nodes_l[j]) / (nodes_l[j + 1] - nodes_l[j])
        active = (le > nodes_l[0]) & (le < nodes_l[-1])
        dx_old = yb - ya
        dx = dx_old.copy()
        for _ in range(200):
            val, slope = self._log_energy_and_slope(y)
            g = val - le
            active &= g != 0.0
            if not active.any():
                break
            yb = np.where(active & (g > 0.0), y, yb)
            ya = np.where(active & (g < 0.0), y, ya)
            bisect = ((((y - yb) * slope - g) * ((y - ya) * slope - g) > 0.0)
                      | (np.abs(2.0 * g) > np.abs(dx_old * slope)))
            step = np.where(bisect, 0.5 * (yb - ya), g / slope)
            yn = np.where(bisect, ya + step, y - step)
            dx_old = np.where(active, dx, dx_old)
            dx = np.where(active, step, dx)
            y = np.where(active, yn, y)
            active &= np.abs(step) > _Y_TOL * np.maximum(1.0, np.abs(y))
        return np.exp(y).reshape(shape)

    def entropy(self, eps):
        """``s(eps) = s(T(eps))`` [k_B]."""
        self._check_eps("entropy", eps)
        return self.entropy_at_temperature(self.temperature(eps))

    def log_energy_range(self):
        """``(ln eps(T_min), ln eps(T_max))``."""
        return float(self._log_e_nodes[0]), float(self._log_e_nodes[-1])

    @property
    def classical_heat_capacity(self):
        """High-temperature limit of ``C_v``: ``n_modes + r/2`` [k_B]."""
        return float(self.mode_energies.size + 0.5 * self.rotational_dof)

    def pack(self):
        """See the module docstring for the layout."""
        n = self._log_t_nodes.size
        nm = self._modes.size
        row = np.zeros(NLAW)
        row[:7] = (n, nm, self.rotational_dof, self._log_t_nodes[0], self._log_t_nodes[-1],
                   self._log_e_nodes[0], self._log_e_nodes[-1])
        table = np.zeros((max(n, nm), NTABLE_COLUMNS))
        table[:n, 0] = self._log_t_nodes
        table[:n, 1] = self._log_e_nodes
        table[:nm, 2] = self._modes
        table[:nm, 3] = self._degeneracy
        return row, table

    def to_dict(self):
        """Plain-data description."""
        d = {"law": self.name,
             "mode_energies": self.mode_energies.tolist(),
             "rotational_dof": self.rotational_dof,
             "temperature_range": list(self.temperature_range)}
        if self._unit_info is not None:
            d.update(self._unit_info)
        return d
