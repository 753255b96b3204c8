r"""Speed of sound from a standing longitudinal wave or from a travelling pulse.

Standing wave
-------------
The longitudinal momentum-density mode of wave number :math:`k = 2\pi n/L` along the axis
:math:`\alpha` is

.. math::

    A(t) = \sum_i m_i v_{i\alpha}(t) \sin(k q_{i\alpha}(t)), \qquad
    B(t) = \sum_i m_i v_{i\alpha}(t) \cos(k q_{i\alpha}(t)),

(:math:`B - \mathrm i A = \sum_i m_i v_{i\alpha} e^{-\mathrm i k q_{i\alpha}}`).  A
perturbation of one mode (an initial velocity field :math:`v_\alpha \propto \sin kq`, or a
density wave) relaxes as a damped oscillation

.. math::

    a(t) = A_0\, e^{-\Gamma t} \cos(\omega t + \varphi)\ (+\ C),

the solution of the damped oscillator :math:`\ddot a + 2\Gamma\dot a + c^2k^2 a = 0`,
whose frequency is :math:`\omega^2 = c^2 k^2 - \Gamma^2`.  :func:`sound_speed_from_mode`
fits this form and returns

.. math::

    c = \frac{\sqrt{\omega^2 + \Gamma^2}}{k}, \qquad c_\phi = \frac{\omega}{k},
    \qquad \Gamma_s = \frac{\Gamma}{k^2}.

In linearised hydrodynamics the sound modes are :math:`e^{(\pm\mathrm i c_s k -
\Gamma_s k^2)t}` with the adiabatic sound speed :math:`c_s` and the sound attenuation
coefficient :math:`\Gamma_s = \tfrac12\bigl[(\tfrac43\eta + \zeta)/\rho + (\gamma - 1)
D_T\bigr]` [HM13]_ [BY80]_, so :math:`c` and :math:`c_\phi` both equal :math:`c_s` to
order :math:`k^2`; they differ by :math:`O((\Gamma/\omega)^2)`, which measures how far the
mode is from the hydrodynamic limit (use the smallest :math:`k` and check that
:math:`\Gamma \ll \omega`).  In a closed periodic system the wave of a non-isothermal
fluid also excites the non-oscillating heat mode (:math:`e^{-D_T k^2 t}`) in density
signals; the optional constant ``offset`` absorbs a slowly varying or constant background
over the fit window.

Travelling pulse
----------------
:func:`sound_speed_from_pulse` tracks the position :math:`x_p(t)` of the peak (or of a
front, where the signal crosses a fraction of the peak height) of a pulse in profiles
sampled at several times and fits :math:`x_p = x_0 + u t`; for a weak pulse :math:`|u|`
is the sound speed.

Errors
------
Fits use :func:`scipy.optimize.curve_fit` / linear least squares; the covariance is
:math:`(J^T W J)^{-1}` with the given absolute ``sigma``, or scaled by the residual
:math:`\chi^2/(n - p)` without it (assumes independent residuals; noise that is correlated
in time, as in an equilibrium fluctuation, makes this an underestimate: then fit several
independent runs and use their scatter).  :math:`\sigma_c` is propagated to first order
with the :math:`(\omega, \Gamma)` covariance,
:math:`\sigma_c^2 = g^T \Sigma g`, :math:`g = (\omega, \Gamma)/(k^2 c)`.

Units: positions [length], velocities [length/time], masses [mass]; :math:`A, B` [mass
length/time]; ``t`` [time]; ``k`` [1/length]; :math:`\omega, \Gamma` [1/time];
:math:`c` [length/time]; :math:`\Gamma_s` [length²/time].

References
----------
.. [HM13] J.-P. Hansen and I. R. McDonald, *Theory of Simple Liquids*, 4th ed., Academic
   Press (2013), Section 8.5.
.. [BY80] J. P. Boon and S. Yip, *Molecular Hydrodynamics*, McGraw-Hill (1980), Chapter 2.
.. [PR07] W. H. Press et al., *Numerical Recipes*, 3rd ed., Cambridge University Press
   (2007), Section 15.5.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from .. import validation as _val
from ..errors import InputError
from .transverse_current import _axis, _frames, _masses

__all__ = [
    "PulseFit",
    "SoundFit",
    "sound_speed_from_mode",
    "sound_speed_from_pulse",
    "standing_wave_mode",
]

_CHUNK_ELEMENTS = 4_000_000


# --------------------------------------------------------------------------- mode signal
def standing_wave_mode(positions, velocities, masses, box_length, axis=0, mode=1):
    r"""Sine and cosine projections of the longitudinal current of one mode, per frame.

    .. math::

        A(t) = \sum_i m_i v_{i\alpha} \sin(k q_{i\alpha}), \quad
        B(t) = \sum_i m_i v_{i\alpha} \cos(k q_{i\alpha}), \quad
        k = \frac{2\pi\,\text{mode}}{L_\alpha},

    with :math:`\alpha` = ``axis``.  The complex current is ``b - 1j * a``.

    Parameters
    ----------
    positions, velocities : array_like, shape (F, N, 3)
        Frames of positions [length] (wrapped or not) and velocities [length/time].
    masses : float or array_like, shape (N,)
        Masses [mass], > 0.
    box_length : float
        Box length :math:`L_\alpha` along ``axis`` [length], > 0.
    axis : int
        0, 1 or 2: direction of both the wave vector and the velocity component.
    mode : int
        Mode number :math:`\ge 1`.

    Returns
    -------
    a, b : numpy.ndarray, shape (F,)
        :math:`A(t)` and :math:`B(t)` [mass length/time].

    Raises
    ------
    dissipy.errors.InputError
        (a :class:`ValueError`) For malformed arrays, non-positive masses or box length,
        an invalid axis or a mode number that is not a positive integer.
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
    axis = _axis("axis", axis)
    box = _val.positive_real("box_length", box_length)
    mode = _val.integer("mode", mode, minimum=1)
    k = 2.0 * np.pi * mode / box
    a = np.empty(n_frames)
    b = np.empty(n_frames)
    chunk = max(1, _CHUNK_ELEMENTS // n_part)
    for f0 in range(0, n_frames, chunk):
        q = k * pos[f0:f0 + chunk, :, axis]
        p = vel[f0:f0 + chunk, :, axis] * m
        a[f0:f0 + chunk] = np.einsum("fi,fi->f", p, np.sin(q))
        b[f0:f0 + chunk] = np.einsum("fi,fi->f", p, np.cos(q))
    return a, b


# --------------------------------------------------------------------------- damped fit
class SoundFit(NamedTuple):
    """Result of :func:`sound_speed_from_mode`.

    Attributes
    ----------
    c, c_err : float
        :math:`c = \\sqrt{\\omega^2 + \\Gamma^2}/k` and its standard error.
    omega, omega_err : float
        Angular frequency :math:`\\omega > 0` [1/time] and its error.
    gamma, gamma_err : float
        Damping rate :math:`\\Gamma` [1/time] and its error.
    phase_speed, phase_speed_err : float
        :math:`\\omega/k` and its error.
    attenuation, attenuation_err : float
        :math:`\\Gamma/k^2` [length²/time] and its error.
    amplitude : float
        :math:`A_0 \\ge 0` (referred to :math:`t = 0`).
    phase : float
        :math:`\\varphi \\in (-\\pi, \\pi]` (referred to :math:`t = 0`).
    offset : float
        Fitted constant :math:`C` (0 without ``offset``).
    chi2_red : float
        :math:`\\chi^2/(n - p)` with the weights used.
    """

    c: float
    c_err: float
    omega: float
    omega_err: float
    gamma: float
    gamma_err: float
    phase_speed: float
    phase_speed_err: float
    attenuation: float
    attenuation_err: float
    amplitude: float
    phase: float
    offset: float
    chi2_red: float


def _basis(tau, omega, gamma, offset):
    """(G, n, p) basis e^{-Gamma tau}(cos, sin)[, 1] for parameter arrays of shape (G,)."""
    env = np.exp(-np.outer(gamma, tau))
    ph = np.outer(omega, tau)
    cols = [env * np.cos(ph), env * np.sin(ph)]
    if offset:
        cols.append(np.ones_like(env))
    return np.stack(cols, axis=-1)


def _initial_guess(tau, y, w, offset):
    """Frequency from the FFT peak, then a grid search over (omega, Gamma) with the
    amplitudes solved linearly; returns (omega, gamma, p, q[, C])."""
    n = tau.size
    span = tau[-1]
    tu = np.linspace(0.0, span, n)
    yu = np.interp(tu, tau, y)
    yu = yu - yu.mean()
    h = tu[1] - tu[0]
    from scipy import fft as _fft  # imported on use: a run that never fits starts faster

    nfft = _fft.next_fast_len(8 * n)
    spec = np.abs(_fft.rfft(yu, nfft))
    freq = 2.0 * np.pi * _fft.rfftfreq(nfft, h)
    i = 1 + int(np.argmax(spec[1:]))
    if 1 <= i < spec.size - 1:                     # parabolic refinement of the peak
        y0, y1, y2 = spec[i - 1], spec[i], spec[i + 1]
        den = y0 - 2 * y1 + y2
        shift = 0.5 * (y0 - y2) / den if den != 0 else 0.0
        omega0 = freq[i] + float(np.clip(shift, -0.5, 0.5)) * (freq[1] - freq[0])
    else:
        omega0 = freq[i]
    omega0 = max(omega0, 2.0 * np.pi / (4.0 * span))
    omegas = omega0 * np.geomspace(0.25, 2.5, 31)
    gammas = np.concatenate([[0.0], np.geomspace(0.02 / span, 3.0 * omega0, 30)])
    og, gg = np.meshgrid(omegas, gammas, indexing="ij")
    og, gg = og.ravel(), gg.ravel()
    # the grid only needs a subsample: <= ~256 points, still >= 4 per period at 2.5 omega0
    h_mean = span / (n - 1)
    stride = max(1, min(-(-n // 256), int(np.pi / (2.5 * omega0 * h_mean) / 2)))
    ts, ys, ws = tau[::stride], y[::stride], w[::stride]
    basis = _basis(ts, og, gg, offset)                           # (G, n_s, p)
    bw = basis * ws[None, :, None]
    gram = np.matmul(bw.transpose(0, 2, 1), basis)               # (G, p, p)
    rhs = np.matmul(bw.transpose(0, 2, 1), ys)                   # (G, p)
    p = gram.shape[-1]
    ridge = 1e-12 * np.trace(gram, axis1=1, axis2=2)[:, None, None] * np.eye(p)
    coef = np.linalg.solve(gram + ridge, rhs[..., None])[..., 0]
    chi2 = float(np.sum(ws * ys * ys)) - np.sum(rhs * coef, axis=1)
    best = int(np.argmin(chi2))
    return np.concatenate([[og[best], gg[best]], coef[best]])


def _model(tau, omega, gamma, p, q, *c):
    env = np.exp(-gamma * tau)
    out = env * (p * np.cos(omega * tau) + q * np.sin(omega * tau))
    return out + c[0] if c else out


def sound_speed_from_mode(t, a, k, offset=False, sigma=None, p0=None) -> SoundFit:
    r"""Sound speed from a damped oscillation :math:`a(t) = A_0 e^{-\Gamma t}\cos(\omega t
    + \varphi)\ (+ C)`.

    The fit is done in :math:`\tau = t - t_0` with the linear amplitudes
    :math:`a = e^{-\Gamma\tau}(p\cos\omega\tau + q\sin\omega\tau) (+C)`
    (:math:`A_0 = \sqrt{p^2+q^2}`, :math:`\varphi = \operatorname{atan2}(-q, p)`), by
    :func:`scipy.optimize.curve_fit` started from: :math:`\omega_0` at the peak of the
    zero-padded FFT of :math:`a - \bar a` (parabolically refined), then the best point of a
    grid :math:`\omega \in [0.25, 2.5]\,\omega_0`,
    :math:`\Gamma \in \{0\} \cup [0.02/T, 3\omega_0]` on which the amplitudes are solved by
    linear least squares (:math:`T` the time span).  Returns
    :math:`c = \sqrt{\omega^2+\Gamma^2}/k` (the undamped frequency of the damped
    oscillator over :math:`k`; module documentation) with errors from the fit covariance.

    Parameters
    ----------
    t : array_like, shape (n,)
        Strictly increasing times [time] (need not be uniform), n at least 8.
    a : array_like, shape (n,)
        Real signal, e.g. :math:`A(t)` or :math:`B(t)` of :func:`standing_wave_mode`, a
        mode of the density, or the autocorrelation of an equilibrium longitudinal
        current (:func:`~dissipy.analysis.transverse_current.current_autocorrelation`).
        Its time span should cover at least about one period.
    k : float
        Wave number [1/length], > 0.
    offset : bool
        Fit a constant :math:`C` as well.
    sigma : array_like, shape (n,), optional
        Absolute standard errors of ``a`` (else errors from the residual scatter).
    p0 : tuple (omega, gamma), optional
        Starting values instead of the automatic guess (amplitudes are then solved
        linearly).

    Returns
    -------
    SoundFit
        ``(c, c_err, omega, omega_err, gamma, gamma_err, phase_speed, phase_speed_err,
        attenuation, attenuation_err, amplitude, phase, offset, chi2_red)``.

    Raises
    ------
    dissipy.errors.InputError
        (a :class:`ValueError`) For malformed, complex or non-finite input, times that are
        not strictly increasing, a constant signal, or a fit that does not converge.
    """
    tt = _val.real_vector("t", t)
    if np.iscomplexobj(np.asarray(a)):
        raise InputError("a must be real: pass one component (e.g. the real part, or A(t) "
                         "or B(t) of standing_wave_mode)")
    y = _val.real_vector("a", a)
    if y.size != tt.size:
        raise InputError(f"a must have the length of t ({tt.size}), got {y.size}")
    if tt.size < 8:
        raise InputError(f"t has {tt.size} samples; need at least 8 for a damped "
                         f"oscillation fit")
    if not np.all(np.diff(tt) > 0):
        i = int(np.flatnonzero(np.diff(tt) <= 0)[0])
        raise InputError(f"t must be strictly increasing, but t[{i + 1}] = {tt[i + 1]!r} <= "
                         f"t[{i}] = {tt[i]!r}")
    k = _val.positive_real("k", k)
    if np.ptp(y) == 0.0:
        raise InputError("a is constant: there is no oscillation to fit")
    if sigma is not None:
        s = _val.real_vector("sigma", sigma, positive=True)
        if s.size != tt.size:
            raise InputError(f"sigma must have the length of t ({tt.size}), got {s.size}")
        w = 1.0 / s ** 2
    else:
        s, w = None, np.ones(tt.size)
    t0 = float(tt[0])
    tau = tt - t0
    n_par = 5 if offset else 4
    if p0 is None:
        start = _initial_guess(tau, y, w, offset)
    else:
        if isinstance(p0, (str, bytes)) or not hasattr(p0, "__len__") or len(p0) != 2:
            raise InputError(f"p0 = {p0!r}: expected a pair (omega, gamma)")
        om = _val.positive_real("p0[0] (omega)", p0[0])
        ga = _val.real("p0[1] (gamma)", p0[1])
        bas = _basis(tau, np.array([om]), np.array([ga]), offset)[0]
        sw = np.sqrt(w)
        lin, *_ = np.linalg.lstsq(bas * sw[:, None], y * sw, rcond=None)
        start = np.concatenate([[om, ga], lin])
    try:
        # lazy: scipy takes ~0.3 s to import; only this function needs it
        from scipy.optimize import curve_fit

        popt, pcov = curve_fit(_model, tau, y, p0=start, sigma=s,
                               absolute_sigma=sigma is not None, maxfev=20000)
    except (RuntimeError, ValueError) as exc:
        raise InputError(f"the damped-oscillation fit did not converge ({exc}); pass p0 = "
                         f"(omega, gamma) or a longer/cleaner signal") from None
    omega, gamma, p, q = (float(x) for x in popt[:4])
    c_off = float(popt[4]) if offset else 0.0
    if omega < 0:                                  # cos(-w t + phi) = cos(w t - phi)
        omega, q = -omega, -q
        pcov = pcov.copy()
        pcov[0, 1:] *= -1
        pcov[1:, 0] *= -1
    res = y - _model(tau, *popt)
    dof = tt.size - n_par
    chi2_red = float(np.sum(w * res ** 2) / dof)
    cov2 = pcov[:2, :2]
    amp0 = math.hypot(p, q)
    phase0 = math.atan2(-q, p)
    amplitude = amp0 * math.exp(gamma * t0)
    phase = float(np.angle(np.exp(1j * (phase0 - omega * t0))))
    s_ = math.hypot(omega, gamma)
    c = s_ / k
    g = np.array([omega, gamma]) / (k * s_)
    with np.errstate(invalid="ignore"):
        c_err = math.sqrt(max(float(g @ cov2 @ g), 0.0)) if np.all(np.isfinite(cov2)) \
            else float("inf")
    om_err = math.sqrt(max(float(cov2[0, 0]), 0.0)) if np.isfinite(cov2[0, 0]) \
        else float("inf")
    ga_err = math.sqrt(max(float(cov2[1, 1]), 0.0)) if np.isfinite(cov2[1, 1]) \
        else float("inf")
    return SoundFit(c=c, c_err=c_err, omega=omega, omega_err=om_err, gamma=gamma,
                    gamma_err=ga_err, phase_speed=omega / k, phase_speed_err=om_err / k,
                    attenuation=gamma / k ** 2, attenuation_err=ga_err / k ** 2,
                    amplitude=amplitude, phase=phase, offset=c_off, chi2_red=chi2_red)


# --------------------------------------------------------------------------- pulse
class PulseFit(NamedTuple):
    """Result of :func:`sound_speed_from_pulse`.

    Attributes
    ----------
    speed, speed_err : float
        Signed velocity :math:`u` of the tracked point [length/time] (:math:`|u|` is the
        sound speed for a weak pulse) and its standard error.
    x0, x0_err : float
        Fitted position at :math:`t = 0` and its error.
    positions : numpy.ndarray, shape (T,)
        Tracked position per frame.
    chi2_red : float
        Mean squared residual of the positions over :math:`T - 2` (length²; the residual
        scatter of the tracked positions).
    """

    speed: float
    speed_err: float
    x0: float
    x0_err: float
    positions: np.ndarray
    chi2_red: float


def _peak_position(x, y):
    i = int(np.argmax(y))
    if i == 0 or i == x.size - 1:
        return float(x[i])
    x0, x1, x2 = x[i - 1:i + 2]
    y0, y1, y2 = y[i - 1:i + 2]
    # vertex of the parabola through three points
    d0, d2 = (y1 - y0) / (x1 - x0), (y2 - y1) / (x2 - x1)
    curv = (d2 - d0) / (x2 - x0)
    if curv >= 0:
        return float(x1)
    xm = 0.5 * (x0 + x1) - d0 / (2.0 * curv)
    return float(np.clip(xm, x0, x2))


def _front_position(x, y, level, direction):
    above = np.flatnonzero(y >= level)
    if direction > 0:
        i = int(above[-1])
        if i == x.size - 1:
            return float(x[i])
        j = i + 1
    else:
        i = int(above[0])
        if i == 0:
            return float(x[i])
        j = i - 1
    # linear interpolation between x[i] (>= level) and x[j] (< level)
    f = (y[i] - level) / (y[i] - y[j])
    return float(x[i] + f * (x[j] - x[i]))


def sound_speed_from_pulse(times, profiles_x, profiles_values, method="peak",
                           threshold=0.5, direction=1, baseline=0.0) -> PulseFit:
    r"""Speed of a travelling pulse from the positions of its peak or front.

    For every frame the tracked position is

    * ``method="peak"``: the maximum of :math:`y - y_{\text{base}}`, refined by the vertex
      of the parabola through the maximum and its two neighbours;
    * ``method="front"``: the leading point (the largest :math:`x` for
      ``direction=+1``, the smallest for ``-1``) where
      :math:`y - y_{\text{base}}` still reaches ``threshold`` times the frame's maximum,
      linearly interpolated to the crossing;

    and :math:`x_p(t) = x_0 + u\,t` is fitted by least squares; the errors are scaled by
    the residual scatter, :math:`\sigma_u^2 = s^2 / \sum_f (t_f - \bar t)^2`,
    :math:`s^2 = \sum_f r_f^2/(T-2)`.

    The pulse must not wrap around a periodic boundary during the frames given, and the
    profile should contain one pulse (a symmetric initial pulse splits into two travelling
    in opposite directions: pass the half of the domain that holds one of them).  Use a
    signal that is positive in the pulse (e.g. the density or pressure excess, or the
    velocity for a compression pulse moving in +x).

    Parameters
    ----------
    times : array_like, shape (T,)
        Times of the profiles [time], strictly increasing, :math:`T \ge 3`.
    profiles_x : array_like, shape (nx,)
        Strictly increasing bin positions [length] shared by all frames, nx >= 3.
    profiles_values : array_like, shape (T, nx)
        Profiles (density, pressure, velocity, ...).
    method : {"peak", "front"}
    threshold : float
        Front level as a fraction of the peak height, :math:`0 < f < 1`.
    direction : {+1, -1}
        Direction of travel, used by ``method="front"`` to pick the leading edge.
    baseline : float or array_like, shape (T,)
        Background :math:`y_{\text{base}}` subtracted from each profile (e.g. the
        unperturbed density).

    Returns
    -------
    PulseFit
        ``(speed, speed_err, x0, x0_err, positions, chi2_red)``.

    Raises
    ------
    dissipy.errors.InputError
        (a :class:`ValueError`) For malformed input, non-increasing times or positions, or
        a frame without a positive pulse above the baseline.
    """
    tt = _val.real_vector("times", times)
    xx = _val.real_vector("profiles_x", profiles_x)
    yy = np.asarray(profiles_values, dtype=float)
    if yy.shape != (tt.size, xx.size):
        raise InputError(f"profiles_values must have shape ({tt.size}, {xx.size}) (one "
                         f"profile per time, one value per position), got shape {yy.shape}")
    if not np.all(np.isfinite(yy)):
        raise InputError("profiles_values must contain only finite values")
    if tt.size < 3:
        raise InputError(f"times has {tt.size} entries; need at least 3 to fit a line with "
                         f"an error")
    if xx.size < 3:
        raise InputError(f"profiles_x has {xx.size} entries; need at least 3")
    if not np.all(np.diff(tt) > 0):
        raise InputError("times must be strictly increasing")
    if not np.all(np.diff(xx) > 0):
        raise InputError("profiles_x must be strictly increasing")
    method = _val.one_of("method", method, ("peak", "front"))
    direction = _val.one_of("direction", direction, (1, -1))
    threshold = _val.real("threshold", threshold)
    if not 0.0 < threshold < 1.0:
        raise InputError(f"threshold = {threshold!r}: must lie strictly between 0 and 1")
    base = np.asarray(baseline, dtype=float)
    if base.ndim == 0:
        base = np.full(tt.size, float(base))
    if base.shape != (tt.size,) or not np.all(np.isfinite(base)):
        raise InputError(f"baseline must be a finite number or have shape ({tt.size},), "
                         f"got {baseline!r}")
    yy = yy - base[:, None]
    pos = np.empty(tt.size)
    for f in range(tt.size):
        row = yy[f]
        top = row.max()
        if not top > 0:
            raise InputError(f"profiles_values[{f}] has no value above the baseline "
                             f"({base[f]!r}): no pulse to track")
        if method == "peak":
            pos[f] = _peak_position(xx, row)
        else:
            pos[f] = _front_position(xx, row, threshold * top, direction)
    tm = tt.mean()
    sxx = float(np.sum((tt - tm) ** 2))
    u = float(np.sum((tt - tm) * (pos - pos.mean())) / sxx)
    x0 = float(pos.mean() - u * tm)
    res = pos - (x0 + u * tt)
    s2 = float(np.sum(res ** 2) / (tt.size - 2))
    u_err = math.sqrt(s2 / sxx)
    x0_err = math.sqrt(s2 * (1.0 / tt.size + tm ** 2 / sxx))
    return PulseFit(speed=u, speed_err=u_err, x0=x0, x0_err=x0_err, positions=pos,
                    chi2_red=s2)
