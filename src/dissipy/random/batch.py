"""Block 0 of many pair draws at once, in a loop the compiler turns into SIMD code.

A pair loop draws one Philox4x32-10 block per pair (:mod:`dissipy.random.philox`). Drawn one
at a time, inside the pair loop, a block costs about 10 ns: its ten rounds are one chain of
dependent multiplications. The blocks of all pairs of one row do not depend on each other,
so :func:`pair_blocks` draws them in two plain loops: a scalar one that gathers the partner
tags into the counters ``(min tag, max tag)``, and one over those counters that does nothing
but the rounds, which LLVM vectorises (32 x 32 -> 64-bit multiplications, four or eight
counters per instruction); about 2 ns per block in all on the 2-core test machine.

The words are bit-for-bit those of :func:`~dissipy.random.philox.pair_counter_key` +
:func:`~dissipy.random.philox.philox4x32_10` for the same arguments, and the values built
from them here (:func:`block_noise`, :func:`block_uniform`) are bit-for-bit those of
:func:`~dissipy.random.ziggurat.pair_noise_fast` and of word ``k`` of
:func:`~dissipy.random.philox.pair_uniforms`: kernels that use this module give the same
results as kernels that draw pair by pair (tests: ``tests/random/test_batch.py``).
"""

import numba
import numpy as np

from .philox import _M0, _M1, _MASK32, _SHIFT32, _SQRT3, _W0, _W1, pair_counter_key
from .philox import uint32_to_open_unit
from .ziggurat import MAX_BLOCKS, normal_from_block0


@numba.njit(cache=True, inline="always")
def pair_blocks(seed, stream, step, tag_i, tags, rows, n, words):
    """Block 0 of the pair draws of ``(tag_i, tags[rows[c]])`` into ``words[:, c]``, ``c < n``.

    Parameters
    ----------
    seed, stream, step : int
        As in :func:`~dissipy.random.philox.pair_counter_key`.
    tag_i : int
        Tag of the row's particle.
    tags : (N,) int64
        Tags of all particles.
    rows : (>= n,) int
        Rows of the partners.
    n : int
        Number of partners.
    words : (4, >= n) uint64
        Output: the four 32-bit words of each block (held in uint64).
    """
    k0 = np.uint64(seed) & _MASK32
    k1 = np.uint64(stream) & _MASK32
    su = np.uint64(step)
    s_lo = su & _MASK32
    s_hi = (su >> _SHIFT32) & _MASK32
    a = np.uint64(tag_i) & _MASK32
    for c in range(n):  # gather (scalar): counter words 0 and 1 = (min tag, max tag)
        b = np.uint64(tags[rows[c]]) & _MASK32
        if b < a:
            words[0, c] = b
            words[1, c] = a
        else:
            words[0, c] = a
            words[1, c] = b
    for c in range(n):  # the ten rounds only: vectorised
        x0 = words[0, c]
        x1 = words[1, c]
        x2 = s_lo
        x3 = s_hi
        y0 = k0
        y1 = k1
        for _ in range(10):
            p0 = _M0 * x0
            p1 = _M1 * x2
            n0 = (p1 >> _SHIFT32) ^ x1 ^ y0
            n2 = (p0 >> _SHIFT32) ^ x3 ^ y1
            x1 = p1 & _MASK32
            x3 = p0 & _MASK32
            x0 = n0
            x2 = n2
            y0 = (y0 + _W0) & _MASK32
            y1 = (y1 + _W1) & _MASK32
        words[0, c] = x0
        words[1, c] = x1
        words[2, c] = x2
        words[3, c] = x3


@numba.njit(cache=True, inline="always")
def block_noise(words, c, seed, stream, step, tag_a, tag_b, gaussian):
    """:func:`~dissipy.random.ziggurat.pair_noise_fast` from block ``words[:, c]`` (same bits).

    ``gaussian``: the exact normal of the Ziggurat (the counter is rebuilt only when block 0
    is rejected, 0.67 % of pairs); otherwise ``sqrt(3) (2 u0 - 1)`` from word 0.
    """
    if gaussian:
        # np.int64(stream): a typed, not a literal, stream, so that one compiled
        # pair_counter_key serves every stream (a literal argument is a signature of its own)
        c0, c1, c2, c3, k0, k1 = pair_counter_key(seed, np.int64(stream), step, tag_a, tag_b)
        z, _ = normal_from_block0(words[0, c], words[1, c], words[2, c], words[3, c], c0, c1,
                                  c2, c3, k0, k1, MAX_BLOCKS)
        return z
    return _SQRT3 * (2.0 * uint32_to_open_unit(words[0, c]) - 1.0)


@numba.njit(cache=True, inline="always")
def block_uniform(words, k, c):
    """Uniform in (0, 1) from word ``k`` of block ``c``: word ``k`` of ``pair_uniforms``."""
    return uint32_to_open_unit(words[k, c])
