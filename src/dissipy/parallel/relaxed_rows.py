"""The relaxed fill of a distributed run, handed to the run without gathering it.

A fill with ``system.fill.equilibrate_steps`` is relaxed by a distributed Langevin run (its
own :class:`~dissipy.parallel.Domain`: cuts along y and z, whole pencils). One process then
redraws the velocities in tag order from Maxwell-Boltzmann (drift removed), zeroes the
forces and the image counters. :class:`RelaxedRows` does the same without any rank holding
the whole system: each rank sends the particles it owns in the relaxation to the ranks that
hold their cells in the run's decomposition (one all-to-all), and every rank draws the
velocities of the whole system chunk by chunk, keeping its own
(:func:`dissipy.state.fill_rows.velocities_of_rows`: the bits of one process).
"""

import numpy as np

from ..neighbor.cells import cell_of_rows
from ..state.fill_rows import RowSource, velocities_of_rows
from ..state.geometry import wrap_positions
from ..state.state import State, take_rows_of


class RelaxedRows(RowSource):
    """The rows of a relaxed fill (module docstring).

    Parameters
    ----------
    sim : dissipy.Simulation
        The relaxation, run, with its domain; its state is given up to this source.
    fill : dissipy.state.fill_rows.RowSource
        The fill it started from, whose ``codes`` (the type of every tag) were kept.
    velocity_seed : int
        Seed of the velocity draw (a Philox generator, as the whole build's).
    temperature : float
        Of the velocity draw [energy].
    finish : callable, optional
        As :attr:`RowSource.finish`.
    """

    def __init__(self, sim, fill, velocity_seed, temperature, finish=None):
        super().__init__(fill.n, fill.type_names, finish)
        self.sim, self.fill = sim, fill
        self.velocity_seed, self.temperature = int(velocity_seed), float(temperature)

    def _velocities(self, tags):
        rng = np.random.Generator(np.random.Philox(self.velocity_seed))
        return velocities_of_rows(rng, self.fill.codes, self.fill.per_type, self.temperature,
                                  tags)

    def _state(self, pos, typeid, tags) -> State:
        state = State(pos, self._velocities(tags), self.fill.per_type[typeid], typeid,
                      self.type_names, tags=tags)
        if self.finish is not None:
            self.finish(state, self.fill.codes)
        return state

    def rows_on(self, domain, box, whole: bool = False) -> State:
        """Collective: this rank's rows in ``domain`` (the run's decomposition, attached):
        the relaxed particles in the cells it holds, in tag order; ``whole``: every
        particle, in the single-process row order of the relaxed state."""
        sim = self.sim
        rdom = sim.domain
        if whole:  # the single-process order (the relaxation's last build, then tags)
            got = rdom.gather(sim)
            s = rdom.comm.bcast(None if got is None else got[0])
            order = np.argsort(s.tags, kind="stable")
            vel = np.empty((s.n, 3))
            vel[order] = self._velocities(s.tags[order])
            state = State(s.positions, vel, s.masses, s.typeid, self.type_names, tags=s.tags)
            if self.finish is not None:
                self.finish(state, self.fill.codes)
            return state
        s = sim.state
        rows = np.flatnonzero(rdom.owned)
        pos = take_rows_of(s.positions, rows)
        p = pos.copy()
        wrap_positions(p, np.zeros(p.shape, np.int32), box.lo_array, box.L, box.periodic_array)
        block = domain.decomp.block_of_cell(cell_of_rows(p, box.lo_array, box.L, domain.ncell))
        held = domain.decomp.held[:, block]  # (ranks, rows): who keeps each particle
        mine = (pos, s.typeid[rows], s.tags[rows])
        sends = [tuple(take_rows_of(a, np.flatnonzero(held[q])) for a in mine)
                 for q in range(domain.size)]
        parts = domain.comm.alltoall(sends) if domain.size > 1 else sends
        pos = np.concatenate([q[0] for q in parts])
        typeid = np.concatenate([q[1] for q in parts])
        tags = np.concatenate([q[2] for q in parts])
        order = np.argsort(tags, kind="stable")
        return self._state(pos[order], typeid[order], tags[order])

    def template(self) -> State:
        state = self.fill.template()  # (made without finish: the relaxation runs first)
        if self.finish is not None:
            self.finish(state, None)
        return state
