"""Relative total-energy drift per step from samples E(step), shared by both benchmark sides.

How the drift is measured
-------------------------
During the timed run the total energy (kinetic + potential + the sum of the particles'
internal energies) is sampled every K steps, including the first step of the run. The drift
is the slope of ``E(step) / |E(0)|`` against the step number, fitted by ordinary linear least
squares over all the samples of the timed run: a relative drift per step (dimensionless).

Its standard error is the least-squares one, ``sqrt(sum(res^2) / (n - 2) / sum((s - s_mean)^2))``,
inflated for the serial correlation of the residuals: with ``rho`` the lag-1
autocorrelation of the residuals (if positive), the samples count as
``n_eff = n (1 - rho) / (1 + rho)`` independent ones, which multiplies the standard error by
``sqrt((1 + rho) / (1 - rho))`` (``rho`` capped at 0.9, so at most a factor 4.4). The raw
least-squares figure is reported beside it.
"""

import math


def fit_drift(steps, energies):
    """Fit the relative energy drift per step.

    Parameters
    ----------
    steps : sequence of int
        Step numbers of the samples (any origin).
    energies : sequence of float
        Total energy at those steps.

    Returns
    -------
    dict
        ``E_drift_per_step`` (slope of ``E / |E(0)|`` per step), ``E_drift_per_step_stderr``
        (autocorrelation-corrected), ``E_drift_per_step_stderr_ols`` (plain least squares),
        ``E_drift_residual_rho`` (lag-1 autocorrelation of the residuals),
        ``E_total_initial``, ``E_total_final``, ``drift_samples``, ``drift_steps_spanned``
        and ``E_samples`` (the ``[step, E]`` pairs, for later analysis). The drift figures
        are None with fewer than 3 samples (or a zero E(0)).

    Notes
    -----
    The standard error describes the drift of this one run. Across independent runs the
    drift varies more: with LAMMPS at N = 3000 (six seeds, 1333 steps each) the spread of
    the drift was about twice this standard error.
    """
    steps = [float(s) for s in steps]
    energies = [float(e) for e in energies]
    n = len(steps)
    out = {"E_drift_per_step": None, "E_drift_per_step_stderr": None,
           "E_drift_per_step_stderr_ols": None, "E_drift_residual_rho": None,
           "E_total_initial": energies[0] if n else None,
           "E_total_final": energies[-1] if n else None,
           "drift_samples": n, "drift_steps_spanned": (steps[-1] - steps[0]) if n else 0,
           "E_samples": [[s, e] for s, e in zip(steps, energies)]}
    if n < 3 or energies[0] == 0.0 or not all(math.isfinite(e) for e in energies):
        return out
    e0 = abs(energies[0])
    x0 = steps[0]
    xs = [s - x0 for s in steps]
    ys = [e / e0 for e in energies]
    xm, ym = sum(xs) / n, sum(ys) / n
    sxx = sum((x - xm) ** 2 for x in xs)
    if sxx == 0.0:
        return out
    slope = sum((x - xm) * (y - ym) for x, y in zip(xs, ys)) / sxx
    res = [y - ym - slope * (x - xm) for x, y in zip(xs, ys)]
    ss = sum(r * r for r in res)
    se_ols = math.sqrt(ss / (n - 2) / sxx)
    rho = (sum(a * b for a, b in zip(res[:-1], res[1:])) / ss) if ss > 0 else 0.0
    rho_c = min(max(rho, 0.0), 0.9)
    out.update(E_drift_per_step=slope,
               E_drift_per_step_stderr=se_ols * math.sqrt((1 + rho_c) / (1 - rho_c)),
               E_drift_per_step_stderr_ols=se_ols, E_drift_residual_rho=rho)
    return out


def drift_ratio(reference, candidate):
    """Return ``(|ref| / |cand|, lower bound)`` of two drift fits (dicts of `fit_drift`).

    The lower bound is ``(|ref| - 2 se_ref) / (|cand| + 2 se_cand)`` (two standard errors
    each way, not below 0): what the ratio is at least, with about 95 % confidence per side.
    Either value is None when a drift is missing; the ratio is inf for a zero candidate drift.
    """
    r, c = reference.get("E_drift_per_step"), candidate.get("E_drift_per_step")
    if r is None or c is None:
        return None, None
    rs = reference.get("E_drift_per_step_stderr") or 0.0
    cs = candidate.get("E_drift_per_step_stderr") or 0.0
    ratio = abs(r) / abs(c) if c != 0 else math.inf
    den = abs(c) + 2.0 * cs
    lower = max(abs(r) - 2.0 * rs, 0.0) / den if den > 0 else math.inf
    return ratio, lower


def sample_every(steps, every=20, min_samples=20):
    """Return the sampling interval K: `every`, made smaller so a run gives `min_samples`."""
    return max(1, min(every, steps // max(min_samples - 1, 1)))
