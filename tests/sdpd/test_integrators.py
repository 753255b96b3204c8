"""SDPD integrators: SPH energy conservation (Verlet error), conservation with fluctuations,
body-force work, frozen walls, sound speed, and clear errors for bad input."""

import numpy as np
import pytest

import dissipy as dp
from dissipy.errors import InputError, SimulationError
from dissipy.sdpd import (SPH, BodyForce, IdealGas, SDPDMetropolis, SDPDModel, SDPDSER,
                          SDPDShardlow, Tait, channel_state, fluid_state, measurements,
                          smoothing_length)

RHO, M = 1.0, 1.0


def _model(ratio=2.5, eta=2.0, zeta=0.0, **kw):
    eos = Tait(density=RHO, sound_speed=10.0, exponent=7.0, heat_capacity=100.0, **kw)
    return SDPDModel(smoothing_length(M, RHO, ratio), {"F": eos, "W": eos},
                     viscosity={"eta": eta, "zeta": zeta})


def _run_energy(integrator_cls, dt, t_end, seed=1, T=0.05):
    box = dp.Box([7.0, 7.0, 7.0])
    model = _model()
    state = fluid_state(box, model, RHO, M, T, seed=seed, type_names=["F", "W"])
    sim = dp.Simulation(state, box, integrator=integrator_cls(dt, model), seed=3)
    e0 = sim.thermo()["E_total"]
    p0 = state.total_momentum()
    errs = []
    for _ in range(int(round(t_end / dt / 10))):
        sim.run(10)
        errs.append(sim.thermo()["E_total"] - e0)
    return np.abs(errs).max() / e0, sim, p0


def test_sph_energy_error_is_second_order_in_dt():
    """sigma = 0: the Verlet energy error is bounded and scales as dt^2."""
    e1, sim, p0 = _run_energy(SPH, 0.02, 2.0)
    e2, _, _ = _run_energy(SPH, 0.01, 2.0)
    assert e1 < 1e-4
    assert 3.0 < e1 / e2 < 5.5
    np.testing.assert_allclose(sim.state.total_momentum(), p0, atol=1e-12)


@pytest.mark.parametrize("cls", [SDPDShardlow, SDPDMetropolis, SDPDSER])
def test_fluctuations_keep_energy_and_momentum(cls):
    """The pair sweep conserves energy exactly: only the SPH Verlet error remains."""
    err, sim, p0 = _run_energy(cls, 0.02, 2.0)
    assert err < 1e-4
    np.testing.assert_allclose(sim.state.total_momentum(), p0, atol=1e-11)
    th = sim.thermo()
    assert th["pair_moves"] > 0
    assert 0.0 <= th["rejection_rate"] < 0.01
    assert th["T_int"] > 0 and np.isfinite(th["P_eos"])


def test_body_force_work_completes_the_energy():
    box = dp.Box([7.0, 7.0, 12.0])
    model = _model()
    state = fluid_state(box, model, RHO, M, 0.01, seed=2, type_names=["F", "W"])
    body = BodyForce([0.05, 0.0, 0.0], reverse_axis="z")
    sim = dp.Simulation(state, box, integrator=SDPDShardlow(0.02, model), seed=3,
                        modifiers=[body])
    e0 = sim.thermo()["E_conserved"]
    sim.run(100)
    th = sim.thermo()
    assert th["body_force_work"] > 1e-3 * abs(e0)           # the force did work ...
    assert abs(th["E_conserved"] - e0) < 1e-5 * abs(e0)     # ... that is accounted for
    v = state.velocities[:, 0]
    z = state.positions[:, 2] % 12.0
    assert v[z < 6].mean() > 0 > v[z >= 6].mean()           # counter-flowing halves


def test_frozen_wall_particles_stay_put():
    box = dp.Box([7.0, 7.0, 10.0])
    model = _model()
    model.frozen_types = ("W",)
    state = channel_state(box, model, RHO, M, 0.01, wall_thickness=3.0, seed=4)
    walls = state.typeid == 1
    wall_pos = {t: p for t, p in zip(state.tags[walls], state.positions[walls].copy())}
    wall_eps = {t: e for t, e in zip(state.tags[walls], state.internal_energy[walls].copy())}
    sim = dp.Simulation(state, box, integrator=SDPDShardlow(0.02, model), seed=3,
                        modifiers=[BodyForce([0.05, 0, 0], types=["F"])])
    sim.run(50)
    s = sim.state
    w = s.typeid == 1
    for t, p, e in zip(s.tags[w], s.positions[w], s.internal_energy[w]):
        np.testing.assert_array_equal(p, wall_pos[t])
        assert e == wall_eps[t]
    assert np.all(s.velocities[w] == 0.0)
    assert s.velocities[~w, 0].mean() > 0


def test_sound_speed_of_a_standing_wave():
    """SPH (sigma = 0) standing wave k = 2 pi / L: c within 5 % of sqrt((dP/drho)_S) from
    the equation of state (measured: 0.25 % with h = 3 (m/rho)^(1/3))."""
    fig, _ = measurements.sound(samples=150, every=4)
    assert fig["c_measured"] == pytest.approx(fig["c_eos"], rel=0.05)


# --------------------------------------------------------------------------- bad input
def test_errors_name_the_field():
    box = dp.Box([7.0, 7.0, 7.0])
    model = _model()
    state = fluid_state(box, model, RHO, M, 0.05, seed=1, type_names=["F", "W"])
    with pytest.raises(InputError, match=r"zeta = 4.0: must be <= 5 eta/3"):
        dp.Simulation(state.copy(), box, integrator=SDPDShardlow(0.01, _model(eta=2.0,
                                                                             zeta=4.0)), seed=1)
    bare = state.copy()
    del bare.internal_energy
    with pytest.raises(InputError, match="no internal energies"):
        dp.Simulation(bare, box, integrator=SPH(0.01, model))
    no_visc = SDPDModel(model.h, model.eos)
    with pytest.raises(InputError, match="parameters not set for type pair"):
        dp.Simulation(state.copy(), box, integrator=SDPDShardlow(0.01, no_visc), seed=1)
    with pytest.raises(InputError, match="kernel = 'cubic'"):
        SDPDModel(1.0, model.eos, kernel="cubic")
    with pytest.raises(InputError, match="model: expected a dissipy.sdpd.SDPDModel"):
        SPH(0.01, "water")
    cold = state.copy()
    cold.internal_energy[3] = -1e3
    with pytest.raises(InputError, match="invalid thermodynamic state"):
        dp.Simulation(cold, box, integrator=SPH(0.01, model))


def test_too_small_heat_capacity_stops_with_a_clear_error():
    """d_ij >= 1 (particles too small for their heat capacity) is refused, not integrated."""
    box = dp.Box([7.0, 7.0, 7.0])
    eos = IdealGas(1.6, 1.0)        # m c_v - 3/2 = 0.1: d_ij = 1/(2C) = 5 > 1
    model = SDPDModel(smoothing_length(M, RHO, 2.5), {"F": eos}, viscosity={"eta": 1.0})
    state = fluid_state(box, model, RHO, M, 1.0, seed=1)
    sim = dp.Simulation(state, box, integrator=SDPDShardlow(0.01, model), seed=1)
    with pytest.raises(SimulationError, match="d_ij >= 1"):
        sim.run(1)


def test_free_energy_route_runs_like_the_closed_form():
    """An ideal gas given as F(rho, T) (tabulated for the kernels) gives the SPH dynamics of
    the closed-form IdealGas to interpolation accuracy, and conserves energy as well."""
    from dissipy.sdpd import FreeEnergy

    box = dp.Box([7.0, 7.0, 7.0])
    c_v, R = 20.0, 1.0
    closed = IdealGas(c_v, R)
    table = FreeEnergy(lambda rho, T: c_v * T * (1 - np.log(T)) + R * T * np.log(rho),
                       rho_range=(0.2, 4.0), T_range=(0.2, 4.0), resolution=(64, 64))
    out = []
    for eos in (closed, table):
        model = SDPDModel(smoothing_length(M, RHO, 2.5), {"F": eos}, viscosity={"eta": 1.0})
        state = fluid_state(box, model, RHO, M, 1.0, seed=3)
        sim = dp.Simulation(state, box, integrator=SPH(0.01, model))
        e0 = sim.thermo()["E_total"]
        sim.run(50)
        out.append((sim.state.positions[np.argsort(sim.state.tags)].copy(),
                    sim.thermo()["E_total"], e0))
    (q1, e1, e01), (q2, e2, e02) = out
    assert abs(e1 - e01) < 1e-4 * e01 and abs(e2 - e02) < 1e-4 * e02
    assert abs(e02 - e01) < 1e-5 * e01                       # same internal energies
    assert np.abs(q1 - q2).max() < 1e-5                       # same trajectories


def test_moving_frozen_walls_keep_their_velocity():
    from dissipy.sdpd import couette_state

    box = dp.Box([7.0, 7.0, 16.0])
    model = _model()
    model.frozen_types = ("W",)
    state = couette_state(box, model, RHO, M, 0.01, 3.0, 0.2, seed=4)
    wall = state.typeid == 1
    x0 = {t: x for t, x in zip(state.tags[wall], state.unwrapped_positions(box)[wall, 0])}
    v0 = {t: vx for t, vx in zip(state.tags[wall], state.velocities[wall, 0])}
    assert sorted(set(v0.values())) == [-0.1, 0.1]
    sim = dp.Simulation(state, box, integrator=SDPDShardlow(0.02, model), seed=3)
    sim.run(20)
    s = sim.state
    w = s.typeid == 1
    for t, x, vx in zip(s.tags[w], s.unwrapped_positions(box)[w, 0], s.velocities[w, 0]):
        assert vx == v0[t]
        assert x == pytest.approx(x0[t] + v0[t] * sim.time, abs=1e-12)


def test_trajectories_carry_density_internal_energy_and_temperature(tmp_path):
    import gsd.hoomd

    from dissipy.units import UnitSystem
    from dissipy.io.gsd_writer import GSDWriter

    box = dp.Box([7.0, 7.0, 7.0])
    model = _model()
    state = fluid_state(box, model, RHO, M, 0.05, seed=1, type_names=["F", "W"])
    sim = dp.Simulation(state, box, integrator=SDPDShardlow(0.02, model), seed=3)
    sim.run(3)
    w = GSDWriter(tmp_path / "t.gsd", UnitSystem("reduced"))
    w.write(sim)
    w.close()
    with gsd.hoomd.open(tmp_path / "t.gsd") as f:
        log = f[0].log
        order = np.argsort(sim.state.tags)
        np.testing.assert_allclose(log["particles/density"], sim.state.density[order])
        np.testing.assert_allclose(log["particles/internal_temperature"],
                                   sim.integrator.internal_temperatures(sim)[order])
        assert np.all(log["particles/internal_temperature"] > 0)
