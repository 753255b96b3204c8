"""``dissipy parametrize`` under ``mpiexec``: the files of one process, and failures that end
every rank with one message.

The chain is the bundled example made tiny (64 molecules, a few hundred steps), with 200
mesoparticles in the DPDE runs: their cubic box (edge 10, list radius 2.9) holds 3 cells
along every axis, so the sigma runs and the check runs are distributed over the processes,
while the kappa runs' long box (2 cells across) is too small to cut and runs one replica per
process, as the fine-grained replicas do (molecular topologies do not run distributed).
Every file of the output directory is compared byte for byte with the single-process run's,
except the check runs' ``checkpoint.h5`` (it records the number of processes), their
``input.resolved.toml`` (it names the output directory, which differs) and their lock files.

Skipped where mpi4py or mpiexec is missing (``pip install ".[mpi]"`` brings both).
"""

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

mpi4py = pytest.importorskip("mpi4py")
MPIEXEC = shutil.which("mpiexec", path=str(Path(sys.executable).parent)) or shutil.which(
    "mpiexec")
if MPIEXEC is None:
    pytest.skip("no mpiexec (pip install '.[mpi]')", allow_module_level=True)

EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "parametrize_small.toml"
TINY = ["reference.n_molecules=64", "reference.density=0.2",
        "force_matching.equilibrate_steps=200", "force_matching.steps=400",
        "force_matching.sample_every=20", "force_matching.r_max=2.5", "force_matching.n_basis=12",
        "sigma.steps=60", "sigma.sample_every=3", "sigma.equilibrate_steps=200",
        "sigma.replicas=2", "sigma.dpde_replicas=2", "sigma.max_runs=2",
        "kappa.steps=120", "kappa.sample_every=6", "kappa.equilibrate_steps=200",
        "kappa.replicas=2", "kappa.dpde_replicas=2", "kappa.max_runs=2", "kappa.fit_from=0.0",
        "dpde.check_replicas=2", "dpde.timestep=0.005", "dpde.n_particles=200"]
#: files that differ by construction (module docstring)
SKIP = ("checkpoint.h5", "input.resolved.toml", ".dissipy.lock")
TIMEOUT = 600  # compilation on every rank at once with an empty cache; a hang fails here

FAULT = """
import sys
from dissipy.cli.main import main
from dissipy.parallel import world
from dissipy.workflows.parametrize import calibrate, reference

where = sys.argv.pop(1)
module, name, fail_at = {"reference": (reference, "two_temperature", 1),
                         "distributed": (calibrate, "_observe", 3)}[where]
original = getattr(module, name)
calls = [0]

def faulty(*args, **kwargs):
    calls[0] += 1
    if world().rank == 1 and calls[0] == fail_at:
        raise RuntimeError("injected fault on one rank")
    return original(*args, **kwargs)

setattr(module, name, faulty)
sys.exit(main(sys.argv[1:]))
"""


def _env():
    env = dict(os.environ)
    env["NUMBA_NUM_THREADS"] = "1"  # P ranks x 1 thread on 2 cores
    env.pop("PMI_SIZE", None)
    return env


def _parametrize(nproc, out, *extra, script=None, cwd=None):
    sets = [a for s in TINY for a in ("--set", s)]
    head = [str(a) for a in script] if script is not None else ["-m", "dissipy.cli.main"]
    cmd = ([MPIEXEC, "-n", str(nproc)] if nproc > 1 else []) + [
        sys.executable, *head, *extra, "parametrize", str(EXAMPLE), *sets, "--output", str(out),
        "--quiet"]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=TIMEOUT, env=_env(),
                          cwd=cwd)


def _files(directory):
    return {f.relative_to(directory).as_posix(): f.read_bytes()
            for f in directory.rglob("*") if f.is_file() and f.name not in SKIP}


@pytest.fixture(scope="module")
def one_process(tmp_path_factory):
    out = tmp_path_factory.mktemp("param") / "p1"
    p = _parametrize(1, out)
    assert p.returncode == 0, p.stderr[-3000:]
    return _files(out)


def _same_files(one, nproc, tmp_path):
    out = tmp_path / f"p{nproc}"
    p = _parametrize(nproc, out)
    assert p.returncode == 0, p.stderr[-3000:]
    got = _files(out)
    assert {"results.json", "cg_potential.table", "dpde_input.toml", "report.md",
            "sigma_relaxation.png", "dpde_run/thermo.csv", "dpde_run_1/thermo.csv"} <= set(one)
    assert set(got) == set(one)
    for name, data in one.items():
        assert got[name] == data, name
    # rank 0 wrote the check runs (the resolved input names this directory)
    assert (out / "dpde_run" / "input.resolved.toml").is_file()


def test_parametrize_on_two_processes_writes_the_files_of_one(one_process, tmp_path):
    _same_files(one_process, 2, tmp_path)


@pytest.mark.validate
def test_parametrize_on_four_processes_writes_the_files_of_one(one_process, tmp_path):
    """As on two (about 1.5 min oversubscribed on 2 cores: the validation tier)."""
    _same_files(one_process, 4, tmp_path)


@pytest.mark.parametrize("where", ["reference", "distributed"])
def test_a_fault_on_one_rank_ends_every_rank_with_one_message(tmp_path, where):
    """An exception on rank 1 alone: in a fine-grained replica (one per process), sent to
    every rank, rank 0 says it once, exit 1; inside a distributed DPDE run (rank 0 waits in
    its exchanges), the whole job is stopped. Never a hang (the timeout)."""
    script = tmp_path / "fault.py"
    script.write_text(FAULT)
    p = _parametrize(2, tmp_path / "out", script=[script, where], cwd=tmp_path)
    assert p.returncode != 0
    err = p.stderr
    assert "Traceback" not in err
    assert err.count("internal error (RuntimeError: injected fault on one rank)") == 1, err
    assert "rank 1 of 2: internal error" in err
    if where == "distributed":
        assert "stopping all 2 processes" in err


def test_bad_input_refused_on_every_rank_before_any_file(tmp_path):
    """Every rank reads the input and finds the same error: rank 0 says it once, exit 2."""
    bad = subprocess.run(
        [MPIEXEC, "-n", "2", sys.executable, "-m", "dissipy.cli.main", "parametrize",
         str(EXAMPLE), "--set", "reference.n_molecules=-5", "--output", str(tmp_path / "b")],
        capture_output=True, text=True, timeout=TIMEOUT, env=_env())
    assert bad.returncode == 2
    assert bad.stderr.count("dissipy: error") == 1, bad.stderr
    assert "reference.n_molecules" in bad.stderr
    assert not (tmp_path / "b").exists()
