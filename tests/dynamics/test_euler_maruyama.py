"""Tests for the generic Euler--Maruyama integrator (dissipy.dynamics.euler_maruyama).

All stochastic tests use fixed seeds; their tolerances are stated in terms of the
standard error of the Monte Carlo estimate, so a failure is a real discrepancy, not bad luck
(with 4 standard errors, a correct implementation would fail with probability ~6e-5 for a
random seed; for the fixed seeds used here the outcome is deterministic).
"""

import numpy as np
import pytest

from dissipy.dynamics.euler_maruyama import (
    EulerMaruyama,
    EulerMaruyamaResult,
    weak_error_study,
)
from dissipy.errors import InputError


def ou(theta, s, dt):
    """Ornstein--Uhlenbeck dX = -theta X dt + s dW with diagonal noise."""
    return EulerMaruyama(lambda x: -theta * x, lambda x: np.full_like(x, s), dt)


# --------------------------------------------------------------------------- deterministic
def test_drift_only_matches_closed_form_recursion():
    # b(x) = -x, sigma = 0:  X^n = (1 - dt)^n x0 exactly (up to rounding).
    dt, n_steps = 0.05, 37
    x0 = np.array([1.0, -2.0, 0.5])
    em = EulerMaruyama(lambda x: -x, lambda x: np.zeros_like(x), dt)
    res = em.run(x0, n_steps=n_steps, seed=0, n_realisations=4,
                 observe=lambda x: x[:, 0], every=5)
    assert isinstance(res, EulerMaruyamaResult)
    assert res.x.shape == (4, 3)
    np.testing.assert_allclose(res.x, np.tile((1 - dt) ** n_steps * x0, (4, 1)),
                               rtol=1e-12, atol=0)
    # recorded at steps 0, 5, ..., 35
    steps = np.arange(0, n_steps + 1, 5)
    np.testing.assert_allclose(res.times, steps * dt, rtol=1e-14)
    assert res.observed.shape == (steps.size, 4)
    np.testing.assert_allclose(res.observed, np.tile(((1 - dt) ** steps)[:, None], (1, 4)),
                               rtol=1e-12)
    mean, err = res.mean()
    np.testing.assert_allclose(mean, (1 - dt) ** steps, rtol=1e-12)
    np.testing.assert_allclose(err, 0.0, atol=1e-14)


def test_zero_steps_returns_initial_state_and_per_realisation_x0():
    x0 = np.arange(6.0).reshape(3, 2)
    res = ou(1.0, 1.0, 0.1).run(x0, n_steps=0, seed=3, observe=lambda x: x)
    np.testing.assert_array_equal(res.x, x0)
    assert res.observed.shape == (1, 3, 2)
    assert res.times.tolist() == [0.0]


def test_reproducible_from_seed_and_seeds_differ():
    em = ou(1.0, 1.0, 0.1)
    a = em.run(np.zeros(2), 20, seed=11, n_realisations=50).x
    b = em.run(np.zeros(2), 20, seed=11, n_realisations=50).x
    c = em.run(np.zeros(2), 20, seed=12, n_realisations=50).x
    np.testing.assert_array_equal(a, b)
    assert not np.allclose(a, c)


def test_global_random_state_untouched():
    np.random.seed(123)
    before = np.random.get_state()[1].copy()
    ou(1.0, 1.0, 0.1).run(np.zeros(1), 10, seed=5, n_realisations=10)
    np.testing.assert_array_equal(np.random.get_state()[1], before)


# --------------------------------------------------------------------------- noise structure
def test_full_diffusion_matrix_one_step_covariance():
    # b = 0, constant sigma (2 x 3): X^1 - x0 = sqrt(dt) sigma G has covariance dt sigma sigma^T.
    sigma = np.array([[1.0, 0.5, 0.0], [0.0, 2.0, -1.0]])
    dt, n = 0.25, 200_000
    em = EulerMaruyama(lambda x: np.zeros_like(x),
                       lambda x: np.broadcast_to(sigma, (x.shape[0], 2, 3)), dt, noise_dim=3)
    res = em.run(np.array([1.0, -1.0]), 1, seed=2024, n_realisations=n)
    inc = res.x - np.array([1.0, -1.0])
    cov = np.cov(inc.T)
    expected = dt * sigma @ sigma.T
    # stderr of a sample covariance entry: sqrt((C_ii C_jj + C_ij^2) / n)
    se = np.sqrt((np.outer(np.diag(expected), np.diag(expected)) + expected ** 2) / n)
    assert np.all(np.abs(cov - expected) < 4 * se)
    assert np.all(np.abs(inc.mean(axis=0)) < 4 * np.sqrt(np.diag(expected) / n))


# --------------------------------------------------------------------------- OU stationary law
def test_ou_stationary_variance_is_the_euler_one_not_the_exact_one():
    # Var^{n+1} = (1 - theta dt)^2 Var^n + s^2 dt  =>  Var_EM = s^2 / (2 theta - theta^2 dt),
    # whereas the exact stationary variance is s^2 / (2 theta).
    theta, s, dt = 1.0, 1.0, 0.2
    n = 100_000
    var_em = s ** 2 / (2 * theta - theta ** 2 * dt)          # 0.5556
    var_exact = s ** 2 / (2 * theta)                         # 0.5
    # From x0 = 0, Var^N = var_em (1 - (1 - theta dt)^(2N)); 0.64^100 ~ 4e-20 is negligible.
    res = ou(theta, s, dt).run(np.zeros(1), n_steps=100, seed=7, n_realisations=n,
                               observe=lambda x: x[:, 0] ** 2, every=50)
    sample_var = res.x[:, 0].var(ddof=1)
    # For Gaussian samples the standard error of the sample variance is var sqrt(2/(n-1)).
    se = var_em * np.sqrt(2.0 / (n - 1))                     # ~0.0025
    tol = 4 * se
    assert abs(sample_var - var_em) < tol
    assert abs(sample_var - var_exact) > 4 * tol             # resolved: ~22 standard errors
    # the recorded observable E[X^2] agrees too (mean() gives the standard error)
    m2, m2_err = res.mean()
    assert res.times.tolist() == [0.0, 10.0, 20.0]
    assert m2[0] == 0.0
    assert abs(m2[-1] - var_em) < 4 * m2_err[-1]


# --------------------------------------------------------------------------- weak order
def test_ou_weak_error_of_mean_is_order_one():
    # E[X_T] = x0 exp(-theta T) exactly; Euler gives E[X^N] = (1 - theta dt)^N x0, so the
    # weak error is x0 e^{-theta T} (theta^2 T dt / 2 + O(dt^2)): order 1.
    theta, s, x0, t_final = 1.0, 0.5, 1.0, 1.0
    timesteps = [0.2, 0.1, 0.05]
    n = 400_000

    def make_sde(dt):
        return ou(theta, s, dt), np.array([x0])

    res = weak_error_study(make_sde, lambda x: x[:, 0], x0 * np.exp(-theta * t_final),
                           timesteps, t_final, n, seed=99)
    assert abs(res.order - 1.0) < 0.15
    # the measured errors are the known Euler bias up to Monte Carlo error
    bias = x0 * np.exp(-theta * t_final) - np.array(
        [(1 - theta * dt) ** round(t_final / dt) * x0 for dt in timesteps])
    assert np.all(np.abs(res.errors - np.abs(bias)) < 4 * res.stderr)
    assert np.all(res.stderr < 0.1 * res.errors)             # bias dominates the noise


def test_ou_weak_error_of_second_moment_is_order_one():
    # E[X_T^2] = x0^2 e^{-2 theta T} + s^2/(2 theta) (1 - e^{-2 theta T}).
    theta, s, x0, t_final = 1.0, 0.5, 2.0, 1.0
    timesteps = [0.2, 0.1, 0.05]
    exact = x0 ** 2 * np.exp(-2 * theta * t_final) \
        + s ** 2 / (2 * theta) * (1 - np.exp(-2 * theta * t_final))
    res = weak_error_study(lambda dt: (ou(theta, s, dt), np.array([x0])),
                           lambda x: x[:, 0] ** 2, exact, timesteps, t_final, 400_000, seed=5)
    assert abs(res.order - 1.0) < 0.15


# --------------------------------------------------------------------------- bad inputs
@pytest.mark.parametrize("dt", [-0.1, 0.0, np.nan, np.inf, "0.1", None, True])
def test_bad_timestep(dt):
    with pytest.raises(ValueError, match="timestep"):
        EulerMaruyama(lambda x: x, lambda x: x, dt)


def test_non_callable_drift_or_diffusion():
    with pytest.raises(ValueError, match="drift"):
        EulerMaruyama(1.0, lambda x: x, 0.1)
    with pytest.raises(ValueError, match="diffusion"):
        EulerMaruyama(lambda x: x, np.ones(3), 0.1)


def test_wrong_drift_shape():
    em = EulerMaruyama(lambda x: x[:, 0], lambda x: np.ones_like(x), 0.1)
    with pytest.raises(ValueError, match=r"drift\(x\) returned an array of shape \(5,\)"):
        em.run(np.zeros(2), 3, seed=1, n_realisations=5)


@pytest.mark.parametrize("bad", [lambda x: x[:, 0], lambda x: np.ones((x.shape[0], 3)),
                                 lambda x: np.ones((x.shape[0], 3, 2))])
def test_wrong_diffusion_shape(bad):
    em = EulerMaruyama(lambda x: -x, bad, 0.1)
    with pytest.raises(ValueError, match=r"diffusion\(x\) returned"):
        em.run(np.zeros(2), 3, seed=1, n_realisations=5)


def test_noise_dim_mismatch():
    em = EulerMaruyama(lambda x: -x, lambda x: np.ones((x.shape[0], 2, 4)), 0.1, noise_dim=3)
    with pytest.raises(ValueError, match="noise_dim=3"):
        em.run(np.zeros(2), 1, seed=1)
    em = EulerMaruyama(lambda x: -x, lambda x: np.ones_like(x), 0.1, noise_dim=3)
    with pytest.raises(ValueError, match="noise_dim=3"):
        em.run(np.zeros(2), 1, seed=1)
    with pytest.raises(ValueError, match="noise_dim"):
        EulerMaruyama(lambda x: -x, lambda x: x, 0.1, noise_dim=0)


@pytest.mark.parametrize("seed", [None, 1.5, "1", -3, True, 2**32])
def test_bad_seed(seed):
    with pytest.raises(InputError, match="seed"):   # InputError subclasses ValueError
        ou(1.0, 1.0, 0.1).run(np.zeros(1), 2, seed=seed)


def test_bad_run_arguments():
    em = ou(1.0, 1.0, 0.1)
    with pytest.raises(ValueError, match="n_steps"):
        em.run(np.zeros(1), -1, seed=1)
    with pytest.raises(ValueError, match="every"):
        em.run(np.zeros(1), 2, seed=1, observe=lambda x: x, every=0)
    with pytest.raises(ValueError, match="x0"):
        em.run(np.zeros((2, 2, 2)), 2, seed=1)
    with pytest.raises(ValueError, match="n_realisations=3"):
        em.run(np.zeros((2, 1)), 2, seed=1, n_realisations=3)
    with pytest.raises(ValueError, match="n_realisations"):
        em.run(np.zeros(1), 2, seed=1, n_realisations=0)
    with pytest.raises(ValueError, match="finite"):
        em.run(np.array([np.nan]), 2, seed=1)
    with pytest.raises(ValueError, match=r"observe\(x\) returned"):
        em.run(np.zeros(1), 2, seed=1, n_realisations=4, observe=lambda x: np.zeros(3))


def test_weak_error_study_bad_inputs():
    make = lambda dt: (ou(1.0, 1.0, dt), np.zeros(1))  # noqa: E731
    phi = lambda x: x[:, 0]  # noqa: E731
    with pytest.raises(ValueError, match="does not divide t_final"):
        weak_error_study(make, phi, 0.0, [0.3, 0.1], 1.0, 10, seed=1)
    with pytest.raises(ValueError, match="timesteps"):
        weak_error_study(make, phi, 0.0, [0.1], 1.0, 10, seed=1)
    with pytest.raises(ValueError, match="seed"):
        weak_error_study(make, phi, 0.0, [0.1, 0.05], 1.0, 10, seed=None)
    with pytest.raises(ValueError, match="make_sde"):
        weak_error_study(lambda dt: ou(1.0, 1.0, dt), phi, 0.0, [0.1, 0.05], 1.0, 10, seed=1)
