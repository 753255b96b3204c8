"""The GPU SDPD sweeps under numba-cuda's simulator: a hand-built case of isolated pairs and
a dense 27-cell case against the CPU sweep kernel (same noise), a Python reference of the
GPU's pair order (the colour schedule of :mod:`dissipy.gpu.colouring`, tested there),
conservation of energy and momentum to round-off; and the SER step against the CPU's."""

import numpy as np
import pytest

import dissipy as dp
from dissipy.dynamics.dpde import new_counters as cpu_counters
from dissipy.gpu.colouring import colour_schedule
from dissipy.forces.dpde_pair import (CNT_INVALID, CNT_MECH_MOVES, CNT_MECH_NEGATIVE,
                                      CNT_MECH_REJECTED)
from dissipy.neighbor.cells import stencil_table
from dissipy.neighbor.verlet import NeighborList
from dissipy.sdpd.eos_kernels import eos_linear_energy
from dissipy.sdpd.noise import sdpd_pair_noise
from dissipy.sdpd.setup import set_internal_energies
from dissipy.sdpd.smoothing import kernel_f
from dissipy.forces.dpde_pair import CNT_COND_MOVES, CNT_COND_NEGATIVE, CNT_COND_REJECTED
from dissipy.sdpd.conduction import sdpd_conduction_sweep
from dissipy.sdpd.eos import Tait
from dissipy.sdpd.model import SDPDModel
from dissipy.sdpd.ser import sdpd_ser
from dissipy.sdpd.sweep import SDPD_METROPOLIS, SDPD_SSA, sdpd_sweep
from dissipy.state.builders import state_from_arrays

from sdpd_reference import ssa_pair
from sdpd_support import DT, SEED, STEP, cpu_eval, cuda, gpu_sdpd, small_fluid, sorted_copy
from sdpd_support import tait_model


# -------------------------------------------------------------------- running the sweep
def _gpu_sweep(state, box, model, rho_by_tag, visc=None, metropolis=False):
    """GPU sweep of a sorted copy of ``state``; returns (sorted state after, counters)."""
    s, ncell, cell_start, sorted_cell = sorted_copy(state, box, model.h)
    rank = np.argsort(np.argsort(s.tags))
    rho = rho_by_tag[rank]
    a = model.compile(s)
    table, shift, _, _ = stencil_table(ncell, box.periodic_array, box.L)
    cells, start = colour_schedule(ncell, box.periodic_array)
    d = cuda.to_device
    vel, eps = d(s.velocities), d(s.internal_energy)
    counters = gpu_sdpd.new_counters()
    eos = tuple(d(a[k]) for k in ("kind", "row", "table"))
    gpu_sdpd.sweep(d(cells), start, d(s.positions), d(cell_start), d(table), d(shift), vel,
                   d(s.masses), d(1.0 / s.masses), d(a["frozen_type"]), d(s.typeid), d(s.tags),
                   model.kernel, model.h, d(rho), eps, eos, cuda.device_array(s.n),
                   cuda.device_array(s.n), d(a["visc"] if visc is None else visc), DT, SEED,
                   STEP, counters, metropolis=metropolis)
    s.velocities[:] = vel.copy_to_host()
    s.internal_energy[:] = eps.copy_to_host()
    return s, gpu_sdpd.host_counters(counters), (cells, start, cell_start, table, shift, rho)


def _cpu_sweep(state, box, model, rho_by_tag, scheme=SDPD_SSA):
    s = state.copy()
    nl = NeighborList(model.h, 0.0)
    nl.build(s, box)
    rho = rho_by_tag[np.argsort(np.argsort(s.tags))]
    a = model.compile(s)
    c = cpu_counters()
    nt = len(s.type_names)
    sdpd_sweep(s.positions, s.velocities, s.masses, 1.0 / s.masses, np.zeros(s.n, bool),
               s.typeid, s.tags, box.L, box.periodic_array, nl.nbr, nl.count,
               np.full((nt, nt), model.h ** 2), model.kernel, model.h, rho, s.internal_energy,
               a["kind"], a["row"], a["table"], a["visc"], DT, SEED, STEP, True, scheme, c,
               nl.schedule)
    return s, c


def _by_tag(s, values):
    return np.asarray(values)[np.argsort(s.tags)]


def test_isolated_pairs_match_cpu_sweep():
    """Hand-built: five pairs farther than h from each other (one across the periodic
    boundary, one inside a cell, one across cells), so the pair order does not matter: the
    GPU and CPU sweeps give the same velocities and energies to round-off, with the same
    noise (the GPU draws each pair's numbers on its own, the CPU by blocks of a row)."""
    h, L = 1.6, 8.0                           # 5 x 5 x 5 cells
    centres = np.array([[1.0, 1.0, 1.0], [4.5, 1.2, 1.3], [1.2, 4.6, 4.1], [4.4, 4.4, 6.5],
                        [7.7, 6.0, 3.0]])
    seps = np.array([[0.6, 0.3, -0.2], [-0.4, 0.8, 0.5], [0.9, -0.1, 0.3], [0.2, 0.2, 1.1],
                     [0.7, 0.0, 0.0]])
    pos = np.concatenate([centres - seps / 2, centres + seps / 2]) % L
    n = len(pos)
    rng = np.random.default_rng(4)
    box = dp.Box([L, L, L])
    model = tait_model(h, eta=2.0, zeta=0.4)
    s = state_from_arrays(pos, velocities=rng.normal(0, 0.3, (n, 3)), masses=np.full(n, 1.0),
                          internal_energy=np.full(n, 1.0), type_names=["F"])
    s.tags[:] = rng.permutation(n) * 3 + 1
    set_internal_energies(s, box, model, 0.05)
    s.internal_energy += 98.5 * 0.05 * rng.uniform(-0.1, 0.1, n)    # C T (1 +- 0.1)
    rho = cpu_eval(s, box, model).rho[np.argsort(s.tags)]
    g, cg, _ = _gpu_sweep(s, box, model, rho)
    c, cc = _cpu_sweep(s, box, model, rho)
    assert cg[CNT_MECH_MOVES] == cc[CNT_MECH_MOVES] == 5
    vg, vc = _by_tag(g, g.velocities), _by_tag(c, c.velocities)
    assert np.abs(vg - _by_tag(s, s.velocities)).max() > 1e-3     # the sweep did something
    np.testing.assert_allclose(vg, vc, rtol=0, atol=1e-14 * np.abs(vc).max())
    np.testing.assert_allclose(_by_tag(g, g.internal_energy), _by_tag(c, c.internal_energy),
                               rtol=1e-14, atol=0)


def _reference_sweep(s, box, model, cells, start, cell_start, table, shift, rho):
    """The GPU's pair order written out in Python, with the pair move of
    ``sdpd_reference.ssa_pair`` (the formulas of dissipy.sdpd.pair) and the pair noise of
    dissipy.sdpd.noise: colours in order, cells of a colour in order, rows ``i`` of the
    cell, half-stencil columns, rows ``j`` (``j > i`` in the cell itself), ``r_ij < h``."""
    a = model.compile(s)
    vel, eps = s.velocities.copy(), s.internal_energy.copy()
    m = s.masses
    eta, zeta = a["visc"][0, 0]
    lin = np.array([eos_linear_energy(a["kind"][0], a["row"][0], a["table"][0], m[i], rho[i])
                    for i in range(s.n)])
    moves = 0
    for k in range(len(start) - 1):
        for c in cells[start[k]:start[k + 1]]:
            for i in range(cell_start[c], cell_start[c + 1]):
                for col in range(table.shape[1]):
                    nc = table[c, col]
                    j0 = i + 1 if col == 0 else cell_start[nc]
                    for j in range(j0, cell_start[nc + 1]):
                        d = s.positions[i] - (s.positions[j] + shift[c, col])
                        r = np.sqrt(d @ d)
                        if not r < model.h:
                            continue
                        T_i = (eps[i] - lin[i, 0]) / lin[i, 1]
                        T_j = (eps[j] - lin[j, 0]) / lin[j, 1]
                        chi = m[i] * m[j] * kernel_f(model.kernel, r, model.h) / (rho[i] * rho[j])
                        xi, x1, x2, x3 = sdpd_pair_noise(SEED, STEP, s.tags[i], s.tags[j], True)
                        dp_i, de = ssa_pair(vel[i], vel[j], m[i], m[j], d / r, eta, zeta, T_i,
                                            T_j, lin[i, 1], lin[j, 1], chi, DT, xi,
                                            np.array([x1, x2, x3]))
                        vel[i] += dp_i / m[i]
                        vel[j] -= dp_i / m[j]
                        eps[i] += de
                        eps[j] += de
                        moves += 1
    return vel, eps, moves


def test_sweep_follows_the_reference_order():
    """A dense fluid (125 particles, ~9 partners each, 4 x 4 x 4 cells: 32 colours of 2
    cells): the GPU sweep and the Python reference of the same order agree to round-off
    (they differ only in the operation order inside a pair move; 1e-12 of the scale bounds
    what ~600 chained moves add up). The CPU's x-row order gives another realisation."""
    state, box, model = small_fluid(h=1.25)
    rho = cpu_eval(state, box, model).rho[np.argsort(state.tags)]
    g, cg, (cells, start, cell_start, table, shift, rho_s) = _gpu_sweep(state, box, model, rho)
    assert len(start) - 1 == 32
    s, _, _, _ = sorted_copy(state, box, model.h)
    vel, eps, moves = _reference_sweep(s, box, model, cells, start, cell_start, table, shift,
                                       rho_s)
    assert cg[CNT_MECH_MOVES] == moves > 300
    assert cg[CNT_MECH_NEGATIVE] == cg[CNT_INVALID] == 0
    np.testing.assert_allclose(g.velocities, vel, rtol=0, atol=1e-12 * np.abs(vel).max())
    np.testing.assert_allclose(g.internal_energy, eps, rtol=1e-12, atol=0)
    c, cc = _cpu_sweep(state, box, model, rho)
    assert cc[CNT_MECH_MOVES] == moves
    assert np.abs(_by_tag(c, c.velocities) - _by_tag(g, g.velocities)).max() > 1e-6


@pytest.mark.parametrize("metropolis", [False, True])
def test_dense_sweep_matches_cpu_on_27_cells(metropolis):
    """On 3 x 3 x 3 cells every colour is one cell, in cell order: the GPU's pair order is
    then the CPU's (rows in (cell, tag) order, partners in stencil order), so the dense
    sweep (125 particles, ~17 partners each, ~1000 chained moves) equals the CPU sweep
    kernel to round-off, with the same noise, Shardlow-like or Metropolized (the same
    acceptance uniforms; some moves are rejected, the same ones)."""
    state, box, model = small_fluid()
    rho = cpu_eval(state, box, model).rho[np.argsort(state.tags)]
    g, cg, (cells, start, *_) = _gpu_sweep(state, box, model, rho, metropolis=metropolis)
    assert cells.tolist() == list(range(27)) and len(start) == 28
    c, cc = _cpu_sweep(state, box, model, rho,
                       scheme=SDPD_METROPOLIS if metropolis else SDPD_SSA)
    assert cg[CNT_MECH_MOVES] == cc[CNT_MECH_MOVES] > 500
    assert cg[CNT_MECH_REJECTED] == cc[CNT_MECH_REJECTED]
    if metropolis:
        assert cc[CNT_MECH_REJECTED] > 0
    vg, vc = _by_tag(g, g.velocities), _by_tag(c, c.velocities)
    np.testing.assert_allclose(vg, vc, rtol=0, atol=1e-12 * np.abs(vc).max())
    np.testing.assert_allclose(_by_tag(g, g.internal_energy), _by_tag(c, c.internal_energy),
                               rtol=1e-12, atol=0)


def test_sweep_conserves_energy_and_momentum():
    """Each pair move conserves p_i + p_j and eps_i + eps_j + kinetic energy: the sweep
    conserves both totals to round-off (1e-13 of the scale)."""
    state, box, model = small_fluid()
    rho = cpu_eval(state, box, model).rho[np.argsort(state.tags)]
    g, cg, _ = _gpu_sweep(state, box, model, rho)

    def totals(s):
        p = (s.masses[:, None] * s.velocities).sum(axis=0)
        e = s.internal_energy.sum() + 0.5 * (s.masses[:, None] * s.velocities ** 2).sum()
        return p, e

    p0, e0 = totals(state)
    p1, e1 = totals(g)
    p_scale = (state.masses[:, None] * np.abs(state.velocities)).sum()
    assert np.abs(g.velocities - state.velocities[np.argsort(state.tags)][
        np.argsort(np.argsort(g.tags))]).max() > 1e-3
    assert np.abs(p1 - p0).max() < 1e-13 * p_scale
    assert abs(e1 - e0) < 1e-13 * e0


def test_zero_viscosity_moves_nothing():
    state, box, model = small_fluid()
    rho = cpu_eval(state, box, model).rho[np.argsort(state.tags)]
    visc = np.zeros((1, 1, 2))
    g, cg, _ = _gpu_sweep(state, box, model, rho, visc=visc)
    s, _, _, _ = sorted_copy(state, box, model.h)
    assert cg[CNT_MECH_MOVES] == 0
    np.testing.assert_array_equal(g.velocities, s.velocities)
    np.testing.assert_array_equal(g.internal_energy, s.internal_energy)


def test_ser_matches_cpu_ser():
    """SER: every pair sees the state at the start, so the result does not depend on the
    pair order, and on 4 x 4 x 4 cells (where the sweep orders differ) the GPU step (one
    thread per row, full stencil) equals the CPU SER kernel to round-off with the same
    noise; energy and momentum are conserved to round-off."""
    state, box, model = small_fluid(h=1.25)
    rho = cpu_eval(state, box, model).rho[np.argsort(state.tags)]
    s, ncell, cell_start, sorted_cell = sorted_copy(state, box, model.h)
    rho_s = rho[np.argsort(np.argsort(s.tags))]
    a = model.compile(s)
    full, fshift = gpu_sdpd.full_stencil_table(ncell, box.periodic_array, box.L)
    d = cuda.to_device
    vel, eps = d(s.velocities), d(s.internal_energy)
    counters = gpu_sdpd.new_counters()
    n = s.n
    scratch = (cuda.device_array(n), cuda.device_array(n), cuda.device_array((n, 3)),
               cuda.device_array(n))
    gpu_sdpd.ser(d(s.positions), d(cell_start), d(sorted_cell), d(full), d(fshift), vel,
                 d(s.masses), d(1.0 / s.masses), d(a["frozen_type"]), d(s.typeid), d(s.tags),
                 model.kernel, model.h, d(rho_s), eps,
                 tuple(d(a[k]) for k in ("kind", "row", "table")), d(a["visc"]), DT, SEED,
                 STEP, counters, scratch)
    cg = gpu_sdpd.host_counters(counters)
    c = state.copy()
    nl = NeighborList(model.h, 0.0)
    nl.build(c, box)
    cc = cpu_counters()
    sdpd_ser(c.positions, c.velocities, c.masses, 1.0 / c.masses, np.zeros(c.n, bool),
             c.typeid, c.tags, box.L, box.periodic_array, nl.nbr, nl.count,
             np.full((1, 1), model.h ** 2), model.kernel, model.h,
             rho[np.argsort(np.argsort(c.tags))], c.internal_energy, a["kind"], a["row"],
             a["table"], a["visc"], DT, SEED, STEP, cc, nl.schedule)
    assert cg[CNT_MECH_MOVES] == cc[CNT_MECH_MOVES] > 300
    assert cg[CNT_INVALID] == cc[CNT_INVALID] == 0 and cg[CNT_MECH_NEGATIVE] == 0
    vg = vel.copy_to_host()[np.argsort(s.tags)]
    vc = c.velocities[np.argsort(c.tags)]
    assert np.abs(vc - state.velocities[np.argsort(state.tags)]).max() > 1e-3
    np.testing.assert_allclose(vg, vc, rtol=0, atol=1e-13 * np.abs(vc).max())
    eg = eps.copy_to_host()[np.argsort(s.tags)]
    np.testing.assert_allclose(eg, c.internal_energy[np.argsort(c.tags)], rtol=1e-13, atol=0)
    m = s.masses[0]
    e0 = state.internal_energy.sum() + 0.5 * m * (state.velocities ** 2).sum()
    assert abs(eg.sum() + 0.5 * m * (vg ** 2).sum() - e0) < 1e-13 * e0
    assert np.abs(m * (vg.sum(axis=0) - state.velocities.sum(axis=0))).max() < \
        1e-13 * m * np.abs(vg).sum()


def _low_capacity_fluid(kappa):
    """:func:`small_fluid` with a Tait liquid of heat capacity m c_v = 2 (``C = 0.5``,
    internal temperatures spread by +-50 %) and conductivity ``kappa``: with ``DT`` the
    pair's conduction step has ``std ~ 0.3 T`` against a margin ``C T = 0.5 T`` to the
    domain's edge, so a few % of the moves would leave it (refused or rejected)."""
    state, box, model = small_fluid()
    model = SDPDModel(model.h, {"F": Tait(1.0, 10.0, 7.0, heat_capacity=2.0)},
                      viscosity={"eta": 2.0, "zeta": 0.4})
    model.conduction.default = {"kappa": kappa}
    set_internal_energies(state, box, model, 0.05)
    rng = np.random.default_rng(11)
    state.internal_energy += 0.5 * 0.05 * rng.uniform(-0.5, 0.5, state.n)
    return state, box, model


@pytest.mark.parametrize("metropolis", [False, True])
def test_conduction_matches_cpu_on_27_cells(metropolis):
    """The heat-conduction sweep on 3 x 3 x 3 cells (the CPU's pair order): the internal
    energies equal the CPU conduction kernel's to round-off with the same noise,
    Shardlow-like or Metropolized, and so do the counts of moves, rejections and moves
    that would leave the equation of state's domain (a low heat capacity makes the latter
    happen: refused by the Shardlow-like sweep, rejected by the Metropolized one); the sum
    of the energies is conserved to round-off."""
    state, box, model = _low_capacity_fluid(3.0)
    rho = cpu_eval(state, box, model).rho[np.argsort(state.tags)]
    s, ncell, cell_start, _ = sorted_copy(state, box, model.h)
    rho_s = rho[np.argsort(np.argsort(s.tags))]
    a = model.compile(s)
    assert np.all(a["kappa"] == 3.0)
    table, shift, _, _ = stencil_table(ncell, box.periodic_array, box.L)
    cells, start = colour_schedule(ncell, box.periodic_array)
    d = cuda.to_device
    eps = d(s.internal_energy)
    counters = gpu_sdpd.new_counters()
    gpu_sdpd.conduct(d(cells), start, d(s.positions), d(cell_start), d(table), d(shift),
                     d(s.masses), d(a["frozen_type"]), d(s.typeid), d(s.tags), model.kernel,
                     model.h, d(rho_s), eps, tuple(d(a[k]) for k in ("kind", "row", "table")),
                     cuda.device_array(s.n), cuda.device_array(s.n), d(a["kappa"]), DT, SEED,
                     STEP, counters, metropolis=metropolis)
    cg = gpu_sdpd.host_counters(counters)
    c = state.copy()
    nl = NeighborList(model.h, 0.0)
    nl.build(c, box)
    cc = cpu_counters()
    sdpd_conduction_sweep(c.positions, c.masses, np.zeros(c.n, bool), c.typeid, c.tags, box.L,
                          box.periodic_array, nl.nbr, nl.count, np.full((1, 1), model.h ** 2),
                          model.kernel, model.h, rho[np.argsort(np.argsort(c.tags))],
                          c.internal_energy, a["kind"], a["row"], a["table"], a["kappa"], DT,
                          SEED, STEP, SDPD_METROPOLIS if metropolis else SDPD_SSA, cc,
                          nl.schedule)
    assert cg[CNT_COND_MOVES] == cc[CNT_COND_MOVES] > 500
    assert cg[CNT_COND_NEGATIVE] == cc[CNT_COND_NEGATIVE] > 0
    assert cg[CNT_COND_REJECTED] == cc[CNT_COND_REJECTED]
    if metropolis:
        assert cc[CNT_COND_REJECTED] >= cc[CNT_COND_NEGATIVE]
    else:
        assert cc[CNT_COND_REJECTED] == 0
    assert cg[CNT_INVALID] == cc[CNT_INVALID] == 0
    eg = eps.copy_to_host()[np.argsort(s.tags)]
    ec = c.internal_energy[np.argsort(c.tags)]
    e0 = state.internal_energy[np.argsort(state.tags)]
    assert np.abs(eg - e0).max() > 1e-3 * np.abs(eg - e0).mean() > 0
    np.testing.assert_allclose(eg, ec, rtol=1e-12, atol=0)
    assert abs(eg.sum() - e0.sum()) < 1e-13 * e0.sum()
