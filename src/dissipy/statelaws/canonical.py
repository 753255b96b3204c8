"""The canonical law of one mesoparticle's internal energy, on a grid (any state law).

In equilibrium at temperature T a particle's internal energy has the density
``p(eps) ∝ exp(s(eps) - eps / T)`` (k_B = 1; the lecture's ``exp(-beta f_i(eps))``). For laws
without a closed form this is handled numerically on :func:`energy_grid`: geometric spacing
near 0 (where ``exp(s)`` may vary fast), uniform above, up to ``eps(T) + 40 T (sqrt(C_v) + 1)``
(far in the tail), clipped to the law's ``temperature_range`` when it has one.
"""

import numpy as np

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
