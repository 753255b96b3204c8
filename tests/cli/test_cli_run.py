"""``dissipy run``/``validate``/``plot``: examples, outputs, overrides, overwrite rules."""

import io
import subprocess
import tomllib

import gsd.hoomd
import numpy as np
import pytest

from dissipy.io.checkpoint import read_checkpoint
from dissipy.io.thermo_csv import read_thermo

from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
# run inputs (those with a [dynamics] section; the others, e.g. parametrize_small.toml and
# shock_reduced.toml, are inputs of `dissipy parametrize` and `dissipy shock-compare`,
# tested there)
EXAMPLES = sorted(p for p in (ROOT / "examples").glob("*.toml")
                  if "dynamics" in tomllib.loads(p.read_text()))
GROOT = ROOT / "examples" / "groot_warren.toml"
LJ = ROOT / "examples" / "langevin_lj.toml"
FAST = ["--set", "run.steps=30", "--set", "output.thermo.every=10",
        "--set", "output.trajectory.every=10", "--set", "output.checkpoint.every=10",
        "--set", "output.xyz.every=10", "--set", "output.rdf.every=10"]

OUTPUTS = ["thermo.csv", "trajectory.gsd", "trajectory.xyz", "checkpoint.h5",
           "input.resolved.toml", "rdf.csv"]


@pytest.mark.parametrize("example", EXAMPLES, ids=lambda p: p.stem)
def test_every_example_runs_and_writes_its_outputs(cli, tmp_path, example):
    code, out, err = cli("run", example, "-o", tmp_path / "o", *FAST)
    assert code == 0, err
    assert "done: 30 steps" in out
    for name in OUTPUTS:
        assert (tmp_path / "o" / name).is_file(), name
    cols, _, rows = read_thermo(tmp_path / "o" / "thermo.csv")
    for c in ("step", "time", "T_kin", "T_conf", "pressure", "E_pot", "E_kin", "E_total"):
        assert c in cols
    assert [r[0] for r in rows] == [0, 10, 20, 30]
    with gsd.hoomd.open(tmp_path / "o" / "trajectory.gsd") as t:
        assert [f.configuration.step for f in t] == [0, 10, 20, 30]
        for key in ("particles/tag", "particles/force"):
            assert all(key in f.log for f in t)
    assert read_checkpoint(tmp_path / "o" / "checkpoint.h5").step == 30
    assert "units = " in (tmp_path / "o" / "input.resolved.toml").read_text()
    code, out, _ = cli("plot", tmp_path / "o")
    assert code == 0 and (tmp_path / "o" / "thermo.png").is_file()
    assert (tmp_path / "o" / "rdf.png").is_file()


def test_no_argument_runs_the_bundled_example(cli, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    code, out, err = cli("run", "--set", "run.steps=10")
    assert code == 0, err
    assert "bundled example groot_warren.toml" in err
    assert (tmp_path / "out" / "groot_warren" / "thermo.csv").is_file()


def test_set_overrides_reach_the_resolved_input(cli, tmp_path):
    code, _, err = cli("run", GROOT, "-o", tmp_path / "o", "-q", "--set", "run.steps=4",
                       "--set", "pair.soft[0].a=30", "--set", "title=changed")
    assert code == 0, err
    text = (tmp_path / "o" / "input.resolved.toml").read_text()
    assert "a = 30.0" in text and 'title = "changed"' in text and "steps = 4" in text


def test_a_previous_run_is_not_overwritten_without_overwrite(cli, tmp_path):
    args = ("run", GROOT, "-o", tmp_path / "o", "-q", "--set", "run.steps=3")
    assert cli(*args)[0] == 0
    before = (tmp_path / "o" / "thermo.csv").read_bytes()
    code, _, err = cli(*args[:-1], "run.steps=5")
    assert code == 2 and "holds a previous run" in err and "--overwrite" in err
    assert (tmp_path / "o" / "thermo.csv").read_bytes() == before
    code, _, err = cli(*args[:-1], "run.steps=5", "--overwrite")
    assert code == 0, err
    assert read_thermo(tmp_path / "o" / "thermo.csv")[2][-1][0] == 5


def test_validate(cli):
    code, out, _ = cli("validate", GROOT)
    assert code == 0 and "valid: 375 particles" in out
    code, _, err = cli("validate", GROOT, "--set", "dynamics.timestep=0")
    assert code == 2 and "dynamics.timestep = 0" in err


def test_progress_lines_when_stderr_is_not_a_terminal(cli, tmp_path):
    code, _, err = cli("run", GROOT, "-o", tmp_path / "o", "--set", "run.steps=20")
    assert code == 0
    lines = [line for line in err.splitlines() if line.startswith("production: step ")]
    assert 5 <= len(lines) <= 11
    # speed and time left on every line, except one saying that kernels were compiled
    # during that stretch (the speed is measured from there on)
    timed = [line for line in lines if "steps/s" in line and "s left" in line]
    assert len(timed) >= len(lines) - 1
    assert all("kernels compiled; speed from here on" in line
               for line in lines if line not in timed)
    code, _, err = cli("run", GROOT, "-o", tmp_path / "q", "-q", "--set", "run.steps=20")
    assert err == ""


def test_version_and_a_run_as_a_subprocess(tmp_path):
    import dissipy

    done = subprocess.run(["dissipy", "--version"], capture_output=True, text=True, timeout=60)
    assert done.returncode == 0 and done.stdout.strip() == f"dissipy {dissipy.__version__}"
    done = subprocess.run(["dissipy", "run", str(LJ), "-o", str(tmp_path / "o"),
                           "--set", "run.steps=20"],
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert "step 20/20" in done.stderr and (tmp_path / "o" / "trajectory.gsd").is_file()
    data = np.genfromtxt(tmp_path / "o" / "thermo.csv", delimiter=",", names=True,
                         skip_header=1)
    assert data["step_1"][-1] == 20 and np.all(data["T_kin_epsilonk_B"] > 0)


def test_progress_choice_and_bar():
    from dissipy.cli.progress import BarProgress, LineProgress, choose
    from dissipy.runner import NullProgress

    class Terminal(io.StringIO):
        def isatty(self):
            return True

    assert isinstance(choose(quiet=True, stream=Terminal()), NullProgress)
    assert isinstance(choose(stream=io.StringIO()), LineProgress)
    bar = choose(stream=Terminal())
    assert isinstance(bar, BarProgress)
    bar.start(100, 10, 375)
    bar.update(60)
    bar.close()
    text = bar.stream.getvalue()
    assert "60/100" in text and "step/s" in text


def test_the_file_builds_what_the_python_api_builds():
    import dissipy as dp
    from dissipy.config import build_simulation, load_file

    sim = build_simulation(load_file(GROOT))
    box = dp.Box.cubic(5.0)
    state = dp.random_state(box, density=3.0, types=["A"], masses=[1.0], temperature=1.0,
                            seed=42)
    soft = dp.forces.SoftRepulsion(types=["A"])
    soft.params[("A", "A")] = dict(a=25.0, r_cut=1.0)
    dpd = dp.forces.DPDThermostat(types=["A"], kT=1.0)
    dpd.params[("A", "A")] = dict(gamma=4.5, r_cut=1.0)
    api = dp.Simulation(state, box, forces=[soft], seed=42, skin=0.4,
                        integrator=dp.dynamics.Shardlow(timestep=0.04, thermostat=dpd))
    sim.run(10)
    api.run(10)
    assert np.array_equal(sim.state.positions, api.state.positions)
    assert sim.integrator.to_dict() == api.integrator.to_dict()
