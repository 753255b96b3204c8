"""Box, State and the builders: validation, counts, reproducibility, wrapping bookkeeping."""

import numpy as np
import pytest

import dissipy as dp
from dissipy.errors import InputError
from dissipy.neighbor import NeighborList
from dissipy.state.geometry import wrap_positions


# ------------------------------------------------------------------------------------ Box
@pytest.mark.parametrize("kwargs, match", [
    (dict(lengths=(-1.0, 2.0, 2.0)), r"box.lengths\[0\]"),
    (dict(lengths=(2.0, 0.0, 2.0)), r"box.lengths\[1\]"),
    (dict(lengths=(2.0, 2.0, float("nan"))), r"box.lengths\[2\]"),
    (dict(lengths=(2.0, 2.0)), "three edge lengths"),
    (dict(lengths=(2.0, 2.0, 2.0), periodic=(1, 1, 1)), "three booleans"),
    (dict(lengths=(2.0, 2.0, 2.0), periodic=(True, "yes", True)), "three booleans"),
    (dict(lengths=(2.0, 2.0, 2.0), periodic=(True, True)), "three booleans"),
    (dict(lengths=(2.0, 2.0, 2.0), lo=(0.0, float("inf"), 0.0)), r"box.lo\[1\]"),
])
def test_box_validation(kwargs, match):
    with pytest.raises(InputError, match=match):
        dp.Box(**kwargs)


def test_box_accepts_numpy_bools_and_converts():
    box = dp.Box(np.array([1, 2, 3]), periodic=np.array([True, False, True]), lo=(1, -1, 0))
    assert box.lengths == (1.0, 2.0, 3.0) and box.periodic == (True, False, True)
    assert all(type(p) is bool for p in box.periodic)
    assert box.volume == 6.0 and box.hi == (2.0, 1.0, 3.0)
    np.testing.assert_array_equal(box.L, [1.0, 2.0, 3.0])
    np.testing.assert_array_equal(box.periodic_array, [True, False, True])


@pytest.mark.parametrize("lengths, periodic, expected", [
    ((4.0, 6.0, 8.0), (True, True, True), 2.0),
    ((4.0, 6.0, 8.0), (False, True, True), 3.0),
    ((4.0, 6.0, 8.0), (False, True, False), 3.0),
    ((4.0, 6.0, 8.0), (False, False, False), float("inf")),
])
def test_max_cutoff(lengths, periodic, expected):
    assert dp.Box(lengths, periodic=periodic).max_cutoff() == expected


def test_minimum_image_only_on_periodic_axes():
    box = dp.Box((4.0, 4.0, 4.0), periodic=(True, False, True))
    d = box.minimum_image([[3.0, 3.0, -3.5], [-1.9, -2.5, 1.9]])
    np.testing.assert_allclose(d, [[-1.0, 3.0, 0.5], [-1.9, -2.5, 1.9]])


def test_simulation_refuses_cutoff_beyond_half_box():
    box = dp.Box.cubic(1.8)
    soft = dp.forces.SoftRepulsion()
    soft.params[("A", "A")] = dict(a=25.0, r_cut=1.0)
    state = dp.random_state(box, n=10, seed=1)
    with pytest.raises(InputError, match="half the shortest periodic"):
        dp.Simulation(state, box, forces=[soft], integrator=dp.dynamics.VelocityVerlet(0.01))


# ---------------------------------------------------------------------------------- State
def good(n=4):
    return dict(positions=np.zeros((n, 3)) + np.arange(n)[:, None], velocities=np.ones((n, 3)),
                masses=np.ones(n), typeid=np.zeros(n, int), type_names=["A"])


@pytest.mark.parametrize("change, match", [
    (dict(positions=np.zeros((4, 2))), "positions"),
    (dict(positions=np.zeros(12)), "positions"),
    (dict(velocities=np.zeros((3, 3))), "velocities"),
    (dict(masses=np.array([1.0, -1.0, 1.0, 1.0])), "masses"),
    (dict(masses=np.array([1.0, 0.0, 1.0, 1.0])), "masses"),
    (dict(masses=np.array([1.0, np.nan, 1.0, 1.0])), "masses"),
    (dict(typeid=np.array([0, 1, 0, 0])), "typeid"),
    (dict(typeid=np.array([0, -1, 0, 0])), "typeid"),
    (dict(typeid=np.zeros(3, int)), "typeid"),
    (dict(type_names=["A", "A"]), "type_names"),
    (dict(type_names=[]), "type_names"),
    (dict(tags=[0, 1, 1, 2]), "tags"),
    (dict(tags=[0, 1, -2, 3]), "tags"),
    (dict(tags=[0, 1, 2, 2**32 - 1]), "tags"),
    (dict(tags=[0, 1, 2]), "tags"),
    (dict(image=np.zeros((4, 2))), "image"),
    (dict(forces=np.zeros((4, 4))), "forces"),
    (dict(charge=np.zeros(4)), "unknown particle field 'charge'"),
    (dict(internal_energy=np.zeros((4, 3))), "internal_energy"),
    (dict(velocities=np.full((4, 3), np.inf)), "velocities"),
    (dict(positions=np.full((4, 3), np.nan)), "positions"),
])
def test_state_validation(change, match):
    kw = {**good(), **change}
    with pytest.raises(InputError, match=match):
        dp.State(**kw)


def test_state_masses_of_wrong_length_raise_input_error():
    with pytest.raises(InputError, match="masses"):
        dp.State(**{**good(), "masses": np.ones(5)})


def test_state_does_not_alias_caller_positions():
    pos = np.array([[5.5, 1.0, 1.0], [1.0, 1.0, 1.0]])
    state = dp.state_from_arrays(pos)
    NeighborList(1.0).build(state, dp.Box.cubic(4.0))
    np.testing.assert_array_equal(pos, [[5.5, 1.0, 1.0], [1.0, 1.0, 1.0]])


def test_state_does_not_alias_caller_masses():
    m = np.ones(3)
    state = dp.State(np.zeros((3, 3)), np.zeros((3, 3)), m, [0, 0, 0], ["A"])
    assert not np.shares_memory(state.masses, m)
    assert state.masses.flags.writeable


def test_state_defaults_and_copies():
    kw = good()
    s = dp.State(**kw, internal_energy=np.arange(4.0), tags=[9, 3, 5, 1])
    np.testing.assert_array_equal(s.image, 0)
    np.testing.assert_array_equal(s.forces, 0.0)
    assert s.tags.dtype == np.int64 and s.typeid.dtype == np.int32 and s.image.dtype == np.int32
    assert s.n == 4
    assert s.field_names() == ["positions", "velocities", "masses", "typeid", "tags", "image",
                               "forces", "internal_energy"]
    kw["velocities"][0, 0] = 99.0  # the state owns copies of the caller's arrays
    kw["typeid"][0] = 7
    assert s.velocities[0, 0] == 1.0 and s.typeid[0] == 0
    c = s.copy()
    c.velocities[0] = 5.0
    assert s.velocities[0, 0] == 1.0
    s.permute(np.array([3, 2, 1, 0]))
    np.testing.assert_array_equal(s.tags, [1, 5, 3, 9])
    np.testing.assert_array_equal(s.internal_energy, [3.0, 2.0, 1.0, 0.0])


def test_scalar_mass_broadcasts_and_defaults_tags():
    s = dp.State(np.zeros((3, 3)), np.zeros((3, 3)), 2.5, [0, 0, 0], ["A"])
    np.testing.assert_array_equal(s.masses, [2.5, 2.5, 2.5])
    np.testing.assert_array_equal(s.tags, [0, 1, 2])


def test_state_from_arrays_defaults():
    s = dp.state_from_arrays(np.zeros((5, 3)))
    np.testing.assert_array_equal(s.velocities, 0.0)
    np.testing.assert_array_equal(s.typeid, 0)
    assert s.type_names == ["A"] and s.n == 5


# ------------------------------------------------------------------------------- builders
def test_random_state_density_and_count():
    box = dp.Box((4.0, 5.0, 3.0), lo=(-1.0, 2.0, 0.5))
    s = dp.random_state(box, density=3.0, seed=1)
    assert s.n == 180
    assert dp.random_state(box, n=37, seed=1).n == 37
    lo, hi = np.array(box.lo), np.array(box.hi)
    assert np.all(s.positions >= lo) and np.all(s.positions < hi)
    np.testing.assert_allclose(s.total_momentum(), 0.0, atol=1e-12)
    np.testing.assert_array_equal(s.tags, np.arange(180))


def test_random_state_types_fractions_masses():
    box = dp.Box.cubic(4.0)
    s = dp.random_state(box, n=101, types=["A", "B", "C"], fractions=[0.5, 0.3, 0.2],
                        masses={"B": 2.0, "C": 5.0}, seed=3)
    counts = np.bincount(s.typeid, minlength=3)
    assert counts.sum() == 101 and np.all(np.abs(counts - [50.5, 30.3, 20.2]) <= 1)
    np.testing.assert_array_equal(s.masses, np.array([1.0, 2.0, 5.0])[s.typeid])
    with pytest.raises(InputError, match="fractions"):
        dp.random_state(box, n=10, types=["A", "B"], fractions=[0.5, 0.6], seed=1)
    with pytest.raises(InputError, match="unknown types"):
        dp.random_state(box, n=10, types=["A"], masses={"Z": 1.0}, seed=1)


def test_random_state_temperature():
    s = dp.random_state(dp.Box.cubic(6.0), n=600, temperature=2.0, masses=3.0, seed=4)
    t = 2 * s.kinetic_energy() / (3 * s.n - 3)
    assert abs(t - 2.0) < 4 * 2.0 * np.sqrt(2 / (3 * s.n))  # four standard errors


@pytest.mark.parametrize("kwargs, match", [
    (dict(n=10), "seed is not set"),
    (dict(n=10, seed=-1), "seed"),
    (dict(n=10, seed=2**32), "seed"),
    (dict(n=10, seed=1.5), "seed"),
    (dict(seed=1), "exactly one"),
    (dict(n=10, density=3.0, seed=1), "exactly one"),
    (dict(n=0, seed=1), "n"),
    (dict(density=-1.0, seed=1), "density"),
])
def test_random_state_arguments(kwargs, match):
    with pytest.raises(InputError, match=match):
        dp.random_state(dp.Box.cubic(3.0), **kwargs)


def test_random_state_reproducible():
    box = dp.Box.cubic(3.0)
    a = dp.random_state(box, n=50, types=["A", "B"], seed=12)
    b = dp.random_state(box, n=50, types=["A", "B"], seed=12)
    c = dp.random_state(box, n=50, types=["A", "B"], seed=13)
    for name in a.field_names():
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
    assert not np.array_equal(a.positions, c.positions)
    assert not np.array_equal(a.velocities, c.velocities)


@pytest.mark.parametrize("lattice, per_cell", [("sc", 1), ("bcc", 2), ("fcc", 4)])
def test_lattice_counts_and_spacing(lattice, per_cell):
    box = dp.Box((4.0, 6.0, 8.0), lo=(1.0, 0.0, -2.0))
    s = dp.lattice_state(box, (2, 3, 4), lattice, seed=1)
    assert s.n == 24 * per_cell
    assert np.all(s.positions >= box.lo_array) and np.all(s.positions < box.lo_array + box.L)
    # nearest-neighbour distance of each lattice with a cubic unit cell of edge 2
    i, j = np.triu_indices(s.n, 1)
    d = np.linalg.norm(box.minimum_image(s.positions[i] - s.positions[j]), axis=1)
    expected = {"sc": 2.0, "bcc": np.sqrt(3.0), "fcc": np.sqrt(2.0)}[lattice]
    assert d.min() == pytest.approx(expected, rel=1e-12)
    assert dp.lattice_state(box, 2, lattice, seed=1).n == 8 * per_cell


def test_lattice_arguments():
    box = dp.Box.cubic(3.0)
    with pytest.raises(InputError, match="lattice"):
        dp.lattice_state(box, 2, "hcp", seed=1)
    with pytest.raises(InputError, match="seed"):
        dp.lattice_state(box, 2, "sc")
    with pytest.raises(InputError, match="cells"):
        dp.lattice_state(box, (2, 0, 2), "sc", seed=1)
    a = dp.lattice_state(box, 2, "fcc", types=["A", "B"], seed=5)
    b = dp.lattice_state(box, 2, "fcc", types=["A", "B"], seed=5)
    np.testing.assert_array_equal(a.typeid, b.typeid)
    np.testing.assert_array_equal(a.velocities, b.velocities)


# ------------------------------------------------------------------------- wrap_positions
def test_wrap_positions_image_bookkeeping():
    box = dp.Box((2.0, 3.0, 5.0), periodic=(True, True, False), lo=(-1.0, 0.5, 0.0))
    rng = np.random.default_rng(7)
    pos = box.lo_array + rng.uniform(-2.5, 3.5, (200, 3)) * box.L
    pos[:, 2] = rng.uniform(0.0, 5.0, 200)  # inside along the non-periodic axis
    image = rng.integers(-3, 4, (200, 3)).astype(np.int32)
    unwrapped = pos + image * box.L
    p, im = pos.copy(), image.copy()
    lost, first = wrap_positions(p, im, box.lo_array, box.L, box.periodic_array)
    assert (lost, first) == (0, -1)
    np.testing.assert_allclose(p + im * box.L, unwrapped, rtol=0, atol=1e-12)
    assert np.all(p[:, :2] >= box.lo_array[:2]) and np.all(p[:, :2] < box.lo_array[:2] + box.L[:2])
    np.testing.assert_array_equal(p[:, 2], pos[:, 2])
    np.testing.assert_array_equal(im[:, 2], image[:, 2])
    # integer shifts exactly as floor((x - lo) / L)
    np.testing.assert_array_equal(im[:, :2] - image[:, :2],
                                  np.floor((pos[:, :2] - box.lo_array[:2]) / box.L[:2]))
    # a wrapped state wraps to itself
    p2, im2 = p.copy(), im.copy()
    wrap_positions(p2, im2, box.lo_array, box.L, box.periodic_array)
    np.testing.assert_array_equal(p2, p)
    np.testing.assert_array_equal(im2, im)


def test_wrap_positions_upper_edge_goes_to_lower_edge():
    L = np.array([3.0, 3.0, 3.0])
    p = np.array([[3.0, 6.0, -3.0]])
    im = np.zeros((1, 3), np.int32)
    wrap_positions(p, im, np.zeros(3), L, np.ones(3, bool))
    np.testing.assert_array_equal(p, [[0.0, 0.0, 0.0]])
    np.testing.assert_array_equal(im, [[1, 2, -1]])


def test_wrap_positions_counts_lost_particles():
    box = dp.Box((2.0, 2.0, 2.0), periodic=(True, False, False))
    p = np.array([[0.5, 1.0, 1.0], [0.5, 2.5, 1.0], [0.5, 1.0, -0.1], [7.0, 2.0, 0.0]])
    lost, first = wrap_positions(p, np.zeros((4, 3), np.int32), box.lo_array, box.L,
                                 box.periodic_array)
    assert (lost, first) == (2, 1)


@pytest.mark.parametrize("x, length", [(-5e-324, 3.0), (-0.9, 0.3), (-5.500000000000001, 1.1)])
def test_wrap_positions_round_off_below_lower_edge(x, length):
    L = np.full(3, length)
    p = np.array([[x, 0.5 * length, 0.5 * length]])
    im = np.zeros((1, 3), np.int32)
    wrap_positions(p, im, np.zeros(3), L, np.ones(3, bool))
    assert 0.0 <= p[0, 0] < length, (p[0, 0], im[0, 0])
