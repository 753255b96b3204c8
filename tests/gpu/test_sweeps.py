"""The GPU sweeps (dissipy.gpu.sweeps) under numba-cuda's simulator (tests/gpu/conftest.py).

* noise: the GPU's draws for a pair are the CPU's (same seed, stream, step, tags);
* isolated pairs (pairs farther apart than the cut-off, so the pair order does not matter):
  one GPU sweep equals the CPU sweep kernel of the same scheme (velocities, internal
  energies, Metropolis counters) to round-off (the pair vector is computed with the cell
  shift on the GPU and with the minimum image on the CPU: last-bit differences);
* a small periodic random system: one GPU sweep equals a slow NumPy sweep of the same pairs
  in the GPU's (colour, cell, pair) order (the DPDE references of tests/dpde_reference.py,
  fed a pair list in that order; a NumPy DPD sweep written here from the formulas of
  :mod:`dissipy.forces.fd_pair`); tolerance 1e-10 relative (round-off through a sweep of a
  few hundred sequential pair updates, each well conditioned);
* conservation: a sweep conserves the total momentum and (DPDE) the total energy
  ``KE + sum eps`` to round-off (1e-12 relative);
* bad states: a pair at r = 0 sets the CPU's blow-up flags, and an SSA move to a negative
  internal energy the CPU's counters, without an exception in a kernel.
"""

import math
import os
import pathlib
import sys

import numba
import numpy as np
import pytest

# the simulator (as tests/gpu/conftest.py does): before numba.cuda is first imported
if "numba.cuda" not in sys.modules:
    os.environ["NUMBA_ENABLE_CUDASIM"] = "1"
    numba.config.reload_config()
from dissipy.gpu import runtime  # noqa: E402

if not runtime.simulating():  # the mode of the loaded numba.cuda (conftest.py)
    pytest.skip("numba.cuda was imported without the simulator; run tests/gpu on their own",
                allow_module_level=True)

import dissipy as dp
from dissipy.forces.driver import blowup_error, row_order
from dissipy.forces.partners import NFLAGS
from dissipy.forces.ser import ser_step
from dissipy.forces.sweep import (DPDE_METROPOLIS, DPDE_SSA, EXACT_OU, SHARDLOW_S1, dpde_sweep,
                                  fd_sweep)
from dissipy.gpu import sweeps as gs  # noqa: E402
from dissipy.neighbor.cells import cell_grid, sort_by_cell, stencil_table
from dissipy.random import STREAM_PETERS, STREAM_SHARDLOW
from dissipy.random.philox import STREAM_PETERS_SECOND_HALF, STREAM_SHARDLOW_SECOND_HALF
from dissipy.random.dpd_noise import dpd_pair_noise_array
from dissipy.random.philox import pair_uniforms

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[1]))
from dpde_reference import (dpde_thermostat, ideal_laws, new_counters,  # noqa: E402
                            reference_ser, reference_sweep)

SEED = 2024
STEP = 7


# ------------------------------------------------------------------------- systems
class System:
    """Rows sorted by (cell, tag), the half stencil, the GPU schedule and a brute-force half
    list (for the CPU kernels)."""

    def __init__(self, pos, vel, masses, typeid, tags, L, periodic, r_list, eps=None,
                 names=("A", "B")):
        L = np.asarray(L, float)
        periodic = np.asarray(periodic, bool)
        self.box = dp.Box(tuple(L), periodic=tuple(bool(p) for p in periodic))
        self.L, self.periodic = L, periodic
        self.ncell = cell_grid(L, r_list)
        perm, self.cell_start, _ = sort_by_cell(pos, tags, np.zeros(3), L, self.ncell)
        self.pos, self.vel = pos[perm].copy(), vel[perm].copy()
        self.masses, self.typeid, self.tags = masses[perm].copy(), typeid[perm].copy(), \
            tags[perm].copy()
        self.eps = None if eps is None else eps[perm].copy()
        self.names = list(names)
        self.stencil, self.shift, _, half = stencil_table(self.ncell, periodic, L)
        assert half
        self.schedule = gs.sweep_schedule(self.ncell, periodic)
        n = len(pos)
        nbr = [[j for j in range(i + 1, n) if self._r(i, j) < r_list] for i in range(n)]
        cap = max(1, max(len(x) for x in nbr))
        self.nbr = np.full((n, cap), -1, np.int64)
        self.count = np.array([len(x) for x in nbr], np.int64)
        for i, row in enumerate(nbr):
            self.nbr[i, :len(row)] = row

    def _r(self, i, j):
        d = self.box.minimum_image(self.pos[i] - self.pos[j])
        return float(np.sqrt(d @ d))

    def device(self, vel=None, eps=None):
        """The contract's device arrays (copies of ``vel`` and ``eps``)."""
        from numba import cuda  # lazy: the simulator is switched on by conftest.py
        to = cuda.to_device
        d = dict(pos=to(self.pos), vel=to(self.vel if vel is None else vel),
                 inv_mass=to(1.0 / self.masses), typeid=to(self.typeid), tags=to(self.tags),
                 cell_start=to(self.cell_start), stencil=to(self.stencil),
                 shift=to(self.shift))
        if self.eps is not None:
            d["eps"] = to(self.eps if eps is None else eps)
        return d

    def gpu_order_snapshot(self):
        """A snapshot (tests/dpde_reference.py) whose list order is the GPU's pair order:
        rows in (colour, cell, row) order, each row's partners in stencil column order."""
        sched = self.schedule
        rows = np.concatenate([np.arange(self.cell_start[c], self.cell_start[c + 1])
                               for c in sched.colour_cells_host]).astype(np.int64)
        new = np.empty_like(rows)
        new[rows] = np.arange(len(rows))
        nbr = []
        cell_of = np.repeat(np.arange(len(self.cell_start) - 1), np.diff(self.cell_start))
        for i in rows:
            c = cell_of[i]
            row = []
            for k, nc in enumerate(self.stencil[c]):
                if nc < 0:
                    continue
                j0 = i + 1 if k == 0 else self.cell_start[nc]
                row += [new[j] for j in range(j0, self.cell_start[nc + 1])]
            nbr.append(row)
        cap = max(1, max(len(x) for x in nbr))
        arr = np.full((len(rows), cap), -1, np.int64)
        for a, row in enumerate(nbr):
            arr[a, :len(row)] = row
        snap = dict(pos=self.pos[rows], vel=self.vel[rows], masses=self.masses[rows],
                    typeid=self.typeid[rows], tags=self.tags[rows], names=self.names, nbr=arr,
                    count=np.array([len(x) for x in nbr], np.int64))
        snap["eps"] = self.eps[rows] if self.eps is not None else np.zeros(len(rows))
        return snap, rows


def isolated_pairs(seed=3, with_eps=True, coincident=False):
    """8 pairs (r = 0.3 .. 0.9) at least 2 apart in a periodic box of 6 (6^3 cells); half
    of them straddle the x boundary; two types with different masses. ``coincident``: the
    second pair at r = 0."""
    rng = np.random.default_rng(seed)
    pos = []
    for a in range(2):
        for b in range(2):
            for c in range(2):
                centre = np.array([0.02 + 3.0 * a, 1.4 + 3.0 * b, 1.6 + 3.0 * c])
                d = rng.normal(size=3)
                d *= rng.uniform(0.15, 0.45) / np.linalg.norm(d)
                pos += [centre + d, centre - d]
    pos = np.mod(np.array(pos), 6.0)
    if coincident:  # the second pair at r = 0
        pos[3] = pos[2]
    n = len(pos)
    typeid = np.arange(n, dtype=np.int64) % 2
    masses = np.where(typeid == 0, 1.0, 2.5)
    tags = rng.permutation(n).astype(np.int64) * 3 + 5
    vel = rng.normal(size=(n, 3))
    eps = rng.uniform(1.0, 3.0, n) if with_eps else None
    return System(pos, vel, masses, typeid, tags, (6.0, 6.0, 6.0), (True,) * 3, 1.0, eps)


def random_system(n=120, L=(4.2, 5.3, 4.6), periodic=(True, True, True), seed=11,
                  with_eps=True):
    """A random fluid (cells 4 x 5 x 4: awkward counts, extra colours)."""
    rng = np.random.default_rng(seed)
    pos = rng.uniform(0.0, 1.0, (n, 3)) * np.asarray(L)
    typeid = (rng.uniform(size=n) < 0.4).astype(np.int64)
    masses = np.where(typeid == 0, 1.0, 1.7)
    tags = rng.permutation(n).astype(np.int64)
    vel = rng.normal(size=(n, 3))
    eps = rng.uniform(2.0, 4.0, n) if with_eps else None
    return System(pos, vel, masses, typeid, tags, L, periodic, 1.2, eps)


def dpd_thermostat(noise="gaussian", gamma_perp=1.5):
    th = dp.forces.DPDThermostat(kT=1.3, noise=noise)
    th.params[("A", "A")] = dict(gamma=4.5, gamma_perp=gamma_perp, r_cut=1.0)
    th.params[("A", "B")] = dict(gamma=3.0, gamma_perp=0.5 * gamma_perp, r_cut=1.2,
                                 exponent=0.5)
    th.params[("B", "B")] = dict(gamma=6.0, r_cut=0.9, exponent=2.0)
    return th


# ------------------------------------------------------------------------- helpers
def gpu_fd(sys_, th, dt, scheme, second_half=False):
    d = sys_.device()
    flags = gs.fd_sweep_gpu(d["pos"], d["vel"], d["inv_mass"], d["typeid"], d["tags"],
                            d["cell_start"], d["stencil"], d["shift"], sys_.schedule,
                            th.compile(sys_.names), th.kT, dt, SEED, STEP, th.gaussian, scheme,
                            second_half)
    return d["vel"].copy_to_host(), flags


def cpu_fd(sys_, th, dt, scheme, second_half=False):
    vel = sys_.vel.copy()
    flags = np.zeros(NFLAGS, np.int64)
    fd_sweep(sys_.pos, vel, 1.0 / sys_.masses, sys_.typeid, sys_.tags, sys_.L, sys_.periodic,
             sys_.nbr, sys_.count, th.compile(sys_.names), th.kT, dt, SEED, STEP, th.gaussian,
             scheme, second_half, row_order(len(vel)), flags)
    return vel, flags


def gpu_dpde(sys_, th, laws, dt, scheme):
    d = sys_.device()
    counters = new_counters()
    kind, row, table = laws.compile(sys_.names)
    args = (d["pos"], d["vel"], d["inv_mass"], d["typeid"], d["tags"], d["cell_start"],
            d["stencil"], d["shift"], sys_.schedule, th.compile(sys_.names), d["eps"], kind,
            row, table, dt, SEED, STEP, th.gaussian)
    if scheme == "ser":
        gs.ser_step_gpu(*args, counters)
    else:
        gs.dpde_sweep_gpu(*args, scheme, counters)
    return d["vel"].copy_to_host(), d["eps"].copy_to_host(), counters


def cpu_dpde(sys_, th, laws, dt, scheme):
    vel, eps = sys_.vel.copy(), sys_.eps.copy()
    counters = new_counters()
    kind, row, table = laws.compile(sys_.names)
    args = (sys_.pos, vel, 1.0 / sys_.masses, sys_.typeid, sys_.tags, sys_.L, sys_.periodic,
            sys_.nbr, sys_.count, th.compile(sys_.names), eps, kind, row, table, dt, SEED,
            STEP, th.gaussian)
    n = len(eps)
    if scheme == "ser":
        ser_step(*args, np.empty(n), np.empty((n, 3)), np.empty(n), counters, row_order(n))
    else:
        dpde_sweep(*args, scheme, counters, row_order(n))
    return vel, eps, counters


def reference_fd(snap, box, th, dt, scheme, second_half=False):
    """NumPy sequential DPD sweep in the snapshot's list order (vector form of the S1 and
    exact OU pair updates of :mod:`dissipy.forces.fd_pair`: both are linear in (velocity,
    noise), so the in-plane update is the same formula on the in-plane vectors)."""
    vel = snap["vel"].copy()
    m, names, typeid, tags = snap["masses"], snap["names"], snap["typeid"], snap["tags"]
    if scheme == SHARDLOW_S1:
        stream = STREAM_SHARDLOW_SECOND_HALF if second_half else STREAM_SHARDLOW
    else:
        stream = STREAM_PETERS_SECOND_HALF if second_half else STREAM_PETERS
    for i in range(len(vel)):
        for j in snap["nbr"][i, :snap["count"][i]]:
            p = th.params[(names[typeid[i]], names[typeid[j]])]
            d = box.minimum_image(snap["pos"][i] - snap["pos"][j])
            r = math.sqrt(d @ d)
            if not r < p["r_cut"]:
                continue
            chi = (1.0 - r / p["r_cut"]) ** p["exponent"]
            e = d / r
            mu_inv = 1.0 / m[i] + 1.0 / m[j]
            mu = 1.0 / mu_inv
            xi, x1, x2, x3 = dpd_pair_noise_array(SEED, stream, STEP, [tags[i]], [tags[j]],
                                                  th.gaussian, True)[0]
            x = np.array([x1, x2, x3])
            v = vel[i] - vel[j]
            u = e @ v
            w = v - u * e
            n = x - (x @ e) * e

            def imp(vec, noise, gamma):
                sigma = math.sqrt(2.0 * gamma * th.kT)
                if scheme == SHARDLOW_S1:
                    s = 0.5 * sigma * chi * math.sqrt(dt) * noise
                    g = 0.5 * gamma * chi ** 2 * dt
                    a = s - g * vec
                    return a + (s - g * (vec + a * mu_inv)) / (1.0 + g * mu_inv)
                wv = gamma * chi ** 2 * dt / mu
                return (-mu * -math.expm1(-wv) * vec
                        + math.sqrt(th.kT * mu * -math.expm1(-2.0 * wv)) * noise)

            dpv = imp(u, xi, p["gamma"]) * e
            if p["gamma_perp"] > 0:
                dpv = dpv + imp(w, n, p["gamma_perp"])
            vel[i] += dpv / m[i]
            vel[j] -= dpv / m[j]
    return vel


def _counts(c):
    from dissipy.forces.dpde_pair import (CNT_COND_MOVES, CNT_COND_NEGATIVE, CNT_COND_REJECTED,
                                          CNT_MECH_MOVES, CNT_MECH_NEGATIVE, CNT_MECH_REJECTED)
    return dict(mech=c[CNT_MECH_MOVES], mech_rej=c[CNT_MECH_REJECTED],
                mech_neg=c[CNT_MECH_NEGATIVE], cond=c[CNT_COND_MOVES],
                cond_rej=c[CNT_COND_REJECTED], cond_neg=c[CNT_COND_NEGATIVE])


# ------------------------------------------------------------------------- (a) noise
def test_pair_noise_is_the_cpus():
    rng = np.random.default_rng(5)
    ti = rng.integers(0, 10 ** 6, 40)
    tj = rng.integers(0, 10 ** 6, 40)
    tj[:5] = ti[:5] + 1
    for stream in (STREAM_SHARDLOW, 11, 12):
        for gaussian in (True, False):
            got = gs.pair_noise_gpu(SEED, stream, STEP, ti, tj, gaussian, True)
            ref = dpd_pair_noise_array(SEED, stream, STEP, ti, tj, gaussian, True)
            np.testing.assert_array_equal(got[:, :4], ref)
            uni = np.array([pair_uniforms(SEED, stream, STEP, a, b)[:2]
                            for a, b in zip(ti.tolist(), tj.tolist())])
            np.testing.assert_array_equal(got[:, 4:], uni)


# ------------------------------------------------------------------------- (b) isolated pairs
@pytest.mark.parametrize("scheme, noise, second", [(SHARDLOW_S1, "gaussian", False),
                                                   (SHARDLOW_S1, "uniform", True),
                                                   (EXACT_OU, "gaussian", False)])
def test_isolated_pairs_dpd_equal_cpu(scheme, noise, second):
    s = isolated_pairs(with_eps=False)
    assert s.count.sum() == 8
    th = dpd_thermostat(noise)
    got, flags = gpu_fd(s, th, 0.05, scheme, second)
    ref, ref_flags = cpu_fd(s, th, 0.05, scheme, second)
    assert np.abs(got - s.vel).max() > 1e-3          # the sweep did something
    np.testing.assert_allclose(got, ref, rtol=1e-12, atol=1e-13)
    np.testing.assert_array_equal(flags, ref_flags)


@pytest.mark.parametrize("scheme", [DPDE_SSA, DPDE_METROPOLIS, "ser"])
def test_isolated_pairs_dpde_equal_cpu(scheme):
    s = isolated_pairs()
    th = dpde_thermostat(sigma=3.0, kappa=1.5, sigma_perp=1.0, two_types=True)
    laws = ideal_laws(c_v=1.5, two_types=True)
    dt = 0.5 if scheme == DPDE_METROPOLIS else 0.02
    gv, ge, gc = gpu_dpde(s, th, laws, dt, scheme)
    cv, ce, cc = cpu_dpde(s, th, laws, dt, scheme)
    np.testing.assert_allclose(gv, cv, rtol=1e-12, atol=1e-13)
    np.testing.assert_allclose(ge, ce, rtol=1e-12, atol=1e-13)
    np.testing.assert_array_equal(gc, cc)
    assert gc[0] == 8
    if scheme == DPDE_METROPOLIS:  # the counters are exercised: some moves are rejected
        assert 0 < gc[1] < 8 or 0 < gc[4] < 8


# ------------------------------------------------------------------------- (c) random system
@pytest.mark.parametrize("scheme, noise", [(SHARDLOW_S1, "gaussian"), (EXACT_OU, "uniform")])
def test_random_system_dpd_equals_reference_order(scheme, noise):
    s = random_system(with_eps=False)
    assert s.schedule.ncolours > 18  # awkward counts: extra colours
    th = dpd_thermostat(noise)
    got, flags = gpu_fd(s, th, 0.04, scheme)
    assert flags[0] == 0
    snap, rows = s.gpu_order_snapshot()
    assert snap["count"].sum() > 100
    ref = reference_fd(snap, s.box, th, 0.04, scheme)
    np.testing.assert_allclose(got[rows], ref, rtol=1e-10, atol=1e-12)
    # momentum conserved to round-off
    p0 = (s.masses[:, None] * s.vel).sum(0)
    p1 = (s.masses[:, None] * got).sum(0)
    np.testing.assert_allclose(p1, p0, atol=1e-12 * np.abs(s.masses[:, None] * s.vel).sum())


@pytest.mark.parametrize("scheme", [DPDE_SSA, DPDE_METROPOLIS, "ser"])
def test_random_system_dpde_equals_reference_order(scheme):
    s = random_system()
    th = dpde_thermostat(sigma=3.0, kappa=1.0, sigma_perp=1.0, two_types=True)
    laws = ideal_laws(c_v=5.0, two_types=True)
    dt = 0.2 if scheme == DPDE_METROPOLIS else 0.02
    gv, ge, gc = gpu_dpde(s, th, laws, dt, scheme)
    snap, rows = s.gpu_order_snapshot()
    if scheme == "ser":
        rv, re_ = reference_ser(snap, s.box, th, laws, dt, STEP)
    else:
        rv, re_, counts = reference_sweep(snap, s.box, th, laws, dt, scheme, STEP)
        assert _counts(gc) == counts
    np.testing.assert_allclose(gv[rows], rv, rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(ge[rows], re_, rtol=1e-10, atol=1e-12)
    # (d) momentum and total energy (kinetic + internal) conserved to round-off
    m = s.masses[:, None]
    scale = np.abs(m * s.vel).sum()
    np.testing.assert_allclose((m * gv).sum(0), (m * s.vel).sum(0), atol=1e-12 * scale)
    e0 = 0.5 * (m * s.vel ** 2).sum() + s.eps.sum()
    e1 = 0.5 * (m * gv ** 2).sum() + ge.sum()
    assert e1 == pytest.approx(e0, rel=1e-12)


# ------------------------------------------------------------------------- bad states
def test_coincident_pair_sets_the_cpus_flags():
    s = isolated_pairs(with_eps=False, coincident=True)
    th = dpd_thermostat()
    _, flags = gpu_fd(s, th, 0.05, SHARDLOW_S1)
    _, ref_flags = cpu_fd(s, th, 0.05, SHARDLOW_S1)
    assert flags[0] == 2
    np.testing.assert_array_equal(flags, ref_flags)
    assert str(blowup_error(flags, STEP + 1)) == str(blowup_error(ref_flags, STEP + 1))
    assert "same position" in str(blowup_error(flags, STEP + 1))


def test_negative_energy_counted_as_on_cpu():
    s = isolated_pairs()
    # at rest, T_int = eps / c_v = 1 but a tiny heat content: the noise's kick needs more
    # energy than the pair holds, so the moves are refused and counted
    s.vel[:] = 0.0
    s.eps[:] = 0.01
    th = dpde_thermostat(sigma=6.0, kappa=0.0, two_types=True)
    laws = ideal_laws(c_v=0.01, two_types=True)
    _, ge, gc = gpu_dpde(s, th, laws, 0.5, DPDE_SSA)
    _, ce, cc = cpu_dpde(s, th, laws, 0.5, DPDE_SSA)
    np.testing.assert_array_equal(gc[:7], cc[:7])
    assert gc[2] > 0
    np.testing.assert_allclose(ge, ce, rtol=1e-12)
    # the first tag is the first refused particle in the sweep order (the GPU's order, so
    # not necessarily the CPU's): one whose pair move was refused (its energy unchanged)
    row = int(np.flatnonzero(s.tags == gc[7])[0])
    assert ge[row] == 0.01
