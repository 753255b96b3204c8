"""DPDE pair evaluators (:mod:`dissipy.forces.dpde_pair`) and the DPDE parameters.

Each evaluator is checked against formulas written here from ALGORITHMS.md section 2 and the
lecture (the fluctuation-dissipation relation gamma_ij = sigma^2 beta_ij / 2 with
beta_ij = (1/T_i + 1/T_j) / 2, energy bookkeeping, Stoltz's Hastings ratios), on a case
worked out by hand and on random cases; plus the DPDEThermostat parameter table.
"""

import math

import numpy as np
import pytest

import dissipy as dp
from dissipy.forces import dpde_pair as P
from dissipy.forces.dpde_thermostat import (DE_ALPHA, DE_EXPONENT, DE_KAPPA, DE_RCUT, DE_SIGMA,
                                            DE_SIGMA_PERP)
from dissipy.statelaws import IdealLaw, StateLaws

LAW = StateLaws({"A": IdealLaw(2.0), "B": IdealLaw(5.0)})
KIND, ROW, TABLE = LAW.compile(["A", "B"])
LAW1, LAW2 = (KIND[0], ROW[0], TABLE[0]), (KIND[1], ROW[1], TABLE[1])  # (kind, row, table)


def ideal_b(c, eps):
    return c / eps


# ------------------------------------------------------------------------ friction, FDT
def test_pair_friction_is_sigma2_beta_over_2():
    sigma, t_i, t_j = 3.0, 1.0, 2.0
    beta = 0.5 * (1 / t_i + 1 / t_j)
    assert P.pair_friction(sigma, 1 / t_i, 1 / t_j) == pytest.approx(sigma ** 2 * beta / 2,
                                                                      rel=1e-15)
    assert P.pair_friction(sigma, 1 / t_i, 1 / t_j) == pytest.approx(3.375, rel=1e-15)
    # equal temperatures: the isothermal relation sigma^2 = 2 gamma k_B T
    for t in (0.5, 1.0, 3.0):
        assert 2 * P.pair_friction(sigma, 1 / t, 1 / t) * t == pytest.approx(sigma ** 2)


def test_valid_inverse_temperature():
    assert P.valid_inverse_temperature(0.3)
    for bad in (0.0, -1.0, math.nan, math.inf):
        assert not P.valid_inverse_temperature(bad)


# -------------------------------------------------------------------------- SSA (S1)
def test_ssa_pair_by_hand():
    # v_ij = (1, 0, 0) = u e, m = 2, 2 (mu = 1, 1/mu = 1), sigma = 2, T_i = T_j = 1
    # (gamma = 2), chi = 1/2, dt = 1, xi = 1: s = 1/2, g = 1/4, u' = (3/4 + 1)/(5/4) = 1.4,
    # impulse mu (u' - u) = 0.4, dKE = mu (u'^2 - u^2)/2 = 0.48, each eps gets -0.24
    px, py, pz, de = P.ssa_mech_pair((1.0, 0.0, 0.0), (1.0, 0.0, 0.0), 1.0, 2.0, 0.0, 1.0, 1.0,
                                     0.5, 1.0, (1.0, 0.0, 0.0, 0.0))
    assert (px, py, pz) == pytest.approx((0.4, 0.0, 0.0), abs=1e-15)
    assert de == pytest.approx(-0.24, rel=1e-14)


def _random_pair(rng):
    e = rng.standard_normal(3)
    e /= np.linalg.norm(e)
    return (rng.standard_normal(3), e, rng.uniform(0.5, 3.0), rng.uniform(0.5, 4.0),
            rng.uniform(0.2, 3.0), rng.uniform(0.2, 2.0), rng.uniform(0.2, 2.0),
            rng.uniform(0.05, 1.0), rng.choice([0.01, 0.04, 0.5]), rng.standard_normal(4))


@pytest.mark.parametrize("case", range(8))
def test_ssa_pair_conserves_pair_energy_and_matches_s1(case):
    rng = np.random.default_rng(case)
    v, e, mu_inv, sigma, sperp, b_i, b_j, chi, dt, z = _random_pair(rng)
    sperp = sperp if case % 2 else 0.0
    px, py, pz, de = P.ssa_mech_pair(tuple(v), tuple(e), mu_inv, sigma, sperp, b_i, b_j, chi, dt,
                                     tuple(z))
    p = np.array([px, py, pz])
    v_new = v + mu_inv * p
    dke = 0.5 * (v_new @ v_new - v @ v) / mu_inv
    assert 2 * de == pytest.approx(-dke, rel=1e-13, abs=1e-15)
    # parallel part: S1 closed form u' = [(1 - G) u + 2 s mu_inv] / (1 + G)
    u = e @ v
    gamma = sigma ** 2 * (b_i + b_j) / 4
    s = 0.5 * sigma * chi * math.sqrt(dt) * z[0]
    G = 0.5 * gamma * chi ** 2 * dt * mu_inv
    assert e @ v_new == pytest.approx(((1 - G) * u + 2 * s * mu_inv) / (1 + G), rel=1e-12)
    w, w_new = v - u * e, v_new - (e @ v_new) * e
    if sperp == 0:
        np.testing.assert_allclose(w_new, w, atol=1e-14)
    else:  # the same closed form for the in-plane vector, with the in-plane noise
        x = z[1:] - (z[1:] @ e) * e
        gp = sperp ** 2 * (b_i + b_j) / 4
        Gp = 0.5 * gp * chi ** 2 * dt * mu_inv
        sp = 0.5 * sperp * chi * math.sqrt(dt) * x
        np.testing.assert_allclose(w_new, ((1 - Gp) * w + 2 * sp * mu_inv) / (1 + Gp),
                                   rtol=1e-12, atol=1e-14)


# --------------------------------------------------------------------------- Metropolis
def literal_metropolis(u, mu, sigma, chi, dt, eps1, eps2, c1, c2, g, log_u):
    """ALGORITHMS.md 'Metropolized DPDE' (scalar move along e), ideal laws C1, C2."""
    def coeff(s1p, s2p):
        gamma_n = sigma ** 2 * (s1p + s2p) / 4          # = 1/2 gamma T (s'(e1) + s'(e2))
        alpha = math.exp(-gamma_n * chi ** 2 * dt / mu)
        return alpha, math.sqrt((1 - alpha ** 2) * sigma ** 2 / (2 * gamma_n * mu))

    a_n, s_n = coeff(c1 / eps1, c2 / eps2)
    u1 = a_n * u + s_n * g
    delta = mu * (u1 ** 2 - u ** 2) / 4
    if delta >= min(eps1, eps2):
        return u1, -delta, False, True
    e1, e2 = eps1 - delta, eps2 - delta
    a_r, s_r = coeff(c1 / e1, c2 / e2)
    g_r = (a_r * u1 - u) / s_r
    log_a = (c1 * math.log(e1) + c2 * math.log(e2) - c1 * math.log(eps1) - c2 * math.log(eps2)
             + 0.5 * g ** 2 + math.log(s_n) - 0.5 * g_r ** 2 - math.log(s_r))
    return u1, -delta, log_u < log_a, False


@pytest.mark.parametrize("case", range(12))
def test_metropolis_pair_matches_the_literal_formulas(case):
    rng = np.random.default_rng(100 + case)
    e = rng.standard_normal(3)
    e /= np.linalg.norm(e)
    u = rng.normal(0, 1.0)
    w = rng.standard_normal(3)
    w -= (w @ e) * e
    v = u * e + w
    mu_inv = rng.uniform(0.5, 3.0)
    sigma, chi = rng.uniform(0.5, 4.0), rng.uniform(0.1, 1.0)
    dt = [0.04, 0.5, 2.0][case % 3]
    eps1, eps2 = rng.uniform(0.3, 5.0, 2)
    g = rng.normal() * (4.0 if case % 4 == 3 else 1.0)   # some large moves: negative, rejected
    unif = rng.uniform()
    log_u = math.log(unif)
    got = P.metropolis_mech_pair(tuple(v), tuple(e), (mu_inv, sigma, 0.0, chi, dt),
                                 (eps1, 2.0 / eps1, 2.0 * math.log(eps1)),
                                 (eps2, 5.0 / eps2, 5.0 * math.log(eps2)), LAW1, LAW2,
                                 (g, 0.0, 0.0, 0.0), unif)
    px, py, pz, de, accepted, negative, c_i, c_j, s_i, s_j = got
    u1, de_ref, acc_ref, neg_ref = literal_metropolis(u, 1 / mu_inv, sigma, chi, dt, eps1,
                                                      eps2, 2.0, 5.0, g, log_u)
    np.testing.assert_allclose([px, py, pz], (u1 - u) / mu_inv * e, rtol=1e-12, atol=1e-14)
    assert de == pytest.approx(de_ref, rel=1e-12, abs=1e-15)
    assert (accepted, negative) == (acc_ref, neg_ref)
    if not negative:
        assert (c_i, c_j) == pytest.approx((2.0 / (eps1 + de), 5.0 / (eps2 + de)), rel=1e-13)
        assert (s_i, s_j) == pytest.approx((2.0 * math.log(eps1 + de),
                                            5.0 * math.log(eps2 + de)), rel=1e-12, abs=1e-13)


def test_metropolis_pair_with_perpendicular_part_counts_two_dimensions():
    # sigma = 0 along e would be singular; instead compare the perpendicular ratio with the
    # 2-dimensional Gaussian density written out
    rng = np.random.default_rng(7)
    e = np.array([0.0, 0.0, 1.0])
    v = np.array([0.3, -0.4, 0.2])
    x = rng.standard_normal(3)
    mu_inv, sigma, sperp, chi, dt = 1.5, 2.0, 1.2, 0.6, 0.5
    eps1, eps2 = 1.7, 2.4
    b1, b2 = 2.0 / eps1, 5.0 / eps2
    g = 0.4
    s1, s2 = 2 * math.log(eps1), 5 * math.log(eps2)
    res = P.metropolis_mech_pair(tuple(v), tuple(e), (mu_inv, sigma, sperp, chi, dt),
                                 (eps1, b1, s1), (eps2, b2, s2),
                                 LAW1, LAW2, (g, *x),
                                 math.exp(-50.0))  # log U = -50: accepted unless invalid
    px, py, pz, de, accepted, negative = res[:6]
    mu = 1 / mu_inv

    def logq(vfrom, vto, c1, c2):   # log density of the (1 + 2)-dimensional OU proposal
        total = 0.0
        for sig, dim, proj in ((sigma, 1, np.outer(e, e)), (sperp, 2, np.eye(3) - np.outer(e, e))):
            gam = sig ** 2 * (c1 + c2) / 4
            a = math.exp(-gam * chi ** 2 * dt / mu)
            var = (1 - a * a) * sig ** 2 / (2 * gam * mu)
            r = proj @ (vto - a * vfrom)
            total += -0.5 * r @ r / var - 0.5 * dim * math.log(var)
        return total

    v1 = v + mu_inv * np.array([px, py, pz])
    assert e @ v1 == pytest.approx(e @ v * math.exp(-sigma ** 2 * (b1 + b2) / 4 * chi ** 2 * dt
                                                    * mu_inv)
                                   + math.sqrt(-math.expm1(-sigma ** 2 * (b1 + b2) / 2 * chi ** 2
                                                           * dt * mu_inv) * 2 / (b1 + b2)
                                               * mu_inv) * g, rel=1e-12)
    delta = -de
    assert delta == pytest.approx(mu * (v1 @ v1 - v @ v) / 4, rel=1e-12)
    e1, e2 = eps1 - delta, eps2 - delta
    log_a = (2 * math.log(e1 / eps1) + 5 * math.log(e2 / eps2)
             + logq(v1, v, 2 / e1, 5 / e2) - logq(v, v1, b1, b2))
    # recompute the kernel's log A through the acceptance threshold: accepted iff log U < log A
    assert log_a < 0
    for shift, want in ((-1e-9, True), (1e-9, False)):
        r = P.metropolis_mech_pair(tuple(v), tuple(e), (mu_inv, sigma, sperp, chi, dt),
                                   (eps1, b1, s1), (eps2, b2, s2), LAW1, LAW2, (g, *x),
                                   math.exp(log_a + shift))
        assert r[4] is want
    assert accepted and not negative


def test_metropolis_pair_with_perpendicular_part_only():
    # sigma = 0: u is left alone and out of the ratio (no 0/0); small dt: accepted
    e = np.array([1.0, 0.0, 0.0])
    v = np.array([0.5, 0.2, -0.1])
    r = P.metropolis_mech_pair(tuple(v), tuple(e), (1.0, 0.0, 2.0, 0.5, 1e-4), (1.0, 2.0, 0.0),
                               (1.5, 5 / 1.5, 5 * math.log(1.5)),
                               LAW1, LAW2, (0.3, 0.2, -0.7, 1.1), 0.9)
    assert r[0] == 0.0 and r[1] != 0.0 and r[4] is True and r[5] is False


def test_metropolis_refuses_moves_that_would_make_eps_negative():
    # a huge noise: Delta > min(eps) -> negative, rejected, whatever the uniform
    res = P.metropolis_mech_pair((0.0, 0.0, 0.0), (1.0, 0.0, 0.0), (1.0, 3.0, 0.0, 1.0, 0.5),
                                 (0.01, 200.0, 2 * math.log(0.01)),
                                 (0.02, 100.0, 5 * math.log(0.02)), LAW1, LAW2,
                                 (8.0, 0.0, 0.0, 0.0), 1e-300)
    assert res[4] is False and res[5] is True
    assert math.isnan(res[6]) and math.isnan(res[7])


def test_metropolis_acceptance_tends_to_one_for_small_dt():
    rng = np.random.default_rng(3)
    for dt, min_mean in ((1e-6, 0.999), (1e-3, 0.99)):
        acc = []
        for _ in range(200):
            e = rng.standard_normal(3)
            e /= np.linalg.norm(e)
            v = rng.standard_normal(3)
            eps1, eps2 = rng.uniform(0.5, 3, 2)
            r = P.metropolis_mech_pair(tuple(v), tuple(e), (1.3, 3.0, 0.0, 0.7, dt),
                                       (eps1, 2 / eps1, 2 * math.log(eps1)),
                                       (eps2, 5 / eps2, 5 * math.log(eps2)), LAW1, LAW2,
                                       (rng.normal(), 0.0, 0.0, 0.0), rng.uniform())
            acc.append(r[4])
        assert np.mean(acc) >= min_mean


# --------------------------------------------------------------------------- conduction
def test_conduction_pair_formula():
    kappa, chi, dt, b_i, b_j, zeta = 1.5, 0.4, 0.04, 0.8, 1.25, -0.7
    want = kappa * chi ** 2 * (b_i - b_j) * dt + math.sqrt(2 * kappa) * chi * math.sqrt(dt) * zeta
    assert P.conduction_pair(kappa, math.sqrt(2 * kappa), chi, dt, b_i, b_j, zeta) == \
        pytest.approx(want, rel=1e-15)
    # heat flows from hot (small 1/T) to cold on average
    assert P.conduction_pair(kappa, 0.0, chi, dt, 0.5, 1.0, 0.0) < 0


@pytest.mark.parametrize("case", range(10))
def test_metropolis_conduction_matches_the_literal_formulas(case):
    rng = np.random.default_rng(200 + case)
    kappa, chi = rng.uniform(0.2, 3.0), rng.uniform(0.1, 1.0)
    dt = [0.04, 0.5, 3.0][case % 3]
    eps1, eps2 = rng.uniform(0.2, 4.0, 2)
    zeta = rng.normal() * (5.0 if case % 4 == 3 else 1.0)
    unif = rng.uniform()
    log_u = math.log(unif)
    got = P.metropolis_conduction_pair((kappa, math.sqrt(2 * kappa), chi, dt),
                                       (eps1, 2 / eps1, 2 * math.log(eps1)),
                                       (eps2, 5 / eps2, 5 * math.log(eps2)), LAW1, LAW2, zeta,
                                       unif)
    # ALGORITHMS.md: d eps = kappa chi^2 (s'(e1) - s'(e2)) dt + sqrt(2 kappa dt) chi G
    d = kappa * chi ** 2 * (2 / eps1 - 5 / eps2) * dt + math.sqrt(2 * kappa * dt) * chi * zeta
    assert got[0] == pytest.approx(d, rel=1e-13)
    e1, e2 = eps1 + d, eps2 - d
    if e1 <= 0 or e2 <= 0:
        assert got[1:3] == (False, True)
        return
    g_r = ((eps1 - e1 - kappa * chi ** 2 * (2 / e1 - 5 / e2) * dt)
           / (chi * math.sqrt(2 * kappa * dt)))
    log_a = (2 * math.log(e1) + 5 * math.log(e2) - 2 * math.log(eps1) - 5 * math.log(eps2)
             + 0.5 * zeta ** 2 - 0.5 * g_r ** 2)
    assert got[1:3] == (log_u < log_a, False)
    assert got[3:5] == pytest.approx((2 / e1, 5 / e2), rel=1e-13)
    assert got[5:] == pytest.approx((2 * math.log(e1), 5 * math.log(e2)), rel=1e-12, abs=1e-13)


# ---------------------------------------------------------------------- SER and forces
def test_ser_pair_impulse_formula():
    rng = np.random.default_rng(11)
    e = rng.standard_normal(3)
    e /= np.linalg.norm(e)
    v, x = rng.standard_normal(3), rng.standard_normal(3)
    sigma, sperp, b_i, b_j, chi, dt, xi = 3.0, 1.1, 0.9, 1.4, 0.35, 0.04, 0.8
    f = np.array(P.ser_pair_impulse(tuple(v), tuple(e), sigma, sperp, b_i, b_j, chi, dt, (xi, *x)))
    u = e @ v
    gamma = sigma ** 2 * 0.5 * (b_i + b_j) / 2
    gp = sperp ** 2 * 0.5 * (b_i + b_j) / 2
    want = ((-gamma * chi ** 2 * u * dt + sigma * chi * math.sqrt(dt) * xi) * e
            - gp * chi ** 2 * dt * (v - u * e) + sperp * chi * math.sqrt(dt) * (x - (x @ e) * e))
    np.testing.assert_allclose(f, want, rtol=1e-13, atol=1e-15)


@pytest.mark.parametrize("sperp", [0.0, 1.3])
def test_force_pair_heating_rate_is_the_ito_energy_balance(sperp):
    # rate = -(F . v)/2 - (sigma^2 + 2 sigma_perp^2) chi^2 mu_inv / 4: the pair's kinetic
    # energy changes by F.v dt + (Ito) (sigma^2 + 2 sigma_perp^2) chi^2 mu_inv dt / 2 on
    # average, and each partner receives minus half of it
    rng = np.random.default_rng(12)
    e = rng.standard_normal(3)
    e /= np.linalg.norm(e)
    v, x = rng.standard_normal(3), rng.standard_normal(3)
    sigma, mu_inv, b_i, b_j, chi, dt, xi = 3.0, 1.5, 0.9, 1.4, 0.35, 0.04, -0.6
    fx, fy, fz, rate = P.force_pair(tuple(v), tuple(e), mu_inv, sigma, sperp, b_i, b_j, chi,
                                    1 / math.sqrt(dt), (xi, *x))
    f = np.array([fx, fy, fz])
    u = e @ v
    gamma = sigma ** 2 * (b_i + b_j) / 4
    f_par = (-gamma * chi ** 2 * u + sigma * chi * xi / math.sqrt(dt)) * e
    np.testing.assert_allclose(f @ e * e, f_par, rtol=1e-13, atol=1e-14)
    assert rate == pytest.approx(-0.5 * f @ v - (sigma ** 2 + 2 * sperp ** 2) * chi ** 2
                                 * mu_inv / 4, rel=1e-12)


# ---------------------------------------------------------------------- the parameters
def test_dpde_thermostat_compiles_a_symmetric_table():
    th = dp.forces.DPDEThermostat()
    th.params[("A", "A")] = dict(sigma=3.0, kappa=1.0)
    th.params[("A", "B")] = dict(sigma=2.0, sigma_perp=0.5, kappa=4.0, r_cut=1.2, exponent=0.5)
    th.params[("B", "B")] = dict(sigma=1.0)
    de = th.compile(["A", "B"])
    assert de.shape == (2, 2, 6)
    np.testing.assert_array_equal(de[0, 1], de[1, 0])
    assert de[0, 1, DE_SIGMA] == 2.0 and de[0, 1, DE_SIGMA_PERP] == 0.5
    assert de[0, 1, DE_KAPPA] == 4.0 and de[0, 1, DE_ALPHA] == pytest.approx(math.sqrt(8.0))
    assert de[0, 1, DE_RCUT] == 1.2 and de[0, 1, DE_EXPONENT] == 0.5
    assert (de[1, 1, DE_KAPPA], de[1, 1, DE_RCUT], de[1, 1, DE_EXPONENT]) == (0.0, 1.0, 1.0)
    assert th.to_dict()["params"]["A-B"]["kappa"] == 4.0


@pytest.mark.parametrize("bad, match", [
    (dict(sigma=-1.0), "must be >= 0"),
    (dict(sigma=1.0, kappa=-0.1), "must be >= 0"),
    (dict(sigma=1.0, r_cut=0.0), "must be > 0"),
    (dict(kappa=1.0), "missing required parameter 'sigma'"),
    (dict(sigma=1.0, gamma=2.0), "unknown parameter"),
])
def test_dpde_thermostat_rejects_invalid_parameters(bad, match):
    th = dp.forces.DPDEThermostat()
    with pytest.raises(dp.InputError, match=match):
        th.params[("A", "A")] = bad


def test_dpde_thermostat_needs_every_pair():
    th = dp.forces.DPDEThermostat()
    th.params[("A", "A")] = dict(sigma=3.0)
    with pytest.raises(dp.InputError, match="not set for type pair"):
        th.compile(["A", "B"])
    with pytest.raises(dp.InputError, match="noise"):
        dp.forces.DPDEThermostat(noise="laplace")
