"""Verlet half list vs an O(N^2) minimum-image reference; sorting, permutation, rebuild logic.

Everything goes through ``NeighborList.build(state, box)`` and its ``nbr``/``count`` arrays:
``nbr[i, :count[i]]`` are the rows paired with row ``i``, each unordered pair within
``r_list = r_cut + skin`` exactly once (cells.py / verlet.py docstrings).

The box cases cover the two stencil modes of :func:`dissipy.neighbor.cells.stencil_table`:
"half" (>= 3 cells on every axis, 13 forward neighbour cells) and "full, j > i" (fewer than
3 cells on some axis, where the periodic wrap would visit a cell twice), with periodic and
non-periodic axes and a box whose lower corner is not the origin.
"""

import numpy as np
import pytest

import dissipy as dp
from dissipy.errors import SimulationError
from dissipy.neighbor import NeighborList

R_CUT, SKIN = 1.0, 0.4
R_LIST = R_CUT + SKIN

BOXES = {
    # name: (Box, n)
    "many_cells": (dp.Box.cubic(5.6), 400),                       # 4 x 3 x 4 cells
    "three_cells": (dp.Box.cubic(4.3), 240),                      # exactly 3 per axis
    "two_cells": (dp.Box.cubic(3.0), 80),                         # 2 x 2 x 2 (wrap duplicates)
    "one_cell": (dp.Box.cubic(2.5), 45),                          # a single cell
    "mixed_few": (dp.Box((8.4, 2.9, 4.3)), 300),                  # 6 x 2 x 3
    "nonperiodic_z_many": (dp.Box.cubic(5.6, periodic=(True, True, False)), 400),
    "nonperiodic_x_few": (dp.Box((2.9, 5.7, 4.4), periodic=(False, True, True)), 200),
    "all_nonperiodic": (dp.Box((3.0, 4.5, 2.0), periodic=(False, False, False)), 80),
    "shifted_lo": (dp.Box((5.6, 4.4, 3.0), lo=(-2.0, 1.5, 0.25)), 250),
}


def listed_pairs(nl):
    """All ``(min(i, j), max(i, j))`` of the list, in list order (duplicates kept)."""
    out = []
    for i in range(len(nl.count)):
        for j in nl.nbr[i, :nl.count[i]].tolist():
            out.append((min(i, j), max(i, j)))
    return out


def expected_cells(positions, box):
    """Cell index of every row, grid of edge >= r_list (cells.py): ``cx + nx (cy + ny cz)``.

    With >= 3 cells on every axis the grid is coloured (``cells.colourable_grid``): a
    periodic y axis gets a multiple of 3 cells, a periodic z axis a multiple of 2 (of 3 when
    that would leave fewer than 3), by enlarging the cells.
    """
    ncell = np.maximum(1, np.floor(np.asarray(box.lengths) / R_LIST).astype(int))
    if np.all(ncell >= 3):
        if box.periodic[1]:
            ncell[1] -= ncell[1] % 3
        if box.periodic[2]:
            ncell[2] = ncell[2] - ncell[2] % 2 if ncell[2] >= 4 else ncell[2] - ncell[2] % 3
    k = np.floor((positions - box.lo_array) / box.L * ncell).astype(int)
    k = np.clip(k, 0, ncell - 1)
    return k[:, 0] + ncell[0] * (k[:, 1] + ncell[1] * k[:, 2])


def displaced_copy(state, box, seed):
    """The state with periodic coordinates moved by whole box lengths (image counters adjusted)."""
    rng = np.random.default_rng(seed)
    shift = rng.integers(-2, 3, size=state.positions.shape)
    shift[:, ~box.periodic_array] = 0
    return dp.State(state.positions + shift * box.L, state.velocities, state.masses,
                    state.typeid, state.type_names, tags=state.tags,
                    image=state.image - shift)


@pytest.fixture(params=sorted(BOXES))
def case(request, random_state_factory):
    box, n = BOXES[request.param]
    state = random_state_factory(box, n, seed=11, types=("A", "B"), masses=[1.0, 2.5])
    return box, state


def test_half_list_equals_brute_force(case, numpy_pairs_within):
    box, state = case
    nl = NeighborList(R_CUT, SKIN)
    nl.build(state, box)
    pairs = listed_pairs(nl)
    assert all(i != j for i, j in pairs), "a row paired with itself"
    assert len(pairs) == len(set(pairs)), "some pair is listed twice"
    ref = numpy_pairs_within(state.positions, box, R_LIST)
    assert len(ref) > 0
    assert set(pairs) == ref, (f"missing {sorted(ref - set(pairs))[:5]}, "
                               f"extra {sorted(set(pairs) - ref)[:5]}")
    assert nl.count.shape == (state.n,)
    assert nl.nbr.shape[0] == state.n and nl.nbr.shape[1] >= nl.count.max()


def test_rows_sorted_by_cell_then_tag(case):
    box, state = case
    NeighborList(R_CUT, SKIN).build(state, box)
    cell = expected_cells(state.positions, box)
    order = np.lexsort((state.tags, cell))
    np.testing.assert_array_equal(order, np.arange(state.n))


def test_build_permutes_every_field_consistently(case):
    box, state0 = case
    rng = np.random.default_rng(5)
    state = displaced_copy(state0, box, seed=3)
    state.forces = rng.normal(size=(state.n, 3))
    state.internal_energy = rng.uniform(1, 2, size=state.n)  # an optional field rides along
    before = state.copy()
    unwrapped0 = before.unwrapped_positions(box)
    perm = NeighborList(R_CUT, SKIN).build(state, box)

    # the returned permutation maps new rows to old rows
    np.testing.assert_array_equal(state.tags, before.tags[perm])
    row_of_tag = {t: k for k, t in enumerate(before.tags.tolist())}
    old = np.array([row_of_tag[t] for t in state.tags.tolist()])
    for name in ("velocities", "masses", "typeid", "forces", "internal_energy"):
        np.testing.assert_array_equal(getattr(state, name), getattr(before, name)[old], name)
    # positions changed only by whole box lengths, and the image counters absorbed them
    np.testing.assert_allclose(state.unwrapped_positions(box), unwrapped0[old],
                               rtol=0, atol=1e-12)
    k = np.rint((state.positions - before.positions[old]) / box.L)
    np.testing.assert_allclose(state.positions, before.positions[old] + k * box.L, atol=1e-12)
    np.testing.assert_array_equal(state.image, before.image[old] - k.astype(np.int32))
    # wrapped into the box on periodic axes, untouched on the others
    lo, hi = box.lo_array, box.lo_array + box.L
    per = box.periodic_array
    assert np.all(state.positions[:, per] >= lo[per] - 1e-12)
    assert np.all(state.positions[:, per] < hi[per] + 1e-12)
    np.testing.assert_array_equal(state.positions[:, ~per], before.positions[old][:, ~per])


def test_order_is_canonical(case):
    """Building from a row-permuted copy of the same state gives the same rows and list."""
    box, state = case
    rng = np.random.default_rng(9)
    shuffled = state.copy()
    shuffled.permute(rng.permutation(state.n))
    shuffled = displaced_copy(shuffled, box, seed=4)  # also: stored in other periodic images
    nl_a, nl_b = NeighborList(R_CUT, SKIN), NeighborList(R_CUT, SKIN)
    nl_a.build(state, box)
    nl_b.build(shuffled, box)
    np.testing.assert_array_equal(shuffled.tags, state.tags)
    np.testing.assert_allclose(shuffled.positions, state.positions, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(shuffled.velocities, state.velocities)
    np.testing.assert_array_equal(nl_b.count, nl_a.count)
    for i in range(state.n):
        np.testing.assert_array_equal(nl_b.nbr[i, :nl_b.count[i]], nl_a.nbr[i, :nl_a.count[i]])


def _min_image_like_the_kernel(d, length, periodic):
    """``dissipy.state.geometry.min_image``: one shift when ``|d| > L/2`` (periodic axes)."""
    if not periodic:
        return d
    return np.where(d > 0.5 * length, d - length, np.where(d < -0.5 * length, d + length, d))


@pytest.mark.parametrize("name", ["two_cells", "one_cell", "mixed_few", "nonperiodic_x_few",
                                  "all_nonperiodic"])
def test_small_grid_list_order(name, random_state_factory):
    """Fewer than 3 cells on some axis (the "full, j > i" stencil): row ``i`` lists, cell by
    cell in the stencil table's column order and by row within a cell, the rows ``j > i``
    with ``r^2 < r_list^2`` (squared distance summed as the kernel does): the order the pair
    loops accumulate in, which the list build must keep."""
    from dissipy.neighbor.cells import cell_grid, colourable_grid, stencil_table

    box, n = BOXES[name]
    state = random_state_factory(box, n, seed=5)
    nl = NeighborList(R_CUT, SKIN)
    nl.build(state, box)
    ncell, _ = colourable_grid(cell_grid(box.lengths, R_LIST), box.periodic)
    table, _, _, half = stencil_table(ncell, box.periodic, box.lengths)
    assert not half
    cell = expected_cells(state.positions, box)
    q, L = state.positions, box.L
    for i in range(state.n):
        want = []
        for cj in table[cell[i]]:
            if cj < 0:
                continue
            js = np.nonzero(cell == cj)[0]
            js = js[js > i]
            d = [_min_image_like_the_kernel(q[i, a] - q[js, a], L[a], box.periodic[a])
                 for a in range(3)]
            r2 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2]
            want += js[r2 < R_LIST ** 2].tolist()
        assert nl.nbr[i, :nl.count[i]].tolist() == want, f"row {i}"


def test_rebuild_of_sorted_state_is_identity(case):
    box, state = case
    nl = NeighborList(R_CUT, SKIN)
    nl.build(state, box)
    tags = state.tags.copy()
    pairs = set(listed_pairs(nl))
    perm = nl.build(state, box)
    np.testing.assert_array_equal(perm, np.arange(state.n))
    np.testing.assert_array_equal(state.tags, tags)
    assert set(listed_pairs(nl)) == pairs
    assert nl.builds == 2


@pytest.mark.parametrize("name", ["many_cells", "two_cells"])
def test_capacity_overflow_grows_and_is_still_right(name, random_state_factory,
                                                    numpy_pairs_within):
    box, n = BOXES[name]
    state = random_state_factory(box, n, seed=21)
    nl = NeighborList(R_CUT, SKIN)
    nl.capacity = 1  # far too small: the build must grow the buffer and rebuild
    nl.build(state, box)
    assert nl.capacity >= nl.count.max() > 1
    pairs = listed_pairs(nl)
    assert len(pairs) == len(set(pairs))
    assert set(pairs) == numpy_pairs_within(state.positions, box, R_LIST)


def test_capacity_grows_when_the_system_gets_denser(random_state_factory, numpy_pairs_within):
    box = dp.Box.cubic(5.6)
    nl = NeighborList(R_CUT, SKIN)
    nl.build(random_state_factory(box, 20, seed=1), box)   # sparse: small capacity estimate
    dense = random_state_factory(box, 500, seed=2)
    nl.build(dense, box)
    assert nl.nbr.shape[0] == 500
    assert set(listed_pairs(nl)) == numpy_pairs_within(dense.positions, box, R_LIST)


def test_needs_rebuild_after_half_skin_displacement(random_state_factory):
    box = dp.Box.cubic(5.6)
    state = random_state_factory(box, 200, seed=3)
    nl = NeighborList(R_CUT, SKIN)
    assert nl.needs_rebuild(state)  # never built
    nl.build(state, box)
    assert not nl.needs_rebuild(state)
    state.positions[17, 1] += 0.49 * SKIN
    state.positions[3] += 0.2 * SKIN
    assert not nl.needs_rebuild(state)
    state.positions[17, 1] += 0.02 * SKIN  # now 0.51 skin from where it was at the build
    assert nl.needs_rebuild(state)
    nl.build(state, box)
    assert not nl.needs_rebuild(state)
    # a particle count change also forces a rebuild
    assert nl.needs_rebuild(random_state_factory(box, 150, seed=4))


def test_positions_on_nonperiodic_walls_are_kept(random_state_factory, numpy_pairs_within):
    box = dp.Box((4.4, 4.4, 3.0), periodic=(True, True, False), lo=(0.0, 0.0, -1.0))
    state = random_state_factory(box, 120, seed=8)
    state.positions[0, 2] = box.lo[2]
    state.positions[1, 2] = box.hi[2]
    state.positions[2] = state.positions[1] + [0.3, 0.0, 0.0]  # pair on the upper wall
    state.positions[2, 2] = box.hi[2]
    nl = NeighborList(R_CUT, SKIN)
    nl.build(state, box)
    assert set(listed_pairs(nl)) == numpy_pairs_within(state.positions, box, R_LIST)
    assert sorted(state.positions[:, 2].tolist())[-2:] == [box.hi[2], box.hi[2]]


@pytest.mark.parametrize("where", ["above", "below"])
def test_particle_outside_nonperiodic_axis_raises_with_tag(where, random_state_factory):
    box = dp.Box.cubic(5.0, periodic=(True, False, True))
    state = random_state_factory(box, 100, seed=6)
    row = 42
    tag = int(state.tags[row])
    state.positions[row, 1] = box.hi[1] + 0.1 if where == "above" else box.lo[1] - 0.1
    with pytest.raises(SimulationError, match=rf"tag {tag}\b"):
        NeighborList(R_CUT, SKIN).build(state, box, step=12)
    with pytest.raises(SimulationError, match="step 12"):
        NeighborList(R_CUT, SKIN).build(state, box, step=12)
