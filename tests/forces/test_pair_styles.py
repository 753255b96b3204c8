"""Tests of the conservative pair-style kernels (soft, lj, exp6, table).

For each style:

* ``U`` from the kernel is compared with a slow NumPy reference written here from the formula
  (not calling the kernel);
* ``F = -dU/dr`` is checked against a 4th-order central finite difference of the kernel's own
  ``U`` (step ``h = 1e-4 r``, truncation ~ ``h^4 U^(5)``, far below the 1e-6 relative tolerance),
  and ``d2U/dr2`` against the same finite difference of the kernel's ``F``.

Sample points avoid places where the kernel is only C1 (the exp6 inner radius, table nodes),
where the finite difference of ``F`` is not meant to converge.
"""

import math

import numpy as np
import pytest

from dissipy.errors import InputError
from dissipy.forces.styles import exp6, lj, soft, table
from dissipy.forces.styles.exp6 import Exp6
from dissipy.forces.styles.lj import LennardJones
from dissipy.forces.styles.soft import SoftRepulsion
from dissipy.forces.styles.table import TabulatedPair, read_lammps_table


# --------------------------------------------------------------------------- helpers
def build(cls, params):
    """``(row, tables)`` of a one-type force with ``params`` for ('A', 'A')."""
    f = cls()
    f.params[("A", "A")] = params
    prm = f.compile(["A"])
    return prm[0, 0].copy(), f.tables()


def kernel(mod, r, row, tabs):
    """Kernel ``(U, F, d2U)`` at each of ``r`` as three arrays."""
    out = np.array([mod.evaluate(float(x), row, tabs) for x in np.atleast_1d(r)])
    return out[:, 0], out[:, 1], out[:, 2]


def fd(g, r, h):
    """4th-order central difference of ``g`` at ``r`` with steps ``h`` (arrays)."""
    return (-g(r + 2 * h) + 8 * g(r + h) - 8 * g(r - h) + g(r - 2 * h)) / (12 * h)


def check_derivatives(mod, row, tabs, r, rtol=1e-6):
    h = 1e-4 * r
    U = lambda x: kernel(mod, x, row, tabs)[0]  # noqa: E731
    F = lambda x: kernel(mod, x, row, tabs)[1]  # noqa: E731
    _, f, d2 = kernel(mod, r, row, tabs)
    # atol guards only the zero crossings of F (e.g. at a minimum of U)
    np.testing.assert_allclose(-fd(U, r, h), f, rtol=rtol, atol=rtol * 1e-3 * np.abs(f).max())
    np.testing.assert_allclose(-fd(F, r, h), d2, rtol=rtol, atol=rtol * 1e-3 * np.abs(d2).max())


# --------------------------------------------------------------------------- references
def u_soft(r, a, rc):
    return np.where(r < rc, 0.5 * a * rc * (1 - r / rc) ** 2, 0.0)


def u_lj_raw(r, eps, sig):
    return 4 * eps * ((sig / r) ** 12 - (sig / r) ** 6)


def u_exp6_raw(r, eps, alpha, rm):
    return eps / (alpha - 6) * (6 * np.exp(alpha * (1 - r / rm)) - alpha * (rm / r) ** 6)


def f_exp6_raw(r, eps, alpha, rm):
    """-dU/dr of the raw Exp-6, differentiated by hand."""
    return 6 * alpha * eps / (alpha - 6) * (np.exp(alpha * (1 - r / rm)) / rm - rm**6 / r**7)


def exp6_turnover(eps, alpha, rm):
    """r_max (F = 0 below r_m) by plain bisection on the hand-written force."""
    lo, hi = 1e-3 * rm, 7.0 / alpha * rm  # F < 0 at lo, > 0 at hi
    assert f_exp6_raw(lo, eps, alpha, rm) < 0 < f_exp6_raw(hi, eps, alpha, rm)
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if f_exp6_raw(mid, eps, alpha, rm) < 0:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


def u_exp6_guarded(r, eps, alpha, rm, rc, shift=True, r_inner=None, k=None):
    """Exp-6 with the documented quadratic wall below r_inner."""
    ri = exp6_turnover(eps, alpha, rm) if r_inner is None else r_inner
    if k is None:
        k = 3 * alpha**2 * eps / ((alpha - 6) * rm**2) * math.exp(alpha * (1 - ri / rm))
    us = u_exp6_raw(rc, eps, alpha, rm) if shift else 0.0
    ui = u_exp6_raw(ri, eps, alpha, rm)
    fi = max(f_exp6_raw(ri, eps, alpha, rm), 0.0)
    d = ri - r
    rs = np.maximum(r, ri)  # keep the unused branch finite
    return np.where(r <= ri, ui + fi * d + k * d * d, u_exp6_raw(rs, eps, alpha, rm)) - us


MORSE = dict(D=1.5, a=2.0, r0=1.0)


def morse(r, D, a, r0):
    """Morse ``(U, F, d2U, max |U''''| on r)`` in closed form."""
    e = np.exp(-a * (r - r0))
    u = D * (e * e - 2 * e)
    f = 2 * a * D * (e * e - e)
    d2 = D * a * a * (4 * e * e - 2 * e)
    m4 = np.max(np.abs(D * a**4 * (16 * e * e - 2 * e)))
    return u, f, d2, m4


# --------------------------------------------------------------------------- soft
def test_soft_against_reference_and_derivatives():
    a, rc = 25.0, 1.2
    row, tabs = build(SoftRepulsion, dict(a=a, r_cut=rc))
    r = np.linspace(0.01, 0.99 * rc, 57)
    u, f, d2 = kernel(soft, r, row, tabs)
    np.testing.assert_allclose(u, u_soft(r, a, rc), rtol=1e-13, atol=1e-14)
    check_derivatives(soft, row, tabs, r)
    assert soft.evaluate(rc, row, tabs)[0] == 0.0


# --------------------------------------------------------------------------- lj
@pytest.mark.parametrize("shift", [True, False])
def test_lj_against_reference_and_derivatives(shift):
    eps, sig = 1.3, 0.9
    row, tabs = build(LennardJones, dict(epsilon=eps, sigma=sig, shift=shift))
    rc = 2.5 * sig
    assert row[0] == pytest.approx(rc)
    r = np.linspace(0.8 * sig, 0.999 * rc, 73)
    u, f, d2 = kernel(lj, r, row, tabs)
    ref = u_lj_raw(r, eps, sig) - (u_lj_raw(rc, eps, sig) if shift else 0.0)
    np.testing.assert_allclose(u, ref, rtol=1e-12, atol=1e-14)
    check_derivatives(lj, row, tabs, r)


def test_shifted_lj_vanishes_at_cutoff():
    row, tabs = build(LennardJones, dict(epsilon=2.0, sigma=1.0, r_cut=3.0))
    u, f, _ = lj.evaluate(3.0, row, tabs)
    assert abs(u) < 1e-15
    assert f == pytest.approx(24 * 2.0 * (2 * 3.0**-13 - 3.0**-7) / 1.0, rel=1e-13)


# --------------------------------------------------------------------------- exp6
EXP6_CASES = {
    "default-guard": dict(epsilon=1.0, alpha=13.0, r_m=1.1),
    "user-guard": dict(epsilon=0.7, alpha=11.5, r_m=1.0, r_cut=2.0, shift=False,
                       r_inner=0.6, inner_stiffness=200.0),
}


def exp6_ref_kwargs(p):
    return dict(eps=p["epsilon"], alpha=p["alpha"], rm=p["r_m"], rc=p.get("r_cut", 2.5 * p["r_m"]),
                shift=p.get("shift", True), r_inner=p.get("r_inner"), k=p.get("inner_stiffness"))


@pytest.mark.parametrize("case", list(EXP6_CASES))
def test_exp6_against_reference_and_derivatives(case):
    p = EXP6_CASES[case]
    kw = exp6_ref_kwargs(p)
    row, tabs = build(Exp6, p)
    ri = row[5]
    r = np.concatenate([np.linspace(0.02, 0.97 * ri, 20), np.linspace(1.03 * ri, 0.999 * kw["rc"], 60)])
    u, f, d2 = kernel(exp6, r, row, tabs)
    np.testing.assert_allclose(u, u_exp6_guarded(r, **kw), rtol=1e-11, atol=1e-12)
    check_derivatives(exp6, row, tabs, r)
    # minimum -eps at r_m (shifted by U(r_c) when shift is on)
    shift = u_exp6_raw(kw["rc"], kw["eps"], kw["alpha"], kw["rm"]) if kw["shift"] else 0.0
    u_m, f_m, _ = exp6.evaluate(kw["rm"], row, tabs)
    assert u_m == pytest.approx(-kw["eps"] - shift, rel=1e-13)
    assert abs(f_m) < 1e-12


def test_exp6_turnover_radius_found():
    p = EXP6_CASES["default-guard"]
    row, _ = build(Exp6, p)
    r_max = exp6_turnover(p["epsilon"], p["alpha"], p["r_m"])
    assert row[5] == pytest.approx(r_max, rel=1e-12)   # default r_inner = r_max
    assert row[7] == pytest.approx(r_max, rel=1e-12)
    # it really is a maximum of the raw potential
    assert u_exp6_raw(r_max, 1.0, 13.0, 1.1) > u_exp6_raw(r_max * (1 + 1e-3), 1.0, 13.0, 1.1)
    assert u_exp6_raw(r_max, 1.0, 13.0, 1.1) > u_exp6_raw(r_max * (1 - 1e-3), 1.0, 13.0, 1.1)


@pytest.mark.parametrize("case", list(EXP6_CASES))
def test_exp6_guard_repulsive_finite_and_c1(case):
    row, tabs = build(Exp6, EXP6_CASES[case])
    ri, k = row[5], row[6]
    r = np.concatenate([[0.0, 1e-300, 1e-12], np.geomspace(1e-6, ri, 200, endpoint=False)])
    u, f, d2 = kernel(exp6, r, row, tabs)
    assert np.all(np.isfinite(u)) and np.all(np.isfinite(f)) and np.all(np.isfinite(d2))
    assert np.all(f[1:] > 0.0)            # repulsive on (0, r_inner)
    assert u[0] >= u[1] and np.all(np.diff(u[1:]) < 0.0)   # U increases monotonically as r -> 0
    u_i, f_i, _ = exp6.evaluate(ri, row, tabs)
    assert f_i >= 0.0                     # = 0 for the default r_inner = r_max (U is maximal)
    # continuity at r_inner: jumps over [ri - d, ri + d] shrink like the interval
    _, _, d2_out = exp6.evaluate(ri * (1 + 1e-6), row, tabs)
    curv = 2 * k + abs(d2_out)
    for d in (1e-6 * ri, 1e-9 * ri):
        u_lo, f_lo, _ = exp6.evaluate(ri - d, row, tabs)
        u_hi, f_hi, _ = exp6.evaluate(ri + d, row, tabs)
        assert abs(u_lo - u_hi) <= 2 * d * (abs(f_i) + curv * d) * 1.01 + 1e-14 * abs(u_i)
        assert abs(f_lo - f_hi) <= curv * d * 1.01 + 1e-12 * curv * ri
    # the wall force is exactly F_i + 2 k (r_inner - r)
    np.testing.assert_allclose(f[3:], f_i + 2 * k * (ri - r[3:]), rtol=1e-12)


def test_exp6_shift_zero_at_cutoff():
    row, tabs = build(Exp6, dict(epsilon=2.0, alpha=14.0, r_m=1.0, r_cut=2.2))
    assert abs(exp6.evaluate(2.2, row, tabs)[0]) < 1e-15


# --------------------------------------------------------------------------- table
def morse_table_params(n, lo=0.6, hi=3.0, with_force=True):
    r = np.linspace(lo, hi, n)
    u, f, _, _ = morse(r, **MORSE)
    return dict(r=r, U=u, F=f) if with_force else dict(r=r, U=u)


def sample_mid_cells(row, n_cells_skip=1):
    """Points at fractions of each grid cell, away from the nodes."""
    rmin, dr, n = row[2], row[3], int(row[4])
    k = np.arange(n_cells_skip, n - 1 - n_cells_skip)
    t = np.array([0.17, 0.5, 0.83])
    return (rmin + dr * (k[:, None] + t[None, :])).ravel()


@pytest.mark.parametrize("with_force", [True, False])
def test_table_reproduces_morse(with_force):
    n = 241
    row, tabs = build(TabulatedPair, morse_table_params(n, with_force=with_force))
    h = row[3]
    assert row[0] == pytest.approx(3.0) and row[2] == pytest.approx(0.6)
    assert h == pytest.approx(2.4 / (n - 1)) and int(row[4]) == n
    r = np.linspace(0.6, 2.999, 400)
    u, f, d2 = kernel(table, r, row, tabs)
    u_ex, f_ex, d2_ex, m4 = morse(r, **MORSE)
    if with_force:
        # cubic Hermite interpolation of exact (U, U') data: classical error bounds
        tol_u, tol_f, tol_d2 = h**4 / 384 * m4, math.sqrt(3) / 216 * h**3 * m4, h**2 / 12 * m4
    else:
        # U-only: F from a not-a-knot cubic spline (O(h^3) at the nodes, larger constant near
        # the ends) then Hermite interpolation; allow a generous constant 1
        tol_u, tol_f, tol_d2 = h**4 * m4, h**3 * m4, h**2 * m4
    assert np.max(np.abs(u - u_ex)) <= tol_u
    assert np.max(np.abs(f - f_ex)) <= tol_f
    assert np.max(np.abs(d2 - d2_ex)) <= tol_d2


def test_table_nonuniform_input_is_resampled():
    x = np.linspace(0.0, 1.0, 150)
    r = 0.6 + 2.4 * x**1.5                       # finer near the repulsive core
    u, f, _, m4 = morse(r, **MORSE)
    row, tabs = build(TabulatedPair, dict(r=r, U=u, F=f))
    h_in = np.diff(r).max()
    assert row[3] <= np.diff(r).min() * (1 + 1e-12)     # grid as fine as the finest input spacing
    s = np.linspace(0.6, 2.999, 300)
    ut, ft, _ = kernel(table, s, row, tabs)
    ue, fe, _, _ = morse(s, **MORSE)
    assert np.max(np.abs(ut - ue)) <= h_in**4 / 384 * m4 * 2   # input interpolation + resampling
    assert np.max(np.abs(ft - fe)) <= math.sqrt(3) / 216 * h_in**3 * m4 * 2


def test_table_derivatives_are_exact_for_the_interpolant():
    row, tabs = build(TabulatedPair, morse_table_params(61))
    r = sample_mid_cells(row)
    check_derivatives(table, row, tabs, r)
    # the node values are returned exactly
    r_nodes = row[2] + row[3] * np.arange(1, int(row[4]) - 1, 7)
    u, f, _ = kernel(table, r_nodes, row, tabs)
    u_ex, f_ex, _, _ = morse(r_nodes, **MORSE)
    np.testing.assert_allclose(u, u_ex, rtol=1e-12, atol=1e-13)
    np.testing.assert_allclose(f, f_ex, rtol=1e-12, atol=1e-12)


def test_table_below_rmin_linear_extrapolation_and_smaller_cutoff():
    p = morse_table_params(121)
    p["r_cut"] = 2.5
    row, tabs = build(TabulatedPair, p)
    assert row[0] == 2.5
    u0, f0, _ = table.evaluate(0.6, row, tabs)
    for r in (0.0, 0.3, 0.59):
        u, f, d2 = table.evaluate(r, row, tabs)
        assert u == pytest.approx(u0 + f0 * (0.6 - r), rel=1e-14)
        assert f == f0 and d2 == 0.0


def test_table_two_pairs_share_one_array():
    f = TabulatedPair()
    f.params[("A", "A")] = morse_table_params(50)
    f.params[("A", "B")] = morse_table_params(80)
    f.params[("B", "B")] = morse_table_params(50)       # same data as (A, A): one table
    prm = f.compile(["A", "B"])
    tabs = f.tables()
    assert tabs.shape == (2, 80, 2)
    assert prm[0, 0, 1] == prm[1, 1, 1] != prm[0, 1, 1]
    assert prm[0, 1, 4] == 80 and prm[0, 0, 4] == 50
    r = 1.234
    u_ab = table.evaluate(r, prm[0, 1], tabs)[0]
    u_aa = table.evaluate(r, prm[0, 0], tabs)[0]
    assert u_ab == pytest.approx(morse(r, **MORSE)[0], abs=1e-5)
    assert u_aa == pytest.approx(morse(r, **MORSE)[0], abs=1e-4)


def write_lammps_table(path, sections):
    """Write ``{keyword: (r, U, F, header)}`` in the LAMMPS pair_style table format."""
    with open(path, "w") as fh:
        fh.write("# DATE: test  UNITS: lj  CONTRIBUTOR: dissipy tests\n# a Morse table\n\n")
        for kw, (r, u, f, header) in sections.items():
            fh.write(f"{kw}\n{header}\n\n")
            for i, (a, b, c) in enumerate(zip(r, u, f), 1):
                fh.write(f"{i} {a:.17g} {b:.17g} {c:.17g}\n")
            fh.write("\n")


def test_table_from_lammps_file_matches_arrays(tmp_path):
    n = 101
    p = morse_table_params(n)
    rsq = np.sqrt(np.linspace(0.6**2, 3.0**2, n))
    u2, f2, _, _ = morse(rsq, **MORSE)
    path = tmp_path / "morse.table"
    write_lammps_table(path, {
        "OTHER": (rsq, u2, f2, f"N {n} RSQ 0.6 3.0"),
        "MORSE": (p["r"], p["U"], p["F"], f"N {n} R 0.6 3.0"),
    })
    r, u, f = read_lammps_table(path, "MORSE")
    np.testing.assert_allclose(r, p["r"], rtol=1e-14)
    np.testing.assert_array_equal(u, p["U"])
    np.testing.assert_array_equal(f, p["F"])
    r2, _, _ = read_lammps_table(path, "OTHER")
    np.testing.assert_allclose(r2, rsq, rtol=1e-14)

    row_a, tabs_a = build(TabulatedPair, p)
    row_f, tabs_f = build(TabulatedPair, dict(file=str(path), keyword="MORSE"))
    np.testing.assert_allclose(row_f, row_a, rtol=1e-14)
    s = np.linspace(0.5, 2.99, 97)
    for got, want in zip(kernel(table, s, row_f, tabs_f), kernel(table, s, row_a, tabs_a)):
        np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-13)


def test_lammps_reader_errors_name_file_and_line(tmp_path):
    r = np.linspace(1.0, 2.0, 5)
    path = tmp_path / "t.table"
    write_lammps_table(path, {"PAIR": (r, -r, r, "N 5 R 1.0 2.0")})
    with pytest.raises(InputError, match=r"keyword 'NOPE' not found; sections in the file: \['PAIR'\]"):
        read_lammps_table(path, "NOPE")
    lines = path.read_text().splitlines()
    bad = next(i for i, s in enumerate(lines) if s.startswith("3 "))
    lines[bad] = "3 1.5 oops 1.5"
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(InputError, match=rf"t\.table', line {bad + 1}: non-numeric"):
        read_lammps_table(path, "PAIR")
    lines[bad] = "3 1.5 -1.5"
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(InputError, match=rf"line {bad + 1}: expected 4 columns"):
        read_lammps_table(path, "PAIR")
    path.write_text("PAIR\nN 5 R 1.0 2.0\n\n1 1.0 0 0\n2 1.25 0 0\n")
    with pytest.raises(InputError, match="N = 5 but only 2 rows follow"):
        read_lammps_table(path, "PAIR")
    with pytest.raises(InputError, match="cannot be read"):
        read_lammps_table(tmp_path / "missing.table", "PAIR")
