"""Statistical validation of the DPDE integrators (slow tier, ``pytest -m validate``).

Every test is marked ``validate`` and deselected by default; run with
``pytest -m validate tests/validation/test_validate_dpde.py -s`` to see the measured figures
(also attached with ``record_property``). About 1-2 minutes on 2 cores.

Systems:

* isolated pairs with frozen positions (``dpde_reference.isolated_pairs``), whose invariant
  laws are known in closed form (derivation in :mod:`dissipy.forces.dpde_pair`): with ideal
  laws ``s = C ln eps``, both ``eps`` starting at ``a`` and the pair at rest,
  ``t = mu u^2 / (4 a) ~ Beta(1/2, 2C + 1)`` (mechanics along e),
  ``mu |v|^2 / (4 a) ~ Beta(3/2, 2C + 1)`` (with the perpendicular part; ``Beta(1, 2C + 1)``
  with the perpendicular part alone, ``sigma = 0``),
  ``eps_1 / (2 a) ~ Beta(C + 1, C + 1)`` (conduction alone) and
  ``mu u^2 / (4 a) ~ Beta(1/2, 2C + 2)`` (mechanics along e and conduction: only
  ``E = mu u^2 / 2 + eps_1 + eps_2`` is conserved);
* the standard fluid (rho = 3, a = 25, r_c = 1, N = 3000, L = 10), equilibrated by
  isothermal Shardlow DPD at k_BT = 1 and then run with DPDE, sigma = 3, kappa = 1,
  C_v = 10 (``dpde_reference.equilibrated_dpde``), as in shared/reference/LAMMPS_BASELINE.md.

Error bars: for independent pairs, the standard error over pairs; for fluid time series,
block averages over 20 blocks (``helpers.block_average``); checks at 4 standard errors.
The Kolmogorov-Smirnov tests use one independent sample per pair (or per particle of one
frame) and require p > 1e-3.
"""

import pathlib
import sys

import math

import numpy as np
import pytest
from scipy import stats

import dissipy as dp
from dissipy.dynamics import DPDEMetropolis, DPDESER, DPDEShardlow, DPDEVerlet

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[1]))
from dpde_reference import (DPDE_METROPOLIS, DPDE_SSA, equilibrated_dpde,  # noqa: E402
                            isolated_pairs)
from helpers import block_average, drift_rate  # noqa: E402

pytestmark = pytest.mark.validate

N_SE = 4.0
C_V = 10.0
FLUID = dict(n=3000, L=10.0)
LAMMPS_MEETING_T = 1.70            # LAMMPS_BASELINE.md: T_kin and theta meet at ~1.70
LAMMPS_DRIFT = 1.4e-4              # ... energy drift per particle per step at dt = 0.04


def report(record_property, name, value):
    """Attach a measured figure to the test report and print it (visible with ``-s``)."""
    record_property(name, value)
    print(f"[dissipy validation] {name} = {value}")


# ------------------------------------------------------------------------ isolated pairs
PAIR_CASES = {   # name: (isolated_pairs keywords, statistic, Beta parameters)
    "parallel": (dict(sigma=3.0), "u2", (0.5, 2 * 3 + 1)),
    "perpendicular": (dict(sigma=3.0, sigma_perp=2.0), "v2", (1.5, 2 * 3 + 1)),
    "perpendicular_only": (dict(sigma=0.0, sigma_perp=2.0), "v2", (1.0, 2 * 3 + 1)),
    "conduction": (dict(sigma=0.0, kappa=1.0), "eps", (3 + 1, 3 + 1)),
    "both": (dict(sigma=3.0, kappa=1.0), "u2", (0.5, 2 * 3 + 2)),
}
C_PAIR, A_PAIR = 3.0, 2.0     # small C: strongly non-Gaussian laws; a = eps0 (T ~ 2/3)


def _pair_statistic(out, stat):
    if stat == "eps":
        return out["eps"][:, 0::2] / (2 * A_PAIR)             # eps_1 / (eps_1 + eps_2)
    return out[stat] / (4 * A_PAIR)


def _exact_start(case):
    """``init`` for ``isolated_pairs``: draws from the exact invariant law of ``case``."""
    c, a = C_PAIR, A_PAIR

    def init(e, mu, rng):
        n = e.shape[0]
        sign = rng.choice([-1.0, 1.0], n)[:, None]
        if case == "conduction":
            b = rng.beta(c + 1, c + 1, n)
            return np.zeros((n, 3)), 2 * a * b, 2 * a * (1 - b)
        if case == "both":                      # E = 2a: t = mu u^2 / (2E), split the rest
            t = rng.beta(0.5, 2 * c + 2, n)
            u = np.sqrt(4 * a * t / mu)
            rest, b = 2 * a - 0.5 * mu * u ** 2, rng.beta(c + 1, c + 1, n)
            return sign * u[:, None] * e, rest * b, rest * (1 - b)
        if case == "perpendicular":             # |v| and a uniform direction
            t = rng.beta(1.5, 2 * c + 1, n)
            d = rng.standard_normal((n, 3))
            v = d / np.linalg.norm(d, axis=1)[:, None] * np.sqrt(4 * a * t / mu)[:, None]
        elif case == "perpendicular_only":      # |w| and a uniform direction in the plane
            t = rng.beta(1.0, 2 * c + 1, n)
            d = rng.standard_normal((n, 3))
            d -= (d * e).sum(axis=1)[:, None] * e
            v = d / np.linalg.norm(d, axis=1)[:, None] * np.sqrt(4 * a * t / mu)[:, None]
        else:
            t = rng.beta(0.5, 2 * c + 1, n)
            v = sign * np.sqrt(4 * a * t / mu)[:, None] * e
        left = a - 0.25 * mu * (v * v).sum(axis=1)
        return v, left, left.copy()

    return init


@pytest.mark.parametrize("dt", [0.5, 5.0])
@pytest.mark.parametrize("start", ["exact", "rest"])
@pytest.mark.parametrize("case", sorted(PAIR_CASES))
def test_metropolis_samples_the_exact_pair_law_at_large_dt(case, start, dt, record_property):
    # started from the exact law, the law must stay exact at every step (invariance, for any
    # mixing speed); started at rest, it must be reached (after 50 steps; at dt = 5 the
    # conduction MALA move is mostly rejected, so that start is only checked at dt = 0.5)
    if start == "rest" and dt == 5.0 and case in ("conduction", "both"):
        pytest.skip("slow mixing of the conduction move at dt = 5 (invariance checked with "
                    "the exact start)")
    kw, stat, (alpha, beta) = PAIR_CASES[case]
    out = isolated_pairs(DPDE_METROPOLIS, dt, n_pairs=10000, n_steps=150, c_v=C_PAIR,
                         eps0=A_PAIR, seed=17 + (start == "exact"),
                         init=_exact_start(case) if start == "exact"
                         else None, **kw)
    x = _pair_statistic(out, stat)[0 if start == "exact" else 50:]   # (steps, pairs)
    per_pair = x.mean(axis=0)
    mean, se = per_pair.mean(), per_pair.std(ddof=1) / np.sqrt(per_pair.size)
    exact = alpha / (alpha + beta)
    ks = stats.kstest(x[-1], stats.beta(alpha, beta).cdf)
    c = out["counters"]
    rej = c[1] / c[0] if c[0] else float("nan")
    rej_cond = c[4] / c[3] if c[3] else float("nan")
    report(record_property, f"pair_{case}_{start}_dt{dt}_mean_vs_exact_se",
           (round(mean, 5), round(exact, 5), round(se, 5)))
    report(record_property, f"pair_{case}_{start}_dt{dt}_KS_p_rejection_mech_cond",
           (round(ks.pvalue, 4), round(rej, 4), round(rej_cond, 4)))
    assert abs(mean - exact) < N_SE * se
    assert ks.pvalue > 1e-3
    assert np.all(out["eps"] > 0)


def _numerical_law(log_density, n=20001, moment=lambda x: x):
    """CDF on [0, 1] of the density ``exp(log_density(x))`` (trapezoidal quadrature; the
    density must be bounded) and the mean of ``moment(x)``."""
    x = np.linspace(0.0, 1.0, n)
    with np.errstate(divide="ignore"):
        logp = log_density(x)
    p = np.exp(logp - np.max(logp[np.isfinite(logp)]))
    p[~np.isfinite(p)] = 0.0
    cdf = np.concatenate([[0.0], np.cumsum(0.5 * (p[1:] + p[:-1]) * np.diff(x))])
    cdf /= cdf[-1]
    mean = np.trapezoid(moment(x) * p, x) / np.trapezoid(p, x)
    return (lambda q: np.interp(q, x, cdf)), mean


@pytest.mark.parametrize("case", ["conduction", "parallel"])
def test_metropolis_with_a_tabulated_bose_einstein_law_samples_its_invariant_law(
        case, record_property):
    """A Bose-Einstein law (3 modes, 1 rotation: far from the ideal gamma law) tabulated in
    ln eps (GriddedLaw). Isolated pairs, both energies starting at a: with conduction alone
    eps_1 + eps_2 = 2a and x = eps_1 / (2a) has density ~ exp(s(2a x) + s(2a (1 - x)));
    with the mechanics along e alone eps_1 = eps_2 = a (1 - t), t = mu u^2 / (4a), and t has
    density ~ t^(-1/2) exp(2 s(a (1 - t))), i.e. w = sqrt(t) has density ~ exp(2 s(a (1 -
    w^2))) (bounded: integrated in w). Here s is the EXACT closed-form entropy
    (BoseEinsteinLaw.entropy_at_temperature at the exact law's T), integrated numerically:
    the table's accuracy (1e-10) is far below what 10 000 pairs can resolve."""
    exact = dp.statelaws.BoseEinsteinLaw([0.5, 1.0, 2.0], rotational_dof=1.0)
    law = dp.statelaws.GriddedLaw(exact)
    kw = dict(sigma=0.0, kappa=1.0) if case == "conduction" else dict(sigma=3.0)
    out = isolated_pairs(DPDE_METROPOLIS, 0.5, n_pairs=10000, n_steps=150, eps0=A_PAIR,
                         seed=23, law=law, **kw)

    def s(e):
        e = np.asarray(e, dtype=float)
        res = np.full(e.shape, -np.inf)   # outside the law's domain: no density
        lo, hi = (math.exp(y) for y in exact.log_energy_range())
        ok = (e >= lo) & (e <= hi)
        res[ok] = exact.entropy(e[ok])
        return res

    if case == "conduction":
        x = out["eps"][50:, 0::2] / (2 * A_PAIR)
        cdf, mean_exact = _numerical_law(lambda q: s(2 * A_PAIR * q) + s(2 * A_PAIR * (1 - q)))
    else:
        x = out["u2"][50:] / (4 * A_PAIR)
        cdf_w, mean_exact = _numerical_law(lambda w: 2 * s(A_PAIR * (1 - w * w)),
                                           moment=lambda w: w * w)

        def cdf(q):
            return cdf_w(np.sqrt(q))
    per_pair = x.mean(axis=0)
    mean, se = per_pair.mean(), per_pair.std(ddof=1) / np.sqrt(per_pair.size)
    ks = stats.kstest(x[-1], cdf)
    report(record_property, f"be_table_{case}_mean_vs_exact_se_KS_p",
           (round(mean, 5), round(mean_exact, 5), round(se, 5), round(ks.pvalue, 4)))
    assert abs(mean - mean_exact) < N_SE * se
    assert ks.pvalue > 1e-3
    assert np.all(out["eps"] > 0)


def test_shardlow_pair_law_is_biased_at_large_dt(record_property):
    # C = 10, a = 10 (no move comes near eps = 0): exact <mu u^2> = 2a/(2C + 3/2); the
    # unmetropolized S1 step at frozen friction drifts away from it as dt grows
    exact = 2 * 10.0 / (2 * 10.0 + 1.5)
    bias = {}
    for scheme in (DPDE_SSA, DPDE_METROPOLIS):
        for dt in (0.1, 0.5, 2.0):
            out = isolated_pairs(scheme, dt, n_pairs=10000, n_steps=150, c_v=10.0, eps0=10.0,
                                 sigma=3.0, seed=5)
            per_pair = out["u2"][50:].mean(axis=0)
            se = per_pair.std(ddof=1) / np.sqrt(per_pair.size)
            bias[(scheme, dt)] = ((per_pair.mean() - exact) / exact, se / exact)
    report(record_property, "pair_relative_bias_ssa",
           {dt: tuple(round(x, 5) for x in bias[(DPDE_SSA, dt)]) for dt in (0.1, 0.5, 2.0)})
    report(record_property, "pair_relative_bias_metropolis",
           {dt: tuple(round(x, 5) for x in bias[(DPDE_METROPOLIS, dt)]) for dt in (0.1, 0.5, 2.0)})
    for dt in (0.1, 0.5, 2.0):
        b, se = bias[(DPDE_METROPOLIS, dt)]
        assert abs(b) < N_SE * se
    b01, b05, b2 = (bias[(DPDE_SSA, dt)][0] for dt in (0.1, 0.5, 2.0))
    assert b05 > 10 * bias[(DPDE_SSA, 0.5)][1]
    assert 0 < b01 < b05 < b2


# --------------------------------------------------------------------------- the fluid
def _series(sim, steps, every, keys):
    rows = []
    for _ in range(steps // every):
        sim.run(every)
        th = sim.thermo()
        rows.append([sim.time] + [th[k] for k in keys])
    return np.array(rows)


@pytest.mark.parametrize("name", ["metropolis", "shardlow"])
def test_equilibrium_internal_energies_follow_gamma(name, record_property):
    # dt = 0.01: the Verlet discretisation bias of T_kin (~1 % at dt = 0.04 for Shardlow DPD,
    # LAMMPS_BASELINE.md) is ~16x smaller, below the statistical error
    cls = {"metropolis": DPDEMetropolis, "shardlow": DPDEShardlow}[name]
    sim = equilibrated_dpde(cls, T_int=1.0, int_seed=3, dt=0.01, **FLUID)
    keys = ("T_kin", "T_int", "T_int_mean", "E_int")
    r = _series(sim, 2000, 8, keys)[25:]                   # 20 time units, 2 dropped
    t_kin, t_int, t_mean = (block_average(r[:, k], 20) for k in (1, 2, 3))
    diff = block_average(r[:, 1] - r[:, 2], 20)
    ratio = block_average(r[:, 3] / r[:, 2], 20)
    e_per_t = block_average(r[:, 4] / (sim.state.n * r[:, 2]), 20)   # <eps>/T_int: C + 1
    eps = sim.state.internal_energy
    t_now = 1.0 / np.mean(C_V / eps)
    ks = stats.kstest(eps / t_now, stats.gamma(C_V + 1).cdf)
    report(record_property, f"{name}_T_kin_T_int_T_int_mean", (t_kin, t_int, t_mean))
    report(record_property, f"{name}_T_kin_minus_T_int", diff)
    report(record_property, f"{name}_T_int_mean_over_T_int", ratio)
    report(record_property, f"{name}_mean_eps_over_T_int", e_per_t)
    report(record_property, f"{name}_KS_p_eps_over_T_vs_Gamma(C+1)", ks.pvalue)
    assert abs(diff[0]) < N_SE * diff[1]
    assert abs(ratio[0] - (1 + 1 / C_V)) < N_SE * ratio[1] + 2e-4
    assert abs(e_per_t[0] - (C_V + 1)) < N_SE * e_per_t[1] + 2e-3
    assert np.var(eps / t_now) == pytest.approx(C_V + 1, rel=0.1)   # 3000 values: 3 % SE
    assert ks.pvalue > 1e-3


@pytest.mark.parametrize("name, projection", [("metropolis", True), ("shardlow", False)])
def test_two_temperature_relaxation_meets_at_the_predicted_temperature(name, projection,
                                                                        record_property):
    # LAMMPS protocol: T_kin ~ 1, every theta_i = 2 (C_v = 10, kappa = 1, dt = 0.04). Once
    # relaxed, <KE> = 3 (N - 1) T / 2 and <sum eps> = N (C + 1) T (Gamma law), so energy
    # conservation predicts T = (E - <U>) / (3 (N - 1) / 2 + N (C + 1)). With the projection
    # E = E_0 exactly; without it E drifts by the Verlet heating and the prediction uses the
    # window's mean E. Measured time scales (N = 3000): T_kin and T_int cross after ~3 time
    # units, but the spread of the eps_i (all equal at the start) takes ~30 time units to
    # reach the Gamma law (T_int_mean / T_int: 1.07 at t = 6, 1.09 at 12, 1.097 at 30), and
    # until then T_int sits ~1 % above the prediction; so the window is t in [30, 50].
    # T_kin carries the Verlet bias of dt = 0.04 (~ +0.5-1 %, cf. Shardlow DPD T_kin = 1.0078).
    cls = {"metropolis": DPDEMetropolis, "shardlow": DPDEShardlow}[name]
    sim = equilibrated_dpde(cls, T_int=2.0, int_seed=None, dt=0.04, projection=projection,
                            **FLUID)
    n = sim.state.n
    e0 = sim.integrator.energy_reference
    r = _series(sim, 1250, 2, ("T_kin", "T_int", "T_int_mean", "E_pot", "E_total"))
    late = r[r[:, 0] >= 30.0]
    t_kin, t_int = block_average(late[:, 1], 10), block_average(late[:, 2], 10)
    u_pot, e_mean = late[:, 4].mean(), late[:, 5].mean()
    dof = 1.5 * (n - 1) + n * (C_V + 1)
    predicted_e0, predicted = (e0 - u_pot) / dof, (e_mean - u_pot) / dof
    crossing = r[np.argmax(r[:, 1] >= r[:, 2]), 0]
    ratio = float((late[:, 3] / late[:, 2]).mean())
    report(record_property, f"{name}_meeting_T_kin_T_int_t30_50", (t_kin, t_int))
    report(record_property, f"{name}_predicted_from_E0_and_from_mean_E",
           (predicted_e0, predicted))
    report(record_property, f"{name}_first_crossing_time", crossing)
    report(record_property, f"{name}_T_int_mean_over_T_int_t30_50", ratio)
    assert abs(t_int[0] - predicted) < N_SE * t_int[1] + 0.004 * predicted
    assert abs(t_kin[0] - predicted) < N_SE * t_kin[1] + 0.012 * predicted
    if projection:
        assert predicted == pytest.approx(predicted_e0, rel=1e-12)
    else:
        assert abs(predicted_e0 - predicted) < 0.015     # the Verlet drift over 50 units
    assert abs(t_int[0] - LAMMPS_MEETING_T) < 0.03
    assert 1.0 < crossing < 8.0                        # LAMMPS: within 3-5 time units
    assert ratio == pytest.approx(1 + 1 / C_V, abs=0.006)


def test_energy_drift_per_step_of_each_scheme(record_property):
    # in equilibrium at T = 1.7, the state LAMMPS' figure refers to (the relaxed
    # two-temperature run, E/N ~ 26), over 10 time units; kinetic and internal degrees of
    # freedom start in equilibrium at that temperature
    drift = {}
    for name, cls in (("shardlow", DPDEShardlow), ("metropolis", DPDEMetropolis),
                      ("ser", DPDESER), ("verlet", DPDEVerlet)):
        sim = equilibrated_dpde(cls, T_ext=1.7, T_int=1.7, int_seed=3, dt=0.04, **FLUID)
        n, e0 = sim.state.n, sim.integrator.energy_reference
        r = _series(sim, 250, 1, ("E_total", "rejection_rate"))
        rate, se = drift_rate(r[:, 0], r[:, 1], 10)
        drift[name] = (rate * 0.04 / n, se * 0.04 / n, rate * 0.04 / e0)
        report(record_property, f"{name}_drift_per_particle_step_se_relative_E/N",
               tuple(float(f"{x:.3g}") for x in drift[name]) + (round(e0 / n, 2),))
        if name == "metropolis":
            report(record_property, "metropolis_rejection_rate_dt0.04", r[-1, 2])
    for name in ("shardlow", "metropolis", "ser"):
        assert 0 < drift[name][0] < 3 * LAMMPS_DRIFT      # Verlet heating, as LAMMPS
    assert drift["verlet"][0] > 10 * drift["shardlow"][0]  # fix dpd/energy runs away
    # with the projection the total energy is held exactly and the absorbed energy is
    # minus the Verlet heating
    sim = equilibrated_dpde(DPDEShardlow, T_ext=1.7, T_int=1.7, int_seed=3, dt=0.04,
                            projection=True, **FLUID)
    r = _series(sim, 250, 1, ("E_drift", "E_projection_sum"))
    absorbed = r[-1, 2] / (sim.state.n * 250)
    report(record_property, "shardlow_projection_absorbed_per_particle_step", absorbed)
    assert np.abs(r[:, 1]).max() < 1e-12
    # the projected run is another trajectory of the same length and system: its heating
    # rate has about the standard error of the unprojected one, so the two agree within
    # 3 combined standard errors, sqrt(2) se
    assert abs(absorbed + drift["shardlow"][0]) < 3.0 * math.sqrt(2.0) * drift["shardlow"][1]


def test_metropolis_keeps_internal_energies_positive_from_near_zero(record_property):
    # every eps_i = 0.05 (theta = 0.005) in a fluid at T_kin = 1: the first moves heat the
    # internal degrees of freedom violently
    sim = equilibrated_dpde(DPDEMetropolis, T_int=0.005, int_seed=None, dt=0.04, **FLUID)
    lowest, drift = [], []
    for _ in range(100):
        sim.run(1)
        lowest.append(sim.state.internal_energy.min())
        drift.append(sim.thermo()["E_drift"])
    th = sim.thermo()
    assert abs(drift[-1] - drift[20]) < 5e-4
    report(record_property, "near_zero_lowest_eps", min(lowest))
    report(record_property, "near_zero_negative_moves_rejected_rate",
           (th["negative_moves"], th["rejected"], th["rejection_rate_mech"],
            th["rejection_rate_cond"]))
    assert min(lowest) > 0
    assert th["negative_moves"] > 0
    # the pair moves conserve energy exactly; the quench of the first ~10 steps (T_kin 1 ->
    # 0.2) costs the splitting ~0.4 % of E, after which E stays put
    assert abs(th["E_drift"]) < 1e-2
    bad = equilibrated_dpde(DPDEShardlow, T_int=0.005, int_seed=None, dt=0.04, **FLUID)
    with pytest.raises(dp.SimulationError, match="Metropolized"):
        bad.run(100)


def test_metropolis_rejection_rate_grows_with_dt(record_property):
    rates = {}
    for dt in (0.01, 0.04, 0.08):
        sim = equilibrated_dpde(DPDEMetropolis, T_int=1.0, int_seed=3, dt=dt, **FLUID)
        sim.run(int(round(2.0 / dt)))
        th = sim.thermo()
        rates[dt] = (th["rejection_rate_mech"], th["rejection_rate_cond"])
    report(record_property, "metropolis_rejection_rates_mech_cond", rates)
    assert rates[0.01][0] < rates[0.04][0] < rates[0.08][0]
    assert rates[0.04][0] < 1e-3
