"""The decomposition of the pencils of cells over ranks, and the distributed code path on one
process (no MPI needed).

* Every pencil has exactly one owner, the blocks are as even as the counts allow, and each
  rank holds every pencil its tasks touch (the half stencil: y - 1 .. y + 1, z .. z + 1).
* Two same-colour tasks of different ranks touch disjoint pencils (what makes the exchange
  after each colour well defined), checked by brute force on periodic and closed grids.
* A rank grid that cannot exist is refused naming ``parallel.grid``.
* A :class:`~dissipy.parallel.Domain` over a single-process communicator runs the
  distributed code path (per-colour kernel calls, task-order reductions, gathers) and gives
  the bits of the plain run: the comparison of P = 1 with P = 2 and 4 is test_mpi.py.
"""

import numpy as np
import pytest

from dissipy.config.build import build_simulation
from dissipy.config.loader import load_file
from dissipy.errors import InputError
from dissipy.neighbor.cells import cell_colouring, colourable_grid
from dissipy.parallel import Decomposition, Domain, SerialComm, choose_rank_grid
from pathlib import Path

EXAMPLE = Path(__file__).parents[2] / "examples" / "groot_warren.toml"


@pytest.mark.parametrize("ncell, periodic, size", [
    ((5, 6, 6), (True, True, True), 2), ((5, 6, 6), (True, True, True), 4),
    ((4, 9, 4), (True, True, True), 3), ((5, 7, 5), (True, False, False), 6),
    ((3, 3, 3), (True, True, True), 2)])
def test_owners_ghosts_and_colours(ncell, periodic, size):
    grid, periods = colourable_grid(ncell, periodic)
    d = Decomposition(grid, periodic, size, np.asarray(grid, float))
    npen = d.npencils
    assert d.owner.shape == (npen,) and set(d.owner.tolist()) == set(range(size))
    counts = np.bincount(d.owner, minlength=size)
    assert counts.max() - counts.min() <= max(d.ny, d.nz)  # blocks as even as the counts allow
    for p in range(npen):
        assert d.held[d.owner[p], p]
        for q in d.touched_by_pencil(p):
            assert d.held[d.owner[p], q]  # the owner of a task holds all it touches
    tasks, colour_start = cell_colouring(grid, periods)
    pencil = tasks[:, 0] // grid[0]
    for c in range(len(colour_start) - 1):
        pens = pencil[colour_start[c]:colour_start[c + 1]]
        sets = [set(d.touched(r, pens).tolist()) for r in range(size)]
        for r in range(size):
            for s in range(r + 1, size):
                assert not sets[r] & sets[s]


def test_impossible_rank_grid_is_refused():
    with pytest.raises(InputError, match="10 processes cannot share 3 x 3 pencils") as exc:
        choose_rank_grid(3, 3, 10, (5.0, 5.0, 5.0))
    assert exc.value.param == "parallel.grid"
    with pytest.raises(InputError, match="must equal the number of processes"):
        Decomposition((5, 6, 6), (True,) * 3, 4, (5.0,) * 3, grid=(3, 1))


@pytest.mark.parametrize("integrator", ["shardlow", "velocity_verlet"])
def test_domain_on_one_process_gives_the_plain_bits(integrator):
    cfg = load_file(EXAMPLE, ["system.box=6", f"dynamics.integrator={integrator}"])
    plain = build_simulation(cfg)
    split = build_simulation(cfg, domain=Domain(SerialComm()))
    plain.run(15)
    split.run(15)
    state, reference, _ = split.domain.gather(split)
    for name in plain.state.field_names():
        assert np.array_equal(getattr(plain.state, name), getattr(state, name)), name
    assert np.array_equal(plain.nlist.reference, reference)
    a, b = plain.thermo(), split.thermo()
    for k in ("E_pot", "E_kin", "pressure", "T_conf", "pressure_all"):
        assert np.array_equal(a[k], b[k], equal_nan=True), k
    assert split.domain.rank == 0 and split.domain.size == 1
