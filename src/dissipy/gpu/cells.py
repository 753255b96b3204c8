"""The cell list on the device: wrap, (cell, tag) sort, reordering of every field.

:func:`build` reproduces :func:`dissipy.neighbor.cells.sort_by_cell` bit for bit (the same
``perm``, ``cell_start`` and ``sorted_cell`` for the same rows), in five kernels:

1. one thread per row: its cell ``c = c_x + n_x (c_y + n_y c_z)`` (the CPU's
   ``_cell_index``, called as a device function) and its slot in the cell, from an atomic
   increment of the cell's count (the slots' order depends on the threads' timing);
2. an exclusive scan of the counts into ``cell_start``: chunks of :data:`SCAN_CHUNK` cells
   scanned one thread each, the chunk totals by one thread, then the chunk offsets added;
3. one thread per row: ``perm[cell_start[c] + slot] = row``;
4. one thread per cell: insertion sort of its rows by tag (tags are unique, so the order
   within a cell, hence ``perm``, no longer depends on the timing of step 1: deterministic),
   and ``sorted_cell`` of its rows.

:func:`reorder` then gathers every per-particle field through ``perm`` into a spare buffer
and swaps the two (no allocation after the first step).

The stencils are computed on the host once (:func:`stencils`): the CPU's half stencil
(:func:`dissipy.neighbor.cells.stencil_table`) and a full one of 27 columns
(:func:`full_stencil_table`) for the one-thread-per-particle loops.
"""

import math

import numpy as np
from numba import boolean, cuda, float64, int32, int64, njit

from ..neighbor.cells import stencil_table
from .runtime import array_view

#: cells per thread of the first scan pass
SCAN_CHUNK = 256
#: threads per block
THREADS = 128
#: wraps the arrays passed to CPU njit functions (identity on a GPU; runtime.array_view)
as_array = array_view()
#: the core per-particle fields of a DeviceSystem: device attribute -> State attribute
CORE = (("pos", "positions"), ("vel", "velocities"), ("forces", "forces"), ("image", "image"),
        ("typeid", "typeid"), ("tags", "tags"), ("masses", "masses"))


def full_stencil_table(ncell, periodic, lengths):
    """The 27 neighbour cells of every cell (itself first), with their periodic shifts.

    Returns ``(table, shift)``: ``table[c, k]`` is the cell at offset ``offsets[k]`` of
    ``c`` (``-1`` outside a non-periodic box), ``shift[c, k]`` the image shift to add to its
    particles' positions (as in :func:`dissipy.neighbor.cells.stencil_table`'s half mode);
    offsets ``(0, 0, 0)`` first, then ``dz, dy, dx`` in ``-1, 0, 1`` order. Needs at least
    3 cells per axis (the 27 cells distinct).
    """
    ncell = np.asarray(ncell, dtype=np.int64)
    lengths = np.asarray(lengths, dtype=np.float64)
    if np.any(ncell < 3):
        raise ValueError(f"full_stencil_table: {list(ncell)} cells, needs >= 3 per axis")
    offsets = [(0, 0, 0)] + [(dx, dy, dz) for dz in (-1, 0, 1) for dy in (-1, 0, 1)
                             for dx in (-1, 0, 1) if (dx, dy, dz) != (0, 0, 0)]
    total = int(np.prod(ncell))
    table = np.full((total, 27), -1, dtype=np.int64)
    shift = np.zeros((total, 27, 3))
    coords = np.stack(np.meshgrid(np.arange(ncell[0]), np.arange(ncell[1]), np.arange(ncell[2]),
                                  indexing="ij"), -1).reshape(-1, 3)
    index = coords[:, 0] + ncell[0] * (coords[:, 1] + ncell[1] * coords[:, 2])
    for k, off in enumerate(offsets):
        nb_coords = coords + np.asarray(off)
        valid = np.ones(len(coords), bool)
        for d in range(3):
            if periodic[d]:
                wrapped = nb_coords[:, d] // ncell[d]
                shift[index, k, d] = wrapped * lengths[d]
                nb_coords[:, d] %= ncell[d]
            else:
                valid &= (nb_coords[:, d] >= 0) & (nb_coords[:, d] < ncell[d])
        nbi = nb_coords[:, 0] + ncell[0] * (nb_coords[:, 1] + ncell[1] * nb_coords[:, 2])
        table[index[valid], k] = nbi[valid]
    return table, shift


def stencils(ncell, periodic, lengths):
    """``(half, half_shift, full, full_shift)`` host arrays of the grid (>= 3 cells/axis)."""
    table, shift, _, half = stencil_table(ncell, periodic, lengths)
    if not half:
        raise ValueError(f"stencils: {list(ncell)} cells, the GPU path needs >= 3 per axis")
    full, full_shift = full_stencil_table(ncell, periodic, lengths)
    return (np.ascontiguousarray(table), np.ascontiguousarray(shift),
            np.ascontiguousarray(full), np.ascontiguousarray(full_shift))


# ------------------------------------------------------------------------------ kernels
# (numba-cuda has no np.floor: these two are the CPU's dissipy.neighbor.cells._cell_index and
# dissipy.state.geometry._wrap_axis with math.floor, the same values; tests/gpu/test_cells.py
# checks them against the CPU functions)
@njit(cache=True, inline="always")
def _cell_index(x, lo, length, ncell):
    """Cell of coordinate ``x`` along one axis, clamped to ``[0, ncell - 1]``."""
    k = np.int64(math.floor((x - lo) / length * ncell))
    if k < 0:
        return np.int64(0)
    if k >= ncell:
        return np.int64(ncell - 1)
    return k


@njit(cache=True, inline="always")
def _wrap_axis(pos, image, i, d, lo, length):
    """Wrap ``pos[i, d]`` into ``[lo, lo + length)``, count the crossings in ``image``."""
    x = pos[i, d] - lo
    if x >= 0.0 and x < length:
        return
    k = float(math.floor(x / length))
    x -= k * length
    if x < 0.0:  # round-off: (x - lo)/L rounded up to an integer
        x += length
        k -= 1.0
    if x >= length:
        x -= length
        k += 1.0
    pos[i, d] = lo + x
    if pos[i, d] >= lo + length:
        pos[i, d] = lo
    image[i, d] += np.int32(k)


def _k_zero(a, m):
    k = cuda.grid(1)
    if k < m:
        a[k] = 0


def _k_wrap(pos, image, lo, L, periodic, n):
    """Wrap the periodic coordinates into ``[lo, lo + L)`` (the CPU's ``_wrap_axis``)."""
    i = cuda.grid(1)
    if i < n:
        for d in range(3):
            if periodic[d] != 0:
                x = pos[i, d]
                if math.isfinite(x):  # a NaN stays (flagged by the force loop)
                    _wrap_axis(as_array(pos), as_array(image), i, d, lo[d], L[d])


def _k_cells(pos, image, lo, L, periodic, ncell, n, cell, counts, slot):
    """Wrap every row into the box (as :func:`_k_wrap`), then its cell and its slot in the
    cell (an atomic count)."""
    i = cuda.grid(1)
    if i < n:
        for d in range(3):
            if periodic[d] != 0 and math.isfinite(pos[i, d]):
                _wrap_axis(as_array(pos), as_array(image), i, d, lo[d], L[d])
        x = pos[i, 0]
        y = pos[i, 1]
        z = pos[i, 2]
        c = 0
        if math.isfinite(x) and math.isfinite(y) and math.isfinite(z):
            cx = _cell_index(x, lo[0], L[0], ncell[0])
            cy = _cell_index(y, lo[1], L[1], ncell[1])
            cz = _cell_index(z, lo[2], L[2], ncell[2])
            c = cx + ncell[0] * (cy + ncell[1] * cz)
        cell[i] = c
        slot[i] = cuda.atomic.add(counts, c, 1)


def _k_scan_chunks(counts, ncells, start, totals):
    """Exclusive scan of each chunk of :data:`SCAN_CHUNK` counts; the chunk's total."""
    t = cuda.grid(1)
    first = t * SCAN_CHUNK
    if first < ncells:
        last = min(first + SCAN_CHUNK, ncells)
        s = 0
        for c in range(first, last):
            start[c] = s
            s += counts[c]
        totals[t] = s


def _k_scan_totals(totals, nchunks, start, ncells):
    """Exclusive scan of the chunk totals (one thread); ``start[ncells]`` = the sum."""
    if cuda.grid(1) == 0:
        s = 0
        for t in range(nchunks):
            v = totals[t]
            totals[t] = s
            s += v
        start[ncells] = s


def _k_add_offsets(start, ncells, totals):
    c = cuda.grid(1)
    if c < ncells:
        start[c] += totals[c // SCAN_CHUNK]


def _k_scatter(cell, slot, start, n, perm):
    i = cuda.grid(1)
    if i < n:
        perm[start[cell[i]] + slot[i]] = i


def _k_sort_cells(start, ncells, perm, tags, sorted_cell):
    """Insertion sort by tag inside each cell (one thread per cell), as ``sort_by_cell``."""
    c = cuda.grid(1)
    if c < ncells:
        lo = start[c]
        hi = start[c + 1]
        for a in range(lo + 1, hi):
            p = perm[a]
            t = tags[p]
            b = a - 1
            while b >= lo and tags[perm[b]] > t:
                perm[b + 1] = perm[b]
                b -= 1
            perm[b + 1] = p
        for a in range(lo, hi):
            sorted_cell[a] = c


def _k_gather1(src, perm, n, dst):
    i = cuda.grid(1)
    if i < n:
        dst[i] = src[perm[i]]


def _k_gather2(src, perm, n, dst):
    i = cuda.grid(1)
    if i < n:
        p = perm[i]
        for d in range(src.shape[1]):
            dst[i, d] = src[p, d]


def _k_gather_core(perm, n, pos, vel, forces, image, typeid, tags, masses, inv_mass, pos2,
                   vel2, forces2, image2, typeid2, tags2, masses2, inv_mass2):
    """Every core field through ``perm`` at once (one launch instead of eight)."""
    i = cuda.grid(1)
    if i < n:
        p = perm[i]
        for d in range(3):
            pos2[i, d] = pos[p, d]
            vel2[i, d] = vel[p, d]
            forces2[i, d] = forces[p, d]
            image2[i, d] = image[p, d]
        typeid2[i] = typeid[p]
        tags2[i] = tags[p]
        masses2[i] = masses[p]
        inv_mass2[i] = inv_mass[p]


k_zero = cuda.jit(_k_zero)
k_gather_core = cuda.jit(_k_gather_core)
k_wrap = cuda.jit(_k_wrap)
k_cells = cuda.jit(_k_cells)
k_scan_chunks = cuda.jit(_k_scan_chunks)
k_scan_totals = cuda.jit(_k_scan_totals)
k_add_offsets = cuda.jit(_k_add_offsets)
k_scatter = cuda.jit(_k_scatter)
k_sort_cells = cuda.jit(_k_sort_cells)
k_gather1 = cuda.jit(_k_gather1)
k_gather2 = cuda.jit(_k_gather2)


def ptx_cases():
    """``(name, python function, argument types)`` of this module's kernels, for the PTX
    check (tests/gpu/test_ptx.py)."""
    f2, f1, i1 = float64[:, :], float64[:], int64[:]
    return [
        ("cells.zero", _k_zero, (i1, int64)),
        ("cells.wrap", _k_wrap, (f2, int32[:, :], f1, f1, i1, int64)),
        ("cells.cells", _k_cells, (f2, int32[:, :], f1, f1, i1, i1, int64, i1, i1, i1)),
        ("cells.gather_core", _k_gather_core,
         (i1, int64) + (f2, f2, f2, int32[:, :], int32[:], i1, f1, f1) * 2),
        ("cells.scan_chunks", _k_scan_chunks, (i1, int64, i1, i1)),
        ("cells.scan_totals", _k_scan_totals, (i1, int64, i1, int64)),
        ("cells.add_offsets", _k_add_offsets, (i1, int64, i1)),
        ("cells.scatter", _k_scatter, (i1, i1, i1, int64, i1)),
        ("cells.sort_cells", _k_sort_cells, (i1, int64, i1, i1, i1)),
        ("cells.gather1_f8", _k_gather1, (f1, i1, int64, f1)),
        ("cells.gather1_i4", _k_gather1, (int32[:], i1, int64, int32[:])),
        ("cells.gather1_i8", _k_gather1, (i1, i1, int64, i1)),
        ("cells.gather2_f8", _k_gather2, (f2, i1, int64, f2)),
        ("cells.gather2_i4", _k_gather2, (int32[:, :], i1, int64, int32[:, :])),
        ("cells.gather1_b", _k_gather1, (boolean[:], i1, int64, boolean[:])),
    ]


# ------------------------------------------------------------------------------ host side
def _blocks(n):
    return max(1, (int(n) + THREADS - 1) // THREADS)


class CellWork:
    """Scratch device arrays of the cell build (sized once)."""

    def __init__(self, cu, n, ncells):
        self.cell = cu.device_array(max(n, 1), np.int64)
        self.slot = cu.device_array(max(n, 1), np.int64)
        self.counts = cu.device_array(ncells, np.int64)
        self.nchunks = (ncells + SCAN_CHUNK - 1) // SCAN_CHUNK
        self.totals = cu.device_array(max(self.nchunks, 1), np.int64)
        #: spare buffers of the reordering: field name -> device array
        self.spare = {}


def sort_rows(cu, work, pos, image, tags, d_lo, d_L, d_periodic, d_ncell, ncells, cell_start,
              sorted_cell, perm):
    """Wrap ``pos`` (counting crossings in ``image``), then fill ``perm``, ``cell_start``,
    ``sorted_cell`` (device arrays) as ``sort_by_cell`` does."""
    n = pos.shape[0]
    k_zero[_blocks(ncells), THREADS](work.counts, ncells)
    k_cells[_blocks(n), THREADS](pos, image, d_lo, d_L, d_periodic, d_ncell, n, work.cell,
                                 work.counts, work.slot)
    k_scan_chunks[_blocks(work.nchunks), THREADS](work.counts, ncells, cell_start, work.totals)
    k_scan_totals[1, 1](work.totals, work.nchunks, cell_start, ncells)
    k_add_offsets[_blocks(ncells), THREADS](cell_start, ncells, work.totals)
    k_scatter[_blocks(n), THREADS](work.cell, work.slot, cell_start, n, perm)
    k_sort_cells[_blocks(ncells), THREADS](cell_start, ncells, perm, tags, sorted_cell)


def wrap(dev) -> None:
    """Wrap ``dev.pos`` into the box, counting crossings in ``dev.image``."""
    k_wrap[dev.blocks(), THREADS](dev.pos, dev.image, dev.d_lo, dev.d_L, dev.d_periodic, dev.n)


def build(dev) -> None:
    """Wrap the positions of ``dev`` and sort its rows by (cell, tag): ``dev.perm``,
    ``cell_start``, ``sorted_cell``."""
    sort_rows(dev.cuda, dev.work, dev.pos, dev.image, dev.tags, dev.d_lo, dev.d_L,
              dev.d_periodic, dev.d_ncell, dev.ncells, dev.cell_start, dev.sorted_cell,
              dev.perm)


def _gather_into(src, perm, dst):
    n = src.shape[0]
    kernel = k_gather1 if src.ndim == 1 else k_gather2
    kernel[_blocks(n), THREADS](src, perm, n, dst)


def gathered(dev, src, perm):
    """A new device array: ``src[perm]``."""
    dst = dev.cuda.device_array(src.shape, src.dtype)
    _gather_into(src, perm, dst)
    return dst


def reorder(dev, perm) -> None:
    """Reorder every per-particle field of ``dev`` through ``perm`` (new row k = old
    ``perm[k]``), swapping with spare buffers (so a step function must read ``dev.pos``,
    ``dev.fields[...]`` ... again after a rebuild)."""
    spare = dev.work.spare
    names = [a for a, _ in CORE] + ["inv_mass"]
    src = [getattr(dev, name) for name in names]
    dst = [_spare_for(dev, spare, name, a) for name, a in zip(names, src)]
    n = dev.n
    k_gather_core[_blocks(n), THREADS](perm, n, *src, *dst)
    for name, a, b in zip(names, src, dst):
        spare[name] = a
        setattr(dev, name, b)
    for name in list(dev.fields):
        a = dev.fields[name]
        key = "field:" + name
        b = _spare_for(dev, spare, key, a)
        _gather_into(a, perm, b)
        spare[key] = a
        dev.fields[name] = b


def _spare_for(dev, spare, key, src):
    dst = spare.get(key)
    if dst is None or dst.shape != src.shape or dst.dtype != src.dtype or dst is src:
        dst = dev.cuda.device_array(src.shape, src.dtype)
    return dst
