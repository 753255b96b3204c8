"""Domain decomposition of the cell grid over a grid of ranks.

The unit of work of every pair loop is a *block*: a segment of an x-row of cells (a pencil
``(b, c)``: the cells ``(0..n_x - 1, b, c)``), by default the whole pencil
(:func:`dissipy.neighbor.cells.cell_colouring`; ``n_seg`` segments per pencil with
``parallel.x_segments``), whose rows are contiguous in the (cell, tag) order. Ranks own whole
blocks: the ``n_seg x n_y x n_z`` blocks are cut into a ``P_x x P_y x P_z`` grid (``P_x <=
n_seg``), each part as even as the counts allow. A rank also holds *ghost* copies of the
blocks its tasks touch and it does not own: the task of segment ``s`` of pencil ``(b, c)``
updates particles of pencils ``b - 1 .. b + 1`` along y and ``c .. c + 1`` along z (the half
stencil) and, along x, of the cells one past each end of the segment, in segments ``s - 1 ..
s + 1``. So the ghost ring is one pencil wide on both y sides and the upper z side, and one
segment long on both x sides (wrapped on periodic axes, clipped on the others).

Block ``q = s + n_seg (b + n_y c)`` (the order of the cells). Everything here is plain NumPy
on small arrays (one entry per block) and the same on every rank.
"""

import numpy as np

from ..errors import InputError


def split(n: int, parts: int) -> np.ndarray:
    """Bounds of ``parts`` contiguous blocks of ``n`` items as even as possible:
    block ``k`` is ``bounds[k] <= i < bounds[k + 1]``."""
    return np.array([(k * n) // parts for k in range(parts + 1)], dtype=np.int64)


def _ghost_cells(counts, parts):
    """Estimated cells a rank exchanges per pair loop for a rank grid ``parts`` over the
    ``counts = (n_x cells, n_y, n_z)``: its part grown by one cell along x (both sides),
    y (both sides) and z (upper side) wherever the axis is cut."""
    lx, ly, lz = (c / p for c, p in zip(counts, parts))
    gx = 2.0 if parts[0] > 1 else 0.0
    gy = 2.0 if parts[1] > 1 else 0.0
    gz = 1.0 if parts[2] > 1 else 0.0
    return (lx + gx) * (ly + gy) * (lz + gz) - lx * ly * lz


def choose_rank_grid(nseg: int, ny: int, nz: int, size: int, lengths,
                     nx: int | None = None) -> tuple[int, int, int]:
    """``(P_x, P_y, P_z)`` with ``P_x P_y P_z = size``, each at most the blocks along its
    axis (``P_x <= n_seg``), that gives the fewest halo cells per rank (the least
    communication); ties go to more cuts along the longer axes. Raises :class:`InputError`
    when no such grid exists."""
    nx = nseg if nx is None else nx
    best = None
    order = np.argsort(-np.asarray(lengths, dtype=float), kind="stable")
    for px in range(1, size + 1):
        if size % px or px > nseg:
            continue
        for py in range(1, size // px + 1):
            if (size // px) % py:
                continue
            pz = size // px // py
            if py > ny or pz > nz:
                continue
            parts = (px, py, pz)
            key = (round(_ghost_cells((nx, ny, nz), parts), 9),
                   tuple(-parts[a] for a in order))
            if best is None or key < best[0]:
                best = (key, parts)
    if best is None:
        hint = ("" if nseg > 1 else "; a box long along x can be cut along x too with "
                "parallel.x_segments (segments of the pencils)")
        raise InputError(
            f"{size} processes cannot share {nseg} x {ny} x {nz} blocks of cells (segments "
            f"along x x pencils along y and z): use at most {nseg * ny * nz} processes, a "
            f"number that factors into P_x <= {nseg} times P_y <= {ny} times P_z <= {nz}, or "
            f"a wider box{hint}", param="parallel.grid")
    return best[1]


class Decomposition:
    """Which rank owns and which ranks hold each block; what each colour's tasks touch.

    Parameters
    ----------
    ncell : (3,) int
        Cells per axis of the (colourable) grid of the neighbour list.
    periodic : (3,) bool
    size : int
        Number of ranks.
    lengths : (3,) float
        Box lengths (to break ties of the rank grid).
    grid : (int, int) or (int, int, int), optional
        ``(P_y, P_z)`` or ``(P_x, P_y, P_z)`` chosen by the user; default
        :func:`choose_rank_grid`.
    seg_bounds : (n_seg + 1,) int, optional
        Cell bounds along x of the segments of every pencil
        (:func:`dissipy.neighbor.cells.x_segment_bounds`); default one segment.
    reach : int, optional
        Extra ghost blocks for bonded terms (:meth:`halo_of_block`): every rank also holds
        the blocks within ``reach`` pencils along y and z (both sides) and ``reach``
        segments along x of each block it owns; default 0 (the ghost ring of the pair
        loops only).
    """

    def __init__(self, ncell, periodic, size, lengths, grid=None, seg_bounds=None, reach=0):
        self.nx, self.ny, self.nz = (int(x) for x in ncell)
        self.periodic = tuple(bool(p) for p in periodic)
        self.size = int(size)
        self.seg_bounds = (np.array([0, self.nx], np.int64) if seg_bounds is None
                           else np.asarray(seg_bounds, dtype=np.int64))
        self.nseg = self.seg_bounds.shape[0] - 1
        if grid is None:
            grid = choose_rank_grid(self.nseg, self.ny, self.nz, self.size, lengths, self.nx)
        grid = tuple(int(g) for g in grid)
        if len(grid) == 2:
            grid = (1,) + grid
        px, py, pz = grid
        if px * py * pz != self.size or min(grid) < 1:
            raise InputError(f"parallel.grid = {list(grid)}: P_x P_y P_z must equal the "
                             f"number of processes ({self.size})", param="parallel.grid")
        if px > self.nseg or py > self.ny or pz > self.nz:
            raise InputError(f"parallel.grid = {list(grid)}: at most {self.nseg} x {self.ny} x "
                             f"{self.nz} (the segments of the pencils along x, set by "
                             "parallel.x_segments, and the pencils of cells along y and z)",
                             param="parallel.grid")
        self.grid = grid
        self.xbounds = split(self.nseg, px)
        self.ybounds = split(self.ny, py)
        self.zbounds = split(self.nz, pz)
        nblock = self.nseg * self.ny * self.nz
        q = np.arange(nblock)
        s, pen = q % self.nseg, q // self.nseg
        b, c = pen % self.ny, pen // self.ny
        ix = np.searchsorted(self.xbounds, s, side="right") - 1
        iy = np.searchsorted(self.ybounds, b, side="right") - 1
        iz = np.searchsorted(self.zbounds, c, side="right") - 1
        #: owner rank of every block
        self.owner = (ix + px * (iy + py * iz)).astype(np.int64)
        #: ``(n_blocks + 1,)`` cell bounds of the blocks (block ``q``: ``block_cells[q] <=
        #: cell < block_cells[q + 1]``)
        self.block_cells = np.append(
            (self.nx * np.arange(self.ny * self.nz)[:, None]
             + self.seg_bounds[None, :-1]).ravel(), self.nx * self.ny * self.nz)
        #: ``held[r, q]``: rank ``r`` holds block ``q`` (owned or ghost)
        self.held = np.zeros((self.size, nblock), dtype=bool)
        for k in range(nblock):
            self.held[self.owner[k], k] = True
        for k in range(nblock):
            for t in self.touched_by_block(k):
                self.held[self.owner[k], t] = True
        self.reach = int(reach)
        if self.reach > 0:
            for k in range(nblock):
                self.held[self.owner[k], self.halo_of_block(k, self.reach)] = True

    @property
    def nblocks(self) -> int:
        return self.nseg * self.ny * self.nz

    def block_of_cell(self, cells) -> np.ndarray:
        """The block of each cell index."""
        cells = np.asarray(cells, dtype=np.int64)
        seg = np.searchsorted(self.seg_bounds, cells % self.nx, side="right") - 1
        return seg + self.nseg * (cells // self.nx)

    def touched_by_block(self, q: int) -> list[int]:
        """The blocks whose particles the task of block ``q`` may update (itself first)."""
        s, pen = q % self.nseg, q // self.nseg
        b, c = pen % self.ny, pen // self.ny
        out = []
        for dz in (0, 1):
            cz = c + dz
            if self.periodic[2]:
                cz %= self.nz
            elif not 0 <= cz < self.nz:
                continue
            for dy in (-1, 0, 1):
                by = b + dy
                if self.periodic[1]:
                    by %= self.ny
                elif not 0 <= by < self.ny:
                    continue
                for ds in ((0, -1, 1) if self.nseg > 1 else (0,)):
                    sx = s + ds
                    if self.periodic[0]:
                        sx %= self.nseg
                    elif not 0 <= sx < self.nseg:
                        continue
                    t = sx + self.nseg * (by + self.ny * cz)
                    if t not in out:
                        out.append(t)
        return out

    def halo_of_block(self, q: int, reach: int) -> np.ndarray:
        """The blocks within ``reach`` pencils along y and z (both sides) and ``reach``
        segments along x of block ``q`` (wrapped on periodic axes, clipped on the others),
        ``q`` included: what the owner of ``q`` holds for the bonded terms of its particles
        (:meth:`dissipy.parallel.Domain.bonded_forces`)."""
        s, pen = q % self.nseg, q // self.nseg
        b, c = pen % self.ny, pen // self.ny

        def axis(centre, n, periodic):
            v = np.arange(centre - reach, centre + reach + 1)
            return np.unique(v % n) if periodic else v[(v >= 0) & (v < n)]

        xs = axis(s, self.nseg, self.periodic[0])
        ys = axis(b, self.ny, self.periodic[1])
        zs = axis(c, self.nz, self.periodic[2])
        return (xs[None, None, :] + self.nseg * (ys[None, :, None]
                                                 + self.ny * zs[:, None, None])).ravel()

    def touched_cells_of_block(self, q: int) -> np.ndarray:
        """The cells whose particles the task of block ``q`` may update: x from one cell
        before the segment to one cell after it, y from ``b - 1`` to ``b + 1``, z from ``c``
        to ``c + 1`` (the half stencil's reach, wrapped or clipped). Two tasks of one colour
        touch disjoint sets (:func:`dissipy.neighbor.cells.cell_colouring`), even where
        they touch the same block (neighbouring segments)."""
        s, pen = q % self.nseg, q // self.nseg
        b, c = pen % self.ny, pen // self.ny

        def axis(lo, hi, n, periodic):
            v = np.arange(lo, hi + 1)
            return np.unique(v % n) if periodic else v[(v >= 0) & (v < n)]

        xs = axis(self.seg_bounds[s] - 1, self.seg_bounds[s + 1], self.nx, self.periodic[0])
        ys = axis(b - 1, b + 1, self.ny, self.periodic[1])
        zs = axis(c, c + 1, self.nz, self.periodic[2])
        return (xs[None, None, :] + self.nx * (ys[None, :, None] + self.ny * zs[:, None, None])
                ).ravel()

    def touched_cells(self, rank: int, blocks) -> np.ndarray:
        """Sorted cells that the tasks of ``blocks`` (those owned by ``rank``) may update."""
        mine = [self.touched_cells_of_block(int(q)) for q in blocks if self.owner[q] == rank]
        return np.unique(np.concatenate(mine)) if mine else np.zeros(0, np.int64)

    def touched(self, rank: int, blocks) -> np.ndarray:
        """Sorted blocks that the tasks of ``blocks`` (owned by ``rank``) may update."""
        mask = np.zeros(self.nblocks, dtype=bool)
        for q in blocks:
            if self.owner[q] == rank:
                mask[self.touched_by_block(int(q))] = True
        return np.flatnonzero(mask)

    def ghost_ranks(self, q: int) -> np.ndarray:
        """Ranks other than the owner that hold a copy of block ``q``."""
        r = np.flatnonzero(self.held[:, q])
        return r[r != self.owner[q]]
