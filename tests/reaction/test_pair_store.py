"""The pair store of ReactivePotential: the reaction step's ``c = 0`` blend from the values
kept by the force evaluation, bit for bit as the loop that evaluates ``u_R, u_P`` again.

* kernel level (serial and threaded, both energy splits, two types with different cut-offs,
  Exp-6 and mixed styles): ``STORE_WRITE`` leaves the ``c = 1`` results unchanged, and the
  ``c = 0`` pass with ``STORE_READ`` equals the one with ``STORE_NONE`` in every bit; a store
  written at other positions gives other results (the comparison can fail);
* in a Simulation: the stamp is valid after a step, invalid after moving a particle, a list
  rebuild, a change of types or a restore, valid again after the next force evaluation; a
  run with the store gives the bits of a run that never uses it, with a restore midway.
"""

import pathlib
import sys

import numpy as np
import pytest

from dissipy.dynamics import DPDEMetropolis, DPDEShardlow
from dissipy.forces.driver import row_order
from dissipy.reaction import Arrhenius, Reaction, ReactivePotential
from dissipy.reaction.blend import (SPLIT_OWN, SPLIT_PAIR, STORE_NONE, STORE_READ,
                                    STORE_WRITE, blend_pairs, blend_pairs_parallel,
                                    store_offsets)

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))
from reaction_reference import reactive_fluid, soft_pair  # noqa: E402
from test_reactive_potential import _listed_state, _pairs  # noqa: E402

SPLITS = {"pair": SPLIT_PAIR, "own": SPLIT_OWN}


def _blend(kernel, box, state, nlist, k, c, x, split, schedule, store, pairs):
    forces, share, virial = np.zeros((state.n, 3)), np.zeros(state.n), np.zeros(6)
    e = kernel(state.positions, state.typeid, box.L, box.periodic_array, nlist.nbr,
               nlist.count, k["cut_sq"], k["styles"], k["prm_r"], k["tab_r"], k["prm_p"],
               k["tab_p"], c, x, SPLITS[split], forces, share, virial, schedule, None, store,
               pairs, None if pairs is None else store_offsets(nlist.count))
    return e, forces, share, virial


def _same_bits(a, b):
    return all(np.array_equal(np.asarray(x).view(np.int64), np.asarray(y).view(np.int64))
               for x, y in zip(a, b))


@pytest.mark.parametrize("threaded", [False, True], ids=["serial", "threaded"])
@pytest.mark.parametrize("split", ["pair", "own"])
@pytest.mark.parametrize("case", ["soft_two_types", "exp6", "mixed"])
def test_stored_change_pass_equals_fresh_evaluation_bit_for_bit(case, split, threaded):
    box, state, nlist, lam = _listed_state(case, n=600, L=6.0, seed=2)
    kernel, sched = (blend_pairs_parallel, nlist.schedule) if threaded else (
        blend_pairs, row_order(state.n))
    if threaded:
        assert nlist.colourable
    k = ReactivePotential(*_pairs(case)).compile(state.type_names)
    rng = np.random.default_rng(7)
    # a third of the particles with dlam = 0 (pairs of two of them are skipped)
    dlam = (1.0 - lam) * rng.uniform(0.0, 0.1, state.n) * (rng.uniform(size=state.n) < 0.67)
    pairs = np.full((int(nlist.count.sum()), 2), np.nan)
    plain = _blend(kernel, box, state, nlist, k, 1.0, lam, split, sched, STORE_NONE, None)
    written = _blend(kernel, box, state, nlist, k, 1.0, lam, split, sched, STORE_WRITE, pairs)
    assert _same_bits(plain, written)
    fresh = _blend(kernel, box, state, nlist, k, 0.0, dlam, split, sched, STORE_NONE, None)
    stored = _blend(kernel, box, state, nlist, k, 0.0, dlam, split, sched, STORE_READ, pairs)
    assert _same_bits(fresh, stored)
    assert abs(fresh[0]) > 0.0 and np.abs(fresh[1]).max() > 0.0  # not an empty comparison
    # a store written at other positions does not give these results
    moved = state.copy()
    moved.positions[:] += rng.normal(0.0, 0.02, moved.positions.shape)
    stale = np.full_like(pairs, np.nan)
    _blend(kernel, box, moved, nlist, k, 1.0, lam, split, sched, STORE_WRITE, stale)
    wrong = _blend(kernel, box, state, nlist, k, 0.0, dlam, split, sched, STORE_READ, stale)
    assert not _same_bits(fresh, wrong)


def test_store_arguments_are_checked():
    box, state, nlist, lam = _listed_state("exp6", n=100, L=4.0)
    k = ReactivePotential(*_pairs("exp6")).compile(state.type_names)
    good = np.zeros((int(nlist.count.sum()), 2))
    with pytest.raises(ValueError, match="pairs: shape"):
        _blend(blend_pairs, box, state, nlist, k, 1.0, lam, "pair", row_order(state.n),
               STORE_WRITE, good[:-1])
    with pytest.raises(ValueError, match="needs c = 0"):
        _blend(blend_pairs, box, state, nlist, k, 1.0, lam, "pair", row_order(state.n),
               STORE_READ, good)


def _reactive(integrator_cls=DPDEMetropolis, two_types=False):
    t = ("A", "B") if two_types else ("A",)
    pot = ReactivePotential(soft_pair(25.0, 30.0, 20.0, types=t),
                            soft_pair(12.0, 18.0, 35.0, types=t))
    mods = [pot, Reaction(Arrhenius(4.0, 2.0, heat=3.0))]
    return reactive_fluid(integrator_cls=integrator_cls, modifiers=mods, two_types=two_types,
                          n=250, L=5.0), pot


def _fields(sim):
    s = sim.state
    return (s.positions, s.velocities, s.internal_energy, s.progress, s.forces,
            np.array([sim.potential_energy]), sim.virial)


def test_stamp_follows_positions_list_types_and_restore():
    sim, pot = _reactive(two_types=True)
    sim.run(2)
    assert pot.store_valid(sim)
    s = sim.state
    keep = s.positions[3, 0]
    s.positions[3, 0] = np.nextafter(keep, np.inf)  # one bit of one coordinate
    assert not pot.store_valid(sim)
    s.positions[3, 0] = keep
    assert pot.store_valid(sim)
    sim.nlist.build(s, sim.box)  # a rebuild at the same positions: new list contents
    assert not pot.store_valid(sim)
    sim.run(1)
    assert pot.store_valid(sim)
    t = s.typeid.copy()
    s.typeid[0] = 1 - s.typeid[0]
    assert not pot.store_valid(sim)
    s.typeid[:] = t
    assert pot.store_valid(sim)
    # a restore (as a checkpoint resume does) invalidates until the next force evaluation
    snapshot = sim.state.copy()
    sim.restore_state(snapshot, sim.step, sim.nlist.reference.copy(),
                      capacity=sim.nlist.capacity, potential_energy=sim.potential_energy,
                      virial=sim.virial.copy())
    assert not pot.store_valid(sim)
    sim.run(1)
    assert pot.store_valid(sim)


@pytest.mark.parametrize("integrator_cls", [DPDEMetropolis, DPDEShardlow])
def test_run_with_store_equals_run_without_bit_for_bit(integrator_cls, monkeypatch):
    with_store, pot = _reactive(integrator_cls)
    used = []
    orig = ReactivePotential.store_valid

    def spy(self, sim):
        ok = orig(self, sim)
        used.append(ok)
        return ok

    monkeypatch.setattr(ReactivePotential, "store_valid", spy)
    with_store.run(6)
    assert used and all(used)  # every reaction step took the stored pairs
    monkeypatch.setattr(ReactivePotential, "store_valid", lambda self, sim: False)
    without, _ = _reactive(integrator_cls)
    without.run(6)
    assert _same_bits(_fields(with_store), _fields(without))
    assert np.abs(with_store.state.progress).max() > 0.0
