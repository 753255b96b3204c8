"""DPDE from input files: state laws, DPDE pair tables, internal temperatures, units, errors.

The file builds the objects a Python user would (``StateLaws``, ``DPDEThermostat``, the
``dpde_*`` integrators, ``set_internal_temperature``); bad inputs are reported with the key
that holds the problem. Every test builds small systems (<= 100 particles) and runs at most
a few steps.
"""

import numpy as np
import pytest

import dissipy as dp
from dissipy.config import ConfigError, build_simulation, load_text
from dissipy.config.build import SEED_INTERNAL, build_state, derived_seed
from dissipy.config.loader import dumps_resolved, resolved_data
from dissipy.config.schema import DPDEThermostatPair
from dissipy.forces import declare
from dissipy.units import UnitSystem
from dissipy.statelaws import BoseEinsteinLaw, IdealLaw, StateLaws

DPDE = """
[system]
box = 4.0
types = ["A"]
[system.fill]
method = "random"
n = 96
temperature = 1.0
internal_temperature = 2.0
[system.state_law.A]
law = "ideal"
heat_capacity = 10.0
[[pair.soft]]
types = ["*", "*"]
a = 25.0
[dynamics]
integrator = "dpde_metropolis"
timestep = 0.04
seed = 11
[[dynamics.thermostat]]
types = ["*", "*"]
sigma = 3.0
kappa = 1.0
[run]
steps = 4
"""

DPDE_REAL = """
units = "real"
[system]
box = 12.0
types = ["A"]
masses = { A = 100.0 }
[system.fill]
method = "random"
n = 60
temperature = 300.0
internal_temperature = 600.0
internal_distribution = "equal"
[system.state_law.A]
law = "ideal"
heat_capacity = 10.0
[[pair.soft]]
types = ["A", "A"]
a = 2.0
r_cut = 4.0
[dynamics]
integrator = "dpde_shardlow"
timestep = 5.0
seed = 2
[[dynamics.thermostat]]
types = ["A", "A"]
sigma = 0.5
kappa = 0.01
r_cut = 4.0
[neighbor]
skin = 1.0
[run]
steps = 2
"""


def _problems(text, overrides=(), build=True):
    """``{path: message}`` of the ConfigError the input raises (loading, then building)."""
    with pytest.raises(ConfigError) as info:
        cfg = load_text(text, "in.toml", overrides)
        if build:
            build_simulation(cfg)
    err = info.value
    text = str(err)
    assert len(text.splitlines()) <= 25 and "Traceback" not in text
    return {p.path: str(p) for p in err.problems}


# ------------------------------------------------------------------------------ valid input
@pytest.mark.parametrize("integrator", ["dpde_shardlow", "dpde_metropolis", "dpde_ser",
                                        "dpde_verlet"])
def test_every_dpde_integrator_builds_what_the_python_api_builds(integrator):
    cfg = load_text(DPDE, overrides=[f"dynamics.integrator={integrator}",
                                     "dynamics.projection=true"])
    sim = build_simulation(cfg)
    box = dp.Box.cubic(4.0)
    state = dp.random_state(box, n=96, types=["A"], masses=[1.0], temperature=1.0, seed=11)
    laws = StateLaws({"A": IdealLaw(10.0)})
    dp.set_internal_temperature(state, laws, 2.0, seed=derived_seed(11, SEED_INTERNAL))
    soft = dp.forces.SoftRepulsion(types=["A"])
    soft.params[("A", "A")] = dict(a=25.0)
    th = dp.forces.DPDEThermostat(types=["A"])
    th.params[("A", "A")] = dict(sigma=3.0, kappa=1.0)
    cls = dp.dynamics.INTEGRATORS[integrator]
    api = dp.Simulation(state, box, forces=[soft], seed=11, skin=0.4,
                        integrator=cls(0.04, th, laws, projection=True))
    assert type(sim.integrator) is cls
    assert sim.integrator.to_dict() == api.integrator.to_dict()
    sim.run(3)
    api.run(3)
    for field in ("positions", "velocities", "internal_energy"):
        assert np.array_equal(getattr(sim.state, field), getattr(api.state, field)), field


def test_dpde_pair_keys_are_those_of_the_api():
    th = dp.forces.DPDEThermostat()
    keys = set(DPDEThermostatPair.model_fields) - {"types"}
    assert keys == set(th.params._spec) == set(declare.kinds(th.PARAMS))


def test_resolved_dpde_input_round_trips():
    extra = ['system.state_law.A={law = "tabulated", temperature = [0.5, 1, 2, 4], '
             'energy = [5, 10, 20, 40]}', 'system.fill.internal_temperature={A = 2.0}']
    cfg = load_text(DPDE, overrides=extra)
    text = dumps_resolved(cfg)
    assert "[system.state_law.A]" in text and 'law = "tabulated"' in text
    again = load_text(text, "echo")
    assert resolved_data(again) == resolved_data(cfg)


def test_two_temperature_start_and_internal_distributions():
    two = ['system.types=["A", "B"]', 'system.state_law.B={law = "ideal", heat_capacity = 3}',
           "system.fill.internal_temperature={A = 2.0, B = 0.5}"]
    cfg = load_text(DPDE, overrides=two + ["system.fill.internal_distribution=equal"])
    state, _ = build_state(cfg, UnitSystem())
    a, b = state.typeid == 0, state.typeid == 1
    assert a.any() and b.any()
    np.testing.assert_allclose(state.internal_energy[a], 20.0, rtol=1e-15)
    np.testing.assert_allclose(state.internal_energy[b], 1.5, rtol=1e-15)
    # canonical (default): Gamma(C + 1, T) draws, independent of the velocity draws
    cfg = load_text(DPDE, overrides=two)
    eps = build_state(cfg, UnitSystem())[0].internal_energy
    assert len(np.unique(eps)) == state.n and np.all(eps > 0)
    # default internal temperature: the external start temperature (one-temperature start)
    cfg = load_text(DPDE.replace("internal_temperature = 2.0", ""),
                    overrides=["system.fill.internal_distribution=equal"])
    np.testing.assert_allclose(build_state(cfg, UnitSystem())[0].internal_energy, 10.0)


def test_equilibrate_steps_relax_the_positions_then_redraw_velocities():
    base = ["system.fill.internal_distribution=equal", "system.fill.n=200"]
    raw = build_simulation(load_text(DPDE, overrides=base))
    eq = base + ["system.fill.equilibrate_steps=60"]
    relaxed = build_simulation(load_text(DPDE, overrides=eq))
    again = build_simulation(load_text(DPDE, overrides=eq))
    # random overlapping positions: U/N ~ 7.9 at density 3.1; relaxed at T = 1: ~ 4.6
    assert relaxed.potential_energy < 0.75 * raw.potential_energy
    assert np.array_equal(relaxed.state.positions, again.state.positions)
    t = relaxed.thermo()["T_kin"]
    assert 0.8 < t < 1.2                           # a fresh Maxwell-Boltzmann draw at T = 1
    assert np.allclose(relaxed.state.total_momentum(), 0.0, atol=1e-10)
    assert np.array_equal(np.sort(relaxed.state.tags), np.arange(200))
    assert not relaxed.state.image.any()
    np.testing.assert_allclose(relaxed.state.internal_energy, 20.0)


def test_real_units_convert_sigma_kappa_temperatures_and_wavenumbers():
    units = UnitSystem("real")
    sim = build_simulation(load_text(DPDE_REAL))
    k_b = units.factor("temperature")              # kcal/mol per K
    assert k_b == pytest.approx(0.0019872, rel=1e-4)
    np.testing.assert_allclose(sim.state.internal_energy, 10.0 * 600.0 * k_b, rtol=1e-14)
    p = sim.integrator.thermostat.params[("A", "A")]
    assert p["sigma"] == pytest.approx(0.5 * np.sqrt(units.factor("mass*energy/time")),
                                       rel=1e-14)
    assert p["kappa"] == pytest.approx(0.01 * units.factor("energy^2/time"), rel=1e-14)
    assert sim.integrator.timestep == pytest.approx(5.0 * units.factor("time"))
    # sigma^2 = 2 gamma k_B T: sigma converts as the square root of a friction times an energy
    assert units.factor("mass*energy/time") == pytest.approx(units.factor("mass/time"))
    sim.run(2)
    assert sim.thermo()["T_int"] > 0
    # Bose-Einstein modes from wavenumbers [cm^-1]: E = h c nu per mole, in kcal/mol
    be = ['system.state_law.A={law = "bose_einstein", wavenumbers = [1000.0, 1600.0], '
          "rotational_dof = 3.0}"]
    law = build_simulation(load_text(DPDE_REAL, overrides=be)).integrator.laws.laws["A"]
    ref = BoseEinsteinLaw.from_wavenumbers([1000.0, 1600.0], "kcal/mol", rotational_dof=3.0)
    np.testing.assert_allclose(law.mode_energies, [2.85914, 4.574624], rtol=1e-5)
    np.testing.assert_array_equal(law.mode_energies, ref.mode_energies)
    assert law.to_dict()["wavenumbers_cm"] == [1000.0, 1600.0]
    metal = build_simulation(load_text(DPDE_REAL, overrides=be + ['units="metal"']))
    assert metal.integrator.laws.laws["A"].mode_energies[0] == pytest.approx(0.123984,
                                                                            rel=1e-5)


def test_tabulated_law_from_arrays_and_from_a_file(tmp_path):
    t = [0.5, 1.0, 2.0, 4.0]
    e = [5.0, 10.0, 20.0, 40.0]
    (tmp_path / "eos.txt").write_text("# T eps\n" + "".join(f"{a} {b}\n" for a, b in zip(t, e)))
    arrays = f'system.state_law.A={{law = "tabulated", temperature = {t}, energy = {e}}}'
    in_file = 'system.state_law.A={law = "tabulated", file = "eos.txt"}'
    equal = "system.fill.internal_distribution=equal"
    law_a = build_simulation(load_text(DPDE, overrides=[arrays, equal])).integrator.laws.laws["A"]
    cfg = load_text(DPDE, overrides=[in_file, equal], base_dir=str(tmp_path))
    assert cfg.system.state_law["A"].file == str(tmp_path / "eos.txt")  # made absolute
    law_f = build_simulation(cfg).integrator.laws.laws["A"]
    assert law_f.to_dict()["temperature"] == law_a.to_dict()["temperature"] == t
    # the canonical start samples a tabulated law inside its table
    eps = build_simulation(load_text(DPDE, overrides=[arrays])).state.internal_energy
    assert np.all((eps >= 5.0) & (eps <= 40.0)) and len(np.unique(eps)) == eps.size
    # in real units the file's T column is in K and is converted (eps: kcal/mol, as is)
    real = load_text(DPDE_REAL, overrides=[in_file.replace("eos.txt", "eos_real.txt"),
                                           "system.fill.internal_temperature=100.0"],
                     base_dir=str(tmp_path), check_files=False)
    (tmp_path / "eos_real.txt").write_text("".join(f"{100 * a} {b}\n" for a, b in zip(t, e)))
    law_r = build_simulation(real).integrator.laws.laws["A"]
    k_b = UnitSystem("real").factor("temperature")
    np.testing.assert_allclose(law_r.temperature_range, (50 * k_b, 400 * k_b), rtol=1e-14)


def test_non_ideal_laws_are_tabulated_unless_asked_otherwise():
    """``evaluation``: "auto" (default) and "table" give a GriddedLaw of the exact law,
    "exact" the law itself; "auto" keeps a law that has no table in ln eps (eps_0 <= 0)."""
    be = 'system.state_law.A={law = "bose_einstein", mode_energies = [1.0, 3.0], ' \
         'rotational_dof = 2.0'
    laws = {}
    for evaluation in ("auto", "table", "exact"):
        cfg = load_text(DPDE, overrides=[be + f', evaluation = "{evaluation}", '
                                          'table_accuracy = 1e-8}'])
        laws[evaluation] = build_simulation(cfg).integrator.laws.laws["A"]
    assert isinstance(laws["auto"], dp.statelaws.GriddedLaw)
    assert laws["table"].to_dict() == laws["auto"].to_dict()
    assert laws["auto"].to_dict()["table_accuracy"] == 1e-8
    assert isinstance(laws["exact"], BoseEinsteinLaw)
    eps = np.array([0.5, 2.0, 7.0])
    np.testing.assert_allclose(laws["auto"].temperature(eps), laws["exact"].temperature(eps),
                               rtol=1e-8)
    from_zero = ('system.state_law.A={law = "tabulated", temperature = [0.5, 1.0, 4.0], '
                 'energy = [0.0, 10.0, 40.0]}')
    law = build_simulation(load_text(DPDE, overrides=[from_zero])).integrator.laws.laws["A"]
    assert type(law).__name__ == "TabulatedLaw"


# ------------------------------------------------------------------------------- bad input
BAD = [
    ("table accuracy too fine", ["system.state_law.A={law = 'bose_einstein', "
                                 "mode_energies = [1.0], table_accuracy = 1e-14}"],
     "system.state_law.A.table_accuracy", "1e-11"),
    ("unknown evaluation", ["system.state_law.A={law = 'bose_einstein', "
                            "mode_energies = [1.0], evaluation = 'fast'}"],
     "system.state_law.A.evaluation", "should be 'auto', 'table' or 'exact'"),
    ("table of a law from eps = 0",
     ['system.state_law.A={law = "tabulated", temperature = [0.5, 1.0, 4.0], '
      'energy = [0.0, 10.0, 40.0], evaluation = "table"}'],
     "system.state_law.A", "not a bounded range of positive values"),
    # (what, overrides, key, text in the message)
    ("missing state law for a type", ['system.types=["A", "B"]'], "system.state_law.B",
     "missing: DPDE needs a state law for every particle type"),
    ("state law of an unknown type", ['system.state_law.C={law = "ideal", heat_capacity = 1}'],
     "system.state_law.C", "unknown particle type"),
    ("no state law at all", ["system.state_law={}"], "system.state_law", "needs a state law"),
    ("negative heat capacity", ["system.state_law.A.heat_capacity=-1.0"],
     "system.state_law.A.heat_capacity", "must be > 0"),
    ("unknown law", ["system.state_law.A.law=van_der_waals"], "system.state_law.A.law",
     "must be one of 'ideal', 'tabulated', 'bose_einstein'"),
    ("missing law", ["system.state_law.A={heat_capacity = 1.0}"], "system.state_law.A.law",
     "missing (required)"),
    ("key of another law", ["system.state_law.A.mode_energies=[1.0]"],
     "system.state_law.A.mode_energies", "valid keys here: law, heat_capacity"),
    ("negative sigma", ["dynamics.thermostat[0].sigma=-3.0"], "dynamics.thermostat[0].sigma",
     "must be >= 0"),
    ("negative kappa", ["dynamics.thermostat[0].kappa=-1.0"], "dynamics.thermostat[0].kappa",
     "must be >= 0"),
    ("gamma in a DPDE table", ["dynamics.thermostat[0].gamma=4.5"],
     "dynamics.thermostat[0].gamma", "valid keys here: types, sigma, sigma_perp, kappa"),
    ("missing sigma", ["dynamics.thermostat[0]={types = ['A', 'A'], kappa = 1.0}"],
     "dynamics.thermostat[0].sigma", "missing (required)"),
    ("no DPDE table", ["dynamics.thermostat=[]"], "dynamics.thermostat", "at least 1"),
    ("wavenumbers in reduced units",
     ['system.state_law.A={law = "bose_einstein", wavenumbers = [1000.0]}'],
     "system.state_law.A.wavenumbers", "give mode_energies"),
    ("both mode energies and wavenumbers",
     ['system.state_law.A={law = "bose_einstein", wavenumbers = [1.0], mode_energies = [1.0]}'],
     "system.state_law.A", "exactly one of mode_energies"),
    ("tabulated without a table", ['system.state_law.A={law = "tabulated"}'],
     "system.state_law.A", "temperature and energy"),
    ("tabulated table of two lengths",
     ['system.state_law.A={law = "tabulated", temperature = [1, 2, 3], energy = [1, 2]}'],
     "system.state_law.A.energy", "has 2 values"),
    ("tabulated energy not increasing",
     ['system.state_law.A={law = "tabulated", temperature = [1, 2, 3], energy = [1, 3, 2]}'],
     "system.state_law.A", "strictly increasing"),
    ("tabulated file missing", ['system.state_law.A={law = "tabulated", file = "nope.txt"}'],
     "system.state_law.A.file", "no such file"),
    ("negative internal temperature", ["system.fill.internal_temperature=-2.0"],
     "system.fill.internal_temperature", "must be > 0"),
    ("internal temperature of an unknown type", ["system.fill.internal_temperature={B = 2.0}"],
     "system.fill.internal_temperature.B", "unknown particle type"),
    ("internal temperature outside a table",
     ['system.state_law.A={law = "tabulated", temperature = [1, 1.5], energy = [10, 15]}'],
     "system.fill.internal_temperature", "T = 2.0 lies outside"),
    ("uniform noise with Metropolis", ["dynamics.noise=uniform"], "dynamics.noise",
     "needs Gaussian noise"),
    ("DPDE keys with a DPD integrator",
     ["dynamics.integrator=shardlow", "dynamics.thermostat=[{types = ['A', 'A'], gamma = 4.5}]",
      "dynamics.temperature=1.0"], "system.state_law", "only by the DPDE integrators"),
    ("no seed", ["system.fill.seed=1"], "dynamics.seed", "missing"),
    ("equilibration without pair forces", ["pair.soft=[]", "system.fill.equilibrate_steps=10"],
     "system.fill.equilibrate_steps", "give at least one [[pair.<style>]]"),
]


@pytest.mark.parametrize("what, overrides, key, text", BAD, ids=[b[0] for b in BAD])
def test_bad_dpde_input_names_the_key(what, overrides, key, text):
    source = DPDE.replace("seed = 11", "") if what == "no seed" else DPDE
    problems = _problems(source, overrides)
    assert key in problems, problems
    assert text in problems[key], problems[key]


def test_internal_temperature_is_refused_without_dpde():
    problems = _problems(DPDE.replace('[system.state_law.A]\nlaw = "ideal"\n'
                                      'heat_capacity = 10.0\n', ""),
                         ["dynamics.integrator=shardlow", "dynamics.temperature=1.0",
                          "dynamics.thermostat=[{types = ['A', 'A'], gamma = 4.5}]"],
                         build=False)
    assert list(problems) == ["system.fill.internal_temperature"]
    assert "only by the DPDE integrators" in problems["system.fill.internal_temperature"]


def test_dynamics_temperature_is_optional_for_dpde():
    # the friction follows from sigma and the internal temperatures: no thermostat temperature
    cfg = load_text(DPDE)
    assert cfg.dynamics.temperature is None
    problems = _problems(DPDE.replace("temperature = 1.0\n", ""))
    assert "system.fill.temperature" in problems         # the velocities still need one


def test_a_file_fill_keeps_or_replaces_the_internal_energies(tmp_path):
    from dissipy.io.checkpoint import write_checkpoint

    sim = build_simulation(load_text(DPDE))
    sim.run(2)
    write_checkpoint(tmp_path / "c.h5", sim, "", "reduced")
    from_file = (DPDE.replace('method = "random"\nn = 96\ntemperature = 1.0\n'
                              'internal_temperature = 2.0',
                              f'method = "file"\npath = "{tmp_path / "c.h5"}"'))
    kept = build_simulation(load_text(from_file))
    assert np.array_equal(kept.state.internal_energy, sim.state.internal_energy)
    replaced = build_simulation(load_text(from_file, overrides=[
        "system.fill.internal_temperature=3.0", "system.fill.internal_distribution=equal"]))
    np.testing.assert_allclose(replaced.state.internal_energy, 30.0)
