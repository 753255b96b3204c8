"""Ideal law ``T = eps / C_v``, ``s = C_v ln eps``: kernel (dispatch) against NumPy."""

import math

import numpy as np
import pytest

from dissipy.errors import InputError
from dissipy.statelaws import IdealLaw, StateLaws, dispatch
from dissipy.statelaws.base import NLAW, NTABLE_COLUMNS
from dissipy.statelaws.ideal import IDEAL
from law_kernels import kernel_eval  # tests/statelaws/law_kernels.py


@pytest.mark.parametrize("cv", [0.5, 1.0, 10.0, 250.0])
def test_kernel_matches_numpy(cv):
    law = IdealLaw(heat_capacity=cv)
    row, table = law.pack()
    eps = np.logspace(-6, 6, 97)
    t, beta, s = kernel_eval(law.kind, row, table, eps)
    np.testing.assert_allclose(t, law.temperature(eps), rtol=1e-15)
    np.testing.assert_allclose(beta, 1.0 / law.temperature(eps), rtol=1e-15)
    np.testing.assert_allclose(s, law.entropy(eps), rtol=1e-14, atol=1e-14)
    np.testing.assert_allclose(law.energy(law.temperature(eps)), eps, rtol=1e-15)
    np.testing.assert_array_equal(law.heat_capacity(eps), cv)


def test_nan_for_nonpositive_energy():
    law = IdealLaw(heat_capacity=3.0)
    row, table = law.pack()
    t, beta, s = kernel_eval(law.kind, row, table, np.array([0.0, -1e-300, -2.0, math.nan]))
    assert np.isnan(t).all() and np.isnan(beta).all() and np.isnan(s).all()


def test_pack_and_to_dict():
    law = IdealLaw(heat_capacity=7.5)
    row, table = law.pack()
    assert law.kind == IDEAL == 0
    assert row.shape == (NLAW,) and row[0] == 7.5 and not row[1:].any()
    assert table.shape == (0, NTABLE_COLUMNS)
    assert law.to_dict() == {"law": "ideal", "heat_capacity": 7.5}


@pytest.mark.parametrize("bad", [0.0, -1.0, math.nan, math.inf, "ten"])
def test_invalid_heat_capacity(bad):
    with pytest.raises(InputError, match=r"IdealLaw\.heat_capacity"):
        IdealLaw(heat_capacity=bad)


def test_state_laws_compile_pads_tables():
    laws = StateLaws({"A": IdealLaw(2.0), "B": IdealLaw(5.0)})
    kind, rows, tables = laws.compile(["A", "B"])
    assert kind.tolist() == [IDEAL, IDEAL]
    assert rows[:, 0].tolist() == [2.0, 5.0]
    assert tables.shape[0] == 2 and tables.shape[2] == NTABLE_COLUMNS


def test_unknown_kind_gives_nan():
    row = np.zeros(NLAW)
    table = np.zeros((2, NTABLE_COLUMNS))
    t, beta, s = kernel_eval(99, row, table, np.array([1.0]))
    assert np.isnan(t[0]) and np.isnan(beta[0]) and np.isnan(s[0])
