"""``dissipy parametrize`` end to end on a tiny system (plumbing), and its input errors.

The statistical agreement of the fitted DPDE model with the reference is checked on the
real example in ``tests/validation/test_validate_parametrize.py``; here the sizes are far too
small for the fitted numbers to mean much, but every stage runs, every file is written, the
DPDE input is accepted by ``dissipy run`` and its run reproduces the written parameters.
"""

import json
import tomllib
from pathlib import Path

import numpy as np
import pytest

from dissipy.config import build_simulation, load_file
from dissipy.errors import InputError
from dissipy.workflows.parametrize.chain import default_r_min
from dissipy.workflows.parametrize.schema import load_parametrize

EXAMPLE = Path(__file__).resolve().parents[3] / "examples" / "parametrize_small.toml"

TINY = ["reference.n_molecules=64", "reference.density=0.2",
        "force_matching.equilibrate_steps=200", "force_matching.steps=400",
        "force_matching.sample_every=20", "force_matching.r_max=2.5", "force_matching.n_basis=12",
        "sigma.steps=60", "sigma.sample_every=3", "sigma.equilibrate_steps=200",
        "sigma.replicas=2", "sigma.dpde_replicas=2", "sigma.max_runs=2",
        "kappa.steps=120", "kappa.sample_every=6", "kappa.equilibrate_steps=200",
        "kappa.replicas=2", "kappa.dpde_replicas=2", "kappa.max_runs=2", "kappa.fit_from=0.0",
        "dpde.check_replicas=2",
        "dpde.timestep=0.005"]


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory):
    from dissipy.cli.main import main

    out = tmp_path_factory.mktemp("param") / "run"
    args = ["parametrize", str(EXAMPLE), "--output", str(out), "--quiet"]
    for s in TINY:
        args += ["--set", s]
    code = main(args)
    return code, out


def test_tiny_chain_writes_every_file(tiny_run):
    code, out = tiny_run
    assert code == 0
    for name in ("cg_potential.table", "dpde_input.toml", "results.json", "report.md",
                 "state_law.png", "potential.png", "sigma_relaxation.png",
                 "kappa_relaxation.png", "check.png", "dpde_run/thermo.csv"):
        assert (out / name).is_file(), name
    results = json.loads((out / "results.json").read_text())
    assert results["mass"] == pytest.approx(3.0)
    assert results["heat_capacity_reference"] == pytest.approx(4.5)
    assert results["state_law"] == {"law": "ideal", "heat_capacity": pytest.approx(3.5)}
    sigma, sigma_err = results["sigma"]
    assert sigma > 0 and sigma_err >= 0
    assert {"tau_dpde", "tau_reference", "within_2_sigma"} <= set(results["check"])
    report = (out / "report.md").read_text()
    assert "sigma" in report and "kappa" in report and "cg_potential.table" in report


def test_written_input_is_accepted_and_carries_the_fit(tiny_run):
    _, out = tiny_run
    results = json.loads((out / "results.json").read_text())
    cfg = load_file(out / "dpde_input.toml")
    sim = build_simulation(cfg)
    th = sim.integrator.thermostat
    prm = th.params[("M", "M")]
    assert prm["sigma"] == pytest.approx(results["sigma"][0], rel=1e-5)
    assert prm["kappa"] == pytest.approx(results["kappa"][0], rel=1e-5, abs=1e-12)
    assert sim.state.masses[0] == pytest.approx(3.0)
    # the table the input reads is the fitted potential
    data = tomllib.loads((out / "dpde_input.toml").read_text())
    assert data["pair"]["table"][0]["file"] == "cg_potential.table"


def test_refuses_to_overwrite(tiny_run, cli):
    _, out = tiny_run
    code, _, err = cli("parametrize", EXAMPLE, "--output", out, "--quiet")
    assert code == 2
    assert "--overwrite" in err


def test_input_errors_name_the_key(tmp_path, cli):
    text = EXAMPLE.read_text()
    bad = tmp_path / "bad.toml"
    bad.write_text(text.replace("n_molecules = 500", "n_molecules = -5"))
    code, _, err = cli("parametrize", bad, "--output", tmp_path / "o")
    assert code == 2 and "reference.n_molecules" in err
    bad.write_text(text.replace('    { types = ["B", "B"], epsilon = 1.0, sigma = 1.0, '
                                'r_cut = 2.5 },\n', ""))
    with pytest.raises(InputError, match=r"no entry for site-type pairs \[\('B', 'B'\)\]"):
        load_parametrize(bad)
    code, _, err = cli("parametrize", EXAMPLE, "--output", tmp_path / "o",
                       "--set", "reference.n_molecules=40")
    assert code == 2 and "force_matching.r_max = 3.5 is longer than half" in err
    bad.write_text(text.replace("[dpde]", "[dpde]\nunknown_key = 1"))
    with pytest.raises(InputError, match="unknown_key"):
        load_parametrize(bad)
    assert not (tmp_path / "o").exists()


def test_default_r_min_is_a_nearest_neighbour_quantile():
    from types import SimpleNamespace

    import dissipy as dp

    rng = np.random.default_rng(1)
    box = dp.Box.cubic(6.0)
    q = rng.uniform(0, 6.0, (3, 200, 3))
    eq = SimpleNamespace(positions=q, box=box)
    r = default_r_min(eq, quantile=0.5)
    nearest = []
    for frame in q:
        d = box.minimum_image(frame[:, None, :] - frame[None, :, :])
        dist = np.sqrt((d ** 2).sum(axis=2))
        np.fill_diagonal(dist, np.inf)
        nearest.append(dist.min(axis=1))
    assert r == pytest.approx(np.median(np.concatenate(nearest)), rel=1e-12)


def test_kappa_not_determined_when_the_reference_does_not_relax(tmp_path, monkeypatch):
    """A reference halves' difference that does not decay (here: pure noise) gives
    kappa = 0, 'not determined' with the reason, in results.json and report.md; the chain
    still writes a usable input."""
    from dissipy.cli.main import main
    from dissipy.workflows.parametrize import reference
    from dissipy.parametrize.relaxation import RelaxationCurve

    def flat(model, temperature, dT, steps, sample_every, seed, equilibrate_steps):
        rng = np.random.default_rng(seed)
        t = np.arange(steps // sample_every + 1) * sample_every * model.timestep
        d = 0.1 + 0.5 * t / t[-1] + 0.05 * rng.standard_normal(t.size)  # grows
        return RelaxationCurve(t, d, series={"T_left": 2 + d, "T_right": 2 + 0 * d,
                                             "T_ext": 2 + 0 * d})

    monkeypatch.setattr(reference, "two_halves", flat)
    out = tmp_path / "run"
    args = ["parametrize", str(EXAMPLE), "--output", str(out), "--quiet", "--no-check"]
    for s in TINY:
        args += ["--set", s]
    assert main(args) == 0
    results = json.loads((out / "results.json").read_text())
    assert results["kappa"][0] == 0.0 and results["kappa_determined"] is False
    assert "no relaxation time" in results["kappa_reason"]
    assert "not determined" in (out / "report.md").read_text()
    assert tomllib.loads((out / "dpde_input.toml").read_text())["dynamics"]["thermostat"][0][
        "kappa"] == 0.0


def test_run_refuses_a_parametrize_input_with_a_hint(cli, tmp_path):
    code, _, err = cli("run", EXAMPLE, "--output", tmp_path / "o")
    assert code == 2 and "dissipy parametrize" in err
