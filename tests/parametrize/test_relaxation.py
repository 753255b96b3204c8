"""Fast tests of :mod:`dissipy.parametrize.relaxation`: exponential fits and their errors.

Pure NumPy: synthetic curves ``A exp(-t/tau)`` plus noise with fixed seeds. The error bars
are checked for honesty by repeating the synthetic experiment (200 times for the residual
estimator, 100 for the replicas): the z-scores ``(tau_fit - tau_true) / tau_error`` must
have a standard deviation near 1. Bands: for the residual estimator 0.7-1.4 (the error of
a single curve is itself estimated from ~20 effective samples, so its z-scores are a bit
wider than normal); for the jackknife over R = 8 replicas the z-score follows Student's t
with 7 degrees of freedom (std sqrt(7/5) = 1.18), band 0.8-1.5, and the ratio of the
empirical spread of tau to the root mean square reported error must lie in 0.8-1.25.
"""

import math

import numpy as np
import pytest
from scipy import optimize

from dissipy.errors import InputError
from dissipy.parametrize.relaxation import (
    RelaxationCurve,
    RelaxationFit,
    fit_relaxation,
    integrated_autocorrelation,
)

TAU, AMP = 1.0, 1.0


def ar1(n, phi, std, rng):
    """Stationary AR(1) noise ``x_k = phi x_{k-1} + e_k`` of standard deviation ``std``."""
    e = rng.standard_normal(n) * std * math.sqrt(1.0 - phi ** 2)
    x = np.empty(n)
    x[0] = rng.standard_normal() * std
    for k in range(1, n):
        x[k] = phi * x[k - 1] + e[k]
    return x


def test_exact_exponential_is_recovered_and_window_ends_at_five_percent():
    t = np.linspace(0.0, 10.0, 1001)
    d = -2.5 * np.exp(-t / 1.7)
    fit = fit_relaxation(t, d)
    assert isinstance(fit, RelaxationFit)
    assert fit.tau == pytest.approx(1.7, rel=1e-8)
    assert fit.amplitude == pytest.approx(-2.5, rel=1e-8)
    assert fit.t_max == pytest.approx(-1.7 * math.log(0.05), abs=1e-9)   # ~ 5.09
    assert fit.method == "residuals" and fit.n_replicas == 1
    assert fit.residual_rms < 1e-8
    assert fit.model(np.array([0.0, 1.7])) == pytest.approx([-2.5, -2.5 / math.e])
    # a curve shorter than 3 tau: the window is the whole curve
    short = fit_relaxation(t[:201], d[:201])
    assert short.t_max == pytest.approx(2.0)
    assert short.tau == pytest.approx(1.7, rel=1e-8)
    assert short.truncated and not fit.truncated


def test_explicit_window_and_t_min():
    t = np.linspace(0.0, 8.0, 401)
    d = np.exp(-t / 2.0)
    d[:5] += 0.5                     # a fast transient at the start
    biased = fit_relaxation(t, d, t_max=6.0)
    skipped = fit_relaxation(t, d, t_max=6.0, t_min=0.2)
    assert biased.t_max == 6.0 and skipped.t_min == 0.2
    assert abs(biased.tau - 2.0) > 1e-3
    assert skipped.tau == pytest.approx(2.0, rel=1e-8)
    assert skipped.n_points == np.count_nonzero((t >= 0.2) & (t <= 6.0))


def test_inputs_in_every_form_give_the_same_mean_fit():
    rng = np.random.default_rng(3)
    t = np.linspace(0.0, 5.0, 101)
    rows = [np.exp(-t) + 0.02 * rng.standard_normal(t.size) for _ in range(3)]
    curves = [RelaxationCurve(t, r, {"T_ext": r + 1.0}, label=f"r{k}") for k, r in
              enumerate(rows)]
    fits = [fit_relaxation(curves),
            fit_relaxation(curves[0], replicas=curves[1:]),
            fit_relaxation(t, np.array(rows)),
            fit_relaxation(t, rows[0], replicas=np.array(rows[1:])),
            fit_relaxation(t, replicas=rows)]
    for f in fits:
        assert f.method == "replicas" and f.n_replicas == 3
        assert f.tau == pytest.approx(fits[0].tau, rel=1e-12)
        assert f.tau_error == pytest.approx(fits[0].tau_error, rel=1e-12)
    mean_fit = fit_relaxation(t, np.mean(rows, axis=0))
    assert mean_fit.tau == pytest.approx(fits[0].tau, rel=1e-10)
    res = fit_relaxation(curves, error_method="residuals")
    assert res.method == "residuals" and res.tau == pytest.approx(fits[0].tau, rel=1e-12)


def test_bad_inputs_are_refused():
    t = np.linspace(0.0, 5.0, 50)
    with pytest.raises(InputError, match="same length"):
        RelaxationCurve(t, np.ones(10))
    with pytest.raises(InputError, match="samples"):
        fit_relaxation(t, np.ones(49))
    with pytest.raises(InputError, match="increasing"):
        fit_relaxation(t[::-1], np.exp(-t))
    with pytest.raises(InputError):
        fit_relaxation(t, np.exp(t / 2.0))            # grows: no positive decay time
    with pytest.raises(InputError, match="two curves"):
        fit_relaxation(t, np.exp(-t), error_method="replicas")
    with pytest.raises(InputError, match="error_method"):
        fit_relaxation(t, np.exp(-t), error_method="bootstrap")
    with pytest.raises(InputError, match="t_max"):
        fit_relaxation(t, np.exp(-t), t_max=0.0)


def test_integrated_autocorrelation_of_ar1():
    rng = np.random.default_rng(11)
    phi = 0.8
    x = ar1(200_000, phi, 1.0, rng)
    tau_int, window = integrated_autocorrelation(x)
    exact = 0.5 * (1 + phi) / (1 - phi)            # 4.5 samples
    assert tau_int == pytest.approx(exact, rel=0.05)
    assert window >= 5 * 0.9 * exact
    white, _ = integrated_autocorrelation(rng.standard_normal(100_000))
    assert white == pytest.approx(0.5, abs=0.02)


def _naive_curve_fit_error(t, d, fit):
    sel = (t >= fit.t_min) & (t <= fit.t_max)
    _, pcov = optimize.curve_fit(lambda x, a, tau: a * np.exp(-x / tau), t[sel], d[sel],
                                    p0=(fit.amplitude, fit.tau))
    return math.sqrt(pcov[1, 1])


def test_residual_error_is_honest_for_ar1_noise():
    # 400 samples over 6 tau, AR(1) noise with phi = 0.8 (statistical inefficiency 9, a
    # correlation time of 4.5 samples = 0.07 tau), std 5 % of the amplitude; the default
    # window (3 tau) holds 200 samples, i.e. ~22 independent ones
    rng = np.random.default_rng(2024)
    t = np.linspace(0.0, 6.0, 400)
    z, z_naive, taus = [], [], []
    for _ in range(200):
        d = AMP * np.exp(-t / TAU) + ar1(t.size, 0.8, 0.05, rng)
        fit = fit_relaxation(t, d)
        z.append((fit.tau - TAU) / fit.tau_error)
        taus.append(fit.tau)
        if len(z_naive) < 50:
            z_naive.append((fit.tau - TAU) / _naive_curve_fit_error(t, d, fit))
    z, taus = np.array(z), np.array(taus)
    assert 0.7 < z.std() < 1.4, z.std()
    assert abs(z.mean()) < 0.3
    assert abs(taus.mean() - TAU) < 3 * taus.std() / math.sqrt(taus.size)
    # curve_fit's covariance, which assumes independent samples, is ~3x too small
    assert np.std(z_naive) > 2.0


def test_residual_error_for_white_noise():
    rng = np.random.default_rng(7)
    t = np.linspace(0.0, 5.0, 300)
    z = []
    for _ in range(200):
        fit = fit_relaxation(t, np.exp(-t) + 0.03 * rng.standard_normal(t.size))
        z.append((fit.tau - 1.0) / fit.tau_error)
        assert fit.inefficiency >= 1.0
    assert 0.7 < np.std(z) < 1.4


def test_replica_jackknife_error_is_honest():
    # R = 8 replicas of a curve with strongly correlated noise (phi = 0.95 per sample, a
    # correlation time of 0.3 tau, comparable with the window: the regime where the
    # residual estimator cannot work); z ~ Student t with 7 dof (std 1.18)
    rng = np.random.default_rng(99)
    t = np.linspace(0.0, 4.0, 120)
    n_rep, trials = 8, 100
    z, taus, errs = [], [], []
    for _ in range(trials):
        rows = np.array([np.exp(-t) + ar1(t.size, 0.95, 0.08, rng) for _ in range(n_rep)])
        fit = fit_relaxation(t, rows)
        assert fit.method == "replicas" and fit.n_replicas == n_rep
        z.append((fit.tau - 1.0) / fit.tau_error)
        taus.append(fit.tau)
        errs.append(fit.tau_error)
    z, taus, errs = np.array(z), np.array(taus), np.array(errs)
    assert 0.8 < z.std() < 1.5, z.std()
    ratio = taus.std() / np.sqrt(np.mean(errs ** 2))
    assert 0.8 < ratio < 1.25, ratio
    assert abs(taus.mean() - 1.0) < 3 * taus.std() / math.sqrt(trials)
