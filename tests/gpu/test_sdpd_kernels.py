"""SDPD GPU kernels under numba-cuda's simulator against the CPU kernels: densities,
equation-of-state passes, forces and virial, to round-off (125 particles, 3 x 3 x 3 cells).

Round-off tolerances: the GPU sums the same terms in another order (full stencil, each pair
on both sides), so each sum agrees to a few ulps of its largest term: ``1e-12`` relative to
the scale of the quantity."""

import numpy as np
import pytest

from sdpd_support import cpu_eval, cuda, gpu_sdpd, small_fluid, sorted_copy


def _device_inputs(state, box, model):
    s, ncell, cell_start, sorted_cell = sorted_copy(state, box, model.h)
    full, fshift = gpu_sdpd.full_stencil_table(ncell, box.periodic_array, box.L)
    d = cuda.to_device
    return s, SimpleDev(d(s.positions), d(s.masses), d(cell_start), d(sorted_cell), d(full),
                        d(fshift))


class SimpleDev:
    def __init__(self, pos, masses, cell_start, sorted_cell, full, fshift):
        self.pos, self.masses = pos, masses
        self.cell_start, self.sorted_cell = cell_start, sorted_cell
        self.full_stencil, self.full_shift = full, fshift


def _by_tag(values, tags):
    return np.asarray(values)[np.argsort(tags)]


@pytest.mark.parametrize("kernel", ["lucy", "wendland_c4"])
def test_density_matches_cpu(kernel):
    state, box, model = small_fluid(kernel=kernel)
    ref = cpu_eval(state, box, model)
    s, dev = _device_inputs(state, box, model)
    rho = cuda.device_array(s.n)
    gpu_sdpd.density(dev.pos, dev.masses, dev.cell_start, dev.sorted_cell, dev.full_stencil,
                     dev.full_shift, model.kernel, model.h, rho)
    got = _by_tag(rho.copy_to_host(), s.tags)
    want = _by_tag(ref.rho, state.tags)
    assert np.std(want) > 1e-3 * np.mean(want)      # a disordered configuration
    np.testing.assert_allclose(got, want, rtol=1e-12, atol=0)


def test_state_entropy_isentropic_match_cpu():
    from dissipy.sdpd.loops import isentropic_energy, particle_entropy
    state, box, model = small_fluid()
    ref = cpu_eval(state, box, model)
    a = model.compile(state)
    eos = tuple(cuda.to_device(a[k]) for k in ("kind", "row", "table"))
    n = state.n
    d = cuda.to_device
    eps, rho, m, tid = (d(state.internal_energy), d(ref.rho), d(state.masses),
                        d(state.typeid))
    T, P, C = cuda.device_array(n), cuda.device_array(n), cuda.device_array(n)
    bad, flag = cuda.device_array(n, np.uint8), gpu_sdpd.new_flag()
    gpu_sdpd.particle_state(eps, rho, m, tid, eos, T, P, C, bad, flag)
    assert flag.copy_to_host()[0] == 0
    for got, want in ((T, ref.T), (P, ref.P), (C, ref.C)):
        np.testing.assert_allclose(got.copy_to_host(), want, rtol=1e-13, atol=0)
    # entropy, then the isentropic energy at a compressed density
    S = cuda.device_array(n)
    gpu_sdpd.particle_entropy(eps, rho, m, tid, eos, S)
    S_cpu = np.empty(n)
    particle_entropy(state.internal_energy, ref.rho, state.masses, state.typeid, a["kind"],
                     a["row"], a["table"], S_cpu)
    np.testing.assert_array_equal(S.copy_to_host(), S_cpu)
    rho2 = ref.rho * 1.01
    eps_cpu = state.internal_energy.copy()
    isentropic_energy(S_cpu, rho2, state.masses, state.typeid, a["kind"], a["row"],
                      a["table"], np.zeros(n, bool), eps_cpu)
    frozen_type = d(a["frozen_type"])
    gpu_sdpd.isentropic_energy(S, d(rho2), m, tid, eos, frozen_type, eps, bad, flag)
    assert flag.copy_to_host()[0] == 0
    assert not np.allclose(eps_cpu, state.internal_energy, rtol=1e-6)
    np.testing.assert_allclose(eps.copy_to_host(), eps_cpu, rtol=1e-13, atol=0)


def test_bad_states_are_flagged():
    """A negative internal energy (T < 0) and a zero density: flagged rows and the count."""
    state, box, model = small_fluid()
    a = model.compile(state)
    eos = tuple(cuda.to_device(a[k]) for k in ("kind", "row", "table"))
    n = state.n
    eps = state.internal_energy.copy()
    rho = np.ones(n)
    eps[5] = -1.0
    rho[9] = 0.0
    d = cuda.to_device
    T, P, C = cuda.device_array(n), cuda.device_array(n), cuda.device_array(n)
    bad, flag = cuda.device_array(n, np.uint8), gpu_sdpd.new_flag()
    gpu_sdpd.particle_state(d(eps), d(rho), d(state.masses), d(state.typeid), eos, T, P, C,
                            bad, flag)
    assert flag.copy_to_host()[0] == 2
    assert np.flatnonzero(bad.copy_to_host()).tolist() == [5, 9]


def test_forces_and_virial_match_cpu():
    state, box, model = small_fluid()
    ref = cpu_eval(state, box, model)
    s, dev = _device_inputs(state, box, model)
    order = np.argsort(np.argsort(s.tags))            # row of s -> rank of its tag
    by_tag = np.argsort(state.tags)
    rho_s = ref.rho[by_tag][order]
    P_s = ref.P[by_tag][order]
    f = cuda.device_array((s.n, 3))
    vpart = cuda.device_array((s.n, 6))
    gpu_sdpd.forces(dev.pos, dev.masses, cuda.to_device(rho_s), cuda.to_device(P_s),
                    dev.cell_start, dev.sorted_cell, dev.full_stencil, dev.full_shift,
                    model.kernel, model.h, f, vpart)
    got = _by_tag(f.copy_to_host(), s.tags)
    want = _by_tag(ref.forces, state.tags)
    scale = np.abs(want).max()
    assert scale > 0
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-12 * scale)
    # momentum: the forces add up to zero (to round-off)
    assert np.abs(got.sum(axis=0)).max() < 1e-12 * scale * s.n
    vir = vpart.copy_to_host().sum(axis=0)
    np.testing.assert_allclose(vir, ref.virial, rtol=0, atol=1e-12 * np.abs(ref.virial).max())
