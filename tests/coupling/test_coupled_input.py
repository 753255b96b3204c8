"""Adaptive resolution through ``dissipy.Simulation`` and input files: the registered
``coupled_verlet`` integrator gives the bits of the standalone :class:`CoupledVerlet`, an
input file runs and writes its thermo and trajectory, an interrupted and resumed run equals
the uninterrupted one bit for bit, and bad ``[coupling]`` inputs are refused with the key,
the value and what is valid before anything is written."""

from pathlib import Path

import gsd.hoomd
import numpy as np
import pytest

import dissipy as dp
from dissipy import runner
from dissipy.config import ConfigError, build_simulation, load_file, load_text
from dissipy.coupling import (CoupledVerlet, CoupledVerletIntegrator, ResolutionWeight,
                              ThermodynamicForce, mean_field_eos, mean_field_model)
from dissipy.dynamics import INTEGRATORS
from dissipy.forces.thermostat import DPDThermostat
from dissipy.io.checkpoint import read_checkpoint
from dissipy.io.thermo_csv import read_thermo
from dissipy.state.builders import state_from_arrays

ROOT = Path(__file__).resolve().parents[2]
EXAMPLE = ROOT / "examples" / "coupled_equilibrium.toml"
A, RC, C, H = 25.0, 1.0, 50.0, 1.4
L = (8.0, 4.0, 4.0)
# a short run of the example (no relaxation, writers every 10 steps)
SHORT = ["run.steps=30", "system.fill.equilibrate_steps=0", "output.thermo.every=10",
         "output.trajectory.every=10", "output.checkpoint.every=10"]


def _model(weight=None):
    return mean_field_model(weight or ResolutionWeight(4.0, 1.0, 2.5), A, RC, C, H)


def _state():
    rng = np.random.default_rng(12)
    n = int(3 * np.prod(L))
    return state_from_arrays(rng.uniform(0, 1, (n, 3)) * np.array(L),
                             velocities=rng.normal(0, 1, (n, 3)), masses=1.0,
                             internal_energy=np.full(n, C))


def _thermostat():
    th = DPDThermostat(kT=1.0)
    th.params.default = {"gamma": 4.5, "r_cut": 1.0}
    return th


# ------------------------------------------------------------------ the same bits
@pytest.mark.parametrize("kind", ["fluctuation_dissipation", "dpd_thermostat", "nve_thf"])
def test_simulation_run_gives_the_bits_of_the_standalone_step(kind):
    """50 steps (a dozen list rebuilds, particles crossing the buffers) of the standalone
    object and of ``Simulation.run`` with the registered integrator, from the same state:
    every array equal bit for bit, with the coupled sweep, with a DPD thermostat, and with a
    (non-zero) thermodynamic force without noise."""
    weight = ResolutionWeight(4.0, 1.0, 2.5)
    kw = {"fluctuation_dissipation": {"dpde_sigma": 3.0, "sdpd_viscosity": {"eta": 1.0}},
          "dpd_thermostat": {"thermostat": _thermostat()}, "nve_thf": {}}[kind]

    def thf():
        if kind != "nve_thf":
            return None
        f = ThermodynamicForce(weight, nodes=4)
        f.set_values([0.0, 0.4, -0.3, 0.2, 0.0])
        return f

    box = dp.Box(list(L))
    s1, s2 = _state(), _state()
    alone = CoupledVerlet(_model(weight), 0.01, seed=5, skin=0.3, thermodynamic_force=thf(),
                          **kw)
    alone.attach(s1, box, temperature=1.0)
    alone.step(50)
    integ = INTEGRATORS["coupled_verlet"](0.01, _model(weight), temperature=1.0,
                                          thermodynamic_force=thf(), **kw)
    assert isinstance(integ, CoupledVerletIntegrator)
    sim = dp.Simulation(s2, box, integrator=integ, seed=5, skin=0.3)
    sim.run(50)
    assert sim.nlist.builds == alone.nlist.builds > 5
    for name in ("positions", "velocities", "internal_energy", "forces", "density", "tags",
                 "image", "resolution_weight"):
        assert np.array_equal(getattr(s1, name), getattr(sim.state, name)), name
    assert np.array_equal(alone.counts, integ.engine.counts)
    th = sim.thermo()
    e = alone.energies()
    assert th["E_total"] == e["total"] and th["E_internal"] == e["internal"]
    assert th["E_pot"] == e["potential"] + e["thermodynamic"]
    assert th["n_dpde"] == int(np.sum(alone.w == 1.0)) > 0
    assert th["n_sdpd"] == int(np.sum(alone.w == 0.0)) > 0


def test_the_integrator_refuses_what_it_does_not_couple():
    s, box = _state(), dp.Box(list(L))
    soft = dp.forces.pair_style("soft")(types=["A"])
    soft.params[("A", "A")] = {"a": 25.0}
    with pytest.raises(dp.InputError, match="no other pair forces"):
        dp.Simulation(s, box, forces=[soft], integrator=CoupledVerletIntegrator(0.01, _model()))


# ------------------------------------------------------------------ input files
def test_the_example_input_runs_and_writes_thermo_and_trajectory(tmp_path):
    result = runner.run_file(EXAMPLE, SHORT, tmp_path)
    assert result.exit_code == 0, result.message
    names, _, rows = read_thermo(tmp_path / "thermo.csv")
    rows = np.array(rows)
    col = {n: k for k, n in enumerate(names)}
    assert list(rows[:, col["step"]]) == [0, 10, 20, 30]
    for key in ("T_kin", "T_int", "T_int_dpde", "T_int_sdpd", "pressure", "E_total",
                "E_drift", "n_dpde", "n_sdpd", "p_x"):
        assert np.all(np.isfinite(rows[:, col[key]])), key
    # energy conserving to the Verlet error; momentum to round-off; temperatures near 1
    assert np.abs(rows[:, col["E_drift"]]).max() < 1e-4
    assert np.abs(rows[:, col["p_x"]]).max() < 1e-10
    assert np.all(np.abs(rows[:, col["T_int"]] - 1.0) < 0.05)
    assert np.all(rows[:, col["n_dpde"]] > 100) and np.all(rows[:, col["n_sdpd"]] > 300)
    with gsd.hoomd.open(tmp_path / "trajectory.gsd") as t:
        assert [int(f.configuration.step) for f in t] == [0, 10, 20, 30]
        last = t[-1]
        w = last.log["particles/resolution_weight"]
        assert w.min() == 0.0 and w.max() == 1.0
        assert np.all(last.log["particles/internal_energy"] > 0.0)
        assert np.all(last.log["particles/density"] > 0.0)


def test_the_input_builds_the_objects_a_python_user_would():
    cfg = load_file(EXAMPLE, ["system.fill.equilibrate_steps=0"])
    sim = build_simulation(cfg)
    integ = sim.integrator
    assert isinstance(integ, CoupledVerletIntegrator)
    m = integ.model
    assert (m.a, m.r_cut, m.heat_capacity, m.sdpd.h) == (25.0, 1.0, 50.0, 1.6)
    assert m.weight.to_dict() == {"centre": 8.0, "dpde_width": 4.0, "buffer_width": 2.0,
                                  "axis": 0}
    assert integ.engine.dpde_sigma == 3.0 and integ.engine.eta == 1.0
    ref = mean_field_eos(25.0, 1.0, 50.0, "lucy", 1.6, alpha=0.101)
    assert m.sdpd.eos["A"].to_dict() == ref.to_dict()
    assert sim.seed == 3 and integ.stochastic


def test_an_interrupted_coupled_run_resumes_bit_for_bit(tmp_path, interrupted_and_resumed):
    interrupted_and_resumed(EXAMPLE, SHORT, tmp_path, 13, 30)
    a = read_checkpoint(tmp_path / "ref" / "checkpoint.h5")
    b = read_checkpoint(tmp_path / "run" / "checkpoint.h5")
    assert a.step == b.step == 30
    assert {"internal_energy", "density"} <= set(a.fields)
    assert "resolution_weight" not in a.fields      # a function of the positions
    for name in a.fields:
        assert np.array_equal(a.fields[name], b.fields[name]), name
    for name in a.integrator_state:
        assert np.array_equal(a.integrator_state[name], b.integrator_state[name],
                              equal_nan=True), name
    ref_rows = read_thermo(tmp_path / "ref" / "thermo.csv")[2]
    rows = [row for row in read_thermo(tmp_path / "run" / "thermo.csv")[2] if row[0] != 13]
    np.testing.assert_array_equal(np.array(rows), np.array(ref_rows))


# ------------------------------------------------------------------ bad inputs
def _bad(tmp_path, overrides):
    with pytest.raises(ConfigError) as info:
        runner.run_file(EXAMPLE, overrides, tmp_path / "out")
    assert not (tmp_path / "out").exists()           # refused before anything is written
    return str(info.value)


def test_a_slab_wider_than_the_box_is_refused_naming_the_key(tmp_path):
    msg = _bad(tmp_path, ["coupling.buffer_width=7.0"])
    assert "coupling.buffer_width = 7.0" in msg and "smaller than the box length 16" in msg


def test_an_unknown_axis_and_a_negative_half_width_are_refused(tmp_path):
    msg = _bad(tmp_path, ['coupling.axis="w"', "coupling.half_width=-1.0"])
    assert "coupling.axis" in msg and "'x', 'y' or 'z'" in msg
    assert "coupling.half_width" in msg and "-1.0" in msg


def test_a_thermostat_with_the_coupled_sweep_and_a_missing_section_are_refused(tmp_path):
    msg = _bad(tmp_path, ['dynamics.thermostat=[{types = ["A", "A"], gamma = 4.5}]',
                          "dynamics.temperature=1.0"])
    assert "dynamics.thermostat" in msg and "not both" in msg
    text = EXAMPLE.read_text().replace("[coupling]", "[unused]")
    with pytest.raises(ConfigError) as info:
        load_text(text, "coupled.toml", base_dir=str(ROOT / "examples"))
    assert "unused" in str(info.value)


def test_coupling_keys_and_the_mean_field_law_are_refused_elsewhere():
    text = (EXAMPLE.read_text().replace('"coupled_verlet"', '"velocity_verlet"')
            .replace("dpde_sigma = 3.0", ""))
    with pytest.raises(ConfigError) as info:
        load_text(text, "dpd.toml", base_dir=str(ROOT / "examples"))
    msg = str(info.value)
    assert "coupling: is used only by adaptive-resolution DPDE/SDPD" in msg
    assert "'coupled_verlet'" in msg
    assert "sdpd.eos.A.kind = 'mean_field'" in msg


def test_a_missing_thermodynamic_force_table_is_refused(tmp_path):
    msg = _bad(tmp_path, ['coupling.thermodynamic_force="nowhere.json"'])
    assert "coupling.thermodynamic_force = 'nowhere.json'" in msg and "no such file" in msg


def test_a_thermodynamic_force_table_is_read_and_a_foreign_one_refused(tmp_path):
    weight = ResolutionWeight(8.0, 4.0, 2.0)         # the example's slab
    thf = ThermodynamicForce(weight, nodes=4)
    thf.set_values([0.0, 0.3, -0.2, 0.1, 0.0])
    thf.save(tmp_path / "thf.json")
    cfg = load_file(EXAMPLE, ["system.fill.equilibrate_steps=0",
                              f'coupling.thermodynamic_force="{tmp_path / "thf.json"}"'])
    sim = build_simulation(cfg)
    got = sim.integrator.engine.thermodynamic_force
    assert np.array_equal(got.values, thf.values) and got.nodes == 4
    assert sim.integrator.engine.thermodynamic_energy != 0.0
    other = ThermodynamicForce(ResolutionWeight(8.0, 4.0, 1.5), nodes=4)
    other.save(tmp_path / "other.json")
    cfg = load_file(EXAMPLE, [f'coupling.thermodynamic_force="{tmp_path / "other.json"}"'])
    with pytest.raises(ConfigError) as info:
        build_simulation(cfg)
    assert "coupling.thermodynamic_force" in str(info.value)
    assert "not {'centre': 8.0" in str(info.value)
