"""Checkpoint integrity: the checksum catches damage, a full disk keeps the last checkpoint."""

import dataclasses
import errno
import os
import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

import h5py
import numpy as np
import pytest

import dissipy as dp
from dissipy.io import checkpoint as ckmod
from dissipy.io.checkpoint import (
    DamagedCheckpointError,
    read_checkpoint,
    write_checkpoint,
)


@pytest.fixture
def written(tmp_path, example_sim):
    """``(path, sim)``: a checkpoint of the Groot–Warren example after 4 steps."""
    _, sim = example_sim("groot_warren")
    sim.run(4)
    return write_checkpoint(tmp_path / "c.h5", sim, "x = 1\n", "reduced"), sim


def same(a, b) -> bool:
    """Whether two values read from checkpoints are equal (arrays: dtype, shape, bits)."""
    if dataclasses.is_dataclass(a) and not isinstance(a, dp.Box):
        return type(a) is type(b) and all(
            same(getattr(a, f.name), getattr(b, f.name)) for f in dataclasses.fields(a))
    if isinstance(a, dict):
        return isinstance(b, dict) and a.keys() == b.keys() and all(same(a[k], b[k]) for k in a)
    if isinstance(a, (np.ndarray, np.generic)):
        b = np.asarray(b)
        return (np.asarray(a).dtype == b.dtype and np.asarray(a).shape == b.shape
                and np.asarray(a).tobytes() == b.tobytes())
    return type(a) is type(b) and a == b


def dataset_offset(path, name) -> int:
    with h5py.File(path, "r") as f:
        d = f[name]
        assert d.chunks is None and d.compression is None  # contiguous raw bytes
        return d.id.get_offset()


def without_header(path):
    """Drop the user block (the header) of ``path`` in place, as h5repack would: the HDF5
    file alone, which then only the checksum attributes protect."""
    with h5py.File(path, "r") as f:
        userblock = f.userblock_size
    data = path.read_bytes()
    assert userblock and data.startswith(ckmod.HEADER_MAGIC)
    path.write_bytes(data[userblock:])
    return path


def damaged_copy(path, tmp_path, offset, xor):
    data = bytearray(path.read_bytes())
    data[offset] ^= xor
    out = tmp_path / "damaged.h5"
    out.write_bytes(bytes(data))
    return out


# ------------------------------------------------------------------------------ round trip
def test_a_written_checkpoint_verifies(written):
    path, sim = written
    with h5py.File(path, "r") as f:
        assert int(f.attrs["version"]) == 2
        assert str(f.attrs["checksum"]).startswith("sha256:")
    ck = read_checkpoint(path)
    assert ck.verified and ck.version == 2
    assert ck.step == sim.step == 4
    for name in sim.state.field_names():
        assert np.array_equal(ck.fields[name], getattr(sim.state, name))
    assert sorted(os.listdir(path.parent)) == ["c.h5"]


def test_writing_is_deterministic(tmp_path, written, monkeypatch):
    _, sim = written
    monkeypatch.setattr(ckmod.time, "strftime", lambda fmt: "2026-12-24T00:00:00+0000")
    a = write_checkpoint(tmp_path / "a.h5", sim, "x = 1\n", "reduced").read_bytes()
    b = write_checkpoint(tmp_path / "b.h5", sim, "x = 1\n", "reduced").read_bytes()
    assert a == b
    sim.state.velocities[0, 0] += 1.0
    c = write_checkpoint(tmp_path / "c2.h5", sim, "x = 1\n", "reduced").read_bytes()
    assert c != a


# ----------------------------------------------------------------------------- bit damage
def test_one_flipped_bit_in_the_positions_is_named(tmp_path, written):
    path, sim = written
    offset = dataset_offset(path, "state/positions")
    bad = damaged_copy(path, tmp_path, offset + 8 * 5, 0x01)  # lowest mantissa bit of x[5]
    with h5py.File(bad, "r") as f:  # the file still reads, only one coordinate changed
        pos = f["state/positions"][()]
    assert np.count_nonzero(pos != sim.state.positions) == 1
    with pytest.raises(DamagedCheckpointError, match="damaged") as info:
        read_checkpoint(bad)
    assert "/state/positions" in str(info.value) and str(bad) in str(info.value)
    assert "changed after it was written" in str(info.value)
    assert info.value.parts == ("/state/positions",)
    assert isinstance(info.value, dp.InputError)


def test_a_coordinate_turned_into_1e308_is_detected(tmp_path, written):
    path, sim = written
    flat = sim.state.positions.ravel()
    k = int(np.flatnonzero((flat >= 0.5) & (flat < 1.0))[0])  # exponent 0x3fe
    offset = dataset_offset(path, "state/positions") + 8 * k + 7  # little-endian: top byte
    bad = damaged_copy(path, tmp_path, offset, 0x40)  # the highest exponent bit: 0x7fe
    with h5py.File(bad, "r") as f:
        value = f["state/positions"][()].ravel()[k]
    assert np.isfinite(value) and value > 1e308  # what the damage made of it
    with pytest.raises(DamagedCheckpointError, match="/state/positions"):
        read_checkpoint(bad)


def test_random_byte_damage_is_detected_or_harmless(tmp_path, written):
    path, _ = written
    original = read_checkpoint(path)
    size = path.stat().st_size
    rng = np.random.default_rng(20261224)
    # anywhere in the file, and more densely in the first 4 kB (superblock, headers)
    offsets = np.concatenate([rng.integers(0, size, 50), rng.integers(0, 4096, 30)])
    outcomes = []
    for offset in offsets:
        bad = damaged_copy(path, tmp_path, int(offset), int(rng.integers(1, 256)))
        try:
            ck = read_checkpoint(bad)
        except DamagedCheckpointError as exc:
            assert str(bad) in str(exc)
            outcomes.append("damaged")
        else:  # an unused byte: then the checkpoint must be the original one
            assert same(ck, original), f"offset {offset}: damage not detected"
            outcomes.append("same")
    assert outcomes.count("damaged") > len(offsets) // 2  # most bytes of the file are used


@pytest.mark.parametrize("keep", [0, 8, 100, 2048, 0.5, -1])
def test_a_truncated_file_is_damaged(tmp_path, written, keep):
    path, _ = written
    data = path.read_bytes()
    n = int(len(data) * keep) if isinstance(keep, float) else keep % len(data)
    bad = tmp_path / "short.h5"
    bad.write_bytes(data[:n])
    with pytest.raises(DamagedCheckpointError, match="damaged") as info:
        read_checkpoint(bad)
    if n >= ckmod.USERBLOCK:  # the whole header is there: it tells how long the file was
        assert f"the file has {n} bytes, not the {len(data)} written (truncated)" in str(
            info.value)


def test_h5py_never_parses_a_file_whose_digest_differs(tmp_path, written, monkeypatch):
    path, _ = written
    bad = damaged_copy(path, tmp_path, dataset_offset(path, "state/velocities"), 0x10)

    def no_h5py(*a, **k):
        raise AssertionError("h5py opened a damaged file")

    monkeypatch.setattr(ckmod.h5py, "File", no_h5py)
    with pytest.raises(DamagedCheckpointError, match="/state/velocities differs"):
        read_checkpoint(bad)


def test_damaged_metadata_is_told_from_damaged_data(tmp_path, written):
    path, _ = written
    with h5py.File(path, "r") as f:
        userblock = f.userblock_size
    bad = damaged_copy(path, tmp_path, userblock + 20, 0x04)  # in the HDF5 superblock
    with pytest.raises(DamagedCheckpointError, match="HDF5 metadata") as info:
        read_checkpoint(bad)
    assert info.value.parts == ()


@pytest.mark.parametrize("offset", [0, 30, len(ckmod.HEADER_MAGIC) + 3, ckmod.HEADER_LINE + 5])
def test_a_damaged_header_is_damage(tmp_path, written, offset):
    path, _ = written
    bad = damaged_copy(path, tmp_path, offset, 0x01)
    with pytest.raises(DamagedCheckpointError, match="damaged"):
        read_checkpoint(bad)


def test_a_segfaulting_damage_of_the_metadata_is_an_error(tmp_path, written):
    # this byte of the datatype of a string attribute made HDF5 2.0 crash (SIGSEGV) when it
    # read the file: the digest must reject the file before h5py sees it
    path, _ = written
    offset = path.read_bytes().index(b"checksum_parts\0") + 17
    bad = damaged_copy(path, tmp_path, offset, 0xFF)
    code = ("import sys\nfrom dissipy.io.checkpoint import DamagedCheckpointError, "
            "read_checkpoint\ntry:\n    read_checkpoint(sys.argv[1])\n"
            "except DamagedCheckpointError as e:\n    print('damaged', e)\n")
    run = subprocess.run([sys.executable, "-c", code, str(bad)], check=False,
                         capture_output=True, text=True, timeout=60,
                         env={**os.environ, "PYTHONPATH": str(Path(dp.__file__).parents[1])})
    assert run.returncode == 0, (run.returncode, run.stderr)
    assert run.stdout.startswith("damaged"), run.stdout


# the checksum attributes, on a file without its header
def test_a_missing_checksum_in_a_version_2_file_is_damage(tmp_path, written):
    path, _ = written
    with h5py.File(without_header(path), "r+") as f:
        del f.attrs["checksum"]
    with pytest.raises(DamagedCheckpointError, match="without its checksum"):
        read_checkpoint(path)


def test_the_checksum_attributes_verify_a_file_without_its_header(tmp_path, written):
    path, sim = written
    ck = read_checkpoint(without_header(path))
    assert ck.verified and ck.step == sim.step
    assert np.array_equal(ck.fields["positions"], sim.state.positions)


def test_a_damaged_checksum_attribute_is_named(tmp_path, written):
    path, _ = written
    with h5py.File(without_header(path), "r+") as f:
        f.attrs["checksum"] = "sha256:" + "0" * 64
    with pytest.raises(DamagedCheckpointError, match="checksum attribute itself"):
        read_checkpoint(path)


def test_a_changed_attribute_is_named(tmp_path, written):
    path, _ = written
    with h5py.File(without_header(path), "r+") as f:
        f["neighbor"].attrs["capacity"] = int(f["neighbor"].attrs["capacity"]) + 1
    with pytest.raises(DamagedCheckpointError, match="'capacity' of /neighbor differs") as info:
        read_checkpoint(path)
    assert info.value.parts == ("/neighbor@capacity",)


def test_a_changed_dataset_is_named_by_the_attributes(tmp_path, written):
    path, _ = written
    with h5py.File(without_header(path), "r+") as f:
        f["state/masses"][7] = 2.0
    with pytest.raises(DamagedCheckpointError, match="dataset /state/masses differs"):
        read_checkpoint(path)


def test_a_broken_structure_is_damaged_not_a_raw_error(tmp_path, written):
    path, _ = written
    with h5py.File(without_header(path), "r+") as f:  # old-style (no checksum), no list
        del f.attrs["checksum"], f.attrs["checksum_parts"]
        f.attrs["version"] = 1
        del f["neighbor"]
    with pytest.raises(DamagedCheckpointError, match="damaged or not a dissipy checkpoint"):
        read_checkpoint(path)


@pytest.mark.parametrize("field, value", [
    ("positions", np.nan), ("velocities", np.inf), ("masses", -np.inf), ("typeid", 7),
])
def test_a_state_that_makes_no_sense_is_damaged(tmp_path, written, field, value):
    _, sim = written
    getattr(sim.state, field).flat[3] = value
    path = write_checkpoint(tmp_path / "bad.h5", sim, "", "reduced")  # checksum is fine
    with pytest.raises(DamagedCheckpointError, match=f"damaged checkpoint: {field}") as info:
        read_checkpoint(path)
    assert info.value.parts == (field,)


# ---------------------------------------------------------------------------- version 1
def test_a_version_1_file_is_read_unverified(written):
    path, _ = written
    expected = read_checkpoint(path)
    with h5py.File(without_header(path), "r+") as f:
        del f.attrs["checksum"], f.attrs["checksum_parts"]
        f.attrs["version"] = 1
    ck = read_checkpoint(path)
    assert not ck.verified and ck.version == 1
    assert same(dataclasses.replace(ck, verified=True, version=2), expected)


# ------------------------------------------------------------------------- failed writes
def test_partial_writes_are_completed(tmp_path, written, monkeypatch):
    _, sim = written
    real_write, calls = os.write, []

    def short_write(fd, data):
        calls.append(len(data))
        return real_write(fd, bytes(data[:1000]))

    monkeypatch.setattr(ckmod.os, "write", short_write)
    write_checkpoint(tmp_path / "e.h5", sim, "x = 1\n", "reduced")
    monkeypatch.undo()
    assert len(calls) > 10
    assert read_checkpoint(tmp_path / "e.h5").verified


@pytest.mark.parametrize("code", [errno.ENOSPC, errno.EDQUOT, errno.EIO])
def test_a_failed_disk_write_keeps_the_previous_checkpoint(tmp_path, written, monkeypatch,
                                                           code):
    path, sim = written
    before = path.read_bytes()
    sim.run(2)
    real_write, done = os.write, [0]

    def full_disk(fd, data):
        if done[0] >= 20000:
            raise OSError(code, os.strerror(code))
        n = real_write(fd, bytes(data[:4096]))
        done[0] += n
        return n

    monkeypatch.setattr(ckmod.os, "write", full_disk)
    with pytest.raises(OSError) as info:
        write_checkpoint(path, sim, "x = 1\n", "reduced")
    monkeypatch.undo()
    assert done[0] >= 20000  # the failure came from the disk, after some bytes
    assert info.value.errno == code
    assert info.value.filename == str(path) + ".tmp"
    assert sorted(os.listdir(tmp_path)) == ["c.h5"]  # no .tmp left
    assert path.read_bytes() == before
    ck = read_checkpoint(path)
    assert ck.verified and ck.step == 4


def test_a_failed_fsync_keeps_the_previous_checkpoint(tmp_path, written, monkeypatch):
    path, sim = written
    before = path.read_bytes()
    sim.run(1)

    def broken(fd):
        raise OSError(errno.EIO, os.strerror(errno.EIO))

    monkeypatch.setattr(ckmod.os, "fsync", broken)
    with pytest.raises(OSError) as info:
        write_checkpoint(path, sim, "", "reduced")
    monkeypatch.undo()
    assert info.value.errno == errno.EIO and info.value.filename
    assert sorted(os.listdir(tmp_path)) == ["c.h5"]
    assert path.read_bytes() == before


FULL_DISK_SCRIPT = textwrap.dedent("""
    import errno, os, sys, types
    import numpy as np
    import dissipy as dp
    from dissipy.io.checkpoint import read_checkpoint, write_checkpoint

    def fake_sim(n, step):  # what write_checkpoint reads of a Simulation
        box = dp.Box.cubic(12.0)
        state = dp.random_state(box, n=n, seed=1)
        integrator = types.SimpleNamespace(to_dict=lambda: {"name": "fake"})
        nlist = types.SimpleNamespace(reference=state.positions.copy(), capacity=64, builds=1)
        return types.SimpleNamespace(state=state, box=box, step=step, noise_step=step, seed=3,
                                     integrator=integrator, nlist=nlist, virial=np.zeros((2, 6)),
                                     potential_energy=0.0, virial_has_thermostat=False)

    directory = sys.argv[1]
    path = os.path.join(directory, "checkpoint.h5")
    write_checkpoint(path, fake_sim(50, 0), "", "reduced")  # fits in 64 kB
    try:
        write_checkpoint(path, fake_sim(2000, 5), "", "reduced")  # does not
    except OSError as exc:
        print("errno", errno.errorcode.get(exc.errno), exc.filename)
    else:
        sys.exit("the large checkpoint was written: the disk was not full")
    print("files", sorted(os.listdir(directory)))
    ck = read_checkpoint(path)
    print("previous", ck.step, ck.verified, len(ck.fields["positions"]))
""")


def test_a_real_full_disk_keeps_the_previous_checkpoint(tmp_path):
    if shutil.which("unshare") is None:
        pytest.skip("no unshare")
    mnt = tmp_path / "small"
    mnt.mkdir()
    script = tmp_path / "full_disk.py"
    script.write_text(FULL_DISK_SCRIPT)
    mount = f"mount -t tmpfs -o size=64k tmpfs {mnt}"
    probe = subprocess.run(["unshare", "-rm", "sh", "-c", f"{mount} && echo mounted"],
                           check=False, capture_output=True, text=True, timeout=30)
    if probe.returncode != 0 or "mounted" not in probe.stdout:
        pytest.skip(f"cannot mount a small tmpfs here: {probe.stderr.strip()}")
    run = subprocess.run(["unshare", "-rm", "sh", "-c", f'{mount} && exec "$0" "$1" "$2"',
                          sys.executable, str(script), str(mnt)],
                         check=False, capture_output=True, text=True, timeout=120,
                         env={**os.environ, "PYTHONPATH": str(Path(dp.__file__).parents[1])})
    assert run.returncode == 0, (run.returncode, run.stdout, run.stderr)  # 139: a segfault
    assert "Exception ignored" not in run.stderr, run.stderr
    assert "h5py" not in run.stderr, run.stderr
    assert f"errno ENOSPC {mnt}/checkpoint.h5.tmp" in run.stdout, run.stdout
    assert "files ['checkpoint.h5']" in run.stdout, run.stdout
    assert "previous 0 True 50" in run.stdout, run.stdout
