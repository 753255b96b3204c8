r"""Shear viscosity from the transverse current autocorrelation function (TCAF).

Theory
------
For a wave vector :math:`\mathbf k = k\,\hat e_\beta` (``k_axis`` :math:`\beta`) and the
momentum component :math:`\alpha \ne \beta` (``v_axis``), the Fourier component of the
transverse momentum density is

.. math::

    j(k, t) = \sum_{i=1}^N m_i\, v_{i\alpha}(t)\, e^{-\mathrm i k q_{i\beta}(t)},
    \qquad k_n = \frac{2\pi n}{L_\beta},\ n = 1, 2, \dots

In linearised hydrodynamics the transverse momentum does not couple to pressure or energy
and diffuses with the kinematic viscosity :math:`\nu = \eta/\rho`,
:math:`\partial_t j = -\nu k^2 j` (+ fluctuations), so its autocorrelation function decays
exponentially,

.. math::

    C(k, t) = \langle \operatorname{Re}\, j(k, t_0 + t)\, j^*(k, t_0)\rangle_{t_0}
            = C(k, 0)\, e^{-\nu k^2 t},
    \qquad C(k, 0) = k_B T \sum_i m_i \ \text{(equipartition)},

and the shear viscosity follows from the fitted decay rate :math:`\lambda = \nu k^2` as
:math:`\eta(k) = \rho\,\lambda/k^2`, :math:`\rho` the mass density [PA94]_ [HE02]_.  At
finite :math:`k` the viscosity is wave-vector dependent; for small :math:`k`,
:math:`\eta(k) = \eta_0 (1 - a k^2 + \dots)` and :math:`\eta_0` is obtained by
extrapolating several modes to :math:`k \to 0` (:func:`extrapolate_viscosity`).

At short times :math:`C(k,t)` is not exponential (it starts with zero slope, the
"ballistic" regime; in DPD/SDPD the thermostat adds its own short-time decay), and at
long times it is lost in the noise; the fit is therefore restricted to a window, by default
from :math:`t = 0` to the first lag where :math:`C(t)/C(0)` falls below ``cutoff``, with a
free amplitude so that a short-time deviation shifts the intercept rather than the slope.
The smallest modes (:math:`n = 1, 2, 3`) are normally used: they are the most
hydrodynamic, but decay slowest, so the trajectory must be many times
:math:`1/(\nu k_1^2)` long.

Statistical errors
------------------
:func:`current_autocorrelation` averages over time origins :math:`t_0` and splits the
origins into ``n_blocks`` consecutive blocks; with blocks much longer than the correlation
time :math:`1/(\nu k^2)` the block estimates :math:`C_b(t)` are nearly independent
[FP89]_.  Errors of derived quantities (the normalised :math:`C(t)/C(0)`, the fitted
viscosity) are delete-one-block jackknife estimates [EF82]_: with
:math:`\bar C_{(b)} = (B\bar C - C_b)/(B - 1)` the mean without block :math:`b` and
:math:`\theta_{(b)}` the quantity computed from it,

.. math::

    \sigma_\theta^2 = \frac{B-1}{B}\sum_{b=1}^{B}\bigl(\theta_{(b)} - \bar\theta\bigr)^2,
    \qquad \bar\theta = \frac1B\sum_b \theta_{(b)} .

For a plain mean this equals :math:`s/\sqrt B` (:math:`s` the standard deviation of the
block values); for the fit it accounts for the strong correlation between the lags of one
:math:`C(t)`, which a least-squares covariance with independent point errors ignores.  The
error is itself uncertain by about :math:`1/\sqrt{2(B-1)}` (24 % for 10 blocks).

Units: positions and ``box_length`` [length], velocities [length/time], masses [mass];
:math:`j` [mass length/time], :math:`C` [mass² length²/time²], ``dt`` [time],
:math:`k` [1/length], :math:`\nu` [length²/time], ``mass_density`` [mass/length³],
:math:`\eta` [mass/(length time)].

References
----------
.. [PA94] B. J. Palmer, "Transverse-current autocorrelation-function calculations of the
   shear viscosity for molecular liquids", Phys. Rev. E 49, 359 (1994).
.. [HE02] B. Hess, "Determining the shear viscosity of model liquids from molecular
   dynamics simulations", J. Chem. Phys. 116, 209 (2002).
.. [FP89] H. Flyvbjerg and H. G. Petersen, "Error estimates on averages of correlated
   data", J. Chem. Phys. 91, 461 (1989).
.. [EF82] B. Efron, *The Jackknife, the Bootstrap and Other Resampling Plans*, SIAM (1982).
.. [HM13] J.-P. Hansen and I. R. McDonald, *Theory of Simple Liquids*, 4th ed., Academic
   Press (2013), Section 8.3.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from .. import validation as v
from ..errors import InputError

__all__ = [
    "KExtrapolation",
    "TCAFFit",
    "current_autocorrelation",
    "extrapolate_viscosity",
    "mode_wavenumbers",
    "transverse_current",
    "viscosity_from_tcaf",
]

_AXES = (0, 1, 2)
_CHUNK_ELEMENTS = 4_000_000      # frames x particles handled at once in transverse_current


# --------------------------------------------------------------------------- validation
def _axis(name, axis) -> int:
    if isinstance(axis, bool) or axis not in _AXES:
        raise InputError(f"{name} = {axis!r}: expected 0, 1 or 2 (x, y or z)")
    return int(axis)


def _modes(modes) -> np.ndarray:
    if isinstance(modes, (str, bytes)):
        raise InputError(f"modes = {modes!r}: expected a sequence of positive integers")
    arr = np.atleast_1d(np.asarray(modes, dtype=object))
    if arr.ndim != 1 or arr.size == 0:
        raise InputError(f"modes = {modes!r}: expected a non-empty 1-D sequence of positive "
                         f"integers, e.g. (1, 2, 3)")
    out = []
    for i, n in enumerate(arr):
        out.append(v.integer(f"modes[{i}]", n, minimum=1))
    return np.asarray(out, dtype=int)


def _frames(name, values, shape_hint):
    a = np.asarray(values, dtype=float)
    if a.ndim != 3 or a.shape[2] != 3:
        raise InputError(f"{name} must have shape {shape_hint}, got shape {a.shape}")
    if not np.all(np.isfinite(a)):
        bad = np.argwhere(~np.isfinite(a))[0]
        raise InputError(f"{name}[{bad[0]}, {bad[1]}, {bad[2]}] = {a[tuple(bad)]!r}: "
                         f"must be finite")
    return a


def _masses(masses, n) -> np.ndarray:
    m = np.asarray(masses, dtype=float)
    if m.ndim == 0:
        m = np.full(n, float(m))
    if m.shape != (n,):
        raise InputError(f"masses must be a positive number or have shape ({n},) (one per "
                         f"particle), got shape {np.shape(masses)}")
    bad = np.flatnonzero(~(np.isfinite(m) & (m > 0)))
    if bad.size:
        raise InputError(f"masses[{bad[0]}] = {m[bad[0]]!r}: must be a finite number > 0")
    return m


def mode_wavenumbers(box_length, modes=(1, 2, 3)) -> np.ndarray:
    r"""Wave numbers :math:`k_n = 2\pi n / L` [1/length] of the modes ``modes`` (1-D array)."""
    box_length = v.positive_real("box_length", box_length)
    return 2.0 * np.pi * _modes(modes) / box_length


# --------------------------------------------------------------------------- currents
def transverse_current(positions, velocities, masses, box_length, k_axis=2, v_axis=0,
                       modes=(1, 2, 3)):
    r"""Fourier components of the transverse momentum density for each frame.

    .. math::

        j(t, n) = \sum_{i=1}^N m_i\, v_{i,\alpha}(t)\, \exp\!\bigl(-\mathrm i\, k_n\,
        q_{i,\beta}(t)\bigr), \qquad k_n = 2\pi n / L_\beta,

    with :math:`\alpha` = ``v_axis`` and :math:`\beta` = ``k_axis``.

    Parameters
    ----------
    positions : array_like, shape (F, N, 3)
        Positions of N particles in F frames [length]; wrapped or unwrapped (the phase is
        periodic in :math:`L_\beta`).
    velocities : array_like, shape (F, N, 3)
        Velocities [length/time].
    masses : float or array_like, shape (N,)
        Particle masses [mass], > 0.
    box_length : float
        Box length :math:`L_\beta` along ``k_axis`` [length], > 0.
    k_axis : int
        Axis of the wave vector (0, 1, 2 for x, y, z).
    v_axis : int
        Velocity component (0, 1, 2); must differ from ``k_axis`` (a transverse current).
    modes : sequence of int
        Mode numbers :math:`n \ge 1`.

    Returns
    -------
    j : numpy.ndarray of complex, shape (F, len(modes))
        :math:`j(t, n)` [mass length/time].  The wave numbers are
        :func:`mode_wavenumbers` ``(box_length, modes)``.

    Raises
    ------
    dissipy.errors.InputError
        (a :class:`ValueError`) For malformed or non-finite arrays, mismatched shapes,
        non-positive masses or box length, invalid axes or ``k_axis == v_axis``, or mode
        numbers that are not positive integers.
    """
    pos = _frames("positions", positions, "(F, N, 3) (frames, particles, xyz)")
    vel = _frames("velocities", velocities, "(F, N, 3) (frames, particles, xyz)")
    if vel.shape != pos.shape:
        raise InputError(f"velocities must have the shape of positions {pos.shape}, got "
                         f"shape {vel.shape}")
    n_frames, n_part, _ = pos.shape
    if n_frames == 0 or n_part == 0:
        raise InputError(f"positions must hold at least one frame and one particle, got "
                         f"shape {pos.shape}")
    m = _masses(masses, n_part)
    k_axis = _axis("k_axis", k_axis)
    v_axis = _axis("v_axis", v_axis)
    if k_axis == v_axis:
        raise InputError(f"k_axis = v_axis = {k_axis}: the transverse current needs the "
                         f"velocity component perpendicular to the wave vector; choose "
                         f"different axes (e.g. k_axis=2, v_axis=0)")
    k = mode_wavenumbers(box_length, modes)

    q = pos[:, :, k_axis]
    p = vel[:, :, v_axis] * m                       # (F, N) momenta along v_axis
    out = np.empty((n_frames, k.size), dtype=complex)
    chunk = max(1, _CHUNK_ELEMENTS // n_part)
    for f0 in range(0, n_frames, chunk):
        qc, pc = q[f0:f0 + chunk], p[f0:f0 + chunk]
        for a, kn in enumerate(k):
            out[f0:f0 + chunk, a] = np.einsum("fi,fi->f", pc, np.exp(-1j * kn * qc))
    return out


# --------------------------------------------------------------------------- correlation
def _jackknife_means(blocks):
    """Delete-one-block means (B, ...) of block values (B, ...)."""
    n_b = blocks.shape[0]
    return (blocks.sum(axis=0)[None] - blocks) / (n_b - 1)


def _jackknife_error(theta):
    """Jackknife standard error from delete-one values theta (B, ...)."""
    n_b = theta.shape[0]
    dev = theta - theta.mean(axis=0)[None]
    return np.sqrt((n_b - 1) / n_b * np.sum(dev * dev, axis=0))


def current_autocorrelation(j, max_lag, normalize=True, n_blocks=10, return_blocks=False):
    r"""Time-origin averaged autocorrelation of a (complex) current, with block errors.

    .. math::

        C(t_\ell) = \frac{1}{N_0}\sum_{s=0}^{N_0 - 1}
        \operatorname{Re}\bigl[j(s + \ell)\, j^*(s)\bigr],
        \qquad \ell = 0, \dots, \texttt{max\_lag},

    over the :math:`N_0 = B\,\lfloor (F - \ell_{\max})/B \rfloor` time origins that have all
    lags :math:`\le \ell_{\max}` in the series (so every lag is averaged over the same
    origins; the :math:`< B` left-over origins at the end are dropped).  The origins are cut
    into ``n_blocks`` = :math:`B` consecutive blocks; each block's
    :math:`C_b(t_\ell)` is computed with FFTs (a cross-correlation of the block with the
    block extended by :math:`\ell_{\max}` frames, :math:`O(F \log F)` in all) and
    :math:`C = \frac1B \sum_b C_b`.

    The standard error is the delete-one-block jackknife error (module documentation): for
    ``normalize=False`` this is :math:`s_b/\sqrt B`; for ``normalize=True`` it is the error
    of the ratio :math:`\bar C(t)/\bar C(0)`, including the correlation of numerator and
    denominator (so it is 0 at :math:`t = 0`).

    Parameters
    ----------
    j : array_like, shape (F,) or (F, M)
        Current time series (complex or real), e.g. from :func:`transverse_current`;
        columns are independent series (modes).
    max_lag : int
        Largest lag :math:`\ell_{\max} \ge 1` in frames; requires
        :math:`F - \ell_{\max} \ge B`.
    normalize : bool
        Return :math:`C(t)/C(0)` (default) instead of :math:`C(t)`.
    n_blocks : int
        Number of blocks :math:`B \ge 2` of time origins.  Blocks should be much longer
        than the correlation time.
    return_blocks : bool
        Also return the per-block, unnormalised :math:`C_b(t)` (input of
        :func:`viscosity_from_tcaf` ``blocks=``).

    Returns
    -------
    c : numpy.ndarray, shape (max_lag + 1,) or (max_lag + 1, M)
        :math:`C(t_\ell)` or :math:`C(t_\ell)/C(0)`.
    c_err : numpy.ndarray, same shape
        Jackknife standard error of ``c``.
    c_blocks : numpy.ndarray, shape (B, max_lag + 1) or (B, max_lag + 1, M)
        Only with ``return_blocks``: the unnormalised block values :math:`C_b(t_\ell)`.

    Raises
    ------
    dissipy.errors.InputError
        (a :class:`ValueError`) If ``j`` is not 1-D or 2-D or not finite, if
        ``max_lag``/``n_blocks`` are not integers in range, if the series is too short, or
        if ``normalize`` and :math:`C(0) = 0` for some column.
    """
    try:
        arr = np.asarray(j, dtype=complex)
    except (TypeError, ValueError):
        raise InputError("j must be an array of (complex) numbers, shape (F,) or (F, M)") \
            from None
    if arr.ndim not in (1, 2):
        raise InputError(f"j must have shape (F,) or (F, M) (frames first), got shape "
                         f"{arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise InputError("j must contain only finite values")
    squeeze = arr.ndim == 1
    if squeeze:
        arr = arr[:, None]
    n_frames = arr.shape[0]
    max_lag = v.integer("max_lag", max_lag, minimum=1)
    n_blocks = v.integer("n_blocks", n_blocks, minimum=2)
    n_orig = n_frames - max_lag
    if n_orig < n_blocks:
        raise InputError(f"max_lag = {max_lag} with n_blocks = {n_blocks}: the series has "
                         f"F = {n_frames} frames, which leaves {max(n_orig, 0)} time origins "
                         f"with every lag; need F - max_lag >= n_blocks (use a smaller "
                         f"max_lag or n_blocks, or a longer series)")
    length = n_orig // n_blocks
    seg = length + max_lag
    from scipy import fft as _fft  # imported on use: a run that never fits starts faster

    nfft = _fft.next_fast_len(seg)
    idx = (np.arange(n_blocks) * length)[:, None] + np.arange(seg)[None, :]
    y = arr[idx]                                            # (B, seg, M)
    y_hat = _fft.fft(y, nfft, axis=1)
    x_hat = _fft.fft(y[:, :length], nfft, axis=1)
    # ifft(Y conj X)[l] = sum_s y[s + l] conj x[s]; no wrap-around since s + l < seg <= nfft
    corr = _fft.ifft(y_hat * np.conj(x_hat), axis=1)[:, :max_lag + 1].real / length
    c_mean = corr.mean(axis=0)
    jack = _jackknife_means(corr)
    if normalize:
        bad = np.flatnonzero(~(c_mean[0] > 0) | ~np.all(jack[:, 0] > 0, axis=0))
        if bad.size:
            raise InputError(f"normalize=True but C(0) = {c_mean[0, bad[0]]!r} (column "
                             f"{bad[0]}) is not > 0 in every block; the current is zero")
        c_out = c_mean / c_mean[0]
        err = _jackknife_error(jack / jack[:, :1])
    else:
        c_out = c_mean
        err = _jackknife_error(jack)
    if squeeze:
        c_out, err, corr = c_out[:, 0], err[:, 0], corr[:, :, 0]
    if return_blocks:
        return c_out, err, corr
    return c_out, err


# --------------------------------------------------------------------------- fits
class TCAFFit(NamedTuple):
    """Result of :func:`viscosity_from_tcaf`.

    Attributes
    ----------
    eta, eta_err : float
        Shear viscosity :math:`\\eta(k) = \\rho\\lambda/k^2` and its standard error.
    nu, nu_err : float
        Kinematic viscosity :math:`\\nu(k) = \\lambda/k^2` and its standard error.
    decay_rate, decay_rate_err : float
        Fitted :math:`\\lambda = \\nu k^2` [1/time] and its standard error.
    amplitude : float
        Fitted amplitude of :math:`C(t)/C(0)` (1 for a pure exponential; exactly 1 with
        ``free_amplitude=False``).
    n_points : int
        Number of lags in the fit window.
    t_max : float
        Last time in the fit window.
    error_method : str
        ``"jackknife"`` (from ``blocks``) or ``"fit"`` (least-squares covariance).
    """

    eta: float
    eta_err: float
    nu: float
    nu_err: float
    decay_rate: float
    decay_rate_err: float
    amplitude: float
    n_points: int
    t_max: float
    error_method: str


def _decay_fit(t, r, method, free_amplitude, want_err):
    """Fit r(t) = A exp(-lam t); return (lam, A, lam_err_fit)."""
    if method == "log":
        y = np.log(r)
        if free_amplitude:
            x = np.column_stack([np.ones_like(t), -t])
        else:
            x = -t[:, None]
        coef, *_ = np.linalg.lstsq(x, y, rcond=None)
        lam = float(coef[-1])
        amp = float(np.exp(coef[0])) if free_amplitude else 1.0
        err = np.nan
        if want_err:
            dof = t.size - x.shape[1]
            res = y - x @ coef
            s2 = float(res @ res) / dof
            cov = s2 * np.linalg.inv(x.T @ x)
            err = math.sqrt(max(cov[-1, -1], 0.0))
        return lam, amp, err
    # nonlinear: start from the log fit where it is defined
    pos = r > 0
    if np.count_nonzero(pos) >= 2:
        lam0, amp0, _ = _decay_fit(t[pos], r[pos], "log", free_amplitude, False)
    else:
        lam0, amp0 = 1.0 / max(t[-1], np.finfo(float).tiny), 1.0
    if free_amplitude:
        def model(tt, a, lam):
            return a * np.exp(-lam * tt)
        p0 = (amp0, lam0)
    else:
        def model(tt, lam):
            return np.exp(-lam * tt)
        p0 = (lam0,)
    try:
        # lazy: scipy takes ~0.3 s to import; only this function needs it
        from scipy.optimize import curve_fit

        popt, pcov = curve_fit(model, t, r, p0=p0, maxfev=10000)
    except RuntimeError as exc:                      # pragma: no cover - defensive
        raise InputError(f"method='nonlinear': the exponential fit did not converge "
                         f"({exc}); try method='log' or a different fit_range") from None
    lam = float(popt[-1])
    amp = float(popt[0]) if free_amplitude else 1.0
    err = math.sqrt(max(float(pcov[-1, -1]), 0.0)) if want_err else np.nan
    return lam, amp, err


def viscosity_from_tcaf(C, dt, k, mass_density, fit_range=None, cutoff=0.2, method="log",
                        blocks=None, free_amplitude=True) -> TCAFFit:
    r"""Shear viscosity from an exponential fit of one transverse current autocorrelation.

    The normalised :math:`r(t) = C(t)/C(0)`, :math:`t_\ell = \ell\,\Delta t`, is fitted on a
    window by

    .. math::

        r(t) = A\, e^{-\lambda t}, \qquad \nu = \lambda/k^2, \qquad \eta = \rho\,\nu ,

    * ``method="log"`` (default): linear least squares of :math:`\ln r` on
      :math:`(1, -t)` (unweighted, so every lag of the window counts equally in log space);
    * ``method="nonlinear"``: :func:`scipy.optimize.curve_fit` of :math:`A e^{-\lambda t}`
      to :math:`r` itself (unweighted; gives less weight to the noisy tail, tolerates
      values :math:`\le 0`), started from the log fit.

    With ``free_amplitude=False``, :math:`A = 1` is imposed.

    The window is ``fit_range = (t_min, t_max)`` if given, else the lags
    :math:`0 \le \ell < \ell_c` with :math:`\ell_c` the first lag where
    :math:`r < ` ``cutoff``.

    Error: with ``blocks`` (the per-block :math:`C_b(t)` from
    :func:`current_autocorrelation` ``return_blocks=True``) the fit is repeated on every
    delete-one-block mean, normalised by its own :math:`C(0)`, on the same window, and the
    jackknife error of :math:`\lambda` is returned (recommended: it includes the
    correlation between lags).  Without ``blocks`` the error is the least-squares
    covariance scaled by the residual scatter, which treats the lags as independent and
    normally **underestimates** the error of a correlation function; use it only as an
    indication.  :math:`\sigma_\eta = \rho\,\sigma_\lambda/k^2`.

    Parameters
    ----------
    C : array_like, shape (T,)
        :math:`C(t_\ell)`, :math:`\ell = 0..T-1`, normalised or not (:math:`C(0) > 0`).
    dt : float
        Time between lags [time], > 0.
    k : float
        Wave number of the mode [1/length], > 0 (:func:`mode_wavenumbers`).
    mass_density : float
        Mass density :math:`\rho` = total mass / volume [mass/length³], > 0.
    fit_range : tuple (t_min, t_max), optional
        Fit window in time units (inclusive, :math:`0 \le t_{\min} < t_{\max}`); at least 3
        lags.
    cutoff : float
        Default window end, :math:`0 < \text{cutoff} < 1` (used when ``fit_range`` is None).
    method : {"log", "nonlinear"}
        Fit method (above).
    blocks : array_like, shape (B, T), optional
        Block values :math:`C_b(t)` whose mean is ``C`` (up to normalisation; checked).
    free_amplitude : bool
        Fit :math:`A` (default) or impose :math:`A = 1`.

    Returns
    -------
    TCAFFit
        ``(eta, eta_err, nu, nu_err, decay_rate, decay_rate_err, amplitude, n_points,
        t_max, error_method)``.

    Raises
    ------
    dissipy.errors.InputError
        (a :class:`ValueError`) For malformed input, a window with fewer than 3 lags,
        values :math:`\le 0` in the window with ``method="log"``, ``blocks`` whose mean
        is not ``C``, or a fitted decay rate :math:`\le 0` (no decay: the window or the
        data are wrong).
    """
    c = v.real_vector("C", C)
    if c.size < 3:
        raise InputError(f"C has {c.size} lags; need at least 3")
    if not c[0] > 0:
        raise InputError(f"C[0] = {c[0]!r}: must be > 0 (the autocorrelation at t = 0)")
    dt = v.positive_real("dt", dt)
    k = v.positive_real("k", k)
    rho = v.positive_real("mass_density", mass_density)
    method = v.one_of("method", method, ("log", "nonlinear"))
    r = c / c[0]
    t = dt * np.arange(c.size)

    if fit_range is None:
        cutoff = v.real("cutoff", cutoff)
        if not 0.0 < cutoff < 1.0:
            raise InputError(f"cutoff = {cutoff!r}: must lie strictly between 0 and 1")
        below = np.flatnonzero(r < cutoff)
        end = int(below[0]) if below.size else c.size
        mask = np.arange(c.size) < end
        where = f"the window 0 <= t < {end * dt!r} where C/C(0) >= cutoff = {cutoff!r}"
    else:
        if isinstance(fit_range, (str, bytes)) or not hasattr(fit_range, "__len__") \
                or len(fit_range) != 2:
            raise InputError(f"fit_range = {fit_range!r}: expected a pair (t_min, t_max)")
        t_min = v.nonnegative_real("fit_range[0]", fit_range[0])
        t_max = v.real("fit_range[1]", fit_range[1])
        if not t_max > t_min:
            raise InputError(f"fit_range = {fit_range!r}: need t_max > t_min")
        eps = 1e-9 * dt
        mask = (t >= t_min - eps) & (t <= t_max + eps)
        where = f"fit_range = {tuple(fit_range)!r}"
    n_fit = int(np.count_nonzero(mask))
    if n_fit < 3:
        raise InputError(f"{where} holds {n_fit} lag(s); need at least 3 (dt = {dt!r}); "
                         f"widen the window or sample more often")
    if method == "log" and not np.all(r[mask] > 0):
        raise InputError(f"method='log': C/C(0) has values <= 0 in {where}; shorten the "
                         f"window or use method='nonlinear'")

    lam, amp, lam_err = _decay_fit(t[mask], r[mask], method, free_amplitude,
                                   want_err=blocks is None)
    error_method = "fit"
    if blocks is not None:
        b = np.asarray(blocks, dtype=float)
        if b.ndim != 2 or b.shape[1] != c.size or b.shape[0] < 2:
            raise InputError(f"blocks must have shape (B, {c.size}) with B >= 2 (one row per "
                             f"block, as returned by current_autocorrelation(..., "
                             f"return_blocks=True) for one mode), got shape {b.shape}")
        if not np.all(np.isfinite(b)):
            raise InputError("blocks must contain only finite values")
        bm = b.mean(axis=0)
        if not (bm[0] > 0 and np.allclose(bm / bm[0], r, rtol=1e-6, atol=1e-9)):
            raise InputError("blocks: their mean, normalised by its t = 0 value, differs "
                             "from C/C(0); pass C = blocks.mean(axis=0) (or its normalised "
                             "form) with the blocks of the same mode")
        jack = _jackknife_means(b)
        if not np.all(jack[:, 0] > 0):
            raise InputError("blocks: a delete-one-block mean has C(0) <= 0")
        rj = jack / jack[:, :1]
        if method == "log" and not np.all(rj[:, mask] > 0):
            raise InputError(f"method='log': a delete-one-block C/C(0) has values <= 0 in "
                             f"{where}; shorten the window or use method='nonlinear'")
        lams = np.array([_decay_fit(t[mask], row[mask], method, free_amplitude, False)[0]
                         for row in rj])
        lam_err = float(_jackknife_error(lams))
        error_method = "jackknife"
    if not lam > 0:
        raise InputError(f"the fitted decay rate is {lam!r} <= 0 in {where}: C(t) does not "
                         f"decay there; check the data, dt and the window")
    nu = lam / k ** 2
    nu_err = lam_err / k ** 2
    return TCAFFit(eta=rho * nu, eta_err=rho * nu_err, nu=nu, nu_err=nu_err,
                   decay_rate=lam, decay_rate_err=float(lam_err), amplitude=amp,
                   n_points=n_fit, t_max=float(t[mask][-1]), error_method=error_method)


class KExtrapolation(NamedTuple):
    """Result of :func:`extrapolate_viscosity`.

    Attributes
    ----------
    eta0, eta0_err : float
        Extrapolated :math:`\\eta_0 = \\eta(k \\to 0)` and its standard error.
    a, a_err : float
        Coefficient :math:`a` [length²] of the chosen form and its standard error.
    chi2_red : float
        :math:`\\chi^2/(n - 2)` with the given errors (``nan`` for two modes).
    form : str
        ``"linear"`` or ``"lorentzian"``.
    """

    eta0: float
    eta0_err: float
    a: float
    a_err: float
    chi2_red: float
    form: str


def extrapolate_viscosity(k, eta, eta_err, form="linear", absolute_sigma=True) \
        -> KExtrapolation:
    r"""Extrapolate wave-vector dependent viscosities :math:`\eta(k_n)` to :math:`k \to 0`.

    * ``form="linear"`` [PA94]_ [HE02]_: :math:`\eta(k) = \eta_0 (1 - a k^2)`, a weighted
      straight-line fit :math:`\eta = c_0 + c_1 k^2` with weights :math:`1/\sigma_n^2`;
      :math:`\eta_0 = c_0`, :math:`a = -c_1/c_0`;
    * ``form="lorentzian"``: :math:`\eta(k) = \eta_0/(1 + a k^2)`, the same fit of
      :math:`1/\eta = c_0 + c_1 k^2` (errors :math:`\sigma_n/\eta_n^2`);
      :math:`\eta_0 = 1/c_0`, :math:`a = c_1/c_0`.

    Errors come from the fit covariance :math:`(X^T W X)^{-1}` with the given
    :math:`\sigma_n` (``absolute_sigma=True``, the default; exact for two modes) or scaled
    by :math:`\chi^2/(n-2)` (``absolute_sigma=False``, needs :math:`n \ge 3`), and are
    propagated to :math:`\eta_0` and :math:`a` to first order.

    Parameters
    ----------
    k : array_like, shape (n,)
        Distinct wave numbers [1/length], > 0, :math:`n \ge 2`.
    eta : array_like, shape (n,)
        :math:`\eta(k_n)`, > 0 (e.g. ``TCAFFit.eta`` per mode).
    eta_err : array_like, shape (n,)
        Their standard errors, > 0.
    form : {"linear", "lorentzian"}
    absolute_sigma : bool

    Returns
    -------
    KExtrapolation
        ``(eta0, eta0_err, a, a_err, chi2_red, form)``.

    Raises
    ------
    dissipy.errors.InputError
        (a :class:`ValueError`) For mismatched or invalid arrays, fewer than 2 distinct
        wave numbers, or ``absolute_sigma=False`` with fewer than 3 modes.
    """
    kk = v.real_vector("k", k, positive=True)
    e = v.real_vector("eta", eta, positive=True)
    s = v.real_vector("eta_err", eta_err, positive=True)
    if not (kk.size == e.size == s.size):
        raise InputError(f"k, eta and eta_err must have the same length, got {kk.size}, "
                         f"{e.size} and {s.size}")
    form = v.one_of("form", form, ("linear", "lorentzian"))
    if np.unique(kk).size < 2:
        raise InputError(f"k = {kk.tolist()!r}: need at least 2 distinct wave numbers")
    if not absolute_sigma and kk.size < 3:
        raise InputError(f"absolute_sigma=False needs at least 3 modes to estimate the "
                         f"scatter, got {kk.size}")
    if form == "linear":
        y, sy = e, s
    else:
        y, sy = 1.0 / e, s / e ** 2
    x = np.column_stack([np.ones_like(kk), kk ** 2])
    w = 1.0 / sy ** 2
    xtwx = x.T @ (w[:, None] * x)
    cov = np.linalg.inv(xtwx)
    coef = cov @ (x.T @ (w * y))
    res = y - x @ coef
    dof = kk.size - 2
    chi2_red = float(np.sum(w * res ** 2) / dof) if dof > 0 else float("nan")
    if not absolute_sigma:
        cov = cov * chi2_red
    c0, c1 = coef
    if form == "linear":
        eta0 = c0
        g_eta = np.array([1.0, 0.0])
        a = -c1 / c0
        g_a = np.array([c1 / c0 ** 2, -1.0 / c0])
    else:
        eta0 = 1.0 / c0
        g_eta = np.array([-1.0 / c0 ** 2, 0.0])
        a = c1 / c0
        g_a = np.array([-c1 / c0 ** 2, 1.0 / c0])
    eta0_err = math.sqrt(max(float(g_eta @ cov @ g_eta), 0.0))
    a_err = math.sqrt(max(float(g_a @ cov @ g_a), 0.0))
    return KExtrapolation(eta0=float(eta0), eta0_err=eta0_err, a=float(a), a_err=a_err,
                          chi2_red=chi2_red, form=form)
