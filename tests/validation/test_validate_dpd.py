"""Statistical validation of isothermal DPD against LAMMPS figures and exact pair results.

Slow tier: every test is marked ``validate`` and deselected by default (``addopts`` in
pyproject.toml); run with ``pytest -m validate tests/validation`` (add ``-s`` to see the
measured figures, which are also attached to each test with ``record_property``). About
2-3 minutes on 2 cores.

System: the Groot--Warren standard fluid, rho = 3, a = 25, gamma = 4.5 (sigma = 3), kT = 1,
r_c = 1, m = 1, N = 3000 (L = 10), skin 0.4, as in shared/reference/LAMMPS_BASELINE.md.

Error bars: block averages (:func:`helpers.block_average`) over 20 blocks of 5-20 time units
(correlation times of T_kin, T_conf and p are ~0.1 time unit). Checks are at 4 standard
errors (SE). A LAMMPS figure is a measurement too; the baseline gives no error bars, so where
we compare with one we assume its SE equals ours (same N, similar run length) and allow
4 sqrt(2) SE.
"""

import pathlib
import sys

import numpy as np
import pytest

import dissipy as dp
from dissipy.forces.sweep import EXACT_OU, SHARDLOW_S1

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[1]))
from helpers import (block_average, euler_maruyama_pair_variance, pair_mean,  # noqa: E402
                     pair_rate_dt, sweep_isolated_pairs)

pytestmark = pytest.mark.validate

N_SE = 4.0
N_BLOCKS = 20
L_BOX = 10.0
LAMMPS = {  # shared/reference/LAMMPS_BASELINE.md, N = 3000
    "shardlow_pressure": {0.01: 23.648, 0.04: 23.667},
    "shardlow_T_kin": {0.01: 0.9993, 0.04: 1.0078},
    "vv_T_kin": {0.01: 1.0044, 0.02: 1.0095, 0.03: 1.0182, 0.04: 1.0270, 0.05: 1.0402,
                 0.06: 1.0595},
    "vv_pressure_all": {0.01: 23.686, 0.04: 23.838},
}
EOS_FIT = 3.0 * 1.0 + 0.101 * 25.0 * 3.0 ** 2  # Groot-Warren alpha = 0.101 fit: 25.7


def report(record_property, name, value):
    """Attach a measured figure to the test report and print it (visible with ``-s``)."""
    record_property(name, value)
    print(f"[dissipy validation] {name} = {value}")


# ----------------------------------------------------------------------------- fluid runs
def standard_fluid(seed=1):
    box = dp.Box.cubic(L_BOX)
    state = dp.random_state(box, density=3.0, types=["A"], temperature=1.0, seed=seed)
    soft = dp.forces.SoftRepulsion()
    soft.params[("A", "A")] = dict(a=25.0, r_cut=1.0)
    return box, state, soft


def thermostat():
    th = dp.forces.DPDThermostat(kT=1.0, noise="gaussian")
    th.params[("A", "A")] = dict(gamma=4.5, r_cut=1.0)
    return th


def sample(sim, equilibrate_time, sample_time, every_time=0.08):
    """Run ``equilibrate_time``, then record thermo every ``every_time`` for ``sample_time``."""
    dt = sim.integrator.timestep
    sim.run(int(round(equilibrate_time / dt)))
    every = max(1, int(round(every_time / dt)))
    n = int(round(sample_time / (every * dt)))
    keys = ("T_kin", "T_conf", "pressure", "pressure_all")
    out = {k: np.empty(n) for k in keys}
    for m in range(n):
        sim.run(every)
        th = sim.thermo()
        for k in keys:
            out[k][m] = th[k]
    return out


def stats(samples):
    return {k: block_average(v, N_BLOCKS) for k, v in samples.items()}


SHARDLOW_PROTOCOL = [  # (dt, equilibration, sampling) in time units, run one after the other
    (0.04, 5.0, 400.0),
    (0.02, 2.0, 200.0),
    (0.01, 2.0, 200.0),
]


@pytest.fixture(scope="module")
def shardlow_runs():
    """Shardlow S1 at dt = 0.04, 0.02, 0.01: {dt: {key: (mean, SE)}}."""
    box, state, soft = standard_fluid()
    results = {}
    for k, (dt, t_eq, t_sample) in enumerate(SHARDLOW_PROTOCOL):
        sim = dp.Simulation(state, box, forces=[soft],
                            integrator=dp.dynamics.Shardlow(timestep=dt, thermostat=thermostat()),
                            seed=100 + k)
        results[dt] = stats(sample(sim, t_eq, t_sample))
        state = sim.state.copy()
    return results


@pytest.fixture(scope="module")
def verlet_runs():
    """Velocity Verlet at dt = 0.04 (200 time units) and 0.01 (100), Groot-Warren lam = 0.65
    at dt = 0.04 (100): {name: {key: (mean, SE)}}."""
    box, state, soft = standard_fluid(seed=2)
    runs = {}
    for k, (name, dt, t_sample) in enumerate([("vv", 0.04, 200.0), ("vv", 0.01, 100.0),
                                              ("gw", 0.04, 100.0)]):
        if name == "vv":
            integ = dp.dynamics.VelocityVerlet(timestep=dt, thermostat=thermostat())
        else:
            integ = dp.dynamics.GrootWarren(timestep=dt, thermostat=thermostat(), lam=0.65)
        sim = dp.Simulation(state, box, forces=[soft], integrator=integ, seed=200 + k)
        runs[f"{name}{dt}"] = stats(sample(sim, 5.0 if k == 0 else 2.0, t_sample))
        state = sim.state.copy()
    return runs


def test_standard_fluid_pressure(shardlow_runs, record_property):
    """p = 23.67 (LAMMPS 23.667 at dt = 0.04), clearly not the EOS fit's 25.7.

    The pressure is the conservative virial (LAMMPS ``fix shardlow`` reports the same).
    """
    p, se = shardlow_runs[0.04]["pressure"]
    report(record_property, "shardlow_dt0.04_pressure", f"{p:.4f} +- {se:.4f}")
    p01, se01 = shardlow_runs[0.01]["pressure"]
    report(record_property, "shardlow_dt0.01_pressure", f"{p01:.4f} +- {se01:.4f}")
    assert se < 0.02
    assert abs(p - LAMMPS["shardlow_pressure"][0.04]) < N_SE * np.sqrt(2.0) * se
    assert abs(p01 - LAMMPS["shardlow_pressure"][0.01]) < N_SE * np.sqrt(2.0) * se01
    assert EOS_FIT == pytest.approx(25.725)
    assert EOS_FIT - p > 100 * se and p < 24.0


def test_shardlow_kinetic_temperature_within_one_percent(shardlow_runs, record_property):
    """Shardlow S1 at dt = 0.04: |T_kin - 1| < 1 % (LAMMPS 1.0078); at dt = 0.01 LAMMPS 0.9993."""
    for dt in (0.04, 0.02, 0.01):
        t, se = shardlow_runs[dt]["T_kin"]
        report(record_property, f"shardlow_dt{dt}_T_kin", f"{t:.4f} +- {se:.4f}")
    t, se = shardlow_runs[0.04]["T_kin"]
    assert se < 0.0015
    assert abs(t - 1.0) < 0.01
    assert abs(t - LAMMPS["shardlow_T_kin"][0.04]) < N_SE * np.sqrt(2.0) * se
    t01, se01 = shardlow_runs[0.01]["T_kin"]
    assert abs(t01 - 1.0) < 0.01
    assert abs(t01 - LAMMPS["shardlow_T_kin"][0.01]) < N_SE * np.sqrt(2.0) * se01


def test_shardlow_configurational_temperature_converges_as_dt_goes_to_zero(shardlow_runs,
                                                                           record_property):
    """T_conf is biased high at dt = 0.04 (~1.045) and tends to kT = 1 as dt -> 0.

    The estimator itself is exact (checked against a brute-force sum in
    tests/dynamics/test_dpd_physics.py); the bias is the O(dt^2) error of the configurational
    distribution sampled by the Verlet part of the splitting. A weighted least-squares fit
    T_conf(dt) = T0 + c dt^2 must extrapolate to T0 = 1 within 4 SE, the bias must fall
    monotonically (significantly from 0.04 to 0.02), and at dt = 0.01 T_conf must be within
    1 % of kT. The bias at dt = 0.04 is recorded, not bounded.
    """
    dts = np.array([0.04, 0.02, 0.01])
    t = np.array([shardlow_runs[dt]["T_conf"][0] for dt in dts])
    se = np.array([shardlow_runs[dt]["T_conf"][1] for dt in dts])
    for dt, m, s in zip(dts, t, se):
        report(record_property, f"shardlow_dt{dt}_T_conf", f"{m:.4f} +- {s:.4f}")
    design = np.stack([np.ones_like(dts), dts ** 2], axis=1) / se[:, None]
    coef, *_ = np.linalg.lstsq(design, t / se, rcond=None)
    cov = np.linalg.inv(design.T @ design)
    t0, c = coef
    se_t0 = float(np.sqrt(cov[0, 0]))
    chi2 = float((((design @ coef) - t / se) ** 2).sum())
    report(record_property, "shardlow_T_conf_fit", f"T0 = {t0:.4f} +- {se_t0:.4f}, "
           f"c = {c:.2f} (T_conf - 1 ~ c dt^2), chi2 = {chi2:.2f} for 1 dof")
    report(record_property, "shardlow_dt0.04_T_conf_bias", f"{t[0] - 1.0:+.4f}")
    assert abs(t0 - 1.0) < N_SE * se_t0
    assert chi2 < 12.0                                     # the dt^2 law describes the data
    assert t[0] - t[1] > N_SE * np.hypot(se[0], se[1])
    assert t[1] - t[2] > -N_SE * np.hypot(se[1], se[2])
    assert abs(t[2] - 1.0) < 0.01


def test_velocity_verlet_overheats(verlet_runs, shardlow_runs, record_property):
    """Velocity Verlet (DPD force at the half-step velocity) at dt = 0.04 runs hot.

    LAMMPS ``pair dpd`` + ``fix nve`` (the same scheme): T_kin = 1.0270 at dt = 0.04 and
    1.0044 at 0.01; total-virial pressure 23.838 and 23.686. Asserted: T_kin > 1 + 3 SE at
    dt = 0.04 and hotter than Shardlow there; agreement with the LAMMPS figures; Groot and
    Warren's lam = 0.65 runs much closer to kT than lam = 1/2 at dt = 0.04.
    """
    vv = verlet_runs["vv0.04"]
    t, se = vv["T_kin"]
    for dt in (0.04, 0.01):
        run = verlet_runs[f"vv{dt}"]
        report(record_property, f"vv_dt{dt}_T_kin", "{:.4f} +- {:.4f}".format(*run["T_kin"])
               + f" (LAMMPS {LAMMPS['vv_T_kin'][dt]})")
        report(record_property, f"vv_dt{dt}_pressure_all",
               "{:.4f} +- {:.4f}".format(*run["pressure_all"])
               + f" (LAMMPS {LAMMPS['vv_pressure_all'][dt]})")
        report(record_property, f"vv_dt{dt}_T_conf", "{:.4f} +- {:.4f}".format(*run["T_conf"]))
        t_dt, se_dt = run["T_kin"]
        p_all, se_p = run["pressure_all"]
        assert abs(t_dt - LAMMPS["vv_T_kin"][dt]) < N_SE * np.sqrt(2.0) * se_dt
        assert abs(p_all - LAMMPS["vv_pressure_all"][dt]) < N_SE * np.sqrt(2.0) * se_p
    report(record_property, "vv_dt0.04_overheating", f"{t - 1.0:+.4f} ({(t - 1.0) / se:.0f} SE)")
    assert t > 1.0 + 3.0 * se
    t_s, se_s = shardlow_runs[0.04]["T_kin"]
    assert t - t_s > N_SE * np.hypot(se, se_s)
    t_gw, se_gw = verlet_runs["gw0.04"]["T_kin"]
    report(record_property, "gw_lam0.65_dt0.04_T_kin", f"{t_gw:.4f} +- {se_gw:.4f}")
    report(record_property, "gw_lam0.65_dt0.04_T_conf",
           "{:.4f} +- {:.4f}".format(*verlet_runs["gw0.04"]["T_conf"]))
    assert t - t_gw > N_SE * np.hypot(se, se_gw)


# ----------------------------------------------------------------------------- Langevin
def test_langevin_baoab_equipartition_standard_fluid(record_property):
    """BAOAB on the soft fluid (N = 3000, gamma = 4.5): <T_kin> -> kT, O(dt^2) below it.

    BAOAB's kinetic temperature at full steps is known to carry an O(dt^2) deficit (for a
    harmonic mode of frequency omega, exactly kT (1 - omega^2 dt^2 / 4); for this fluid
    <omega^2> = <lap U>/(3 N m) = 40, i.e. c ~ -10, and we measured c = -9.4). Measured at
    dt = 0.04, 0.02, 0.01 (100 time units each); the fit T_kin = T0 + c dt^2 must give
    T0 = kT within 4 SE, and T_kin(0.01) must match 1 + c dt^2 within 4 SE.
    """
    box, state, soft = standard_fluid(seed=3)
    dts = np.array([0.04, 0.02, 0.01])
    t = np.empty(3)
    se = np.empty(3)
    for k, dt in enumerate(dts):
        integ = dp.dynamics.LangevinBAOAB(timestep=dt, kT=1.0, gamma=4.5)
        sim = dp.Simulation(state, box, forces=[soft], integrator=integ, seed=300 + k)
        t[k], se[k] = block_average(sample(sim, 5.0 if k == 0 else 1.0, 100.0, 0.05)["T_kin"],
                                    N_BLOCKS)
        state = sim.state.copy()
        report(record_property, f"baoab_dt{dt}_T_kin", f"{t[k]:.4f} +- {se[k]:.4f}")
    design = np.stack([np.ones_like(dts), dts ** 2], axis=1) / se[:, None]
    coef, *_ = np.linalg.lstsq(design, t / se, rcond=None)
    se_t0 = float(np.sqrt(np.linalg.inv(design.T @ design)[0, 0]))
    report(record_property, "baoab_T_kin_fit", f"T0 = {coef[0]:.4f} +- {se_t0:.4f}, "
           f"c = {coef[1]:.2f}")
    assert abs(coef[0] - 1.0) < N_SE * se_t0
    assert abs(t[2] - 1.0 - coef[1] * dts[2] ** 2) < N_SE * se[2]
    assert abs(t[2] - 1.0) < 0.005


# ---------------------------------------------------------------------- isolated pairs
@pytest.mark.parametrize("scheme", [SHARDLOW_S1, EXACT_OU], ids=["S1", "Peters"])
@pytest.mark.parametrize("gamma_dt", [0.1, 1.0, 10.0])
def test_isolated_pair_equipartition_tight(scheme, gamma_dt, record_property):
    """<mu u^2> = kT and <mu |w|^2> = 2 kT for 20 000 pairs x 400 steps (SE ~ 0.001)."""
    dt = 0.04
    gamma = gamma_dt / dt
    u2, w2, _ = sweep_isolated_pairs(scheme, gamma, dt, 20_000, 400, gamma_perp=0.5 * gamma,
                                     seed=11)
    mean, se = pair_mean(u2)
    mean_w, se_w = pair_mean(w2)
    report(record_property, "pair_u2", f"{mean:.5f} +- {se:.5f}")
    report(record_property, "pair_w2_over_2", f"{mean_w / 2:.5f} +- {se_w / 2:.5f}")
    assert se < 0.003
    assert abs(mean - 1.0) < N_SE * se
    assert abs(mean_w - 2.0) < N_SE * se_w


@pytest.mark.parametrize("a_dt", [0.2, 0.5, 1.0])
def test_euler_maruyama_pair_bias_tight(a_dt, record_property):
    """EM on the pair OU: (kT/mu)/(1 - a dt/2), measured to ~0.1 %; the S1 sweep gives kT/mu."""
    mean, se = euler_maruyama_pair_variance(a_dt, 40_000, 400, seed=13)
    biased = 1.0 / (1.0 - 0.5 * a_dt)
    report(record_property, "em_u2", f"{mean:.5f} +- {se:.5f} (formula {biased:.5f})")
    assert abs(mean - biased) < N_SE * se
    assert abs(mean - 1.0) > 20 * se
    gamma = a_dt / pair_rate_dt(1.0, 0.04)
    u2, _, _ = sweep_isolated_pairs(SHARDLOW_S1, gamma, 0.04, 20_000, 400, seed=14)
    mean_s1, se_s1 = pair_mean(u2)
    report(record_property, "s1_u2", f"{mean_s1:.5f} +- {se_s1:.5f}")
    assert abs(mean_s1 - 1.0) < N_SE * se_s1
