"""Colouring of single-cell tasks for the sequential pair sweeps on the GPU.

A GPU sweep (:mod:`dissipy.gpu.sweeps`) runs one thread per cell: the task of cell ``c``
visits the pairs ``(i, j)`` with ``i`` in ``c`` and ``j`` in a cell of the half stencil of
:func:`dissipy.neighbor.cells.stencil_table` (``c`` itself, then its 13 forward
neighbours), and updates the velocities (and internal energies) of both partners. So a
task writes the particles of its *footprint*: the cells ``c + o`` over the half-stencil
offsets ``o = (dx, dy, dz)``, i.e. x in ``cx + [-1, 1]``, y in ``cy + [-1, 1]``, z in
``cz + [0, 1]`` (modulo the grid on periodic axes). The cells are coloured so that two
cells of one colour have disjoint footprints; the threads of one colour then touch
disjoint particles, and the colours run one after the other.

The colouring is a product of one colouring per axis, ``colour = k_x + n_x (k_y + n_y
k_z)`` with ``k_d = axis_colour_d(c_d)``; along an axis of ``n`` cells and footprint width
``w`` (3 along x and y, 2 along z) two cells of one axis colour are ``>= w`` apart
(cyclically on a periodic axis), so their footprint intervals along that axis are disjoint:

* non-periodic axis: ``k = c mod w`` (``w`` colours);
* periodic axis: the ring of ``n`` cells is cut into ``q = floor(n / w)`` consecutive
  blocks of ``floor(n / q)`` or ``ceil(n / q)`` cells (each ``>= w``), and ``k`` is the
  position of the cell in its block (``ceil(n / q)`` colours; ``w`` when ``w`` divides
  ``n``). Two cells at the same position of different blocks are separated, both ways
  round the ring, by whole blocks, hence by ``>= w`` cells.

Two distinct cells of one colour differ along some axis ``d`` and have the same axis colour
there, so their footprints are disjoint along ``d``, hence disjoint. With counts that
divide, this is the period 3 x 3 x 2 (18 colours); a periodic axis of 4 cells takes 4
colours, of 5 cells 5 (every cell its own), of 7 cells 4.
"""

import numpy as np

from ..errors import InputError

#: footprint widths of a half-stencil task along x, y, z (cells)
FOOTPRINT_WIDTH = (3, 3, 2)


def axis_colours(n: int, width: int, periodic: bool) -> np.ndarray:
    """Colour of each of the ``n`` cells of one axis (module docstring): ``(n,) int64``.

    Two cells of one colour are at least ``width`` cells apart (cyclically when
    ``periodic``). Requires ``n >= width`` on a periodic axis.
    """
    n, width = int(n), int(width)
    k = np.arange(n, dtype=np.int64)
    if not periodic:
        return k % width
    if n < width:
        raise ValueError(f"a periodic axis of {n} cells cannot be coloured with width {width}")
    q = n // width
    bounds = np.array([(b * n) // q for b in range(q + 1)], dtype=np.int64)
    block = np.searchsorted(bounds, k, side="right") - 1
    return k - bounds[block]


def cell_colours(ncell, periodic):
    """Colour of every cell: ``(colour (ncells,) int64, ncolours)``.

    ``ncell``: cells per axis (each >= 3, the half-stencil mode the GPU path requires);
    ``periodic``: the three periodic flags. Cell index ``c = cx + ncx (cy + ncy cz)``.
    """
    ncell = np.asarray(ncell, dtype=np.int64)
    if ncell.shape != (3,) or np.any(ncell < 3):
        raise InputError(
            f"the GPU sweeps need at least 3 neighbour-list cells per axis, got "
            f"{tuple(int(x) for x in ncell)}: use a box at least 3 cut-offs long on every "
            "axis (or the CPU device)", key="device")
    per_axis = [axis_colours(ncell[d], FOOTPRINT_WIDTH[d], bool(periodic[d])) for d in range(3)]
    counts = [int(a.max()) + 1 for a in per_axis]
    kx, ky, kz = np.meshgrid(per_axis[0], per_axis[1], per_axis[2], indexing="ij")
    # index order c = cx + ncx (cy + ncy cz): ravel in Fortran order of (x, y, z)
    colour = (kx + counts[0] * (ky + counts[1] * kz)).ravel(order="F")
    return colour.astype(np.int64), counts[0] * counts[1] * counts[2]


def colour_schedule(ncell, periodic):
    """The GPU sweep order: ``(colour_cells (ncells,) int64, colour_start (ncolours + 1,))``.

    The cells of colour ``k`` are ``colour_cells[colour_start[k]:colour_start[k + 1]]``, in
    increasing cell index; colours run in increasing ``k``. Thread ``t`` of colour ``k``
    runs the task of cell ``colour_cells[colour_start[k] + t]``; ``colour_start[k] + t`` is
    the task's position in the sweep order (where its counters go).
    """
    colour, ncolours = cell_colours(ncell, periodic)
    order = np.argsort(colour, kind="stable").astype(np.int64)
    colour_start = np.zeros(ncolours + 1, np.int64)
    np.cumsum(np.bincount(colour, minlength=ncolours), out=colour_start[1:])
    return np.ascontiguousarray(order), colour_start


def footprint(c, ncell, periodic):
    """The cells that the half-stencil task of cell ``c`` touches (a ``set``; for checks)."""
    ncell = [int(x) for x in ncell]
    cx, cy, cz = c % ncell[0], (c // ncell[0]) % ncell[1], c // (ncell[0] * ncell[1])
    out = set()
    for dz in (0, 1):
        for dy in (-1, 0, 1):
            for dx in (-1, 0, 1):
                if dz == 0 and (dy < 0 or (dy == 0 and dx < 0)):
                    continue  # not in the half stencil
                p = [cx + dx, cy + dy, cz + dz]
                ok = True
                for d in range(3):
                    if periodic[d]:
                        p[d] %= ncell[d]
                    elif not 0 <= p[d] < ncell[d]:
                        ok = False
                if ok:
                    out.add(p[0] + ncell[0] * (p[1] + ncell[1] * p[2]))
    return out
