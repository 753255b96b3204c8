"""Exact standard normals from Philox words by the Ziggurat method.

The Box--Muller transform used by :mod:`dissipy.random.philox` costs a ``log``, a
``sqrt`` and a ``cos`` for every normal. The Ziggurat method of Marsaglia and Tsang [1]_,
in the form of Doornik [2]_ (the layer index and the uniform come from *disjoint* bits, so
they are independent), returns ``u * X[i]`` after one table look-up, one multiplication
and one comparison for 98.5 % of draws (256 layers), and only the rest go through an
``exp`` or two ``log``.

Algorithm (one *attempt*, from the four 32-bit words ``w0..w3`` of one Philox block)
-----------------------------------------------------------------------------------
Let ``f(x) = exp(-x**2 / 2)`` and ``N = 256``. The region under ``f`` on ``x >= 0`` is
covered by ``N`` boxes of equal area ``v``: for ``1 <= i <= N - 1``, box ``i`` is
``[0, X[i]] x [f(X[i]), f(X[i+1])]`` (``X[1] = r > X[2] > ... > X[N-1] > X[N] = 0``,
``f(X[N]) = 1``), and box 0 is the base strip ``[0, r] x [0, f(r)]`` together with the
tail region beyond ``r``. Then, with ``a = w0 | w1 << 32``:

* ``i = a & 0xFF`` (layer, bits 0..7) and ``j = int64(a) >> 11`` (bits 11..63, a signed
  53-bit integer); ``u = (j + 1/2) * 2**-52`` is uniform on a grid symmetric about 0
  inside ``(-1, 1)`` and independent of ``i``. ``x = u * X[i]``.
* If ``|u| < X[i+1] / X[i]``: return ``x`` (the point lies in the part of box ``i`` that
  is entirely under the curve). This is the fast path.
* Layer ``i >= 1`` (wedge): ``y = f(X[i]) + u2 * (f(X[i+1]) - f(X[i]))`` with ``u2``
  a 52-bit uniform from ``w2 | w3 << 32``; accept ``x`` if ``y < f(x)``.
* Layer 0 and ``|u| >= r / X[0]`` (tail): Marsaglia's exponential proposal,
  ``e1 = -log(U(w2)) / r``, ``e2 = -log(U(w3))`` with ``U(w) = (w + 1/2) 2**-32``;
  accept ``sign(u) * (r + e1)`` if ``2 e2 > e1**2``.

Any rejection discards the whole attempt; the next attempt uses a fresh block. This is
exact because of one deliberate choice, the *width of the base box*. Marsaglia and Tsang
give box 0 the area ``r f(r) + T(r)`` with ``T(r) = int_r^inf f`` and, on a tail
rejection, loop *inside the tail*. Here box 0 is instead the strip plus the exponential
envelope ``f(r) exp(-r (t - r))`` of the tail, of area ``f(r) / r``, so that

    v = f(r) (r + 1/r),        X[0] = v / f(r) = r + 1/r.

A tail proposal ``t = r + e1`` has density ``r exp(-r (t - r))`` and is accepted with
probability ``exp(-(t - r)**2 / 2)``, so the accepted density from box 0's tail is
``(1/N) (X[0] - r) f(r) / v * r exp(-r (t - r) - (t - r)**2 / 2) = (1/N) f(t) / v``, the
same constant times ``f`` as the rectangles and wedges give. Every region therefore
accepts with density ``f / (N v)``, and *any* rejection may simply be redrawn from fresh
words: :func:`normal_from_words` returning ``ok = False`` means "discard and retry",
with no state to carry (e.g. "still in the tail"). The price is an acceptance rate of
``sqrt(pi/2) / (N v) = 0.993304`` instead of 0.993322.

The tables come from the standard recurrence
``X[i+1] = sqrt(-2 log(v / X[i] + f(X[i])))``, with ``r`` found by bisection so that the
top box closes, ``X[N-1] (1 - f(X[N-1])) = v`` (relative mismatch of order 1e-16); they
are computed at import time in float64 and stored as module-level NumPy arrays, which
numba freezes into the compiled code as constants (so ``cache=True`` works).

"Exact" means: exact given uniform inputs, up to their resolution. The rectangle and wedge
coordinates have 52 bits, the tail exponentials 32, which bounds ``|z|`` by
``r + 33 ln 2 / r = 9.91`` (the normal mass beyond is 4e-23).

Counters
--------
:func:`pair_normal` draws block ``b = 0, 1, 2, ...`` at the counter of
:func:`dissipy.random.philox.pair_counter_key` with ``b << 24`` XOR-ed into the fourth
word (the high word of the step). Block 0 is therefore exactly the block that
:func:`~dissipy.random.philox.pair_noise` uses, and blocks ``b >= 1`` can never equal a
block of another (pair, step) **provided step < 2**56** (then the top 8 bits of the fourth
word are zero in every block-0 counter). The same holds for :func:`particle_normal` with
:func:`~dissipy.random.philox.particle_counter_key`. The expected number of blocks is
``1 / 0.993304 = 1.0067``; after 256 rejected blocks (probability ~1e-556) the function
returns the Box--Muller normal of the last block, so it always returns and never raises.

All kernels are ``numba.njit(cache=True)`` scalar functions with no allocation, usable
inside other compiled kernels and ``prange`` loops.

References
----------
.. [1] G. Marsaglia and W. W. Tsang, "The Ziggurat method for generating random
   variables", J. Stat. Softw. 5(8) (2000), doi:10.18637/jss.v005.i08.
.. [2] J. A. Doornik, "An improved Ziggurat method to generate normal random samples",
   University of Oxford (2005).
"""

import math

import numba
import numpy as np

from dissipy.random.philox import (
    _SQRT3,
    _TWO_PI,
    pair_counter_key,
    particle_counter_key,
    philox4x32_10,
    uint32_to_open_unit,
)

__all__ = [
    "N_LAYERS",
    "ZIG_R",
    "ZIG_V",
    "MAX_BLOCKS",
    "MAX_STEP",
    "ziggurat_tables",
    "normal_from_words",
    "pair_normal",
    "particle_normal",
    "pair_noise_fast",
]

#: Number of ziggurat layers (the layer index takes the low 8 bits of the first word pair).
N_LAYERS = 256
#: Number of Philox blocks tried before the Box--Muller fall-back (block index: 8 bits).
MAX_BLOCKS = 256
_BLOCK_SHIFT = 24  # block index goes into bits 24..31 of counter word c3 (= step bits 56..63)
#: Steps must be below this for the extra blocks to be collision-free (2**56).
MAX_STEP = 1 << (32 + _BLOCK_SHIFT)


# --------------------------------------------------------------------------------------
# Tables (float64, import time).
# --------------------------------------------------------------------------------------
def _layers(r, v, n):
    """Edges ``X[1..n-1]`` from ``X[1] = r`` by the recurrence; None if it overshoots."""
    xs = [r]
    f = math.exp(-0.5 * r * r)
    for _ in range(2, n):
        arg = v / xs[-1] + f
        if arg >= 1.0:
            return None
        x = math.sqrt(-2.0 * math.log(arg))
        xs.append(x)
        f = math.exp(-0.5 * x * x)
    return xs


def _box_area(r, tail):
    f = math.exp(-0.5 * r * r)
    if tail == "exponential":
        return f * (r + 1.0 / r)
    if tail == "marsaglia":  # r f(r) + int_r^inf f  (Marsaglia & Tsang 2000)
        return r * f + math.sqrt(0.5 * math.pi) * math.erfc(r / math.sqrt(2.0))
    raise ValueError(f"unknown tail envelope {tail!r}")


def _closure(r, n, tail):
    """Top-box mismatch ``v / X[n-1] + f(X[n-1]) - 1`` (positive: r is too small)."""
    v = _box_area(r, tail)
    xs = _layers(r, v, n)
    if xs is None:
        return 1.0
    x = xs[-1]
    return v / x + math.exp(-0.5 * x * x) - 1.0


def ziggurat_tables(n=N_LAYERS, tail="exponential"):
    """Solve for the ziggurat of ``f(x) = exp(-x**2/2)`` with ``n`` equal-area boxes.

    Parameters
    ----------
    n : int
        Number of layers (boxes).
    tail : {"exponential", "marsaglia"}
        Base box area ``v(r)``: ``f(r) (r + 1/r)`` (strip plus exponential tail envelope,
        the one used here) or ``r f(r) + int_r^inf f`` (Marsaglia & Tsang 2000, for
        comparison with the published constants).

    Returns
    -------
    r, v : float
        Start of the tail and common box area.
    x : numpy.ndarray
        ``n + 1`` edges: ``x[0] = v / f(r)`` (virtual width of the base box),
        ``x[1] = r``, ..., ``x[n] = 0``.
    """
    lo, hi = 1.0, 6.0  # closure(lo) > 0 (boxes too big), closure(hi) < 0
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if mid == lo or mid == hi:
            break
        if _closure(mid, n, tail) > 0.0:
            lo = mid
        else:
            hi = mid
    # Of the two bracketing floats take the one whose top box closes best.
    r = lo if abs(_closure(lo, n, tail)) <= abs(_closure(hi, n, tail)) else hi
    v = _box_area(r, tail)
    xs = _layers(r, v, n)
    x = np.empty(n + 1, dtype=np.float64)
    x[0] = v / math.exp(-0.5 * r * r)
    x[1:n] = xs
    x[n] = 0.0
    return r, v, x


ZIG_R, ZIG_V, _X = ziggurat_tables(N_LAYERS)
#: ``_X[i]``: right edge of box i (``_X[0] = r + 1/r``); ``_X[N] = 0``.
_X.setflags(write=False)
#: ``_RATIO[i] = X[i+1] / X[i]``: fast-path threshold on ``|u|`` (0 for the top box).
_RATIO = _X[1:] / _X[:-1]
_RATIO.setflags(write=False)
#: ``_F[i] = f(X[i])`` for ``i = 1..N`` (``_F[N] = 1``); ``_F[0]`` unused (set to 0).
_F = np.exp(-0.5 * _X * _X)
_F[0] = 0.0
_F[N_LAYERS] = 1.0
_F.setflags(write=False)
#: ``_DF[i] = f(X[i+1]) - f(X[i])``: height of box i >= 1.
_DF = _F[1:] - _F[:-1]
_DF.setflags(write=False)

_R = float(ZIG_R)
_INV_R = 1.0 / _R
_TWO_POW_M52 = 2.0 ** -52
_MASK8 = np.uint64(0xFF)
_U64_32 = np.uint64(32)
_U64_12 = np.uint64(12)


# --------------------------------------------------------------------------------------
# Kernels.
# --------------------------------------------------------------------------------------
@numba.njit(cache=True)
def _slow_path(i, u, x, w2, w3):
    """Wedge (i >= 1) or tail (i == 0) test of an attempt that missed the fast path."""
    if i == 0:
        e1 = -math.log(uint32_to_open_unit(w2)) * _INV_R
        e2 = -math.log(uint32_to_open_unit(w3))
        if e2 + e2 > e1 * e1:
            t = _R + e1
            if u < 0.0:
                t = -t
            return t, True
        return np.nan, False
    b = np.uint64(w2) | (np.uint64(w3) << _U64_32)
    u2 = (np.float64(np.int64(b >> _U64_12)) + 0.5) * _TWO_POW_M52
    y = _F[i] + u2 * _DF[i]
    if y < math.exp(-0.5 * x * x):
        return x, True
    return np.nan, False


@numba.njit(cache=True)
def normal_from_words(w0, w1, w2, w3):
    """One ziggurat attempt from the four 32-bit words of one Philox block.

    Parameters
    ----------
    w0, w1, w2, w3 : int
        The output words (any integer type holding a value in ``[0, 2**32 - 1]``).

    Returns
    -------
    z : float
        A standard normal if ``ok``, else NaN.
    ok : bool
        False (probability 0.0067) when the attempt is rejected. The method is
        restart-exact (see the module docstring): the caller discards the attempt and
        calls again with the words of a fresh, independent block; the accepted values are
        then exactly N(0, 1) distributed.
    """
    a = np.uint64(w0) | (np.uint64(w1) << _U64_32)
    i = np.intp(a & _MASK8)
    j = np.int64(a) >> 11  # arithmetic shift: signed 53-bit integer from bits 11..63
    u = (np.float64(j) + 0.5) * _TWO_POW_M52
    x = u * _X[i]
    if abs(u) < _RATIO[i]:
        return x, True
    return _slow_path(i, u, x, w2, w3)


@numba.njit(cache=True)
def _normal_from_counter(c0, c1, c2, c3, k0, k1, max_blocks):
    """Ziggurat over the blocks at counters ``(c0, c1, c2, c3 ^ (b << 24))``, b = 0, 1, ...

    Returns ``(z, blocks)``: the normal and the number of blocks drawn, or
    ``max_blocks + 1`` when all ``max_blocks`` blocks were rejected and ``z`` is the
    Box--Muller normal of words 0 and 1 of the last block (0.0 if ``max_blocks < 1``).
    """
    if max_blocks < 1:
        return 0.0, 1
    w0, w1, w2, w3 = philox4x32_10(c0, c1, c2, c3, k0, k1)
    return normal_from_block0(w0, w1, w2, w3, c0, c1, c2, c3, k0, k1, max_blocks)


@numba.njit(cache=True)
def normal_from_block0(w0, w1, w2, w3, c0, c1, c2, c3, k0, k1, max_blocks):
    """:func:`_normal_from_counter` given the words ``w0..w3`` of block 0, already drawn.

    For callers that draw the block-0 words of many counters at once
    (:mod:`dissipy.random.batch`); the counter and key are needed only when block 0 is
    rejected (0.67 %). ``max_blocks >= 1``.
    """
    # the fast path of normal_from_words written out (98.5 % end here)
    a = np.uint64(w0) | (np.uint64(w1) << _U64_32)
    i = np.intp(a & _MASK8)
    u = (np.float64(np.int64(a) >> 11) + 0.5) * _TWO_POW_M52
    x = u * _X[i]
    if abs(u) < _RATIO[i]:
        return x, 1
    z, ok = _slow_path(i, u, x, w2, w3)
    if ok:
        return z, 1
    return _more_blocks(c0, c1, c2, c3, k0, k1, max_blocks, w0, w1)


@numba.njit(cache=True)
def _more_blocks(c0, c1, c2, c3, k0, k1, max_blocks, w0, w1):
    """Blocks 1, 2, ... after block 0 (words ``w0, w1``) was rejected."""
    c3u = np.uint64(c3)
    for b in range(1, max_blocks):
        w0, w1, w2, w3 = philox4x32_10(c0, c1, c2, c3u ^ (np.uint64(b) << np.uint64(_BLOCK_SHIFT)),
                                       k0, k1)
        z, ok = normal_from_words(w0, w1, w2, w3)
        if ok:
            return z, b + 1
    u0 = uint32_to_open_unit(w0)
    u1 = uint32_to_open_unit(w1)
    return math.sqrt(-2.0 * math.log(u0)) * math.cos(_TWO_PI * u1), max_blocks + 1


@numba.njit(cache=True)
def pair_normal(seed, stream, step, tag_a, tag_b):
    """Exact standard normal for an unordered particle pair (Ziggurat on Philox).

    Parameters
    ----------
    seed, stream, step, tag_a, tag_b : int
        See :func:`dissipy.random.philox.pair_counter_key`. ``step`` must be below
        ``2**56`` (:data:`MAX_STEP`) for the rare extra blocks to be distinct from every
        other draw; larger steps still return a normal, but an extra block may coincide
        with the first block of another step.

    Returns
    -------
    float
        Symmetric in ``(tag_a, tag_b)``, deterministic. Usually (99.3 %) a function of the
        first block only, which is the block :func:`~dissipy.random.philox.pair_noise`
        uses for the same arguments.
    """
    c0, c1, c2, c3, k0, k1 = pair_counter_key(seed, stream, step, tag_a, tag_b)
    z, _ = _normal_from_counter(c0, c1, c2, c3, k0, k1, MAX_BLOCKS)
    return z


@numba.njit(cache=True)
def particle_normal(seed, stream, step, tag):
    """Exact standard normal for one particle (counter of ``particle_counter_key``).

    Parameters
    ----------
    seed, stream, step, tag : int
        See :func:`dissipy.random.philox.particle_counter_key`; ``step < 2**56`` as for
        :func:`pair_normal`.

    Returns
    -------
    float
    """
    c0, c1, c2, c3, k0, k1 = particle_counter_key(seed, stream, step, tag)
    z, _ = _normal_from_counter(c0, c1, c2, c3, k0, k1, MAX_BLOCKS)
    return z


@numba.njit(cache=True)
def pair_noise_fast(seed, stream, step, tag_a, tag_b, gaussian):
    """One zero-mean, unit-variance noise value per pair: drop-in for ``pair_noise_scalar``.

    Parameters
    ----------
    seed, stream, step, tag_a, tag_b : int
        See :func:`pair_normal`.
    gaussian : bool
        True: :func:`pair_normal` (exact N(0, 1) by the Ziggurat; not the same number as
        ``pair_noise_scalar``'s Box--Muller). False: ``sqrt(3) (2 u0 - 1)`` from word 0,
        bit-for-bit the value of ``pair_noise_scalar(..., False)``.

    Returns
    -------
    float
        Symmetric in ``(tag_a, tag_b)``.
    """
    c0, c1, c2, c3, k0, k1 = pair_counter_key(seed, stream, step, tag_a, tag_b)
    if gaussian:
        z, _ = _normal_from_counter(c0, c1, c2, c3, k0, k1, MAX_BLOCKS)
        return z
    w0, _w1, _w2, _w3 = philox4x32_10(c0, c1, c2, c3, k0, k1)
    return _SQRT3 * (2.0 * uint32_to_open_unit(w0) - 1.0)

