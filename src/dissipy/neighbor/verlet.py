"""Verlet (half) neighbour lists with a skin, built from cell lists.

Format ("dense half list", as jax-md's ``Dense`` format): ``nbr[i, :count[i]]`` are the rows
``j`` paired with row ``i``; each unordered pair within ``r_list = r_cut + skin`` appears once.
The capacity (columns of ``nbr``) is allocated in Python; the compiled build returns the
largest count it needed, and Python grows the buffer and rebuilds when it overflowed.

The list is rebuilt when some particle moved more than half the skin since the last build.
Each rebuild wraps positions, sorts particles by (cell, tag) (see :mod:`.cells`) and permutes
every state field accordingly.

The list also carries the *schedule* of the pair loops (:attr:`NeighborList.schedule`):
``(cell_start, task_cells, colour_start)``, the rows of each cell and the tasks (x-rows of
cells) grouped by colour (:func:`.cells.cell_colouring`). The pair loops visit pairs colour
by colour, task by task in a colour, row by row in a task (cell by cell, then by tag),
partner by partner in a row; the tasks of one colour may run on different threads
(:meth:`NeighborList.threaded`).
"""

import numba as nb
import numpy as np

from ..errors import InputError, SimulationError
from ..state.geometry import (box_scalars, min_image_select, wrap_positions,
                              wrap_positions_sheared)
from .cells import (cell_colouring, cell_grid, colourable_grid, sheared_stencil, sort_by_cell,
                    stencil_table, x_segment_bounds)


@nb.njit(cache=True)
def _build_row_half(i, pos, sorted_cell, cell_start, stencil, shift, offsets, lo, L, ncell,
                    r_list_sq, nbr):
    """Fill row ``i`` of ``nbr`` (half stencil); return the number of partners found (may
    exceed capacity).

    For each stencil cell, the periodic image shift is constant, neighbour cells farther
    than ``r_list`` from the particle are skipped, and the candidate loop is branch-free
    (the entry is always written, the count advances only for a hit).
    """
    capacity = nbr.shape[1]
    csx = L[0] / ncell[0]
    csy = L[1] / ncell[1]
    csz = L[2] / ncell[2]
    ci = sorted_cell[i]
    xi = pos[i, 0]
    yi = pos[i, 1]
    zi = pos[i, 2]
    c = 0
    # position inside its own cell, for the cell-distance pruning
    ux = (xi - lo[0]) - (ci % ncell[0]) * csx
    uy = (yi - lo[1]) - ((ci // ncell[0]) % ncell[1]) * csy
    uz = (zi - lo[2]) - (ci // (ncell[0] * ncell[1])) * csz
    for s in range(stencil.shape[1]):
        cj = stencil[ci, s]
        if cj < 0:
            continue
        ox = offsets[s, 0]
        oy = offsets[s, 1]
        oz = offsets[s, 2]
        # distance from the particle to the neighbour cell, per axis
        gx = 0.0
        gy = 0.0
        gz = 0.0
        if ox > 0:
            gx = ox * csx - ux
        elif ox < 0:
            gx = (-ox - 1) * csx + ux
        if oy > 0:
            gy = oy * csy - uy
        elif oy < 0:
            gy = (-oy - 1) * csy + uy
        if oz > 0:
            gz = oz * csz - uz
        elif oz < 0:
            gz = (-oz - 1) * csz + uz
        if gx * gx + gy * gy + gz * gz >= r_list_sq:
            continue
        sx = xi - shift[ci, s, 0]
        sy = yi - shift[ci, s, 1]
        sz = zi - shift[ci, s, 2]
        start = cell_start[cj]
        if cj == ci:
            start = i + 1
        end = cell_start[cj + 1]
        if c + end - start <= capacity:  # every candidate fits: no test per store
            for j in range(start, end):
                dx = sx - pos[j, 0]
                dy = sy - pos[j, 1]
                dz = sz - pos[j, 2]
                nbr[i, c] = j
                c += dx * dx + dy * dy + dz * dz < r_list_sq
        else:
            for j in range(start, end):
                dx = sx - pos[j, 0]
                dy = sy - pos[j, 1]
                dz = sz - pos[j, 2]
                if c < capacity:
                    nbr[i, c] = j
                c += dx * dx + dy * dy + dz * dz < r_list_sq
    return c


@nb.njit(cache=True)
def _build_row_full(i, pos, sorted_cell, cell_start, stencil, L, periodic, r_list_sq, nbr, r2):
    """Fill row ``i`` of ``nbr`` (small grid: every neighbour cell, the partners ``j > i``,
    minimum image); return the number of partners found (may exceed capacity). ``r2``:
    scratch of at least as many rows as the largest cell."""
    capacity = nbr.shape[1]
    lx, ly, lz, hx, hy, hz = box_scalars(L, periodic)
    ci = sorted_cell[i]
    xi = pos[i, 0]
    yi = pos[i, 1]
    zi = pos[i, 2]
    c = 0
    for s in range(stencil.shape[1]):
        cj = stencil[ci, s]
        if cj < 0:
            continue
        start = cell_start[cj]
        if start <= i:
            start = i + 1
        end = cell_start[cj + 1]
        # the squared distances first, in a loop of no stores but to ``r2`` (vectorised),
        # then the hits in order
        for j in range(start, end):
            dx = min_image_select(xi - pos[j, 0], lx, hx)
            dy = min_image_select(yi - pos[j, 1], ly, hy)
            dz = min_image_select(zi - pos[j, 2], lz, hz)
            r2[j - start] = dx * dx + dy * dy + dz * dz
        if c + end - start <= capacity:  # every candidate fits: no test per store
            for j in range(start, end):
                nbr[i, c] = j
                c += r2[j - start] < r_list_sq
        else:
            for j in range(start, end):
                if c < capacity:
                    nbr[i, c] = j
                c += r2[j - start] < r_list_sq
    return c


@nb.njit(cache=True, parallel=True)
def build_half_list(pos, sorted_cell, cell_start, stencil, shift, offsets, half, lo, L,
                    periodic, ncell, r_list_sq, rows, nbr, count):
    """Fill ``nbr``/``count`` of ``rows`` (the others keep count 0) in parallel over them;
    return the largest count needed."""
    for k in nb.prange(rows.shape[0]):
        i = rows[k]
        r2 = np.empty(0 if half else pos.shape[0])
        # two plain calls, the branch here: inlined behind it, the row loops made numba
        # count references to their array arguments at every row (an atomic operation each;
        # see dissipy.forces.partners.gather_partners)
        if half:
            count[i] = _build_row_half(i, pos, sorted_cell, cell_start, stencil, shift, offsets,
                                       lo, L, ncell, r_list_sq, nbr)
        else:
            count[i] = _build_row_full(i, pos, sorted_cell, cell_start, stencil, L, periodic,
                                       r_list_sq, nbr, r2)
    return count.max() if count.shape[0] else 0


@nb.njit(cache=True)
def build_half_list_serial(pos, sorted_cell, cell_start, stencil, shift, offsets, half, lo, L,
                           periodic, ncell, r_list_sq, rows, nbr, count):
    """Serial :func:`build_half_list` (small systems, where starting threads costs more)."""
    r2 = np.empty(0 if half else pos.shape[0])
    for k in range(rows.shape[0]):
        i = rows[k]
        # two plain calls, the branch here: inlined behind it, the row loops made numba
        # count references to their array arguments at every row (an atomic operation each;
        # see dissipy.forces.partners.gather_partners)
        if half:
            count[i] = _build_row_half(i, pos, sorted_cell, cell_start, stencil, shift, offsets,
                                       lo, L, ncell, r_list_sq, nbr)
        else:
            count[i] = _build_row_full(i, pos, sorted_cell, cell_start, stencil, L, periodic,
                                       r_list_sq, nbr, r2)
    return count.max() if count.shape[0] else 0


def rows_of_cell_ranges(cell_start, first, last) -> np.ndarray:
    """The rows of the cells ``first[k] <= c < last[k]`` (ranges in order), in order."""
    starts = cell_start[np.asarray(first, np.int64)]
    counts = cell_start[np.asarray(last, np.int64)] - starts
    total = int(counts.sum())
    offsets = np.cumsum(counts) - counts
    return (np.repeat(starts - offsets, counts) + np.arange(total)).astype(np.int64)


#: below this many particles the list is built serially
PARALLEL_BUILD_MIN = 20000

#: from this many particles on, the pair loops (forces, sweeps, SER) of a coloured grid use
#: their threaded kernels, on any number of threads (same order, so the same result); below
#: it, the serial kernels; tests change it to exercise either path
PARALLEL_PAIR_MIN = 1000


@nb.njit(cache=True)
def remove_same_molecule(nbr, count, molecule):
    """Drop the pairs of sites of one molecule from the list, keeping the order of the rest.

    Intramolecular interactions of the fine-grained engine are the bonded terms only
    (:mod:`dissipy.molecules`), as LAMMPS ``special_bonds lj 0 0 0`` for small molecules.
    Returns the number of pairs removed.
    """
    removed = 0
    for i in range(count.shape[0]):
        c = 0
        mi = molecule[i]
        for k in range(count[i]):
            j = nbr[i, k]
            if molecule[j] != mi:
                nbr[i, c] = j
                c += 1
        removed += count[i] - c
        count[i] = c
    return removed


@nb.njit(cache=True, parallel=True)
def max_displacement_sq(pos, ref):
    """Largest squared displacement since the reference positions (a max: any order)."""
    best = 0.0
    for i in nb.prange(pos.shape[0]):
        x = pos[i, 0] - ref[i, 0]
        y = pos[i, 1] - ref[i, 1]
        z = pos[i, 2] - ref[i, 2]
        best = max(best, x * x + y * y + z * z)
    return best


@nb.njit(cache=True)
def max_displacement_sq_serial(pos, ref):
    """:func:`max_displacement_sq` in one thread (small systems)."""
    best = 0.0
    for i in range(pos.shape[0]):
        x = pos[i, 0] - ref[i, 0]
        y = pos[i, 1] - ref[i, 1]
        z = pos[i, 2] - ref[i, 2]
        best = max(best, x * x + y * y + z * z)
    return best


@nb.njit(cache=True, parallel=True)
def max_peculiar_displacement_sq(pos, ref, strain, y_mid):
    """Largest squared displacement since ``ref`` less the affine shear part: ``|q - ref -
    strain (ref_y - y_mid) e_x|^2`` (Lees-Edwards; a max: any order)."""
    best = 0.0
    for i in nb.prange(pos.shape[0]):
        x = pos[i, 0] - ref[i, 0] - strain * (ref[i, 1] - y_mid)
        y = pos[i, 1] - ref[i, 1]
        z = pos[i, 2] - ref[i, 2]
        best = max(best, x * x + y * y + z * z)
    return best


def sheared_list_holds(max_peculiar_sq: float, strain: float, r_cut: float,
                       r_list: float) -> bool:
    """Whether a list built ``strain`` ago (strain increment ``g``) still holds every pair
    within ``r_cut`` under Lees-Edwards shear.

    Since the build, ``r_ij`` moved to ``A r_ij + (d_i - d_j)``: ``A = 1 + g e_x e_y`` the
    affine shear (the slide of the images across y included) and ``d`` the peculiar
    displacements (:func:`max_peculiar_displacement_sq`). A pair left out had
    ``|r_ij| >= r_list``, so now ``|r_ij| >= s_min r_list - 2 max |d|``, ``s_min =
    sqrt(1 + g^2/4) - |g|/2`` the smallest singular value of ``A``; the list holds while
    that stays ``>= r_cut``.
    """
    g = abs(strain)
    s_min = np.sqrt(1.0 + 0.25 * g * g) - 0.5 * g
    return s_min * r_list - 2.0 * np.sqrt(max_peculiar_sq) >= r_cut


#: cells of edge ``r_list / CELL_SUBDIVISION``: smaller cells, fewer distance tests
CELL_SUBDIVISION = 1


class NeighborList:
    """Half Verlet list with automatic rebuild.

    Parameters
    ----------
    r_cut : float
        Largest interaction cut-off [length].
    skin : float
        Extra radius [length]; the list is rebuilt when a particle has moved more than
        ``skin / 2`` since the last build.
    exclude_same_molecule : bool
        Leave out pairs of sites with the same ``state.molecule`` id
        (:func:`remove_same_molecule`).
    excluded_pairs : dissipy.neighbor.exclusions.ExcludedPairs, optional
        Leave out these tag pairs (e.g. the bonded pairs of
        :class:`dissipy.molecules.Topology` with ``exclusions="bonds"``).
    x_segments : int
        Cut each pencil of the pair schedule into this many segments along x
        (:func:`dissipy.neighbor.cells.cell_colouring`; 1: whole pencils). A distributed run
        can then cut the box along x as well; the pair order, hence the realisation, is
        that of the segmented schedule on any number of processes.
    """

    def __init__(self, r_cut: float, skin: float = 0.4, exclude_same_molecule: bool = False,
                 x_segments: int = 1, excluded_pairs=None):
        if not skin >= 0:
            raise InputError(f"skin = {skin!r}: must be >= 0")
        self.x_segments = int(x_segments)
        if self.x_segments < 1:
            raise InputError(f"parallel.x_segments = {x_segments!r}: must be >= 1",
                             param="parallel.x_segments")
        self.r_cut = float(r_cut)
        self.skin = float(skin)
        self.r_list = self.r_cut + self.skin
        self.capacity = 0
        self.nbr = np.zeros((0, 0), np.int32)
        self.count = np.zeros(0, np.int32)
        self.reference = None
        self.builds = 0
        #: count of list contents ever made, never restored (:meth:`restore` puts ``builds``
        #: back): a stamp for data kept per listed pair (e.g.
        #: :class:`dissipy.reaction.ReactivePotential`'s pair store)
        self.generation = 0
        self._grid = None
        self.exclude_same_molecule = bool(exclude_same_molecule)
        self.excluded_pairs = excluded_pairs
        #: ``(cell_start, task_cells, colour_start)`` of the last build (pair-loop order)
        self.schedule = None
        #: whether the grid of the last build could be coloured (else: serial loops only)
        self.colourable = False

    def _grid_for(self, box):
        key = (box.lengths, box.periodic)
        if self._grid is None or self._grid[0] != key:
            ncell, periods = colourable_grid(cell_grid(box.lengths, self.r_list,
                                                       CELL_SUBDIVISION),
                                             box.periodic, CELL_SUBDIVISION)
            stencil, shift, offsets, half = stencil_table(ncell, box.periodic, box.lengths,
                                                          CELL_SUBDIVISION)
            if not half:
                periods = None
            task_cells, colour_start = cell_colouring(ncell, periods, self.x_segments,
                                                      bool(box.periodic[0]))
            self._grid = (key, ncell, stencil, shift, offsets, half, task_cells,
                          colour_start, periods is not None)
        return self._grid[1:6]

    def block_cells(self) -> np.ndarray:
        """``(n_blocks + 1,)`` cell bounds of the blocks of the grid: block ``q = s +
        n_seg p`` is segment ``s`` (:func:`dissipy.neighbor.cells.x_segment_bounds`) of pencil
        ``p`` (a row of cells along x), the cells ``bounds[q] <= c < bounds[q + 1]``: the
        unit a distributed run gives a rank (:mod:`dissipy.parallel.decomposition`)."""
        ncell = self._grid[1]
        nx = int(ncell[0])
        seg = (x_segment_bounds(nx, self.x_segments, bool(self._grid[0][1][0]))
               if self._grid[8] else np.array([0, nx], np.int64))
        npencil = int(ncell[1] * ncell[2])
        first = (nx * np.arange(npencil)[:, None] + seg[None, :-1]).ravel()
        return np.append(first, nx * npencil).astype(np.int64)

    def block_rows(self) -> np.ndarray:
        """``(n_blocks + 1,)`` row offsets of the blocks (:meth:`block_cells`) of the last
        build: block ``q`` holds rows ``block_rows[q]:block_rows[q + 1]``."""
        return self.schedule[0][self.block_cells()]

    def threaded(self) -> bool:
        """Whether the pair loops should use the threaded kernels for the current list.

        True when the grid is coloured and the system has at least
        :data:`PARALLEL_PAIR_MIN` particles, whatever the number of numba threads: on one
        thread the threaded kernels are as fast as the serial ones, and for the DPDE sweeps
        1.4-1.7 times faster (measured at N = 24 000; the serial DPDE entry points inline
        every scheme into one large function, which LLVM optimises less well). The result
        does not depend on it.
        """
        return self.colourable and self.count.shape[0] >= PARALLEL_PAIR_MIN

    def needs_rebuild(self, state, strain=None, y_mid: float = 0.0) -> bool:
        """Whether some particle moved more than half the skin since the last build.

        Under Lees-Edwards shear, ``strain`` is the strain increment since the last build
        and ``y_mid`` the middle of the box along y: the test is then
        :func:`sheared_list_holds` on the displacements less the affine shear.
        """
        if self.reference is None or self.reference.shape != state.positions.shape:
            return True
        if strain is not None:
            worst = max_peculiar_displacement_sq(state.positions, self.reference,
                                                 float(strain), float(y_mid))
            return not sheared_list_holds(worst, strain, self.r_cut, self.r_list)
        worst = (max_displacement_sq if state.n >= PARALLEL_BUILD_MIN
                 else max_displacement_sq_serial)(state.positions, self.reference)
        return worst > (0.5 * self.skin) ** 2

    def shear_supported(self, box) -> str:
        """Why the grid of ``box`` cannot take Lees-Edwards shear ("" if it can)."""
        ncell, *_, half = self._grid_for(box)
        if not half or ncell[0] < 4 or not self._grid[8]:
            return (f"the box {list(box.lengths)} holds {list(map(int, ncell))} cells of the "
                    f"list radius r_cut + skin = {self.r_list:g}; Lees-Edwards shear needs at "
                    "least 4 along x and 3 along y and z")
        if self.x_segments > 1:
            return "Lees-Edwards shear needs whole pencils (parallel.x_segments = 1)"
        return ""

    def build(self, state, box, step=None, cells=None, shear=None):
        """Wrap, sort and rebuild; permutes ``state`` in place. Returns the permutation.

        ``cells``: ``(first, last)`` arrays of cell ranges ``first[k] <= c < last[k]``
        whose rows get partner lists (a distributed run: the cells of the rank's own tasks;
        its ghost rows are partners only and keep a count of 0); default every row.
        ``shear``: ``(offset, jump)`` of Lees-Edwards boundaries (the x offset [length] and
        velocity [velocity] of the image above, :class:`dissipy.dynamics.LeesEdwards`):
        particles wrapped across y slide (:func:`~dissipy.state.geometry.
        wrap_positions_sheared`) and the stencil follows the images
        (:func:`~dissipy.neighbor.cells.sheared_stencil`); None: no shear.
        """
        if shear is None:
            lost, first = wrap_positions(state.positions, state.image, box.lo_array, box.L,
                                         box.periodic_array)
        else:
            lost, first = wrap_positions_sheared(state.positions, state.velocities, state.image,
                                                 box.lo_array, box.L, box.periodic_array,
                                                 float(shear[0]), float(shear[1]))
        if lost:
            q = state.positions[first]
            raise SimulationError(
                f"{lost} particle(s) left the box along a non-periodic axis (first: tag "
                f"{state.tags[first]} at {q.tolist()}, box lo {list(box.lo)} hi {list(box.hi)}); "
                "reduce the timestep or add walls", step, kind="left_box")
        ncell, stencil, shift, offsets, half = self._grid_for(box)
        if shear is not None:
            stencil, shift, offsets = sheared_stencil(ncell, box.lengths, box.periodic[2],
                                                      float(shear[0]), stencil, shift, offsets)
        perm, cell_start, sorted_cell = sort_by_cell(state.positions, state.tags, box.lo_array,
                                                     box.L, ncell)
        state.permute(perm)
        self.schedule = (cell_start, self._grid[6], self._grid[7])
        self.colourable = self._grid[8]
        n = state.n
        rows = (np.arange(n, dtype=np.int64) if cells is None
                else rows_of_cell_ranges(cell_start, *cells))
        if self.capacity == 0:
            density = n / box.volume
            self.capacity = max(8, int(1.5 * density * 2.0 * np.pi / 3.0 * self.r_list ** 3) + 8)
        while True:
            if self.nbr.shape != (n, self.capacity):
                self.nbr = np.zeros((n, self.capacity), np.int32)
                self.count = np.zeros(n, np.int32)
            elif cells is not None:
                self.count[:] = 0
            build = build_half_list if n >= PARALLEL_BUILD_MIN else build_half_list_serial
            largest = build(state.positions, sorted_cell, cell_start, stencil, shift, offsets,
                            half, box.lo_array, box.L, box.periodic_array, ncell,
                            self.r_list ** 2, rows, self.nbr, self.count)
            if largest <= self.capacity:
                if largest < 0.6 * self.capacity:  # shrink after a dense start
                    self.capacity = int(largest * 1.3) + 4
                    self.nbr = np.ascontiguousarray(self.nbr[:, :self.capacity])
                break
            self.capacity = int(largest * 1.2) + 4
        if self.exclude_same_molecule:
            remove_same_molecule(self.nbr, self.count, state.molecule)
        if self.excluded_pairs is not None:
            self.excluded_pairs.apply(self.nbr, self.count, state.tags)
        self.reference = state.positions.copy()
        self.builds += 1
        self.generation += 1
        return perm

    def restore(self, state, box, reference, capacity: int = 0, cells=None, shear=None):
        """Rebuild the list as it was when ``reference`` was taken; ``state`` keeps its rows.

        For continuing from a checkpoint: ``reference`` are the positions of the last build
        (``self.reference``), in the current row order. The list is rebuilt by :meth:`build`
        on those positions (which it leaves in place: they are wrapped and in (cell, tag)
        order already), then the current positions and images are put back; rows are not
        permuted and positions not wrapped, so the list (and the pair order within it) is
        the one the uninterrupted run had. Raises :class:`InputError` if ``reference`` is
        not in the order a build leaves. ``cells``, ``shear``: as in :meth:`build`
        (``shear`` with the offset of the last build).
        """
        ref = np.ascontiguousarray(reference, dtype=np.float64)
        if ref.shape != state.positions.shape:
            raise InputError(f"neighbour-list reference: shape {ref.shape}, expected "
                             f"{state.positions.shape}")
        positions, image, builds = state.positions, state.image, self.builds
        state.positions, state.image = ref.copy(), image.copy()
        self.capacity = max(int(capacity), self.capacity)
        velocities = state.velocities.copy()  # a sheared wrap would slide them
        perm = self.build(state, box, cells=cells, shear=shear)
        state.velocities = velocities[perm]
        if not np.array_equal(perm, np.arange(state.n)):
            state.permute(np.argsort(perm))  # put the rows back before refusing
        state.positions, state.image, self.builds = positions, image, builds
        if not np.array_equal(perm, np.arange(state.n)):
            raise InputError("neighbour-list reference positions are not in the row order of "
                             "the last build; the checkpoint is inconsistent")
