"""Fills made in pieces (:mod:`dissipy.state.fill_rows`): the rows a selection keeps are
those of the whole build, bit for bit, whatever the chunk size; NumPy's sums reproduced."""

import numpy as np
import pytest

import dissipy as dp
from dissipy.errors import InputError
from dissipy.state.builders import lattice_state, random_state
from dissipy.state.fill_rows import lattice_rows, numpy_pairwise_total, random_rows

FIELDS = ("positions", "velocities", "masses", "typeid", "tags", "image", "forces")
BOX = dp.Box((7.0, 5.0, 6.3), lo=(-1.0, 0.5, 2.0))
KINDS = [dict(types=["A"]),
         dict(types=["A", "B", "C"], fractions=[0.5, 0.3, 0.2], masses=[1.0, 2.5, 0.7]),
         dict(types=["A", "B"], masses=[2.0, 2.0])]


def _equal(state, whole, keep):
    for f in FIELDS:
        a, b = getattr(state, f), getattr(whole, f)[keep]
        assert a.dtype == b.dtype and a.shape == b.shape and a.tobytes() == b.tobytes(), f


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("chunk", [7, 1000, 1 << 16])
def test_random_rows_are_the_rows_of_random_state(kind, chunk):
    whole = random_state(BOX, density=3.0, seed=11, temperature=1.3, **kind)
    src = random_rows(BOX, density=3.0, seed=11, temperature=1.3, **kind)
    assert src.n == whole.n
    _equal(src.rows(lambda p: np.ones(len(p), bool), chunk=chunk), whole, slice(None))
    keep = whole.positions[:, 1] < 2.0
    _equal(src.rows(lambda p: p[:, 1] < 2.0, chunk=chunk), whole, keep)


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("lattice", ["sc", "bcc", "fcc"])
def test_lattice_rows_are_the_rows_of_lattice_state(kind, lattice):
    whole = lattice_state(BOX, (4, 3, 5), lattice, seed=3, **kind)
    src = lattice_rows(BOX, (4, 3, 5), lattice, seed=3, **kind)
    keep = whole.positions[:, 2] > 4.0
    _equal(src.rows(lambda p: p[:, 2] > 4.0, chunk=17), whole, keep)


def test_the_checks_of_the_whole_builders():
    with pytest.raises(InputError, match="fractions"):
        random_rows(BOX, n=10, types=["A", "B"], fractions=[0.2, 0.2], seed=1)
    with pytest.raises(InputError, match="exactly one"):
        random_rows(BOX, seed=1)
    with pytest.raises(InputError, match="lattice"):
        lattice_rows(BOX, 3, "hcp", seed=1)


@pytest.mark.parametrize("n", [0, 1, 7, 8, 9, 127, 128, 129, 255, 1000, 8193, 300_001])
def test_pairwise_total_is_numpys_sum(n):
    a = np.random.default_rng(n).random(n) * np.exp(np.random.default_rng(1).normal(size=n) * 4)
    assert numpy_pairwise_total(n, lambda lo, hi: a[lo:hi]) == np.sum(a)
    c = np.full(n, 1.7)
    assert numpy_pairwise_total(n, lambda lo, hi: c[lo:hi], constant=True) == np.sum(c)


@pytest.mark.parametrize("chunk", [5, 1 << 16])
def test_canonical_internal_energies_of_some_rows_are_those_of_the_whole_draw(chunk):
    from dissipy.state import builders
    from dissipy.statelaws import BoseEinsteinLaw, IdealLaw, StateLaws

    laws = StateLaws({"A": IdealLaw(10.0),
                      "B": BoseEinsteinLaw([1.0, 3.0, 7.0], rotational_dof=3)})
    kind = dict(types=["A", "B"], fractions=[0.6, 0.4], masses=[1.0, 2.0])
    temps = {"A": 2.0, "B": 1.5}
    whole = random_state(BOX, density=3.0, seed=3, **kind)
    builders.set_internal_temperature(whole, laws, temps, seed=99)
    src = random_rows(BOX, density=3.0, seed=3, **kind)
    src.keep_codes = True
    part = src.rows(lambda p: p[:, 0] < 2.5)
    keep = whole.positions[:, 0] < 2.5
    eps = builders._canonical_rows(part, laws, temps, 99, src.codes, chunk=chunk)
    assert 0 < part.n < whole.n
    assert eps.tobytes() == whole.internal_energy[keep].tobytes()
