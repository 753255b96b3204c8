"""``dissipy run`` on several MPI ranks: one run, rank 0 writes every file.

Every rank builds the same simulation (:mod:`dissipy.parallel`) and runs the step loop;
rank 0 alone owns the output folder (its lock, the writers, the checkpoint and the log). At
an output step of particles (trajectory, g(r), profiles, checkpoint) all ranks gather the
owned rows on rank 0 (:meth:`dissipy.parallel.Domain.global_view`), which writes what one
process would write. Thermo rows and health checks gather nothing where the simulation's
columns allow it (:func:`dissipy.analysis.thermo.collective_thermo`: every integrator and
modifier that runs distributed): every rank sums its own particles, block by block, and one
exact reduction gives every rank the single-process values; rank 0 writes the row.
Whatever rank 0 does alone is collective in its outcome: an exception there (a refused
folder, a full disk) is sent to every rank and raised on each, so all ranks take the same
path and end together. Signals: a SIGINT or SIGTERM on any rank is seen by all at the next
step (one reduction per step), and the run checkpoints and stops as one process does.
"""

import signal
import time
from pathlib import Path

import numpy as np

from .analysis.thermo import collective_thermo, thermo_quantities
from .config import build_simulation
from .io import outdir as od
from .io.checkpoint import CheckpointRows, read_checkpoint
from .io.lock import RunLock, held_by
from .parallel import Domain
from .parallel.comm import on_root
from .runner import (NullProgress, Runner, RunResult, _resume_locked, _Stop, _with_notes,
                     default_directory)


class _Progress:
    """Rank 0's progress, updated at output and health-check steps only (every rank must
    stop its step loop at the same steps, and a progress interval could differ)."""

    interval = None

    def __init__(self, inner):
        self._inner = inner

    def start(self, *a, **k):
        self._inner.start(*a, **k)

    def update(self, done):
        self._inner.update(done)

    def close(self):
        self._inner.close()


class DistributedRunner(Runner):
    """:class:`~dissipy.runner.Runner` for a simulation with a domain (module docstring)."""

    def __init__(self, sim, cfg, directory, resumed=None, progress=None, say=None):
        self.domain = sim.domain
        self.comm = sim.domain.comm
        root = self.comm.rank == 0
        progress = _Progress(progress or NullProgress()) if root else NullProgress()
        view = self.domain.global_view(sim)  # collective: the whole system on rank 0
        if root:
            on_root(self.comm, lambda: Runner.__init__(self, view, cfg, directory, resumed,
                                                       progress, say))
        else:
            on_root(self.comm, lambda: None)
            Runner.__init__(self, sim, cfg, directory, resumed, progress, None)
        # the loop stops at the same steps on every rank: rank 0's triggers everywhere
        self.triggers = self.comm.bcast(self.triggers)
        # and every rank keeps the SER step's inputs where rank 0's profiles need them
        sim.thermostat_virial_requests[:] = self.comm.bcast(
            list(sim.thermostat_virial_requests) if root else None)
        self.sim = sim
        self._in_view = False

    def _writers(self) -> list:
        return super()._writers() if self.comm.rank == 0 else []

    # every file operation on rank 0, its outcome on all ranks
    def _open(self):
        on_root(self.comm, super()._open)

    def _root_view(self, fn):
        """Collective: gather the system, run ``fn`` on rank 0 with ``self.sim`` its view."""
        if self._in_view:
            return fn()
        view = self.domain.global_view(self.sim)

        def act():
            real, self.sim, self._in_view = self.sim, view, True
            try:
                return fn()
            finally:
                self.sim, self._in_view = real, False

        return on_root(self.comm, act)

    def _collective(self) -> bool:
        """Whether the health checks and the thermo rows are computed on every rank from
        its own particles (:func:`~dissipy.analysis.thermo.collective_thermo`), so that
        only the outputs of particles gather them."""
        return not self._in_view and collective_thermo(self.sim)

    def _final_drift(self):
        if self._collective():
            Runner._final_drift(self)  # collective sums; rank 0 says it
        else:
            self._root_view(lambda: Runner._final_drift(self))  # on the whole system, rank 0

    def _health(self):
        if self._collective():
            return Runner._health(self)  # every check collective, nothing gathered
        if not self._in_view:
            self.sim.check_finite()  # collective, before gathering a broken state
        self._root_view(lambda: Runner._health(self))

    def _write_due(self, final):
        if self._in_view:
            return Runner._write_due(self, final)
        s = self.sim.step
        due = [k for k, w in enumerate(self.writers) if w.trigger(s) or (final and w.final)]
        checkpoint = self.checkpoint_trigger is not None and self.checkpoint_trigger(s)
        # rank 0 decides: nothing, a thermo row alone (no particle gathered), or the whole
        # system gathered for the writers of particles and the checkpoint
        thermo_only = (bool(due) and not (checkpoint or final) and self._collective()
                       and all(self.writers[k].name == "thermo" for k in due))
        plan = self.comm.bcast("thermo" if thermo_only else
                               "view" if due or checkpoint or final else None)
        if plan == "thermo":
            row = thermo_quantities(self.sim)  # collective: the row of one process

            def write():
                for k in due:
                    if self.last.get(k) != s:
                        self.writers[k].write(row)
                        self.last[k] = s

            on_root(self.comm, write)
        elif plan == "view":
            try:
                self._root_view(lambda: Runner._write_due(self, final))
            finally:
                self.last_checkpoint = self.comm.bcast(self.last_checkpoint)

    def _write(self, k):
        self._root_view(lambda: Runner._write(self, k))

    def _checkpoint(self):
        if self._in_view:
            return Runner._checkpoint(self)
        try:
            self._root_view(lambda: Runner._checkpoint(self))
        finally:
            self.last_checkpoint = self.comm.bcast(self.last_checkpoint)

    def _write_at_failure(self) -> None:
        try:  # one collective gather, then rank 0 writes what the writers ask for
            self._root_view(lambda: Runner._write_at_failure(self))
        except Exception:  # noqa: BLE001 - the state may be unusable (the run failed)
            pass

    def _poll(self, sim):
        signum = self.comm.allreduce_max(int(self._signal or 0))
        if signum:
            self._signal = signum
            raise _Stop

    def _install_signals(self):
        previous = super()._install_signals()

        def handler(signum, frame):  # no KeyboardInterrupt mid-collective: ranks would hang
            self._signal = self._signal or signum

        for s in previous:
            signal.signal(s, handler)
        return previous

    def _done_message(self, first, seconds) -> str:
        steps = self.sim.step - first
        rate = steps * self.domain.n_global / seconds if seconds > 0 else float("inf")
        px, py, pz = self.domain.decomp.grid
        grid = (f"a {py} x {pz} grid across y and z" if px == 1 else
                f"a {px} x {py} x {pz} grid across x, y and z")
        return (f"done: {steps} steps in {seconds:.3g} s ({rate:.3g} particle-steps/s on "
                f"{self.comm.size} processes, {grid}); results in {self.directory}")


def start(cfg, comm, directory=None, overwrite=False, progress=None, on_directory=None,
          say=None, grid=None) -> RunResult:
    """:func:`dissipy.runner.start` on the ranks of ``comm`` (every rank calls it)."""
    t0 = time.perf_counter()
    directory = Path(directory) if directory is not None else default_directory(cfg)
    root = comm.rank == 0
    lock = RunLock(directory, cfg.source) if root else None

    def probe():
        holder = held_by(directory)
        if holder is not None:
            raise lock.refusal(holder)

    on_root(comm, probe)
    sim = build_simulation(cfg, progress=progress if root else None,
                           domain=Domain(comm, grid or cfg.parallel.grid))
    runner = DistributedRunner(sim, cfg, directory, progress=progress, say=say)
    on_root(comm, lambda: od.prepare_new(directory, overwrite, cfg.source, lock=lock))
    try:
        if on_directory is not None and root:
            on_directory(directory, False)
        runner.timings["set-up"] = time.perf_counter() - t0
        return _with_notes(runner.run(), runner)
    finally:
        if root:
            lock.release()


def resume(directory, comm, overrides=(), progress=None, on_directory=None, say=None,
           grid=None) -> RunResult:
    """:func:`dissipy.runner.resume` on the ranks of ``comm``: the checkpoint (written by any
    number of processes) continues bit for bit on these."""
    root = comm.rank == 0
    directory = on_root(comm, lambda: od.check_resume(directory))
    lock = RunLock(directory, f"{directory / od.CHECKPOINT} (saved input)", "--resume") \
        if root else None
    on_root(comm, lambda: lock.acquire())
    def build(cfg, ck):  # each rank reads its own rows of the checkpoint
        domain = Domain(comm, _resume_grid(comm, grid, cfg))
        domain.source = CheckpointRows(ck)
        return build_simulation(cfg, state=domain.source.template(), box=ck.box,
                                domain=domain)

    try:
        return _resume_locked(
            directory, overrides, progress if root else None,
            on_directory if root else None, say if root else None, build=build,
            runner_cls=DistributedRunner,
            # rank 0 verifies the file in chunks; the per-particle data stay on disk
            read=lambda path: on_root(comm, lambda: read_checkpoint(path, particles=False)))
    finally:
        if root:
            lock.release()


def _resume_grid(comm, grid, cfg):
    """The rank grid of a resumed run: the one given, else the saved input's when it was
    made for this number of processes (a run saved on P resumes on any P')."""
    grid = grid or cfg.parallel.grid
    if grid is not None and int(np.prod(grid)) != comm.size:
        return None
    return grid
