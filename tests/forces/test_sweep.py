"""Sequential fluctuation/dissipation sweeps: Shardlow S1 and the exact pairwise OU (Peters).

Three layers:

* the closed-form pair updates of :mod:`dissipy.forces.fd_pair`, against the formulas of
  ALGORITHMS.md section 1 (and one case worked out by hand);
* a whole step of the ``Shardlow`` / ``PetersOU`` integrators on a two-particle state with
  no conservative force, so that the velocities after the step are those after the sweep
  (the Verlet kicks add ``0 * dt``); the noise is ``dpd_pair_noise_array(seed, STREAM_SHARDLOW or
  STREAM_PETERS, step, ...)`` at the step the sweep runs in (``sim.step`` before the step);
* the same on a 300-particle fluid against a NumPy sequential sweep that visits pairs in the
  list order (rows ascending, then ``nbr[i, :count[i]]``), each pair seeing the velocities
  updated by the pairs before it.

The pair update is linear in ``(u, xi)``, so its perpendicular version (gamma_perp > 0) is the
same formula applied to the in-plane velocity vector ``(I - e e) v_ij`` and the in-plane noise
vector ``(I - e e) x`` (``x`` = components 1-3 of the pair draw), whatever basis of the plane
the kernel uses; as in the sweep, ``+impulse`` goes to the row owning the pair in the list.
"""

import math

import numpy as np
import pytest

import dissipy as dp
from dissipy.dynamics import PetersOU, Shardlow
from dissipy.forces import fd_pair
from dissipy.random import STREAM_PETERS, STREAM_SHARDLOW
from dissipy.random.dpd_noise import dpd_pair_noise_array

SEED = 2024
SCHEMES = {"shardlow": (Shardlow, STREAM_SHARDLOW), "peters": (PetersOU, STREAM_PETERS)}


# --------------------------------------------------------------------- NumPy pair updates
def s1_impulse(u, mu_inv, gamma, sigma, chi, dt, xi):
    """ALGORITHMS.md: explicit half step A, implicit half step B; impulse A + B."""
    s = 0.5 * sigma * chi * np.sqrt(dt) * xi
    g = 0.5 * gamma * chi ** 2 * dt
    a = s - g * u
    u1 = u + a * mu_inv
    b = (s - g * u1) / (1.0 + g * mu_inv)
    return a + b


def s1_closed_form(u, mu, gamma, sigma, chi, dt, xi):
    """u' = [(1 - G) u + 2 s / mu] / (1 + G), G = g / mu."""
    s = 0.5 * sigma * chi * math.sqrt(dt) * xi
    g = 0.5 * gamma * chi ** 2 * dt
    G = g / mu
    return ((1 - G) * u + 2 * s / mu) / (1 + G)


def ou_exact(u, mu, gamma, kT, chi, dt, xi):
    """u' = e^{-W} u + sqrt(kT/mu (1 - e^{-2W})) xi, W = gamma chi^2 dt / mu."""
    w = gamma * chi ** 2 * dt / mu
    return math.exp(-w) * u + math.sqrt(kT / mu * -math.expm1(-2 * w)) * xi


def ou_impulse(u, mu_inv, gamma, kT, chi, dt, xi):
    mu = 1.0 / mu_inv
    w = gamma * chi ** 2 * dt * mu_inv
    # 1 - e^{-W} written as -expm1(-W): W ~ 1e-8 near the cut-off, where 1 - exp(-W) loses
    # half the digits
    return -mu * -np.expm1(-w) * u + np.sqrt(kT * mu * -np.expm1(-2 * w)) * xi


PAIR_CASES = [  # u, m_i, m_j, gamma, kT, chi, dt, xi
    (1.3, 1.0, 1.0, 4.5, 1.0, 0.4, 0.04, 0.7),
    (-0.8, 1.0, 3.0, 10.0, 2.0, 0.9, 0.1, -1.9),
    (0.0, 2.5, 0.5, 0.3, 0.5, 0.05, 0.5, 2.4),
    (2.0, 1.0, 1.0, 50.0, 1.0, 1.0, 1.0, 0.0),    # G > 1: S1 overshoots but stays bounded
]


@pytest.mark.parametrize("u, mi, mj, gamma, kT, chi, dt, xi", PAIR_CASES)
def test_fd_pair_shardlow_closed_form(u, mi, mj, gamma, kT, chi, dt, xi):
    mu = mi * mj / (mi + mj)
    sigma = math.sqrt(2 * gamma * kT)
    dp_ = fd_pair.shardlow_s1_impulse(u, 1 / mi + 1 / mj, gamma, sigma, chi, dt, xi)
    assert u + dp_ / mu == pytest.approx(s1_closed_form(u, mu, gamma, sigma, chi, dt, xi),
                                         rel=1e-13, abs=1e-13)
    assert dp_ == pytest.approx(s1_impulse(u, 1 / mi + 1 / mj, gamma, sigma, chi, dt, xi),
                                rel=1e-13, abs=1e-13)


@pytest.mark.parametrize("u, mi, mj, gamma, kT, chi, dt, xi", PAIR_CASES)
def test_fd_pair_exact_ou(u, mi, mj, gamma, kT, chi, dt, xi):
    mu = mi * mj / (mi + mj)
    dp_ = fd_pair.exact_ou_impulse(u, 1 / mi + 1 / mj, gamma, kT, chi, dt, xi)
    assert u + dp_ / mu == pytest.approx(ou_exact(u, mu, gamma, kT, chi, dt, xi),
                                         rel=1e-13, abs=1e-13)


def test_fd_pair_by_hand():
    # u = 1, m = 2, 2 (mu = 1), gamma = 2, sigma = 2, chi = 1/2, dt = 1, xi = 1:
    # s = (2/2)(1/2)(1)(1) = 1/2, g = (2/2)(1/4)(1) = 1/4 = G,
    # u' = (3/4 + 1) / (5/4) = 1.4, impulse mu (u' - u) = 0.4
    assert fd_pair.shardlow_s1_impulse(1.0, 1.0, 2.0, 2.0, 0.5, 1.0, 1.0) == pytest.approx(
        0.4, rel=1e-15)
    # exact OU, same pair, kT = 1: W = 2 (1/4) (1) / 1 = 1/2,
    # impulse = -(1 - e^{-1/2}) + sqrt(1 - e^{-1})
    assert fd_pair.exact_ou_impulse(1.0, 1.0, 2.0, 1.0, 0.5, 1.0, 1.0) == pytest.approx(
        -(1 - math.exp(-0.5)) + math.sqrt(1 - math.exp(-1.0)), rel=1e-15)


def test_fd_pair_without_friction_is_zero():
    for u, xi in [(1.7, 0.3), (-2.0, -1.1)]:
        assert fd_pair.shardlow_s1_impulse(u, 1.5, 0.0, 0.0, 0.6, 0.04, xi) == 0.0
        assert fd_pair.exact_ou_impulse(u, 1.5, 0.0, 1.0, 0.6, 0.04, xi) == 0.0


# -------------------------------------------------------------------- helpers on a Simulation
def thermostat(gamma=4.5, gamma_perp=0.0, exponent=1.0, r_cut=1.0, kT=1.0, two_types=False):
    th = dp.forces.DPDThermostat(kT=kT)
    th.params[("A", "A")] = dict(gamma=gamma, gamma_perp=gamma_perp, exponent=exponent,
                                 r_cut=r_cut)
    if two_types:
        th.params[("A", "B")] = dict(gamma=0.5 * gamma, gamma_perp=2.0 * gamma_perp,
                                     exponent=1.5 * exponent, r_cut=1.2 * r_cut)
        th.params[("B", "B")] = dict(gamma=2.0 * gamma, gamma_perp=0.5 * gamma_perp,
                                     exponent=exponent, r_cut=0.8 * r_cut)
    return th


def sweep_only_sim(state, box, scheme, th, dt):
    """A simulation whose step is the sweep alone (no conservative force, so F = 0)."""
    cls, _ = SCHEMES[scheme]
    return dp.Simulation(state, box, forces=[], integrator=cls(dt, thermostat=th), seed=SEED)


def numpy_sequential_sweep(snap, box, th, dt, scheme, step):
    """The reference sweep over a snapshot ``dict(pos, vel, masses, typeid, tags, nbr, count)``."""
    stream = SCHEMES[scheme][1]
    pos, vel = snap["pos"], snap["vel"].copy()
    m, tags, typeid, names = snap["masses"], snap["tags"], snap["typeid"], snap["names"]
    rows_i, rows_j = [], []
    for i in range(len(pos)):
        for j in snap["nbr"][i, :snap["count"][i]]:
            rows_i.append(i)
            rows_j.append(int(j))
    z_all = dpd_pair_noise_array(SEED, stream, step, tags[rows_i], tags[rows_j], th.gaussian)
    kT = th.kT
    for k, (i, j) in enumerate(zip(rows_i, rows_j)):
        p = th.params[(names[typeid[i]], names[typeid[j]])]
        d = box.minimum_image(pos[i] - pos[j])
        r = np.sqrt(d @ d)
        if r >= p["r_cut"]:
            continue
        chi = (1 - r / p["r_cut"]) ** p["exponent"]
        e = d / r
        mu_inv = 1 / m[i] + 1 / m[j]
        vij = vel[i] - vel[j]
        u = e @ vij
        z = z_all[k]

        def impulse(uu, g, noise):
            if scheme == "shardlow":
                return s1_impulse(uu, mu_inv, g, np.sqrt(2 * g * kT), chi, dt, noise)
            return ou_impulse(uu, mu_inv, g, kT, chi, dt, noise)

        dp_ = impulse(u, p["gamma"], z[0]) * e
        if p["gamma_perp"] > 0:
            w = vij - u * e
            x = z[1:] - (z[1:] @ e) * e  # already oriented to act on i
            dp_ = dp_ + impulse(w, p["gamma_perp"], x)
        vel[i] += dp_ / m[i]
        vel[j] -= dp_ / m[j]
    return vel


def snapshot(sim):
    s = sim.state
    return dict(pos=s.positions.copy(), vel=s.velocities.copy(), masses=s.masses.copy(),
                typeid=s.typeid.copy(), tags=s.tags.copy(), names=list(s.type_names),
                nbr=sim.nlist.nbr.copy(), count=sim.nlist.count.copy())


def velocities_by_tag(tags, vel):
    return vel[np.argsort(tags)]


# ------------------------------------------------------------------------- isolated pair
@pytest.mark.parametrize("scheme", sorted(SCHEMES))
@pytest.mark.parametrize("exponent", [1.0, 0.6])
def test_isolated_pair_sweep(scheme, exponent, two_particle_state_factory):
    r_vec = np.array([0.42, -0.31, 0.2])
    masses = (1.0, 3.0)
    state = two_particle_state_factory(r_vec=r_vec, masses=masses, tags=(7, 3))
    box = dp.Box.cubic(5.0)
    gamma, kT, dt, rc = 4.5, 1.3, 0.07, 1.1
    th = thermostat(gamma=gamma, exponent=exponent, r_cut=rc, kT=kT)
    v0 = state.velocities.copy()  # rows: tag 7, tag 3
    sim = sweep_only_sim(state, box, scheme, th, dt)
    step = sim.step
    assert step == 0
    sim.run(1)
    v1 = sim.state.velocities[np.argsort(sim.state.tags)][::-1]  # rows: tag 7, tag 3

    r = np.linalg.norm(r_vec)
    e = r_vec / r
    chi = (1 - r / rc) ** exponent
    mu = masses[0] * masses[1] / sum(masses)
    xi = dpd_pair_noise_array(SEED, SCHEMES[scheme][1], step, [7], [3])[0, 0]
    u = e @ (v0[0] - v0[1])
    if scheme == "shardlow":
        u_new = s1_closed_form(u, mu, gamma, math.sqrt(2 * gamma * kT), chi, dt, xi)
    else:
        u_new = ou_exact(u, mu, gamma, kT, chi, dt, xi)
    impulse = mu * (u_new - u) * e
    np.testing.assert_allclose(v1[0], v0[0] + impulse / masses[0], rtol=0, atol=1e-13)
    np.testing.assert_allclose(v1[1], v0[1] - impulse / masses[1], rtol=0, atol=1e-13)
    assert e @ (v1[0] - v1[1]) == pytest.approx(u_new, abs=1e-13)
    np.testing.assert_allclose(masses[0] * v1[0] + masses[1] * v1[1],
                               masses[0] * v0[0] + masses[1] * v0[1], rtol=0, atol=1e-14)


@pytest.mark.parametrize("scheme", sorted(SCHEMES))
def test_isolated_pair_second_step_uses_next_noise(scheme, two_particle_state_factory):
    state = two_particle_state_factory(r_vec=(0.5, 0.1, 0.0), tags=(0, 1))
    sim = sweep_only_sim(state, dp.Box.cubic(5.0), scheme, thermostat(), 0.05)
    sim.run(1)
    snap = snapshot(sim)
    assert sim.step == 1
    sim.run(1)
    ref = numpy_sequential_sweep(snap, sim.box, thermostat(), 0.05, scheme, step=1)
    np.testing.assert_allclose(velocities_by_tag(sim.state.tags, sim.state.velocities),
                               velocities_by_tag(snap["tags"], ref), rtol=0, atol=1e-13)


def test_pair_outside_thermostat_cutoff_is_untouched(two_particle_state_factory):
    state = two_particle_state_factory(r_vec=(1.2, 0.0, 0.0))  # in r_list, beyond r_cut
    v0 = state.velocities.copy()
    sim = sweep_only_sim(state, dp.Box.cubic(5.0), "shardlow", thermostat(), 0.05)
    assert sim.nlist.count.sum() == 1
    sim.run(1)
    np.testing.assert_array_equal(velocities_by_tag(sim.state.tags, sim.state.velocities), v0)


# --------------------------------------------------------------------------- 300 particles
FLUID_CASES = {
    "shardlow": ("shardlow", dict()),
    "shardlow_perp_s": ("shardlow", dict(gamma_perp=1.5, exponent=0.5)),
    "peters": ("peters", dict()),
    "peters_perp_s": ("peters", dict(gamma_perp=2.0, exponent=2.0)),
}


def fluid_sim(random_state_factory, scheme, th, dt=0.04, seed=31):
    box = dp.Box.cubic(5.0)
    state = random_state_factory(box, 300, seed=seed, types=("A", "B"), masses=[1.0, 2.0],
                                 temperature=1.5)
    return sweep_only_sim(state, box, scheme, th, dt)


@pytest.mark.parametrize("name", sorted(FLUID_CASES))
def test_fluid_sweep_equals_sequential_reference(name, random_state_factory):
    scheme, kw = FLUID_CASES[name]
    th = thermostat(two_types=True, **kw)
    dt = 0.04
    sim = fluid_sim(random_state_factory, scheme, th, dt)
    snap = snapshot(sim)
    step = sim.step
    sim.run(1)
    ref = numpy_sequential_sweep(snap, sim.box, th, dt, scheme, step)
    got = velocities_by_tag(sim.state.tags, sim.state.velocities)
    want = velocities_by_tag(snap["tags"], ref)
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-12)
    # the sweep did change the velocities
    assert np.abs(want - velocities_by_tag(snap["tags"], snap["vel"])).max() > 1e-2


@pytest.mark.parametrize("name", sorted(FLUID_CASES))
def test_fluid_sweep_conserves_momentum(name, random_state_factory):
    scheme, kw = FLUID_CASES[name]
    sim = fluid_sim(random_state_factory, scheme, thermostat(two_types=True, **kw), seed=32)
    p0 = sim.state.total_momentum()
    scale = np.abs(sim.state.masses[:, None] * sim.state.velocities).sum()
    sim.run(3)
    np.testing.assert_allclose(sim.state.total_momentum(), p0, rtol=0, atol=1e-13 * scale)


@pytest.mark.parametrize("scheme", sorted(SCHEMES))
def test_gamma_zero_sweep_does_nothing(scheme, random_state_factory):
    th = thermostat(gamma=0.0, two_types=True)
    sim = fluid_sim(random_state_factory, scheme, th, seed=33)
    v0 = velocities_by_tag(sim.state.tags, sim.state.velocities)
    sim.run(1)
    np.testing.assert_array_equal(velocities_by_tag(sim.state.tags, sim.state.velocities), v0)
