"""Fast tests of :mod:`dissipy.workflows.parametrize.calibrate`.

* ``equilibrium_temperature``: exact for the ideal law; for a Bose-Einstein law and a
  tabulated law compared with canonical averages computed independently
  (``scipy.integrate.quad`` of ``exp(s(eps) - eps/T)``);
* ``calibrate`` on synthetic run functions (pure NumPy): ``tau = a sigma^b`` and
  ``1/tau = 1/tau0 + c kappa`` with 2 % noise; the reported errors are checked for honesty
  over repeated synthetic calibrations (z-score std in 0.7-1.4);
* the DPDE experiments on tiny systems (150 particles, soft repulsion a = 25, density 3,
  r_c = 1, ideal law C_v = 10, a few hundred steps of 0.04): exact start temperature,
  decay, conservation of the total energy.
"""

import math

import numpy as np
import pytest
from scipy import integrate

import dissipy as dp
from dissipy.errors import InputError
from dissipy.workflows.parametrize.calibrate import (
    Calibration,
    MesoModel,
    calibrate,
    canonical_mean_energy,
    dpde_two_halves,
    dpde_two_temperature,
    equilibrated_state,
    equilibrium_temperature,
    sigma_runner,
)
from dissipy.parametrize.relaxation import RelaxationCurve, RelaxationFit
from dissipy.statelaws import BoseEinsteinLaw, IdealLaw, TabulatedLaw

C_V = 10.0


def soft_model(n=150, **kw):
    soft = dp.forces.SoftRepulsion()
    soft.params[("M", "M")] = dict(a=25.0, r_cut=1.0)
    return MesoModel(forces=[soft], law=IdealLaw(C_V), n_particles=n, **kw)


# ----------------------------------------------------------------- equilibrium temperature
def test_equilibrium_temperature_ideal_law_is_exact():
    law = IdealLaw(C_V)
    assert equilibrium_temperature(law, 22.0) == pytest.approx(2.0, rel=1e-15)
    out = equilibrium_temperature(law, np.array([11.0, 33.0]))
    assert out == pytest.approx([1.0, 3.0], rel=1e-15)
    assert canonical_mean_energy(law, 2.0) == pytest.approx(22.0)
    # <eps> of Gamma(C + 1, T) draws, as set_internal_temperature makes them
    rng = np.random.default_rng(1)
    eps = rng.gamma(C_V + 1, 1.5, 200_000)
    assert equilibrium_temperature(law, eps.mean()) == pytest.approx(1.5, rel=3e-3)
    with pytest.raises(InputError):
        equilibrium_temperature(law, -1.0)


def _quad_canonical_mean(law, temperature, lo, hi):
    """Independent reference: adaptive quadrature of the canonical law exp(s - eps/T)."""
    s_max = max(float(law.entropy(np.array([x]))[0] - x / temperature)
                for x in np.linspace(lo, hi, 2001)[1:])

    def weight(x):
        return math.exp(float(law.entropy(np.array([x]))[0]) - x / temperature - s_max)

    pts = list(np.linspace(lo, hi, 12)[1:-1])
    z = integrate.quad(weight, lo, hi, points=pts, limit=400, epsabs=0, epsrel=1e-11)[0]
    m = integrate.quad(lambda x: x * weight(x), lo, hi, points=pts, limit=400, epsabs=0,
                       epsrel=1e-11)[0]
    return m / z


@pytest.mark.parametrize("temperature", [0.6, 2.0])
def test_equilibrium_temperature_bose_einstein_against_quadrature(temperature):
    # three modes (one frozen at T = 0.6) and 3 classical rotations
    law = BoseEinsteinLaw([0.5, 1.0, 4.0], rotational_dof=3.0)
    lo = float(law.energy(law.temperature_range[0])) * 1.0001
    spread = 60.0 * temperature * (math.sqrt(law.classical_heat_capacity) + 1.0)
    hi = float(law.energy(temperature)) + spread
    ref_mean = _quad_canonical_mean(law, temperature, lo, hi)
    assert canonical_mean_energy(law, temperature) == pytest.approx(ref_mean, rel=1e-6)
    t_eq = equilibrium_temperature(law, ref_mean)
    assert t_eq == pytest.approx(temperature, rel=1e-6)
    # not the microcanonical T(mean): the canonical mean is larger than eps(T)
    assert float(law.temperature(ref_mean)) > 1.01 * temperature


def test_equilibrium_temperature_tabulated_ideal_law():
    # a table of the ideal law eps = C T over a wide range: the canonical mean is (C + 1) T
    t = np.geomspace(0.01, 100.0, 400)
    law = TabulatedLaw(t, C_V * t, np.full(t.size, C_V))
    for temperature in (0.7, 1.3):
        assert equilibrium_temperature(law, (C_V + 1) * temperature) == pytest.approx(
            temperature, rel=1e-5)


# --------------------------------------------------------------------------- calibrate()
def power_law_run(a=3.0, b=-1.8, noise=0.0, rng=None, calls=None):
    def run(p):
        if calls is not None:
            calls.append(p)
        tau = a * p ** b
        if noise:
            tau *= 1.0 + noise * rng.standard_normal()
        return tau, noise * tau
    return run


def test_calibrate_sigma_exact_power_law():
    p_star, a, b = 1.5, 3.0, -1.8
    target = a * p_star ** b
    calls = []
    cal = calibrate(target, 0.0, power_law_run(a, b, calls=calls), guess=1.2)
    assert isinstance(cal, Calibration) and cal.kind == "sigma" and cal.determined
    assert cal.value == pytest.approx(p_star, rel=1e-9)
    assert cal.parameters["b"] == pytest.approx(b, rel=1e-9)
    assert len(calls) == 3 and calls[0] == 1.2
    s1 = 1.2 * math.sqrt(a * 1.2 ** b / target)        # the sigma^-2 rescaling
    assert calls[1:] == pytest.approx([0.85 * s1, 1.15 * s1])
    assert cal.curve(np.array([1.0, p_star])) == pytest.approx([a, target])
    assert [q[0] for q in cal.points] == calls


def test_calibrate_sigma_extrapolated_solution_gets_another_run():
    # b = -1: the sigma^-2 rescaling falls short, the solution lies outside the bracket,
    # so a run is made at it (and the calibration stops there for an exact power law)
    calls = []
    cal = calibrate(3.0 * 1.5 ** -1.0, 0.0, power_law_run(3.0, -1.0, calls=calls), guess=0.5,
                    max_runs=5)
    assert len(calls) == 4
    assert cal.value == pytest.approx(1.5, rel=1e-9)
    calls = []
    cal = calibrate(3.0 * 1.5 ** -1.0, 0.0, power_law_run(3.0, -1.0, calls=calls), guess=0.5,
                    max_runs=3)
    assert len(calls) == 3 and cal.value == pytest.approx(1.5, rel=1e-9)   # extrapolated


def test_calibrate_sigma_with_noise_errors_are_honest():
    rng = np.random.default_rng(5)
    p_star, a, b, rel = 1.5, 3.0, -1.8, 0.02
    z, rel_err = [], []
    for _ in range(300):
        target = a * p_star ** b * (1.0 + rel * rng.standard_normal())
        cal = calibrate(target, rel * target, power_law_run(a, b, rel, rng), guess=1.2)
        assert cal.determined and len(cal.points) <= 5
        z.append((cal.value - p_star) / cal.error)
        rel_err.append(cal.error / cal.value)
    z = np.array(z)
    assert 0.7 < z.std() < 1.4, z.std()
    assert abs(z.mean()) < 0.25
    # the typical error: at least the 1.1 % (= 2 % / |b|) that the target alone gives
    assert 0.011 < np.median(rel_err) < 0.03


def test_calibrate_accepts_relaxation_fits():
    def run(p):
        tau = 2.0 / p ** 2
        return RelaxationFit(tau=tau, tau_error=0.01 * tau, amplitude=1.0, amplitude_error=0.0,
                             residual_rms=0.0, t_max=3 * tau, method="replicas")
    cal = calibrate(2.0 / 1.7 ** 2, 0.0, run, guess=1.0)
    assert cal.value == pytest.approx(1.7, rel=1e-9)
    assert isinstance(cal.fits[0], RelaxationFit)
    assert cal.warnings == []

    def truncated_run(p):
        fit = run(p)
        fit.truncated = p < 1.0
        return fit
    cal = calibrate(2.0 / 1.7 ** 2, 0.0, truncated_run, guess=0.9)
    assert len(cal.warnings) == 1 and "sigma = 0.9" in cal.warnings[0]


def rate_run(tau0=4.0, c=0.5, noise=0.0, rng=None, calls=None):
    def run(kappa):
        if calls is not None:
            calls.append(kappa)
        tau = 1.0 / (1.0 / tau0 + c * kappa)
        if noise:
            tau *= 1.0 + noise * rng.standard_normal()
        return tau, max(noise, 0.02) * tau
    return run


def test_calibrate_kappa_linear_rates():
    tau0, c, k_star = 4.0, 0.5, 0.8
    target = 1.0 / (1.0 / tau0 + c * k_star)
    calls = []
    cal = calibrate(target, 0.0, rate_run(tau0, c, calls=calls), guess=0.3, kind="kappa")
    assert cal.kind == "kappa" and cal.determined and cal.reason == ""
    assert calls[0] == 0.0 and calls[1] == 0.3
    assert cal.value == pytest.approx(k_star, rel=1e-9)
    assert cal.parameters["c"] == pytest.approx(c, rel=1e-9)
    assert cal.curve(0.0) == pytest.approx(tau0)
    assert len(cal.points) <= 5


def test_calibrate_kappa_with_noise_errors_are_honest():
    rng = np.random.default_rng(8)
    tau0, c, k_star, rel = 4.0, 0.5, 0.8, 0.02
    z = []
    for _ in range(300):
        target = 1.0 / (1.0 / tau0 + c * k_star) * (1.0 + rel * rng.standard_normal())
        cal = calibrate(target, rel * target, rate_run(tau0, c, rel, rng), guess=0.3,
                        kind="kappa")
        assert cal.determined
        z.append((cal.value - k_star) / cal.error)
    z = np.array(z)
    assert 0.7 < z.std() < 1.4, z.std()
    assert abs(z.mean()) < 0.25


@pytest.mark.parametrize("target", [4.0, 5.0])
def test_calibrate_kappa_not_determined_when_reference_is_not_faster(target):
    # the reference relaxes as fast as (4.0) or slower than (5.0) DPDE with kappa = 0
    tau0, c = 4.0, 0.5
    calls = []
    cal = calibrate(target, 0.02 * target, rate_run(tau0, c, calls=calls), guess=0.3,
                    kind="kappa")
    assert not cal.determined
    assert cal.value == 0.0 and math.isnan(cal.error)
    assert "cannot be resolved" in cal.reason
    assert calls == [0.0, 0.3]      # kappa = 0, then one run for the slope
    se = math.hypot(0.02 / target, 0.02 / tau0)
    delta = 1 / target - 1 / tau0
    assert cal.upper_bound == pytest.approx(max(delta + 2 * se, 0.0) / c, rel=1e-9)
    if target > tau0:
        assert "no faster" in cal.reason


def test_calibrate_refuses_bad_input():
    run = power_law_run()
    with pytest.raises(InputError):
        calibrate(-1.0, 0.1, run, 1.0)
    with pytest.raises(InputError):
        calibrate(1.0, 0.1, run, 1.0, kind="gamma")
    with pytest.raises(InputError):
        calibrate(1.0, 0.1, lambda p: (-1.0, 0.1), 1.0)


# ------------------------------------------------------------------------ DPDE experiments
def test_meso_model_box_and_validation():
    m = soft_model(n=300, box_aspect=(2, 1, 1))
    box = m.box()
    assert box.volume == pytest.approx(100.0)
    assert box.lengths[0] == pytest.approx(2 * box.lengths[1])
    with pytest.raises(InputError):
        soft_model(integrator="dpde_verlet")
    with pytest.raises(InputError):
        MesoModel(forces=["soft"], law=IdealLaw(1.0))


def test_equilibrated_state_has_exact_kinetic_temperature():
    m = soft_model()
    _, state = equilibrated_state(m, 1.3, seed=4, equilibrate_steps=50)
    assert state.n == 150
    assert np.allclose(state.total_momentum(), 0.0, atol=1e-12)
    assert 2 * state.kinetic_energy() / (3 * 150 - 3) == pytest.approx(1.3, rel=1e-13)


def test_dpde_two_temperature_decays_and_conserves_energy():
    m = soft_model()
    T_ext, T_int = 2.0, 1.0
    curve = dpde_two_temperature(m, sigma=3.0, kappa=1.0, T_ext=T_ext, T_int=T_int,
                                 steps=300, sample_every=5, seed=12, equilibrate_steps=100)
    assert isinstance(curve, RelaxationCurve)
    assert curve.time.size == 61 and curve.time[1] == pytest.approx(0.2)
    s = curve.series
    assert s["T_ext"][0] == pytest.approx(T_ext, rel=1e-13)            # exact start
    # canonical draws: T_int(0) = mean eps / (C + 1) within 4 standard errors
    assert abs(s["T_int"][0] - T_int) < 4 * T_int / math.sqrt(150 * (C_V + 1))
    assert s["T_int"] == pytest.approx(np.asarray(s["E_int"]) / 150 / (C_V + 1))
    assert curve.difference == pytest.approx(s["T_ext"] - s["T_int"])
    d0 = curve.difference[0]
    assert abs(np.mean(curve.difference[-20:])) < 0.15 * d0              # relaxed
    assert s["T_ext"][-1] > T_int and s["T_int"][-1] > s["T_int"][0]
    e = np.asarray(s["E_total"])
    # Metropolized DPDE: pair moves conserve energy exactly, only the Verlet error remains:
    # ~1.4e-4 per particle and step at dt = 0.04 for this fluid (LAMMPS baseline of
    # tests/validation/test_validate_dpde.py); 8 seeds gave at most 1.7e-4
    assert np.max(np.abs(e - e[0])) / (150 * 300) < 5e-4


def test_dpde_two_temperature_without_forces_conserves_energy_to_round_off():
    # no conservative force: the Verlet step is exact, so E = KE + sum eps is conserved by
    # the pair moves alone, to round-off
    m = MesoModel(forces=[], law=IdealLaw(C_V), n_particles=150)
    curve = dpde_two_temperature(m, 3.0, 1.0, 2.0, 1.0, 100, 10, seed=2, equilibrate_steps=0)
    e = curve.series["E_total"]
    assert np.max(np.abs(e - e[0])) / abs(e[0]) < 1e-11
    assert curve.difference[-1] < 0.5 * curve.difference[0]


def test_dpde_two_temperature_shardlow_and_determinism():
    m = soft_model(integrator="dpde_shardlow")
    a = dpde_two_temperature(m, 3.0, 0.0, 1.5, 1.0, 40, 10, seed=3, equilibrate_steps=20)
    b = dpde_two_temperature(m, 3.0, 0.0, 1.5, 1.0, 40, 10, seed=3, equilibrate_steps=20)
    c = dpde_two_temperature(m, 3.0, 0.0, 1.5, 1.0, 40, 10, seed=4, equilibrate_steps=20)
    assert np.array_equal(a.difference, b.difference)
    assert not np.allclose(a.difference[1:], c.difference[1:])
    assert a.series["T_ext"][0] == pytest.approx(1.5, rel=1e-13)


def test_dpde_two_halves_starts_at_dT_and_relaxes():
    m = soft_model(n=150, box_aspect=(3, 1, 1))
    T, dT = 1.0, 0.6
    curve = dpde_two_halves(m, sigma=3.0, kappa=5.0, T=T, dT=dT, steps=300, sample_every=10,
                            seed=21, equilibrate_steps=50)
    s = curve.series
    n_left = s["n_left"][0]
    se_left = (T + dT / 2) / math.sqrt(n_left * (C_V + 1))
    se_right = (T - dT / 2) / math.sqrt((150 - n_left) * (C_V + 1))
    assert abs(s["T_left"][0] - (T + dT / 2)) < 4 * se_left
    assert abs(s["T_right"][0] - (T - dT / 2)) < 4 * se_right
    assert curve.difference == pytest.approx(s["T_left"] - s["T_right"])
    assert s["T_ext"][0] == pytest.approx(T, rel=1e-13)
    assert np.all((s["n_left"] > 0) & (s["n_left"] < 150))
    assert abs(np.mean(curve.difference[-5:])) < 0.5 * curve.difference[0]


def test_sigma_runner_uses_fresh_seeds_and_fits_replicas():
    m = soft_model(n=150)
    run = sigma_runner(m, T_ext=3.0, T_int=1.0, steps=100, sample_every=5, seed=1,
                       replicas=2, t_min=0.4, equilibrate_steps=20)
    fit = run(3.0)
    assert fit.method == "replicas" and fit.n_replicas == 2
    assert 0.1 < fit.tau < 10.0
    p, fit_h, curves = run.history[0]
    assert p == 3.0 and fit_h is fit and len(curves) == 2
    assert not np.allclose(curves[0].difference[1:], curves[1].difference[1:])
