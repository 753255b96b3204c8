"""DPDE outputs: thermo columns and their units, eps_i and T_i in GSD and XYZ frames, and
checkpoints that continue every DPDE scheme bit for bit (internal energies, counters, E_0,
projection sums)."""

import gsd.hoomd
import numpy as np
import pytest

import dissipy as dp
from dissipy.config import build_simulation, load_text
from dissipy.units import UnitSystem
from dissipy.io.checkpoint import read_checkpoint, restore, write_checkpoint
from dissipy.io.gsd_writer import GSDWriter
from dissipy.io.thermo_csv import ThermoWriter, column_dimension, read_thermo
from dissipy.io.xyz import XYZWriter

DPDE = """
[system]
box = 4.0
types = ["A", "B"]
masses = { A = 1.0, B = 2.0 }
[system.fill]
method = "random"
n = 96
temperature = 1.0
internal_temperature = { A = 1.5, B = 0.8 }
[system.state_law.A]
law = "ideal"
heat_capacity = 10.0
[system.state_law.B]
law = "ideal"
heat_capacity = 4.0
[[pair.soft]]
types = ["*", "*"]
a = 25.0
[dynamics]
integrator = "dpde_metropolis"
timestep = 0.04
seed = 5
[[dynamics.thermostat]]
types = ["*", "*"]
sigma = 3.0
sigma_perp = 1.0
kappa = 1.0
[run]
steps = 10
"""

DPDE_COLUMNS = ("T_int", "T_int_mean", "E_int", "E_drift", "rejected", "negative_moves",
                "rejection_rate", "rejection_rate_mech", "rejection_rate_cond")


def _sim(*overrides):
    cfg = load_text(DPDE, overrides=list(overrides))
    return cfg, build_simulation(cfg)


def test_thermo_columns_have_units_and_counts_stay_integers(tmp_path):
    _, sim = _sim("dynamics.projection=true")
    sim.run(3)
    real = UnitSystem("real")
    w = ThermoWriter(tmp_path / "t.csv", real)
    w.write(sim.thermo())
    w.close()
    cols, labels, rows = read_thermo(tmp_path / "t.csv")
    for c in DPDE_COLUMNS + ("E_projection", "E_projection_sum"):
        assert c in cols, c
    label = dict(zip(cols, labels))
    assert label["T_int"] == label["T_int_mean"] == "K"
    assert label["E_int"] == label["E_projection"] == "kcal/mol"
    for c in ("E_drift", "rejected", "negative_moves", "rejection_rate"):
        assert label[c] == "1" and column_dimension(c) == "1"
    th = sim.thermo()
    row = dict(zip(cols, rows[0]))
    assert row["T_int"] == pytest.approx(th["T_int"] / real.factor("temperature"), rel=1e-14)
    assert row["E_drift"] == th["E_drift"]
    line = (tmp_path / "t.csv").read_text().splitlines()[-1].split(",")
    assert line[cols.index("rejected")] == str(th["rejected"])  # no "12.0"


def test_gsd_and_xyz_frames_carry_internal_energy_and_temperature(tmp_path):
    _, sim = _sim()
    g = GSDWriter(tmp_path / "t.gsd", UnitSystem())
    x = XYZWriter(tmp_path / "t.xyz", UnitSystem())
    for _ in range(3):
        g.write(sim)
        x.write(sim)
        sim.run(2)
    g.close()
    x.close()
    with gsd.hoomd.open(tmp_path / "t.gsd") as t:
        assert len(t) == 3
        for f in t:
            for key in ("particles/internal_energy", "particles/internal_temperature"):
                assert key in f.log and len(f.log[key]) == sim.state.n, key
        last = t[-1]
    # T_i = eps_i / C_v of the particle's type (ideal laws), in the frame's (tag) order
    eps = last.log["particles/internal_energy"]
    c_v = np.where(np.asarray(last.particles.typeid) == 0, 10.0, 4.0)
    np.testing.assert_allclose(last.log["particles/internal_temperature"], eps / c_v,
                               rtol=1e-14)
    assert np.array_equal(last.log["particles/tag"], np.sort(sim.state.tags))
    lines = (tmp_path / "t.xyz").read_text().splitlines()
    head = lines[1]
    assert "internal_energy:R:1:internal_temperature:R:1" in head
    names = head.split("Properties=")[1].split()[0].split(":")
    props = [(names[k], int(names[k + 2])) for k in range(0, len(names), 3)]
    start = sum(w for n, w in props[:[n for n, _ in props].index("internal_temperature")])
    first = lines[2].split()
    eps0, t0 = float(first[start - 1]), float(first[start])
    assert t0 == pytest.approx(eps0 / (10.0 if first[0] == "A" else 4.0), rel=1e-14)


def test_dpd_frames_have_no_internal_temperature(tmp_path, example_sim):
    _, sim = example_sim("groot_warren")
    g = GSDWriter(tmp_path / "t.gsd", UnitSystem())
    g.write(sim)
    g.close()
    with gsd.hoomd.open(tmp_path / "t.gsd") as t:
        assert "particles/internal_temperature" not in t[0].log


@pytest.mark.parametrize("integrator, projection", [
    ("dpde_shardlow", False), ("dpde_metropolis", True), ("dpde_ser", False),
    ("dpde_verlet", True)])
def test_n_plus_n_steps_equal_2n_steps_bit_for_bit(tmp_path, integrator, projection):
    # the state after build_simulation(cfg, state=ck.state()) + restore: as `dissipy run
    # --resume` does; the integrator's counters, E_0 and projection sums come back from
    # /integrator (the E_0 the resumed Simulation computes when it is built is replaced)
    n = 9
    over = (f"dynamics.integrator={integrator}", f"dynamics.projection={str(projection).lower()}",
            "dynamics.thermostat[0].sigma=4.5")
    _, full = _sim(*over)
    full.run(2 * n)
    cfg, first = _sim(*over)
    first.run(n)
    write_checkpoint(tmp_path / "c.h5", first, "", cfg.units)
    ck = read_checkpoint(tmp_path / "c.h5")
    assert set(ck.integrator_state) == {"counters", "energy_reference", "projection"}
    second = build_simulation(cfg, state=ck.state(), box=ck.box)
    restore(second, ck)
    assert second.integrator.energy_reference == first.integrator.energy_reference
    second.run(n)
    for field in ("positions", "velocities", "forces", "internal_energy", "tags", "image"):
        assert np.array_equal(getattr(second.state, field), getattr(full.state, field)), field
    if integrator == "dpde_verlet":
        assert np.array_equal(second.state.internal_energy_rate, full.state.internal_energy_rate)
    assert np.array_equal(second.integrator.counters, full.integrator.counters)
    a, b = second.thermo(), full.thermo()
    for key in DPDE_COLUMNS + (("E_projection", "E_projection_sum") if projection else ()):
        assert a[key] == b[key] or (np.isnan(a[key]) and np.isnan(b[key])), key


def test_restore_refuses_a_checkpoint_without_the_dpde_state(tmp_path, example_sim):
    cfg, dpd = example_sim("groot_warren")
    write_checkpoint(tmp_path / "dpd.h5", dpd, "", "reduced")
    ck = read_checkpoint(tmp_path / "dpd.h5")
    _, sim = _sim()
    ck.type_names = sim.state.type_names
    with pytest.raises(dp.InputError, match="no internal energies"):
        restore(sim, ck)
    write_checkpoint(tmp_path / "dpde.h5", sim, "", "reduced")
    ck = read_checkpoint(tmp_path / "dpde.h5")
    ck.integrator_state = {}
    with pytest.raises(dp.InputError, match="cannot continue exactly"):
        restore(sim, ck)
