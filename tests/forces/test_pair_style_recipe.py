"""docs/recipes/pair_style.md, followed literally: a copy of the package gets the recipe's new
style file and registry/dispatch lines, and an input file using ``[[pair.scaled_soft]]`` runs
in a subprocess; its forces and energy are those of the soft style times the factor."""

import pathlib
import sys

import pytest

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[1]))
from recipe_tools import apply_recipe, recipe_edits, run_script  # noqa: E402

INPUT = """
units = "reduced"
[system]
box = 4.0
types = ["A", "B"]
[system.fill]
method = "random"
n = 60
temperature = 1.0
seed = 3
[[pair.scaled_soft]]
types = ["A", ["A", "B"]]
a = 25.0
factor = 2.5
[[pair.scaled_soft]]
types = ["B", "B"]
a = 10.0
factor = 0.5
r_cut = 0.8
[dynamics]
integrator = "velocity_verlet"
timestep = 0.01
[run]
steps = 2
"""

SCRIPT = f"""
import json
import numpy as np
from dissipy.config import build_simulation, load_text
from dissipy.forces import pair_style

sim = build_simulation(load_text({INPUT!r}, "recipe.toml"))
sim.run(2)
s = sim.state
# the soft style times the factor, from the formulas (all pairs, minimum image)
prm = {{("A", "A"): (25.0, 2.5, 1.0), ("A", "B"): (25.0, 2.5, 1.0), ("B", "B"): (10.0, 0.5, 0.8)}}
names = s.type_names
f = np.zeros_like(s.forces)
u = 0.0
L = sim.box.L
for i in range(s.n):
    for j in range(i + 1, s.n):
        d = s.positions[i] - s.positions[j]
        d -= L * np.round(d / L)
        r = np.sqrt(d @ d)
        a, k, rc = prm[tuple(sorted((names[s.typeid[i]], names[s.typeid[j]])))]
        if r < rc:
            x = 1.0 - r / rc
            f[i] += k * a * x * d / r
            f[j] -= k * a * x * d / r
            u += 0.5 * k * a * rc * x * x
print(json.dumps({{"force_error": float(np.abs(s.forces - f).max()),
                   "force_scale": float(np.abs(f).max()),
                   "energy": sim.potential_energy, "energy_ref": u,
                   "style_id": pair_style("scaled_soft").style_id, "steps": sim.step}}))
"""


@pytest.fixture(scope="module")
def cache_dir(tmp_path_factory):
    return tmp_path_factory.mktemp("numba_cache_pair_style_recipe")


def test_the_recipe_touches_one_new_file_the_registry_and_the_dispatch():
    touched = {path for _, path, _, _ in recipe_edits("pair_style.md")}
    assert touched == {"src/dissipy/forces/styles/scaled_soft.py",
                       "src/dissipy/forces/styles/__init__.py",
                       "src/dissipy/forces/dispatch.py"}


def test_a_style_added_by_the_recipe_runs_from_an_input_file(tmp_path, cache_dir):
    src = apply_recipe("pair_style.md", tmp_path)
    out = run_script(src, SCRIPT, cache_dir)
    assert out["steps"] == 2 and out["style_id"] == 4
    assert out["force_scale"] > 1.0
    assert out["force_error"] <= 1e-10 * out["force_scale"]
    assert out["energy"] == pytest.approx(out["energy_ref"], rel=1e-12)
