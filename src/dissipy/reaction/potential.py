"""A conservative pair potential that depends on the progress variables (reactant -> product).

For a pair (i, j) within the cut-off, with ``lbar_ij = (lambda_i + lambda_j) / 2``::

    u_ij(r, lambda) = (1 - lbar_ij) u_R(r) + lbar_ij u_P(r)
    F_ij            = -d u_ij / dr e_ij = [(1 - lbar_ij) F_R(r) + lbar_ij F_P(r)] e_ij

(force on ``i``; ``-F_ij`` on ``j``; ``r_ij = q_i - q_j``), where ``u_R`` and ``u_P`` are two
ordinary pair forces (:class:`dissipy.forces.pair.PairForce`: e.g. two
:class:`~dissipy.forces.Exp6` or two :class:`~dissipy.forces.SoftRepulsion` with different
parameters). The forces are ``-grad_q U`` at fixed ``lambda``; the energy that changes of
``lambda`` move into or out of ``U`` is given back to the internal energies by
:class:`dissipy.reaction.Reaction`, which keeps the total energy exactly conserved. This is
the reactive DPDE of Maillet, Vallverdu, Desbiens and Stoltz, Europhys. Lett. 96, 68007
(2011) (a mixing rule linear in the progress variables).

The pair loop is :func:`dissipy.reaction.blend.blend_pairs`. Its virial is added to both
rows of ``sim.virial`` (it is a conservative force), so the reported pressures include it;
the configurational temperature ``T_conf`` of :mod:`dissipy.analysis.thermo` does not.

The pair store. Each force evaluation (:meth:`ReactivePotential.extra_forces`) keeps, per
listed pair within the cut-off, ``u_P - u_R`` and ``F_P - F_R`` (16 bytes per listed pair:
a slot for each of the ``sum_i count_i`` entries of the neighbour list, row offsets
:func:`~dissipy.reaction.blend.store_offsets`; 25 % room to grow), with a stamp of what they were
computed from: the list (``NeighborList.generation``, the arrays' identities), the bits of the
positions, of the types and of the box (``sim.pair_L``, the periodic flags), and the compiled
parameters. :meth:`ReactivePotential.progress_change` (the reaction step, at the end of the
step) uses them when the stamp still matches, and evaluates ``u_R, u_P`` again otherwise (a
rebuilt list, moved particles, changed types or box, a restored checkpoint before its first
force evaluation): the same bits either way (:mod:`dissipy.reaction.blend`). The DPDE
integrators leave the positions where the last force evaluation saw them (their pair sweeps
change velocities and internal energies only), so the store serves every step.
"""

import numpy as np

from ..dynamics.modifiers import Modifier
from ..errors import InputError
from ..forces.pair import PairForce
from .blend import (SPLIT_OWN, SPLIT_PAIR, STORE_NONE, STORE_READ, STORE_WRITE, blend_pairs,
                    blend_pairs_parallel, store_offsets)
from .progress import ensure_progress
from ..analysis.per_particle import blended_per_particle_virial

SPLITS = {"pair": SPLIT_PAIR, "own": SPLIT_OWN}


class ReactivePotential(Modifier):
    """``U(q, lambda) = sum_pairs (1 - lbar_ij) u_R(r_ij) + lbar_ij u_P(r_ij)`` (module docstring).

    Parameters
    ----------
    reactant, product : PairForce
        The pair forces of pure reactant (``lambda = 0``) and pure product (``lambda = 1``)
        matter; every type pair of the state must be set in both (a pair that does not
        interact can be given a zero amplitude). Styles may differ. Do not give the same
        interaction again as an ordinary force of the :class:`~dissipy.Simulation`.
    name : str
        Modifier name (default ``"reactive_potential"``).

    Notes
    -----
    The neighbour list of the simulation covers the ordinary forces, the integrator's
    (thermostat's) cut-offs and :meth:`cutoff` of every modifier, so this potential's range
    extends it; a range beyond half the shortest periodic box edge is refused by the
    :class:`~dissipy.Simulation` (:meth:`attach` keeps a check that it is covered).
    """

    distributed = True  # its pair loop colour by colour (Domain.pair_pass)
    collective_thermo = True  # no energy term or column of its own (its energy is E_pot's)

    #: :class:`~dissipy.reaction.Reaction` gives the changes of this energy to the particles
    depends_on_progress = True

    def __init__(self, reactant, product, name: str = "reactive_potential"):
        for what, f in (("reactant", reactant), ("product", product)):
            if not isinstance(f, PairForce):
                raise InputError(f"ReactivePotential.{what}: expected a dissipy pair force "
                                 f"(e.g. dissipy.forces.Exp6), got {type(f).__name__}")
        if not isinstance(name, str) or not name.isidentifier():
            raise InputError(f"ReactivePotential.name = {name!r}: expected an identifier")
        self.reactant, self.product, self.name = reactant, product, name
        self._compiled = None
        self._pairs = None  # the pair store (module docstring), its row offsets, its stamp
        self._first = None
        self._stamp = None

    # ------------------------------------------------------------------------- compiling
    def compile(self, type_names):
        """Dense parameter rows, tables, style ids and squared cut-offs for ``type_names``."""
        names = list(type_names)
        for what, f in (("reactant", self.reactant), ("product", self.product)):
            for t in f.types or ():
                if t not in names:
                    raise InputError(f"ReactivePotential.{what} ({type(f).__name__}): unknown "
                                     f"particle type {t!r}; the state has types {names}")
        prm_r = self.reactant.compile(names)
        prm_p = self.product.compile(names)
        rc = np.maximum(prm_r[..., 0], prm_p[..., 0])
        return dict(prm_r=prm_r, prm_p=prm_p,
                    tab_r=np.ascontiguousarray(self.reactant.tables(), dtype=np.float64),
                    tab_p=np.ascontiguousarray(self.product.tables(), dtype=np.float64),
                    styles=np.array([self.reactant.style_id, self.product.style_id], np.int64),
                    r_cut=rc, cut_sq=rc * rc)

    def cutoff(self, sim) -> float:
        """Largest cut-off of the two forces [length] (what the neighbour list must cover)."""
        return float(self.compile(sim.state.type_names)["r_cut"].max())

    # ----------------------------------------------------------------------------- hooks
    def attach(self, sim) -> None:
        """Compile for ``sim``'s types; add ``state.progress`` (zeros) if absent; check cut-offs."""
        c = self.compile(sim.state.type_names)
        names = sim.state.type_names
        rc = c["r_cut"]
        if rc.max() > sim.r_cut:
            a, b = np.unravel_index(int(np.argmax(rc)), rc.shape)
            raise InputError(f"ReactivePotential {self.name!r}: cut-off {rc.max()} for the "
                             f"pair {(names[a], names[b])!r} exceeds the neighbour-list cut-off "
                             f"{sim.r_cut} (the longest cut-off of the simulation's pair forces "
                             "and thermostat); give the thermostat (DPDEThermostat r_cut) or an "
                             "ordinary pair force a cut-off of at least that much, or shorten "
                             "the reactant/product r_cut")
        ensure_progress(sim.state, f"ReactivePotential {self.name!r}")
        self._compiled = c
        self._stamp = None

    def _kernel(self, sim):
        return blend_pairs_parallel if sim.nlist.threaded() else blend_pairs

    def _stamp_now(self, sim):
        """What the pair store depends on (module docstring), as it is now."""
        s, nl = sim.state, sim.nlist
        return (id(self._compiled), nl.generation, id(nl.nbr), id(nl.count), nl.nbr.shape,
                s.positions.tobytes(), s.typeid.tobytes(), np.asarray(sim.pair_L).tobytes(),
                np.asarray(sim.box.periodic_array).tobytes())

    def store_valid(self, sim) -> bool:
        """Whether the pair store holds the pairs of ``sim`` as they are now."""
        return self._stamp is not None and self._stamp == self._stamp_now(sim)

    def _run(self, sim, c, x, split, forces, share, virial, store=STORE_NONE):
        """The blend loop; its energy, or on MPI ranks its per-task partial sums (energy,
        virial; :meth:`dissipy.parallel.Domain.pair_pass`), ``forces`` and ``share``
        exchanged colour by colour. ``store``: :data:`~dissipy.reaction.blend.STORE_WRITE`
        fills the pair store, ``STORE_READ`` uses it (the caller checked it is valid)."""
        s, k = sim.state, self._compiled
        pairs = first = None
        if store == STORE_WRITE:
            self._stamp = None  # valid once written
            self._first = store_offsets(sim.nlist.count)
            m = int(self._first[-1])
            if self._pairs is None or self._pairs.shape[0] < m:
                self._pairs = np.empty((m + m // 4, 2))
        if store != STORE_NONE:
            pairs, first = self._pairs, self._first
        args = (s.positions, s.typeid, sim.pair_L, sim.box.periodic_array, sim.nlist.nbr,
                sim.nlist.count, k["cut_sq"], k["styles"], k["prm_r"], k["tab_r"], k["prm_p"],
                k["tab_p"], float(c), x, split, forces, share, virial)
        if sim.domain is None:
            out = float(self._kernel(sim)(*args, sim.nlist.schedule, None, store, pairs,
                                          first))
            if store == STORE_WRITE:
                self._stamp = self._stamp_now(sim)
            return out

        def run_colour(sched):
            part = np.empty((sched[1].shape[0], 7))
            self._kernel(sim)(*args, sched, part, store, pairs, first)
            return part

        out = sim.domain.pair_pass(run_colour, [forces, share])
        if store == STORE_WRITE:
            self._stamp = self._stamp_now(sim)
        return out

    def extra_forces(self, sim, forces: np.ndarray) -> float:
        """Add ``-grad_q U(q, lambda)`` to ``forces`` and its virial to ``sim.virial``; return U
        (on MPI ranks: both recorded as a term of the force evaluation,
        :meth:`dissipy.parallel.Domain.add_energy_term`; 0 returned)."""
        s = sim.state
        w = np.zeros(6)
        energy = self._run(sim, 1.0, s.progress, SPLIT_PAIR, forces, np.zeros(s.n), w,
                           STORE_WRITE)
        if sim.domain is not None:
            sim.domain.add_energy_term(None, [energy])
            return 0.0
        sim.virial += w
        return energy

    def per_particle(self, sim, energy, virial) -> None:
        """Add ``1/2 sum_j u_ij`` and ``1/2 sum_j r_ij (x) F_ij`` to each particle's ``energy``
        and ``virial`` (:func:`dissipy.analysis.per_particle.blended_per_particle_virial`)."""

        s, k = sim.state, self._compiled
        blended_per_particle_virial(s.positions, s.typeid, sim.pair_L, sim.box.periodic_array,
                                    sim.nlist.nbr, sim.nlist.count, k["cut_sq"], k["styles"],
                                    k["prm_r"], k["tab_r"], k["prm_p"], k["tab_p"],
                                    s.progress, energy, virial)

    def per_particle_energy(self, sim, split: str = "pair") -> np.ndarray:
        """Per-particle shares ``e_i`` of ``U(q, lambda)`` [energy], ``sum_i e_i = U``.

        ``split="pair"``: ``e_i = 1/2 sum_j u_ij``; ``"own"``: ``e_i = 1/2 sum_j [u_R(r_ij) +
        lambda_i (u_P - u_R)(r_ij)]`` (see :mod:`dissipy.reaction.blend`).
        """
        s = sim.state
        share = np.zeros(s.n)
        self._run(sim, 1.0, s.progress, SPLITS[split], np.zeros((s.n, 3)), share, np.zeros(6))
        return share

    def progress_change(self, sim, dlam, split, share, forces, virial) -> float:
        """Changes caused by ``lambda -> lambda + dlam`` at fixed positions; return ``Delta U``.

        Accumulates the per-particle shares ``Delta e_i`` (``sum_i Delta e_i = Delta U``) into
        ``share``, the change of the forces into ``forces`` and of the virial into ``virial``
        (6,). Nothing of ``sim`` is modified. ``split``: ``SPLIT_PAIR`` or ``SPLIT_OWN``.
        On MPI ranks: returns the per-task partial sums instead (:meth:`_run`). Takes
        ``u_P - u_R`` and ``F_P - F_R`` from the pair store when it is valid (module
        docstring; the same bits as evaluating them again).
        """
        store = STORE_READ if self.store_valid(sim) else STORE_NONE
        return self._run(sim, 0.0, dlam, split, forces, share, virial, store)

    def to_dict(self) -> dict:
        """Plain-data description."""
        return {"modifier": "reactive_potential", "name": self.name,
                "reactant": self.reactant.to_dict(), "product": self.product.to_dict()}
