"""The generic pair-force loop vs a brute-force NumPy reference (all pairs, minimum image).

Entry points: ``Simulation.compute_forces(velocities, with_thermostat)`` and what it leaves in
``state.forces``, ``sim.potential_energy``, ``sim.virial`` (``[0]`` conservative, ``[1]`` all
pair forces); ``Simulation.thermo()`` for the derived observables (pressure, T_conf).
The reference (``numpy_pair_forces`` in conftest.py) uses the same noise numbers, drawn with
``dpd_pair_noise_array(seed, STREAM_DPD_FORCE, step, tags_i, tags_j, gaussian)``:
component 0 along ``e_ij``, components 1-3 as the perpendicular vector (gamma_perp > 0).
The noise step is ``sim._noise_step`` (0 right after construction).
"""

import numpy as np
import pytest

import dissipy as dp
from dissipy.dynamics import Shardlow, VelocityVerlet

SEED = 1234
DT = 0.02


def soft_two_types():
    soft = dp.forces.SoftRepulsion()
    soft.params[("A", "A")] = dict(a=25.0, r_cut=1.0)
    soft.params[("A", "B")] = dict(a=40.0, r_cut=0.9)
    soft.params[("B", "B")] = dict(a=15.0, r_cut=1.1)
    return soft


def lj_two_types():
    lj = dp.forces.LennardJones()
    lj.params[("A", "A")] = dict(epsilon=0.5, sigma=0.8, r_cut=1.6)
    lj.params[("A", "B")] = dict(epsilon=0.3, sigma=0.9, r_cut=1.3, shift=False)
    lj.params[("B", "B")] = dict(epsilon=0.8, sigma=0.7)  # r_cut = 2.5 sigma, shifted
    return lj


def thermostat_two_types(gamma_perp=0.0, exponent=1.0, noise="gaussian", kT=1.3, scale=1.0):
    th = dp.forces.DPDThermostat(kT=kT, noise=noise)
    th.params[("A", "A")] = dict(gamma=4.5 * scale, gamma_perp=gamma_perp, exponent=exponent,
                                 r_cut=1.0)
    th.params[("A", "B")] = dict(gamma=2.0 * scale, gamma_perp=0.5 * gamma_perp,
                                 exponent=exponent, r_cut=1.2)
    th.params[("B", "B")] = dict(gamma=6.0 * scale, gamma_perp=1.5 * gamma_perp,
                                 exponent=0.5 * exponent, r_cut=0.8)
    return th


def fluid(random_state_factory, box=None, n=300, seed=3):
    box = box or dp.Box.cubic(5.0)
    return box, random_state_factory(box, n, seed=seed, types=("A", "B"), masses=[1.0, 2.0])


def crystal(lattice_state_factory, seed=5):
    """fcc, nearest neighbours ~1.18 apart, jittered: no LJ overlaps."""
    box = dp.Box.cubic(5.0)
    state = lattice_state_factory(box, 3, "fcc", jitter=0.12, seed=seed, types=("A", "B"),
                                  masses=[1.0, 3.0])
    return box, state


def assert_matches(sim, ref, rtol=1e-12):
    f = sim.state.forces
    scale = np.abs(ref["forces"]).max()
    np.testing.assert_allclose(f, ref["forces"], rtol=0, atol=rtol * scale)
    np.testing.assert_allclose(sim.potential_energy, ref["energy"], rtol=rtol)
    vscale = np.abs(ref["virial_c"]).max()
    np.testing.assert_allclose(sim.virial[0], ref["virial_c"], rtol=0, atol=rtol * vscale)


def assert_tconf(sim, ref):
    """``thermo()["T_conf"] = sum_i |F^C_i|^2 / sum_pairs 2 (U'' + 2 U'/r)``."""
    f = ref["forces"]
    np.testing.assert_allclose(sim.thermo()["T_conf"], (f * f).sum() / ref["laplacian"],
                               rtol=1e-11)


def assert_newton(forces, rtol=1e-12):
    total = forces.sum(axis=0)
    assert np.all(np.abs(total) <= rtol * np.abs(forces).sum()), total


# ------------------------------------------------------------------------ conservative forces
def test_soft_two_types(random_state_factory, numpy_pair_forces):
    box, state = fluid(random_state_factory)
    soft = soft_two_types()
    sim = dp.Simulation(state, box, forces=[soft], integrator=VelocityVerlet(DT))
    sim.compute_forces(sim.state.velocities, with_thermostat=False)
    ref = numpy_pair_forces(sim.state, box, [soft])
    assert_matches(sim, ref)
    assert_newton(sim.state.forces)
    assert ref["energy"] > 0
    assert_tconf(sim, ref)


def test_soft_plus_lj(lattice_state_factory, numpy_pair_forces):
    box, state = crystal(lattice_state_factory)
    soft, lj = soft_two_types(), lj_two_types()
    sim = dp.Simulation(state, box, forces=[soft, lj], integrator=VelocityVerlet(DT))
    ref = numpy_pair_forces(sim.state, box, [soft, lj])
    assert_matches(sim, ref)  # the constructor already computed the forces
    assert_newton(sim.state.forces)
    assert_tconf(sim, ref)
    # the two force objects add up
    only_soft = numpy_pair_forces(sim.state, box, [soft])
    only_lj = numpy_pair_forces(sim.state, box, [lj])
    np.testing.assert_allclose(ref["forces"], only_soft["forces"] + only_lj["forces"],
                               atol=1e-12 * np.abs(ref["forces"]).max())


COMBOS = {"soft": ("soft",), "lj": ("lj",), "soft+lj": ("soft", "lj"), "lj+soft": ("lj", "soft"),
          "none": ()}


@pytest.mark.parametrize("combo, with_thermostat",
                         [(c, t) for c in sorted(COMBOS) for t in (False, True) if COMBOS[c] or t])
def test_every_force_combination(combo, with_thermostat, lattice_state_factory,
                                 numpy_pair_forces):
    """One soft, one LJ, both (either order) or none, with and without the thermostat."""
    box, state = crystal(lattice_state_factory, seed=8)
    makers = {"soft": soft_two_types, "lj": lj_two_types}
    forces = [makers[k]() for k in COMBOS[combo]]
    th = thermostat_two_types(exponent=1.5)
    sim = dp.Simulation(state, box, forces=forces, seed=SEED,
                        integrator=VelocityVerlet(DT, thermostat=th if with_thermostat else None))
    sim.compute_forces(sim.state.velocities, with_thermostat=with_thermostat)
    ref = numpy_pair_forces(sim.state, box, forces, th if with_thermostat else None, dt=DT,
                            seed=SEED, step=0)
    np.testing.assert_allclose(sim.state.forces, ref["forces"], rtol=0,
                               atol=1e-12 * np.abs(ref["forces"]).max())
    np.testing.assert_allclose(sim.potential_energy, ref["energy"], rtol=1e-12, atol=0)
    for k in (0, 1):
        want = ref["virial_all"] if k == 1 else ref["virial_c"]
        np.testing.assert_allclose(sim.virial[k], want, rtol=0,
                                   atol=1e-12 * max(np.abs(ref["virial_all"]).max(), 1e-300))
    assert_newton(sim.state.forces)
    if forces:
        assert_tconf(sim, numpy_pair_forces(sim.state, box, forces))


def test_forces_between_rebuilds_with_particles_outside_the_box(random_state_factory,
                                                                numpy_pair_forces):
    """Positions drift out of [lo, lo + L) between rebuilds; the minimum image copes."""
    box, state = fluid(random_state_factory, seed=21)
    soft, th = soft_two_types(), thermostat_two_types(exponent=0.8)
    sim = dp.Simulation(state, box, forces=[soft], integrator=VelocityVerlet(DT, thermostat=th),
                        seed=SEED, skin=0.4)
    rng = np.random.default_rng(4)
    step = rng.normal(size=(sim.state.n, 3))
    step *= 0.19 / np.linalg.norm(step, axis=1)[:, None]  # < skin / 2 for every particle
    sim.state.positions += step
    assert not sim.nlist.needs_rebuild(sim.state)
    outside = (sim.state.positions < 0) | (sim.state.positions >= box.L)
    assert outside.any()
    sim.compute_forces(sim.state.velocities, with_thermostat=True)
    ref = numpy_pair_forces(sim.state, box, [soft], th, dt=DT, seed=SEED, step=0)
    assert_matches(sim, ref)


def test_two_particle_soft_by_hand(two_particle_state_factory):
    """F = a (1 - r/rc) e_ij, U = (a rc / 2)(1 - r/rc)^2, W = r_ij (x) F_ij, by hand."""
    r_vec = np.array([0.3, -0.4, 0.0])  # r = 0.5
    state = two_particle_state_factory(r_vec=r_vec)
    soft = dp.forces.SoftRepulsion()
    soft.params[("A", "A")] = dict(a=20.0, r_cut=1.25)
    box = dp.Box.cubic(5.0)
    sim = dp.Simulation(state, box, forces=[soft], integrator=VelocityVerlet(DT))
    f01 = 20.0 * (1 - 0.5 / 1.25) * r_vec / 0.5  # = 12 * (0.6, -0.8, 0)
    f = sim.state.forces[np.argsort(sim.state.tags)]
    np.testing.assert_allclose(f, [f01, -f01], rtol=1e-14, atol=1e-14)
    np.testing.assert_allclose(sim.potential_energy, 0.5 * 20.0 * 1.25 * 0.6 ** 2, rtol=1e-14)
    w = np.outer(r_vec, f01)
    np.testing.assert_allclose(sim.virial[0], [w[0, 0], w[1, 1], w[2, 2], w[0, 1], w[0, 2],
                                               w[1, 2]], rtol=1e-14, atol=1e-14)
    # pressure from thermo(): (sum m v v + W) / V, diagonal mean
    th = sim.thermo()
    kin = np.einsum("i,ij,ik->jk", sim.state.masses, sim.state.velocities, sim.state.velocities)
    p_tensor = (kin + w) / box.volume
    np.testing.assert_allclose(th["pressure"], np.trace(p_tensor) / 3, rtol=1e-13)
    np.testing.assert_allclose(th["P_xy"], p_tensor[0, 1], rtol=1e-13)
    np.testing.assert_allclose(th["E_pot"], sim.potential_energy, rtol=1e-15)
    # T_conf = sum_i |F_i|^2 / sum_i lap_i U; per particle lap U = U'' + 2 U'/r
    # = a/rc - 2 a (1 - r/rc) / r, the same for both particles of the pair
    lap = 2 * (20.0 / 1.25 - 2 * 20.0 * 0.6 / 0.5)
    np.testing.assert_allclose(th["T_conf"], 2 * f01 @ f01 / lap, rtol=1e-13)
    assert np.isnan(th["pressure_all"])  # no thermostat in the force


def test_pairs_beyond_every_cutoff_contribute_nothing(two_particle_state_factory):
    state = two_particle_state_factory(r_vec=(1.05, 0.0, 0.0))  # inside r_list, outside r_cut
    soft = dp.forces.SoftRepulsion()
    soft.params[("A", "A")] = dict(a=25.0, r_cut=1.0)
    sim = dp.Simulation(state, dp.Box.cubic(5.0), forces=[soft], integrator=VelocityVerlet(DT))
    assert sim.nlist.count.sum() == 1
    assert np.all(sim.state.forces == 0.0)
    assert sim.potential_energy == 0.0 and np.all(sim.virial == 0.0)


# -------------------------------------------------------------------------- thermostat in force
THERMO_CASES = {
    "parallel_gaussian": dict(gamma_perp=0.0, exponent=1.0, noise="gaussian"),
    "parallel_uniform_s": dict(gamma_perp=0.0, exponent=0.5, noise="uniform"),
    "exponent_2": dict(gamma_perp=0.0, exponent=2.0, noise="gaussian"),
}


@pytest.mark.parametrize("name", sorted(THERMO_CASES))
def test_thermostat_forces(name, random_state_factory, numpy_pair_forces):
    box, state = fluid(random_state_factory, seed=7)
    soft = soft_two_types()
    th = thermostat_two_types(**THERMO_CASES[name])
    sim = dp.Simulation(state, box, forces=[soft], integrator=VelocityVerlet(DT, thermostat=th),
                        seed=SEED)
    assert sim._noise_step == 0
    rng = np.random.default_rng(2)
    v_force = sim.state.velocities + 0.3 * rng.normal(size=sim.state.velocities.shape)
    sim.compute_forces(v_force, with_thermostat=True)
    ref = numpy_pair_forces(sim.state, box, [soft], th, velocities=v_force, dt=DT, seed=SEED,
                            step=0)
    assert_matches(sim, ref)
    np.testing.assert_allclose(sim.virial[1], ref["virial_all"], rtol=0,
                               atol=1e-12 * np.abs(ref["virial_all"]).max())
    assert_newton(sim.state.forces)
    # the thermostat part is really there and the velocities passed in were used
    cons = numpy_pair_forces(sim.state, box, [soft])
    assert np.abs(ref["forces"] - cons["forces"]).max() > 1.0
    wrong_v = numpy_pair_forces(sim.state, box, [soft], th, velocities=sim.state.velocities,
                                dt=DT, seed=SEED, step=0)
    assert np.abs(wrong_v["forces"] - ref["forces"]).max() > 1e-3
    assert sim.thermo()["pressure_all"] == pytest.approx(
        (np.trace(np.einsum("i,ij,ik->jk", sim.state.masses, sim.state.velocities,
                            sim.state.velocities)) + ref["virial_all"][:3].sum())
        / (3 * box.volume), rel=1e-12)


@pytest.mark.parametrize("noise", ["gaussian", "uniform"])
def test_transverse_thermostat_forces(noise, random_state_factory, numpy_pair_forces):
    """gamma_perp > 0 in a one-cell box (every pair's list owner is its lower tag).

    In a one-cell box all rows sit in the same cell, sorted by tag, and the list holds j > i,
    so the row that owns a pair is the one with the lower tag, where the reference applies
    ``+x``. (Elsewhere the driver's orientation of ``x`` follows the list owner; see
    :func:`test_transverse_force_independent_of_list_orientation`.)
    """
    box = dp.Box.cubic(2.5)
    state = random_state_factory(box, 40, seed=9, types=("A", "B"), masses=[1.0, 2.0])
    soft = soft_two_types()
    th = thermostat_two_types(gamma_perp=3.0, exponent=0.75, noise=noise)
    sim = dp.Simulation(state, box, forces=[soft], integrator=VelocityVerlet(DT, thermostat=th),
                        seed=SEED)
    sim.compute_forces(sim.state.velocities, with_thermostat=True)
    ref = numpy_pair_forces(sim.state, box, [soft], th, dt=DT, seed=SEED, step=0)
    assert_matches(sim, ref)
    np.testing.assert_allclose(sim.virial[1], ref["virial_all"], rtol=0,
                               atol=1e-12 * np.abs(ref["virial_all"]).max())
    assert_newton(sim.state.forces)
    no_perp = numpy_pair_forces(sim.state, box, [soft], thermostat_two_types(
        gamma_perp=0.0, exponent=0.75, noise=noise), dt=DT, seed=SEED, step=0)
    assert np.abs(no_perp["forces"] - ref["forces"]).max() > 1e-2


def test_noise_step_selects_the_draw(random_state_factory, numpy_pair_forces):
    box, state = fluid(random_state_factory, n=150, seed=12)
    soft, th = soft_two_types(), thermostat_two_types()
    sim = dp.Simulation(state, box, forces=[soft], integrator=VelocityVerlet(DT, thermostat=th),
                        seed=SEED)
    sim._noise_step = 5
    sim.compute_forces(sim.state.velocities, with_thermostat=True)
    ref5 = numpy_pair_forces(sim.state, box, [soft], th, dt=DT, seed=SEED, step=5)
    ref0 = numpy_pair_forces(sim.state, box, [soft], th, dt=DT, seed=SEED, step=0)
    assert_matches(sim, ref5)
    assert np.abs(ref5["forces"] - ref0["forces"]).max() > 1.0


def test_gamma_zero_gives_exactly_conservative_forces(random_state_factory):
    box, state = fluid(random_state_factory, seed=4)
    soft = soft_two_types()
    th = thermostat_two_types(gamma_perp=0.0, scale=0.0)  # gamma = 0 for every pair
    sim = dp.Simulation(state, box, forces=[soft], integrator=VelocityVerlet(DT, thermostat=th),
                        seed=SEED)
    sim.compute_forces(sim.state.velocities, with_thermostat=True)
    f_th, e_th, w_th = sim.state.forces.copy(), sim.potential_energy, sim.virial.copy()
    sim.compute_forces(sim.state.velocities, with_thermostat=False)
    np.testing.assert_array_equal(f_th, sim.state.forces)
    assert e_th == sim.potential_energy
    np.testing.assert_array_equal(w_th[0], sim.virial[0])
    np.testing.assert_array_equal(w_th[1], w_th[0])


def test_with_thermostat_false_ignores_the_thermostat(random_state_factory, numpy_pair_forces):
    box, state = fluid(random_state_factory, n=150, seed=13)
    soft, th = soft_two_types(), thermostat_two_types()
    sim = dp.Simulation(state, box, forces=[soft], integrator=VelocityVerlet(DT, thermostat=th),
                        seed=SEED)
    sim.compute_forces(sim.state.velocities, with_thermostat=False)
    ref = numpy_pair_forces(sim.state, box, [soft])
    assert_matches(sim, ref)
    np.testing.assert_allclose(sim.virial[1], sim.virial[0], rtol=1e-15)
    assert np.isnan(sim.thermo()["pressure_all"])


def test_pure_thermostat_without_conservative_forces(random_state_factory, numpy_pair_forces):
    box, state = fluid(random_state_factory, n=150, seed=14)
    th = thermostat_two_types()
    sim = dp.Simulation(state, box, forces=[], integrator=VelocityVerlet(DT, thermostat=th),
                        seed=SEED)
    ref = numpy_pair_forces(sim.state, box, [], th, dt=DT, seed=SEED, step=0)
    np.testing.assert_allclose(sim.state.forces, ref["forces"], rtol=0,
                               atol=1e-12 * np.abs(ref["forces"]).max())
    assert sim.potential_energy == 0.0 and np.all(sim.virial[0] == 0.0)
    np.testing.assert_allclose(sim.virial[1], ref["virial_all"], rtol=0,
                               atol=1e-12 * np.abs(ref["virial_all"]).max())


def test_shardlow_keeps_thermostat_out_of_the_force(random_state_factory, numpy_pair_forces):
    box, state = fluid(random_state_factory, n=150, seed=15)
    soft, th = soft_two_types(), thermostat_two_types()
    sim = dp.Simulation(state, box, forces=[soft], integrator=Shardlow(DT, thermostat=th),
                        seed=SEED)
    assert_matches(sim, numpy_pair_forces(sim.state, box, [soft]))
    assert np.isnan(sim.thermo()["pressure_all"])


# ------------------------------------------------------------------------------------- bugs
def _two_particle_forces_by_tag(shift, gamma_perp):
    """Thermostat forces on tags (0, 1) for a fixed relative geometry translated by ``shift``."""
    box = dp.Box.cubic(8.0)
    pos = np.array([[1.3, 3.3, 4.0], [1.9, 2.9, 4.0]]) + shift  # r_01 = (-0.6, 0.4, 0)
    vel = np.array([[0.3, -0.2, 0.5], [-0.1, 0.4, 0.2]])
    state = dp.state_from_arrays(pos % 8.0, vel)
    th = dp.forces.DPDThermostat(kT=1.0)
    th.params[("A", "A")] = dict(gamma=4.5, gamma_perp=gamma_perp)
    sim = dp.Simulation(state, box, integrator=VelocityVerlet(DT, thermostat=th), seed=3)
    sim.compute_forces(sim.state.velocities, with_thermostat=True)
    owner = int(sim.state.tags[np.flatnonzero(sim.nlist.count)[0]])
    return owner, sim.state.forces[np.argsort(sim.state.tags)]


def test_parallel_force_independent_of_list_orientation():
    o1, f1 = _two_particle_forces_by_tag(np.zeros(3), 0.0)
    # y cells of 8/3 (the colourable 5 x 3 x 4 grid): the shift moves tag 1 (y = 2.6) to a
    # lower cell than tag 0 (y = 3.0)
    o2, f2 = _two_particle_forces_by_tag(np.array([0.0, -0.3, 0.0]), 0.0)
    assert o1 != o2  # the translation changes which row owns the pair
    np.testing.assert_allclose(f1, f2, rtol=0, atol=1e-12)


def test_transverse_force_independent_of_list_orientation():
    """Translating a pair changes which row owns it, but must not change the forces."""
    o1, f1 = _two_particle_forces_by_tag(np.zeros(3), 2.0)
    o2, f2 = _two_particle_forces_by_tag(np.array([0.0, -0.3, 0.0]), 2.0)
    assert o1 != o2
    np.testing.assert_allclose(f1, f2, rtol=0, atol=1e-12)
