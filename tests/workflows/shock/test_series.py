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
    # the console summary shows the residuals that hugoniot.csv holds
    for r, line in zip(rows, [x for x in out.out.splitlines() if x.startswith("u_piston")]):
        assert f"momentum {float(r['momentum_sigmas']):+.2g}" in line
        assert f"energy {float(r['energy_sigmas']):+.2g}" in line


POINT = {"u_piston": 1.0, "u_p": 0.98, "u_p_err": 0.01, "U_s": 4.1, "U_s_err": 0.05,
         "rho0": 3.0, "rho1": 4.1, "P0": 23.0, "P1": 36.0, "P1_err": 0.3, "V0": 1 / 3.0,
         "V1": 1 / 4.1, "mass_sigmas": 0.4, "momentum_sigmas": 3.2, "energy_sigmas": -3.8}


def test_console_summary_shows_the_rankine_hugoniot_residuals(tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(series, "run_series", lambda *a, **k: {
        "directory": str(tmp_path), "units": "reduced", "points": [POINT]})
    assert main(["hugoniot", str(EXAMPLE), "-u", "1", "-o", str(tmp_path), "-q"]) == 0
    line = capsys.readouterr().out.splitlines()[0]
    assert line.startswith("u_piston = 1: u_p = 0.98")
    assert ("Rankine-Hugoniot residuals: mass +0.4, momentum +3.2, energy -3.8 standard "
            "errors") in line


@pytest.mark.parametrize("units, velocity, volume, pressure", [
    ("reduced", "sigma/tau", "sigma^3/m", "epsilon/sigma^3"),
    ("real", "angstrom/fs", "1/(g/cm^3)", "atm")])
def test_hugoniot_png_has_units_on_both_axes(units, velocity, volume, pressure):
    fig = series.hugoniot_figure({"units": units, "points": [POINT]})
    a, b = fig.axes
    assert a.get_xlabel() == f"particle velocity u_p [{velocity}]"
    assert a.get_ylabel() == f"shock velocity U_s [{velocity}]"
    assert b.get_xlabel() == f"specific volume V = 1/rho [{volume}]"
    assert b.get_ylabel() == f"P_xx [{pressure}]"
    from dissipy.io.figures import caption_text
    assert f"Units: {units}." in caption_text(fig) and "U_s: speed of the front" in \
        caption_text(fig)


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
