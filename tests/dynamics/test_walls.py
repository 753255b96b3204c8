"""Walls and pistons (dissipy.dynamics.walls): the reflection against a hand computation and a
NumPy reference, the work identity, momentum and energy bookkeeping with a moving piston,
and clear errors for bad set-ups."""

import numpy as np
import pytest

import dissipy as dp
from dissipy.dynamics import VelocityVerlet
from dissipy.shock import Piston, Wall
from dissipy.dynamics.walls import reflect


def numpy_reflect(q, vel, masses, axis, x_wall, u_wall, side):
    """Obvious reference: a loop-free specular reflection in the wall frame."""
    q, vel = q.copy(), vel.copy()
    behind = side * (q[:, axis] - x_wall) < 0
    new_v = 2 * u_wall - vel[behind, axis]
    impulse = float(np.sum(masses[behind] * (new_v - vel[behind, axis])))
    q[behind, axis] = 2 * x_wall - q[behind, axis]
    vel[behind, axis] = new_v
    return q, vel, int(behind.sum()), impulse


def test_reflect_hand_computed_pair():
    q = np.array([[0.9, 1.0, 1.0], [1.3, 2.0, 2.0]])
    vel = np.array([[-0.5, 0.2, 0.1], [0.3, 0.0, 0.0]])
    m = np.array([2.0, 1.0])
    n, j = reflect(q, vel, m, 0, 1.0, 0.25, 1.0)
    # particle 0 is 0.1 behind the wall at x = 1: mirrored to 1.1, v_x = 2 * 0.25 + 0.5 = 1.0
    assert n == 1
    assert q[0, 0] == pytest.approx(1.1) and vel[0, 0] == pytest.approx(1.0)
    assert j == pytest.approx(2.0 * (1.0 + 0.5))
    assert q[1].tolist() == [1.3, 2.0, 2.0] and vel[0, 1:].tolist() == [0.2, 0.1]


@pytest.mark.parametrize("side", [1.0, -1.0])
def test_reflect_matches_numpy_and_work_identity(side):
    rng = np.random.default_rng(3)
    q = rng.uniform(0, 2, (200, 3))
    vel = rng.normal(size=(200, 3))
    m = rng.uniform(0.5, 2.0, 200)
    u = 0.7
    ref_q, ref_v, ref_n, ref_j = numpy_reflect(q, vel, m, 0, 1.0, u, side)
    ke0 = 0.5 * np.sum(m[:, None] * vel ** 2)
    n, j = reflect(q, vel, m, 0, 1.0, u, side)
    np.testing.assert_array_equal(q, ref_q)
    np.testing.assert_array_equal(vel, ref_v)
    assert n == ref_n and j == pytest.approx(ref_j, rel=1e-14)
    # the kinetic energy gained is exactly the wall's work u * impulse
    ke1 = 0.5 * np.sum(m[:, None] * vel ** 2)
    assert ke1 - ke0 == pytest.approx(u * j, rel=1e-12)


def _piston_sim(dt, u=1.0, length=16.0, seed=2):
    box = dp.Box((length, 4.0, 4.0), periodic=(False, True, True))
    cells = (int(length * 1.5), 6, 6)
    st = dp.lattice_state(box, cells, "sc", temperature=1.0, seed=seed)
    soft = dp.forces.SoftRepulsion()
    soft.params[("A", "A")] = dict(a=25.0, r_cut=1.0)
    return dp.Simulation(st, box, forces=[soft], integrator=VelocityVerlet(dt),
                         modifiers=[Piston(u), Wall("hi")])


def test_piston_momentum_and_energy_bookkeeping():
    sim = _piston_sim(0.01)
    p0 = sim.state.total_momentum().copy()
    th0 = sim.thermo()
    sim.run(200)
    th = sim.thermo()
    piston, far = sim.modifiers
    # pair forces conserve momentum: its change along x is the walls' impulse, to round-off
    dp_x = sim.state.total_momentum()[0] - p0[0]
    assert dp_x == pytest.approx(piston.impulse + far.impulse, rel=1e-9, abs=1e-9)
    assert np.allclose(sim.state.total_momentum()[1:], p0[1:], atol=1e-9)
    assert th["piston_work"] > 0 and th["piston_position"] == pytest.approx(2.0)
    # E_total rises by the piston's work: E_conserved = E_total - W stays
    gained = th["E_total"] - th0["E_total"]
    assert gained == pytest.approx(th["piston_work"], rel=0.02)
    assert th["E_conserved"] == pytest.approx(th0["E_conserved"], rel=2e-3)


def test_piston_energy_error_shrinks_with_timestep():
    """The energy error with a piston is the integrator's: it falls as dt does.

    Measured (4 seeds, 1 time unit, u_p = 1, work ~ 730): rms error of E_total - W is 25 at
    dt = 0.02, 2.2 at 0.01, 1.0 at 0.005, 0.76 at 0.0025 (the specular reflection adds an
    error per reflection that shrinks with the penetration depth, i.e. with dt). Two seeds
    at dt = 0.02 and 0.01 must show at least a factor 2.
    """
    mean_error = []
    for dt in (0.02, 0.01):
        errors = []
        for seed in (1, 2):
            sim = _piston_sim(dt, seed=seed)
            e0 = sim.thermo()["E_conserved"]
            sim.run(int(round(1.0 / dt)))
            errors.append(abs(sim.thermo()["E_conserved"] - e0))
        mean_error.append(np.mean(errors))
    assert mean_error[1] < 0.5 * mean_error[0]


def test_piston_errors_before_any_step():
    box = dp.Box((10.0, 4.0, 4.0))
    st = dp.lattice_state(box, (10, 4, 4), temperature=1.0, seed=1)
    soft = dp.forces.SoftRepulsion()
    soft.params[("A", "A")] = dict(a=25.0, r_cut=1.0)
    with pytest.raises(dp.InputError, match="axis 'x' is periodic"):
        dp.Simulation(st, box, forces=[soft], integrator=VelocityVerlet(0.01),
                      modifiers=[Piston(1.0)])
    box = dp.Box((10.0, 4.0, 4.0), periodic=(False, True, True))
    with pytest.raises(dp.InputError, match="start behind the wall"):
        dp.Simulation(st, box, forces=[soft], integrator=VelocityVerlet(0.01),
                      modifiers=[Piston(1.0, position=2.0)])
    with pytest.raises(dp.InputError, match="outside the box"):
        dp.Simulation(st, box, forces=[soft], integrator=VelocityVerlet(0.01),
                      modifiers=[Wall("hi", position=12.0)])
    with pytest.raises(dp.InputError, match="side"):
        Wall("left")
    with pytest.raises(dp.InputError, match="unique"):
        dp.Simulation(st, box, forces=[soft], integrator=VelocityVerlet(0.01),
                      modifiers=[Wall("lo", name="w"), Wall("hi", name="w")])


def test_piston_reaching_far_end_stops_the_run():
    sim = _piston_sim(0.05, u=20.0, length=8.0)
    with pytest.raises(dp.SimulationError, match="reached the far end"):
        sim.run(20)
