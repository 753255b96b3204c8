"""The colouring of single-cell GPU sweep tasks: disjoint footprints, a partition of the cells.

Checked exhaustively (every pair of cells of every colour) on grids with counts that divide
the periods 3, 3, 2 and awkward ones (3, 4, 5, 7), periodic or not; the footprint is built
independently from the half stencil of :func:`dissipy.neighbor.cells.stencil_table` (the
cells a task reads and writes).
"""

import itertools

import numpy as np
import pytest

from dissipy.errors import InputError
from dissipy.gpu.colouring import axis_colours, cell_colours, colour_schedule, footprint
from dissipy.neighbor.cells import stencil_table

GRIDS = [(3, 3, 3), (4, 4, 4), (5, 5, 5), (7, 7, 7), (3, 4, 5), (7, 5, 4), (6, 6, 4),
         (9, 3, 8), (5, 7, 3)]
PERIODIC = [(True, True, True), (False, False, False), (True, False, True), (False, True, False)]


def _stencil_footprints(ncell, periodic):
    """Footprint of every cell from the stencil table (the cell and its half-stencil cells)."""
    table, _, _, half = stencil_table(np.array(ncell), np.array(periodic), np.ones(3))
    assert half
    return [set(int(x) for x in row if x >= 0) for row in table]


@pytest.mark.parametrize("ncell", GRIDS)
@pytest.mark.parametrize("periodic", PERIODIC)
def test_colours_have_disjoint_footprints(ncell, periodic):
    cells, start = colour_schedule(ncell, periodic)
    total = int(np.prod(ncell))
    # a partition: every cell exactly once, colours non-empty
    assert sorted(cells.tolist()) == list(range(total))
    assert start[0] == 0 and start[-1] == total
    assert np.all(np.diff(start) > 0)
    feet = _stencil_footprints(ncell, periodic)
    for c in range(total):
        assert footprint(c, ncell, periodic) == feet[c]
    for k in range(start.shape[0] - 1):
        members = cells[start[k]:start[k + 1]]
        assert np.all(np.diff(members) > 0)  # increasing cell index
        for a, b in itertools.combinations(members.tolist(), 2):
            assert not (feet[a] & feet[b]), (ncell, periodic, k, a, b)


def test_colour_counts():
    """Counts that divide give the period 3 x 3 x 2; others take a few colours more."""
    assert cell_colours((6, 9, 4), (True, True, True))[1] == 18
    assert cell_colours((4, 4, 4), (True, True, True))[1] == 4 * 4 * 2
    assert cell_colours((7, 7, 7), (True, True, True))[1] == 4 * 4 * 3  # z: blocks 2, 2, 3
    assert cell_colours((5, 5, 5), (False, False, False))[1] == 18
    assert axis_colours(8, 3, True).tolist() == [0, 1, 2, 3, 0, 1, 2, 3]
    assert axis_colours(7, 3, True).tolist() == [0, 1, 2, 0, 1, 2, 3]


def test_small_grid_refused():
    with pytest.raises(InputError, match="at least 3"):
        cell_colours((2, 5, 5), (True, True, True))
