"""Initial states built in pieces: each MPI rank makes only the rows it keeps.

:func:`~dissipy.state.builders.random_state` and :func:`~dissipy.state.builders.lattice_state`
make the whole system at once. A distributed run needs, on each rank, only the particles of
the cells it holds (:class:`dissipy.parallel.Domain`), and memory O(N/P) forbids building
the rest. :func:`random_rows` and :func:`lattice_rows` give a :class:`RowSource` whose
:meth:`RowSource.rows` makes the same particles, bit for bit, keeping only those a selection
of positions accepts.

How the bits stay those of the whole build. The whole build draws from one
``numpy.random.Generator(Philox(seed))`` in sequence: the positions (random fill: 3 uniforms
a particle), a Fisher-Yates shuffle of the type ids, then 3 normal deviates a particle (the
ziggurat method draws a variable number of raw values, so a particle's velocity cannot be
located in the stream without drawing those before it), and removes the centre-of-mass
velocity: ``v_i - sum_j m_j v_j / sum_j m_j``, NumPy's sums (row after row for the momentum,
NumPy's pairwise summation for the masses). Every rank draws the same stream, chunk by chunk
(:data:`CHUNK` particles), keeps its rows of each chunk and forgets the others, and forms
the two sums as NumPy forms them: the momentum row after row carried across chunks, the total
mass by NumPy's pairwise tree (blocks of 8 accumulators up to 128 values, halves otherwise),
its leaves summed by NumPy itself. The shuffle needs the type of every particle at once: one
byte a particle (``uint8`` codes, up to 255 types; the shuffle's draws do not depend on the
item size), freed once the velocities are drawn. So a rank holds its rows, one chunk and
these codes; it spends the time of drawing the whole system (about 10 s per 10^7 particles
on a loaded 2-core machine), the price of a result that does not depend on the number of
processes.
"""

import numpy as np

from .. import validation as v
from ..errors import InputError
from .builders import _LATTICE_BASIS, _type_counts
from .state import State

#: particles drawn at a time by :meth:`RowSource.rows`
CHUNK = 1 << 16
#: NumPy's pairwise summation: blocks up to this many values are summed with 8 accumulators
_PW_BLOCK = 128


def numpy_pairwise_total(n: int, leaf, constant: bool = False) -> float:
    """``np.sum`` of ``n`` float64 values given by ``leaf(lo, hi)`` (the values of rows
    ``lo:hi``, at most 128 at a time), summed in NumPy's order without holding them all.

    NumPy sums a contiguous float64 array (``np.add.reduce``) from 0.0 by its pairwise
    routine: up to 128 values with 8 partial sums, longer runs split at half their length
    rounded down to a multiple of 8 and the halves added. Each leaf here is summed by
    ``np.sum`` itself, the tree above it by the same split; ``constant``: every value is the
    same, so a sum depends on its length alone (computed once per length). Exact for
    values that are not ``-0.0`` (a leaf's own 0.0 start).
    """
    memo = {} if constant else None

    def total(lo, k):
        if memo is not None and k in memo:
            return memo[k]
        if k <= _PW_BLOCK:
            r = float(np.sum(leaf(lo, lo + k)))
        else:
            k2 = k // 2
            k2 -= k2 % 8
            r = total(lo, k2) + total(lo + k2, k - k2)
        if memo is not None:
            memo[k] = r
        return r

    return 0.0 + total(0, n) if n else 0.0


def velocities_of_rows(rng, codes, per_type, temperature, tags, chunk: int = CHUNK):
    """Rows ``tags`` (sorted) of ``maxwell_boltzmann(per_type[codes], temperature, rng)``
    (drift removed), drawn for the whole system chunk by chunk, bit for bit.

    ``codes``: the type index of every tag ``0 .. n-1`` (the whole build's rows, or the
    rows in tag order where the whole build draws in tag order); ``rng`` is advanced as the
    whole draw advances it. NumPy's momentum sum (row after row) is carried across chunks,
    its pairwise mass sum rebuilt by :func:`numpy_pairwise_total`.
    """
    return velocities_of_masses(rng, codes.shape[0], lambda a, b: per_type[codes[a:b]],
                                temperature, tags, chunk,
                                constant=bool(np.all(per_type == per_type[0])))


def velocities_of_masses(rng, n, masses_of, temperature, tags, chunk: int = CHUNK,
                         constant: bool = False):
    """:func:`velocities_of_rows` with the masses of rows ``a:b`` given by
    ``masses_of(a, b)`` (``constant``: all equal)."""
    t = float(temperature)
    vel, momentum = [], None
    for lo in range(0, n, chunk):
        hi = min(n, lo + chunk)
        m = masses_of(lo, hi)
        vc = rng.standard_normal((hi - lo, 3)) * np.sqrt(t / m)[:, None]
        mv = m[:, None] * vc
        # NumPy's sum over axis 0 of (n, 3): row after row, carried across chunks
        momentum = mv.sum(axis=0) if momentum is None else np.concatenate(
            [momentum[None, :], mv]).sum(axis=0)
        a, b = np.searchsorted(tags, [lo, hi])
        vel.append(vc[tags[a:b] - lo])
    vel = np.concatenate(vel) if vel else np.zeros((0, 3))
    if n > 1:  # maxwell_boltzmann(remove_drift=True)
        vel -= momentum / numpy_pairwise_total(n, masses_of, constant=constant)
    return vel


def type_ranks(codes, tags, typeid, k, chunk: int = CHUNK) -> np.ndarray:
    """For the rows of type ``k`` among ``tags`` (sorted; their types ``typeid``): the
    number of tags of type ``k`` below each (its place in a draw made type by type in tag
    order), from ``codes`` (the type of every tag) read in chunks."""
    mine = tags[typeid == k]
    out = np.empty(mine.shape[0], np.int64)
    offset = 0
    for lo in range(0, codes.shape[0], chunk):
        hi = min(codes.shape[0], lo + chunk)
        is_k = codes[lo:hi] == k
        a, b = np.searchsorted(mine, [lo, hi])
        if b > a:
            out[a:b] = offset + np.cumsum(is_k)[mine[a:b] - lo] - 1
        offset += int(is_k.sum())
    return out


class RowSource:
    """A whole initial state that is made in pieces (module docstring).

    Attributes
    ----------
    n : int
        Particles of the whole system (tags ``0 .. n-1``).
    type_names : list of str
    finish : callable or None
        ``finish(state, codes)``: what the input adds to the rows once they are made (a flow
        velocity, internal energies, a reaction progress); ``codes`` is the type of every
        tag (None for the template), for draws made type by type over the whole system.
    """

    def __init__(self, n, type_names, finish=None):
        self.n = int(n)
        self.type_names = list(type_names)
        self.finish = finish

    def rows(self, select, chunk: int = CHUNK) -> State:
        """The rows whose positions ``select`` accepts, in tag order, as the whole build
        makes them. ``select(positions)`` gets the positions of a chunk of rows ``(k, 3)``
        and returns a boolean mask."""
        raise NotImplementedError

    def template(self) -> State:
        """A few rows of the right kind (one per type, at the box centre, at rest; the
        input's extra fields added), for the checks a simulation makes before it takes
        its rows; not particles of the system."""
        raise NotImplementedError


class _FillRows(RowSource):
    """:func:`random_rows` and :func:`lattice_rows`: positions, shuffled types, velocities."""

    #: keep the type of every tag after :meth:`rows` (``codes``)
    keep_codes = False

    def __init__(self, box, n, seed, types, fractions, masses, temperature, finish=None):
        self.box = box
        self.seed = v.seed("seed", seed)
        names, self.counts, self.per_type = _type_counts(n, types, fractions, masses)
        self.temperature = v.nonnegative_real("temperature", temperature)
        super().__init__(n, names, finish)

    def _positions(self, rng, lo, hi):  # pragma: no cover - abstract
        raise NotImplementedError

    def rows(self, select, chunk: int = CHUNK) -> State:
        n, chunk = self.n, max(int(chunk), 1)
        rng = np.random.Generator(np.random.Philox(self.seed))
        tags, pos = [], []
        for lo in range(0, n, chunk):
            p = self._positions(rng, lo, min(n, lo + chunk))
            keep = np.flatnonzero(np.asarray(select(p), bool))
            tags.append(lo + keep)
            pos.append(p[keep])
        tags = np.concatenate(tags) if tags else np.zeros(0, np.int64)
        pos = np.concatenate(pos) if pos else np.zeros((0, 3))
        nt = len(self.type_names)
        codes = np.repeat(np.arange(nt, dtype=np.uint8 if nt <= 255 else np.int32),
                          self.counts)
        rng.shuffle(codes)  # the draws of the whole build's shuffle (int32 there)
        typeid = codes[tags].astype(np.int32)
        vel = velocities_of_rows(rng, codes, self.per_type, self.temperature, tags, chunk)
        state = State(pos, vel, self.per_type[typeid], typeid, self.type_names, tags=tags)
        #: the type of every tag (kept for a relaxation's velocity draw, else None)
        self.codes = codes if self.keep_codes else None
        if self.finish is not None:
            self.finish(state, codes)
        return state

    def template(self) -> State:
        nt = len(self.type_names)
        pos = np.tile(self.box.lo_array + 0.5 * self.box.L, (nt, 1))
        typeid = np.arange(nt, dtype=np.int32)
        state = State(pos, np.zeros((nt, 3)), self.per_type, typeid, self.type_names)
        if self.finish is not None:
            self.finish(state, None)
        return state


class _RandomRows(_FillRows):
    def _positions(self, rng, lo, hi):
        box = self.box
        return box.lo_array + rng.random((hi - lo, 3)) * box.L


class _LatticeRows(_FillRows):
    def __init__(self, box, cells, basis, **kw):
        self.cells, self.basis = cells, basis
        super().__init__(box, int(np.prod(cells)) * basis.shape[0], **kw)

    def _positions(self, rng, lo, hi):
        nb = self.basis.shape[0]
        r = np.arange(lo, hi, dtype=np.int64)
        grid = np.stack(np.unravel_index(r // nb, tuple(self.cells)), -1).astype(np.int64)
        frac = (grid + self.basis[r % nb] + 0.25) / self.cells
        return self.box.lo_array + frac * self.box.L


def random_rows(box, n=None, density=None, types=("A",), fractions=None, masses=None,
                temperature=1.0, seed=None, finish=None) -> RowSource:
    """The :class:`RowSource` of :func:`~dissipy.state.builders.random_state` (same
    arguments, same checks): its rows are that state's rows, bit for bit."""
    s = v.seed("seed", seed)
    if (n is None) == (density is None):
        raise InputError("random_state: give exactly one of n (particle count) or density")
    if n is None:
        n = int(round(v.positive_real("density", density) * box.volume))
    n = v.integer("n", n, minimum=1)
    return _RandomRows(box, n, s, types, fractions, masses, temperature, finish)


def lattice_rows(box, cells, lattice="sc", types=("A",), fractions=None, masses=None,
                 temperature=1.0, seed=None, finish=None) -> RowSource:
    """The :class:`RowSource` of :func:`~dissipy.state.builders.lattice_state` (same
    arguments, same checks): its rows are that state's rows, bit for bit."""
    v.one_of("lattice", lattice, _LATTICE_BASIS)
    s = v.seed("seed", seed)
    cells = np.broadcast_to(np.asarray(cells), (3,))
    cells = np.array([v.integer(f"cells[{d}]", int(c), minimum=1) for d, c in enumerate(cells)])
    return _LatticeRows(box, cells, _LATTICE_BASIS[lattice], seed=s, types=types,
                        fractions=fractions, masses=masses, temperature=temperature,
                        finish=finish)
