"""Tabulated law: monotone cubic Hermite interpolation of eps(T), exact entropy, no extrapolation.

Error bounds used below (cubic Hermite interpolation on a node interval of width ``h``, with
the basis functions ``h10, h11`` bounded by ``4/27`` and their derivatives by 1): slopes in
error by ``dm`` add at most ``(8/27) h max|dm|`` to ``eps`` and ``2 max|dm|`` to ``C_v``.
For ``eps = a T + b T^2`` on a uniform grid the PCHIP interior slope (harmonic mean of the two
secants ``c -+ b h``, ``c = a + 2 b T``) is ``c - b^2 h^2 / c`` and the three-point end slope is
exact, so ``|dm| <= b^2 h^2 / a``. With the exact ``C_v`` given, a quadratic is reproduced
exactly and the error of a smooth law is ``O(h^4)`` (``O(h^3)`` with PCHIP slopes).
"""

import json
import math

import numpy as np
import pytest

from dissipy.errors import InputError
from dissipy.statelaws import BoseEinsteinLaw, TabulatedLaw, dispatch
from dissipy.statelaws.base import NLAW, NTABLE_COLUMNS
from dissipy.statelaws.tabulated import TABULATED
from law_kernels import kernel_eval, kernel_prange  # tests/statelaws/law_kernels.py

A, B = 2.0, 0.5
T_NODES = np.linspace(0.5, 5.0, 31)
H = T_NODES[1] - T_NODES[0]


def quad_energy(t):
    return A * t + B * t * t


def quad_cv(t):
    return A + 2.0 * B * t


def quad_entropy(t):
    """``int C_v / T dT`` with ``s(T_0) = 0``."""
    return A * np.log(t / T_NODES[0]) + 2.0 * B * (t - T_NODES[0])


@pytest.fixture(scope="module")
def pchip_law():
    return TabulatedLaw(temperature=T_NODES, energy=quad_energy(T_NODES))


def fine_grid():
    t = np.linspace(T_NODES[0], T_NODES[-1], 2001)
    return np.union1d(t, T_NODES)


# ------------------------------------------------------------------------- accuracy
def test_pchip_reproduces_smooth_law_within_spacing_bounds(pchip_law):
    law = pchip_law
    t = fine_grid()
    dm = B * B * H * H / A
    tol_eps = 8.0 / 27.0 * H * dm
    assert np.abs(law.energy(t) - quad_energy(t)).max() <= tol_eps
    assert np.abs(law.heat_capacity(t) - quad_cv(t)).max() <= 2.0 * dm
    eps = quad_energy(t)
    assert np.abs(law.temperature(eps) - t).max() <= tol_eps / A
    # s: |ds| <= int |dC_v| / T dT <= 2 dm ln(T_max / T_0), plus the T(eps) error times 1/T
    tol_s = 2.0 * dm * math.log(T_NODES[-1] / T_NODES[0]) + tol_eps / A / T_NODES[0]
    assert np.abs(law.entropy(eps) - quad_entropy(t)).max() <= tol_s
    kt, kbeta, ks = kernel_eval(law.kind, *law.pack(), eps)
    assert np.abs(kt - t).max() <= tol_eps / A
    assert np.abs(ks - quad_entropy(t)).max() <= tol_s
    np.testing.assert_allclose(kbeta * kt, 1.0, rtol=1e-15)


def test_exact_heat_capacity_reproduces_quadratic_to_rounding():
    law = TabulatedLaw(T_NODES, quad_energy(T_NODES), heat_capacity=quad_cv(T_NODES))
    t = fine_grid()
    eps = quad_energy(t)
    np.testing.assert_allclose(law.energy(t), eps, rtol=1e-13)
    np.testing.assert_allclose(law.heat_capacity(t), quad_cv(t), rtol=1e-12)
    np.testing.assert_allclose(law.temperature(eps), t, rtol=1e-13)
    np.testing.assert_allclose(law.entropy(eps), quad_entropy(t), rtol=1e-12, atol=1e-13)
    kt, _, ks = kernel_eval(law.kind, *law.pack(), eps)
    np.testing.assert_allclose(kt, t, rtol=1e-13)
    np.testing.assert_allclose(ks, quad_entropy(t), rtol=1e-12, atol=1e-13)


@pytest.mark.parametrize("given_cv, min_ratio", [(False, 6.0), (True, 13.0)])
def test_convergence_order_on_bose_einstein_table(given_cv, min_ratio):
    """Halving h divides the error by ~8 (PCHIP, O(h^3)) or ~16 (exact C_v, O(h^4))."""
    be = BoseEinsteinLaw([1.0, 3.0], rotational_dof=2)
    t = np.linspace(1.0, 4.0, 3001)
    errors = []
    for n in (41, 81):
        nodes = np.linspace(1.0, 4.0, n)
        law = TabulatedLaw(nodes, be.energy(nodes),
                           be.heat_capacity(nodes) if given_cv else None)
        errors.append(np.abs(law.energy(t) - be.energy(t)).max())
        s_ref = be.entropy_at_temperature(t) - be.entropy_at_temperature(nodes[:1])
        assert np.abs(law.entropy_at_temperature(t) - s_ref).max() < 50 * errors[-1]
    assert errors[0] / errors[1] > min_ratio


def test_entropy_is_the_integral_of_inverse_temperature(pchip_law):
    """Kernel: central differences of s(eps) give 1/T(eps); s is continuous at the nodes."""
    law = pchip_law
    row, table = law.pack()
    eps = np.linspace(law.energy_range[0] + 1e-3, law.energy_range[1] - 1e-3, 157)
    d = 1e-5
    _, beta, _ = kernel_eval(law.kind, row, table, eps)
    _, _, sp = kernel_eval(law.kind, row, table, eps + d)
    _, _, sm = kernel_eval(law.kind, row, table, eps - d)
    np.testing.assert_allclose((sp - sm) / (2 * d), beta, rtol=1e-8)
    e_nodes = quad_energy(T_NODES)
    _, _, s_nodes = kernel_eval(law.kind, row, table, e_nodes)
    _, _, s_left = kernel_eval(law.kind, row, table, e_nodes[1:] - 1e-13)
    np.testing.assert_allclose(s_nodes, table[:, 2], rtol=1e-15, atol=1e-15)
    np.testing.assert_allclose(s_left, s_nodes[1:], atol=1e-11)


def test_entropy_quadrature_and_closed_form_branches_agree():
    """Intervals with h/T_i > 1 (closed form) and <= 1 (Gauss-Legendre) both reproduce s."""
    nodes = np.array([0.01, 0.05, 0.2, 1.0, 1.5, 2.0, 2.2])  # h/T_i: 4, 3, 4, 0.5, 0.33, 0.1
    law = TabulatedLaw(nodes, quad_energy(nodes), heat_capacity=quad_cv(nodes))
    t = np.geomspace(nodes[0], nodes[-1], 400)
    s_ref = A * np.log(t / nodes[0]) + 2 * B * (t - nodes[0])
    np.testing.assert_allclose(law.entropy_at_temperature(t), s_ref, rtol=1e-13, atol=1e-13)
    _, _, ks = kernel_eval(law.kind, *law.pack(), quad_energy(t))
    np.testing.assert_allclose(ks, s_ref, rtol=1e-12, atol=1e-12)


# ------------------------------------------------------------------------- monotonicity
def test_no_overshoot_at_a_kink():
    nodes = np.linspace(0.2, 3.0, 15)
    e_nodes = np.where(nodes <= 1.0, nodes, 1.0 + 10.0 * (nodes - 1.0))
    law = TabulatedLaw(nodes, e_nodes)
    t = np.linspace(nodes[0], nodes[-1], 5001)
    e = law.energy(t)
    assert np.all(np.diff(e) > 0.0)
    assert np.all(law.heat_capacity(t) > 0.0)
    i = np.clip(np.searchsorted(nodes, t, side="right") - 1, 0, nodes.size - 2)
    assert np.all(e >= e_nodes[i]) and np.all(e <= e_nodes[i + 1])
    # the inverse is monotone too, in the kernel and in Python
    eps = np.linspace(e_nodes[0], e_nodes[-1], 3001)
    kt, _, ks = kernel_eval(law.kind, *law.pack(), eps)
    assert np.all(np.diff(kt) > 0.0) and np.all(np.diff(ks) > 0.0)
    np.testing.assert_allclose(law.temperature(eps), kt, rtol=1e-14)


# ------------------------------------------------------------------------- inversion
def test_round_trip_at_nodes_and_between(pchip_law):
    law = pchip_law
    t = fine_grid()
    eps = law.energy(t)
    np.testing.assert_allclose(law.temperature(eps), t, rtol=1e-12, atol=0)
    kt, kbeta, _ = kernel_eval(law.kind, *law.pack(), eps)
    np.testing.assert_allclose(kt, t, rtol=1e-12, atol=0)
    np.testing.assert_allclose(1.0 / kbeta, t, rtol=1e-12, atol=0)
    # exactly at the nodes: exactly the node temperatures
    kt_nodes, _, _ = kernel_eval(law.kind, *law.pack(), quad_energy(T_NODES))
    np.testing.assert_array_equal(kt_nodes, T_NODES)
    np.testing.assert_array_equal(law.energy(T_NODES), quad_energy(T_NODES))


def test_kernel_matches_numpy(pchip_law):
    law = pchip_law
    eps = np.linspace(*law.energy_range, 777)
    kt, _, ks = kernel_eval(law.kind, *law.pack(), eps)
    np.testing.assert_allclose(kt, law.temperature(eps), rtol=1e-14)
    np.testing.assert_allclose(ks, law.entropy(eps), rtol=1e-13, atol=1e-14)


# ------------------------------------------------------------------------- outside
def test_outside_the_table_nan_in_kernel(pchip_law):
    law = pchip_law
    lo, hi = law.energy_range
    bad = np.array([lo * (1 - 1e-12), hi * (1 + 1e-12), 0.0, -1.0, math.nan, math.inf])
    kt, kbeta, ks = kernel_eval(law.kind, *law.pack(), bad)
    assert np.isnan(kt).all() and np.isnan(kbeta).all() and np.isnan(ks).all()
    kt, _, _ = kernel_eval(law.kind, *law.pack(), np.array([lo, hi]))
    np.testing.assert_array_equal(kt, T_NODES[[0, -1]])


@pytest.mark.parametrize("method, value, symbol", [
    ("temperature", 0.5, "eps"), ("temperature", 1e3, "eps"), ("entropy", math.nan, "eps"),
    ("energy", 0.1, "T"), ("energy", 6.0, "T"), ("heat_capacity", -1.0, "T"),
])
def test_outside_the_table_raises_in_python(pchip_law, method, value, symbol):
    with pytest.raises(InputError, match=rf"{method}: {symbol} = .*outside the table \["):
        getattr(pchip_law, method)(np.array([1.0 if symbol == "T" else 5.0, value]))


# ------------------------------------------------------------------------- bad input
@pytest.mark.parametrize("temperature, energy, cv, match", [
    ([1, 2, 2, 3], [1, 2, 3, 4], None, r"temperature\[2\] = 2.0 <= temperature\[1\].*row 2"),
    ([1, 2, 3, 4], [1, 2, 2.5, 2.5], None, r"energy\[3\] = 2.5 <= energy\[2\].*row 3.*C_v > 0"),
    ([1, 2, 3], [3, 2, 1], None, r"energy\[1\]"),
    ([0, 1, 2], [0, 1, 2], None, r"temperature\[0\] = 0.0: temperatures must be > 0"),
    ([1, 2, 3], [1, 2], None, "temperature has 3 values but energy has 2"),
    ([1], [1], None, "at least 2 rows"),
    ([1, math.nan, 3], [1, 2, 3], None, r"temperature\[1\] = nan"),
    ([[1, 2], [3, 4]], [1, 2], None, "1-D"),
    ([1, 2, 3], [1, 2, 3], [1, 0, 1], r"heat_capacity\[1\] = 0.0: must be > 0"),
    ([1, 2, 3], [1, 2, 3], [1, 1], "heat_capacity has 2 values"),
    ([1, 2, 3], [1, 2, 3], [1, 8, 1], r"heat_capacity\[0\].*rows 0 and 1.*would decrease"),
])
def test_bad_tables_rejected(temperature, energy, cv, match):
    with pytest.raises(InputError, match=match):
        TabulatedLaw(temperature, energy, cv)


# ------------------------------------------------------------------------- file input
def test_from_file(tmp_path, pchip_law):
    path = tmp_path / "eos.txt"
    lines = ["# T  eps  (reduced units)", ""]
    lines += [f"{float(t)!r} {float(e)!r}  # node"
              for t, e in zip(T_NODES, quad_energy(T_NODES), strict=True)]
    path.write_text("\n".join(lines) + "\n")
    law = TabulatedLaw.from_file(path)
    eps = np.linspace(*pchip_law.energy_range, 101)
    np.testing.assert_array_equal(law.temperature(eps), pchip_law.temperature(eps))
    assert law.to_dict()["source"] == str(path)
    path3 = tmp_path / "eos3.txt"
    rows = zip(T_NODES, quad_energy(T_NODES), quad_cv(T_NODES), strict=True)
    path3.write_text("# T eps C_v\n" + "".join(
        f"{float(t)!r}, {float(e)!r}, {float(c)!r}\n" for t, e, c in rows))
    law3 = TabulatedLaw.from_file(path3)
    np.testing.assert_allclose(law3.temperature(quad_energy(T_NODES[:-1] + 0.05)),
                               T_NODES[:-1] + 0.05, rtol=1e-13)


@pytest.mark.parametrize("text, match", [
    ("# T eps\n1 1\n2 x\n", r"line 3: '2 x': expected real numbers"),
    ("# T eps\n1 1\n2 2 2 2\n", r"line 3: 4 columns"),
    ("1 1\n2 2 2\n", r"line 2: 3 columns, but the first data line has 2"),
    ("# only comments\n\n", "no data lines"),
    ("1 1\n2 inf\n", "line 2.*finite"),
    ("1 1\n2 0.5\n", r"energy\[1\] = 0.5 <= energy\[0\]"),
])
def test_from_file_errors_name_file_and_line(tmp_path, text, match):
    path = tmp_path / "bad.txt"
    path.write_text(text)
    with pytest.raises(InputError, match=match) as info:
        TabulatedLaw.from_file(path)
    assert "bad.txt" in str(info.value)


def test_from_file_missing(tmp_path):
    with pytest.raises(InputError, match=r"cannot read .*nope\.txt"):
        TabulatedLaw.from_file(tmp_path / "nope.txt")


# ------------------------------------------------------------------------- packing
def test_pack_layout_and_to_dict(pchip_law):
    row, table = pchip_law.pack()
    assert pchip_law.kind == TABULATED == 1
    assert row.shape == (NLAW,) and table.shape == (T_NODES.size, NTABLE_COLUMNS)
    assert row[0] == T_NODES.size
    assert (row[1], row[2]) == pchip_law.temperature_range
    assert (row[3], row[4]) == pchip_law.energy_range
    np.testing.assert_array_equal(table[:, 0], T_NODES)
    np.testing.assert_array_equal(table[:, 1], quad_energy(T_NODES))
    assert table[0, 2] == 0.0 and np.all(np.diff(table[:, 2]) > 0.0)
    assert np.all(table[:, 3] > 0.0)
    d = pchip_law.to_dict()
    assert d["law"] == "tabulated" and d["slopes"] == "pchip" and d["heat_capacity"] is None
    json.dumps(d)
    again = TabulatedLaw(d["temperature"], d["energy"], d["heat_capacity"])
    np.testing.assert_array_equal(again.pack()[1], table)


def test_callable_from_prange_loop(pchip_law):
    from dissipy.statelaws import IdealLaw, StateLaws

    laws = StateLaws({"A": IdealLaw(3.0), "B": pchip_law})
    kinds, rows, tables = laws.compile(["A", "B"])
    rng = np.random.default_rng(5)
    n = 2000
    typeid = rng.integers(0, 2, n)
    eps = np.where(typeid == 0, rng.uniform(0.1, 10, n),
                   rng.uniform(*pchip_law.energy_range, n))
    eps[:3] = [0.5, 1e3, math.nan]  # outside for B (or NaN)
    typeid[:3] = 1
    t, beta, s = kernel_prange(kinds, rows, tables, typeid, eps)
    assert np.isnan(t[:3]).all() and np.isnan(beta[:3]).all() and np.isnan(s[:3]).all()
    a, b = typeid == 0, (typeid == 1) & np.isfinite(t)
    assert b.sum() > 900
    np.testing.assert_allclose(t[a], eps[a] / 3.0, rtol=1e-15)
    np.testing.assert_allclose(t[b], pchip_law.temperature(eps[b]), rtol=1e-14)
    np.testing.assert_allclose(s[b], pchip_law.entropy(eps[b]), rtol=1e-13, atol=1e-14)
    ok = np.isfinite(t)
    np.testing.assert_allclose(beta[ok] * t[ok], 1.0, rtol=1e-15)
