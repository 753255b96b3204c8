"""Threaded pair loops: coloured tasks, bit-identical results for any thread count.

* The colouring (:func:`dissipy.neighbor.cells.cell_colouring`) checked by brute force: on
  grids periodic and not, every cell is in exactly one task, and two tasks of one colour
  touch no common cell (a task touches its cells and their half-stencil neighbours, the
  cells of :func:`~dissipy.neighbor.cells.stencil_table`).
* The threaded kernels (``*_parallel``) against the serial ones on the same schedule, with
  1 and 2 numba threads: forces, virial and energy (DPD and DPDE force loops), velocities
  and internal energies after the S1, exact-OU, DPDE SSA and Metropolized sweeps, and SER:
  bit for bit.
* The threaded force loop against the NumPy reference of ``conftest.py`` (round-off); the
  threaded sweeps conserve momentum (and, for DPDE, energy) to round-off and equal the
  composition, in the documented order (colour, task, row, partner), of serial one-task
  sweeps.
"""

import itertools

import numba
import numpy as np
import pytest

import dissipy as dp
from dissipy.dynamics import DPDEMetropolis, DPDEShardlow, Shardlow
from dissipy.forces.driver import (pair_forces, pair_forces_dpde, pair_forces_dpde_parallel,
                                   pair_forces_parallel, row_order)
from dissipy.forces.dpde_pair import CNT_FIRST_TAG, NCOUNTERS
from dissipy.forces.ser import ser_step, ser_step_parallel
from dissipy.forces.sweep import (DPDE_METROPOLIS, DPDE_SSA, EXACT_OU, SHARDLOW_S1, dpde_sweep,
                                  dpde_sweep_parallel, fd_sweep, fd_sweep_parallel)
from dissipy.neighbor.cells import cell_colouring, colourable_grid, stencil_table
from dpde_reference import dpde_fluid

SEED = 11
N = 1500
L = 8.0   # r_list = 1.4: 5 cells per axis -> 5 x 3 x 4 after colouring (periodic)
THREADS = (1, 2)


# --------------------------------------------------------------------------- colouring
def _touched(table, cells):
    out = set()
    for c in cells:
        out.update(int(x) for x in table[c] if x >= 0)
    return out


@pytest.mark.parametrize("ncell, periodic", [
    ((3, 3, 3), (True, True, True)), ((5, 6, 4), (True, True, True)),
    ((7, 5, 5), (True, True, True)), ((4, 4, 3), (False, False, False)),
    ((5, 7, 5), (True, False, True)), ((3, 4, 7), (False, True, False)),
    ((6, 3, 9), (True, True, False)), ((2, 5, 5), (True, True, True))])
def test_same_colour_tasks_touch_no_common_cell(ncell, periodic):
    grid, periods = colourable_grid(ncell, periodic)
    lengths = np.asarray(grid, float) * 1.5
    table, _, _, half = stencil_table(grid, periodic, lengths)
    assert half == (periods is not None)
    tasks, colour_start = cell_colouring(grid, periods)
    total = int(np.prod(grid))
    covered = np.concatenate([np.arange(a, b) for a, b in tasks])
    assert np.array_equal(np.sort(covered), np.arange(total))  # each cell in one task
    if periods is None:
        assert len(tasks) == 1 and list(colour_start) == [0, 1]
        return
    for d in (1, 2):
        if periodic[d]:
            assert grid[d] % periods[d - 1] == 0 and grid[d] >= 3
    assert np.all(grid <= np.asarray(ncell)) and grid[0] == ncell[0]
    for k in range(len(colour_start) - 1):
        members = tasks[colour_start[k]:colour_start[k + 1]]
        assert np.all(np.diff(members[:, 0]) > 0)  # increasing cell order within a colour
        sets = [_touched(table, range(a, b)) for a, b in members]
        for s1, s2 in itertools.combinations(sets, 2):
            assert not s1 & s2


def test_colouring_of_a_big_periodic_grid():
    grid, periods = colourable_grid((14, 14, 14), (True,) * 3)
    assert list(grid) == [14, 12, 14] and list(periods) == [3, 2]
    tasks, colour_start = cell_colouring(grid, periods)
    assert len(colour_start) == 7 and len(tasks) == 12 * 14


# ------------------------------------------------------------------------------ systems
def _dpd_sim(integrator=Shardlow, gamma_perp=0.0):
    box = dp.Box.cubic(L)
    state = dp.random_state(box, n=N, types=["A"], temperature=1.0, seed=SEED)
    soft = dp.forces.SoftRepulsion(types=["A"])
    soft.params[("A", "A")] = dict(a=25.0, r_cut=1.0)
    th = dp.forces.DPDThermostat(types=["A"], kT=1.0)
    th.params[("A", "A")] = dict(gamma=4.5, gamma_perp=gamma_perp, r_cut=1.0)
    sim = dp.Simulation(state, box, forces=[soft], integrator=integrator(timestep=0.04,
                                                                        thermostat=th),
                        seed=SEED)
    sim.run(3)
    return sim


def _dpde_sim(integrator=DPDEShardlow):
    sim = dpde_fluid(integrator, n=N, L=L)
    sim.run(2)
    return sim


def _with_threads(k, fn):
    old = numba.get_num_threads()
    numba.set_num_threads(k)
    try:
        return fn()
    finally:
        numba.set_num_threads(old)


def _assert_bits(a, b, what):
    for x, y in zip(a, b):
        assert np.array_equal(np.asarray(x), np.asarray(y)), what


# ------------------------------------------------------------------------------- forces
def _dpd_forces(sim, kernel):
    s = sim.state
    f = np.zeros_like(s.positions)
    vir = np.zeros((2, 6))
    e, _ = kernel(s.positions, s.velocities, s.typeid, s.tags, sim.box.L, sim.box.periodic_array,
                  sim.nlist.nbr, sim.nlist.count, sim.cut_sq, sim.styles, sim.pair_params,
                  sim.tables, True, sim.thermostat_params, 0.04, SEED, 7, True, False, f, vir,
                  sim.nlist.schedule)
    return f, vir, np.array([e])


def test_dpd_force_loop_bitwise_for_any_thread_count(numpy_pair_forces):
    sim = _dpd_sim()
    assert sim.nlist.colourable and len(sim.nlist.schedule[2]) == 7
    ref = _dpd_forces(sim, pair_forces)
    for k in THREADS:
        _assert_bits(ref, _with_threads(k, lambda: _dpd_forces(sim, pair_forces_parallel)),
                     f"DPD forces, {k} thread(s)")
    # conservative part against the NumPy reference (pair order differs: round-off)
    s = sim.state
    f = np.zeros_like(s.positions)
    vir = np.zeros((2, 6))
    e, _ = pair_forces_parallel(s.positions, s.velocities, s.typeid, s.tags, sim.box.L,
                                sim.box.periodic_array, sim.nlist.nbr, sim.nlist.count,
                                sim.cut_sq, sim.styles, sim.pair_params, sim.tables, False,
                                sim.thermostat_params, 0.04, SEED, 7, True, False, f, vir,
                                sim.nlist.schedule)
    r = numpy_pair_forces(s, sim.box, sim.forces)
    np.testing.assert_allclose(f, r["forces"], rtol=0, atol=1e-10)
    assert abs(e - r["energy"]) < 1e-9 * abs(r["energy"])


def _dpde_forces(sim, kernel):
    s, ig = sim.state, sim.integrator
    f = np.zeros_like(s.positions)
    vir = np.zeros((2, 6))
    deps = np.zeros(s.n)
    counters = np.zeros(NCOUNTERS, np.int64)
    counters[CNT_FIRST_TAG] = -1
    e, _ = kernel(s.positions, s.velocities, sim.inv_mass, s.typeid, s.tags, sim.box.L,
                  sim.box.periodic_array, sim.nlist.nbr, sim.nlist.count, sim.cut_sq,
                  sim.styles, sim.pair_params, sim.tables, ig.params, s.internal_energy,
                  ig.law_kind, ig.law_row, ig.law_table, 0.04, SEED, 7, True, f, vir, deps,
                  counters, sim.nlist.schedule)
    return f, vir, deps, counters, np.array([e])


def test_dpde_force_loop_bitwise_for_any_thread_count():
    sim = _dpde_sim()
    ref = _dpde_forces(sim, pair_forces_dpde)
    for k in THREADS:
        _assert_bits(ref, _with_threads(k, lambda: _dpde_forces(sim, pair_forces_dpde_parallel)),
                     f"DPDE forces, {k} thread(s)")
    assert abs(ref[0].sum(axis=0)).max() < 1e-9  # pairwise antisymmetric


# ------------------------------------------------------------------------------- sweeps
def _fd(sim, kernel, scheme, schedule=None):
    s = sim.state
    vel = s.velocities.copy()
    kernel(s.positions, vel, sim.inv_mass, s.typeid, s.tags, sim.box.L, sim.box.periodic_array,
           sim.nlist.nbr, sim.nlist.count, sim.thermostat_params, 1.0, 0.04, SEED, 7, True,
           scheme, False, sim.nlist.schedule if schedule is None else schedule)
    return vel


def _one_task_schedules(schedule):
    """Each task of ``schedule`` alone, in the documented order (colour, then task)."""
    cell_start, tasks, _ = schedule
    for t in range(len(tasks)):
        yield cell_start, np.ascontiguousarray(tasks[t:t + 1]), np.array([0, 1], np.int64)


@pytest.mark.parametrize("scheme", [SHARDLOW_S1, EXACT_OU])
@pytest.mark.parametrize("gamma_perp", [0.0, 1.5])
def test_dpd_sweeps_bitwise_for_any_thread_count(scheme, gamma_perp):
    sim = _dpd_sim(gamma_perp=gamma_perp)
    ref = _fd(sim, fd_sweep, scheme)
    for k in THREADS:
        got = _with_threads(k, lambda: _fd(sim, fd_sweep_parallel, scheme))
        assert np.array_equal(ref, got), f"scheme {scheme}, {k} thread(s)"
    m = sim.state.masses[:, None]
    p0 = (m * sim.state.velocities).sum(axis=0)
    assert np.abs((m * ref).sum(axis=0) - p0).max() < 1e-10
    # the documented order: the tasks one after the other, each a serial row-order sweep
    s = sim.state
    vel = s.velocities.copy()
    for one in _one_task_schedules(sim.nlist.schedule):
        fd_sweep(s.positions, vel, sim.inv_mass, s.typeid, s.tags, sim.box.L,
                 sim.box.periodic_array, sim.nlist.nbr, sim.nlist.count, sim.thermostat_params,
                 1.0, 0.04, SEED, 7, True, scheme, False, one)
    assert np.array_equal(vel, ref)
    # and it is not the row order (the order is really the coloured one)
    s = sim.state
    rows = s.velocities.copy()
    fd_sweep(s.positions, rows, sim.inv_mass, s.typeid, s.tags, sim.box.L,
             sim.box.periodic_array, sim.nlist.nbr, sim.nlist.count, sim.thermostat_params,
             1.0, 0.04, SEED, 7, True, scheme, False, row_order(s.n))
    assert not np.array_equal(rows, ref)


def _dpde(sim, kernel, scheme, schedule=None, vel=None, eps=None, counters=None):
    s, ig = sim.state, sim.integrator
    vel = s.velocities.copy() if vel is None else vel
    eps = s.internal_energy.copy() if eps is None else eps
    if counters is None:
        counters = np.zeros(NCOUNTERS, np.int64)
        counters[CNT_FIRST_TAG] = -1
    kernel(s.positions, vel, sim.inv_mass, s.typeid, s.tags, sim.box.L, sim.box.periodic_array,
           sim.nlist.nbr, sim.nlist.count, ig.params, eps, ig.law_kind, ig.law_row,
           ig.law_table, 0.04, SEED, 7, True, scheme,
           counters, sim.nlist.schedule if schedule is None else schedule)
    return vel, eps, counters


@pytest.mark.parametrize("scheme, integrator", [(DPDE_SSA, DPDEShardlow),
                                                (DPDE_METROPOLIS, DPDEMetropolis)])
def test_dpde_sweeps_bitwise_for_any_thread_count(scheme, integrator):
    sim = _dpde_sim(integrator)
    ref = _dpde(sim, dpde_sweep, scheme)
    for k in THREADS:
        _assert_bits(ref, _with_threads(k, lambda: _dpde(sim, dpde_sweep_parallel, scheme)),
                     f"DPDE scheme {scheme}, {k} thread(s)")
    s = sim.state
    m = s.masses[:, None]
    vel, eps, counters = ref
    assert counters[0] > 0
    assert np.abs((m * vel).sum(axis=0) - (m * s.velocities).sum(axis=0)).max() < 1e-10
    e0 = 0.5 * (m * s.velocities ** 2).sum() + s.internal_energy.sum()
    e1 = 0.5 * (m * vel ** 2).sum() + eps.sum()
    assert abs(e1 - e0) < 1e-10 * abs(e0)
    # the documented order: tasks one after the other
    v2, e2 = s.velocities.copy(), s.internal_energy.copy()
    c2 = np.zeros(NCOUNTERS, np.int64)
    c2[CNT_FIRST_TAG] = -1
    for one in _one_task_schedules(sim.nlist.schedule):
        _dpde(sim, dpde_sweep, scheme, one, v2, e2, c2)
    _assert_bits(ref, (v2, e2, c2), "DPDE sweep vs one-task composition")


def _ser(sim, kernel):
    s, ig = sim.state, sim.integrator
    vel = s.velocities.copy()
    eps = s.internal_energy.copy()
    counters = np.zeros(NCOUNTERS, np.int64)
    counters[CNT_FIRST_TAG] = -1
    work = (np.empty(s.n), np.empty((s.n, 3)), np.empty(s.n))
    kernel(s.positions, vel, sim.inv_mass, s.typeid, s.tags, sim.box.L, sim.box.periodic_array,
           sim.nlist.nbr, sim.nlist.count, ig.params, eps, ig.law_kind, ig.law_row,
           ig.law_table, 0.04, SEED, 7, True, *work, counters, sim.nlist.schedule)
    return vel, eps, counters


def test_ser_bitwise_for_any_thread_count():
    sim = _dpde_sim(dp.dynamics.DPDESER)
    ref = _ser(sim, ser_step)
    for k in THREADS:
        _assert_bits(ref, _with_threads(k, lambda: _ser(sim, ser_step_parallel)),
                     f"SER, {k} thread(s)")


# ------------------------------------------------------------------------- integration
def test_threaded_path_is_taken_and_gives_the_serial_trajectory(monkeypatch):
    from dissipy.neighbor import verlet
    runs = {}
    for threshold in (10 ** 9, 0):
        monkeypatch.setattr(verlet, "PARALLEL_PAIR_MIN", threshold)
        sim = _dpd_sim()
        assert sim.nlist.threaded() == (threshold == 0)  # on any thread count
        sim.run(5)
        runs[threshold] = (sim.state.tags.copy(), sim.state.positions.copy(),
                           sim.state.velocities.copy())
    _assert_bits(runs[10 ** 9], runs[0], "threaded vs serial trajectory")
