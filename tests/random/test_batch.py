"""Batched pair blocks (dissipy.random.batch) against the pair-by-pair draws, bit for bit."""

import numba as nb
import numpy as np

from dissipy.random.batch import block_noise, block_uniform, pair_blocks
from dissipy.random.philox import pair_counter_key, pair_uniforms, philox4x32_10
from dissipy.random.ziggurat import pair_noise_fast


@nb.njit
def _batched(seed, stream, step, tag_i, tags, rows, gaussian):
    n = rows.shape[0]
    words = np.zeros((4, n), np.uint64)
    pair_blocks(seed, stream, step, tag_i, tags, rows, n, words)
    noise = np.empty(n)
    unif = np.empty((4, n))
    for c in range(n):
        noise[c] = block_noise(words, c, seed, stream, step, tag_i, tags[rows[c]], gaussian)
        for k in range(4):
            unif[k, c] = block_uniform(words, k, c)
    return words, noise, unif


@nb.njit
def _one_by_one(seed, stream, step, tag_i, tags, rows, gaussian):
    n = rows.shape[0]
    words = np.zeros((4, n), np.uint64)
    noise = np.empty(n)
    unif = np.empty((4, n))
    for c in range(n):
        c0, c1, c2, c3, k0, k1 = pair_counter_key(seed, stream, step, tag_i, tags[rows[c]])
        w = philox4x32_10(c0, c1, c2, c3, k0, k1)
        for k in range(4):
            words[k, c] = w[k]
        noise[c] = pair_noise_fast(seed, stream, step, tag_i, tags[rows[c]], gaussian)
        u = pair_uniforms(seed, stream, step, tag_i, tags[rows[c]])
        for k in range(4):
            unif[k, c] = u[k]
    return words, noise, unif


def test_batched_blocks_and_values_equal_the_pair_by_pair_draws():
    rng = np.random.default_rng(5)
    tags = rng.integers(0, 0xFFFFFFFE, 6000, dtype=np.int64)
    tags[:3] = [0, 0xFFFFFFFE, 2**31]          # word edges
    rows = rng.integers(0, tags.size, 5000)
    for gaussian in (True, False):
        for tag_i, step in ((int(tags[7]), 3), (0, 2**40 + 5), (0xFFFFFFFE, 0)):
            got = _batched(12345, 11, step, tag_i, tags, rows, gaussian)
            ref = _one_by_one(12345, 11, step, tag_i, tags, rows, gaussian)
            for g, r in zip(got, ref):
                assert np.array_equal(g, r)
    # 5000 Gaussian pairs include rejected first blocks (rate 0.67 %), so the fall-back
    # through the rebuilt counter is exercised too
    words = _batched(12345, 11, 3, int(tags[7]), tags, rows, True)[0]
    from dissipy.random.ziggurat import normal_from_words
    rejected = sum(not normal_from_words(*words[:, c])[1] for c in range(rows.size))
    assert rejected > 5


def test_pair_blocks_fills_only_the_first_n_columns():
    tags = np.arange(10, dtype=np.int64)
    rows = np.arange(10)
    words = np.full((4, 10), 7, np.uint64)
    nb.njit(lambda w: pair_blocks(1, 2, 3, 4, tags, rows, 3, w))(words)
    assert (words[:, 3:] == 7).all() and not (words[:, :3] == 7).all()
