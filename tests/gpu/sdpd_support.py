"""Shared pieces of the SDPD GPU tests: a small SDPD fluid, its CPU evaluation, and a
minimal host-built stand-in for the device system (rows sorted by the CPU's
``sort_by_cell``, which the core's device cell build reproduces bit for bit)."""

import os
import sys

import numba

# the simulator must be on before numba.cuda is first imported (numba itself is imported
# already by the root conftest: its configuration is re-read); the same switch as
# tests/gpu/conftest.py
if "numba.cuda" not in sys.modules:
    os.environ["NUMBA_ENABLE_CUDASIM"] = "1"
    numba.config.reload_config()

from types import SimpleNamespace  # noqa: E402

import numpy as np  # noqa: E402
import pytest  # noqa: E402

import dissipy as dp  # noqa: E402
from dissipy.neighbor.cells import cell_grid, sort_by_cell, stencil_table  # noqa: E402
from dissipy.neighbor.verlet import NeighborList  # noqa: E402
from dissipy.sdpd import SDPDModel  # noqa: E402
from dissipy.sdpd.eos import Tait  # noqa: E402
from dissipy.sdpd.loops import particle_state, sdpd_density, sdpd_forces  # noqa: E402
from dissipy.sdpd.setup import fluid_state, set_internal_energies  # noqa: E402

gpu_sdpd = pytest.importorskip("dissipy.gpu.sdpd")
cuda = gpu_sdpd.cuda

if not gpu_sdpd.SIMULATOR:
    pytest.skip("numba.cuda was imported without the simulator (NUMBA_ENABLE_CUDASIM=1 "
                "must be set before the first import)", allow_module_level=True)

SEED, STEP, DT = 7, 12, 0.02


def tait_model(h, eta=2.0, zeta=0.4, kernel="lucy", density="kernel"):
    """The Tait liquid of the bundled SDPD examples (rho0 = 1, c0 = 10, c_v = 100)."""
    eos = Tait(1.0, 10.0, 7.0, heat_capacity=100.0)
    return SDPDModel(h, {"F": eos}, viscosity={"eta": eta, "zeta": zeta}, kernel=kernel,
                     density=density)


def small_fluid(L=5.0, h=1.6, seed=3, jitter=0.25, T=0.05, spread=0.1, kernel="lucy",
                eta=2.0, zeta=0.4, density="kernel"):
    """A disordered SDPD fluid of 125 particles of mass 1 in a periodic cube ``L``
    (3 x 3 x 3 cells of edge >= h): lattice plus uniform jitter, random velocities, internal
    temperatures spread by +-``spread`` around ``T``. Returns ``(state, box,
    model)``."""
    box = dp.Box([L, L, L])
    model = tait_model(h, eta=eta, zeta=zeta, kernel=kernel, density=density)
    s = fluid_state(box, model, 1.0, 1.0, T, seed=seed)
    rng = np.random.default_rng(seed)
    s.positions[:] = (s.positions + rng.uniform(-jitter, jitter, s.positions.shape)) % L
    s.velocities[:] = rng.normal(0.0, np.sqrt(T), s.velocities.shape)
    s.velocities -= s.velocities.mean(axis=0)
    # a tag order that is not the row order (the sort is by (cell, tag))
    s.tags[:] = rng.permutation(s.n)
    set_internal_energies(s, box, model, T)
    # internal temperatures spread by +-spread: eps = eps_c(rho) + C T, C = m c_v - 3/2
    s.internal_energy += (100.0 - 1.5) * T * rng.uniform(-spread, spread, s.n)
    return s, box, model


def cpu_eval(state, box, model):
    """CPU densities, pressures, forces, virial of ``state`` (a sorted copy; rows back in
    ``state``'s order through the tags)."""
    s = state.copy()
    nl = NeighborList(model.h, 0.0)
    nl.build(s, box)
    nt = len(s.type_names)
    cut = np.full((nt, nt), model.h ** 2)
    rho = np.empty(s.n)
    sdpd_density(s.positions, s.masses, s.typeid, box.L, box.periodic_array, nl.nbr, nl.count,
                 cut, model.kernel, model.h, rho, nl.schedule)
    a = model.compile(s)
    T, P, C = np.empty(s.n), np.empty(s.n), np.empty(s.n)
    particle_state(s.internal_energy, rho, s.masses, s.typeid, a["kind"], a["row"], a["table"],
                   T, P, C)
    f = np.zeros((s.n, 3))
    vir = np.zeros(6)
    sdpd_forces(s.positions, s.masses, s.typeid, box.L, box.periodic_array, nl.nbr, nl.count,
                cut, model.kernel, model.h, rho, P, f, vir, nl.schedule)
    order = np.argsort(s.tags)
    back = order[np.argsort(np.argsort(state.tags))]
    return SimpleNamespace(rho=rho[back], T=T[back], P=P[back], C=C[back], forces=f[back],
                           virial=vir)


def sorted_copy(state, box, r_list):
    """A copy of ``state`` in (cell, tag) order for the grid ``cell_grid(L, r_list)``, and
    ``(ncell, cell_start, sorted_cell)``."""
    s = state.copy()
    ncell = cell_grid(box.L, r_list)
    perm, cell_start, sorted_cell = sort_by_cell(s.positions, s.tags, box.lo_array, box.L,
                                                 ncell)
    s.permute(perm)
    return s, ncell, cell_start, sorted_cell


class HostBuiltDevice:
    """The device arrays of the data layout contract for a small state, rebuilt on the
    host (wrap, CPU ``sort_by_cell``, stencils) and uploaded: a test stand-in for
    ``dissipy.gpu.engine.DeviceSystem``."""

    def __init__(self, state, box, r_list, seed=SEED,
                 fields=("internal_energy", "density", "entropy")):
        self.box = box
        self.r_list = float(r_list)
        self.lo = np.asarray(box.lo_array, float)
        self.L = np.asarray(box.L, float)
        self.periodic = np.asarray(box.periodic_array, bool)
        self.seed = int(seed)
        self.step = 0
        self._host = state.copy()
        self.fields = {k: cuda.to_device(np.array(getattr(state, k), dtype=np.float64))
                       for k in fields if hasattr(state, k)}
        self._upload(self._host)

    def add_field(self, name, host_array):
        """Register a per-particle field (reordered at each rebuild)."""
        self.fields[name] = cuda.to_device(np.array(host_array, dtype=np.float64))

    def _upload(self, s):
        ncell = cell_grid(self.L, self.r_list)
        perm, cell_start, sorted_cell = sort_by_cell(s.positions, s.tags, self.lo, self.L,
                                                     ncell)
        s.permute(perm)
        extra = {k: v.copy_to_host()[perm] for k, v in self.fields.items()}
        self.ncell = ncell
        table, shift, _, half = stencil_table(ncell, self.periodic, self.L)
        assert half
        full, fshift = gpu_sdpd.full_stencil_table(ncell, self.periodic, self.L)
        d = cuda.to_device
        self.pos, self.vel, self.forces = d(s.positions), d(s.velocities), d(s.forces)
        self.inv_mass = d(1.0 / s.masses)
        self.masses = d(s.masses)
        self.typeid, self.tags = d(s.typeid), d(s.tags)
        self.cell_start, self.sorted_cell = d(cell_start), d(sorted_cell)
        self.stencil, self.shift = d(table), d(shift)
        self.full_stencil, self.full_shift = d(full), d(fshift)
        for k, v in extra.items():
            self.fields[k] = d(v)
        self.n = s.n

    def rebuild(self):
        """Wrap, sort by (cell, tag), and re-upload every array (fields reordered)."""
        s = self._host
        s.positions[:] = self.pos.copy_to_host()
        s.velocities[:] = self.vel.copy_to_host()
        s.forces[:] = self.forces.copy_to_host()
        s.positions[:] = self.lo + np.mod(s.positions - self.lo, self.L)
        self._upload(s)

    def host_state(self):
        """``(positions, velocities, tags, fields)`` as host arrays, rows in device order."""
        return (self.pos.copy_to_host(), self.vel.copy_to_host(), self.tags.copy_to_host(),
                {k: v.copy_to_host() for k, v in self.fields.items()})
