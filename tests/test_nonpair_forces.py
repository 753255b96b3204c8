"""Every registered integrator's force evaluation adds the forces besides the pairs.

``Simulation.add_nonpair_forces`` (bonds and angles, then the modifiers) is the one place the
force loops add them; a scheme whose loop left it out once lost its bonds (``dpde_verlet``,
before 25 December 2026). For every integrator of :data:`dissipy.dynamics.registry.ENTRIES`
two simulations of the same system are built: one with a harmonic bond of ``k = 40`` between
two sites and a modifier pushing a third one by a constant force, the other with the same
bond at ``k = 0`` and no modifier. The difference of their forces after the first force
evaluation (the constructor's ``initial_forces``, which takes the integrator's own force
loop) must be the hand-computed bond force on the two sites and the modifier's force, and
nothing elsewhere; the difference of their potential energies the bond energy (plus the
modifier's, except for the SDPD schemes, whose potential energy is the bonded one). The
adaptive-resolution integrator (group ``"coupled"``) has neither yet: it refuses both when
the simulation is built, which the last test checks.
"""

import pathlib
import sys

import numpy as np
import pytest

import dissipy as dp
from dissipy.dynamics import registry
from dissipy.dynamics.modifiers import Modifier
from dissipy.molecules.topology import Topology
from dissipy.statelaws import IdealLaw, StateLaws

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent / "molecules"))
from cg_chains import chain_state, soft  # noqa: E402

K, R0 = 40.0, 0.3
PUSH = np.array([1.5, -2.0, 0.25])
PUSH_ENERGY = 0.75


class Push(Modifier):
    """A constant force ``PUSH`` on the particle of tag ``tag``; energy ``PUSH_ENERGY``."""

    name = "push"

    def __init__(self, tag):
        self.tag = tag

    def extra_forces(self, sim, forces) -> float:
        forces[np.flatnonzero(sim.state.tags == self.tag)[0]] += PUSH
        return PUSH_ENERGY


def _dpd_thermostat():
    th = dp.forces.DPDThermostat(kT=1.0)
    th.params[("A", "A")] = dict(gamma=4.5, r_cut=1.0)
    return th


def _integrator(name):
    group, cls = registry.group_of(name), registry.IntegratorRegistry()[name]
    if group == "dpd":
        return cls(0.01, _dpd_thermostat())
    if group == "langevin":
        return cls(0.01, kT=1.0, gamma=1.0)
    if group == "dpde":
        th = dp.forces.DPDEThermostat()
        th.params[("A", "A")] = dict(sigma=3.0, kappa=1.0, r_cut=1.0)
        return cls(0.01, th, StateLaws({"A": IdealLaw(10.0)}))
    from dissipy.sdpd import SDPDModel, Tait, smoothing_length
    eos = Tait(density=1.0, sound_speed=10.0, exponent=7.0, heat_capacity=100.0)
    model = SDPDModel(smoothing_length(1.0, 1.0, 2.5), {"A": eos},
                      viscosity={"eta": 2.0, "zeta": 0.0})
    return cls(0.01, model)


def _system(name):
    """``(box, state, forces, tags of the bond's sites, tag pushed)``."""
    if registry.group_of(name) != "sdpd":
        box, state, _, _ = chain_state(n_chains=10, bond_length=0.5, seed=2)
        return box, state, [soft()], (state.tags[0], state.tags[3]), state.tags[7]
    from dissipy.sdpd import fluid_state
    box = dp.Box([7.0, 7.0, 7.0])
    s = fluid_state(box, _integrator(name).model, 1.0, 1.0, 0.05, seed=1, type_name="A")
    state = dp.State(s.positions, s.velocities, s.masses, s.typeid, s.type_names,
                     internal_energy=s.internal_energy, molecule=np.arange(s.n) // 7)
    return box, state, [], (state.tags[0], state.tags[3]), state.tags[5]


def _simulation(name, k, push):
    box, state, forces, (a, b), pushed = _system(name)
    integ = _integrator(name)
    if registry.group_of(name) == "dpde":
        dp.set_internal_temperature(state, integ.laws, 1.0, seed=4)
    topo = Topology([[a, b]], ["b"], bond_params={"b": {"k": k, "r0": R0}},
                    exclusions="none")
    sim = dp.Simulation(state, box, forces=forces, integrator=integ, seed=7, topology=topo,
                        modifiers=[Push(pushed)] if push else [])
    return sim, (a, b), pushed


def _by_tag(sim, tag):
    return int(np.flatnonzero(sim.state.tags == tag)[0])


#: the integrators that run bonds and modifiers (adaptive resolution refuses them)
NONPAIR = tuple(n for n in registry.names() if registry.group_of(n) != "coupled")


@pytest.mark.parametrize("name", NONPAIR)
def test_force_evaluation_adds_bonds_and_modifiers(name):
    sim, (a, b), pushed = _simulation(name, K, push=True)
    ref, _, _ = _simulation(name, 0.0, push=False)
    order, order_ref = np.argsort(sim.state.tags), np.argsort(ref.state.tags)
    np.testing.assert_array_equal(sim.state.positions[order], ref.state.positions[order_ref])
    diff = sim.state.forces[order] - ref.state.forces[order_ref]
    # the bond by hand: F_a = -k (r - r0) r_ab / r (minimum image), F_b = -F_a
    q = sim.state.positions
    r_ab = q[_by_tag(sim, a)] - q[_by_tag(sim, b)]
    r_ab -= sim.box.L * np.round(r_ab / sim.box.L)
    r = np.linalg.norm(r_ab)
    f_a = -K * (r - R0) * r_ab / r
    expected = np.zeros_like(diff)
    sorted_tags = sim.state.tags[order]
    expected[np.searchsorted(sorted_tags, a)] += f_a
    expected[np.searchsorted(sorted_tags, b)] -= f_a
    expected[np.searchsorted(sorted_tags, pushed)] += PUSH
    scale = np.abs(ref.state.forces).max()
    np.testing.assert_allclose(diff, expected, rtol=0, atol=1e-12 * scale)
    assert np.abs(f_a).max() > 1.0  # the bond is stretched: its force is resolved
    e_bond = 0.5 * K * (r - R0) ** 2
    e_mod = 0.0 if registry.group_of(name) == "sdpd" else PUSH_ENERGY
    assert sim.potential_energy - ref.potential_energy == pytest.approx(e_bond + e_mod,
                                                                        rel=1e-9, abs=1e-9)


def test_the_coupled_integrator_refuses_bonds_and_modifiers():
    from dissipy.coupling import CoupledVerletIntegrator, ResolutionWeight, mean_field_model

    def integ():
        model = mean_field_model(ResolutionWeight(1.6, 0.5, 0.8), 25.0, 1.0, 50.0, 1.4)
        return CoupledVerletIntegrator(0.01, model, temperature=1.0)

    box, state, _, _ = chain_state(n_chains=10, bond_length=0.5, seed=2)
    state.internal_energy = np.full(state.n, 50.0)
    with pytest.raises(dp.InputError, match="modifiers"):
        dp.Simulation(state.copy(), box, integrator=integ(), modifiers=[Push(state.tags[7])])
    topo = Topology([[state.tags[0], state.tags[3]]], ["b"],
                    bond_params={"b": {"k": K, "r0": R0}}, exclusions="none")
    with pytest.raises(dp.InputError, match="no topology"):
        dp.Simulation(state.copy(), box, integrator=integ(), topology=topo)
