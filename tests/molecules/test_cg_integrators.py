"""Bonded DPD chains under every integrator family, and the bonded pair exclusions.

20 chains of 10 soft beads (``a = 25``, density 3, tags unrelated to rows): the bonded forces
are part of every force evaluation (``Simulation.compute_forces``, and the SDPD force loop),
so the schemes that conserve momentum keep doing so, NVE conserves the energy including the
bonds, and the bonds stay finite. The exclusion modes change the neighbour list exactly as
documented: ``"bonds"`` leaves out the bonded pairs only, ``"none"`` nothing.
"""

import math

import numpy as np
import pytest

import dissipy as dp
from dissipy.errors import SimulationError
from dissipy.molecules.topology import Topology
from dissipy.statelaws import IdealLaw, StateLaws

from cg_chains import bond_lengths, chain_simulation, chain_state, chain_topology, soft


def dpd_thermostat():
    th = dp.forces.DPDThermostat(kT=1.0)
    th.params[("A", "A")] = dict(gamma=4.5, r_cut=1.0)
    return th


def dpde_integrator(dt, scheme=dp.dynamics.DPDEShardlow):
    th = dp.forces.DPDEThermostat()
    th.params[("A", "A")] = dict(sigma=3.0, kappa=1.0, r_cut=1.0)
    return scheme(dt, th, StateLaws({"A": IdealLaw(10.0)}))


INTEGRATORS = {
    "velocity_verlet": (lambda: dp.dynamics.VelocityVerlet(0.02, dpd_thermostat()), True),
    "shardlow": (lambda: dp.dynamics.Shardlow(0.04, dpd_thermostat()), True),
    "dpde_shardlow": (lambda: dpde_integrator(0.01), True),
    # (before 25 December 2026 this scheme left the bonds out of its forces)
    "dpde_verlet": (lambda: dpde_integrator(0.01, dp.dynamics.DPDEVerlet), True),
    "langevin": (lambda: dp.dynamics.LangevinBAOAB(0.02, kT=1.0, gamma=1.0), False),
}


@pytest.mark.parametrize("bond, angle, exclusions", [("harmonic", None, "none"),
                                                     ("fene", "cosine", "none")])
@pytest.mark.parametrize("name", list(INTEGRATORS))
def test_chains_under_each_integrator(name, bond, angle, exclusions):
    make, conserves = INTEGRATORS[name]
    integ = make()
    if name.startswith("dpde_"):
        box, state, bonds, angles = chain_state(bond_length=0.5)
        dp.set_internal_temperature(state, integ.laws, 1.0, seed=4)
        sim = dp.Simulation(state, box, forces=[soft()], integrator=integ, seed=11,
                            topology=chain_topology(bonds, angles, bond, angle, exclusions))
    else:
        sim = chain_simulation(integ, bond, angle, exclusions, bond_length=0.5)
    p0 = sim.state.total_momentum()
    e_bonded0 = sim.bonded_forces(np.zeros_like(sim.state.forces))
    assert e_bonded0 > 0.0
    sim.run(150)
    lengths = bond_lengths(sim)
    assert np.all(np.isfinite(lengths)) and lengths.max() < 3.0
    if bond == "fene":
        assert lengths.max() < 2.0  # r_max
    assert 0.3 < lengths.mean() < 1.5
    th = sim.thermo()
    assert np.isfinite(th["E_pot"])
    if name.startswith("dpde_"):  # energy conserving: E_pot + E_kin + sum eps, bonds included
        assert abs(th["E_drift"]) < 2.5e-3  # the Verlet error of the relaxing start (dt^2)
    else:
        assert 0.5 < th["T_kin"] < 2.0  # kT = 1 after a transient
    if conserves:
        np.testing.assert_allclose(sim.state.total_momentum(), p0, atol=1e-10)
    else:
        assert np.abs(sim.state.total_momentum() - p0).max() > 1e-6


def test_nve_conserves_energy_with_bonds_and_angles():
    """No thermostat: E_pot (pairs + FENE/WCA + cosine angles) + E_kin is conserved to the
    Verlet error, which shrinks as dt^2."""
    drifts = []
    for dt in (0.005, 0.0025):
        sim = chain_simulation(dp.dynamics.VelocityVerlet(dt), "fene_wca", "cosine", "bonds",
                               bond_length=0.97)
        e0 = sim.thermo()["E_total"]
        errs = []
        for _ in range(10):
            sim.run(int(round(0.05 / dt)))
            errs.append(abs(sim.thermo()["E_total"] - e0) / abs(e0))
        drifts.append(max(errs))
    assert drifts[0] < 2e-3
    assert 2.5 < drifts[0] / drifts[1] < 6.0


def test_sdpd_chains_include_bonded_forces():
    """SDPD particles bonded into chains along z: the force loop adds the bonds (momentum
    conserved, E_total of the SDPD thermo includes the bond energy and is conserved)."""
    from dissipy.sdpd import SDPDModel, SDPDShardlow, Tait, fluid_state, smoothing_length
    eos = Tait(density=1.0, sound_speed=10.0, exponent=7.0, heat_capacity=100.0)
    model = SDPDModel(smoothing_length(1.0, 1.0, 2.5), {"F": eos},
                      viscosity={"eta": 2.0, "zeta": 0.0})
    box = dp.Box([7.0, 7.0, 10.0])
    state = fluid_state(box, model, 1.0, 1.0, 0.05, seed=1)
    assert state.n == 490
    # the lattice rows run along z first: chains of 10 consecutive rows, spacing 1
    n = state.n
    mol = np.arange(n) // 10
    state = dp.State(state.positions, state.velocities, state.masses, state.typeid,
                     state.type_names, internal_energy=state.internal_energy, molecule=mol)
    first = np.arange(n).reshape(-1, 10)
    bonds = np.stack([first[:, :-1].ravel(), first[:, 1:].ravel()], axis=1)
    topo = Topology(bonds, ["b"] * len(bonds),
                    bond_params={"b": {"k": 20.0, "r0": 0.8}}, exclusions="none")
    sim = dp.Simulation(state, box, integrator=SDPDShardlow(0.01, model), seed=3,
                        topology=topo)
    p0 = sim.state.total_momentum()
    th0 = sim.thermo()
    # every bond stretched by 0.2 at the start: E_bonded = 441 * 20/2 * 0.04
    assert th0["E_pot"] == pytest.approx(441 * 10.0 * 0.04, rel=1e-9)
    sim.run(100)
    th = sim.thermo()
    np.testing.assert_allclose(sim.state.total_momentum(), p0, atol=1e-10)
    assert th["E_pot"] < th0["E_pot"]  # the bonds relaxed: energy went elsewhere
    assert abs(th["E_drift"]) < 1e-4
    assert np.all(np.isfinite(bond_lengths(sim)))


def test_fene_overstretch_is_a_clear_simulation_error():
    box, state, bonds, angles = chain_state(n_chains=2, n_beads=5, density=0.1, bond_length=0.9)
    topo = chain_topology(bonds, angles, "fene_wca")  # r_max = 1.5
    sim = dp.Simulation(state, box, forces=[soft()], integrator=dp.dynamics.VelocityVerlet(0.01),
                        topology=topo)
    s = sim.state
    # pull the tag of bond 3's second site 1.6 away from its partner
    ti, tj = (int(t) for t in bonds[3])
    s.positions[sim.row_of_tag[tj]] = s.positions[sim.row_of_tag[ti]] + [1.6, 0.0, 0.0]
    sim._noise_step = 7
    with pytest.raises(SimulationError, match=rf"step 7: FENE bond 3 \(tags {ti} and {tj}, "
                                              r"type 'b'\) stretched to r = 1.6 >= r_max = 1.5"
                       ) as info:
        sim.compute_forces(s.velocities, with_thermostat=False)
    assert info.value.kind == "force" and info.value.step == 7


def test_fene_overstretched_start_fails_before_running():
    box, state, bonds, angles = chain_state(n_chains=2, n_beads=5, density=0.1, bond_length=1.7)
    with pytest.raises(SimulationError, match=r"step 0: FENE bond 0 .* >= r_max = 1.5"):
        dp.Simulation(state, box, forces=[soft()], integrator=dp.dynamics.VelocityVerlet(0.01),
                      topology=chain_topology(bonds, angles, "fene_wca"))


# ----------------------------------------------------------------------------- exclusions
def _listed_tag_pairs(sim):
    s, nl = sim.state, sim.nlist
    return {tuple(sorted((int(s.tags[i]), int(s.tags[j])))) for i in range(s.n)
            for j in nl.nbr[i, :nl.count[i]].tolist()}


def _tag_pairs_within(sim, r):
    s = sim.state
    d = s.positions[:, None, :] - s.positions[None, :, :]
    d -= sim.box.L * np.round(d / sim.box.L)
    close = np.triu((d ** 2).sum(axis=-1) < r * r, k=1)
    i, j = np.nonzero(close)
    return {tuple(sorted((int(s.tags[a]), int(s.tags[b])))) for a, b in zip(i, j)}


@pytest.mark.parametrize("exclusions", ["bonds", "none", "molecule"])
def test_neighbor_list_exclusions(exclusions):
    sim = chain_simulation(dp.dynamics.Shardlow(0.04, dpd_thermostat()),
                           exclusions=exclusions, bond_length=0.5)
    bonded = {tuple(sorted(map(int, b))) for b in sim.bonded["bonds"]}
    for _ in range(2):  # at the start, and after rebuilds (rows permuted)
        listed = _listed_tag_pairs(sim)
        within = _tag_pairs_within(sim, sim.nlist.r_list)
        mol = dict(zip(sim.state.tags.tolist(), sim.state.molecule.tolist()))
        same = {p for p in within if mol[p[0]] == mol[p[1]]}
        assert len(bonded & within) > 100  # most bonds in range
        assert len(same - bonded) > 20  # non-bonded pairs of one chain in range
        if exclusions == "bonds":
            assert listed == within - bonded
            assert not listed & bonded and (same - bonded) <= listed
        elif exclusions == "none":
            assert listed == within and (bonded & within) <= listed
        else:
            assert listed == within - same
        builds = sim.nlist.builds
        sim.run(30)
        assert sim.nlist.builds > builds
        sim.update_neighbors(force=True)  # compare with the pairs in range at a build


def test_bonds_exclusion_removes_exactly_the_bonded_pair_energy():
    """Same configuration under "none" and "bonds": the pair energies differ by the soft
    repulsion U = a r_c (1 - r/r_c)^2 / 2 of the bonded pairs (r < r_c)."""
    integ = dp.dynamics.VelocityVerlet(0.01)
    sims = {x: chain_simulation(integ, exclusions=x, bond_length=0.6) for x in ("none", "bonds")}
    e_bond = {x: s.bonded_forces(np.zeros_like(s.state.forces)) for x, s in sims.items()}
    assert e_bond["none"] == pytest.approx(e_bond["bonds"], rel=1e-14)
    r = bond_lengths(sims["none"])
    u = 0.5 * 25.0 * np.where(r < 1.0, (1.0 - r) ** 2, 0.0).sum()
    assert u > 1.0
    pair = {x: s.potential_energy - e_bond[x] for x, s in sims.items()}
    assert pair["none"] - pair["bonds"] == pytest.approx(u, rel=1e-10)
    assert math.isfinite(pair["bonds"])
