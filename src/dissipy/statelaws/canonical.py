"""The canonical law of one mesoparticle's internal energy, on a grid (any state law).

In equilibrium at temperature T a particle's internal energy has the density
``p(eps) ∝ exp(s(eps) - eps / T)`` (k_B = 1; the lecture's ``exp(-beta f_i(eps))``). For laws
without a closed form this is handled numerically on :func:`energy_grid`: geometric spacing
near 0 (where ``exp(s)`` may vary fast), uniform above, up to ``eps(T) + 40 T (sqrt(C_v) + 1)``
(far in the tail), clipped to the law's ``temperature_range`` when it has one.
"""

import math
import weakref

import numpy as np

from ..errors import InputError
from .ideal import IdealLaw

#: points of the uniform part of the grid (a tenth of that again geometric near 0)
GRID_POINTS = 40001


def energy_grid(law, temperature: float, points: int = GRID_POINTS) -> np.ndarray:
    """Internal energies [energy] covering the canonical law of ``law`` at ``temperature``."""
    mean = float(np.asarray(law.energy(temperature)))
    cv = float(np.asarray(law.heat_capacity(temperature)))
    hi = mean + 40.0 * temperature * (np.sqrt(max(cv, 1.0)) + 1.0)
    lo = hi * 1e-12
    t_range = getattr(law, "temperature_range", None)   # laws valid on a finite range
    if t_range is not None:
        lo = max(lo, float(np.asarray(law.energy(t_range[0]))))
        hi = min(hi, float(np.asarray(law.energy(t_range[1]))))
    mid = max(lo, min(hi * 1e-3, mean * 1e-2))
    grid = np.unique(np.concatenate([np.geomspace(lo, mid, points // 10),
                                     np.linspace(mid, hi, points)]))
    return grid[(grid >= lo) & (grid <= hi)]


def canonical_weights(law, grid: np.ndarray, temperature: float, entropy=None) -> np.ndarray:
    """``exp(s(eps) - eps/T)`` on ``grid``, scaled so that its largest value is 1.

    ``entropy`` may give ``s(grid)`` already computed.
    """
    if entropy is None:
        with np.errstate(all="ignore"):
            entropy = np.asarray(law.entropy(grid), dtype=float)
    logw = entropy - grid / temperature
    logw[~np.isfinite(logw)] = -np.inf
    return np.exp(logw - logw.max())


# ------------------------------------------------------------- equilibrium temperature
_GRIDS: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()
_GRID_POINTS = GRID_POINTS


def _energy_grid(law, t_hi: float):
    """``(grid, s(grid))`` covering the canonical laws up to ``t_hi`` (cached per law)."""
    cached = _GRIDS.get(law)
    if cached is not None and t_hi <= cached[0] <= 4.0 * t_hi:
        return cached[1], cached[2]
    t_range = getattr(law, "temperature_range", None)
    t_top = t_hi if t_range is None else min(t_hi, float(t_range[1]))
    grid = energy_grid(law, t_top, _GRID_POINTS)
    with np.errstate(all="ignore"):
        s = np.asarray(law.entropy(grid), dtype=float)
    try:
        _GRIDS[law] = (t_hi, grid, s)
    except TypeError:   # not weak-referenceable: no cache
        pass
    return grid, s


def _trapezoid(y, x):
    return float(np.sum(0.5 * (y[1:] + y[:-1]) * np.diff(x)))


def _canonical_mean(grid, s, t):
    w = canonical_weights(None, grid, t, entropy=s.copy())
    return _trapezoid(grid * w, grid) / _trapezoid(w, grid)


def canonical_mean_energy(law, temperature):
    """``<eps>_T = int eps exp(s(eps) - eps/T) d eps / int exp(s(eps) - eps/T) d eps``.

    The mean internal energy of one mesoparticle in the canonical ensemble at ``T``
    [energy] (k_B = 1), the invariant law of DPDE for one particle's internal energy.
    ``(C + 1) T`` exactly for :class:`~dissipy.statelaws.IdealLaw`; otherwise by the
    trapezoidal rule on a fine grid (40 000 points up to
    ``eps(T) + 40 T (sqrt(C_v) + 1)``, geometric near 0, inside the law's domain).

    Parameters
    ----------
    law : StateLaw
    temperature : float or array_like
        [energy]

    Returns
    -------
    float or numpy.ndarray
        [energy]
    """
    t = np.asarray(temperature, dtype=float)
    if not np.all(t > 0):
        raise InputError(f"canonical_mean_energy: temperatures must be > 0, got {temperature!r}")
    if isinstance(law, IdealLaw):
        out = (law.heat_capacity_value + 1.0) * t
        return float(out) if out.ndim == 0 else out
    out = np.array([_canonical_mean(*_energy_grid(law, float(x)), float(x))
                    for x in t.ravel()]).reshape(t.shape)
    return float(out) if out.ndim == 0 else out


def equilibrium_temperature(law, mean_eps):
    """Temperature ``T`` at which the canonical mean internal energy equals ``mean_eps``.

    Solves ``<eps>_T = mean_eps`` (:func:`canonical_mean_energy`; ``<eps>_T`` increases with
    ``T``, its derivative being ``Var(eps)/T^2``). This is the internal temperature of a set
    of mesoparticles whose mean internal energy is ``mean_eps`` if their internal energies
    were in equilibrium, the quantity that corresponds to an energy-based internal
    temperature of the reference (mean intramolecular energy -> temperature).

    * :class:`~dissipy.statelaws.IdealLaw` (``s = C ln eps``, ``eps ~ Gamma(C + 1, T)``):
      ``T = mean_eps / (C + 1)`` exactly;
    * other laws: the canonical mean by quadrature and ``scipy.optimize.brentq`` on ``T``
      (relative tolerance 1e-12), starting from a bracket around ``T(mean_eps)``.

    Parameters
    ----------
    law : StateLaw
    mean_eps : float or array_like
        Mean internal energy per mesoparticle [energy].

    Returns
    -------
    float or numpy.ndarray
        ``T`` [energy].
    """
    m = np.asarray(mean_eps, dtype=float)
    if not np.all(np.isfinite(m)) or not np.all(m > 0):
        raise InputError(f"equilibrium_temperature: mean_eps must be finite and > 0, got "
                         f"{mean_eps!r}")
    if isinstance(law, IdealLaw):
        out = m / (law.heat_capacity_value + 1.0)
        return float(out) if out.ndim == 0 else out
    out = np.array([_solve_equilibrium_temperature(law, float(x)) for x in m.ravel()])
    out = out.reshape(m.shape)
    return float(out) if out.ndim == 0 else out


def _solve_equilibrium_temperature(law, mean):
    t_range = getattr(law, "temperature_range", None)
    t_lo_lim, t_hi_lim = (0.0, math.inf) if t_range is None else (float(t_range[0]),
                                                                    float(t_range[1]))
    try:
        t0 = float(np.asarray(law.temperature(mean)))
    except InputError:
        t0 = math.nan
    if not (np.isfinite(t0) and t0 > 0):
        raise InputError(f"equilibrium_temperature: mean_eps = {mean!r} lies outside the "
                         f"domain of the state law {law.to_dict()}")
    lo, hi = max(0.5 * t0, t_lo_lim), min(1.25 * t0, t_hi_lim)

    def f(t):
        grid, s = _energy_grid(law, hi)
        return _canonical_mean(grid, s, t) - mean

    for _ in range(60):
        if f(lo) <= 0.0 or lo <= t_lo_lim:
            break
        lo = max(0.5 * lo, t_lo_lim)
    for _ in range(60):
        if f(hi) >= 0.0 or hi >= t_hi_lim:
            break
        hi = min(2.0 * hi, t_hi_lim)
    f_lo, f_hi = f(lo), f(hi)
    if f_lo > 0.0 or f_hi < 0.0:
        raise InputError(f"equilibrium_temperature: no temperature in the law's range "
                         f"[{lo!r}, {hi!r}] has the canonical mean internal energy {mean!r}")
    if f_lo == 0.0:
        return lo
    if f_hi == 0.0:
        return hi
    from scipy import optimize  # scipy takes ~0.3 s to import; only this solver needs it

    return float(optimize.brentq(f, lo, hi, xtol=1e-14 * t0, rtol=1e-12, maxiter=200))
