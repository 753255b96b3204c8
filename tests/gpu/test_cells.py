"""The device cell list (dissipy.gpu.cells) against the CPU's, under the CUDA simulator."""

import numpy as np
import pytest
from numba import cuda

from dissipy.gpu import cells
from dissipy.neighbor.cells import cell_grid, sort_by_cell, stencil_table
from dissipy.state.geometry import wrap_positions


def _device_sort(pos, tags, lo, L, ncell):
    """The device's wrap + sort, checked against the CPU's ``wrap_positions`` (positions and
    images); returns ``(perm, cell_start, sorted_cell)`` and the CPU's wrapped positions."""
    n = pos.shape[0]
    ncells = int(np.prod(ncell))
    work = cells.CellWork(cuda, n, ncells)
    cs = cuda.device_array(ncells + 1, np.int64)
    sc = cuda.device_array(n, np.int64)
    perm = cuda.device_array(n, np.int64)
    d_pos = cuda.to_device(pos)
    d_img = cuda.to_device(np.zeros((n, 3), np.int32))
    cells.sort_rows(cuda, work, d_pos, d_img, cuda.to_device(tags), cuda.to_device(lo),
                    cuda.to_device(L), cuda.to_device(np.ones(3, np.int64)),
                    cuda.to_device(ncell), ncells, cs, sc, perm)
    wrapped, img = pos.copy(), np.zeros((n, 3), np.int32)
    wrap_positions(wrapped, img, lo, L, np.ones(3, bool))
    np.testing.assert_array_equal(d_pos.copy_to_host(), wrapped)
    np.testing.assert_array_equal(d_img.copy_to_host(), img)
    return perm.copy_to_host(), cs.copy_to_host(), sc.copy_to_host(), wrapped


@pytest.mark.parametrize("seed", [1, 2])
def test_sort_matches_cpu_bit_for_bit(seed):
    rng = np.random.default_rng(seed)
    L = np.array([5.0, 4.5, 6.2])
    lo = np.array([-1.0, 0.0, 0.5])
    n = 180
    pos = lo + (rng.random((n, 3)) * 1.2 - 0.1) * L  # some outside: wrapped first
    pos[0] = lo                      # on the lower faces
    pos[1] = np.nextafter(lo + L, lo)  # just below the upper faces
    pos[2:12] = pos[2]               # a crowded cell: the tag sort has work to do
    tags = rng.permutation(10 * n)[:n].astype(np.int64)
    ncell = cell_grid(L, 1.0)
    assert ncell.tolist() == [5, 4, 6]
    perm, cs, sc, wrapped = _device_sort(pos, tags, lo, L, ncell)
    perm0, cs0, sc0 = sort_by_cell(wrapped, tags, lo, L, ncell)
    np.testing.assert_array_equal(cs, cs0)
    np.testing.assert_array_equal(perm, perm0)
    np.testing.assert_array_equal(sc, sc0)


def test_scan_spans_several_chunks():
    """More cells than one scan chunk: the chunk offsets are added."""
    rng = np.random.default_rng(5)
    L = np.array([12.0, 12.0, 3.0])
    ncell = cell_grid(L, 1.0)
    assert int(np.prod(ncell)) > 1.5 * cells.SCAN_CHUNK
    pos = rng.random((150, 3)) * L
    tags = np.arange(150, dtype=np.int64)[::-1].copy()
    lo = np.zeros(3)
    perm, cs, sc, wrapped = _device_sort(pos, tags, lo, L, ncell)
    perm0, cs0, sc0 = sort_by_cell(wrapped, tags, lo, L, ncell)
    np.testing.assert_array_equal(cs, cs0)
    np.testing.assert_array_equal(perm, perm0)
    np.testing.assert_array_equal(sc, sc0)


def test_wrap_matches_cpu():
    rng = np.random.default_rng(3)
    L = np.array([4.0, 5.0, 3.5])
    lo = np.array([0.5, -2.0, 0.0])
    pos = lo + (rng.random((60, 3)) * 3.0 - 1.0) * L   # up to one period out on each side
    img = rng.integers(-3, 3, (60, 3)).astype(np.int32)
    periodic = np.array([True, True, True])
    p0, i0 = pos.copy(), img.copy()
    wrap_positions(p0, i0, lo, L, periodic)
    d_pos, d_img = cuda.to_device(pos), cuda.to_device(img)
    cells.k_wrap[1, 64](d_pos, d_img, cuda.to_device(lo), cuda.to_device(L),
                        cuda.to_device(periodic.astype(np.int64)), 60)
    np.testing.assert_array_equal(d_pos.copy_to_host(), p0)
    np.testing.assert_array_equal(d_img.copy_to_host(), i0)


def test_full_stencil_is_every_neighbour_cell():
    ncell = np.array([3, 4, 5])
    L = np.array([3.3, 4.4, 5.5])
    periodic = np.array([True, True, True])
    full, shift = cells.full_stencil_table(ncell, periodic, L)
    half, hshift, _, is_half = stencil_table(ncell, periodic, L)
    assert is_half and full.shape == (60, 27)
    for c in range(60):
        cx, cy, cz = c % 3, (c // 3) % 4, c // 12
        want = {((cx + dx) % 3) + 3 * (((cy + dy) % 4) + 4 * ((cz + dz) % 5))
                for dx in (-1, 0, 1) for dy in (-1, 0, 1) for dz in (-1, 0, 1)}
        assert set(full[c].tolist()) == want and len(want) == 27
        assert full[c, 0] == c
        # every column of the half stencil is in the full one, with the same shift
        for k in range(half.shape[1]):
            col = int(np.flatnonzero(full[c] == half[c, k])[0])
            np.testing.assert_array_equal(shift[c, col], hshift[c, k])


def test_full_stencil_open_axis():
    ncell = np.array([3, 3, 3])
    full, shift = cells.full_stencil_table(ncell, [True, True, False], np.ones(3) * 3.0)
    assert (full[0] >= 0).sum() == 18  # z = 0 has no lower neighbour along the open axis
    assert np.all(shift[..., 2] == 0.0)


def test_reorder_gathers_every_field():
    class Dev:  # the few attributes reorder() reads
        pass
    rng = np.random.default_rng(4)
    n = 40
    dev = Dev()
    dev.cuda = cuda
    dev.n = n
    dev.work = cells.CellWork(cuda, n, 8)
    host = {"pos": rng.random((n, 3)), "vel": rng.random((n, 3)), "forces": rng.random((n, 3)),
            "image": rng.integers(-5, 5, (n, 3)).astype(np.int32),
            "typeid": rng.integers(0, 3, n).astype(np.int32),
            "tags": rng.permutation(n).astype(np.int64), "masses": rng.random(n) + 1,
            "inv_mass": rng.random(n)}
    for k, a in host.items():
        setattr(dev, k, cuda.to_device(a))
    eps = rng.random(n)
    dev.fields = {"internal_energy": cuda.to_device(eps)}
    perm = rng.permutation(n).astype(np.int64)
    for _ in range(2):  # twice: the second goes through the spare buffers
        cells.reorder(dev, cuda.to_device(perm))
    for k, a in host.items():
        np.testing.assert_array_equal(getattr(dev, k).copy_to_host(), a[perm][perm])
    np.testing.assert_array_equal(dev.fields["internal_energy"].copy_to_host(), eps[perm][perm])
