"""Kill a run at random points, many times; every resume must reproduce the uninterrupted run.

Each attempt is a ``dissipy run`` (the first) or ``dissipy run --resume`` process that is
killed with ``SIGKILL`` (no handler, no clean-up) at a point drawn from a fixed seed:

* ``checkpoint:k`` -- in the middle of the k-th checkpoint write (half of its bytes written
  to ``checkpoint.h5.tmp``);
* ``trajectory:k`` -- just after the k-th GSD frame, with the end of the file cut off (what a
  kill inside the frame's write leaves on disk);
* ``thermo:k`` -- just after the k-th thermo row, with that row cut mid-line;
* ``time:t`` -- by the test, ``t`` seconds after the process started (anywhere: start-up,
  steps, any write).

The process is patched from a small wrapper (``FAULT`` below) before ``dissipy.cli.main.main``
runs; dissipy itself has no fault hooks. After the last attempt (one that is not killed) the
final checkpoint, every thermo row and every trajectory frame must equal those of a run that
was never interrupted, bit for bit. A first attempt killed before its first checkpoint leaves
nothing to resume: the next attempt starts the run again with ``--overwrite``.
"""

import os
import random
import signal
import subprocess
import sys
from pathlib import Path

import gsd.hoomd
import numpy as np
import pytest

from dissipy import runner
from dissipy.io.checkpoint import read_checkpoint
from dissipy.io.thermo_csv import read_thermo

ROOT = Path(__file__).resolve().parents[2]
GROOT = ROOT / "examples" / "groot_warren.toml"
SETTINGS = ["run.steps=240", "output.thermo.every=3", "output.trajectory.every=4",
            "output.checkpoint.every=20", "run.check_every=5"]
END = 240

FAULT = r'''
import os, signal, sys, types

kind, _, value = os.environ["FAULT"].partition(":")
target = int(value) if kind != "time" else 0
calls = [0]


def die():
    os.kill(os.getpid(), signal.SIGKILL)


def due():
    calls[0] += 1
    return calls[0] == target


if kind == "checkpoint":
    import dissipy.io.checkpoint as ck

    real_write = os.write

    def write(fd, data):
        if due():
            real_write(fd, bytes(data)[: max(len(data) // 2, 1)])
            die()
        return real_write(fd, data)

    ck.os = types.SimpleNamespace(**{**vars(os), "write": write})
elif kind == "trajectory":
    from dissipy.io.gsd_writer import GSDWriter

    real = GSDWriter.write

    def frame(self, sim):
        real(self, sim)
        if due():
            size = os.path.getsize(self.path)
            os.truncate(self.path, size - min(700, size // 3))
            die()

    GSDWriter.write = frame
elif kind == "thermo":
    from dissipy.io.thermo_csv import ThermoWriter

    real = ThermoWriter.write

    def row(self, sim):
        real(self, sim)
        if due():
            size = os.path.getsize(self.path)
            os.truncate(self.path, size - 40)
            die()

    ThermoWriter.write = row

from dissipy.cli.main import main

sys.exit(main(sys.argv[1:]))
'''


def _faults(rng, count):
    """``count`` fault points drawn from ``rng``. Counts are per process: a point beyond what
    the rest of the run writes is not reached (that attempt finishes)."""
    out = []
    for _ in range(count):
        kind = rng.choice(["checkpoint", "trajectory", "thermo", "time"])
        if kind == "checkpoint":
            out.append(f"checkpoint:{rng.randint(1, 4)}")
        elif kind == "trajectory":
            out.append(f"trajectory:{rng.randint(1, 10)}")
        elif kind == "thermo":
            out.append(f"thermo:{rng.randint(1, 12)}")
        else:
            out.append(f"time:{rng.uniform(0.2, 1.2):.2f}")  # within a 720-step run here
    return out


def _settings(end):
    return [f"run.steps={end}" if s.startswith("run.steps=") else s for s in SETTINGS]


def _attempt(directory: Path, fault: str | None, end=END):
    if (directory / "checkpoint.h5").exists():
        args = ["run", "--resume", str(directory), "-q"]
    else:
        args = ["run", str(GROOT), "-o", str(directory), "--overwrite", "-q",
                *sum((["--set", s] for s in _settings(end)), [])]
    env = dict(os.environ, FAULT=fault or "none:0")
    proc = subprocess.Popen([sys.executable, "-c", FAULT, *args], env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    if fault and fault.startswith("time:"):
        try:
            proc.wait(timeout=float(fault.split(":")[1]))
        except subprocess.TimeoutExpired:
            proc.send_signal(signal.SIGKILL)
    out, err = proc.communicate(timeout=600)
    return proc.returncode, out, err


def _frames(path):
    with gsd.hoomd.open(path) as t:
        return [(f.configuration.step, f.particles.position.copy(), f.particles.velocity.copy())
                for f in t]


def _check_same(reference: Path, directory: Path, end=END):
    a, b = read_checkpoint(reference / "checkpoint.h5"), read_checkpoint(directory /
                                                                         "checkpoint.h5")
    assert a.step == b.step == end
    for k in ("positions", "velocities"):
        assert np.array_equal(a.fields[k], b.fields[k]), k
    ta, tb = read_thermo(reference / "thermo.csv"), read_thermo(directory / "thermo.csv")
    assert ta[0] == tb[0]
    assert np.array_equal(np.asarray(ta[2]), np.asarray(tb[2]), equal_nan=True)
    fa, fb = _frames(reference / "trajectory.gsd"), _frames(directory / "trajectory.gsd")
    assert [f[0] for f in fa] == [f[0] for f in fb]
    for x, y in zip(fa, fb):
        assert np.array_equal(x[1], y[1]) and np.array_equal(x[2], y[2]), x[0]


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    d = tmp_path_factory.mktemp("fault_ref") / "run"
    assert runner.run_file(GROOT, SETTINGS, d).exit_code == 0
    return d


#: the run of both tiers: three times longer than END, so that most fault points are
#: reached before the run ends (on a fast machine a 240-step attempt often finishes before a
#: timed kill, and the run was over after a handful of faults)
END_LONG = 3 * END


@pytest.fixture(scope="module")
def reference_long(tmp_path_factory):
    d = tmp_path_factory.mktemp("fault_ref_long") / "run"
    assert runner.run_file(GROOT, _settings(END_LONG), d).exit_code == 0
    return d


def _killed_many_times(reference, directory, seed, count, end=END):
    rng = random.Random(seed)
    faults = _faults(rng, count)
    killed = 0
    for fault in faults + [None] * 3:
        code, out, err = _attempt(directory, fault, end)
        assert "Traceback" not in err, (fault, err)
        if code == -signal.SIGKILL:
            killed += 1
            continue
        assert code == 0, (fault, code, err)
        if "nothing to do" in out or fault is None:
            break
    else:
        pytest.fail("the run did not finish")
    # most faults hit (a fault point past the end of a short remaining run does not)
    assert killed >= count // 2, (killed, faults)
    _check_same(reference, directory, end)
    # the resumes said what they repaired (rows and frames past the checkpoint at least)
    assert "dissipy: resume: " in (directory / "run.log").read_text()


def test_killed_at_random_points_resumes_exactly(reference_long, tmp_path):
    _killed_many_times(reference_long, tmp_path / "run", seed=1, count=8, end=END_LONG)


@pytest.mark.validate
@pytest.mark.parametrize("seed", [2, 3])
def test_killed_many_more_times_resumes_exactly(reference_long, tmp_path, seed):
    _killed_many_times(reference_long, tmp_path / "run", seed=seed, count=20, end=END_LONG)
