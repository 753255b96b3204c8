"""Cell lists: bin particles in cells of edge >= the list radius, sort them cell by cell.

Particles are reordered by (cell index, tag) at each neighbour-list rebuild. This spatial sort
keeps neighbours close in memory, and it makes the storage order canonical: whatever order
the user's arrays had, after a rebuild the rows are in the same order, so sequential
pair sweeps (Shardlow) visit pairs in an order that depends on positions and tags only.
"""

import numba as nb
import numpy as np


def cell_grid(lengths, r_list, subdivision=1):
    """Number of cells per axis: as many as fit with edge >= ``r_list / subdivision``."""
    return np.maximum(1, np.floor(np.asarray(lengths) * subdivision / r_list).astype(np.int64))


def stencil_table(ncell, periodic, lengths, reach=1):
    """Neighbour cells of every cell.

    Returns ``(table, shift, offsets, half)``. ``table[c]`` lists the cells whose particles may
    pair with those of cell ``c`` (``-1`` padding). When every axis has at least three cells,
    ``half`` is True: the table holds the cell itself plus the "forward" neighbours (13 for
    ``reach = 1``), so each
    unordered pair of cells appears once, ``offsets[k]`` is the cell offset of column ``k`` and
    ``shift[c, k]`` the periodic image shift to add to the neighbour's positions (so no
    minimum-image test is needed). Otherwise (small boxes) it holds every distinct neighbour
    cell, the list keeps only pairs ``j > i`` and uses the minimum image. ``reach`` is the
    number of cells spanned by the list radius (cells of edge ``r_list / reach``).
    """
    ncell = np.asarray(ncell, dtype=np.int64)
    lengths = np.asarray(lengths, dtype=np.float64)
    half = bool(np.all(ncell >= 2 * reach + 1))
    span = range(-reach, reach + 1)
    offsets = [(dx, dy, dz) for dz in span for dy in span for dx in span]
    if half:
        offsets = [(0, 0, 0)] + [o for o in offsets
                                 if o[2] > 0 or (o[2] == 0 and o[1] > 0)
                                 or (o[2] == 0 and o[1] == 0 and o[0] > 0)]
    total = int(np.prod(ncell))
    table = np.full((total, len(offsets)), -1, dtype=np.int64)
    shift = np.zeros((total, len(offsets), 3))
    coords = np.stack(np.meshgrid(np.arange(ncell[0]), np.arange(ncell[1]), np.arange(ncell[2]),
                                  indexing="ij"), -1).reshape(-1, 3)
    index = coords[:, 0] + ncell[0] * (coords[:, 1] + ncell[1] * coords[:, 2])
    for k, off in enumerate(offsets):
        nb_coords = coords + np.asarray(off)
        valid = np.ones(len(coords), bool)
        for d in range(3):
            if periodic[d]:
                wrapped = nb_coords[:, d] // ncell[d]  # -1, 0 or +1 in half mode
                shift[index, k, d] = wrapped * lengths[d]
                nb_coords[:, d] %= ncell[d]
            else:
                valid &= (nb_coords[:, d] >= 0) & (nb_coords[:, d] < ncell[d])
        nbi = nb_coords[:, 0] + ncell[0] * (nb_coords[:, 1] + ncell[1] * nb_coords[:, 2])
        table[index[valid], k] = nbi[valid]
    if not half:  # remove duplicates produced by the wrap of short axes
        for c in range(total):
            row = [x for x in dict.fromkeys(table[c].tolist()) if x >= 0]
            table[c] = -1
            table[c, :len(row)] = row
        shift[:] = 0.0
    return table, shift, np.asarray(offsets, dtype=np.int64), half


@nb.njit(cache=True)
def sort_by_cell(pos, tags, lo, L, ncell):
    """Permutation that orders particles by (cell, tag), and the start row of each cell.

    Returns ``perm`` (new row ``k`` is old row ``perm[k]``), ``cell_start`` of length
    ``ncells + 1`` and the sorted cell index of every new row.
    """
    n = pos.shape[0]
    ncx, ncy, ncz = ncell[0], ncell[1], ncell[2]
    total = ncx * ncy * ncz
    cell = np.empty(n, np.int64)
    for i in range(n):
        c = np.empty(3, np.int64)
        for d in range(3):
            k = np.int64(np.floor((pos[i, d] - lo[d]) / L[d] * ncell[d]))
            if k < 0:
                k = 0
            elif k >= ncell[d]:
                k = ncell[d] - 1
            c[d] = k
        cell[i] = c[0] + ncx * (c[1] + ncy * c[2])
    cell_start = np.zeros(total + 1, np.int64)
    for i in range(n):
        cell_start[cell[i] + 1] += 1
    for c in range(total):
        cell_start[c + 1] += cell_start[c]
    fill = cell_start[:-1].copy()
    perm = np.empty(n, np.int64)
    for i in range(n):
        perm[fill[cell[i]]] = i
        fill[cell[i]] += 1
    # insertion sort by tag inside each cell (cells hold a few particles, nearly sorted)
    for c in range(total):
        for a in range(cell_start[c] + 1, cell_start[c + 1]):
            p = perm[a]
            t = tags[p]
            b = a - 1
            while b >= cell_start[c] and tags[perm[b]] > t:
                perm[b + 1] = perm[b]
                b -= 1
            perm[b + 1] = p
    sorted_cell = np.empty(n, np.int64)
    for c in range(total):
        for a in range(cell_start[c], cell_start[c + 1]):
            sorted_cell[a] = c
    return perm, cell_start, sorted_cell
