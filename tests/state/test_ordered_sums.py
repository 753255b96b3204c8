"""Block-by-block sums (dissipy.state.ordered_sums): by hand on a few rows, and the same
bits whatever set of blocks a process owns once the owners' sums are joined."""

import numpy as np

from dissipy.state.ordered_sums import (add_block_power, ordered_total, block_energies)

ROWS = np.array([0, 2, 2, 5])  # three blocks: rows 0-1, none, rows 2-4


def test_block_energies_by_hand():
    m = np.array([1.0, 2.0, 1.0, 3.0, 0.5])
    v = np.array([[1.0, 0, 0], [0, 1.0, 1.0], [2.0, 0, 0], [0, 0, 1.0], [1.0, 1.0, 1.0]])
    eps = np.array([0.5, 1.5, 2.0, 3.0, 4.0])
    kin, internal = np.full(3, 9.0), np.full(3, 9.0)
    block_energies(m, v, eps, ROWS, np.ones(3, bool), kin, internal)
    assert kin.tolist() == [1.0 + 2.0 * 2, 0.0, 4.0 + 3.0 + 0.5 * 3]
    assert internal.tolist() == [2.0, 0.0, 9.0]
    block_energies(m, v, eps, ROWS, np.array([True, True, False]), kin, internal)
    assert kin.tolist() == [5.0, 0.0, 0.0]  # a block not owned counts 0


def test_owners_joined_give_the_bits_of_one_owner():
    rng = np.random.default_rng(4)
    f, v = rng.normal(size=(5, 3)), rng.normal(size=(5, 3))
    whole = np.zeros(3)
    add_block_power(f, v, ROWS, 0.1, np.ones(3, bool), whole)
    parts = [np.zeros(3), np.zeros(3)]
    add_block_power(f, v, ROWS, 0.1, np.array([True, False, False]), parts[0])
    add_block_power(f, v, ROWS, 0.1, np.array([False, True, True]), parts[1])
    joined = parts[0] + parts[1]
    assert joined.tobytes() == whole.tobytes()
    expected = 0.1 * sum(float(f[i] @ v[i]) for i in (2, 3, 4))
    assert np.isclose(whole[2], expected, rtol=1e-14)


def test_ordered_total_adds_in_order():
    values = [1e16, 1.0, -1e16, 1.0]
    assert ordered_total(values) == ((1e16 + 1.0) - 1e16) + 1.0  # not math.fsum's 2.0
    assert ordered_total([]) == 0.0
