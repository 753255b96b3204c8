"""Slow, obvious pure-Python reference of :mod:`dissipy.random.philox` (for tests).

Everything here uses Python's arbitrary-precision ``int`` and the :mod:`math` module, with
explicit ``& 0xFFFFFFFF`` masks, written to be read against Salmon et al. (2011) and the
Random123 ``philox.h`` rather than to be fast. The counter/key convention is the one stated
in the :mod:`dissipy.random.philox` module docstring.

References
----------
J. K. Salmon, M. A. Moraes, R. O. Dror and D. E. Shaw, "Parallel random numbers: as easy
as 1, 2, 3", Proc. SC11 (2011), doi:10.1145/2063384.2063405.
"""

import math

import numpy as np

MASK32 = 0xFFFFFFFF
MASK64 = 0xFFFFFFFFFFFFFFFF

PHILOX_M4x32_0 = 0xD2511F53
PHILOX_M4x32_1 = 0xCD9E8D57
PHILOX_W32_0 = 0x9E3779B9  # golden ratio
PHILOX_W32_1 = 0xBB67AE85  # sqrt(3) - 1

PARTICLE_WORD = 0xFFFFFFFF


def mulhilo32(a, b):
    """Return ``(hi, lo)`` 32-bit halves of the 64-bit product ``a * b``.

    Parameters
    ----------
    a, b : int
        32-bit unsigned values.

    Returns
    -------
    tuple of int
    """
    product = (a & MASK32) * (b & MASK32)
    return product >> 32, product & MASK32


def philox4x32_round(ctr, key):
    """One Philox4x32 round.

    Parameters
    ----------
    ctr : sequence of 4 int
    key : sequence of 2 int

    Returns
    -------
    list of 4 int
    """
    hi0, lo0 = mulhilo32(PHILOX_M4x32_0, ctr[0])
    hi1, lo1 = mulhilo32(PHILOX_M4x32_1, ctr[2])
    return [(hi1 ^ ctr[1] ^ key[0]) & MASK32, lo1, (hi0 ^ ctr[3] ^ key[1]) & MASK32, lo0]


def philox4x32_bumpkey(key):
    """Add the Weyl increments to the key, modulo 2**32.

    Parameters
    ----------
    key : sequence of 2 int

    Returns
    -------
    list of 2 int
    """
    return [(key[0] + PHILOX_W32_0) & MASK32, (key[1] + PHILOX_W32_1) & MASK32]


def philox4x32(ctr, key, rounds=10):
    """Philox4x32-R: ``rounds`` rounds, the key bumped before every round but the first.

    Parameters
    ----------
    ctr : sequence of 4 int
    key : sequence of 2 int
    rounds : int, optional
        Number of rounds (Random123 ships known answers for 7 and 10).

    Returns
    -------
    list of 4 int
    """
    ctr = [int(c) & MASK32 for c in ctr]
    key = [int(k) & MASK32 for k in key]
    for r in range(rounds):
        if r > 0:
            key = philox4x32_bumpkey(key)
        ctr = philox4x32_round(ctr, key)
    return ctr


def philox4x32_10(c0, c1, c2, c3, k0, k1):
    """Reference of :func:`dissipy.random.philox.philox4x32_10` (returns Python ints)."""
    return tuple(philox4x32([c0, c1, c2, c3], [k0, k1], rounds=10))


def uint32_to_open_unit(x):
    """Reference of :func:`dissipy.random.philox.uint32_to_open_unit`."""
    return (float(int(x)) + 0.5) * 2.0 ** -32


def _key(seed, stream):
    return int(seed) & MASK32, int(stream) & MASK32


def _step_words(step):
    s = int(step) & MASK64
    return s & MASK32, (s >> 32) & MASK32


def pair_counter_key(seed, stream, step, tag_a, tag_b):
    """Reference of :func:`dissipy.random.philox.pair_counter_key`."""
    a, b = int(tag_a) & MASK32, int(tag_b) & MASK32
    s_lo, s_hi = _step_words(step)
    k0, k1 = _key(seed, stream)
    return (min(a, b), max(a, b), s_lo, s_hi, k0, k1)


def particle_counter_key(seed, stream, step, tag):
    """Reference of :func:`dissipy.random.philox.particle_counter_key`."""
    s_lo, s_hi = _step_words(step)
    k0, k1 = _key(seed, stream)
    return (int(tag) & MASK32, PARTICLE_WORD, s_lo, s_hi, k0, k1)


def words_to_uniforms(words):
    """Four words to four uniforms on (0, 1)."""
    return tuple(uint32_to_open_unit(w) for w in words)


def box_muller(u1, u2):
    """Box--Muller: two uniforms on (0, 1) to two independent standard normals."""
    r = math.sqrt(-2.0 * math.log(u1))
    theta = (2.0 * math.pi) * u2
    return r * math.cos(theta), r * math.sin(theta)


def words_to_normals(words):
    """Four words to four normals: ``(w0, w1) -> (z0, z1)``, ``(w2, w3) -> (z2, z3)``."""
    u = words_to_uniforms(words)
    return box_muller(u[0], u[1]) + box_muller(u[2], u[3])


def words_to_noise(words, gaussian):
    """Four words to zero-mean unit-variance noise (normal or variance-matched uniform)."""
    if gaussian:
        return words_to_normals(words)
    return tuple(math.sqrt(3.0) * (2.0 * u - 1.0) for u in words_to_uniforms(words))


def pair_uniforms(seed, stream, step, tag_a, tag_b):
    """Reference of :func:`dissipy.random.philox.pair_uniforms`."""
    return words_to_uniforms(philox4x32_10(*pair_counter_key(seed, stream, step, tag_a, tag_b)))


def pair_normals(seed, stream, step, tag_a, tag_b):
    """Reference of :func:`dissipy.random.philox.pair_normals`."""
    return words_to_normals(philox4x32_10(*pair_counter_key(seed, stream, step, tag_a, tag_b)))


def pair_noise(seed, stream, step, tag_a, tag_b, gaussian):
    """Reference of :func:`dissipy.random.philox.pair_noise`."""
    words = philox4x32_10(*pair_counter_key(seed, stream, step, tag_a, tag_b))
    return words_to_noise(words, gaussian)


def particle_uniforms(seed, stream, step, tag):
    """Reference of :func:`dissipy.random.philox.particle_uniforms`."""
    return words_to_uniforms(philox4x32_10(*particle_counter_key(seed, stream, step, tag)))


def particle_normals(seed, stream, step, tag):
    """Reference of :func:`dissipy.random.philox.particle_normals`."""
    return words_to_normals(philox4x32_10(*particle_counter_key(seed, stream, step, tag)))


def particle_noise(seed, stream, step, tag, gaussian):
    """Reference of :func:`dissipy.random.philox.particle_noise`."""
    words = philox4x32_10(*particle_counter_key(seed, stream, step, tag))
    return words_to_noise(words, gaussian)


def pair_noise_array(seed, stream, step, tags_a, tags_b, gaussian=True):
    """Reference of :func:`dissipy.random.philox.pair_noise_array` (a Python loop)."""
    rows = [pair_noise(seed, stream, step, a, b, gaussian)
            for a, b in zip(np.asarray(tags_a).ravel().tolist(),
                            np.asarray(tags_b).ravel().tolist())]
    return np.array(rows, dtype=np.float64).reshape(-1, 4)


def particle_noise_array(seed, stream, step, tags, gaussian=True):
    """Reference of :func:`dissipy.random.philox.particle_noise_array` (a Python loop)."""
    rows = [particle_noise(seed, stream, step, t, gaussian)
            for t in np.asarray(tags).ravel().tolist()]
    return np.array(rows, dtype=np.float64).reshape(-1, 4)
