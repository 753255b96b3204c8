"""A checkpoint read by slices (``read_checkpoint(particles=False)`` and
:class:`~dissipy.io.checkpoint.CheckpointRows`, the distributed resume): verified in chunks
as strictly as a whole read, and the rows a selection keeps are the saved rows, bit for bit."""

import h5py
import numpy as np
import pytest

from dissipy.io import checkpoint as ckmod
from dissipy.io.checkpoint import (CheckpointRows, DamagedCheckpointError, RowsOnDisk,
                                   read_checkpoint, write_checkpoint)


@pytest.fixture
def written(tmp_path, example_sim):
    _, sim = example_sim("groot_warren")
    sim.run(4)
    return write_checkpoint(tmp_path / "c.h5", sim, "x = 1\n", "reduced"), sim


def test_rows_left_on_disk_are_verified_and_read_by_selection(written, monkeypatch):
    path, sim = written
    monkeypatch.setattr(ckmod, "ROWS_CHUNK", 100)  # several chunks for 375 particles
    whole = read_checkpoint(path)
    lazy = read_checkpoint(path, particles=False)
    assert lazy.verified and lazy.step == whole.step
    assert isinstance(lazy.fields["positions"], RowsOnDisk)
    assert isinstance(lazy.reference, RowsOnDisk)
    assert lazy.fields["velocities"].shape == whole.fields["velocities"].shape
    src = CheckpointRows(lazy)
    assert src.n == sim.state.n
    lo, L = sim.box.lo_array, sim.box.L

    def select(p):  # the lower half along x, by saved position or by reference
        return p[:, 0] < lo[0] + 0.5 * L[0]

    state = src.rows(select)
    keep = select(whole.fields["positions"]) | select(whole.reference)
    assert 0 < keep.sum() < sim.state.n
    assert np.array_equal(lazy.reference, whole.reference[keep])
    for name, a in whole.fields.items():
        got = getattr(state, name)
        assert got.dtype == a.dtype and got.tobytes() == a[keep].tobytes(), name
    t = src.template()
    assert t.n == 1 and t.tags[0] == whole.fields["tags"][0]


def test_a_changed_row_is_found_without_reading_the_rows_whole(tmp_path, written):
    path, _ = written
    with h5py.File(path, "r") as f:
        userblock = f.userblock_size
    data = path.read_bytes()
    bare = tmp_path / "bare.h5"  # the HDF5 file without its header: the attributes check it
    bare.write_bytes(data[userblock:])
    with h5py.File(bare, "r+") as f:
        f["state/velocities"][11, 1] = 3.0
    with pytest.raises(DamagedCheckpointError, match="dataset /state/velocities differs"):
        read_checkpoint(bare, particles=False)


@pytest.mark.parametrize("field, value", [("positions", np.nan), ("typeid", 7)])
def test_a_state_that_makes_no_sense_is_damaged_on_disk(tmp_path, written, field, value):
    _, sim = written
    getattr(sim.state, field).flat[3] = value
    path = write_checkpoint(tmp_path / "bad.h5", sim, "", "reduced")
    with pytest.raises(DamagedCheckpointError, match=f"damaged checkpoint: {field}"):
        read_checkpoint(path, particles=False)
