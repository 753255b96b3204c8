"""GriddedLaw: a law tabulated in ln eps, checked against the closed forms it stands for.

The reference values are those of the exact laws (Bose-Einstein closed form inverted by
Newton's method, the tabulated spline solved per call): independent code paths. The table's
own consistency (ds/deps = 1/T) is checked by finite differences, and the kernels against
the NumPy methods.
"""

import math
from decimal import Decimal, getcontext

import numpy as np
import pytest

from dissipy.errors import InputError
from dissipy.statelaws import BoseEinsteinLaw, GriddedLaw, StateLaws, TabulatedLaw
from dissipy.statelaws import gridded
from dissipy.statelaws.gridded import GRIDDED, MAX_NODES
from law_kernels import kernel_eval, kernel_prange  # tests/statelaws/law_kernels.py

#: the nitromethane example's law: 14 fundamentals [cm^-1] and 4 classical rotations
NM_WAVENUMBERS = [3080, 3048, 2974, 1583, 1449, 1426, 1397, 1380, 1153, 1097, 917, 657, 603,
                  475]


def _laws():
    return {
        "nitromethane": BoseEinsteinLaw.from_wavenumbers(NM_WAVENUMBERS, rotational_dof=4),
        # no rotations, default range: ln eps spans [-700, 10] (eps(T_min) is far below)
        "modes": BoseEinsteinLaw([1.0, 2.0, 2.0, 5.0]),
        "spline": TabulatedLaw([0.5, 1.0, 2.0, 4.0, 8.0], [0.4, 1.1, 3.0, 8.5, 20.0]),
    }


LAWS = _laws()


def _points(law, n=20000, seed=4):
    """Internal energies spread uniformly in ln eps over the table's range (not nodes)."""
    lo, hi = law.log_energy_range()
    lo = max(lo, -700.0)
    rng = np.random.default_rng(seed)
    return np.exp(rng.uniform(lo, hi, n))


@pytest.mark.parametrize("accuracy", [1e-10, 1e-6])
@pytest.mark.parametrize("name", list(LAWS))
def test_table_matches_the_exact_law(name, accuracy):
    exact = LAWS[name]
    law = GriddedLaw(exact, accuracy)
    eps = _points(exact)
    t_exact, s_exact = exact.temperature(eps), exact.entropy(eps)
    err_t = np.abs(law.temperature(eps) / t_exact - 1.0)
    err_s = np.abs(law.entropy(eps) - s_exact) / np.maximum(1.0, np.abs(s_exact))
    # the accuracy is checked at set-up at 3 points per interval; random points must obey it
    # too (the interpolation error varies smoothly inside an interval), with a factor 2 for
    # the error of the exact law's own Newton inversion (~1e-13 relative)
    assert err_t.max() <= 2 * accuracy, (err_t.max(), law.nodes)
    assert err_s.max() <= 2 * accuracy, (err_s.max(), law.nodes)
    assert max(law.errors) <= accuracy


def test_looser_accuracy_needs_fewer_nodes():
    exact = LAWS["nitromethane"]
    fine, coarse = GriddedLaw(exact, 1e-10), GriddedLaw(exact, 1e-4)
    assert coarse.nodes < fine.nodes
    assert fine.nodes <= 4096  # a few thousand nodes: ~100 kB per particle type


@pytest.mark.parametrize("name", list(LAWS))
def test_entropy_derivative_is_inverse_temperature(name):
    """ds/deps of the table is its 1/T (central differences, error ~ (d eps)^2 s''' / 6)."""
    law = GriddedLaw(LAWS[name])
    eps = _points(LAWS[name], 400, seed=9)
    lo, hi = (math.exp(x) for x in law.log_energy_range())
    eps = eps[(eps > lo * 1.01) & (eps < hi / 1.01)]
    d = 1e-5 * eps
    slope = (law.entropy(eps + d) - law.entropy(eps - d)) / (2 * d)
    beta = 1.0 / law.temperature(eps)
    # rounding of the entropy difference: ~1e-16 max(1, |s|) / d
    s_scale = np.maximum(1.0, np.abs(law.entropy(eps)))
    tol = 1e-6 * np.abs(beta) + 4e-16 * s_scale / d
    assert np.all(np.abs(slope - beta) <= tol)


@pytest.mark.parametrize("name", list(LAWS))
def test_kernels_equal_the_numpy_methods(name):
    law = GriddedLaw(LAWS[name])
    row, table = law.pack()
    eps = _points(LAWS[name], 3000, seed=2)
    t, beta, s = kernel_eval(GRIDDED, row, table, eps)
    np.testing.assert_allclose(t, law.temperature(eps), rtol=1e-15, atol=0)
    np.testing.assert_allclose(beta, 1.0 / law.temperature(eps), rtol=1e-15, atol=0)
    np.testing.assert_allclose(s, law.entropy(eps), rtol=1e-15, atol=1e-300)


def test_mixed_types_in_a_prange_loop():
    laws = StateLaws({"A": GriddedLaw(LAWS["nitromethane"]), "B": LAWS["spline"]})
    kinds, rows, tables = laws.compile(["A", "B"])
    typeid = np.array([0, 1, 0, 1])
    eps = np.array([2.0, 1.0, 30.0, 10.0])
    t, beta, s = kernel_prange(kinds, rows, tables, typeid, eps)
    for k, name in enumerate(["A", "B"]):
        sel = typeid == k
        np.testing.assert_allclose(t[sel], laws.laws[name].temperature(eps[sel]), rtol=1e-14)
        np.testing.assert_allclose(s[sel], laws.laws[name].entropy(eps[sel]), rtol=1e-14)


def test_outside_the_range_is_nan_in_kernels_and_an_error_in_python():
    law = GriddedLaw(LAWS["spline"])
    row, table = law.pack()
    lo, hi = LAWS["spline"].energy_range
    bad = np.array([lo * 0.99, hi * 1.01, 0.0, -1.0, np.nan, np.inf])
    t, beta, s = kernel_eval(GRIDDED, row, table, bad)
    assert np.all(np.isnan(t)) and np.all(np.isnan(beta)) and np.all(np.isnan(s))
    with pytest.raises(InputError, match="outside the tabulated law's range"):
        law.temperature(hi * 1.01)
    # the ends themselves are inside (to rounding)
    t_ends, _, _ = kernel_eval(GRIDDED, row, table, np.array([lo, hi]))
    np.testing.assert_allclose(t_ends, [0.5, 8.0], rtol=1e-9)


def test_refusals():
    with pytest.raises(InputError, match="accuracy"):
        GriddedLaw(LAWS["spline"], 1e-14)
    with pytest.raises(InputError, match="StateLaw to tabulate"):
        GriddedLaw(GriddedLaw(LAWS["spline"]))
    # eps_0 <= 0: no grid in ln eps
    with pytest.raises(InputError, match="not a bounded range of positive values"):
        GriddedLaw(TabulatedLaw([1.0, 2.0], [0.0, 1.0]))
    # more nodes than allowed: an accuracy the first grid cannot meet, with a tiny cap
    with pytest.raises(InputError, match="cannot be tabulated to table_accuracy"):
        gridded.MAX_NODES = 64
        try:
            GriddedLaw(LAWS["nitromethane"], 1e-10)
        finally:
            gridded.MAX_NODES = MAX_NODES


def test_to_dict_and_forwarding():
    law = GriddedLaw(LAWS["nitromethane"], 1e-8)
    d = law.to_dict()
    assert d["law"] == "bose_einstein" and d["evaluation"] == "table"
    assert d["table_accuracy"] == 1e-8 and d["table_nodes"] == law.nodes
    assert law.classical_heat_capacity == LAWS["nitromethane"].classical_heat_capacity
    np.testing.assert_array_equal(law.energy([1.0, 2.0]), LAWS["nitromethane"].energy([1.0, 2.0]))


def _log1mexp_reference(x):
    """ln(1 - e^-x) in 50-digit decimal arithmetic (independent of the float formulas)."""
    getcontext().prec = 50
    return float((1 - (-Decimal(x)).exp()).ln())


@pytest.mark.parametrize("x", [0.01, 0.5, 0.7, 1.0, 5.0, 37.0, 200.0])
def test_bose_einstein_entropy_keeps_its_relative_precision_at_low_temperature(x):
    """s_k = x / (e^x - 1) - ln(1 - e^-x) for one mode at T = E / x; the plain form of the
    logarithm rounds 1 - e^-x to 1 for x > 37 (s then lost every digit of its second term)."""
    law = BoseEinsteinLaw([1.0], temperature_range=(1e-3, 1e3))
    getcontext().prec = 50
    first = float(Decimal(x) / ((Decimal(x)).exp() - 1))
    expected = first - _log1mexp_reference(x)
    got = float(law.entropy_at_temperature(1.0 / x))
    assert got == pytest.approx(expected, rel=1e-14)
