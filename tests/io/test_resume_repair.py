"""Resume over damaged outputs: each writer compares its file with the checkpoint's record,
repairs what it can and says so (``Runner.resume_notes``), or refuses; the rows and frames
left afterwards are those of an uninterrupted run, never invented or repeated."""

import os
import shutil
import stat
from pathlib import Path

import gsd.hoomd
import h5py
import numpy as np
import pytest

from dissipy import runner
from dissipy.errors import ConfigError, InputError
from dissipy.io.gsd_writer import GSDWriter
from dissipy.io.thermo_csv import read_thermo
from dissipy.io.writer import StepRecord
from dissipy.io.xyz import frame_steps
from dissipy.units import UnitSystem

ROOT = Path(__file__).resolve().parents[2]
GROOT = ROOT / "examples" / "groot_warren.toml"
OUTPUTS = ["system.box=4.0", "output.rdf.r_max=1.5", "output.thermo.every=5",
           "output.trajectory.every=10", "output.xyz.every=10", "output.profiles.every=10",
           "output.checkpoint.every=20", "run.check_every=5"]


def _set(steps):
    return OUTPUTS + [f"run.steps={steps}"]


@pytest.fixture(scope="module")
def killed(tmp_path_factory):
    """``(run, ref)``: ``ref`` an uninterrupted run to step 40; ``run`` the same outputs with
    the checkpoint of step 20 (a run killed after step 40 whose last checkpoint is at 20)."""
    base = tmp_path_factory.mktemp("killed")
    assert runner.run_file(GROOT, _set(40), base / "ref").exit_code == 0
    assert runner.run_file(GROOT, _set(20),
                           base / "early").exit_code == 0
    shutil.copytree(base / "ref", base / "run")
    shutil.copyfile(base / "early" / "checkpoint.h5", base / "run" / "checkpoint.h5")
    return base / "run", base / "ref"


@pytest.fixture
def run_dir(killed, tmp_path):
    """A fresh copy of the killed run, and the reference run's directory."""
    template, ref = killed
    d = tmp_path / "run"
    shutil.copytree(template, d)
    return d, ref


def _resume(directory, monkeypatch):
    """Resume ``directory``; returns ``(result, notes)`` (the runner's ``resume_notes``)."""
    seen = []

    class Spy(runner.Runner):
        def _open(self):
            super()._open()
            seen.append(self)

    monkeypatch.setattr(runner, "Runner", Spy)
    result = runner.resume(directory, ["run.steps=40"])  # the checkpoint says 20
    assert result.exit_code == 0, result.message
    return result, seen[0].resume_notes


def _rows(path):
    return {int(r[0]): r for r in read_thermo(path)[2]}


def _thermo_steps(path):
    return [int(r[0]) for r in read_thermo(path)[2]]


def _frames(path):
    with gsd.hoomd.open(str(path)) as t:
        return {int(f.configuration.step): (f.particles.position.copy(),
                                            f.particles.velocity.copy()) for f in t}


def _gsd_steps(path):
    with gsd.hoomd.open(str(path)) as t:
        return [int(f.configuration.step) for f in t]


def _same_rows(run, ref):
    """Every row of ``run`` equals the reference row of its step (NaN-aware), once each."""
    steps = _thermo_steps(run / "thermo.csv")
    assert len(steps) == len(set(steps)) and steps == sorted(steps)
    want = _rows(ref / "thermo.csv")
    for s, row in _rows(run / "thermo.csv").items():
        np.testing.assert_array_equal(np.array(row), np.array(want[s]))
    return steps


def _same_frames(run, ref):
    steps = _gsd_steps(run / "trajectory.gsd")
    assert len(steps) == len(set(steps)) and steps == sorted(steps)
    want = _frames(ref / "trajectory.gsd")
    for s, (pos, vel) in _frames(run / "trajectory.gsd").items():
        np.testing.assert_array_equal(pos, want[s][0])
        np.testing.assert_array_equal(vel, want[s][1])
    return steps


def _one(notes, *words):
    found = [n for n in notes if all(w in n for w in words)]
    assert len(found) == 1, (words, notes)
    return found[0]


def test_outputs_after_the_checkpoint_are_dropped_and_said(run_dir, monkeypatch):
    d, ref = run_dir
    _, notes = _resume(d, monkeypatch)
    _one(notes, "thermo.csv", "4 row(s) after the checkpoint's step 20 dropped", "25–40")
    _one(notes, "trajectory.gsd", "2 frame(s) after the checkpoint's step 20 dropped")
    _one(notes, "trajectory.xyz", "2 frame(s) after the checkpoint's step 20 dropped")
    _one(notes, "profiles/", "2 profile(s) after the checkpoint's step 20 removed")
    assert not [n for n in notes if "missing" in n or "cut" in n], notes
    assert _same_rows(d, ref) == list(range(0, 45, 5))
    assert _same_frames(d, ref) == [0, 10, 20, 30, 40]
    assert (d / "trajectory.xyz").read_bytes() == (ref / "trajectory.xyz").read_bytes()


def test_a_clean_resume_says_nothing(run_dir, monkeypatch):
    d, ref = run_dir
    shutil.copyfile(ref / "checkpoint.h5", d / "checkpoint.h5")  # at step 40
    seen = []

    class Spy(runner.Runner):
        def _open(self):
            super()._open()
            seen.append(self)

    monkeypatch.setattr(runner, "Runner", Spy)
    assert runner.resume(d, ["run.steps=50"]).exit_code == 0
    assert seen[0].resume_notes == []
    assert _thermo_steps(d / "thermo.csv") == list(range(0, 55, 5))


def test_thermo_deleted_is_recreated_and_the_lost_rows_named(run_dir, monkeypatch):
    d, ref = run_dir
    (d / "thermo.csv").unlink()
    _, notes = _resume(d, monkeypatch)
    note = _one(notes, "thermo.csv was missing", "recreated")
    assert "0–20 (5)" in note and "step 20" in note
    assert _same_rows(d, ref) == [25, 30, 35, 40]
    assert (d / "thermo.csv").read_text().startswith("# dissipy")


def test_a_row_cut_mid_line_is_removed(run_dir, monkeypatch):
    d, ref = run_dir
    path = d / "thermo.csv"
    text = path.read_text()
    path.write_text(text[:len(text) - 12])  # the last row (step 40) loses its end
    _, notes = _resume(d, monkeypatch)
    _one(notes, "thermo.csv", "last row was cut mid-line", "removed")
    assert _same_rows(d, ref) == list(range(0, 45, 5))


def test_a_deleted_middle_row_is_reported_not_invented(run_dir, monkeypatch):
    d, ref = run_dir
    path = d / "thermo.csv"
    lines = path.read_text().splitlines(keepends=True)
    gone = [ln for ln in lines if ln.startswith("10,")]
    assert len(gone) == 1
    path.write_text("".join(ln for ln in lines if ln not in gone))
    _, notes = _resume(d, monkeypatch)
    note = _one(notes, "thermo.csv", "rows of steps 10 are missing")
    assert "1 of the 5" in note
    assert _same_rows(d, ref) == [0, 5, 15, 20, 25, 30, 35, 40]


def test_a_repeated_row_keeps_the_first(run_dir, monkeypatch):
    d, ref = run_dir
    path = d / "thermo.csv"
    lines = path.read_text().splitlines(keepends=True)
    row = next(ln for ln in lines if ln.startswith("15,"))
    lines.insert(lines.index(row) + 1, row)
    path.write_text("".join(lines))
    _, notes = _resume(d, monkeypatch)
    _one(notes, "thermo.csv", "1 repeated row(s) of steps 15")
    assert _same_rows(d, ref) == list(range(0, 45, 5))


def test_a_thermo_file_of_other_columns_is_refused(run_dir):
    d, _ = run_dir
    path = d / "thermo.csv"
    lines = path.read_text().splitlines(keepends=True)
    k = next(i for i, ln in enumerate(lines) if not ln.startswith("#"))
    lines[k] = lines[k].replace("T_kin", "T_other")
    before = "".join(lines)
    path.write_text(before)
    with pytest.raises(InputError,
                       match=r"thermo\.csv.*column 3 is .T_other., not .T_kin.*move it away"):
        runner.resume(d, ["run.steps=40"])
    assert path.read_text() == before  # untouched


def test_a_checkpoint_without_the_record_skips_the_count_check(run_dir, monkeypatch):
    d, ref = run_dir
    ck = d / "checkpoint.h5"
    with h5py.File(ck, "r") as f:
        userblock = f.userblock_size
    ck.write_bytes(ck.read_bytes()[userblock:])  # a version-1 file: no header, no checksum
    with h5py.File(ck, "r+") as f:
        del f.attrs["checksum"], f.attrs["checksum_parts"]
        f.attrs["version"] = 1
        for name in ("thermo", "trajectory", "xyz", "profiles"):
            del f[f"extra/{name}"]  # as a checkpoint of an older dissipy
    path = d / "thermo.csv"
    path.write_text("".join(ln for ln in path.read_text().splitlines(keepends=True)
                            if not ln.startswith("10,")))
    _, notes = _resume(d, monkeypatch)
    assert not [n for n in notes if "missing" in n], notes
    assert _same_rows(d, ref) == [0, 5, 15, 20, 25, 30, 35, 40]


def test_trajectory_deleted_is_restarted_and_the_lost_frames_named(run_dir, monkeypatch):
    d, ref = run_dir
    (d / "trajectory.gsd").unlink()
    _, notes = _resume(d, monkeypatch)
    note = _one(notes, "trajectory.gsd was missing")
    assert "0–20 (3)" in note
    assert _same_frames(d, ref) == [30, 40]


# the GSD 2 index entry (gsd.h), to find where a frame's data lie in the file
_ENTRY = np.dtype([("frame", "<u8"), ("N", "<u8"), ("location", "<i8"), ("M", "<u4"),
                   ("id", "<u2"), ("type", "u1"), ("flags", "u1")])


def _frame_bytes(path):
    """``(index_end, [(lo, hi) of each frame's chunks])`` from the file's GSD index."""
    head = np.fromfile(path, "<u8", count=3)
    index = np.fromfile(path, _ENTRY, count=int(head[2]), offset=int(head[1]))
    used = index[index["location"] != 0]
    spans = [(int(used["location"][used["frame"] == k].min()),
              int(used["location"][used["frame"] == k].max()))
             for k in range(int(used["frame"].max()) + 1)]
    return int(head[1]) + _ENTRY.itemsize * int(head[2]), spans


def _cut_inside_frame(path, step):
    """Truncate ``path`` in the middle of the data of the frame of ``step``."""
    index_end, spans = _frame_bytes(path)
    lo, hi = spans[_gsd_steps(path).index(step)]
    assert index_end < lo < hi  # the index lies before: the cut leaves it whole
    data = path.read_bytes()
    path.write_bytes(data[:(lo + hi) // 2])


def test_trajectory_cut_mid_frame_reads_again(run_dir, monkeypatch):
    d, ref = run_dir
    path = d / "trajectory.gsd"
    _cut_inside_frame(path, 10)
    with pytest.raises(RuntimeError):  # what gsd says of the cut file
        _frames(path)
    _, notes = _resume(d, monkeypatch)
    _one(notes, "trajectory.gsd", "the file was cut", "its first 1 frame(s) was unreadable")
    _one(notes, "trajectory.gsd", "frames of steps 10, 20 are missing")
    assert _same_frames(d, ref) == [0, 30, 40]


def test_an_unreadable_trajectory_is_moved_aside(run_dir, monkeypatch):
    d, ref = run_dir
    path = d / "trajectory.gsd"
    damaged = path.read_bytes()[:300]
    path.write_bytes(damaged)
    _, notes = _resume(d, monkeypatch)
    _one(notes, "trajectory.gsd could not be read", "trajectory.gsd.damaged", "0–20 (3)")
    assert (d / "trajectory.gsd.damaged").read_bytes() == damaged
    assert _same_frames(d, ref) == [30, 40]


def test_xyz_cut_mid_frame_is_removed(run_dir, monkeypatch):
    d, ref = run_dir
    path = d / "trajectory.xyz"
    frames = frame_steps(path)
    start, stop, step = frames[1]
    assert step == 10
    data = path.read_bytes()
    path.write_bytes(data[:(start + stop) // 2])  # killed while writing step 10
    _, notes = _resume(d, monkeypatch)
    _one(notes, "trajectory.xyz", "the frame after step 0 was cut mid-write")
    _one(notes, "trajectory.xyz", "frames of steps 10, 20 are missing")
    full = (ref / "trajectory.xyz").read_bytes()
    want = {s: full[a:b] for a, b, s in frame_steps(ref / "trajectory.xyz")}
    got = path.read_bytes()
    assert [(s, got[a:b]) for a, b, s in frame_steps(path)] == [(s, want[s])
                                                                 for s in (0, 30, 40)]


def test_trajectory_follows_the_umask(tmp_path):
    old = os.umask(0o022)
    try:
        assert runner.run_file(GROOT, _set(10),
                               tmp_path / "o").exit_code == 0
    finally:
        os.umask(old)
    mode = stat.S_IMODE(os.stat(tmp_path / "o" / "trajectory.gsd").st_mode)
    assert mode == 0o644
    assert stat.S_IMODE(os.stat(tmp_path / "o" / "thermo.csv").st_mode) == 0o644


@pytest.mark.parametrize("extra", [[], ["output.rdf.types=['A', 'A']"]])
def test_rdf_of_one_particle_fails_before_any_file(tmp_path, extra):
    text = GROOT.read_text()
    assert "density = 3.0" in text
    one = tmp_path / "one.toml"
    one.write_text(text.replace("density = 3.0", "n = 1"))
    out = tmp_path / "o"
    with pytest.raises(ConfigError) as exc:
        runner.run_file(one, ["output.rdf.every=5"] + extra, out)
    paths = [p.path for p in exc.value.problems]
    assert paths == (["output.rdf.types"] if extra else ["output.rdf"])
    assert "at least 2" in str(exc.value)
    assert not out.exists() or not any(out.iterdir())


def test_rdf_between_a_type_without_particles_fails_before_any_file(tmp_path):
    out = tmp_path / "o"
    with pytest.raises(ConfigError) as exc:
        runner.run_file(GROOT, ["system.types=['A','B']", "system.masses={A=1.0,B=1.0}",
                                "system.fill.fractions={A=1.0,B=0.0}",
                                "pair.soft[0].types=['*','*']",
                                "dynamics.thermostat[0].types=['*','*']",
                                "output.rdf.types=['A','B']"], out)
    assert [p.path for p in exc.value.problems] == ["output.rdf.types"]
    assert "no particle of type 'B'" in str(exc.value)
    assert not out.exists() or not any(out.iterdir())


def test_profile_bins_wider_than_the_box_fail_before_any_file(tmp_path):
    out = tmp_path / "o"
    with pytest.raises(ConfigError) as exc:
        runner.run_file(GROOT, ["output.profiles.every=5", "output.profiles.bin_width=6.0"],
                        out)
    assert [p.path for p in exc.value.problems] == ["output.profiles.bin_width"]
    assert not out.exists() or not any(out.iterdir())


@pytest.mark.parametrize("after_checkpoint", [True, False])
def test_a_long_trajectory_cut_mid_frame_keeps_the_frames_before(tmp_path, example_sim,
                                                                 after_checkpoint):
    _, sim = example_sim("groot_warren", "system.box=4.0")
    w = GSDWriter()
    w.open(tmp_path, UnitSystem("reduced"))
    saved = None
    for _ in range(41):
        w.write(sim)
        if sim.step == 30:
            saved = w.state_dict()  # what the checkpoint of step 30 keeps
        sim.run(1)
    w.close()
    path = tmp_path / "trajectory.gsd"
    index_end, spans = _frame_bytes(path)
    assert index_end > spans[0][1]  # gsd moved its index after the first frames (a long file)
    # the first frame after the index, or one after the checkpoint's step
    first = next(k for k, (lo, _) in enumerate(spans) if lo > index_end)
    assert first <= 30
    cut_step = 35 if after_checkpoint else first
    want = _frames(path)
    _cut_inside_frame(path, cut_step)
    again = GSDWriter()
    again.saved_state = saved
    again.open(tmp_path, UnitSystem("reduced"), resume_step=30)
    again.close()
    _one(again.notes, "trajectory.gsd", "the file was cut")
    kept = list(range(31)) if after_checkpoint else list(range(first))
    if not after_checkpoint:
        _one(again.notes, f"frames of steps {first}", "are missing")
    got = _frames(path)
    assert sorted(got) == kept
    for s in kept:
        np.testing.assert_array_equal(got[s][0], want[s][0])
        np.testing.assert_array_equal(got[s][1], want[s][1])


def test_a_deleted_rdf_file_is_written_again_from_the_checkpoint(run_dir, monkeypatch):
    d, ref = run_dir
    (d / "rdf.csv").unlink()
    _, notes = _resume(d, monkeypatch)
    _one(notes, "rdf.csv was missing", "2 frames")
    assert (d / "rdf.csv").read_text() == (ref / "rdf.csv").read_text()


def test_profiles_missing_and_half_written_are_said(run_dir, monkeypatch):
    d, ref = run_dir
    profiles = d / "profiles"
    (profiles / "profile_000000010.csv").unlink()
    (profiles / "profile_000000030.csv.tmp").write_text("# dissipy 0.1.0 shock pro")
    _, notes = _resume(d, monkeypatch)
    _one(notes, "profiles/", "removed 1 half-written profile", "profile_000000030.csv.tmp")
    _one(notes, "profiles/", "2 profile(s) after the checkpoint's step 20 removed")
    _one(notes, "profiles/", "profiles of steps 10 are missing")
    names = sorted(p.name for p in profiles.iterdir())
    assert names == [f"profile_{s:09d}.csv" for s in (0, 20, 30, 40)]
    for name in names:
        assert (profiles / name).read_text() == (ref / "profiles" / name).read_text()


def test_the_step_record_round_trips_compactly():
    steps = [0, 5, 10, 15, 20, 27, 30, 40, 50, 60, 61]
    record = StepRecord(steps)
    again = StepRecord.from_array(record.to_array())
    assert again.steps() == steps and len(again) == 11 and again.last == 61
    assert StepRecord(range(0, 10**6, 10)).to_array().shape == (1, 3)


def test_gsd_cut_right_after_its_index_moved_keeps_every_frame(tmp_path):
    """gsd moves a full index to the end of the file with room to grow (here after frames
    15, 29 and 57 of this system). A kill that cuts the file's last bytes just then removes
    only unused index entries, but gsd refuses the file as corrupt: the repair must give it
    a new index and keep every frame, not move it to .damaged (found by the fault-injection
    test on a fast machine)."""
    from dissipy.config.build import build_simulation  # noqa: PLC0415 (this test only)
    from dissipy.config.loader import load_file  # noqa: PLC0415
    from dissipy.io.gsd_writer import check_resume  # noqa: PLC0415

    sim = build_simulation(load_file(GROOT, ["system.box=4"]))
    w = GSDWriter(tmp_path / "t.gsd")
    w.open(tmp_path)
    cut = tmp_path / "cut.gsd"
    moved = 0
    for k in range(60):
        w.write(sim)
        size = os.path.getsize(w.path)
        shutil.copyfile(w.path, cut)
        os.truncate(cut, size - min(700, size // 3))
        steps, notes = check_resume(cut, sim.step)
        assert steps is not None, (k, notes)
        # the frame being written when the bytes were cut may be lost, no earlier one
        assert steps[:k] == list(range(0, 2 * k, 2)), (k, steps)
        moved += any("index" in n or "cut" in n for n in notes)
        sim.run(2)
    w.close()
    assert moved  # the cuts did damage some files, which were repaired
