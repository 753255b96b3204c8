"""Body forces (gravity-like accelerations) that drive Poiseuille flows.

``F_i = m_i g`` on the particles of the chosen types; with ``reverse_axis`` set, the
acceleration changes sign between the two halves of the box along that axis (the periodic
"reverse Poiseuille" set-up of Backer, Lowe, Hoefsloot & Iedema, J. Chem. Phys. 122, 154503
(2005): two counter-flowing plane Poiseuille flows without walls). The work done,
``W = sum_i F_i . (q_i(t + dt) - q_i(t))``, is accumulated exactly after each drift (the
velocities are then those of the drift); ``energy = -W`` completes the conserved energy.

The work is summed block by block (the rows of one row of cells along x, or of one of its
segments, in row order),
each block's share accumulated over the steps, and the blocks' shares summed in block
order when the work is read: a distributed run, where each rank accumulates the blocks it
owns, gives the same bits as one process (:mod:`dissipy.state.ordered_sums`).
"""

import numpy as np

from .. import validation as v
from ..dynamics.modifiers import Modifier
from ..errors import InputError
from ..state.ordered_sums import add_block_power, ordered_total, owned_blocks

AXES = {"x": 0, "y": 1, "z": 2}


class BodyForce(Modifier):
    """A uniform acceleration on some particle types.

    Parameters
    ----------
    acceleration : 3 floats
        ``g`` [length/time^2].
    types : sequence of str, optional
        Types it acts on (default: all).
    reverse_axis : {"x", "y", "z"}, optional
        Reverse ``g`` on the upper half of the box along this axis (periodic Poiseuille).
    name : str
    """

    distributed = True  # the work summed block by block (module docstring)
    collective_thermo = True  # energy and thermo: the ranks' block sums joined exactly

    def __init__(self, acceleration, types=None, reverse_axis=None, name="body_force"):
        self.acceleration = np.asarray(v.real_vector("BodyForce.acceleration", acceleration),
                                       dtype=float)
        if self.acceleration.shape != (3,):
            raise InputError(f"BodyForce.acceleration = {acceleration!r}: expected 3 numbers")
        self.types = None if types is None else tuple(str(t) for t in
                                                       ([types] if isinstance(types, str)
                                                        else types))
        if reverse_axis is not None and reverse_axis not in AXES:
            raise InputError(f"BodyForce.reverse_axis = {reverse_axis!r}: expected one of "
                             f"{sorted(AXES)} or None")
        self.reverse_axis = reverse_axis
        self.name = str(name)
        self._reset()

    def _reset(self):
        #: the work done on each block this process owns, accumulated over the steps
        self._parts = None
        self._loaded = np.zeros(1)   # the per-block work of a checkpoint (all blocks)
        self._gathered = None        # every rank's parts, summed (rank 0, at output steps)

    def _own_parts(self, sim) -> np.ndarray:
        """This process's per-block work (the loaded work of the blocks it owns at first)."""
        if self._parts is None:
            nblock = sim.nlist.block_rows().shape[0] - 1
            owned = self._owned(sim, nblock)
            full = np.zeros(max(nblock, self._loaded.shape[0]))
            full[:self._loaded.shape[0]] = self._loaded
            if full.shape[0] > nblock:  # a saved layout wider than this grid: fold into 0
                full[0] = ordered_total(full)
                full = full[:nblock]
            self._parts = np.where(owned, full, 0.0)
        return self._parts

    @staticmethod
    def _owned(sim, nblock) -> np.ndarray:
        return owned_blocks(sim, nblock)

    @property
    def work(self) -> float:
        """The work done so far [energy] (on rank 0 of a distributed run: as of the last
        output step)."""
        parts = self._gathered if self._gathered is not None else self._parts
        if parts is None:
            return ordered_total(self._loaded)
        return ordered_total(parts)

    def gather_over_ranks(self, domain, sim) -> None:
        """Collective (:meth:`dissipy.parallel.Domain.global_view`): rank 0 gets every
        rank's per-block work (each block's from its owner: the sum is exact)."""
        every = domain.comm.gather(self._own_parts(sim), root=0)
        self._gathered = None if every is None else np.sum(every, axis=0)

    def attach(self, sim) -> None:
        names = sim.state.type_names
        for t in self.types or ():
            if t not in names:
                raise InputError(f"BodyForce.types: unknown type {t!r}; the state has {names}")
        self._acting = (np.ones(len(names), bool) if self.types is None
                        else np.array([n in self.types for n in names]))
        self._reset()

    def _forces(self, sim) -> np.ndarray:
        s = sim.state
        f = (s.masses * self._acting[s.typeid])[:, None] * self.acceleration[None, :]
        if self.reverse_axis is not None:
            a = AXES[self.reverse_axis]
            lo, length = sim.box.lo_array[a], sim.box.L[a]
            upper = ((s.positions[:, a] - lo) % length) >= 0.5 * length
            f[upper] *= -1.0
        return f

    def extra_forces(self, sim, forces) -> float:
        forces += self._forces(sim)
        return 0.0

    def after_drift(self, sim) -> None:
        # the drift moved q by dt v (v: the velocities of the drift); F of the old positions
        # differs from F of the new ones only for particles crossing the reversal plane
        if sim.nlist.schedule is None:  # the first neighbour step of a simulation: no drift
            return
        parts = self._own_parts(sim)
        add_block_power(self._forces(sim), sim.state.velocities, sim.nlist.block_rows(),
                         float(sim.integrator.timestep), self._owned(sim, parts.shape[0]),
                         parts)

    def whole_work(self, sim) -> float:
        """:attr:`work` of the whole system: on the ranks of a distributed ``sim``
        collective (every rank's per-block work joined exactly), else :attr:`work`."""
        dom = getattr(sim, "domain", None)
        if dom is None:
            return self.work
        return ordered_total(dom.comm.allreduce_disjoint(self._own_parts(sim)))

    def energy(self, sim) -> float:
        return -self.whole_work(sim)

    def thermo(self, sim) -> dict:
        return {f"{self.name}_work": self.whole_work(sim)}

    def state_dict(self) -> dict:
        parts = self._gathered if self._gathered is not None else self._parts
        return {"work": np.array(self._loaded if parts is None else parts, dtype=np.float64)}

    def load_state_dict(self, d: dict) -> None:
        # one value per block (an older checkpoint's single total counts as block 0's)
        self._reset()
        self._loaded = np.array(np.asarray(d["work"], dtype=np.float64).ravel())

    def to_dict(self) -> dict:
        return {"modifier": "body_force", "name": self.name,
                "acceleration": self.acceleration.tolist(),
                "types": None if self.types is None else list(self.types),
                "reverse_axis": self.reverse_axis}
