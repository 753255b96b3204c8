"""``dissipy hugoniot``: the piston series runs (in parallel processes), is analysed and
written; the Hugoniostat comparison column; errors before any run."""

import csv
from pathlib import Path

import numpy as np
import pytest

from dissipy.cli.main import main
from dissipy.workflows.shock import series

EXAMPLE = Path(__file__).resolve().parents[3] / "examples" / "shock_dpde.toml"
SMALL = ["--set", "system.box=[30.0, 6.0, 6.0]", "--set", "system.fill.equilibrate_steps=50",
         "--set", "run.steps=300", "--set", "output.profiles.every=10",
         "--set", "output.trajectory.every=0", "--set", "output.checkpoint.every=0"]


def _rows(path):
    with open(path) as f:
        return list(csv.DictReader(f))


def test_series_in_two_processes_writes_the_hugoniot(tmp_path, capsys):
    code = main(["hugoniot", str(EXAMPLE), "-u", "1", "2.5", "-j", "2", "-o",
                 str(tmp_path / "h"), "-q"] + SMALL)
    out = capsys.readouterr()
    assert code == 0, out.err
    rows = _rows(tmp_path / "h" / "hugoniot.csv")
    assert [float(r["u_piston"]) for r in rows] == [1.0, 2.5]
    for r in rows:
        u, u_p, U_s = float(r["u_piston"]), float(r["u_p"]), float(r["U_s"])
        # the material behind the front follows the piston; the shock outruns it
        assert u_p == pytest.approx(u, abs=4 * float(r["u_p_err"]) + 0.05)
        assert U_s > u_p + 2.0
        assert float(r["rho1"]) > float(r["rho0"]) and float(r["P1"]) > float(r["P0"])
    assert float(rows[1]["U_s"]) > float(rows[0]["U_s"])   # U_s grows with u_p
    for name in ("hugoniot.json", "hugoniot.png", "up_1/thermo.csv", "up_2.5/profiles"):
        assert (tmp_path / "h" / name).exists()


@pytest.mark.validate  # ~30 s: a piston run and a (short) Hugoniostat point
def test_series_hugoniostat_column(tmp_path, monkeypatch):
    monkeypatch.setattr(series, "HUGONIOSTAT_PARTICLES", 400)
    monkeypatch.setattr(series, "HUGONIOSTAT_STEPS", {
        "equilibration_steps": 20, "reference_steps": 100, "relaxation_steps": 100,
        "sampling_steps": 200})
    overrides = SMALL[1::2]
    summary = series.run_series(EXAMPLE, [2.0], tmp_path / "h", jobs=1, overrides=overrides,
                                log=lambda text: None, hugoniostat=True)
    p = summary["points"][0]
    assert np.isfinite(p["P_hugoniostat"]) and p["P_hugoniostat_err"] > 0
    # same material, same volume: the pressures are close even for these short runs
    assert p["P_hugoniostat"] == pytest.approx(p["P1"], rel=0.1)


def test_series_errors_before_any_run(tmp_path, capsys):
    code = main(["hugoniot", str(EXAMPLE), "-u", "1", "-o", str(tmp_path / "x"),
                 "--set", "walls[0].velocity=0.0"])
    assert code == 2 and "needs a piston" in capsys.readouterr().err
    code = main(["hugoniot", str(EXAMPLE), "-u", "-1", "-o", str(tmp_path / "x")])
    assert code == 2 and "positive piston speed" in capsys.readouterr().err
    code = main(["hugoniot", str(EXAMPLE), "-u", "1", "-o", str(tmp_path / "x"),
                 "--set", "output.profiles.every=0"])
    assert code == 2 and "output.profiles.every" in capsys.readouterr().err
    assert not (tmp_path / "x").exists()
