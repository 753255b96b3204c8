"""Each per-pair parameter is declared once (:mod:`dissipy.forces.declare`); the kernels'
columns, the validation, the unit kinds, the input schema and the docs derive from it.
Style ids and integrator names come from one registry each; errors carry their key."""

from pathlib import Path

import pytest

import dissipy as dp
from dissipy.config import schema
from dissipy.config.build import simulation_error_key
from dissipy.dynamics import registry
from dissipy.errors import InputError, SimulationError
from dissipy.forces import declare, dispatch, dpde_thermostat, styles, thermostat
from dissipy.forces.styles import exp6, lj, soft, table

DOCS = Path(__file__).resolve().parents[2] / "docs" / "input.md"


def test_docs_tables_are_generated_from_the_declarations():
    text = DOCS.read_text(encoding="utf-8")
    assert declare.update_docs(text) == text, (
        "docs/input.md is out of date: run python -m dissipy.forces.declare docs/input.md")


def test_kernel_columns_are_those_the_kernels_were_written_for():
    # the numbers the kernels read (and the loop drivers, through TH_* and DE_*)
    assert (soft.RC, soft.A) == (0, 1)
    assert (lj.EPS, lj.SIG, lj.USHIFT) == (1, 2, 3)
    assert (exp6.EPS, exp6.ALPHA, exp6.RM, exp6.USHIFT, exp6.RI, exp6.K) == (1, 2, 3, 4, 5, 6)
    assert (table.TAB, table.RMIN, table.DR, table.NPTS) == (1, 2, 3, 4)
    t = thermostat
    assert (t.TH_RCUT, t.TH_GAMMA, t.TH_GAMMA_PERP, t.TH_SIGMA, t.TH_SIGMA_PERP,
            t.TH_EXPONENT, t.NTHERMO) == (0, 1, 2, 3, 4, 5, 6)
    d = dpde_thermostat
    assert (d.DE_RCUT, d.DE_KAPPA, d.DE_ALPHA, d.DE_SIGMA, d.DE_SIGMA_PERP,
            d.DE_EXPONENT, d.NDPDE) == (0, 1, 2, 3, 4, 5, 6)
    # DPDE shares the th array: geometry and noise amplitudes in the DPD columns
    assert (d.DE_RCUT, d.DE_SIGMA, d.DE_SIGMA_PERP, d.DE_EXPONENT) == (
        t.TH_RCUT, t.TH_SIGMA, t.TH_SIGMA_PERP, t.TH_EXPONENT)
    for cls in styles.STYLES.values():
        assert cls.COLUMNS[0] == "r_cut"


def test_packed_rows_follow_the_declared_columns():
    th = dp.forces.DPDEThermostat()
    th.params[("A", "A")] = dict(sigma=3.0, kappa=2.0, r_cut=0.9)
    row = th.compile(["A"])[0, 0]
    lay = declare.layout(dpde_thermostat.COLUMNS)
    assert row[lay["sigma"]] == 3.0 and row[lay["kappa"]] == 2.0 and row[lay["r_cut"]] == 0.9
    assert row[lay["alpha"]] == 2.0  # sqrt(2 kappa)
    f = dp.forces.LennardJones()
    f.params[("A", "A")] = dict(epsilon=1.5, sigma=0.8)
    row = f.compile(["A"])[0, 0]
    assert row[lj.EPS] == 1.5 and row[lj.SIG] == 0.8 and row[0] == 2.0


def test_schema_validation_and_kinds_derive_from_the_declarations():
    for name, cls in styles.STYLES.items():
        assert schema.pair_parameter_kinds(name) == {p.name: p.unit for p in cls.PARAMS}
        assert set(cls.param_spec) == {p.name for p in cls.PARAMS}
    for model, cls in ((schema.ThermostatPair, dp.forces.DPDThermostat),
                       (schema.DPDEThermostatPair, dp.forces.DPDEThermostat)):
        assert list(model.model_fields) == ["types"] + [p.name for p in cls.PARAMS]
        required = {n for n, f in model.model_fields.items() if f.is_required()}
        assert required == {"types"} | {p.name for p in cls.PARAMS if p.required}


def test_style_ids_come_from_the_registry():
    assert list(styles.STYLE_IDS) == ["soft", "lj", "exp6", "table"]
    assert (dispatch.SOFT, dispatch.LJ, dispatch.EXP6, dispatch.TABLE) == tuple(
        styles.STYLE_IDS[n] for n in ("soft", "lj", "exp6", "table"))
    for name, cls in styles.STYLES.items():
        assert cls.style_id == styles.STYLE_IDS[name] and dp.forces.pair_style(name) is cls


def test_integrator_names_and_groups_come_from_the_registry():
    assert list(schema.DYNAMICS_MODELS) == list(registry.names())
    assert schema.DPDE_INTEGRATOR_NAMES == registry.names("dpde")
    assert schema.SDPD_INTEGRATOR_NAMES == registry.names("sdpd")
    for name in registry.names():
        model = schema.DYNAMICS_MODELS[name]
        assert model.model_fields["integrator"].annotation.__args__ == (name,)
        assert dp.dynamics.INTEGRATORS[name].name == name
    from dissipy.dynamics.dpde import DPDE_INTEGRATORS
    assert tuple(c.name for c in DPDE_INTEGRATORS) == registry.names("dpde")


def test_pair_parameter_errors_carry_the_parameter_and_the_pair():
    f = dp.forces.SoftRepulsion()
    with pytest.raises(InputError) as info:
        f.params[("B", "A")] = dict(a=-1.0)
    assert (info.value.param, info.value.pair) == ("a", ("A", "B"))
    with pytest.raises(InputError) as info:
        f.params[("A", "A")] = dict(r_cut=1.0)
    assert info.value.param == "a"
    e = dp.forces.Exp6()
    e.params[("A", "A")] = dict(epsilon=1.0, alpha=13.0, r_m=1.0, r_inner=0.1)
    with pytest.raises(InputError) as info:
        e.compile(["A"])
    assert (info.value.param, info.value.pair) == ("r_inner", ("A", "A"))


def test_simulation_errors_map_to_keys_from_their_data_not_their_text():
    class Mod:
        name = "piston"
        input_key = "walls"

    assert simulation_error_key(InputError("anything", param="box")) == "system.box"
    assert simulation_error_key(InputError("cut-off", owner="piston"), [Mod()]) == "walls"
    assert simulation_error_key(InputError("cut-off")) == ""
    assert simulation_error_key(SimulationError("x", 3, kind="nan")) == "system"
    assert simulation_error_key(InputError("x", param="eos"), sdpd=True) == "sdpd.eos"
    assert simulation_error_key(InputError("x", param="integrator"), sdpd=True) == "sdpd"


def test_the_run_hint_follows_the_kind():
    from dissipy.runner import _hint

    assert "periodic axis" in _hint(SimulationError("text without the words", 1, kind="left_box"))
    assert "max_temperature" in _hint(SimulationError("no words", 1, kind="temperature"))
    assert "lattice" in _hint(SimulationError("left the box; temperature", 1, kind="nan"))
    with pytest.raises(AssertionError):
        SimulationError("x", 1, kind="no such kind")


def test_errors_keep_their_data_through_pickling():
    import pickle

    e = pickle.loads(pickle.dumps(SimulationError("boom", 3, kind="left_box")))
    assert (str(e), e.step, e.kind) == ("step 3: boom", 3, "left_box")
    e = pickle.loads(pickle.dumps(InputError("bad", param="r_cut", pair=("A", "B"))))
    assert (str(e), e.param, e.pair) == ("bad", "r_cut", ("A", "B"))
