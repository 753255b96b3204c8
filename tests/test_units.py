"""Unit systems: conversion factors (pint, LAMMPS conventions) and a reduced-vs-real run."""

import math

import numpy as np
import pytest

from dissipy.units import UnitSystem, parse_dimension
from dissipy.io.checkpoint import read_checkpoint
from dissipy.io.thermo_csv import read_thermo
from dissipy.runner import run_file


def test_parse_dimension_and_aliases():
    assert parse_dimension("energy/length^2") == (-2, 0, 1, 0, 0)
    assert parse_dimension("pressure") == (-3, 0, 1, 0, 0)
    assert parse_dimension("mass*length/time") == parse_dimension("momentum")
    assert parse_dimension("1/length^3") == (-3, 0, 0, 0, 0)


def test_reduced_is_identity_with_reduced_labels():
    u = UnitSystem("reduced")
    assert u.factor("pressure") == 1.0 and u.to_internal(2.5, "time") == 2.5
    assert u.label("pressure") == "epsilon/sigma^3" and u.label("velocity") == "sigma/tau"


def test_real_units_follow_lammps():
    u = UnitSystem("real")
    # internal time unit sqrt(g/mol A^2 / (kcal/mol)) = 48.8882 fs (LAMMPS' real-units constant)
    assert 1.0 / u.factor("time") == pytest.approx(48.88821291, rel=1e-8)
    assert u.factor("temperature") == pytest.approx(0.0019872067, rel=2e-6)  # k_B kcal/mol/K
    assert u.factor("length") == u.factor("energy") == u.factor("force") == 1.0
    assert u.factor("pressure") == pytest.approx(1.0 / 68568.415, rel=1e-6)  # atm
    assert u.label("pressure") == "atm" and u.label("velocity") == "angstrom/fs"


def test_metal_units_follow_lammps():
    u = UnitSystem("metal")
    assert 1.0 / u.factor("time") == pytest.approx(0.0101805055, rel=1e-7)  # ps
    assert u.factor("temperature") == pytest.approx(8.617343e-5, rel=2e-6)  # eV/K
    assert u.factor("pressure") == pytest.approx(1.0 / 1.6021765e6, rel=1e-6)  # bar
    assert u.to_internal(u.from_internal(3.0, "mass/time"), "mass/time") == pytest.approx(3.0)


# Argon-like LJ: the same physical system in reduced and in real units
SIGMA, EPS_K, MASS = 3.405, 119.8, 39.948   # [angstrom], epsilon/k_B [K], [g/mol]


def _real_overrides():
    u = UnitSystem("real")
    eps = EPS_K * u.factor("temperature")                    # kcal/mol, exactly k_B * 119.8 K
    tau_fs = SIGMA * math.sqrt(MASS / eps) / u.factor("time")  # sigma sqrt(m/eps) in fs
    return [
        'units="real"', f"system.box={6.8399037867 * SIGMA!r}", f"system.masses={{A={MASS!r}}}",
        f"pair.lj[0].epsilon={eps!r}", f"pair.lj[0].sigma={SIGMA!r}",
        f"pair.lj[0].r_cut={2.5 * SIGMA!r}", f"dynamics.timestep={0.005 * tau_fs!r}",
        f"dynamics.temperature={EPS_K!r}", f"dynamics.gamma={MASS / tau_fs!r}",
        f"neighbor.skin={0.3 * SIGMA!r}", f"output.rdf.r_max={3.0 * SIGMA!r}",
    ], eps


def test_reduced_and_real_units_give_the_same_dimensionless_results(tmp_path):
    common = ["run.steps=40", "output.thermo.every=10", "output.trajectory.every=0",
              "output.xyz.every=0"]
    example = "examples/langevin_lj.toml"
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    assert run_file(root / example, common, tmp_path / "reduced").exit_code == 0
    real, eps = _real_overrides()
    assert run_file(root / example, common + real, tmp_path / "real").exit_code == 0
    cols, labels, red = read_thermo(tmp_path / "reduced" / "thermo.csv")
    _, labels_r, rea = read_thermo(tmp_path / "real" / "thermo.csv")
    red, rea = np.array(red), np.array(rea)
    c = {name: k for k, name in enumerate(cols)}
    assert labels_r[c["T_kin"]] == "K" and labels_r[c["pressure"]] == "atm"
    u = UnitSystem("real")
    np.testing.assert_allclose(rea[:, c["T_kin"]] / EPS_K, red[:, c["T_kin"]], rtol=1e-9)
    p_star = u.to_internal(rea[:, c["pressure"]], "pressure") * SIGMA ** 3 / eps
    np.testing.assert_allclose(p_star, red[:, c["pressure"]], rtol=1e-8, atol=1e-10)
    np.testing.assert_allclose(rea[:, c["E_pot"]] / eps, red[:, c["E_pot"]], rtol=1e-9)
    a = read_checkpoint(tmp_path / "reduced" / "checkpoint.h5")
    b = read_checkpoint(tmp_path / "real" / "checkpoint.h5")
    assert b.units == "real"
    order_a, order_b = np.argsort(a.fields["tags"]), np.argsort(b.fields["tags"])
    np.testing.assert_allclose(b.fields["positions"][order_b] / SIGMA,
                               a.fields["positions"][order_a], rtol=1e-10, atol=1e-10)


_FACTORS = """
import sys
from dissipy.statelaws.bose_einstein import wavenumber_to_energy
from dissipy.units import UnitSystem
dims = sys.argv[2].split(",")
if sys.argv[1] == "busy":  # pint used for something else first, the dimensions shuffled
    import random
    wavenumber_to_energy(1234.5, "kJ/mol")
    UnitSystem("metal").factor("pressure")
    random.Random(1).shuffle(dims)
u = UnitSystem("real")
got = {d: u.factor(d) for d in dims}
got["wavenumber"] = float(wavenumber_to_energy(1000.0, "kcal/mol"))
print(repr(sorted(got.items())))
"""


def test_factors_do_not_depend_on_what_was_converted_before():
    """Every factor has the same bits whatever the process converted before and in whatever
    order it asks for them: a resumed run builds its objects in another order than a fresh
    start, and pint's own results depend in the last bit on its caches (a factor computed
    on pint's shared registry at first use made a resumed real-units run leave the
    uninterrupted one in the last bits)."""
    import subprocess
    import sys

    dims = ",".join(["velocity", "time", "mass/time", "temperature", "pressure",
                     "energy/time", "length/time^2", "mass/length^3", "1/time", "force",
                     "energy", "length", "mass", "momentum", "energy/length^3",
                     "1/length^3", "energy^2/time", "mass*energy/time", "length^2/time",
                     "energy/temperature"])
    out = [subprocess.run([sys.executable, "-c", _FACTORS, mode, dims], capture_output=True,
                          text=True, check=True).stdout for mode in ("plain", "busy")]
    assert out[0] == out[1] and "velocity" in out[0]


def test_a_real_units_run_extended_on_resume_continues_bit_for_bit(tmp_path):
    """A finished real-units run (the nitromethane example: Bose-Einstein law from
    wavenumbers, a piston, a reaction) extended with ``--resume --set run.steps=...`` in a
    fresh process gives the state of the uninterrupted run, bit for bit."""
    import subprocess
    import sys
    from pathlib import Path

    example = Path(__file__).resolve().parents[1] / "examples" / "nitromethane_detonation.toml"
    common = ["--set", "system.fill.equilibrate_steps=100", "--set", "output.profiles.every=0"]
    cmd = [sys.executable, "-m", "dissipy.cli.main", "run"]
    for args in ([str(example), "-o", str(tmp_path / "whole"), *common, "--set",
                  "run.steps=40"],
                 [str(example), "-o", str(tmp_path / "split"), *common, "--set",
                  "run.steps=20"],
                 ["--resume", str(tmp_path / "split"), "--set", "run.steps=40"]):
        p = subprocess.run(cmd + args, capture_output=True, text=True)
        assert p.returncode == 0, p.stderr[-2000:]
    a = read_checkpoint(tmp_path / "whole" / "checkpoint.h5")
    b = read_checkpoint(tmp_path / "split" / "checkpoint.h5")
    assert a.step == b.step == 40
    for name in ("positions", "velocities", "internal_energy", "progress"):
        assert np.array_equal(a.fields[name], b.fields[name]), name
