"""Integration tests of the DPD dynamics: conservation laws, pair statistics, reproducibility.

Fast tier (each test well under 2 s once numba's cache is warm); the slow statistical
counterparts live in ``tests/validation/test_validate_dpd.py`` (``pytest -m validate``).

Statistical tolerances. Every stochastic check compares a mean with its standard error (SE)
from block averages (:func:`helpers.block_average`). Blocks are either groups of independent
realisations (isolated pairs, Euler--Maruyama paths: exactly independent) or consecutive
stretches of a time series several correlation times long. A check passes when the deviation
is below 4 SE; with 10-20 blocks the Student-t two-sided probability of a false alarm is
about 0.1-0.3 % for a correct code. The seeds are fixed, so every outcome is deterministic.

Systems: the Groot--Warren soft repulsion ``a = 25``, ``r_c = 1``, ``k_B T = 1``, ``m = 1``
unless said otherwise, in small periodic boxes (``N`` = a few hundred).
"""

import json
import os
import pathlib
import subprocess
import sys
import textwrap

import numpy as np
import pytest

import dissipy as dp
from dissipy import InputError
from dissipy.forces.sweep import EXACT_OU, SHARDLOW_S1

TESTS_DIR = str(pathlib.Path(__file__).resolve().parents[1])
sys.path.insert(0, TESTS_DIR)
from helpers import (DPD_SCHEMES, block_average, dpd_thermostat, drift_rate,  # noqa: E402
                     euler_maruyama_pair_variance, fluctuation_rms, pair_mean, pair_rate_dt,
                     reproducibility_run, soft_fluid, sweep_isolated_pairs)

N_SE = 4.0  # tolerance in standard errors (see the module docstring)


def total_energy(sim):
    """``E_pot + E_kin`` without the configurational-temperature pass of ``sim.thermo()``."""
    return sim.potential_energy + sim.state.kinetic_energy()


# ------------------------------------------------------------------------- block averages
def test_block_average_error_of_correlated_series():
    """On AR(1) series the block error recovers the inflated SE; the naive error does not.

    200 independent series x_k = phi x_{k-1} + g_k (phi = 0.9) of 20 000 samples, as columns;
    the exact SE of the mean is sqrt(var (1 + phi) / (1 - phi) / n), 4.4x the naive one.
    """
    from scipy.signal import lfilter

    rng = np.random.default_rng(0)
    phi, n, k = 0.9, 20_000, 200
    x = lfilter([1.0], [1.0, -phi], rng.standard_normal((n + 500, k)), axis=0)[500:]
    exact = np.sqrt(1.0 / (1 - phi * phi) * (1 + phi) / (1 - phi) / n)
    means, se = block_average(x, 20)
    assert means.shape == se.shape == (k,)
    assert 0.9 < np.sqrt(np.mean(se ** 2)) / exact < 1.1
    assert 0.85 < means.std(ddof=1) / exact < 1.15
    assert np.mean(np.abs(means) < N_SE * se) > 0.98
    assert np.all(x.std(axis=0) / np.sqrt(n) < 0.3 * exact)
    np.testing.assert_allclose(block_average(2.0 * x[:, 0], 20), (2 * means[0], 2 * se[0]))


def test_drift_rate_is_honest_for_a_random_walk():
    """A driftless random walk gives |rate| < 4 SE; a walk with a drift is detected."""
    rng = np.random.default_rng(1)
    t = np.arange(10_000, dtype=float)
    walk = np.cumsum(rng.standard_normal(t.size))
    rate, se = drift_rate(t, walk, 10)
    assert abs(rate) < N_SE * se
    rate, se = drift_rate(t, walk + 0.2 * t, 10)
    assert abs(rate - 0.2) < N_SE * se and rate > 10 * se


# --------------------------------------------------------------------- estimators (sanity)
def test_configurational_temperature_and_pressure_match_brute_force():
    """T_conf = sum|grad U|^2 / sum lap U and the virial pressure, recomputed over all pairs."""
    box, state, soft = soft_fluid(L=4.0, state_seed=3)
    sim = dp.Simulation(state, box, forces=[soft],
                        integrator=dp.dynamics.Shardlow(0.04, dpd_thermostat()), seed=2)
    sim.run(20)
    th = sim.thermo()
    s = sim.state
    i, j = np.triu_indices(s.n, 1)
    d = box.minimum_image(s.positions[i] - s.positions[j])
    r = np.sqrt((d * d).sum(axis=1))
    keep = r < 1.0
    i, j, d, r = i[keep], j[keep], d[keep], r[keep]
    a = 25.0
    fpair = (a * (1.0 - r) / r)[:, None] * d                      # F_ij = a (1 - r) e_ij
    forces = np.zeros_like(s.positions)
    np.add.at(forces, i, fpair)
    np.add.at(forces, j, -fpair)
    lap = (2.0 * (a - 2.0 * a * (1.0 - r) / r)).sum()             # 2 (U'' + 2 U'/r) per pair
    t_conf = (forces * forces).sum() / lap
    kin = (s.masses[:, None] * s.velocities ** 2).sum()
    pressure = (kin + (d * fpair).sum()) / (3.0 * box.volume)
    assert th["T_conf"] == pytest.approx(t_conf, rel=1e-10)
    assert th["pressure"] == pytest.approx(pressure, rel=1e-10)
    assert th["E_pot"] == pytest.approx((0.5 * a * (1.0 - r) ** 2).sum(), rel=1e-10)
    assert th["E_total"] == pytest.approx(total_energy(sim), rel=1e-12)


# ------------------------------------------------------------------------ total momentum
MOMENTUM_VARIANTS = {
    "parallel": dict(),
    "gamma_perp": dict(gamma_perp=2.0),
    "uniform_noise_exponent": dict(gamma_perp=1.0, exponent=0.5, noise="uniform"),
}


@pytest.mark.parametrize("variant", list(MOMENTUM_VARIANTS))
@pytest.mark.parametrize("scheme", list(DPD_SCHEMES))
def test_total_momentum_conserved_to_round_off(scheme, variant):
    """All forces on (soft + dissipative + random), two species of masses 1 and 2.

    Every pair update is antisymmetric, so sum_i m_i v_i may change only by round-off. The
    bound 1e-12 of sum_i |m_i v_i| over 100 steps is the issue's per-step allowance applied to
    the whole run; observed deviations are ~1e-16.
    """
    opts = dict(MOMENTUM_VARIANTS[variant])
    noise = opts.pop("noise", "gaussian")
    types = ("A", "B")
    box, state, soft = soft_fluid(types=types, masses={"A": 1.0, "B": 2.0})
    th = dpd_thermostat(types, noise=noise, **opts)
    sim = dp.Simulation(state, box, forces=[soft], integrator=DPD_SCHEMES[scheme](0.04, th),
                        seed=11)
    p0 = sim.state.total_momentum()
    worst = 0.0
    for _ in range(100):
        sim.run(1)
        s = sim.state
        scale = np.abs(s.masses[:, None] * s.velocities).sum()
        worst = max(worst, float(np.abs(s.total_momentum() - p0).max() / scale))
    assert worst < 1e-12, f"{scheme}/{variant}: relative momentum change {worst:.3e}"
    thermo = sim.thermo()
    np.testing.assert_allclose([thermo["p_x"], thermo["p_y"], thermo["p_z"]], p0,
                               rtol=0, atol=1e-12 * scale)


def test_total_momentum_conserved_velocity_verlet_nve():
    box, state, soft = soft_fluid(types=("A", "B"), masses={"A": 1.0, "B": 3.0})
    sim = dp.Simulation(state, box, forces=[soft], integrator=dp.dynamics.VelocityVerlet(0.02))
    p0 = sim.state.total_momentum()
    sim.run(200)
    s = sim.state
    scale = np.abs(s.masses[:, None] * s.velocities).sum()
    assert np.abs(s.total_momentum() - p0).max() < 1e-12 * scale


# ------------------------------------------------------------- energy without friction
@pytest.fixture(scope="module")
def equilibrated_modest_fluid():
    """Soft fluid at rho = 1.5 (N = 324), thermalised by 20 time units of Shardlow at kT = 1.

    Starting the NVE runs from an equilibrated state matters: from a start thermalised for
    only 2 time units one trial drifted steadily for ~40 time units (|rate| = 11 SE),
    presumably because a structure still relaxing makes a net flux of pairs through r_c,
    which biases the kink errors described below.
    """
    box, state, soft = soft_fluid(L=6.0, density=1.5, state_seed=5)
    sim = dp.Simulation(state, box, forces=[soft],
                        integrator=dp.dynamics.Shardlow(0.04, dpd_thermostat()), seed=3)
    sim.run(500)
    return box, sim.state.copy(), soft


def _frictionless(name, dt):
    if name == "VelocityVerlet_nve":
        return dp.dynamics.VelocityVerlet(timestep=dt)
    return DPD_SCHEMES[name](dt, dpd_thermostat(gamma=0.0, gamma_perp=0.0))


def _energy_series(box, state, soft, name, dt, steps):
    sim = dp.Simulation(state.copy(), box, forces=[soft], integrator=_frictionless(name, dt),
                        seed=17)
    e = np.empty(steps + 1)
    e[0] = total_energy(sim)
    for k in range(steps):
        sim.run(1)
        e[k + 1] = total_energy(sim)
    assert sim.thermo()["E_total"] == pytest.approx(e[-1], rel=1e-12)
    return np.arange(steps + 1) * dt, e / state.n


@pytest.mark.parametrize("name", ["VelocityVerlet_nve", "GrootWarren", "Shardlow", "PetersOU"])
def test_energy_without_friction_shows_only_verlet_error(equilibrated_modest_fluid, name):
    """gamma = 0 (or no thermostat): E_total fluctuates as O(dt^2) and has no systematic drift.

    * Fluctuation: the RMS of E_total about its 1-time-unit block means, over 10 time units,
      at dt = 0.01 and 0.005: the ratio must be ~4 (accepted 3.0-5.0; measured 3.3-4.3 over
      12 seeds; an O(dt) error would give 2).
    * Drift: 2000 steps at each dt, drift rate from the block-mean increments
      (:func:`helpers.drift_rate`, 10 blocks), |rate| < 4 SE. With the soft potential U''
      jumps at r_c, so each pair crossing r_c leaves an O(dt^2) energy error of random sign:
      the energy performs a slow unbiased random walk (its diffusion constant falls ~16x per
      halving of dt), which is why the error of the slope comes from the increments, not from
      an ordinary least-squares fit of E(t) (in trials with 16 equilibrated seeds per density
      the OLS error flagged 4-7 as "drifting" at > 3 SE, the increment error none; over 12
      seeds of this set-up the largest |rate| / SE was 3.3).
    """
    box, state, soft = equilibrated_modest_fluid
    t1, e1 = _energy_series(box, state, soft, name, 0.01, 2000)
    t2, e2 = _energy_series(box, state, soft, name, 0.005, 2000)
    rms1 = fluctuation_rms(e1[:1000], 100)
    rms2 = fluctuation_rms(e2, 200)
    ratio = rms1 / rms2
    assert 3.0 < ratio < 5.0, f"{name}: RMS fluctuation ratio dt/(dt/2) = {ratio:.2f}"
    assert rms1 < 5e-4, f"{name}: RMS energy fluctuation per particle {rms1:.2e} at dt = 0.01"
    for t, e, dt in ((t1, e1, 0.01), (t2, e2, 0.005)):
        rate, se = drift_rate(t, e, 10)
        assert abs(rate) < N_SE * se, (f"{name}, dt = {dt}: energy drift {rate:.2e} +- {se:.2e}"
                                       " per particle per time unit")
    # and the wander over the whole run stays of the size of the Verlet error
    assert abs(e1[-1] - e1[0]) < 50 * rms1


# ------------------------------------------------------------- isolated pairs, frozen positions
PAIR_CASES = [  # (scheme, gamma dt, gamma_perp / gamma, noise, weight exponent s)
    (SHARDLOW_S1, 0.1, 0.0, "gaussian", 1.0),
    (SHARDLOW_S1, 1.0, 0.0, "gaussian", 1.0),
    (SHARDLOW_S1, 10.0, 0.0, "gaussian", 1.0),
    (SHARDLOW_S1, 1.0, 1.0, "uniform", 1.0),
    (SHARDLOW_S1, 10.0, 0.5, "gaussian", 1.0),
    (SHARDLOW_S1, 1.0, 0.5, "gaussian", 0.5),
    (EXACT_OU, 0.1, 0.0, "gaussian", 1.0),
    (EXACT_OU, 1.0, 0.0, "gaussian", 1.0),
    (EXACT_OU, 10.0, 0.0, "gaussian", 1.0),
    (EXACT_OU, 10.0, 0.5, "gaussian", 1.0),
    (EXACT_OU, 1.0, 0.5, "uniform", 0.5),
]


@pytest.mark.parametrize("scheme, gamma_dt, perp, noise, exponent", PAIR_CASES)
def test_isolated_pair_keeps_equipartition(scheme, gamma_dt, perp, noise, exponent):
    """<mu u^2> = kT (and <mu |w|^2> = 2 kT with gamma_perp) for gamma dt up to 10.

    m_i = 1, m_j = 3 (mu = 3/4), kT = 1.3, r = 0.25 (chi = 0.75 for s = 1), so
    a dt = gamma chi^2 (1/m_i + 1/m_j) dt = 0.075 ... 7.5. 4000 pairs x 100 steps; SE from 20
    groups of 200 independent pairs (SE ~ 0.002-0.008). Without gamma_perp the perpendicular
    relative velocity must not change at all. The stationary variance does not depend on
    the weight chi as long as friction (chi^2) and noise (chi) use the same one: s = 0.5
    checks that pairing.
    """
    dt = 0.04
    gamma = gamma_dt / dt
    u2, w2, w_changed = sweep_isolated_pairs(scheme, gamma, dt, 4000, 100,
                                             gamma_perp=perp * gamma, noise=noise,
                                             exponent=exponent)
    mean, se = pair_mean(u2)
    assert se < 0.01
    assert abs(mean - 1.0) < N_SE * se, f"<mu u^2>/kT = {mean:.4f} +- {se:.4f}"
    if perp > 0:
        mean_w, se_w = pair_mean(w2)
        assert abs(mean_w - 2.0) < N_SE * se_w, f"<mu w^2>/kT = {mean_w:.4f} +- {se_w:.4f}"
        assert w_changed > 0.1
    else:
        assert w_changed < 1e-12


def test_euler_maruyama_pair_step_is_biased_negative_control():
    """EM on the pair OU: variance (kT/mu)/(1 - a dt/2), not kT/mu; S1 at the same a dt: kT/mu.

    a dt = 0.5 gives the factor 4/3. 4000 paths x 200 steps, SE from 20 groups of paths.
    """
    a_dt = 0.5
    mean, se = euler_maruyama_pair_variance(a_dt, 4000, 200)
    biased = 1.0 / (1.0 - 0.5 * a_dt)
    assert abs(mean - biased) < N_SE * se, f"EM: {mean:.4f} +- {se:.4f}, expected {biased:.4f}"
    assert abs(mean - 1.0) > 20 * se
    # the same pair dynamics through the S1 sweep: exact
    dt = 0.04
    gamma = a_dt / pair_rate_dt(1.0, dt)
    assert pair_rate_dt(gamma, dt) == pytest.approx(a_dt)
    u2, _, _ = sweep_isolated_pairs(SHARDLOW_S1, gamma, dt, 4000, 100, kT=1.3)
    mean_s1, se_s1 = pair_mean(u2)
    assert abs(mean_s1 - 1.0) < N_SE * se_s1
    assert abs(mean_s1 - biased) > 20 * se_s1


# ------------------------------------------------------------------ DPD thermostat in a fluid
@pytest.mark.parametrize("scheme", list(DPD_SCHEMES))
def test_dpd_thermostat_holds_kT_in_a_small_fluid(scheme):
    """<T_kin> = kT (3N - 3 degrees of freedom) at dt = 0.01, N = 375, gamma = 4.5.

    A smoke test of the thermostat inside a fluid (the precise figures are in the validation
    tier): at dt = 0.01 the known discretisation biases are <= 0.5 % (velocity Verlet +0.4 %,
    Shardlow +0.05 %), below 1 SE here. 40 time units sampled every 0.05, 10 blocks of 4 time
    units; SE ~ 0.6 % (the kinetic temperature of DPD decorrelates in ~0.5 time unit), so it
    detects errors above ~2.5 % (a wrong sigma-gamma relation or noise scaling with dt).
    """
    box, state, soft = soft_fluid(L=5.0, state_seed=4)
    sim = dp.Simulation(state, box, forces=[soft],
                        integrator=DPD_SCHEMES[scheme](0.01, dpd_thermostat()), seed=21)
    sim.run(200)
    samples = []
    for _ in range(800):
        sim.run(5)
        samples.append(sim.thermo()["T_kin"])
    mean, se = block_average(samples, 10)
    assert se < 0.01
    assert abs(mean - 1.0) < N_SE * se, f"{scheme} <T_kin> = {mean:.4f} +- {se:.4f}"


# -------------------------------------------------------------------- Langevin equipartition
def test_langevin_baoab_equipartition():
    """<T_kin> = kT (3N degrees of freedom) for a soft fluid, N = 375, dt = 0.01, gamma = 5.

    BAOAB's full-step kinetic temperature has an O(dt^2) deficit, measured ~9.4 dt^2 in the
    validation tier, close to the harmonic-mode value dt^2 <omega^2>/4 with
    <omega^2> = <lap U>/(3 N m) = 40 for this fluid: 0.1 % here (1.5 % at dt = 0.04), below
    the SE. 20 time units
    of samples every 0.05, 10 blocks of 2 time units (velocity relaxation m/gamma = 0.2).
    """
    box, state, soft = soft_fluid(L=5.0, state_seed=2)
    integ = dp.dynamics.LangevinBAOAB(timestep=0.01, kT=1.0, gamma=5.0)
    sim = dp.Simulation(state, box, forces=[soft], integrator=integ, seed=4)
    sim.run(300)
    samples = []
    for _ in range(400):
        sim.run(5)
        samples.append(sim.thermo()["T_kin"])
    mean, se = block_average(samples, 10)
    assert se < 0.005
    assert abs(mean - 1.0) < N_SE * se, f"BAOAB <T_kin> = {mean:.4f} +- {se:.4f}"


# ---------------------------------------------------------------------------- reproducibility
RUN_SCRIPT = textwrap.dedent("""
    import json, sys
    import numba
    import numpy as np
    sys.path.insert(0, {here!r})
    from helpers import reproducibility_run
    out = reproducibility_run(sys.argv[1])
    np.savez(sys.argv[2], **out)
    print(json.dumps({{"threads": numba.get_num_threads()}}))
""")


REPRO_SCHEMES = ["VelocityVerlet", "GrootWarren", "Shardlow", "PetersOU", "LangevinBAOAB"]


def _assert_identical(a, b, what):
    for key in ("tags", "positions", "velocities"):
        diff = float(np.abs(np.asarray(a[key], float) - np.asarray(b[key], float)).max())
        # observed: bit-identical (canonical (cell, tag) order, counter-based noise)
        assert np.array_equal(a[key], b[key]), f"{what}: {key} differ by up to {diff:.3e}"


@pytest.mark.parametrize("scheme", ["Shardlow", "GrootWarren"])
def test_same_trajectory_with_one_and_two_threads(scheme, tmp_path):
    """NUMBA_NUM_THREADS = 1 and 2 in subprocesses (run side by side): bit-identical states."""
    script = RUN_SCRIPT.format(here=TESTS_DIR)
    procs = {}
    for threads in (1, 2):
        env = dict(os.environ, NUMBA_NUM_THREADS=str(threads))
        out = tmp_path / f"run{threads}.npz"
        procs[threads] = (out, subprocess.Popen([sys.executable, "-c", script, scheme, str(out)],
                                                env=env, stdout=subprocess.PIPE,
                                                stderr=subprocess.PIPE, text=True))
    results = {}
    for threads, (out, proc) in procs.items():
        stdout, stderr = proc.communicate(timeout=120)
        assert proc.returncode == 0, stderr
        assert json.loads(stdout.strip().splitlines()[-1])["threads"] == threads
        results[threads] = dict(np.load(out))
    _assert_identical(results[1], results[2], f"{scheme}, 1 vs 2 threads")


@pytest.mark.parametrize("scheme", REPRO_SCHEMES)
def test_trajectory_independent_of_storage_order_and_set_by_seed(scheme):
    """Permuting the input rows changes nothing (compared by tag); another seed changes all."""
    ref = reproducibility_run(scheme)
    permuted = reproducibility_run(scheme, permutation_seed=3)
    _assert_identical(ref, permuted, f"{scheme}, permuted storage order")
    again = reproducibility_run(scheme)
    _assert_identical(ref, again, f"{scheme}, same seed")
    other = reproducibility_run(scheme, seed=8)
    assert np.abs(other["velocities"] - ref["velocities"]).max() > 0.5
    assert np.abs(other["positions"] - ref["positions"]).max() > 0.01


# ----------------------------------------------------------------------- input validation
def _two_type_setup():
    box, state, soft = soft_fluid(types=("A", "B"))
    return box, state, soft


def _bad_negative_gamma():
    th = dp.forces.DPDThermostat(kT=1.0)
    th.params[("A", "A")] = dict(gamma=-4.5)


def _bad_negative_gamma_perp():
    th = dp.forces.DPDThermostat(kT=1.0)
    th.params[("A", "A")] = dict(gamma=4.5, gamma_perp=-1.0)


def _bad_unset_soft_pair():
    box, state, _ = _two_type_setup()
    soft = dp.forces.SoftRepulsion()
    soft.params[("A", "A")] = dict(a=25.0)
    soft.params[("B", "B")] = dict(a=25.0)           # (A, B) never set
    dp.Simulation(state, box, forces=[soft], integrator=dp.dynamics.VelocityVerlet(0.01))


def _bad_unset_thermostat_pair():
    box, state, soft = _two_type_setup()
    th = dp.forces.DPDThermostat(kT=1.0)
    th.params[("A", "A")] = dict(gamma=4.5)
    th.params[("A", "B")] = dict(gamma=4.5)          # (B, B) never set
    dp.Simulation(state, box, forces=[soft], integrator=dp.dynamics.Shardlow(0.04, th), seed=1)


def _bad_long_soft_cutoff():
    box, state, _ = soft_fluid(L=5.0)
    soft = dp.forces.SoftRepulsion()
    soft.params[("A", "A")] = dict(a=25.0, r_cut=2.6)
    dp.Simulation(state, box, forces=[soft], integrator=dp.dynamics.VelocityVerlet(0.01))


def _bad_long_thermostat_cutoff():
    box, state, soft = soft_fluid(L=5.0)
    th = dpd_thermostat(r_cut=3.0)
    dp.Simulation(state, box, forces=[soft], integrator=dp.dynamics.Shardlow(0.04, th), seed=1)


def _bad_unknown_type_in_params():
    box, state, _ = soft_fluid()
    soft = dp.forces.SoftRepulsion()
    soft.params[(["A", "C"], ["A", "C"])] = dict(a=25.0)
    dp.Simulation(state, box, forces=[soft], integrator=dp.dynamics.VelocityVerlet(0.01))


def _bad_unknown_type_in_thermostat():
    box, state, soft = soft_fluid()
    th = dpd_thermostat(types=("A", "W"))
    dp.Simulation(state, box, forces=[soft], integrator=dp.dynamics.PetersOU(0.04, th), seed=1)


def _bad_timestep(cls):
    def build():
        if cls is dp.dynamics.LangevinBAOAB:
            cls(timestep=-0.01, kT=1.0, gamma=1.0)
        else:
            cls(timestep=-0.01, thermostat=dpd_thermostat())
    return build


def _bad_missing_seed(make_integrator):
    def build():
        box, state, soft = soft_fluid()
        dp.Simulation(state, box, forces=[soft], integrator=make_integrator())
    return build


BAD_INPUTS = {
    "negative gamma": (_bad_negative_gamma, r"gamma = -4\.5: must be >= 0"),
    "negative gamma_perp": (_bad_negative_gamma_perp, r"gamma_perp = -1\.0: must be >= 0"),
    "unset soft pair": (_bad_unset_soft_pair, r"SoftRepulsion.*not set.*\('A', 'B'\)"),
    "unset thermostat pair": (_bad_unset_thermostat_pair,
                              r"DPDThermostat.*not set.*\('B', 'B'\)"),
    "soft cut-off > L/2": (_bad_long_soft_cutoff, r"SoftRepulsion.params\[.*r_cut = 2\.6 .*half .*box"),
    "thermostat cut-off > L/2": (_bad_long_thermostat_cutoff, r"DPDThermostat.params\[.*r_cut = 3\.0 .*half .*box"),
    "unknown type in params": (_bad_unknown_type_in_params, r"unknown particle type 'C'"),
    "unknown type in thermostat": (_bad_unknown_type_in_thermostat,
                                   r"unknown particle type 'W'"),
    "negative timestep VV": (_bad_timestep(dp.dynamics.VelocityVerlet),
                             r"VelocityVerlet\.timestep = -0\.01: must be > 0"),
    "negative timestep GW": (_bad_timestep(dp.dynamics.GrootWarren),
                             r"GrootWarren\.timestep = -0\.01: must be > 0"),
    "negative timestep Shardlow": (_bad_timestep(dp.dynamics.Shardlow),
                                   r"Shardlow\.timestep = -0\.01: must be > 0"),
    "negative timestep Peters": (_bad_timestep(dp.dynamics.PetersOU),
                                 r"PetersOU\.timestep = -0\.01: must be > 0"),
    "negative timestep Langevin": (_bad_timestep(dp.dynamics.LangevinBAOAB),
                                   r"LangevinBAOAB\.timestep = -0\.01: must be > 0"),
    "missing seed Shardlow": (_bad_missing_seed(
        lambda: dp.dynamics.Shardlow(0.04, dpd_thermostat())), r"seed is not set"),
    "missing seed VV+thermostat": (_bad_missing_seed(
        lambda: dp.dynamics.VelocityVerlet(0.04, dpd_thermostat())), r"seed is not set"),
    "missing seed Langevin": (_bad_missing_seed(
        lambda: dp.dynamics.LangevinBAOAB(0.04, kT=1.0, gamma=1.0)), r"seed is not set"),
}


@pytest.mark.parametrize("case", list(BAD_INPUTS))
def test_bad_parameters_raise_input_error_naming_the_field(case):
    build, pattern = BAD_INPUTS[case]
    with pytest.raises(InputError, match=pattern):
        build()


def test_failed_construction_leaves_the_state_untouched():
    """The checks run before any kernel: the user's state is not wrapped, sorted or changed."""
    box, state, _ = _two_type_setup()
    state.positions[0] += 7.3                          # outside the box: a rebuild would wrap it
    before = {name: getattr(state, name).copy() for name in state.field_names()}
    soft = dp.forces.SoftRepulsion()
    soft.params[("A", "A")] = dict(a=25.0)
    soft.params[("B", "B")] = dict(a=25.0)
    with pytest.raises(InputError):
        dp.Simulation(state, box, forces=[soft], integrator=dp.dynamics.VelocityVerlet(0.01))
    for name, value in before.items():
        np.testing.assert_array_equal(getattr(state, name), value, err_msg=name)


def test_deterministic_run_needs_no_seed():
    """Positive control for the seed check: velocity Verlet without thermostat is deterministic."""
    box, state, soft = soft_fluid()
    sim = dp.Simulation(state, box, forces=[soft], integrator=dp.dynamics.VelocityVerlet(0.01))
    sim.run(2)
    assert np.isfinite(sim.thermo()["E_total"])
