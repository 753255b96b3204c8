"""The decomposition of the pencils of cells over ranks, and the distributed code path on one
process (no MPI needed).

* Every block (pencil, or segment of a pencil with parallel.x_segments) has exactly one
  owner, the parts are as even as the counts allow, and each rank holds every block its
  tasks touch (the half stencil: y - 1 .. y + 1, z .. z + 1, one segment either side).
* Two same-colour tasks of different ranks touch disjoint blocks (what makes the exchange
  after each colour well defined), and two same-colour tasks touch disjoint cells (what
  makes the colouring right), checked by brute force on periodic and closed grids.
* A rank grid that cannot exist is refused naming ``parallel.grid``.
* A :class:`~dissipy.parallel.Domain` over a single-process communicator runs the
  distributed code path (per-colour kernel calls, task-order reductions, gathers) and gives
  the bits of the plain run: the comparison of P = 1 with P = 2 and 4 is test_mpi.py.
"""

import numpy as np
import pytest

from dissipy.config import ConfigError
from dissipy.config.build import build_simulation
from dissipy.config.loader import load_file
from dissipy.errors import InputError
from dissipy.neighbor.cells import cell_colouring, colourable_grid, x_segment_bounds
from dissipy.parallel import Decomposition, Domain, SerialComm, choose_rank_grid
from pathlib import Path

EXAMPLE = Path(__file__).parents[2] / "examples" / "groot_warren.toml"


CASES = [((5, 6, 6), (True, True, True), 2, 1), ((5, 6, 6), (True, True, True), 4, 1),
         ((4, 9, 4), (True, True, True), 3, 1), ((5, 7, 5), (True, False, False), 6, 1),
         ((3, 3, 3), (True, True, True), 2, 1),
         # pencils cut into segments along x (parallel.x_segments): ranks along x too
         ((12, 3, 3), (True, True, True), 4, 4), ((9, 3, 4), (False, True, True), 3, 3),
         ((16, 4, 3), (True, True, False), 8, 6)]


@pytest.mark.parametrize("ncell, periodic, size, nseg", CASES)
def test_owners_ghosts_and_colours(ncell, periodic, size, nseg):
    grid, periods = colourable_grid(ncell, periodic)
    seg = x_segment_bounds(int(grid[0]), nseg, periodic[0])
    d = Decomposition(grid, periodic, size, np.asarray(grid, float), seg_bounds=seg)
    nblock = d.nblocks
    assert nblock == nseg * grid[1] * grid[2]
    assert d.owner.shape == (nblock,) and set(d.owner.tolist()) == set(range(size))
    if nseg > 1:
        assert d.grid[0] > 1  # a box long along x is cut along x
    counts = np.bincount(d.owner, minlength=size)
    assert counts.max() - counts.min() <= max(d.ny, d.nz) * nseg  # as even as counts allow
    for q in range(nblock):
        assert d.held[d.owner[q], q]
        for r in d.touched_by_block(q):
            assert d.held[d.owner[q], r]  # the owner of a task holds all it touches
        assert d.held[d.owner[q], d.block_of_cell(d.touched_cells_of_block(q))].all()
    tasks, colour_start = cell_colouring(grid, periods, nseg, periodic[0])
    assert len(colour_start) - 1 == int(np.prod(periods)) * (2 if nseg > 1 else 1)
    block = d.block_of_cell(tasks[:, 0])
    assert np.array_equal(np.sort(block), np.arange(nblock))  # one task per block
    assert np.array_equal(d.block_cells[block], tasks[:, 0])
    assert np.array_equal(d.block_cells[block + 1], tasks[:, 1])
    for c in range(len(colour_start) - 1):
        blocks = block[colour_start[c]:colour_start[c + 1]]
        # the cells each rank sends after the colour: disjoint, so every copy is
        # overwritten by the one rank that updated it (blocks may be shared: neighbouring
        # segments of one pencil run in one colour)
        sets = [set(d.touched_cells(r, blocks).tolist()) for r in range(size)]
        for r in range(size):
            for s in range(r + 1, size):
                assert not sets[r] & sets[s]
        seen = set()  # and task by task (what the threads of one process rely on)
        for q in blocks:
            cells = set(d.touched_cells_of_block(int(q)).tolist())
            assert not cells & seen
            seen |= cells


@pytest.mark.parametrize("ncell, periodic, size, nseg", CASES)
def test_same_colour_tasks_touch_disjoint_cells(ncell, periodic, size, nseg):
    """Brute force over the half stencil (dz > 0, or dz = 0 and dy > 0, or dz = dy = 0 and
    dx > 0, each in [-1, 1]): the cells two tasks of one colour may update never overlap."""
    grid, periods = colourable_grid(ncell, periodic)
    nx, ny, nz = (int(g) for g in grid)
    tasks, colour_start = cell_colouring(grid, periods, nseg, periodic[0])
    half = [(dx, dy, dz) for dz in (-1, 0, 1) for dy in (-1, 0, 1) for dx in (-1, 0, 1)
            if dz > 0 or (dz == 0 and (dy > 0 or (dy == 0 and dx >= 0)))]

    def touched(task):
        out = set()
        for cell in range(task[0], task[1]):
            x, y, z = cell % nx, (cell // nx) % ny, cell // (nx * ny)
            for dx, dy, dz in half:
                u = [x + dx, y + dy, z + dz]
                if all(0 <= u[a] < n or periodic[a] for a, n in enumerate((nx, ny, nz))):
                    out.add((u[0] % nx) + nx * ((u[1] % ny) + ny * (u[2] % nz)))
        return out

    for c in range(len(colour_start) - 1):
        seen = set()
        for task in tasks[colour_start[c]:colour_start[c + 1]]:
            cells = touched(task)
            assert not cells & seen
            seen |= cells


def test_segments_need_two_cells_and_an_even_count_on_a_periodic_axis():
    with pytest.raises(InputError, match="at most 2 segments") as exc:
        x_segment_bounds(5, 3, True)
    assert exc.value.param == "parallel.x_segments"
    with pytest.raises(InputError, match="an even number"):
        x_segment_bounds(12, 3, True)
    assert x_segment_bounds(9, 3, False).tolist() == [0, 3, 6, 9]


def test_impossible_rank_grid_is_refused():
    with pytest.raises(InputError, match="10 processes cannot share 1 x 3 x 3 blocks") as exc:
        choose_rank_grid(1, 3, 3, 10, (5.0, 5.0, 5.0))
    assert exc.value.param == "parallel.grid"
    assert "parallel.x_segments" in str(exc.value)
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


def test_bad_segment_count_is_refused_by_key_before_any_run():
    cfg = load_file(EXAMPLE, ["system.box=8", "parallel.x_segments=3"])  # 5 cells along x
    with pytest.raises(ConfigError) as exc:
        build_simulation(cfg)
    (problem,) = exc.value.problems
    assert problem.path == "parallel.x_segments" and "an even number" in problem.message


@pytest.mark.parametrize("reach", [1, 2])
def test_bonded_reach_adds_the_ghost_pencils_on_every_side(reach):
    """With ``reach`` (bonded molecules) a rank also holds the blocks within ``reach``
    pencils along y and z, on both sides, of every block it owns: the sites of its bonds
    and angles; without it the ring of the pair loops alone (the lower z side not held)."""
    ncell, periodic = (5, 6, 10), (True, True, True)
    plain = Decomposition(ncell, periodic, 4, (8.0, 8.0, 16.0), grid=(1, 4))
    d = Decomposition(ncell, periodic, 4, (8.0, 8.0, 16.0), grid=(1, 4), reach=reach)
    assert np.array_equal(d.owner, plain.owner)
    assert np.all(d.held >= plain.held)
    for q in range(d.nblocks):
        b, c = q % 6, q // 6
        for dz in range(-reach, reach + 1):
            for dy in range(-reach, reach + 1):
                assert d.held[d.owner[q], (b + dy) % 6 + 6 * ((c + dz) % 10)]
    # the rank owning z pencils 0-1 holds z = 9 .. 2 (reach 1) or 8 .. 3 (reach 2); the
    # pair loops alone 0 .. 2
    held_z = sorted({int(q) // 6 for q in np.flatnonzero(d.held[0])})
    assert held_z == {1: [0, 1, 2, 9], 2: [0, 1, 2, 3, 8, 9]}[reach]
    assert sorted({int(q) // 6 for q in np.flatnonzero(plain.held[0])}) == [0, 1, 2]


def test_molecular_features_not_distributed_are_refused_by_key():
    """SDPD chains and a sheared molecular box do not run on several processes: refused
    naming the key, before anything runs."""
    from types import SimpleNamespace  # noqa: PLC0415 (this test only)

    dom = Domain(SerialComm())
    for name, shear, key in (("sdpd_shardlow", None, "dynamics.integrator"),
                             ("shardlow", object(), "shear")):
        sim = SimpleNamespace(integrator=SimpleNamespace(name=name), modifiers=[],
                              topology=object(), shear=shear)
        with pytest.raises(InputError, match="bonded molecules") as exc:
            dom.check_supported(sim)
        assert exc.value.param == key
    dom.check_supported(SimpleNamespace(integrator=SimpleNamespace(name="shardlow"),
                                        modifiers=[], topology=object(), shear=None))
