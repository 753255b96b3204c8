"""SDPD density and conservative forces: kernels vs NumPy, Hamiltonian structure."""

import numpy as np
import pytest

import dissipy as dp
from dissipy.neighbor.verlet import NeighborList
from dissipy.sdpd import IdealGas, SDPDModel, Tait
from dissipy.sdpd.loops import (isentropic_energy, particle_entropy, particle_state,
                                sdpd_density, sdpd_forces)
from dissipy.sdpd.smoothing import KERNELS
from dissipy.state.builders import state_from_arrays

from sdpd_reference import density as ref_density
from sdpd_reference import forces as ref_forces

L = 5.0
H = 1.6


def _system(n=60, seed=3):
    rng = np.random.default_rng(seed)
    pos = rng.uniform(0, L, (n, 3))
    masses = rng.uniform(0.8, 1.2, n)
    state = state_from_arrays(pos, masses=masses)
    box = dp.Box([L, L, L])
    nl = NeighborList(H, 0.3)
    nl.build(state, box)
    return state, box, nl


@pytest.mark.parametrize("name", sorted(KERNELS))
def test_density_and_forces_match_numpy(name):
    s, box, nl = _system()
    k = KERNELS[name]
    rho = np.empty(s.n)
    cut = np.full((1, 1), H * H)
    sdpd_density(s.positions, s.masses, s.typeid, box.L, box.periodic_array, nl.nbr, nl.count,
                 cut, k, H, rho, nl.schedule)
    np.testing.assert_allclose(rho, ref_density(s.positions, s.masses, L, name, H), rtol=1e-12)
    P = np.random.default_rng(1).uniform(0.5, 2.0, s.n)
    f = np.empty((s.n, 3))
    w = np.empty(6)
    sdpd_forces(s.positions, s.masses, s.typeid, box.L, box.periodic_array, nl.nbr, nl.count,
                cut, k, H, rho, P, f, w, nl.schedule)
    f_ref, w_ref = ref_forces(s.positions, s.masses, L, name, H, rho, P)
    np.testing.assert_allclose(f, f_ref, rtol=1e-10, atol=1e-12 * np.abs(f_ref).max())
    np.testing.assert_allclose(w, w_ref, rtol=1e-10, atol=1e-12 * np.abs(w_ref).max())
    np.testing.assert_allclose(f.sum(axis=0), 0.0, atol=1e-12 * np.abs(f).max() * s.n)


def _internal_energy_at(pos, s, box, model, S, arrays):
    """sum_i eps_i(S_i, rho_i(q)) for positions ``pos`` (NumPy density)."""
    rho = ref_density(pos, s.masses, L, model.kernel_name, model.h)
    eps = np.empty(s.n)
    isentropic_energy(S, rho, s.masses, s.typeid, arrays["kind"], arrays["row"],
                      arrays["table"], np.zeros(s.n, bool), eps)
    return eps.sum()


@pytest.mark.parametrize("eos", [IdealGas(50.0, 1.0), Tait(density=1.0, sound_speed=3.0,
                                                            heat_capacity=50.0)])
def test_forces_are_minus_gradient_at_fixed_entropy(eos):
    """F_i = -d/dq_i sum_j eps_j(S_j, rho_j(q)): the conservative part is Hamiltonian."""
    s, box, _ = _system(n=50, seed=5)
    s.masses[:] = 1.0
    model = SDPDModel(H, {"A": eos}, viscosity={"eta": 1.0})
    arrays = model.compile(s)
    rho = ref_density(s.positions, s.masses, L, "lucy", H)
    eps = np.array([eos.energy(np.array([0.7]), np.array([r]), 1.0)[0] for r in rho])
    S = np.empty(s.n)
    particle_entropy(eps, rho, s.masses, s.typeid, arrays["kind"], arrays["row"],
                     arrays["table"], S)
    T, P, C = np.empty(s.n), np.empty(s.n), np.empty(s.n)
    nbad, _ = particle_state(eps, rho, s.masses, s.typeid, arrays["kind"], arrays["row"],
                             arrays["table"], T, P, C)
    assert nbad == 0
    np.testing.assert_allclose(T, 0.7, rtol=1e-10)
    f, _ = ref_forces(s.positions, s.masses, L, "lucy", H, rho, P)
    d = 1e-5
    for i, a in [(0, 0), (7, 1), (23, 2)]:
        plus, minus = s.positions.copy(), s.positions.copy()
        plus[i, a] += d
        minus[i, a] -= d
        grad = (_internal_energy_at(plus, s, box, model, S, arrays)
                - _internal_energy_at(minus, s, box, model, S, arrays)) / (2 * d)
        assert -grad == pytest.approx(f[i, a], rel=1e-6, abs=1e-8 * np.abs(f).max())


def test_particle_state_flags_invalid_energy():
    s, _, _ = _system(n=5)
    s.masses[:] = 1.0
    model = SDPDModel(H, {"A": IdealGas(50.0, 1.0)}, viscosity={"eta": 1.0})
    a = model.compile(s)
    eps = np.array([1.0, 2.0, -1.0, 3.0, -2.0])
    T, P, C = np.empty(5), np.empty(5), np.empty(5)
    nbad, first = particle_state(eps, np.ones(5), s.masses, s.typeid, a["kind"], a["row"],
                                 a["table"], T, P, C)
    assert (nbad, first) == (2, 2)


def test_closed_form_variants_give_the_bits_of_the_full_dispatch():
    """The state loops compiled without the table branch (every law a closed form,
    ``eos_kernels.any_table`` false) give the bits of the loops with every kind."""
    from dissipy.sdpd.eos_kernels import any_table
    from dissipy.sdpd.loops import _energy_kernel, _entropy_kernel, _state_kernel
    s, _, _ = _system(n=40, seed=7)
    s.masses[:] = 1.0
    law = Tait(density=1.0, sound_speed=3.0, heat_capacity=50.0)
    a = SDPDModel(H, {"A": law}, viscosity={"eta": 1.0}).compile(s)
    assert not any_table(a["kind"]) and any_table(np.array([0, 3])) and not any_table(1)
    rng = np.random.default_rng(2)
    rho = rng.uniform(0.9, 1.1, s.n)
    eps = rng.uniform(30.0, 40.0, s.n)
    eos = (s.masses, s.typeid, a["kind"], a["row"], a["table"])
    out = {}
    for table_law in (True, False):
        T, P, C, S, e = (np.empty(s.n) for _ in range(5))
        _state_kernel(table_law)(eps, rho, *eos, T, P, C)
        _entropy_kernel(table_law)(eps, rho, *eos, S)
        _energy_kernel(table_law)(S, rho * 1.01, *eos, np.zeros(s.n, bool), e)
        out[table_law] = np.concatenate([T, P, C, S, e])
    assert np.all(np.isfinite(out[True]))
    assert out[True].tobytes() == out[False].tobytes()
