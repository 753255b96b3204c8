"""Elementary step kernels (dissipy.dynamics.steps) vs NumPy one-liners, and whole steps.

The kernels update their arrays in place; each is compared with the obvious NumPy expression
on a copy. Whole integrator steps (``LangevinBAOAB``, ``VelocityVerlet``) are checked on small
systems against the step order stated in their docstrings, particle by particle via tags
(the neighbour list may reorder rows during the step).
"""

import math

import numpy as np
import pytest

import dissipy as dp
from dissipy.dynamics import LangevinBAOAB, VelocityVerlet
from dissipy.dynamics import steps
from dissipy.dynamics.steps import drift, kick, ou_velocities, predicted_velocities
from dissipy.neighbor.verlet import max_displacement_sq, max_displacement_sq_serial
from dissipy.random import STREAM_LANGEVIN, particle_noise_array

N = 57


@pytest.fixture
def arrays():
    rng = np.random.default_rng(42)
    return dict(pos=rng.uniform(0, 5, (N, 3)), vel=rng.normal(size=(N, 3)),
                forces=rng.normal(scale=10, size=(N, 3)), inv_mass=1 / rng.uniform(0.5, 3, N),
                tags=rng.choice(10_000, N, replace=False).astype(np.int64),
                gamma=rng.uniform(0.1, 5.0, N))


def test_kick(arrays):
    v = arrays["vel"].copy()
    kick(v, arrays["forces"], arrays["inv_mass"], 0.037)
    want = arrays["vel"] + 0.037 * arrays["forces"] * arrays["inv_mass"][:, None]
    np.testing.assert_allclose(v, want, rtol=1e-15, atol=1e-15)


def test_drift(arrays):
    q = arrays["pos"].copy()
    drift(q, arrays["vel"], -0.21)
    np.testing.assert_allclose(q, arrays["pos"] - 0.21 * arrays["vel"], rtol=1e-15, atol=1e-15)


def test_serial_twins_give_the_same_bits(arrays, monkeypatch):
    """Small systems take the serial kernels (kick_rows, drift_rows, the rebuild test): the
    same operations row by row, so the same bits as the threaded ones."""
    f, m = arrays["forces"], arrays["inv_mass"]
    for threshold in (0, 10 ** 9):  # the parallel, then the serial kernels
        monkeypatch.setattr(steps, "PARALLEL_STEP_MIN", threshold)
        v, q = arrays["vel"].copy(), arrays["pos"].copy()
        steps.kick_rows(v, f, m, 0.037)
        steps.drift_rows(q, v, -0.21)
        v_ref, q_ref = arrays["vel"].copy(), arrays["pos"].copy()
        kick(v_ref, f, m, 0.037)
        drift(q_ref, v_ref, -0.21)
        assert v.tobytes() == v_ref.tobytes() and q.tobytes() == q_ref.tobytes()
    assert (max_displacement_sq_serial(arrays["pos"], arrays["vel"])
            == max_displacement_sq(arrays["pos"], arrays["vel"]))


def test_predicted_velocities(arrays):
    out = np.full_like(arrays["vel"], np.nan)
    v = arrays["vel"].copy()
    predicted_velocities(v, arrays["forces"], arrays["inv_mass"], 0.15 * 0.04, out)
    want = arrays["vel"] + 0.15 * 0.04 * arrays["forces"] * arrays["inv_mass"][:, None]
    np.testing.assert_allclose(out, want, rtol=1e-15, atol=1e-15)
    np.testing.assert_array_equal(v, arrays["vel"])  # input untouched


def test_zero_step_changes_nothing(arrays):
    v, q = arrays["vel"].copy(), arrays["pos"].copy()
    kick(v, arrays["forces"], arrays["inv_mass"], 0.0)
    drift(q, v, 0.0)
    np.testing.assert_array_equal(v, arrays["vel"])
    np.testing.assert_array_equal(q, arrays["pos"])


def numpy_ou(vel, inv_mass, tags, gamma, kT, h, seed, step, gaussian):
    a = np.exp(-gamma * h * inv_mass)
    s = np.sqrt((1 - a * a) * kT * inv_mass)
    g = particle_noise_array(seed, STREAM_LANGEVIN, step, tags, gaussian)[:, :3]
    return a[:, None] * vel + s[:, None] * g


@pytest.mark.parametrize("gaussian", [True, False])
@pytest.mark.parametrize("step", [0, 17, 2**33 + 5])
def test_ou_velocities(arrays, gaussian, step):
    v = arrays["vel"].copy()
    args = (arrays["inv_mass"], arrays["tags"], arrays["gamma"], 1.7, 0.05, 99, step, gaussian)
    ou_velocities(v, *args)
    np.testing.assert_allclose(v, numpy_ou(arrays["vel"], *args), rtol=1e-13, atol=1e-13)


def test_ou_velocities_noise_follows_tags_not_rows(arrays):
    """Reordering the rows reorders the result: the noise is keyed by tag."""
    perm = np.random.default_rng(3).permutation(N)
    v1 = arrays["vel"].copy()
    ou_velocities(v1, arrays["inv_mass"], arrays["tags"], arrays["gamma"], 1.0, 0.1, 5, 3, True)
    v2 = arrays["vel"][perm].copy()
    ou_velocities(v2, arrays["inv_mass"][perm], arrays["tags"][perm], arrays["gamma"][perm],
                  1.0, 0.1, 5, 3, True)
    np.testing.assert_array_equal(v2, v1[perm])


def test_ou_velocities_gamma_zero_is_identity(arrays):
    v = arrays["vel"].copy()
    ou_velocities(v, arrays["inv_mass"], arrays["tags"], np.zeros(N), 1.3, 0.05, 7, 11, True)
    np.testing.assert_array_equal(v, arrays["vel"])


def test_ou_velocities_infinite_friction_redraws(arrays):
    """a = exp(-inf) = 0: the velocity is a fresh Maxwell-Boltzmann draw sqrt(kT/m) G."""
    v = arrays["vel"].copy()
    ou_velocities(v, arrays["inv_mass"], arrays["tags"], np.full(N, np.inf), 2.0, 0.05, 7, 11,
                  True)
    g = particle_noise_array(7, STREAM_LANGEVIN, 11, arrays["tags"])[:, :3]
    np.testing.assert_allclose(v, np.sqrt(2.0 * arrays["inv_mass"])[:, None] * g, rtol=1e-14)


# ------------------------------------------------------------------------ whole steps
def inert_force():
    """A soft force with a = 0: the simulation needs a cut-off, the force is exactly zero."""
    soft = dp.forces.SoftRepulsion()
    soft.params.default = dict(a=0.0, r_cut=1.0)
    return soft


@pytest.mark.parametrize("noise", ["gaussian", "uniform"])
def test_langevin_step_noise_and_order(noise, random_state_factory, by_tag):
    box = dp.Box.cubic(4.0)
    state = random_state_factory(box, 150, seed=5, types=("A", "B"), masses=[1.0, 4.0])
    gamma = {"A": 0.7, "B": 3.0}
    kT, dt, seed = 1.4, 0.05, 8
    sim = dp.Simulation(state, box, forces=[inert_force()],
                        integrator=LangevinBAOAB(dt, kT=kT, gamma=gamma, noise=noise), seed=seed)
    s = sim.state
    tags, m = s.tags.copy(), s.masses.copy()
    v0, q0 = s.velocities.copy(), s.unwrapped_positions(box)
    g = np.where(s.typeid == 0, gamma["A"], gamma["B"])
    step = sim.step
    sim.run(1)
    # B (F = 0), A, O with the noise of (seed, STREAM_LANGEVIN, step, tag), A, B (F = 0)
    a = np.exp(-g * dt / m)
    noise_rows = particle_noise_array(seed, STREAM_LANGEVIN, step, tags, noise == "gaussian")
    v1 = a[:, None] * v0 + np.sqrt((1 - a * a) * kT / m)[:, None] * noise_rows[:, :3]
    q1 = q0 + 0.5 * dt * v0 + 0.5 * dt * v1
    order = np.argsort(tags)
    np.testing.assert_allclose(by_tag(sim.state, sim.state.velocities), v1[order], rtol=0,
                               atol=1e-13)
    np.testing.assert_allclose(by_tag(sim.state, sim.state.unwrapped_positions(box)), q1[order],
                               rtol=0, atol=1e-12)


def numpy_soft_forces(pos, box, a, rc):
    i, j = np.triu_indices(len(pos), 1)
    d = box.minimum_image(pos[i] - pos[j])
    r = np.linalg.norm(d, axis=1)
    f = np.where(r < rc, a * (1 - r / rc) / r, 0.0)[:, None] * d
    out = np.zeros_like(pos)
    np.add.at(out, i, f)
    np.add.at(out, j, -f)
    return out


def test_velocity_verlet_step(random_state_factory, by_tag):
    box = dp.Box.cubic(4.0)
    state = random_state_factory(box, 120, seed=6, masses=1.7)
    soft = dp.forces.SoftRepulsion()
    soft.params[("A", "A")] = dict(a=25.0, r_cut=1.0)
    dt = 0.01
    sim = dp.Simulation(state, box, forces=[soft], integrator=VelocityVerlet(dt))
    s = sim.state
    order = np.argsort(s.tags)
    m = s.masses[:, None]
    f0 = numpy_soft_forces(s.positions, box, 25.0, 1.0)
    np.testing.assert_allclose(s.forces, f0, rtol=0, atol=1e-12 * np.abs(f0).max())
    v_half = s.velocities + 0.5 * dt * f0 / m
    q1 = s.unwrapped_positions(box) + dt * v_half
    f1 = numpy_soft_forces(q1, box, 25.0, 1.0)
    v1 = v_half + 0.5 * dt * f1 / m
    sim.run(1)
    np.testing.assert_allclose(by_tag(sim.state, sim.state.unwrapped_positions(box)), q1[order],
                               rtol=0, atol=1e-12)
    np.testing.assert_allclose(by_tag(sim.state, sim.state.velocities), v1[order], rtol=0,
                               atol=1e-11)
    np.testing.assert_allclose(by_tag(sim.state, sim.state.forces), f1[order], rtol=0,
                               atol=1e-11 * np.abs(f1).max())
    assert math.isfinite(sim.thermo()["E_total"])
