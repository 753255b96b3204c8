"""Bose-Einstein law: limits of C_v, thermodynamic consistency, inversion, units, kernels.

High-T limit: per mode ``C_v = (x/2 / sinh(x/2))^2 = 1 - x^2/12 + O(x^4)`` with ``x = E/T``, so
``1 - C_v / C_classical`` lies in ``(0, sum_k x_k^2 / 12 / C_classical]``. Low T, no rotations:
``C_v = sum_k x_k^2 e^{-x_k} / (1 - e^{-x_k})^2 -> 0`` exponentially.
"""

import json
import math

import numpy as np
import pytest

from dissipy.errors import InputError
from dissipy.statelaws import (
    BoseEinsteinLaw,
    IdealLaw,
    StateLaws,
    TabulatedLaw,
    dispatch,
    wavenumber_to_energy,
)
from dissipy.statelaws.base import NLAW, NTABLE_COLUMNS
from dissipy.statelaws.bose_einstein import BOSE_EINSTEIN
from law_kernels import kernel_eval, kernel_prange  # tests/statelaws/law_kernels.py

MODES = [1.0, 2.0, 2.0, 5.0]  # a doubly degenerate mode included


@pytest.fixture(scope="module", params=[0.0, 3.0], ids=["modes", "modes+rot3"])
def law(request):
    return BoseEinsteinLaw(MODES, rotational_dof=request.param, temperature_range=(1e-3, 1e4))


# ------------------------------------------------------------------------- limits
def test_heat_capacity_classical_limit(law):
    assert law.classical_heat_capacity == len(MODES) + law.rotational_dof / 2
    for t in (1e2, 1e3, 1e4):
        x = np.asarray(MODES) / t
        bound = (x * x).sum() / 12.0 / law.classical_heat_capacity
        rel = 1.0 - law.heat_capacity(t) / law.classical_heat_capacity
        assert 0.0 < rel <= bound * (1 + 1e-6)
        assert rel >= 0.99 * bound  # it is O(x^2), not smaller
        # zero-point energy excluded: eps = C T - sum E/2 + sum E^2/(12 T) + ...
        e_cl = law.classical_heat_capacity * t - 0.5 * sum(MODES)
        np.testing.assert_allclose(law.energy(t) - e_cl, (x * x * t).sum() / 12.0, rtol=1e-3)


def test_heat_capacity_low_temperature_limit():
    law = BoseEinsteinLaw(MODES, temperature_range=(1e-3, 1e3))
    t = np.array([0.2, 0.1, 0.05, 0.02, 0.01])
    x = np.asarray(MODES)[None, :] / t[:, None]
    leading = (x * x * np.exp(-x)).sum(axis=1)
    cv = law.heat_capacity(t)
    np.testing.assert_allclose(cv, leading, rtol=0.05)  # C_v ~ sum x^2 e^{-x}
    assert np.all(np.diff(cv) < 0.0) and cv[-1] < 1e-39
    assert law.energy(0.01) < 1e-40  # eps -> 0: no zero-point energy
    rot = BoseEinsteinLaw(MODES, rotational_dof=2, temperature_range=(1e-3, 1e3))
    assert rot.heat_capacity(0.01) == pytest.approx(1.0, rel=1e-15)  # r/2 only


# ------------------------------------------------------------------------- consistency
def test_energy_derivative_is_heat_capacity(law):
    t = np.logspace(-1.5, 3.5, 41)
    d = 1e-5 * t
    fd = (law.energy(t + d) - law.energy(t - d)) / (2 * d)
    np.testing.assert_allclose(fd, law.heat_capacity(t), rtol=1e-7, atol=1e-12)


def test_entropy_derivative_is_inverse_temperature(law):
    t = np.logspace(-1, 3, 33)
    eps = law.energy(t)
    d = 1e-5 * eps
    fd = (law.entropy(eps + d) - law.entropy(eps - d)) / (2 * d)
    np.testing.assert_allclose(fd, 1.0 / t, rtol=1e-6)
    row, table = law.pack()
    _, kbeta, _ = kernel_eval(law.kind, row, table, eps)
    _, _, sp = kernel_eval(law.kind, row, table, eps + d)
    _, _, sm = kernel_eval(law.kind, row, table, eps - d)
    np.testing.assert_allclose((sp - sm) / (2 * d), kbeta, rtol=1e-6)
    np.testing.assert_allclose(kbeta, 1.0 / t, rtol=1e-12)


def test_degenerate_modes_are_multiplicities():
    a = BoseEinsteinLaw([2.0, 1.0, 2.0], rotational_dof=1)
    b = BoseEinsteinLaw([1.0, 2.0, 2.0], rotational_dof=1)
    t = np.logspace(-2, 2, 9)
    np.testing.assert_array_equal(a.energy(t), b.energy(t))
    row, table = a.pack()
    assert row[1] == 2 and table[:2, 2].tolist() == [1.0, 2.0]
    assert table[:2, 3].tolist() == [1.0, 2.0]


# ------------------------------------------------------------------------- inversion
def test_round_trip_over_six_decades(law):
    t = np.logspace(-2, 4, 1201) if law.rotational_dof == 0 else np.logspace(-3, 3, 1201)
    eps = law.energy(t)
    assert np.all(eps > 0.0)
    assert np.abs(law.temperature(eps) / t - 1.0).max() < 1e-10
    kt, kbeta, ks = kernel_eval(law.kind, *law.pack(), eps)
    assert np.abs(kt / t - 1.0).max() < 1e-10
    assert np.abs(kbeta * t - 1.0).max() < 1e-10
    np.testing.assert_allclose(ks, law.entropy_at_temperature(t), rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(kt, law.temperature(eps), rtol=1e-13)


def test_round_trip_default_range_with_many_modes():
    """From wavenumbers of a nitromethane-like molecule, real units (kcal/mol)."""
    wn = [480, 610, 655, 918, 1097, 1131, 1153, 1384, 1413, 1449, 1488, 1582, 3045, 3080,
          3080]
    law = BoseEinsteinLaw.from_wavenumbers(wn, "kcal/mol", rotational_dof=3)
    lo, hi = law.temperature_range
    t = np.geomspace(lo, hi, 2001)
    eps = law.energy(t)
    kt, _, _ = kernel_eval(law.kind, *law.pack(), eps)
    assert np.abs(kt / t - 1.0).max() < 1e-10
    assert np.abs(law.temperature(eps) / t - 1.0).max() < 1e-10
    # ends of the range: accepted to rounding, given back as the end temperatures
    np.testing.assert_allclose(law.temperature(eps[[0, -1]]), [lo, hi], rtol=1e-12)


def test_outside_range_nan_in_kernel_and_error_in_python():
    law = BoseEinsteinLaw(MODES, rotational_dof=3, temperature_range=(0.01, 100.0))
    e_lo, e_hi = law.energy(0.01), law.energy(100.0)
    bad = np.array([e_lo * (1 - 1e-9), e_hi * (1 + 1e-9), 0.0, -1.0, math.nan, math.inf])
    kt, kbeta, ks = kernel_eval(law.kind, *law.pack(), bad)
    assert np.isnan(kt).all() and np.isnan(kbeta).all() and np.isnan(ks).all()
    for method in ("temperature", "entropy"):
        with pytest.raises(InputError, match=rf"{method}: eps = .* lies outside \[eps\(T_min\)"):
            getattr(law, method)(np.array([1.0, e_hi * 1.01]))
    with pytest.raises(InputError, match=r"energy: T = 200.0 lies outside temperature_range"):
        law.energy([1.0, 200.0])
    with pytest.raises(InputError, match=r"heat_capacity: T = 0\.0"):
        law.heat_capacity(0.0)


def test_no_rotation_tiny_energies_are_inverted():
    """Without rotations eps(T_min) underflows: every positive double is in range."""
    law = BoseEinsteinLaw([1.0])  # default range: T from 1e-3
    eps = np.array([1e-300, 1e-200, 1e-100, 1e-10])
    t_ref = 1.0 / np.log1p(1.0 / eps)  # single mode: T = E / ln(1 + E/eps)
    kt, _, _ = kernel_eval(law.kind, *law.pack(), eps)
    np.testing.assert_allclose(kt, t_ref, rtol=1e-13)
    np.testing.assert_allclose(law.temperature(eps), t_ref, rtol=1e-13)


# ------------------------------------------------------------------------- units
def test_from_wavenumbers_known_values():
    # exact SI constants: h c N_A * 1000 cm^-1 = 11.9626566 kJ/mol = 2.8591436 kcal/mol
    h, c, n_a, e = 6.62607015e-34, 299792458.0, 6.02214076e23, 1.602176634e-19
    joule = h * c * 1000.0 * 100.0
    assert wavenumber_to_energy(1000.0, "eV") == pytest.approx(joule / e, rel=1e-9)
    assert wavenumber_to_energy(1000.0, "eV") == pytest.approx(0.1239842, rel=1e-6)
    assert wavenumber_to_energy(1000.0, "kcal/mol") == pytest.approx(2.859144, rel=1e-6)
    assert wavenumber_to_energy(1000.0, "kJ/mol") == pytest.approx(joule * n_a / 1e3,
                                                                  rel=1e-9)
    law = BoseEinsteinLaw.from_wavenumbers([1000.0, 2000.0], energy_unit="kcal/mol",
                                           rotational_dof=2)
    np.testing.assert_allclose(law.mode_energies, [2.859144, 5.718287], rtol=1e-6)
    d = law.to_dict()
    assert d["wavenumbers_cm"] == [1000.0, 2000.0] and d["energy_unit"] == "kcal/mol"


@pytest.mark.parametrize("unit, match", [("bogus_unit", "not a unit"), ("m", "not an energy"),
                                         ("kcal/mol/K", "not an energy")])
def test_from_wavenumbers_bad_unit(unit, match):
    with pytest.raises(InputError, match=match):
        BoseEinsteinLaw.from_wavenumbers([1000.0], energy_unit=unit)


# ------------------------------------------------------------------------- bad input
@pytest.mark.parametrize("kwargs, match", [
    (dict(mode_energies=[1.0, 0.0]), r"mode_energies\[1\] = 0.0: must be a finite real"),
    (dict(mode_energies=[1.0, -2.0]), r"mode_energies\[1\] = -2.0"),
    (dict(mode_energies=[math.nan]), r"mode_energies\[0\] = nan"),
    (dict(mode_energies=[math.inf]), r"mode_energies\[0\] = inf"),
    (dict(mode_energies=[]), "mode_energies: expected a non-empty"),
    (dict(mode_energies=["a"]), "mode_energies"),
    (dict(mode_energies=[1.0], rotational_dof=-1), "rotational_dof = -1: must be >= 0"),
    (dict(mode_energies=[1.0], rotational_dof=math.nan), "rotational_dof"),
    (dict(mode_energies=[1.0], temperature_range=(2.0, 1.0)), "T_min < T_max"),
    (dict(mode_energies=[1.0], temperature_range=(0.0, 1.0)), r"temperature_range\[0\]"),
    (dict(mode_energies=[1.0], temperature_range=5.0), "expected \\(T_min, T_max\\)"),
    (dict(mode_energies=[1.0], temperature_range=(1e-320, 1.0)), "too wide"),
    (dict(mode_energies=[1.0], temperature_range=(1e-100, 1e100)), "too wide"),
])
def test_invalid_parameters(kwargs, match):
    with pytest.raises(InputError, match=match):
        BoseEinsteinLaw(**kwargs)


def test_invalid_wavenumbers():
    with pytest.raises(InputError, match=r"wavenumbers_cm\[0\] = -100.0"):
        BoseEinsteinLaw.from_wavenumbers([-100.0])


# ------------------------------------------------------------------------- packing, kernels
def test_pack_layout_and_to_dict(law):
    row, table = law.pack()
    assert law.kind == BOSE_EINSTEIN == 2
    n = int(row[0])
    assert row.shape == (NLAW,) and table.shape == (max(n, 3), NTABLE_COLUMNS)
    assert n == 71  # 10 nodes per decade over 7 decades, plus one
    assert row[1] == 3 and row[2] == law.rotational_dof
    np.testing.assert_allclose(np.exp(row[3:5]), law.temperature_range, rtol=1e-15)
    np.testing.assert_allclose(np.exp(table[:n, 0]), np.geomspace(1e-3, 1e4, n), rtol=1e-14)
    t_nodes = np.exp(table[:n, 0])
    ok = t_nodes > 0.01  # below, eps itself underflows when there are no rotations
    np.testing.assert_allclose(table[:n, 1][ok], np.log(law.energy(t_nodes[ok])), rtol=1e-14)
    assert (row[5], row[6]) == (table[0, 1], table[n - 1, 1])
    d = law.to_dict()
    json.dumps(d)
    assert d == {"law": "bose_einstein", "mode_energies": sorted(MODES),
                 "rotational_dof": law.rotational_dof, "temperature_range": [1e-3, 1e4]}


def test_callable_from_prange_loop_with_mixed_laws():
    be = BoseEinsteinLaw(MODES, rotational_dof=2, temperature_range=(1e-2, 1e3))
    nodes = np.linspace(0.5, 5.0, 11)
    tab = TabulatedLaw(nodes, 2.0 * nodes + nodes ** 2)
    laws = StateLaws({"A": IdealLaw(3.0), "B": tab, "C": be})
    kinds, rows, tables = laws.compile(["A", "B", "C"])
    assert kinds.tolist() == [0, 1, 2] and tables.shape[2] == NTABLE_COLUMNS
    rng = np.random.default_rng(11)
    n = 3000
    typeid = rng.integers(0, 3, n)
    eps = np.select([typeid == 0, typeid == 1],
                    [rng.uniform(0.1, 10.0, n), rng.uniform(*tab.energy_range, n)],
                    be.energy(np.exp(rng.uniform(np.log(1e-2), np.log(1e3), n))))
    t, beta, s = kernel_prange(kinds, rows, tables, typeid, eps)
    for k, lw in enumerate((laws.laws["A"], tab, be)):
        sel = typeid == k
        assert sel.sum() > 900
        np.testing.assert_allclose(t[sel], lw.temperature(eps[sel]), rtol=1e-13)
        np.testing.assert_allclose(s[sel], lw.entropy(eps[sel]), rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(beta * t, 1.0, rtol=1e-15)
    # an out-of-range energy gives NaN in the parallel loop too
    t, _, _ = kernel_prange(kinds, rows, tables, np.array([2, 1, 0]),
                             np.array([be.energy(1e3) * 2, 1e6, -1.0]))
    assert np.isnan(t).all()
