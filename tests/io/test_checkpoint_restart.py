"""Checkpoints: round trip, atomic writes, the list restore, bit-identical continuation."""

import os

import h5py
import numpy as np
import pytest

import dissipy as dp
from dissipy.io.checkpoint import read_checkpoint, restore, write_checkpoint
from dissipy.state.fields import FIELDS


def test_round_trip_holds_every_checkpoint_field(tmp_path, example_sim):
    cfg, sim = example_sim("groot_warren")
    sim.run(7)
    path = write_checkpoint(tmp_path / "c.h5", sim, "x = 1\n", "reduced")
    assert sorted(os.listdir(tmp_path)) == ["c.h5"]  # the temporary file was renamed
    ck = read_checkpoint(path)
    assert ck.step == 7 and ck.seed == sim.seed and ck.input_text == "x = 1\n"
    for name in sim.state.field_names():
        assert FIELDS[name].checkpoint
        assert np.array_equal(ck.fields[name], getattr(sim.state, name))
        assert ck.fields[name].dtype == FIELDS[name].dtype
    assert np.array_equal(ck.reference, sim.nlist.reference)


def test_a_failed_write_keeps_the_previous_checkpoint(tmp_path, example_sim, monkeypatch):
    cfg, sim = example_sim("groot_warren")
    write_checkpoint(tmp_path / "c.h5", sim, "", "reduced")
    sim.run(3)

    def broken(*a, **k):
        raise OSError("disk full")

    monkeypatch.setattr(h5py.Group, "create_group", broken)
    with pytest.raises(OSError):
        write_checkpoint(tmp_path / "c.h5", sim, "", "reduced")
    monkeypatch.undo()
    assert read_checkpoint(tmp_path / "c.h5").step == 0


def test_not_a_checkpoint_is_an_input_error(tmp_path):
    bad = tmp_path / "x.h5"
    bad.write_text("nope")
    with pytest.raises(dp.InputError, match="cannot open"):
        read_checkpoint(bad)
    with h5py.File(tmp_path / "y.h5", "w"):
        pass
    with pytest.raises(dp.InputError, match="not a dissipy checkpoint"):
        read_checkpoint(tmp_path / "y.h5")


def test_list_restore_reproduces_the_list_without_moving_rows(example_sim):
    _, sim = example_sim("groot_warren")
    sim.run(5)
    nbr, count = sim.nlist.nbr.copy(), sim.nlist.count.copy()
    pos = sim.state.positions.copy()
    nl = dp.neighbor.NeighborList(sim.r_cut, sim.skin)
    nl.restore(sim.state, sim.box, sim.nlist.reference)
    assert np.array_equal(sim.state.positions, pos)
    assert np.array_equal(nl.count, count)
    for i in range(sim.state.n):
        assert np.array_equal(nl.nbr[i, :count[i]], nbr[i, :count[i]])
    velocities = sim.state.velocities.copy()
    with pytest.raises(dp.InputError, match="not in the row order"):
        nl.restore(sim.state, sim.box, sim.nlist.reference[::-1])
    assert np.array_equal(sim.state.velocities, velocities)  # rows untouched


@pytest.mark.parametrize("name, overrides", [
    ("groot_warren", ()),
    ("groot_warren", ("dynamics.integrator=groot_warren",)),
    ("groot_warren", ("dynamics.integrator=peters", "dynamics.splitting=strang")),
    ("langevin_lj", ()),
])
def test_n_plus_n_steps_equal_2n_steps_bit_for_bit(tmp_path, example_sim, name, overrides):
    n = 23
    _, full = example_sim(name, *overrides)
    full.run(2 * n)
    cfg, first = example_sim(name, *overrides)
    first.run(n)
    write_checkpoint(tmp_path / "c.h5", first, "", cfg.units)
    ck = read_checkpoint(tmp_path / "c.h5")
    from dissipy.config import build_simulation

    second = build_simulation(cfg, state=ck.state(), box=ck.box)
    restore(second, ck)
    second.run(n)
    assert second.step == full.step == 2 * n
    for field in ("positions", "velocities", "forces", "tags", "image"):
        assert np.array_equal(getattr(second.state, field), getattr(full.state, field)), field
