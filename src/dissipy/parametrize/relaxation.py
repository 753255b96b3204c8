"""Relaxation curves and their relaxation times, with honest error bars.

The parametrization of DPDE from a finer (molecular) reference compares *relaxation times*
(lecture by G. Stoltz, "Parametrization of DPDE"): a quantity ``d(t)`` that is put out of
equilibrium at ``t = 0`` -- the difference ``T_ext - T_int`` between the external (kinetic)
and internal temperatures, or the difference of internal temperatures between two halves of
the box -- relaxes back to zero, and its decay is fitted by::

    d(t) = A exp(-t / tau)                                          (0 <= t_min <= t <= t_max)

with ``A`` [the unit of d] and ``tau`` [time] free. :func:`fit_relaxation` does this fit by
(weighted) nonlinear least squares and, more importantly, estimates the uncertainty of
``tau`` in a way that survives the time correlations of the fluctuations of ``d(t)``.

Error estimators (``RelaxationFit.method``)
-------------------------------------------
``"residuals"`` (one curve)
    The fluctuations ``eta(t_k) = d(t_k) - A exp(-t_k / tau)`` of a simulated curve are
    correlated over a time ``tau_c`` that may be many sampling intervals, so the covariance
    ``s^2 (J^T J)^{-1}`` that ``scipy.optimize.curve_fit`` reports (``J``: the Jacobian of the
    model at the samples, ``s^2`` the residual variance) assumes independent samples and is
    too small by the *statistical inefficiency* ``g``. Here

    * the normalised autocorrelation ``rho_k`` of the residuals (lag ``k`` samples) gives the
      integrated autocorrelation time ``tau_int(M) = 1/2 + sum_{k=1}^{M} rho_k`` with Sokal's
      automatic window (the smallest ``M >= 5 tau_int(M)``; A. D. Sokal, "Monte Carlo methods
      in statistical mechanics", Cargèse lectures 1996), and ``g = 2 tau_int`` (``>= 1``),
      corrected for the low-frequency noise that the two fitted functions absorbed (which
      lowers every residual autocovariance by about ``2 g c_0 / n``; see
      :func:`integrated_autocorrelation`, correction at most a factor 2.5);
    * the noise variance is ``s^2 = RSS / (n - 2 g)`` (``RSS`` the weighted residual sum of
      squares, ``n`` points): the two fitted functions absorb about ``2 g`` samples' worth of
      correlated noise, not 2;
    * ``Cov(A, tau) = g s^2 (J^T W J)^{-1}`` (``W`` the weights).

    This is exact for noise whose correlation time is short compared with ``tau`` (the
    columns of ``J`` vary slowly over ``tau_c``; tested with AR(1) noise). When ``tau_c`` is
    comparable with ``tau`` -- as for the *slow* part of the fluctuations of
    ``T_ext - T_int``, which by Onsager's regression hypothesis decays with ``tau`` itself --
    the residuals cannot reveal the correlations that the fitted exponential absorbed, and
    the estimate is too small: use replicas then.

``"replicas"`` (several independent curves on the same time grid)
    The model is fitted to the mean curve ``dbar(t)`` over the ``R`` replicas, and the
    errors come from the spread between replicas, by the jackknife: with ``theta_(-r)`` the
    fit to the mean of the replicas without replica ``r``,
    ``Var(theta) = (R - 1)/R sum_r (theta_(-r) - mean theta_(-.))^2`` (B. Efron, "The
    jackknife, the bootstrap and other resampling plans", SIAM 1982). Each ``theta_(-r)``
    repeats the whole procedure, including the choice of the default window: the window
    follows ``tau`` (``t_max ~ 3 tau``), and for a curve that is not exactly exponential
    ``tau`` depends on the window, which feeds the fluctuations of ``tau`` back into
    themselves (about +10 % on the error for DPDE temperature relaxations; a fixed window
    would miss it). No assumption on the noise is made besides independence of the
    replicas; the error is itself uncertain by about ``1/sqrt(2 (R - 1))`` (relative), so
    take ``R >= 4`` or so (``(tau - tau_true)/tau_error`` then follows Student's ``t``
    with ``R - 1`` degrees of freedom rather than a normal law).

Fit window: by default ``t_max`` is the time at which the fitted exponential has decayed to
5 % of ``A`` (``t_max = -tau ln 0.05 ~ 3 tau``), found by iterating the fit, or the end of the
curve if that comes first; beyond it the curve holds almost no information on ``tau`` and
only adds noise (and sensitivity to a small offset of the final state).

Units: ``time`` [time], ``difference`` [whatever is relaxing, e.g. energy = k_B T].
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field

import numpy as np
from scipy import optimize

from ..errors import InputError

#: the default fit window ends where the fitted exponential has decayed to this fraction
DECAY_FRACTION = 0.05
#: Sokal's window constant: sum the autocorrelation up to M >= SOKAL_C tau_int(M)
SOKAL_C = 5.0
#: the correction of the inefficiency for the noise the fit absorbed is at most 1/this
MIN_CORRECTION_DENOMINATOR = 0.4


@dataclass
class RelaxationCurve:
    """A relaxing quantity sampled in time.

    Attributes
    ----------
    time : numpy.ndarray
        Sampling times [time], increasing, starting at the perturbation (``time[0] = 0``
        usually).
    difference : numpy.ndarray
        The relaxing quantity at those times, e.g. ``T_ext - T_int`` [energy, k_B = 1].
    series : dict of str to numpy.ndarray
        Other recorded series on the same times (e.g. ``"T_ext"``, ``"T_int"``,
        ``"E_total"``).
    label : str
        Free text (what was run).
    """

    time: np.ndarray
    difference: np.ndarray
    series: dict = field(default_factory=dict)
    label: str = ""

    def __post_init__(self):
        self.time = np.asarray(self.time, dtype=float)
        self.difference = np.asarray(self.difference, dtype=float)
        if self.time.ndim != 1 or self.difference.shape != self.time.shape:
            raise InputError(f"RelaxationCurve: time {self.time.shape} and difference "
                             f"{self.difference.shape} must be 1-d arrays of the same length")
        self.series = {str(k): np.asarray(v, dtype=float) for k, v in self.series.items()}


@dataclass
class RelaxationFit:
    """Result of :func:`fit_relaxation`: ``d(t) = amplitude exp(-t / tau)``.

    Attributes
    ----------
    tau, tau_error : float
        Relaxation time and its standard error [time].
    amplitude, amplitude_error : float
        ``A`` and its standard error [unit of d].
    residual_rms : float
        Root mean square of the residuals of the fitted curve (the mean curve for
        replicas) inside the window [unit of d].
    t_max : float
        End of the fit window [time].
    method : str
        ``"residuals"`` or ``"replicas"`` (module docstring).
    t_min : float
        Start of the fit window [time].
    n_points : int
        Number of samples in the window.
    n_replicas : int
        Number of curves fitted (1 for ``"residuals"``).
    inefficiency : float
        Statistical inefficiency ``g`` of the residuals (``"residuals"``; NaN otherwise).
    covariance : numpy.ndarray
        ``(2, 2)`` covariance of ``(A, tau)``.
    truncated : bool
        The default window was cut by the end of the curve (it ends before the exponential
        has decayed to 5 %). The fitted ``tau`` is then a fit over a shorter window relative
        to ``tau`` than for a longer curve; for a curve that is not exactly exponential this
        changes ``tau``, so curves that are compared (reference and DPDE runs) should all be
        long enough.
    """

    tau: float
    tau_error: float
    amplitude: float
    amplitude_error: float
    residual_rms: float
    t_max: float
    method: str
    t_min: float = 0.0
    n_points: int = 0
    n_replicas: int = 1
    inefficiency: float = float("nan")
    covariance: np.ndarray = field(default_factory=lambda: np.full((2, 2), np.nan))
    truncated: bool = False

    def model(self, t):
        """``A exp(-t / tau)`` at times ``t`` [time]."""
        return self.amplitude * np.exp(-np.asarray(t, dtype=float) / self.tau)

    @property
    def relative_error(self) -> float:
        """``tau_error / tau``."""
        return self.tau_error / self.tau


# ------------------------------------------------------------------------------- helpers
def _exp_model(t, a, tau):
    return a * np.exp(-t / tau)


def _initial_guess(t, d):
    """``(A, tau)`` from the first sample and the first crossing of ``d(0)/e``."""
    a0 = d[0] if d[0] != 0 else (d[np.argmax(np.abs(d))] or 1.0)
    below = np.flatnonzero(d / a0 < math.exp(-1.0))
    if below.size and below[0] > 0:
        tau0 = t[below[0]] - t[0]
    else:
        tau0 = t[-1] - t[0]
    return float(a0), float(max(tau0, 1e-12 * max(1.0, abs(t[-1]))))


def _least_squares(t, d, w, p0):
    """Weighted nonlinear least squares of ``A exp(-t/tau)``; ``(A, tau)`` and the Jacobian.

    The optimiser works on the rate ``k = 1/tau`` (smooth through 0, so a curve that does
    not decay gives ``k <= 0`` and a clear error instead of a divergent ``tau``).
    """
    sigma = None if w is None else 1.0 / np.sqrt(w)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", optimize.OptimizeWarning)
        try:
            popt, _ = optimize.curve_fit(lambda x, a, k: a * np.exp(-k * x), t, d,
                                         p0=(p0[0], 1.0 / p0[1]), sigma=sigma,
                                         absolute_sigma=False, maxfev=20000)
        except (RuntimeError, ValueError) as exc:
            raise InputError(f"fit_relaxation: the exponential fit did not converge ({exc}); "
                             "check that the curve decays") from None
    a, k = (float(x) for x in popt)
    if not (np.isfinite(a) and np.isfinite(k) and k > 0):
        raise InputError(f"fit_relaxation: fitted decay rate 1/tau = {k!r} is not positive; "
                         "check that the curve relaxes (towards 0)")
    tau = 1.0 / k
    e = np.exp(-t / tau)
    jac = np.stack([e, a * t / tau ** 2 * e], axis=1)
    return a, tau, jac


def integrated_autocorrelation(x, c: float = SOKAL_C, absorbed: int = 0) -> tuple[float, int]:
    """Integrated autocorrelation time of a zero-mean series, in samples (Sokal's window).

    ``tau_int = 1/2 + sum_{k=1}^{M} rho_k`` with ``rho_k = c_k / c_0`` the normalised
    autocovariance (``c_k = sum_i x_i x_{i+k} / (n - k)``, ``x`` taken as zero-mean, as
    residuals are) and ``M`` the smallest window with ``M >= c tau_int(M)``. The statistical
    inefficiency is ``g = 2 tau_int``.

    ``absorbed = p``: ``x`` are the residuals of a fit of ``p`` smooth functions, which
    absorbed about ``p g c_0`` of the noise's squared norm, lowering every ``c_k`` (lags
    short compared with the functions' scale) by about ``p g c_0 / n``. The raw estimate
    ``g_raw = sum_{|k|<=M} c_k / c_0`` is then corrected to
    ``g = g_raw / (1 - (2M + 1) p / n + g_raw p / n)``, the solution of
    ``g_raw = g (1 - (2M + 1) p / n) / (1 - p g / n)``.

    Returns
    -------
    (float, int)
        ``tau_int`` (at least 1/2) and the window ``M``.
    """
    x = np.asarray(x, dtype=float)
    n = x.size
    if n < 4:
        return 0.5, 0
    nfft = 1 << (2 * n - 1).bit_length()
    f = np.fft.rfft(x, nfft)
    acov = np.fft.irfft(f * np.conj(f), nfft)[:n] / (n - np.arange(n))
    if acov[0] <= 0:
        return 0.5, 0
    rho = acov / acov[0]
    tau = 0.5
    m_win = n // 2 - 1
    for m in range(1, n // 2):
        tau += rho[m]
        if m >= c * tau:
            m_win = m
            break
    g_raw = max(2.0 * tau, 1e-3)
    if absorbed:
        denom = 1.0 - (2 * m_win + 1) * absorbed / n + g_raw * absorbed / n
        g = g_raw / max(denom, MIN_CORRECTION_DENOMINATOR)
    else:
        g = g_raw
    return max(0.5 * min(g, float(n)), 0.5), m_win


def _as_curves(curve_or_time, difference, replicas):
    """``(time, D)`` with ``D`` of shape ``(R, n)``; validates the grids."""
    if isinstance(curve_or_time, RelaxationCurve):
        if difference is not None:
            raise InputError("fit_relaxation: give either a RelaxationCurve or (time, "
                             "difference), not both")
        t = curve_or_time.time
        rows = [curve_or_time.difference]
    elif (isinstance(curve_or_time, (list, tuple)) and curve_or_time
          and all(isinstance(c, RelaxationCurve) for c in curve_or_time)):
        if difference is not None:
            raise InputError("fit_relaxation: a list of curves takes no 'difference'")
        t = curve_or_time[0].time
        rows = [c.difference for c in curve_or_time]
        for k, c in enumerate(curve_or_time):
            if c.time.shape != t.shape or not np.allclose(c.time, t):
                raise InputError(f"fit_relaxation: curve {k} is sampled on another time grid")
    else:
        t = np.asarray(curve_or_time, dtype=float)
        if t.ndim != 1:
            raise InputError(f"fit_relaxation: time must be 1-d, got shape {t.shape}")
        if difference is None:
            rows = []
        else:
            dd = np.asarray(difference, dtype=float)
            rows = list(dd) if dd.ndim == 2 else [dd]
    if replicas is not None:
        if isinstance(replicas, np.ndarray) and replicas.ndim == 2:
            rows += list(np.asarray(replicas, dtype=float))
        else:
            for k, r in enumerate(replicas):
                if isinstance(r, RelaxationCurve):
                    if r.time.shape != t.shape or not np.allclose(r.time, t):
                        raise InputError(f"fit_relaxation: replica {k} is sampled on "
                                         "another time grid")
                    rows.append(r.difference)
                else:
                    rows.append(np.asarray(r, dtype=float))
    if not rows:
        raise InputError("fit_relaxation: no curve given (difference or replicas)")
    dmat = np.array([np.asarray(r, dtype=float) for r in rows])
    if dmat.ndim != 2 or dmat.shape[1] != t.size:
        raise InputError(f"fit_relaxation: every difference must have {t.size} samples "
                         f"(the time grid), got shape {dmat.shape}")
    if t.size < 4:
        raise InputError(f"fit_relaxation: need at least 4 samples, got {t.size}")
    if not np.all(np.diff(t) > 0):
        raise InputError("fit_relaxation: time must be strictly increasing")
    if not (np.all(np.isfinite(t)) and np.all(np.isfinite(dmat))):
        raise InputError("fit_relaxation: time and difference must be finite")
    return t, dmat


# ----------------------------------------------------------------------------------- fit
def fit_relaxation(curve_or_time, difference=None, t_max=None, replicas=None, t_min=0.0,
                   point_error=None, error_method="auto") -> RelaxationFit:
    """Fit ``d(t) = A exp(-t / tau)`` and estimate the error of ``tau``.

    Parameters
    ----------
    curve_or_time : RelaxationCurve, list of RelaxationCurve, or array_like
        One curve, several independent replica curves on the same time grid, or the
        sampling times [time] (then give ``difference`` and/or ``replicas``).
    difference : array_like, optional
        ``d(t_k)`` with ``time``; a 2-d array ``(R, n)`` is taken as ``R`` replicas.
    t_max : float, optional
        End of the fit window [time]; default: where the fitted exponential has decayed to
        5 % (``-tau ln 0.05``), iterated to self-consistency, or the end of the curve.
    replicas : sequence of RelaxationCurve or of arrays, or 2-d array, optional
        Further independent replicas of the same curve (same time grid). With two or more
        curves in all, the errors come from the spread between replicas (jackknife).
    t_min : float
        Start of the fit window [time] (to skip a fast initial transient); default 0.
    point_error : array_like, optional
        Standard deviation of ``d`` at each sample, if it is known to vary along the curve
        (weights ``1/point_error^2``); default: uniform weights (stationary noise). Only
        relative values matter: the noise level is always estimated from the residuals (or
        the replicas).
    error_method : {"auto", "residuals", "replicas"}
        ``"auto"``: ``"replicas"`` with two or more curves, ``"residuals"`` otherwise.
        ``"residuals"`` with several curves fits the mean curve and estimates the noise of
        that mean from its residuals.

    Returns
    -------
    RelaxationFit

    Notes
    -----
    The estimators are described in the module docstring. For DPDE temperature relaxations
    the slow part of the fluctuations decays with ``tau`` itself; the residual estimator
    then underestimates ``tau_error`` and independent replicas should be used.
    """
    t, dmat = _as_curves(curve_or_time, difference, replicas)
    n_rep = dmat.shape[0]
    method = error_method
    if method == "auto":
        method = "replicas" if n_rep >= 2 else "residuals"
    if method not in ("residuals", "replicas"):
        raise InputError(f"fit_relaxation: error_method = {error_method!r}; expected 'auto', "
                         "'residuals' or 'replicas'")
    if method == "replicas" and n_rep < 2:
        raise InputError("fit_relaxation: error_method='replicas' needs at least two curves")
    w_all = None
    if point_error is not None:
        pe = np.asarray(point_error, dtype=float)
        if pe.shape != t.shape or not np.all(pe > 0):
            raise InputError(f"fit_relaxation: point_error must be {t.size} positive values")
        w_all = 1.0 / pe ** 2
    t_min = float(t_min)
    if not t_min < t[-1]:
        raise InputError(f"fit_relaxation: t_min = {t_min} is past the end of the curve")
    dbar = dmat.mean(axis=0)

    def window(t_end):
        sel = (t >= t_min) & (t <= t_end)
        if sel.sum() < 4:   # at least 4 samples: extend the window
            idx = np.flatnonzero(t >= t_min)[:4]
            sel = np.zeros(t.size, bool)
            sel[idx] = True
        return sel

    def fit_window(d, sel, p0):
        return _least_squares(t[sel], d[sel], None if w_all is None else w_all[sel], p0)

    def fit_with_window(d, p0=None):
        """``(A, tau, jac, sel, t_end)`` of curve ``d``, the default window iterated."""
        if t_max is None:
            sel = window(t[-1])
            a, tau, _ = fit_window(d, sel, p0 or _initial_guess(t[sel], d[sel]))
            for _ in range(20):
                sel_new = window(min(t[-1], -tau * math.log(DECAY_FRACTION)))
                a, tau, _ = fit_window(d, sel_new, (a, tau))
                if np.array_equal(sel_new, sel):
                    break
                sel = sel_new
            t_end = float(min(t[-1], -tau * math.log(DECAY_FRACTION)))
            sel = window(t_end)
        else:
            t_end = float(t_max)
            sel = window(t_end)
            a, tau, _ = fit_window(d, sel, p0 or _initial_guess(t[sel], d[sel]))
        a, tau, jac = fit_window(d, sel, (a, tau))
        return a, tau, jac, sel, t_end

    # --- the window and the fit of the mean curve
    if t_max is not None and not float(t_max) > t_min:
        raise InputError(f"fit_relaxation: t_max = {t_max} must be > t_min = {t_min}")
    a, tau, jac, sel, t_end = fit_with_window(dbar)
    truncated = bool(t_max is None and -tau * math.log(DECAY_FRACTION) > t[-1])
    ts, ds = t[sel], dbar[sel]
    resid = ds - _exp_model(ts, a, tau)
    w = np.ones(ts.size) if w_all is None else w_all[sel]
    rms = float(np.sqrt(np.mean(resid ** 2)))
    n = ts.size
    ineff = float("nan")

    if method == "residuals":
        wr = resid * np.sqrt(w)
        tau_int, _ = integrated_autocorrelation(wr, absorbed=2)
        ineff = max(1.0, 2.0 * tau_int)
        # too few independent samples to tell the noise: be pessimistic
        dof = max(n - 2.0 * ineff, 1.0)
        s2 = float(np.sum(wr ** 2)) / dof
        jtj = jac.T @ (jac * w[:, None])
        cov = ineff * s2 * np.linalg.inv(jtj)
    else:
        thetas = np.empty((n_rep, 2))
        for r in range(n_rep):
            d_minus = (dbar * n_rep - dmat[r]) / (n_rep - 1)
            thetas[r] = fit_with_window(d_minus, (a, tau))[:2]
        dev = thetas - thetas.mean(axis=0)
        cov = (n_rep - 1) / n_rep * dev.T @ dev
    a_err, tau_err = (float(math.sqrt(max(x, 0.0))) for x in np.diag(cov))
    return RelaxationFit(tau=tau, tau_error=tau_err, amplitude=a, amplitude_error=a_err,
                         residual_rms=rms, t_max=t_end,
                         method=method, t_min=t_min, n_points=int(n), n_replicas=int(n_rep),
                         inefficiency=ineff, covariance=np.asarray(cov, dtype=float),
                         truncated=truncated)
