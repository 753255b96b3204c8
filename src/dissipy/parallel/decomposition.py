"""Domain decomposition of the cell grid over a grid of ranks.

The unit of work of every pair loop is a *pencil*: the x-row of cells ``(0..n_x - 1, b, c)``
(:func:`dissipy.neighbor.cells.cell_colouring`), whose rows are contiguous in the (cell, tag)
order. Ranks own whole pencils: the ``n_y x n_z`` pencils are cut into a ``P_y x P_z`` grid
of blocks along y and z, each block as even as the cell counts allow. A rank also holds
*ghost* copies of the pencils its tasks touch and it does not own: the task of pencil
``(b, c)`` updates the particles of pencils ``b - 1 .. b + 1`` along y and ``c .. c + 1``
along z (the half stencil), so the ghost ring is one pencil wide on both y sides and on the
upper z side (wrapped on periodic axes, clipped on the others).

Pencil ``p = b + n_y c`` (the order of the cells). Everything here is plain NumPy on small
arrays (one entry per pencil) and the same on every rank.
"""

import numpy as np

from ..errors import InputError


def split(n: int, parts: int) -> np.ndarray:
    """Bounds of ``parts`` contiguous blocks of ``n`` items as even as possible:
    block ``k`` is ``bounds[k] <= i < bounds[k + 1]``."""
    return np.array([(k * n) // parts for k in range(parts + 1)], dtype=np.int64)


def choose_rank_grid(ny: int, nz: int, size: int, lengths) -> tuple[int, int]:
    """``(P_y, P_z)`` with ``P_y P_z = size``, each at most the pencils along its axis, that
    gives the fewest ghost pencils in all (the least communication); ties go to more cuts
    along the longer of y and z. Raises :class:`InputError` when no such grid exists."""
    best = None
    for py in range(1, size + 1):
        if size % py:
            continue
        pz = size // py
        if py > ny or pz > nz:
            continue
        # ghost pencils per rank ~ 2 (ny/py) [z cut] + (nz/pz) 2 [y cut] + corners
        ghosts = (2 * (nz / pz) if py > 1 else 0.0) + ((ny / py) if pz > 1 else 0.0)
        ghosts += 2.0 if (py > 1 and pz > 1) else 0.0
        key = (ghosts, -py if lengths[1] >= lengths[2] else -pz)
        if best is None or key < best[0]:
            best = (key, (py, pz))
    if best is None:
        raise InputError(
            f"{size} processes cannot share {ny} x {nz} pencils of cells (the cell grid "
            f"across y and z): use at most {ny * nz} processes, a number that factors into "
            f"P_y <= {ny} times P_z <= {nz}, or a wider box", param="parallel.grid")
    return best[1]


class Decomposition:
    """Which rank owns and which ranks hold each pencil; what each colour's tasks touch.

    Parameters
    ----------
    ncell : (3,) int
        Cells per axis of the (colourable) grid of the neighbour list.
    periodic : (3,) bool
    size : int
        Number of ranks.
    lengths : (3,) float
        Box lengths (to break ties of the rank grid).
    grid : (int, int), optional
        ``(P_y, P_z)`` chosen by the user; default :func:`choose_rank_grid`.
    """

    def __init__(self, ncell, periodic, size, lengths, grid=None):
        self.nx, self.ny, self.nz = (int(x) for x in ncell)
        self.periodic = tuple(bool(p) for p in periodic)
        self.size = int(size)
        if grid is None:
            grid = choose_rank_grid(self.ny, self.nz, self.size, lengths)
        py, pz = (int(g) for g in grid)
        if py * pz != self.size or py < 1 or pz < 1:
            raise InputError(f"parallel.grid = {[py, pz]}: P_y P_z must equal the number of "
                             f"processes ({self.size})", param="parallel.grid")
        if py > self.ny or pz > self.nz:
            raise InputError(f"parallel.grid = {[py, pz]}: at most {self.ny} x {self.nz} "
                             "(the pencils of cells along y and z)", param="parallel.grid")
        self.grid = (py, pz)
        self.ybounds = split(self.ny, py)
        self.zbounds = split(self.nz, pz)
        npen = self.ny * self.nz
        b = np.arange(npen) % self.ny
        c = np.arange(npen) // self.ny
        iy = np.searchsorted(self.ybounds, b, side="right") - 1
        iz = np.searchsorted(self.zbounds, c, side="right") - 1
        #: owner rank of every pencil
        self.owner = (iy + py * iz).astype(np.int64)
        #: ``held[r, p]``: rank ``r`` holds pencil ``p`` (owned or ghost)
        self.held = np.zeros((self.size, npen), dtype=bool)
        for p in range(npen):
            self.held[self.owner[p], p] = True
        for p in range(npen):
            for q in self.touched_by_pencil(p):
                self.held[self.owner[p], q] = True

    @property
    def npencils(self) -> int:
        return self.ny * self.nz

    def touched_by_pencil(self, p: int) -> list[int]:
        """The pencils whose particles the task of pencil ``p`` may update (itself first)."""
        b, c = p % self.ny, p // self.ny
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
                q = by + self.ny * cz
                if q not in out:
                    out.append(q)
        return out

    def touched(self, rank: int, pencils) -> np.ndarray:
        """Sorted pencils that the tasks of ``pencils`` (owned by ``rank``) may update."""
        mask = np.zeros(self.npencils, dtype=bool)
        for p in pencils:
            if self.owner[p] == rank:
                mask[self.touched_by_pencil(int(p))] = True
        return np.flatnonzero(mask)

    def ghost_ranks(self, p: int) -> np.ndarray:
        """Ranks other than the owner that hold a copy of pencil ``p``."""
        r = np.flatnonzero(self.held[:, p])
        return r[r != self.owner[p]]
