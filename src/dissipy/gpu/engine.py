"""The state on the device: :class:`DeviceSystem`, and the GPU run of a :class:`Simulation`.

A GPU run keeps the particles on the device between outputs. :meth:`DeviceSystem.advance`
makes one stretch of steps (the runner's steps between two events: outputs, thermo, health
checks, checkpoints)::

    upload the host state (rows, forces carried between steps)
    repeat n times: step(dev)          # the integrator's GPU step (gpu.integrators)
    copy every field back (to_host), the energy and virial of the last force evaluation,
    the blow-up flags; rebuild the host's neighbour list (and permute the device alike)

The host's rows are then in the order of its own neighbour list, as after a CPU step, so
writers, thermo, health checks and checkpoints see a state they know.

Row order on the device: sorted by (cell, tag) at every step (:mod:`dissipy.gpu.cells`), with
cells of edge ``>= r_list`` (the largest cut-off, no skin: the cell list is rebuilt every
step). The trajectory does not depend on where the stretches end: every kernel's result
depends on positions and tags only, never on the rows' order on entry.
"""

import numpy as np

from ..errors import InputError, SimulationError
from ..forces.driver import blowup_error
from ..forces.partners import FL_BAD_ROWS, FL_PARTNER, FL_TAG, FL_WHAT, NFLAGS
from ..neighbor.cells import cell_grid
from . import cells, integrators, runtime, sdpd
from .forces import BAD_COUNT, BAD_STEP, BAD_TAG, BAD_WHAT, NBAD, NPART, compute_forces

from .cells import CORE, THREADS


def unsupported(sim) -> list:
    """``(key, why)`` of every feature of ``sim`` the GPU path does not run (empty: all
    supported). Checked before anything is put on the device."""
    out = []
    if getattr(sim, "domain", None) is not None:
        out.append(("parallel", "a distributed (MPI) run"))
    for m in getattr(sim, "modifiers", ()):
        key = getattr(m, "input_key", "") or "modifiers"
        out.append((key, f"the modifier {m.name!r} ({type(m).__name__}: walls, pistons, "
                         "shear, reactions and energy controls run on the CPU only)"))
    if getattr(sim, "topology", None) is not None:
        out.append(("system.molecules", "molecules (bonds, angles)"))
    name = sim.integrator.name
    if name not in integrators.names():
        out.append(("dynamics.integrator", f"the integrator {name!r} (the GPU runs "
                                           f"{list(integrators.names())})"))
    box = sim.box
    if not all(bool(p) for p in box.periodic):
        out.append(("system.periodic", f"non-periodic axes (periodic = "
                                       f"{[bool(p) for p in box.periodic]}; the GPU path "
                                       "needs a fully periodic box)"))
    ncell = cell_grid(box.L, sim.r_cut)
    if np.any(ncell < 3):
        out.append(("system.box", f"the box {list(map(float, box.L))} holds "
                                  f"{list(map(int, ncell))} cells of the largest cut-off "
                                  f"{sim.r_cut:g}; the GPU path needs at least 3 per axis"))
    keys = {k for k, _ in out}  # the SDPD options the GPU does not run (empty otherwise)
    out += [x for x in sdpd.unsupported(sim) if x[0] not in keys]
    return out


def check_supported(sim, key: str = "device") -> None:
    """Raise :class:`InputError` (``param="device"``) naming every unsupported feature."""
    bad = unsupported(sim)
    if bad:
        what = "; ".join(f"{k}: {why}" for k, why in bad)
        raise InputError(f"{key} = \"gpu\" does not support {what}. Use {key} = \"cpu\" "
                         "(the default) for this input", param="device")


class DeviceSystem:
    """The particles, cell list and interaction parameters of ``sim`` on the GPU.

    Attributes (the contract the GPU schemes rely on, see docs/gpu.md)
    -----------------------------------------------------------------
    pos, vel, forces : device (N, 3) float64
    inv_mass, masses : device (N,) float64
    typeid : device (N,) int32;  tags : device (N,) int64;  image : device (N, 3) int32
    fields : dict
        Extra per-particle device arrays (the State's optional fields, e.g.
        ``internal_energy``, and those a scheme adds with :meth:`add_field`); all are
        reordered with the rows at each :meth:`rebuild`.
    cell_start (ncells + 1,), sorted_cell (N,), perm (N,) : device int64
        The (cell, tag) order of the last rebuild (as ``dissipy.neighbor.cells.sort_by_cell``).
    stencil, shift, full_stencil, full_shift : device arrays
        Half (14 columns) and full (27 columns) stencils (``dissipy.neighbor.cells``).
    ncell (3,) int64, lo (3,), L (3,), periodic (3,) bool, r_list : host constants
    seed, step, noise_step : int
    cut_sq, styles, prm, tables, th : device copies of the pair parameters
    timestep : float
    part : device (N, NPART) float64
        Per-particle partial sums of the last thermo force evaluation.
    bad : device (NBAD,) int64
        Blow-up flags (:mod:`dissipy.gpu.forces`).
    """

    def __init__(self, sim, key: str = "device"):
        check_supported(sim, key)
        self.description = runtime.require_gpu(key, "gpu")
        cu = runtime.cuda()
        self.cuda = cu
        box = sim.box
        self.n = int(sim.state.n)
        self.lo = np.ascontiguousarray(box.lo_array, np.float64)
        self.L = np.ascontiguousarray(box.L[:3], np.float64)
        self.periodic = np.ascontiguousarray(box.periodic_array, np.bool_)
        self.r_list = float(sim.r_cut)
        self.ncell = cell_grid(self.L, self.r_list).astype(np.int64)
        self.ncells = int(np.prod(self.ncell))
        self.seed = int(sim.seed)
        self.step = int(sim.step)
        self.noise_step = self.step
        self.timestep = float(sim.integrator.timestep)
        th = sim.integrator.thermostat
        self.gaussian = bool(th.gaussian) if th is not None else True
        stencil, shift, full, full_shift = cells.stencils(self.ncell, self.periodic, self.L)
        to = cu.to_device
        self.stencil, self.shift = to(stencil), to(shift)
        self.full_stencil, self.full_shift = to(full), to(full_shift)
        self.d_lo, self.d_L, self.d_ncell = to(self.lo), to(self.L), to(self.ncell)
        self.d_periodic = to(self.periodic.astype(np.int64))
        self.cut_sq = to(np.ascontiguousarray(sim.cut_sq, np.float64))
        self.styles = to(np.ascontiguousarray(sim.styles, np.int64))
        prm = np.ascontiguousarray(sim.pair_params, np.float64)
        if prm.shape[0] == 0:  # no conservative force: one row never read
            prm = np.zeros((1,) + prm.shape[1:])
        self.nforces = int(sim.styles.shape[0])
        self.prm = to(prm)
        self.tables = to(np.ascontiguousarray(sim.tables, np.float64))
        self.th = to(np.ascontiguousarray(sim.thermostat_params, np.float64))
        self.fields = {}
        self._state_name = {}  # extra field -> State attribute it is copied from / back to
        n = self.n
        self.cell_start = cu.device_array(self.ncells + 1, np.int64)
        self.sorted_cell = cu.device_array(max(n, 1), np.int64)
        self.perm = cu.device_array(max(n, 1), np.int64)
        self.work = cells.CellWork(cu, n, self.ncells)
        self.part = cu.device_array((max(n, 1), NPART), np.float64)
        self.bad = cu.to_device(_fresh_bad())
        self.virial_has_thermostat = False
        self.thermo_ready = False
        self.upload(sim)
        self._step = integrators.builder(sim.integrator.name)(self, sim)

    # ------------------------------------------------------------------------- fields
    def add_field(self, name: str, host_array, state_name: str | None = None):
        """Put a per-particle array on the device as ``fields[name]`` (reordered with the
        rows). ``state_name``: the :class:`~dissipy.State` attribute it is uploaded from at
        each stretch and copied back to by :meth:`to_host` (None: device-only)."""
        arr = np.ascontiguousarray(host_array)
        if arr.shape[:1] != (self.n,):
            raise ValueError(f"field {name!r}: {arr.shape[0]} rows, the system has {self.n}")
        self.fields[name] = self.cuda.to_device(arr)
        if state_name is not None:
            self._state_name[name] = state_name
        return self.fields[name]

    def _all_fields(self):
        """``(name, device array)`` of every per-particle field, core ones first."""
        out = [(a, getattr(self, a)) for a, _ in CORE] + [("inv_mass", self.inv_mass)]
        return out + list(self.fields.items())

    def upload(self, sim) -> None:
        """Copy the host state of ``sim`` (its current rows) to the device, and its step."""
        s = sim.state
        if s.n != self.n:
            raise InputError(f"device = \"gpu\": the state has {s.n} particles, the device "
                             f"system {self.n}; build a new Simulation", param="device")
        to = self.cuda.to_device
        for attr, name in CORE:
            setattr(self, attr, to(np.ascontiguousarray(getattr(s, name))))
        self.inv_mass = to(np.ascontiguousarray(1.0 / s.masses))
        for name in s.field_names():
            if name not in dict(CORE).values():
                self.fields[name] = to(np.ascontiguousarray(getattr(s, name)))
                self._state_name[name] = name
        for name, sname in self._state_name.items():
            if sname not in s.field_names() and hasattr(s, sname):
                self.fields[name] = to(np.ascontiguousarray(getattr(s, sname)))
        self.step = int(sim.step)
        self.noise_step = self.step

    def to_host(self, state) -> None:
        """Copy every field back into ``state``, in the device's row order."""
        for attr, name in CORE:
            setattr(state, name, getattr(self, attr).copy_to_host())
        for fname, sname in self._state_name.items():
            setattr(state, sname, self.fields[fname].copy_to_host())

    # ------------------------------------------------------------------------- steps
    def rebuild(self) -> None:
        """Wrap the positions into the box, sort the rows by (cell, tag) and reorder every
        field (the cell list of this step, :mod:`dissipy.gpu.cells`)."""
        cells.build(self)
        cells.reorder(self, self.perm)

    def compute_forces(self, vel, with_thermostat: bool, thermo: bool = False) -> None:
        """Pair forces into ``forces`` at ``noise_step``; ``vel``: the velocities of the
        thermostat's friction (a device (N, 3) array). ``thermo``: fill ``part``."""
        compute_forces(self, vel, with_thermostat, thermo)

    def blocks(self, n: int | None = None) -> int:
        """Blocks of :data:`THREADS` threads covering ``n`` (default N) rows."""
        n = self.n if n is None else n
        return max(1, (n + THREADS - 1) // THREADS)

    # ------------------------------------------------------------------------- runs
    def advance(self, sim, nsteps: int) -> None:
        """Make ``nsteps`` steps of ``sim`` on the device, then bring the state home."""
        if nsteps <= 0:
            return
        self.upload(sim)
        self.thermo_ready = False
        for k in range(nsteps):
            self.noise_step = self.step + 1
            self._step(self, k == nsteps - 1)
            self.step += 1
        self.download(sim)

    def download(self, sim) -> None:
        """State, step, energy and virial back to ``sim``; blow-ups raised; host list rebuilt.

        Raises :class:`SimulationError` when a kernel flagged a NaN or infinite force or
        position (at the first step flagged).
        """
        self.to_host(sim.state)
        sim.step = self.step
        sim._noise_step = self.step
        bad = self.bad.copy_to_host()
        if bad[BAD_COUNT]:
            self.bad = self.cuda.to_device(_fresh_bad())
            flags = np.zeros(NFLAGS, np.int64)
            flags[FL_BAD_ROWS] = bad[BAD_COUNT]
            flags[FL_TAG] = bad[BAD_TAG]
            flags[FL_PARTNER] = -1
            flags[FL_WHAT] = bad[BAD_WHAT]
            raise (blowup_error(flags, int(bad[BAD_STEP]))
                   or SimulationError("a GPU kernel flagged a blow-up", int(bad[BAD_STEP]),
                                      kind="force"))
        if self.thermo_ready:
            part = self.part.copy_to_host()
            sim.potential_energy = float(np.sum(part[:, 0]))
            tot = np.sum(part[:, 2:14], axis=0)
            sim.virial[0] = tot[:6]
            sim.virial[1] = tot[:6] + tot[6:]
            sim.virial_has_thermostat = bool(self.virial_has_thermostat)
        perm = sim.nlist.build(sim.state, sim.box, sim.step)
        sim._rows_changed()
        self._host_perm(perm)

    def _host_perm(self, perm) -> None:
        """Apply the host's permutation to the device-only fields (kept aligned with the
        host rows; the others are uploaded again at the next stretch)."""
        only = [k for k in self.fields if k not in self._state_name]
        if only:
            d_perm = self.cuda.to_device(np.ascontiguousarray(perm, np.int64))
            for name in only:
                self.fields[name] = cells.gathered(self, self.fields[name], d_perm)


def _fresh_bad():
    b = np.zeros(NBAD, np.int64)
    b[BAD_TAG] = np.iinfo(np.int64).max
    b[BAD_STEP] = np.iinfo(np.int64).max
    b[BAD_WHAT] = 0
    return b


def run(sim, steps: int) -> None:
    """:meth:`dissipy.Simulation.run` on the device: stretches between the steps where a
    callback or writer acts (every step when a plain callback is attached)."""
    engine = sim.engine
    writers = sim.operations.writers
    done = 0
    while done < steps:
        n = steps - done
        if sim.callbacks:
            n = 1
        elif writers:
            nxt = [t for t in (w.trigger.next_after(sim.step) for w in writers) if t is not None]
            if nxt:
                n = max(1, min(n, min(nxt) - sim.step))
        engine.advance(sim, n)
        done += n
        for cb in sim.callbacks:
            cb(sim)
        if writers:
            sim.operations.write_due(sim)
    sim.check_finite()
