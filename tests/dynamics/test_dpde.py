"""DPDE integrators: kernels against NumPy references, conservation, invalid states, physics.

Tiers (fast; the slow statistical checks are in tests/validation/test_validate_dpde.py):

* the compiled sweeps (``DPDE_SSA``, ``DPDE_METROPOLIS``), the SER step and the DPDE force
  loop against the sequential NumPy references of ``tests/dpde_reference.py`` on a
  300-particle two-species fluid (perpendicular part, exponent, conduction on);
* conservation: the fluctuation/dissipation part alone conserves ``KE + sum eps`` (relative
  1e-12) and the momentum (round-off) for the Shardlow-like, Metropolized and SER schemes;
* invalid states: a would-be-negative internal energy stops the unmetropolized schemes with
  a SimulationError that names the remedy; the Metropolized scheme rejects, counts and goes
  on without ever producing eps <= 0;
* short physics: Metropolized isolated pairs sample the exact law at large dt where the
  Shardlow-like scheme is biased; T_int (harmonic) against T_kin; a two-temperature
  relaxation meets at the temperature that energy conservation predicts;
* plumbing: thermo columns, projection, builders, checkpoints, reproducibility.
"""

import pathlib
import sys

import numpy as np
import pytest

import dissipy as dp
from dissipy.analysis.thermo import internal_temperatures
from dissipy.dynamics import DPDEMetropolis, DPDESER, DPDEShardlow, DPDEVerlet
from dissipy.forces.driver import pair_forces_dpde, row_order
from dissipy.forces.ser import ser_step
from dissipy.statelaws import IdealLaw, StateLaws

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[1]))
from dpde_reference import (DPDE_METROPOLIS, DPDE_SSA, SEED, dpde_fluid,  # noqa: E402
                            dpde_thermostat, equilibrated_dpde, ideal_laws, isolated_pairs,
                            reference_dpde_forces, reference_ser, reference_sweep,
                            run_kernel_sweep, snapshot)

SCHEMES = {"shardlow": DPDEShardlow, "metropolis": DPDEMetropolis, "ser": DPDESER,
           "verlet": DPDEVerlet}
SWEEP_CASES = {
    "plain": dict(),
    "perp_exponent": dict(sigma_perp=1.5, exponent=0.5),
}


# ----------------------------------------------------------------- kernels vs references
@pytest.mark.parametrize("scheme", [DPDE_SSA, DPDE_METROPOLIS], ids=["ssa", "metropolis"])
@pytest.mark.parametrize("case", sorted(SWEEP_CASES))
@pytest.mark.parametrize("dt", [0.04, 1.0])
def test_sweep_equals_sequential_numpy_reference(scheme, case, dt):
    cls = DPDEShardlow if scheme == DPDE_SSA else DPDEMetropolis
    sim = dpde_fluid(cls, two_types=True, **SWEEP_CASES[case])
    snap = snapshot(sim)
    th, laws = sim.integrator.thermostat, sim.integrator.laws
    vel, eps, counters = run_kernel_sweep(snap, sim.box, th, laws, dt, scheme, step=3)
    vel_ref, eps_ref, counts = reference_sweep(snap, sim.box, th, laws, dt, scheme, step=3)
    np.testing.assert_allclose(vel, vel_ref, rtol=0, atol=1e-12)
    np.testing.assert_allclose(eps, eps_ref, rtol=1e-13, atol=1e-12)
    assert list(counters[:6]) == [counts[k] for k in ("mech", "mech_rej", "mech_neg", "cond",
                                                       "cond_rej", "cond_neg")]
    assert counts["mech"] > 1000 and np.abs(vel - snap["vel"]).max() > 1e-2
    if scheme == DPDE_METROPOLIS and dt == 1.0:
        assert counts["mech_rej"] > 0 and counts["cond_rej"] > 0  # the test is exercised


@pytest.mark.parametrize("case", sorted(SWEEP_CASES))
def test_ser_step_equals_numpy_reference(case):
    sim = dpde_fluid(DPDESER, two_types=True, **SWEEP_CASES[case])
    snap = snapshot(sim)
    th, laws = sim.integrator.thermostat, sim.integrator.laws
    vel, eps, counters = _ser_kernel(snap, sim, th, laws, 0.04, step=3)
    vel_ref, eps_ref = reference_ser(snap, sim.box, th, laws, 0.04, step=3)
    np.testing.assert_allclose(vel, vel_ref, rtol=0, atol=1e-13)
    np.testing.assert_allclose(eps, eps_ref, rtol=1e-13, atol=1e-12)


@pytest.mark.parametrize("case", sorted(SWEEP_CASES))
def test_dpde_force_loop_equals_numpy_reference(case):
    sim = dpde_fluid(DPDEVerlet, two_types=True, **SWEEP_CASES[case])
    snap = snapshot(sim)
    it = sim.integrator
    n = len(snap["eps"])
    f, rate, virial = np.zeros((n, 3)), np.zeros(n), np.zeros((2, 6))
    pair_forces_dpde(snap["pos"], snap["vel"], 1 / snap["masses"], snap["typeid"], snap["tags"],
                     sim.box.L, sim.box.periodic_array, snap["nbr"], snap["count"], sim.cut_sq,
                     sim.styles, sim.pair_params, sim.tables, it.params, snap["eps"],
                     it.law_kind, it.law_row, it.law_table, 0.04, SEED, 3, True, f, virial,
                     rate, it.counters, row_order(n))
    f_ref, rate_ref = reference_dpde_forces(snap, sim.box, it.thermostat, it.laws, 0.04, 3,
                                            soft_a=25.0)
    np.testing.assert_allclose(f, f_ref, rtol=0, atol=1e-11)
    np.testing.assert_allclose(rate, rate_ref, rtol=0, atol=1e-11)
    np.testing.assert_allclose(f.sum(axis=0), 0.0, atol=1e-11)   # momentum
    assert rate.sum() != 0.0


def _ser_kernel(snap, sim, th, laws, dt, step):
    names = snap["names"]
    kind, row, table = laws.compile(names)
    vel, eps = snap["vel"].copy(), snap["eps"].copy()
    n = len(eps)
    counters = sim.integrator.counters.copy()
    ser_step(snap["pos"], vel, 1 / snap["masses"], snap["typeid"], snap["tags"], sim.box.L,
             sim.box.periodic_array, snap["nbr"], snap["count"], th.compile(names), eps, kind,
             row, table, dt, SEED, step, th.gaussian, np.empty(n), np.empty((n, 3)),
             np.empty(n), counters, row_order(n))
    return vel, eps, counters


# ------------------------------------------------------------------------- conservation
def _fd_energy(sim):
    return sim.state.kinetic_energy() + float(sim.state.internal_energy.sum())


@pytest.mark.parametrize("name", ["shardlow", "metropolis", "ser"])
@pytest.mark.parametrize("case", sorted(SWEEP_CASES))
def test_fluctuation_dissipation_alone_conserves_energy_and_momentum(name, case):
    # no conservative force: the Verlet part is a free drift, which keeps KE; every change of
    # KE + sum eps would come from the pair moves
    # (dt = 0.05: SER is explicit in the friction, unstable at dt ~ 0.2 for these sigma)
    sim = dpde_fluid(SCHEMES[name], two_types=True, with_forces=False, dt=0.05,
                     **SWEEP_CASES[case])
    e0, p0 = _fd_energy(sim), sim.state.total_momentum()
    ke0, scale = sim.state.kinetic_energy(), np.abs(sim.state.masses[:, None]
                                                    * sim.state.velocities).sum()
    sim.run(5)
    assert _fd_energy(sim) == pytest.approx(e0, rel=1e-12)
    np.testing.assert_allclose(sim.state.total_momentum(), p0, rtol=0, atol=1e-13 * scale)
    assert abs(sim.state.kinetic_energy() - ke0) > 1e-3 * ke0        # energy was exchanged
    assert sim.thermo()["E_drift"] == pytest.approx(0.0, abs=1e-12)


def test_ser_reinjection_equals_minus_the_kinetic_energy_change():
    sim = dpde_fluid(DPDESER, two_types=True, sigma_perp=1.0)
    snap = snapshot(sim)
    th, laws = sim.integrator.thermostat, sim.integrator.laws
    vel, eps, _ = _ser_kernel(snap, sim, th, laws, 0.5, step=1)
    m = snap["masses"]
    dke = 0.5 * (m * (vel ** 2).sum(1)).sum() - 0.5 * (m * (snap["vel"] ** 2).sum(1)).sum()
    deps = eps.sum() - snap["eps"].sum()
    assert abs(dke) > 1.0
    assert deps == pytest.approx(-dke, rel=1e-12)


@pytest.mark.parametrize("name", ["shardlow", "metropolis", "ser"])
def test_total_energy_changes_by_the_verlet_error_only(name):
    # over a fixed time the Verlet energy error is O(dt^2): it shrinks ~4x when dt is halved
    # (measured: 2.2e-4 at dt = 0.02, 5.6e-5 at 0.01 after 0.2 time units from a lattice)
    drifts = []
    for dt in (0.02, 0.01):
        sim = _lattice_dpde(SCHEMES[name], dt)
        sim.run(int(round(0.2 / dt)))
        drifts.append(abs(sim.thermo()["E_drift"]))
    assert drifts[0] < 5e-4
    assert drifts[1] < drifts[0] / 2.5


def _lattice_dpde(cls, dt, projection=False, T_int=1.0, seed=5, **kw):
    box = dp.Box.cubic(5.0)
    state = dp.lattice_state(box, 5, "sc", temperature=1.0, seed=seed)
    state.positions += np.random.default_rng(seed).uniform(-0.05, 0.05, state.positions.shape)
    laws = ideal_laws(10.0)
    dp.set_internal_temperature(state, laws, T_int, seed=seed)
    soft = dp.forces.SoftRepulsion()
    soft.params[("A", "A")] = dict(a=25.0, r_cut=1.0)
    th = dpde_thermostat(**kw)
    return dp.Simulation(state, box, forces=[soft], integrator=cls(dt, th, laws, projection),
                         seed=SEED)


@pytest.mark.parametrize("name", sorted(SCHEMES))
def test_projection_restores_the_total_energy_exactly(name):
    sim = _lattice_dpde(SCHEMES[name], 0.04, projection=True)
    e0 = sim.integrator.energy_reference
    total = 0.0
    for _ in range(5):
        sim.run(1)
        th = sim.thermo()
        assert th["E_total"] == pytest.approx(e0, rel=1e-13)
        assert abs(th["E_drift"]) < 1e-13
        total += th["E_projection"]
    assert th["E_projection_sum"] == pytest.approx(total, rel=1e-12)
    assert total != 0.0


def test_projection_is_refused_when_internal_energies_would_become_negative():
    sim = _lattice_dpde(DPDEShardlow, 0.04, projection=True)
    sim.integrator.energy_reference = 0.0      # would need sum eps = -(E_kin + E_pot)
    with pytest.raises(dp.SimulationError, match="projection refused"):
        sim.run(1)


# ----------------------------------------------------------------------- invalid states
def _near_zero(cls, **kw):
    """Internal energies near zero (T_int = 0.005, C_v = 1, so eps ~ 0.01) and a hot fluid."""
    return dpde_fluid(cls, c_v=1.0, T_int=0.005, T_ext=1.0, kappa=1.0, dt=0.04, **kw)


@pytest.mark.parametrize("name", ["shardlow", "ser", "verlet"])
def test_unmetropolized_schemes_stop_on_a_negative_internal_energy(name):
    sim = _near_zero(SCHEMES[name])
    with pytest.raises(dp.SimulationError) as info:
        sim.run(20)
    msg = str(info.value)
    assert "Metropolized" in msg and "smaller timestep" in msg and "step" in msg
    if name == "shardlow":  # the offending move was not applied: the state stays valid
        assert np.all(sim.state.internal_energy > 0)


def test_metropolized_scheme_rejects_and_counts_instead_of_stopping():
    sim = _near_zero(DPDEMetropolis)
    for _ in range(20):
        sim.run(1)
        assert np.all(sim.state.internal_energy > 0)
    th = sim.thermo()
    assert th["negative_moves"] > 0 and th["rejected"] >= th["negative_moves"]
    assert 0 < th["rejection_rate"] < 1
    assert np.isfinite(th["T_int"])


# ---------------------------------------------------------------------------- physics
def test_metropolis_samples_the_exact_isolated_pair_law_at_large_dt():
    # ideal laws C = 10, both eps start at a = 10 with u = 0: t = mu u^2/(4 a) follows
    # Beta(1/2, 2C + 1), <mu u^2> = 2 a / (2 C + 3/2) (dissipy.forces.dpde_pair docstring)
    exact = 2 * 10.0 / (2 * 10.0 + 1.5)
    res = {}
    for scheme in (DPDE_METROPOLIS, DPDE_SSA):
        out = isolated_pairs(scheme, dt=0.5, n_pairs=4000, n_steps=60, c_v=10.0, eps0=10.0)
        per_pair = out["u2"][20:].mean(axis=0)     # pairs are independent
        res[scheme] = (per_pair.mean(), per_pair.std(ddof=1) / np.sqrt(per_pair.size))
    mean, se = res[DPDE_METROPOLIS]
    assert abs(mean - exact) < 4 * se
    mean_ssa, se_ssa = res[DPDE_SSA]
    assert mean_ssa - exact > 10 * se_ssa          # the unmetropolized scheme is biased


def test_internal_temperatures_of_an_equilibrated_fluid():
    # Gamma(C + 1, T) internal energies: harmonic mean of T_i = T_kin, arithmetic
    # (1 + 1/C) T; N = 375, 12 time units: loose tolerances (fast tier)
    sim = equilibrated_dpde(DPDEShardlow, T_int=1.0, int_seed=2)
    sim.run(50)
    rows = []
    for _ in range(250):
        sim.run(1)
        th = sim.thermo()
        rows.append((th["T_kin"], th["T_int"], th["T_int_mean"]))
    t_kin, t_int, t_mean = np.mean(rows, axis=0)
    assert t_int == pytest.approx(t_kin, rel=0.05)
    assert t_mean / t_int == pytest.approx(1.1, rel=0.01)
    np.testing.assert_allclose(internal_temperatures(sim), sim.state.internal_energy / 10.0,
                               rtol=1e-14)


def test_two_temperature_relaxation_meets_where_energy_conservation_predicts():
    # T_kin = 1, T_i = 2 exactly (C_v = 10); E = KE + U + sum eps conserved, and at the end
    # <KE> = 3 (N - 1) T / 2, <sum eps> = N (C + 1) T: T = (E_0 - <U>) / (3(N-1)/2 + N(C+1)).
    # The projection removes the Verlet drift (5e-6 of E per step at dt = 0.04, as LAMMPS)
    # so that E_0 holds exactly; the validation tier runs without it.
    sim = equilibrated_dpde(DPDEMetropolis, T_int=2.0, int_seed=None, sigma=3.0, kappa=1.0,
                            projection=True)
    n = sim.state.n
    e0 = sim.integrator.energy_reference
    sim.run(100)
    rows = []
    for _ in range(100):
        sim.run(2)
        th = sim.thermo()
        rows.append((th["T_kin"], th["T_int"], th["E_pot"], th["E_total"]))
    t_kin, t_int, u_pot, e_end = np.mean(rows, axis=0)
    predicted = (e0 - u_pot) / (1.5 * (n - 1) + n * 11.0)
    assert e_end == pytest.approx(e0, rel=1e-12)
    # rel 0.05: across seeds and pair orders <T_kin>/predicted spans 1.01-1.043 here (the
    # colour-ordered sweep of this realization gives 1.0425; the old row order 1.028)
    assert t_kin == pytest.approx(predicted, rel=0.05)
    assert t_int == pytest.approx(predicted, rel=0.03)
    assert 1.3 < predicted < 2.0


# --------------------------------------------------------------------- thermo, builders
def test_thermo_reports_the_dpde_columns():
    sim = dpde_fluid(DPDEMetropolis, projection=True)
    th = sim.thermo()
    for key in ("T_int", "T_int_mean", "E_int", "E_drift", "rejected", "negative_moves",
                "rejection_rate", "rejection_rate_mech", "rejection_rate_cond", "E_projection",
                "E_projection_sum"):
        assert key in th, key
    assert th["E_total"] == pytest.approx(th["E_pot"] + th["E_kin"] + th["E_int"], rel=1e-14)
    assert th["E_int"] == pytest.approx(sim.state.internal_energy.sum())
    assert th["E_drift"] == 0.0 and th["rejected"] == 0 and np.isnan(th["rejection_rate"])
    b = 10.0 / sim.state.internal_energy
    assert th["T_int"] == pytest.approx(1 / b.mean(), rel=1e-13)
    assert th["T_int_mean"] == pytest.approx((1 / b).mean(), rel=1e-13)
    sim.run(3)
    th = sim.thermo()
    assert th["rejection_rate_mech"] == pytest.approx(sim.integrator.rejection_rate)
    plain = dpde_fluid(DPDEShardlow).thermo()
    assert "E_projection" not in plain and plain["rejected"] == 0


def test_dpd_thermo_has_no_dpde_columns():
    box = dp.Box.cubic(5.0)
    state = dp.random_state(box, n=100, seed=1)
    th = dp.forces.DPDThermostat()
    th.params[("A", "A")] = dict(gamma=4.5)
    sim = dp.Simulation(state, box, integrator=dp.dynamics.Shardlow(0.04, th), seed=1)
    assert "T_int" not in sim.thermo()


def test_set_internal_temperature_deterministic_and_canonical():
    box = dp.Box.cubic(5.0)
    laws = StateLaws({"A": IdealLaw(10.0), "B": IdealLaw(3.0)})
    state = dp.random_state(box, n=20000, types=["A", "B"], seed=3)
    eps = dp.set_internal_temperature(state, laws, {"A": 2.0, "B": 0.5})
    a, b = state.typeid == 0, state.typeid == 1
    np.testing.assert_allclose(eps[a], 20.0)
    np.testing.assert_allclose(eps[b], 1.5)
    eps = dp.set_internal_temperature(state, laws, 2.0, seed=4)
    for sel, c in ((a, 10.0), (b, 3.0)):    # Gamma(C + 1, T): mean (C + 1) T, var (C + 1) T^2
        x = eps[sel]
        assert x.mean() == pytest.approx((c + 1) * 2.0, abs=4 * np.sqrt((c + 1) * 4 / x.size))
        assert x.var() == pytest.approx((c + 1) * 4.0, rel=0.06)
    # draws follow the tags, not the rows
    perm = np.random.default_rng(0).permutation(state.n)
    state2 = dp.State(state.positions[perm], state.velocities[perm], state.masses[perm],
                      state.typeid[perm], state.type_names, tags=state.tags[perm])
    eps2 = dp.set_internal_temperature(state2, laws, 2.0, seed=4)
    np.testing.assert_array_equal(eps2, eps[perm])


def test_set_internal_temperature_generic_law_sampler_matches_gamma():
    # the grid sampler used for non-ideal laws, tried on the ideal law
    from dissipy.state.builders import _canonical_draws

    law = IdealLaw(4.0)
    x = _canonical_draws(law, 1.5, np.random.default_rng(1).random(40000))
    assert x.mean() == pytest.approx(5 * 1.5, rel=0.01)
    assert x.var() == pytest.approx(5 * 1.5 ** 2, rel=0.04)


@pytest.mark.parametrize("kw, match", [
    (dict(temperature=-1.0), "must be > 0"),
    (dict(temperature={"A": 1.0}), "one value per type"),
])
def test_set_internal_temperature_rejects_bad_input(kw, match):
    box = dp.Box.cubic(5.0)
    state = dp.random_state(box, n=10, types=["A", "B"], seed=3)
    laws = StateLaws({"A": IdealLaw(1.0), "B": IdealLaw(1.0)})
    with pytest.raises(dp.InputError, match=match):
        dp.set_internal_temperature(state, laws, **kw)
    with pytest.raises(dp.InputError, match="no law"):
        dp.set_internal_temperature(state, StateLaws({"A": IdealLaw(1.0)}), 1.0)


# ---------------------------------------------------------------------- validation
def _sim_with(state, integrator, forces=()):
    return dp.Simulation(state, dp.Box.cubic(5.0), forces=list(forces), integrator=integrator,
                         seed=1)


def test_constructor_errors_name_the_fix():
    box = dp.Box.cubic(5.0)
    laws = ideal_laws()
    th = dpde_thermostat()
    state = dp.random_state(box, n=50, seed=1)
    with pytest.raises(dp.InputError, match="set_internal_temperature"):
        _sim_with(state, DPDEShardlow(0.04, th, laws))
    state.internal_energy = np.full(50, 1.0)
    state.internal_energy[7] = -0.5
    with pytest.raises(dp.InputError, match="outside the domain"):
        _sim_with(state, DPDEShardlow(0.04, th, laws))
    state.internal_energy[7] = 1.0
    with pytest.raises(dp.InputError, match="unknown particle types|no law"):
        _sim_with(state, DPDEShardlow(0.04, th, StateLaws({"B": IdealLaw(1.0)})))
    with pytest.raises(dp.InputError, match="Gaussian noise"):
        DPDEMetropolis(0.04, dpde_thermostat(noise="uniform"), laws)
    with pytest.raises(dp.InputError, match="DPDEThermostat"):
        DPDEShardlow(0.04, dp.forces.DPDThermostat(), laws)
    with pytest.raises(dp.InputError, match="StateLaws"):
        DPDEShardlow(0.04, th, {"A": IdealLaw(1.0)})
    with pytest.raises(dp.InputError, match="timestep"):
        DPDESER(0.0, th, laws)
    th_b = dp.forces.DPDEThermostat(types=["B"])
    th_b.params[("A", "A")] = dict(sigma=3.0)
    with pytest.raises(dp.InputError, match="unknown particle type 'B'"):
        _sim_with(state, DPDEShardlow(0.04, th_b, laws))
    # valid: the cut-off comes from the DPDE parameters (no conservative force)
    th2 = dp.forces.DPDEThermostat()
    th2.params[("A", "A")] = dict(sigma=3.0, r_cut=1.3)
    sim = _sim_with(state, DPDEShardlow(0.04, th2, laws))
    assert sim.r_cut == 1.3


def test_registry_flags_and_plain_data():
    for name, cls in (("dpde_shardlow", DPDEShardlow), ("dpde_metropolis", DPDEMetropolis),
                      ("dpde_ser", DPDESER), ("dpde_verlet", DPDEVerlet)):
        assert dp.dynamics.INTEGRATORS[name] is cls
        integ = cls(0.04, dpde_thermostat(), ideal_laws(), projection=True)
        assert integ.stochastic and integ.conserves_momentum
        d = integ.to_dict()
        assert d["integrator"] == name and d["projection"] is True
        assert d["laws"] == {"A": {"law": "ideal", "heat_capacity": 10.0}}
        assert d["thermostat"]["params"]["A-A"]["sigma"] == 3.0


# ----------------------------------------------------------------- checkpoints, order
@pytest.mark.parametrize("name", ["metropolis", "verlet"])
def test_n_plus_n_steps_equal_2n_steps_bit_for_bit(tmp_path, name):
    from dissipy.io.checkpoint import read_checkpoint, restore, write_checkpoint

    n = 12
    make = lambda: dpde_fluid(SCHEMES[name], projection=True, T_int=1.3)  # noqa: E731
    full = make()
    full.run(2 * n)
    first = make()
    first.run(n)
    write_checkpoint(tmp_path / "c.h5", first, "", "reduced")
    ck = read_checkpoint(tmp_path / "c.h5")
    second = make()
    restore(second, ck)
    second.run(n)
    for field in ("positions", "velocities", "internal_energy", "forces"):
        assert np.array_equal(getattr(second.state, field), getattr(full.state, field)), field
    assert np.array_equal(second.integrator.counters, full.integrator.counters)
    a, b = second.thermo(), full.thermo()
    for key in ("E_drift", "E_projection_sum", "rejected"):
        assert a[key] == b[key], key


@pytest.mark.parametrize("name", ["shardlow", "metropolis", "ser", "verlet"])
def test_trajectory_does_not_depend_on_the_storage_order(name):
    def run(permute):
        sim = dpde_fluid(SCHEMES[name], two_types=True, sigma_perp=1.0)
        if permute:
            s = sim.state
            perm = np.random.default_rng(9).permutation(s.n)
            state = dp.State(s.positions[perm], s.velocities[perm], s.masses[perm],
                             s.typeid[perm], s.type_names, tags=s.tags[perm],
                             internal_energy=s.internal_energy[perm])
            sim = dp.Simulation(state, sim.box, forces=sim.forces, integrator=SCHEMES[name](
                0.04, sim.integrator.thermostat, sim.integrator.laws), seed=SEED)
        sim.run(8)
        order = np.argsort(sim.state.tags)
        return sim.state.velocities[order], sim.state.internal_energy[order]

    (v1, e1), (v2, e2) = run(False), run(True)
    np.testing.assert_allclose(v1, v2, rtol=0, atol=1e-12)
    np.testing.assert_allclose(e1, e2, rtol=1e-13)


@pytest.mark.parametrize("scheme", [DPDE_SSA, DPDE_METROPOLIS], ids=["ssa", "metropolis"])
def test_sweep_goes_through_the_state_law_dispatch(scheme):
    # a table eps(T) = C T (which monotone cubic interpolation reproduces exactly) gives the
    # sweep of the ideal law: the kernels see the laws only through the dispatch
    from dissipy.statelaws import TabulatedLaw

    cls = DPDEShardlow if scheme == DPDE_SSA else DPDEMetropolis
    sim = dpde_fluid(cls, c_v=10.0, T_int=1.0)
    snap = snapshot(sim)
    th = sim.integrator.thermostat
    t = np.linspace(0.02, 20.0, 400)
    table = StateLaws({"A": TabulatedLaw(t, 10.0 * t)})
    v1, e1, c1 = run_kernel_sweep(snap, sim.box, th, ideal_laws(10.0), 0.5, scheme, step=2)
    v2, e2, c2 = run_kernel_sweep(snap, sim.box, th, table, 0.5, scheme, step=2)
    np.testing.assert_allclose(v2, v1, rtol=0, atol=1e-9)
    np.testing.assert_allclose(e2, e1, rtol=1e-9)
    np.testing.assert_array_equal(c1, c2)
