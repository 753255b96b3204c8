"""docs/recipes/dpde_scheme.md, followed literally: a copy of the package gets the recipe's
new integrator class and registry line, and an input file with
``dynamics.integrator = "dpde_sweep_first"`` runs in a subprocess: finite, the total energy
conserved to the Verlet error, the momentum to round-off."""

import pathlib
import sys

import pytest

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[1]))
from recipe_tools import apply_recipe, recipe_edits, run_script  # noqa: E402

INPUT = """
units = "reduced"
[system]
box = 4.0
types = ["A"]
[system.fill]
method = "lattice"
lattice = "fcc"
cells = 3
temperature = 1.0
internal_temperature = 1.5
seed = 5
[system.state_law.A]
law = "ideal"
heat_capacity = 10.0
[[pair.soft]]
types = ["A", "A"]
a = 25.0
[dynamics]
integrator = "dpde_sweep_first"
timestep = 0.005
seed = 7
[[dynamics.thermostat]]
types = ["A", "A"]
sigma = 3.0
kappa = 1.0
[run]
steps = 20
"""

SCRIPT = f"""
import json
import numpy as np
import dissipy as dp
from dissipy.config import build_simulation, load_text
from dissipy.config.schema import DPDE_INTEGRATOR_NAMES

out = {{"dpde": "dpde_sweep_first" in DPDE_INTEGRATOR_NAMES}}
for dt, steps in ((0.01, 10), (0.005, 20)):   # the same time span
    sim = build_simulation(load_text({INPUT!r}, "recipe.toml",
                                     overrides=[f"dynamics.timestep={{dt}}"]))
    e0 = sim.thermo()["E_total"]
    p0 = (sim.state.masses[:, None] * sim.state.velocities).sum(axis=0)
    sim.run(steps)
    s = sim.state
    p1 = (s.masses[:, None] * s.velocities).sum(axis=0)
    out[str(dt)] = {{"de": abs(sim.thermo()["E_total"] - e0), "e0": e0, "steps": sim.step,
                    "finite": bool(np.isfinite(s.velocities).all()
                                   and np.isfinite(s.internal_energy).all()),
                    "dp": float(np.abs(p1 - p0).max()),
                    "name": type(sim.integrator).__name__,
                    "eps_spread": float(np.ptp(s.internal_energy))}}
print(json.dumps(out))
"""


@pytest.fixture(scope="module")
def cache_dir(tmp_path_factory):
    return tmp_path_factory.mktemp("numba_cache_dpde_scheme_recipe")


def test_the_recipe_touches_one_new_file_and_the_registry():
    touched = {path for _, path, _, _ in recipe_edits("dpde_scheme.md")}
    assert touched == {"src/dissipy/dynamics/dpde_sweep_first.py",
                       "src/dissipy/dynamics/registry.py"}


def test_a_scheme_added_by_the_recipe_runs_from_an_input_file(tmp_path, cache_dir):
    src = apply_recipe("dpde_scheme.md", tmp_path)
    out = run_script(src, SCRIPT, cache_dir)
    assert out["dpde"]
    coarse, fine = out["0.01"], out["0.005"]
    for r, steps in ((coarse, 10), (fine, 20)):
        assert r["name"] == "DPDESweepFirst" and r["steps"] == steps
        assert r["finite"] and r["eps_spread"] > 0.0
        assert r["dp"] < 1e-10
        assert r["de"] < 1e-3 * abs(r["e0"])
    # the sweep conserves KE + sum eps exactly: what remains is the Verlet error, O(dt^2)
    assert 2.5 < coarse["de"] / fine["de"] < 6.0
