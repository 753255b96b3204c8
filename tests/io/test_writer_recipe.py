"""``docs/recipes/writer.md`` followed literally: a new writer in a copy of the package.

The recipe's code blocks that start with ``# new file: <path>`` or ``# append to: <path>``
are applied to a copy of ``src/dissipy`` (nothing else is edited); ``dissipy run`` then runs
from that copy in a subprocess, and ``energy.txt`` must hold the expected rows, also after
``--resume``.
"""

import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
RECIPE = ROOT / "docs" / "recipes" / "writer.md"

# the cheapest run: 100 particles, one soft pair, velocity Verlet (no thermostat)
INPUT = """\
[system]
box = 3.3
types = ["A"]
fill = { method = "random", n = 100, temperature = 1.0, seed = 3 }

[[pair.soft]]
types = ["A", "A"]
a = 25.0
r_cut = 1.0

[dynamics]
integrator = "velocity_verlet"
timestep = 0.01

[run]
steps = 10

[output]
thermo = { every = 5 }
trajectory = { every = 0 }
checkpoint = { every = 5 }

[output.energy]
every = 5
"""

MAIN = "import sys; from dissipy.cli.main import main; sys.exit(main())"


def recipe_edits(text):
    """``[(kind, path, code), ...]`` of the recipe's marked Python blocks."""
    edits = []
    for block in re.findall(r"```python\n(.*?)```", text, re.DOTALL):
        first, _, body = block.partition("\n")
        m = re.match(r"# (new file|append to): (\S+)$", first.strip())
        if m:
            edits.append((m.group(1), m.group(2), body))
    return edits


@pytest.fixture(scope="module")
def numba_cache(tmp_path_factory):
    """One numba cache for the module's runs (the copied package compiles cold once)."""
    return tmp_path_factory.mktemp("numba-cache")


@pytest.fixture(scope="module")
def package(tmp_path_factory):
    """A copy of ``src/dissipy`` with the recipe applied; returns its ``src`` folder."""
    src = tmp_path_factory.mktemp("recipe") / "src"
    shutil.copytree(ROOT / "src" / "dissipy", src / "dissipy",
                    ignore=shutil.ignore_patterns("__pycache__", "*.nbi", "*.nbc"))
    edits = recipe_edits(RECIPE.read_text(encoding="utf-8"))
    assert [(k, p) for k, p, _ in edits] == [
        ("new file", "src/dissipy/io/energy_writer.py"),
        ("append to", "src/dissipy/io/__init__.py")]
    for kind, path, code in edits:
        target = src.parent / path
        if kind == "new file":
            assert not target.exists(), path
            target.write_text(code, encoding="utf-8")
        else:
            with open(target, "a", encoding="utf-8") as f:
                f.write("\n" + code)
    return src


def _dissipy(package, numba_cache, cwd, *args):
    env = dict(os.environ, PYTHONPATH=str(package), NUMBA_CACHE_DIR=str(numba_cache))
    return subprocess.run([sys.executable, "-c", MAIN, *map(str, args)], cwd=cwd, env=env,
                          capture_output=True, text=True, timeout=600)


def _rows(path):
    return [line.split() for line in path.read_text().splitlines()]


def test_the_recipe_writer_runs_and_resumes(package, numba_cache, tmp_path):
    (tmp_path / "in.toml").write_text(INPUT)
    out = tmp_path / "out"
    done = _dissipy(package, numba_cache, tmp_path, "run", "in.toml", "-o", out, "-q")
    assert done.returncode == 0, done.stderr
    rows = _rows(out / "energy.txt")
    assert [int(r[0]) for r in rows] == [0, 5, 10]
    thermo = [line.split(",") for line in (out / "thermo.csv").read_text().splitlines()
              if not line.startswith(("#", "step"))]
    # the same T_kin as the thermo rows (both reduced, both repr of the float)
    assert [r[1] for r in rows] == [t[2] for t in thermo]
    assert "[output.energy]" in (out / "input.resolved.toml").read_text()
    # resume: the lines past the checkpoint (step 10) go, the run continues to step 20
    with open(out / "energy.txt", "a") as f:
        f.write("15 1.0\n")  # as if written after the checkpoint, then lost
    more = _dissipy(package, numba_cache, tmp_path, "run", "--resume", out,
                    "--set", "run.steps=20", "-q")
    assert more.returncode == 0, more.stderr
    assert [int(r[0]) for r in _rows(out / "energy.txt")] == [0, 5, 10, 15, 20]
    assert _rows(out / "energy.txt")[:3] == rows


def test_an_unknown_key_of_the_new_table_is_an_input_error(package, numba_cache, tmp_path):
    (tmp_path / "in.toml").write_text(INPUT + "evry = 1\n")  # inside [output.energy]
    r = _dissipy(package, numba_cache, tmp_path, "validate", "in.toml")
    assert r.returncode == 2 and "output.energy.evry" in r.stderr
