"""Thermo CSV, GSD and extended-XYZ writers, and reading initial states back from files."""

import gsd.hoomd
import numpy as np
import pytest

from dissipy.config import load_text
from dissipy.config.build import build_state
from dissipy.units import UnitSystem
from dissipy.io.gsd_writer import GSDWriter
from dissipy.io.checkpoint import read_checkpoint_state
from dissipy.state.readers import read_gsd_state
from dissipy.io.checkpoint import write_checkpoint
from dissipy.io.thermo_csv import ThermoWriter, column_dimension, read_thermo, truncate_after
from dissipy.io.xyz import XYZWriter, frame_steps
from dissipy.io.xyz import truncate_after as xyz_truncate


def test_thermo_csv_has_units_flushes_rows_and_truncates(tmp_path, example_sim):
    _, sim = example_sim("groot_warren")
    w = ThermoWriter(tmp_path / "t.csv", UnitSystem("real"))
    for _ in range(3):
        w.write(sim.thermo())
        sim.run(2)
    # readable while the writer is still open (rows are flushed)
    cols, labels, rows = read_thermo(tmp_path / "t.csv")
    w.close()
    assert cols[:4] == ["step", "time", "T_kin", "T_conf"]
    assert labels[1] == "fs" and labels[2] == "K" and labels[cols.index("pressure")] == "atm"
    assert [r[0] for r in rows] == [0, 2, 4]
    assert "units = real" in (tmp_path / "t.csv").read_text().splitlines()[0]
    truncate_after(tmp_path / "t.csv", 2)
    assert [r[0] for r in read_thermo(tmp_path / "t.csv")[2]] == [0, 2]


def test_column_dimensions_follow_the_naming_rules():
    assert column_dimension("T_int") == "temperature" and column_dimension("E_int") == "energy"
    assert column_dimension("P_xy") == "pressure" and column_dimension("p_x") == "momentum"


def test_the_mean_kernel_density_is_written_as_a_mass_density(tmp_path):
    """``rho_mean`` (SDPD, adaptive resolution) is the mean of ``sum_j m_j W``: in real units
    g/cm^3, converted with the mass-density factor, not as a number density."""
    assert column_dimension("rho_mean") == "mass/length^3"
    real = UnitSystem("real")
    w = ThermoWriter(tmp_path / "t.csv", real)
    w.write({"step": 0, "rho_mean": 0.5})
    w.close()
    cols, labels, rows = read_thermo(tmp_path / "t.csv")
    assert dict(zip(cols, labels))["rho_mean"] == "g/cm^3"
    # 1 g/mol per cubic angstrom = 1.66054 g/cm^3 (1 / Avogadro's number * 1e24)
    assert rows[0][cols.index("rho_mean")] == pytest.approx(0.5 * 1.66053907, rel=1e-6)


def test_gsd_frames_carry_every_field_in_tag_order(tmp_path, example_sim):
    _, sim = example_sim("groot_warren")
    sim.state.internal_energy = np.linspace(1.0, 2.0, sim.state.n)  # a per-particle field
    w = GSDWriter(tmp_path / "t.gsd", UnitSystem())
    w.write(sim)
    sim.run(5)
    w.write(sim)
    w.close()
    with gsd.hoomd.open(tmp_path / "t.gsd") as t:
        assert len(t) == 2
        f = t[1]
        assert f.configuration.step == 5 and f.particles.N == sim.state.n
        for key in ("particles/tag", "particles/force", "particles/internal_energy"):
            assert key in f.log and len(f.log[key]) == sim.state.n, key
        assert "particles/internal_energy" in t[0].log
        assert np.array_equal(f.log["particles/tag"], np.sort(sim.state.tags))
        half = 0.5 * np.array(f.configuration.box[:3])
        assert np.all(np.abs(f.particles.position) <= half + 1e-6)
        assert b"reduced" in bytes(f.log["dissipy/units"])


def test_read_units_decodes_the_unit_system_of_a_frame(tmp_path, example_sim):
    from dissipy.errors import InputError
    from dissipy.io import read_units
    _, sim = example_sim("groot_warren")
    w = GSDWriter(tmp_path / "t.gsd", UnitSystem("real"))
    w.write(sim)
    w.close()
    assert read_units(tmp_path / "t.gsd") == read_units(tmp_path / "t.gsd", frame=-1) == \
        UnitSystem("real").describe()
    assert read_units(tmp_path / "t.gsd")["pressure"] == "atm"
    with gsd.hoomd.open(tmp_path / "other.gsd", "w") as t:  # not written by dissipy
        f = gsd.hoomd.Frame()
        f.particles.N = 1
        f.particles.position = [[0.0, 0.0, 0.0]]
        t.append(f)
    assert read_units(tmp_path / "other.gsd") is None
    with pytest.raises(InputError, match="frame = 3: the file has 1 frames"):
        read_units(tmp_path / "t.gsd", frame=3)


def test_gsd_and_checkpoint_files_fill_a_new_run(tmp_path, example_sim):
    cfg, sim = example_sim("groot_warren")
    sim.run(5)
    w = GSDWriter(tmp_path / "t.gsd", UnitSystem())
    w.write(sim)
    w.close()
    write_checkpoint(tmp_path / "c.h5", sim, "", "reduced")
    order = np.argsort(sim.state.tags)
    state, box = read_gsd_state(tmp_path / "t.gsd", -1, ["A"], UnitSystem())
    wrapped = sim.state.positions[order]
    assert np.allclose(state.positions, wrapped, atol=1e-5)
    assert np.array_equal(state.tags, np.sort(sim.state.tags)) and box.lengths == sim.box.lengths
    state2, box2 = read_checkpoint_state(tmp_path / "c.h5", ["A"], UnitSystem())
    assert np.array_equal(state2.positions, sim.state.positions) and box2 == sim.box
    text = (tmp_path / "in.toml")
    text.write_text("")
    cfg = load_text(f"""
[system]
types = ["A"]
fill = {{ method = "file", path = "{tmp_path / 't.gsd'}" }}
[[pair.soft]]
types = ["A", "A"]
a = 25.0
[dynamics]
integrator = "velocity_verlet"
timestep = 0.01
[run]
steps = 1
""")
    state3, _ = build_state(cfg, UnitSystem())
    assert state3.n == sim.state.n
    with pytest.raises(Exception, match="not in system.types"):
        read_gsd_state(tmp_path / "t.gsd", -1, ["B"], UnitSystem())


def test_extended_xyz_frames_and_truncation(tmp_path, example_sim):
    _, sim = example_sim("langevin_lj")
    w = XYZWriter(tmp_path / "t.xyz", UnitSystem())
    for _ in range(3):
        w.write(sim)
        sim.run(2)
    w.close()
    lines = (tmp_path / "t.xyz").read_text().splitlines()
    assert int(lines[0]) == sim.state.n
    assert 'pbc="T T T"' in lines[1] and "Properties=species:S:1:pos:R:3:velo:R:3" in lines[1]
    assert len(lines[2].split()) == 1 + 3 + 3 + 1 + 1 + 3 + 3
    assert [s for _, _, s in frame_steps(tmp_path / "t.xyz")] == [0, 2, 4]
    with open(tmp_path / "t.xyz", "a") as f:
        f.write(f"{sim.state.n}\nStep=6\nA 0 0")  # a torn frame
    xyz_truncate(tmp_path / "t.xyz", 2)
    assert [s for _, _, s in frame_steps(tmp_path / "t.xyz")] == [0, 2]
