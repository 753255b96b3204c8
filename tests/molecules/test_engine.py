"""The fine-grained reference engine: molecules in a Simulation, exclusions, observables.

References: brute-force O(N^2) minimum-image pair forces between sites of *different*
molecules (conftest ``numpy_pair_forces`` restricted by molecule) plus the NumPy bonded
references of :mod:`dissipy.molecules.bonded`; kinetic-energy identities; hand-made cases.
"""

import math

import numpy as np
import pytest

import dissipy as dp
from dissipy.dynamics.minimize import relax_overlaps
from dissipy.errors import InputError
from dissipy.molecules.bonded import harmonic_angles_reference, harmonic_bonds_reference
from dissipy.molecules.builders import molecular_liquid
from dissipy.molecules.observables import (bonded_energy_per_molecule, centres_of_mass,
                                           internal_energies, kinetic_split)
from dissipy.molecules.template import MoleculeTemplate
from dissipy.molecules.topology import Topology

R0, THETA0 = 0.6, 109.0


def bent_triatomic(k_bond=200.0, k_angle=50.0):
    a = math.radians(THETA0 / 2)
    return MoleculeTemplate(
        ["B", "A", "B"], [1.0, 2.0, 1.0],
        [[-R0 * math.sin(a), R0 * math.cos(a), 0.0], [0.0, 0.0, 0.0],
         [R0 * math.sin(a), R0 * math.cos(a), 0.0]],
        bonds=[(0, 1, "b"), (1, 2, "b")], angles=[(0, 1, 2, "a")],
        bond_params={"b": {"k": k_bond, "r0": R0}},
        angle_params={"a": {"k": k_angle, "theta0": THETA0}})


def lj_force(r_cut=2.0):
    lj = dp.forces.LennardJones()
    for pair in (("A", "A"), ("A", "B"), ("B", "B")):
        lj.params[pair] = dict(epsilon=1.0, sigma=0.9, r_cut=r_cut)
    return lj


def small_liquid(n_mol=40, density=0.2, temperature=1.5, seed=3, integrator=None):
    state, box, topo = molecular_liquid(bent_triatomic(), n_mol, density, temperature, seed)
    integ = integrator or dp.dynamics.VelocityVerlet(0.002)
    sim = dp.Simulation(state, box, forces=[lj_force()], integrator=integ, seed=1,
                        skin=0.3, topology=topo)
    return sim


def test_builder_geometry_and_ids():
    tmpl = bent_triatomic()
    state, box, topo = molecular_liquid(tmpl, 27, 0.1, 1.0, seed=5)
    assert state.n == 81
    assert box.volume == pytest.approx(27 / 0.1)
    assert np.array_equal(state.molecule, np.repeat(np.arange(27), 3))
    q = state.positions  # unwrapped at this point: molecules are whole
    r = np.linalg.norm(q[topo.bonds[:, 0]] - q[topo.bonds[:, 1]], axis=1)
    assert np.allclose(r, R0, atol=1e-12)
    mom = (state.masses[:, None] * state.velocities).sum(axis=0)
    assert np.allclose(mom, 0.0, atol=1e-12)


def test_neighbor_list_has_no_intramolecular_pairs(numpy_pairs_within):
    sim = small_liquid()
    s = sim.state
    listed = {(min(i, j), max(i, j)) for i in range(s.n)
              for j in sim.nlist.nbr[i, :sim.nlist.count[i]].tolist()}
    expected = {(i, j) for i, j in numpy_pairs_within(s.positions, sim.box, sim.nlist.r_list)
                if s.molecule[i] != s.molecule[j]}
    assert listed == expected


def test_forces_match_bruteforce(numpy_pair_forces):
    sim = small_liquid()
    s = sim.state
    sim.compute_forces(s.velocities, with_thermostat=False)
    ref = numpy_pair_forces(s, sim.box, [lj_force()])
    # the pair reference counts every pair; remove the intramolecular ones, molecule by
    # molecule
    f_intra = np.zeros((s.n, 3))
    e_intra = 0.0
    for m in np.unique(s.molecule):
        rows = np.flatnonzero(s.molecule == m)
        sub = dp.State(s.positions[rows], s.velocities[rows], s.masses[rows], s.typeid[rows],
                       s.type_names)
        part = numpy_pair_forces(sub, sim.box, [lj_force()])
        f_intra[rows] += part["forces"]
        e_intra += part["energy"]
    b = sim.bonded
    eb, fb, _ = harmonic_bonds_reference(s.positions, sim.box.L, sim.box.periodic_array,
                                         sim.row_of_tag, b["bonds"], b["bond_type"],
                                         b["bond_params"])
    ea, fa, _ = harmonic_angles_reference(s.positions, sim.box.L, sim.box.periodic_array,
                                          sim.row_of_tag, b["angles"], b["angle_type"],
                                          b["angle_params"])
    expected = ref["forces"] - f_intra + fb + fa
    assert np.allclose(s.forces, expected, rtol=1e-10, atol=1e-9)
    assert sim.potential_energy == pytest.approx(ref["energy"] - e_intra + eb + ea, rel=1e-10)


def test_nve_conserves_energy_and_momentum():
    sim = small_liquid(n_mol=60, density=0.2)
    relax_overlaps(sim)
    e0 = sim.thermo()["E_total"]
    p0 = sim.state.total_momentum()
    energies = []
    for _ in range(10):
        sim.run(20)
        energies.append(sim.thermo()["E_total"])
    ke = sim.state.kinetic_energy()
    # velocity Verlet at dt = 0.002 (bond period ~ 0.3): fluctuations far below k_B T per site
    assert np.max(np.abs(np.array(energies) - e0)) < 2e-3 * ke
    assert np.allclose(sim.state.total_momentum(), p0, atol=1e-10)


def test_relax_overlaps_lowers_the_largest_force():
    state, box, topo = molecular_liquid(bent_triatomic(), 64, 0.35, 1.0, seed=2)
    sim = dp.Simulation(state, box, forces=[lj_force()],
                        integrator=dp.dynamics.VelocityVerlet(0.002), skin=0.3, topology=topo)
    f0 = np.abs(sim.state.forces).max()
    out = relax_overlaps(sim, force_tolerance=100.0)
    assert out["max_force"] <= 100.0 < f0
    assert np.abs(sim.state.forces).max() <= 100.0 * 1.0001


def test_kinetic_split_identity_and_temperatures():
    sim = small_liquid()
    s = sim.state
    split = kinetic_split(s)
    assert split["KE_ext"] + split["KE_int"] == pytest.approx(s.kinetic_energy(), rel=1e-12)
    # a rigid translation of everything changes only the external part
    ke_int = split["KE_int"]
    s.velocities += np.array([0.3, -0.1, 0.2])
    assert kinetic_split(s)["KE_int"] == pytest.approx(ke_int, rel=1e-12)


def test_centres_of_mass_across_the_boundary():
    tmpl = bent_triatomic()
    state, box, topo = molecular_liquid(tmpl, 8, 0.05, 1.0, seed=1)
    state.positions[:3] += -state.positions[1] + np.array([0.05, 0.05, 0.05])
    sim = dp.Simulation(state, box, forces=[lj_force()],
                        integrator=dp.dynamics.VelocityVerlet(0.002), skin=0.3, topology=topo)
    s = sim.state  # wrapped now: molecule 0 straddles the corner
    frame = centres_of_mass(s, sim.box)
    rows = np.flatnonzero(s.molecule == 0)
    q = s.unwrapped_positions(sim.box)[rows]
    com = (s.masses[rows, None] * q).sum(axis=0) / s.masses[rows].sum()
    assert np.allclose(frame.positions[0], np.mod(com, box.L), atol=1e-12)
    # bonded forces cancel inside a molecule: total force on all molecules is zero
    assert np.allclose(frame.forces.sum(axis=0), 0.0, atol=1e-9)
    assert frame.masses[0] == pytest.approx(4.0)


def test_internal_energies_sum_to_internal_kinetic_plus_bonded():
    sim = small_liquid()
    eps = internal_energies(sim)
    s, b = sim.state, sim.bonded
    eb, _, _ = harmonic_bonds_reference(s.positions, sim.box.L, sim.box.periodic_array,
                                        sim.row_of_tag, b["bonds"], b["bond_type"],
                                        b["bond_params"])
    ea, _, _ = harmonic_angles_reference(s.positions, sim.box.L, sim.box.periodic_array,
                                         sim.row_of_tag, b["angles"], b["angle_type"],
                                         b["angle_params"])
    assert bonded_energy_per_molecule(sim).sum() == pytest.approx(eb + ea, rel=1e-10)
    assert eps.sum() == pytest.approx(kinetic_split(s)["KE_int"] + eb + ea, rel=1e-10)


def test_langevin_equipartition_of_internal_and_external():
    """Langevin at T: T_ext and T_int (kinetic) both relax to T.

    60 molecules, 3000 steps of 0.004 sampled every 50: each sample of T_ext has a relative
    spread sqrt(2/(3*60)) ~ 0.1; 50 samples 0.2 time units apart (friction 2, so nearly
    independent) give a standard error ~ 0.015 T; the tolerance 0.06 T is four of them.
    """
    integ = dp.dynamics.LangevinBAOAB(0.004, kT=1.5, gamma=2.0)
    sim = small_liquid(n_mol=60, integrator=integ)
    relax_overlaps(sim)
    sim.run(600)
    t_ext, t_int = [], []
    for _ in range(50):
        sim.run(50)
        split = kinetic_split(sim.state)
        t_ext.append(split["T_ext"])
        t_int.append(split["T_int"])
    assert np.mean(t_ext) == pytest.approx(1.5, rel=0.06)
    assert np.mean(t_int) == pytest.approx(1.5, rel=0.03)


def test_topology_errors_name_the_problem():
    tmpl = bent_triatomic()
    state, box, topo = molecular_liquid(tmpl, 4, 0.05, 1.0, seed=1)
    bad = Topology([[0, 99]], ["b"], bond_params={"b": {"k": 1.0, "r0": 1.0}})
    with pytest.raises(InputError, match=r"bonds\[0\].*99"):
        bad.compile(state)
    across = Topology([[0, 3]], ["b"], bond_params={"b": {"k": 1.0, "r0": 1.0}})
    with pytest.raises(InputError, match="different molecules"):
        across.compile(state)
    unset = Topology([[0, 1]], ["x"])
    with pytest.raises(InputError, match="bond types.*'x'"):
        unset.compile(state)
    angle = Topology(angles=[[0, 1, 2]], angle_types=["a"],
                     angle_params={"a": {"k": 1.0, "theta0": 200.0}})
    with pytest.raises(InputError, match="theta0"):
        angle.compile(state)
    plain = dp.State(state.positions, state.velocities, state.masses, state.typeid,
                     state.type_names)
    with pytest.raises(InputError, match="molecule"):
        dp.Simulation(plain, box, forces=[lj_force(1.0)],
                      integrator=dp.dynamics.VelocityVerlet(0.002), topology=topo)


def test_template_errors():
    with pytest.raises(InputError, match="masses"):
        MoleculeTemplate(["A", "B"], [1.0, -1.0], [[0, 0, 0], [1, 0, 0]])
    with pytest.raises(InputError, match=r"bonds\[0\]"):
        MoleculeTemplate(["A", "B"], [1.0, 1.0], [[0, 0, 0], [1, 0, 0]], bonds=[(0, 5, "b")])
    with pytest.raises(InputError, match="positions"):
        MoleculeTemplate(["A", "B"], [1.0, 1.0], [[0, 0, 0]])
