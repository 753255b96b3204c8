"""Memory O(N/P) at start-up: under ``mpiexec -n 2`` and ``-n 4`` no rank builds the whole
initial state (each is given only the rows of the cells it holds: ``Domain.rows_built`` is
below the system's size on every rank), and the trajectory is still the one of one process,
bit for bit (final state hashed, thermo series): a random fill (the Groot-Warren fluid), an
fcc lattice of two types of different masses with a flow velocity (shuffled types, NumPy's
pairwise mass sum of the drift removal), a DPDE fluid with equal internal energies, and
fills relaxed by ``equilibrate_steps`` over the ranks (the relaxed state handed over
without gathering it; the velocities redrawn in tag order): DPDE with canonical internal
energies, reactive DPDE, the two-type lattice.

Skipped where mpi4py or mpiexec is missing (``pip install ".[mpi]"`` brings both).
"""

import json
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

HERE = Path(__file__).parent
EXAMPLES = HERE.parents[1] / "examples"
SCRIPT = HERE / "rows_script.py"
SPECS = (f"{EXAMPLES / 'groot_warren.toml'}+system.box=8",
         str(HERE / "lattice_fill.toml"),
         f"{EXAMPLES / 'dpde_relaxation.toml'}+system.box=8+system.fill.equilibrate_steps=0"
         "+system.fill.internal_distribution=equal",
         # relaxed over the ranks (nothing gathered), canonical internal energies
         f"{EXAMPLES / 'dpde_relaxation.toml'}+system.box=8",
         # and a reaction's progress; a relaxed two-type lattice
         f"{HERE / 'dpde_reaction.toml'}+system.box=8",
         f"{HERE / 'lattice_fill.toml'}+system.fill.equilibrate_steps=30")
TIMEOUT = 600  # compilation on every rank at once with an empty cache; a hang fails here


def _results(nproc, steps=10):
    env = dict(os.environ, NUMBA_NUM_THREADS="1")
    env.pop("PMI_SIZE", None)
    cmd = ([MPIEXEC, "-n", str(nproc)] if nproc > 1 else []) + [
        sys.executable, str(SCRIPT), str(steps), *SPECS]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=TIMEOUT, env=env)
    assert proc.returncode == 0, proc.stderr[-3000:]
    line = next(x for x in proc.stdout.splitlines() if x.startswith("RESULT "))
    return json.loads(line[len("RESULT "):])


@pytest.fixture(scope="module")
def one_process():
    return _results(1)


@pytest.mark.parametrize("nproc", [2, 4])
def test_no_rank_builds_the_whole_state_and_bits_are_those_of_one_process(one_process,
                                                                          nproc):
    got = _results(nproc)
    for spec in SPECS:
        ref, res = one_process[spec], got[spec]
        n = ref["n"]
        assert res["n"] == n and ref["rows_built"] == [n]
        rows = res["rows_built"]
        assert len(rows) == nproc
        # every rank got its part (owned rows and ghost copies), none the whole system
        assert all(0 < r < n for r in rows), (spec, rows, n)
        assert sum(rows) >= n  # every particle is on some rank
        assert res["thermo"] == ref["thermo"], spec
        assert res["state"] == ref["state"], spec
    assert len({one_process[s]["state"] for s in SPECS}) == len(SPECS)


FILE_FILL = """title = "a checkpoint as the fill"
units = "reduced"
[system]
types = ["A"]
masses = {{ A = 1.5 }}
[system.fill]
method = "file"
path = "{path}"
temperature = 1.2
seed = 5
[[pair.soft]]
types = ["A", "A"]
a = 25.0
r_cut = 1.0
[dynamics]
integrator = "shardlow"
timestep = 0.04
temperature = 1.0
seed = 42
[[dynamics.thermostat]]
types = ["A", "A"]
gamma = 4.5
r_cut = 1.0
[run]
steps = 10
"""


def test_a_checkpoint_file_fill_is_read_by_slices(tmp_path):
    """A checkpoint as ``system.fill`` (new masses, velocities redrawn in file order): each of
    2 ranks reads its rows only, and the run is the one of one process."""
    env = dict(os.environ, NUMBA_NUM_THREADS="1")
    env.pop("PMI_SIZE", None)
    run = subprocess.run(
        [sys.executable, "-m", "dissipy.cli.main", "run", str(EXAMPLES / "groot_warren.toml"),
         "--set", "system.box=8", "--set", "run.steps=10", "--output", str(tmp_path / "a"),
         "--quiet"], capture_output=True, text=True, timeout=TIMEOUT, env=env)
    assert run.returncode == 0, run.stderr[-3000:]
    spec = tmp_path / "ff.toml"
    spec.write_text(FILE_FILL.format(path=tmp_path / "a" / "checkpoint.h5"))
    got = {}
    for nproc in (1, 2):
        cmd = ([MPIEXEC, "-n", str(nproc)] if nproc > 1 else []) + [
            sys.executable, str(SCRIPT), "10", str(spec)]
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=TIMEOUT, env=env)
        assert proc.returncode == 0, proc.stderr[-3000:]
        line = next(x for x in proc.stdout.splitlines() if x.startswith("RESULT "))
        got[nproc] = json.loads(line[len("RESULT "):])[str(spec)]
    assert got[1]["n"] == got[2]["n"] == 1536
    assert all(0 < r < 1536 for r in got[2]["rows_built"])
    assert got[2]["state"] == got[1]["state"] and got[2]["thermo"] == got[1]["thermo"]
