"""Ways to fill a box: random positions at a given density, simple lattices, arrays.

Random state is always explicit: every builder that draws numbers takes a ``seed`` and uses
``numpy.random.Generator(numpy.random.Philox(seed))``.
"""

import numpy as np

from .. import validation as v
from ..errors import InputError
from ..statelaws.canonical import GRID_POINTS, canonical_weights, energy_grid
from .state import State
from ..statelaws import IdealLaw, StateLaws


def _types_and_masses(n, types, fractions, masses, rng):
    types, counts, per_type = _type_counts(n, types, fractions, masses)
    typeid = np.repeat(np.arange(len(types), dtype=np.int32), counts)
    rng.shuffle(typeid)
    return types, typeid, per_type[typeid]


def _type_counts(n, types, fractions, masses):
    """``(type names, particles per type, mass per type)`` of a fill (checked)."""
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
    return types, counts, per_type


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


def set_internal_temperature(state, laws, temperature, seed=None, codes=None) -> np.ndarray:
    """Give every particle the internal energy of internal temperature ``temperature`` (DPDE).

    Two choices, as in the two ways DPDE runs are started:

    * ``seed=None`` (default): deterministic, ``eps_i = eps_law(T_int)`` so that every
      ``T_i = T_int`` exactly (LAMMPS ``set ... dpd/theta``). This is not the internal
      equilibrium distribution: the spread of ``eps_i`` builds up during the run (for the
      ideal law the equilibrium mean is ``(C + 1) k_B T``, not ``C k_B T``).
    * ``seed=int``: independent draws from the canonical law of one particle's internal
      energy, ``p(eps) ∝ exp(s(eps) - eps / k_B T_int)`` (the lecture's
      ``exp(-beta f_i(eps))``). For :class:`~dissipy.statelaws.IdealLaw` (``s = C ln eps``)
      this is ``Gamma(shape C + 1, scale k_B T_int)``, drawn exactly; other laws are sampled
      by inverting the cumulative distribution tabulated on a fine grid (40 000 points up to
      ``eps(T) + 40 T (sqrt(C_v) + 1)``, inside the law's ``temperature_range``). Draws are
      made in tag order, so the result does not depend on the storage order.

    A two-temperature start (lecture: "initialise internal and external degrees of freedom at
    different temperatures") is ``random_state(..., temperature=T_ext)`` followed by this
    with ``T_int``.

    Parameters
    ----------
    state : State
        Modified in place: ``state.internal_energy`` is created or overwritten.
    laws : StateLaws
        A law for every type of the state.
    temperature : float or dict
        ``T_int`` [energy, k_B = 1], one value or one per type name.
    seed : int, optional
        See above.
    codes : numpy.ndarray, optional
        With ``seed``: ``state`` holds some rows of a larger system whose particle of tag
        ``j`` has type ``codes[j]`` (tags ``0 .. len(codes)-1``): the draws are those of the
        whole system, made in chunks, and each row gets its own (a distributed fill,
        :mod:`dissipy.state.fill_rows`).

    Returns
    -------
    numpy.ndarray
        ``state.internal_energy``.
    """

    if not isinstance(laws, StateLaws):
        raise InputError(f"laws: expected dissipy.statelaws.StateLaws, got {type(laws).__name__}")
    laws.compile(state.type_names)  # every type has a law, no unknown type
    if isinstance(temperature, dict):
        unknown = set(temperature) - set(state.type_names)
        missing = set(state.type_names) - set(temperature)
        if unknown or missing:
            raise InputError(f"temperature: need one value per type {state.type_names} "
                             f"(unknown {sorted(unknown)}, missing {sorted(missing)})")
        per_type = {t: v.positive_real(f"temperature[{t!r}]", x) for t, x in temperature.items()}
    else:
        t = v.positive_real("temperature", temperature)
        per_type = {name: t for name in state.type_names}
    eps = np.empty(state.n)
    if seed is None:
        for k, name in enumerate(state.type_names):
            sel = state.typeid == k
            eps[sel] = laws.laws[name].energy(np.full(int(sel.sum()), per_type[name]))
    elif codes is not None:
        eps = _canonical_rows(state, laws, per_type, seed, codes)
    else:
        rng = np.random.Generator(np.random.Philox(v.seed("seed", seed)))
        order = np.argsort(state.tags, kind="stable")
        tid = state.typeid[order]
        drawn = np.empty(state.n)
        for k, name in enumerate(state.type_names):
            sel = tid == k
            count = int(sel.sum())
            law, t = laws.laws[name], per_type[name]
            if isinstance(law, IdealLaw):
                c_v = float(np.asarray(law.heat_capacity(t)))  # constant for the ideal law
                drawn[sel] = rng.gamma(c_v + 1.0, t, size=count)
            else:
                drawn[sel] = _canonical_draws(law, t, rng.random(count))
        eps[order] = drawn
    temps = laws.per_particle(state, "temperature", eps)
    if not (np.all(np.isfinite(eps)) and np.all(eps > 0) and np.all(np.isfinite(temps))
            and np.all(temps > 0)):
        bad = int(np.flatnonzero(~(np.isfinite(temps) & (temps > 0) & (eps > 0)))[0])
        name = state.type_names[state.typeid[bad]]
        raise InputError(f"set_internal_temperature: the state law of type {name!r} gives an "
                         f"invalid internal energy {eps[bad]!r} at T = {per_type[name]}")
    state.internal_energy = eps
    return state.internal_energy


def _canonical_draws(law, temperature, uniforms, points=GRID_POINTS):
    """Inverse-CDF draws from ``p(eps) ∝ exp(s(eps) - eps/T)`` on a grid (any state law)."""
    cdf, grid = _canonical_cdf(law, temperature, points)
    return np.interp(uniforms, cdf, grid)


def _canonical_cdf(law, temperature, points=GRID_POINTS):
    """``(cdf, grid)`` of :func:`_canonical_draws`."""
    grid = energy_grid(law, temperature, points)
    w = canonical_weights(law, grid, temperature)
    cdf = np.concatenate([[0.0], np.cumsum(0.5 * (w[1:] + w[:-1]) * np.diff(grid))])
    cdf /= cdf[-1]
    return cdf, grid


def _canonical_rows(state, laws, per_type, seed, codes, chunk=1 << 16):
    """The canonical draws of :func:`set_internal_temperature` for the rows of ``state``
    among a system whose tag ``j`` has type ``codes[j]``: the whole draw (type after type,
    each in tag order), made in chunks of ``chunk`` values, each row taking its own."""
    from .fill_rows import type_ranks  # lazy: fill_rows imports this module

    rng = np.random.Generator(np.random.Philox(v.seed("seed", seed)))
    order = np.argsort(state.tags, kind="stable")
    tags, tid = state.tags[order], state.typeid[order]
    drawn = np.empty(state.n)
    for k, name in enumerate(state.type_names):
        place = type_ranks(codes, tags, tid, k)
        count = int(sum(int((codes[a:a + chunk] == k).sum())
                        for a in range(0, codes.shape[0], chunk)))
        law, t = laws.laws[name], per_type[name]
        ideal = isinstance(law, IdealLaw)
        if ideal:
            c_v = float(np.asarray(law.heat_capacity(t)))
        else:
            cdf, grid = _canonical_cdf(law, t)
        mine = np.empty(place.shape[0])
        for lo in range(0, count, chunk):
            m = min(chunk, count - lo)
            d = (rng.gamma(c_v + 1.0, t, size=m) if ideal
                 else np.interp(rng.random(m), cdf, grid))
            a, b = np.searchsorted(place, [lo, lo + m])
            mine[a:b] = d[place[a:b] - lo]
        drawn[tid == k] = mine
    eps = np.empty(state.n)
    eps[order] = drawn
    return eps
