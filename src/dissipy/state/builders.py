"""Ways to fill a box: random positions at a given density, simple lattices, arrays.

Random state is always explicit: every builder that draws numbers takes a ``seed`` and uses
``numpy.random.Generator(numpy.random.Philox(seed))``.
"""

import numpy as np

from .. import validation as v
from ..errors import InputError
from .state import State


def _types_and_masses(n, types, fractions, masses, rng):
    types = [types] if isinstance(types, str) else list(types)
    if not types:
        raise InputError("types: give at least one particle type name")
    if fractions is None:
        fractions = [1.0 / len(types)] * len(types)
    fractions = np.asarray(fractions, dtype=float)
    if fractions.shape != (len(types),) or np.any(fractions < 0) or not np.isclose(fractions.sum(), 1):
        raise InputError(f"fractions = {fractions.tolist()}: need one non-negative value per type, summing to 1")
    counts = np.floor(fractions * n).astype(int)
    counts[: n - counts.sum()] += 1  # distribute the remainder
    typeid = np.repeat(np.arange(len(types), dtype=np.int32), counts)
    rng.shuffle(typeid)
    if masses is None:
        masses = 1.0
    if np.isscalar(masses):
        per_type = np.full(len(types), v.positive_real("masses", masses))
    elif isinstance(masses, dict):
        unknown = set(masses) - set(types)
        if unknown:
            raise InputError(f"masses: unknown types {sorted(unknown)}; known: {types}")
        per_type = np.array([v.positive_real(f"masses[{t!r}]", masses.get(t, 1.0)) for t in types])
    else:
        per_type = np.array([v.positive_real(f"masses[{i}]", m) for i, m in enumerate(masses)])
        if per_type.shape != (len(types),):
            raise InputError(f"masses: need one value per type ({len(types)})")
    return types, typeid, per_type[typeid]


def maxwell_boltzmann(masses, temperature, rng, remove_drift=True):
    """Velocities drawn from the Maxwell–Boltzmann law at ``temperature`` [energy] (k_B = 1).

    With ``remove_drift`` the centre-of-mass velocity is subtracted (total momentum zero).
    """
    t = v.nonnegative_real("temperature", temperature)
    vel = rng.standard_normal((masses.size, 3)) * np.sqrt(t / masses)[:, None]
    if remove_drift and masses.size > 1:
        vel -= (masses[:, None] * vel).sum(axis=0) / masses.sum()
    return vel


def random_state(box, n=None, density=None, types=("A",), fractions=None, masses=None,
                 temperature=1.0, seed=None) -> State:
    """Particles at uniformly random positions with Maxwell–Boltzmann velocities.

    Parameters
    ----------
    box : Box
    n : int, optional
        Number of particles; or give ``density`` [1/length^3] instead.
    types : sequence of str
        Type names; particles are split according to ``fractions`` (default equal).
    masses : float, sequence or dict, optional
        Mass per type [mass] (default 1).
    temperature : float
        Temperature of the velocities [energy], k_B = 1.
    seed : int
        Required: the random seed.
    """
    s = v.seed("seed", seed)
    if (n is None) == (density is None):
        raise InputError("random_state: give exactly one of n (particle count) or density")
    if n is None:
        n = int(round(v.positive_real("density", density) * box.volume))
    n = v.integer("n", n, minimum=1)
    rng = np.random.Generator(np.random.Philox(s))
    pos = box.lo_array + rng.random((n, 3)) * box.L
    names, typeid, m = _types_and_masses(n, types, fractions, masses, rng)
    vel = maxwell_boltzmann(m, temperature, rng)
    return State(pos, vel, m, typeid, names)


_LATTICE_BASIS = {
    "sc": np.array([[0.0, 0.0, 0.0]]),
    "bcc": np.array([[0.0, 0.0, 0.0], [0.5, 0.5, 0.5]]),
    "fcc": np.array([[0.0, 0.0, 0.0], [0.5, 0.5, 0.0], [0.5, 0.0, 0.5], [0.0, 0.5, 0.5]]),
}


def lattice_state(box, cells, lattice="sc", types=("A",), fractions=None, masses=None,
                  temperature=1.0, seed=None) -> State:
    """Particles on a simple cubic, bcc or fcc lattice filling the box.

    Parameters
    ----------
    cells : int or 3 ints
        Number of unit cells along each axis; the unit cell is ``box.lengths / cells``.
    lattice : {"sc", "bcc", "fcc"}
    seed : int
        Required (types are shuffled and velocities drawn).
    """
    v.one_of("lattice", lattice, _LATTICE_BASIS)
    s = v.seed("seed", seed)
    cells = np.broadcast_to(np.asarray(cells), (3,))
    cells = np.array([v.integer(f"cells[{d}]", int(c), minimum=1) for d, c in enumerate(cells)])
    basis = _LATTICE_BASIS[lattice]
    grid = np.stack(np.meshgrid(*[np.arange(c) for c in cells], indexing="ij"), -1).reshape(-1, 3)
    frac = (grid[:, None, :] + basis[None, :, :] + 0.25).reshape(-1, 3) / cells
    pos = box.lo_array + frac * box.L
    rng = np.random.Generator(np.random.Philox(s))
    names, typeid, m = _types_and_masses(len(pos), types, fractions, masses, rng)
    vel = maxwell_boltzmann(m, temperature, rng)
    return State(pos, vel, m, typeid, names)


def state_from_arrays(positions, velocities=None, masses=1.0, typeid=None, type_names=("A",),
                      **fields) -> State:
    """A state from user arrays (velocities default to zero, all particles of the first type)."""
    pos = np.asarray(positions, dtype=np.float64)
    n = pos.shape[0] if pos.ndim == 2 else 0
    if velocities is None:
        velocities = np.zeros((n, 3))
    if typeid is None:
        typeid = np.zeros(n, np.int32)
    return State(pos, velocities, masses, typeid, type_names, **fields)
