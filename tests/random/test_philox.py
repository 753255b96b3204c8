"""Tests of the Philox4x32-10 counter-based generator and the noise helpers built on it."""

import math

import numba
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import stats

from dissipy.random import philox as P
from dissipy.random import reference as R

U32 = 0xFFFFFFFF

# --------------------------------------------------------------------------------------
# Known-answer vectors.
#
# Source: Random123 ``tests/kat_vectors`` (D. E. Shaw Research), as cut-and-pasted into
# DEShawResearch/Random123-Boost, libs/random/test/test_philox.cpp
# (commit 916db91ae4c6fd8324ef054a518851321ab41f91), BOOST_AUTO_TEST_CASE(test_kat_philox4x32),
# whose comment reads "The KAT vectors are cut-and-pasted from the kat_vectors file in the
# original Random123 distribution". The same lines appear verbatim in the TEST_CASES
# block of E. Sarmas' philox.py (2018), "copied verbatim from original source".
# Layout of each line: name, rounds, CTR (4 words), KEY (2 words), EXPECTED (4 words).
# --------------------------------------------------------------------------------------
KAT_LINES = """
philox4x32 7 00000000 00000000 00000000 00000000 00000000 00000000   5f6fb709 0d893f64 4f121f81 4f730a48
philox4x32 7 ffffffff ffffffff ffffffff ffffffff ffffffff ffffffff   5207ddc2 45165e59 4d8ee751 8c52f662
philox4x32 7 243f6a88 85a308d3 13198a2e 03707344 a4093822 299f31d0   4dfccaba 190a87f0 c47362ba b6b5242a
philox4x32 10 00000000 00000000 00000000 00000000 00000000 00000000   6627e8d5 e169c58d bc57ac4c 9b00dbd8
philox4x32 10 ffffffff ffffffff ffffffff ffffffff ffffffff ffffffff   408f276d 41c83b0e a20bc7c6 6d5451fd
philox4x32 10 243f6a88 85a308d3 13198a2e 03707344 a4093822 299f31d0   d16cfe09 94fdcceb 5001e420 24126ea1
"""


def _parse_kat():
    cases = []
    for line in KAT_LINES.strip().splitlines():
        fields = line.split()
        assert fields[0] == "philox4x32"
        words = [int(w, 16) for w in fields[2:]]
        cases.append((int(fields[1]), tuple(words[0:4]), tuple(words[4:6]), tuple(words[6:10])))
    return cases


KAT = _parse_kat()
KAT10 = [c for c in KAT if c[0] == 10]


@pytest.mark.parametrize("rounds, ctr, key, expected", KAT10)
def test_kat_numba(rounds, ctr, key, expected):
    got = P.philox4x32_10(*ctr, *key)
    assert tuple(int(w) for w in got) == expected


@pytest.mark.parametrize("rounds, ctr, key, expected", KAT)
def test_kat_reference(rounds, ctr, key, expected):
    # The 7-round vectors check the round function and key schedule of the reference
    # independently of the round count.
    assert tuple(R.philox4x32(ctr, key, rounds=rounds)) == expected
    if rounds == 10:
        assert R.philox4x32_10(*ctr, *key) == expected


def test_kat_with_unsigned_argument_types():
    # Same answers whatever integer type the caller holds the words in.
    _, ctr, key, expected = KAT10[2]
    for dtype in (np.uint32, np.uint64, np.int64):
        args = [dtype(v) for v in (*ctr, *key)]
        assert tuple(int(w) for w in P.philox4x32_10(*args)) == expected


# --------------------------------------------------------------------------------------
# Agreement with the pure-Python reference.
# --------------------------------------------------------------------------------------
def test_philox_matches_reference_random_inputs():
    rng = np.random.default_rng(20240601)
    words = rng.integers(0, 2**32, size=(2000, 6), dtype=np.uint64)
    for row in words.tolist():
        assert tuple(int(w) for w in P.philox4x32_10(*row)) == R.philox4x32_10(*row)


@settings(max_examples=200, deadline=None)
@given(st.lists(st.integers(0, U32), min_size=6, max_size=6))
def test_philox_matches_reference_hypothesis(words):
    assert tuple(int(w) for w in P.philox4x32_10(*words)) == R.philox4x32_10(*words)


_tag = st.integers(0, P.MAX_TAG)
_seed = st.integers(0, U32)
_step = st.integers(0, 2**63 - 1)


@settings(max_examples=200, deadline=None)
@given(_seed, st.integers(1, 8), _step, _tag, _tag)
def test_pair_functions_match_reference(seed, stream, step, a, b):
    assert (tuple(int(w) for w in P.pair_counter_key(seed, stream, step, a, b))
            == R.pair_counter_key(seed, stream, step, a, b))
    # Uniforms are exact arithmetic on the words: bit-for-bit.
    assert P.pair_uniforms(seed, stream, step, a, b) == R.pair_uniforms(seed, stream, step, a, b)
    assert (P.pair_noise(seed, stream, step, a, b, False)
            == R.pair_noise(seed, stream, step, a, b, False))
    # Normals go through log/cos/sin; numba calls the platform libm, the reference the
    # math module. Allow a few ulp in case the two resolve to different implementations.
    np.testing.assert_allclose(P.pair_normals(seed, stream, step, a, b),
                               R.pair_normals(seed, stream, step, a, b), rtol=1e-14, atol=1e-15)
    np.testing.assert_allclose(P.pair_noise(seed, stream, step, a, b, True),
                               R.pair_noise(seed, stream, step, a, b, True), rtol=1e-14, atol=1e-15)


@settings(max_examples=100, deadline=None)
@given(_seed, st.integers(1, 8), _step, _tag, st.booleans())
def test_particle_functions_match_reference(seed, stream, step, tag, gaussian):
    assert (tuple(int(w) for w in P.particle_counter_key(seed, stream, step, tag))
            == R.particle_counter_key(seed, stream, step, tag))
    assert P.particle_uniforms(seed, stream, step, tag) == R.particle_uniforms(seed, stream, step, tag)
    np.testing.assert_allclose(P.particle_noise(seed, stream, step, tag, gaussian),
                               R.particle_noise(seed, stream, step, tag, gaussian),
                               rtol=1e-14, atol=1e-15)


def test_noise_array_matches_reference():
    rng = np.random.default_rng(7)
    a = rng.integers(0, P.MAX_TAG + 1, size=300)
    b = rng.integers(0, P.MAX_TAG + 1, size=300)
    for gaussian in (True, False):
        np.testing.assert_allclose(P.pair_noise_array(11, P.STREAM_DPD_FORCE, 2**33 + 5, a, b, gaussian),
                                   R.pair_noise_array(11, P.STREAM_DPD_FORCE, 2**33 + 5, a, b, gaussian),
                                   rtol=1e-14, atol=1e-15)
        np.testing.assert_allclose(P.particle_noise_array(11, P.STREAM_LANGEVIN, 9, a, gaussian),
                                   R.particle_noise_array(11, P.STREAM_LANGEVIN, 9, a, gaussian),
                                   rtol=1e-14, atol=1e-15)


def test_counter_key_layout():
    c = tuple(int(w) for w in P.pair_counter_key(0x1_2345_6789, 3, (7 << 32) | 9, 40, 12))
    assert c == (12, 40, 9, 7, 0x2345_6789, 3)
    c = tuple(int(w) for w in P.particle_counter_key(5, P.STREAM_LANGEVIN, 2**32 + 1, 17))
    assert c == (17, 0xFFFFFFFF, 1, 1, 5, P.STREAM_LANGEVIN)


def test_stream_constants():
    streams = [P.STREAM_DPD_FORCE, P.STREAM_SHARDLOW, P.STREAM_PETERS, P.STREAM_LANGEVIN,
               P.STREAM_CONDUCTION, P.STREAM_METROPOLIS, P.STREAM_SER, P.STREAM_INIT]
    assert streams == list(range(1, 9))


# --------------------------------------------------------------------------------------
# Symmetry and distinctness.
# --------------------------------------------------------------------------------------
def test_pair_symmetry():
    rng = np.random.default_rng(3)
    for a, b in rng.integers(0, P.MAX_TAG + 1, size=(200, 2)).tolist():
        assert P.pair_normals(42, 1, 100, a, b) == P.pair_normals(42, 1, 100, b, a)
        assert P.pair_uniforms(42, 1, 100, a, b) == P.pair_uniforms(42, 1, 100, b, a)
        for g in (True, False):
            assert P.pair_noise(42, 1, 100, a, b, g) == P.pair_noise(42, 1, 100, b, a, g)
    a = np.array([1, 5, 9])
    b = np.array([8, 2, 9])
    np.testing.assert_array_equal(P.pair_noise_array(1, 1, 1, a, b), P.pair_noise_array(1, 1, 1, b, a))


def test_distinct_inputs_give_distinct_draws():
    base = (42, P.STREAM_DPD_FORCE, 1000, 3, 17)
    variants = [
        (43, P.STREAM_DPD_FORCE, 1000, 3, 17),       # seed
        (42, P.STREAM_SHARDLOW, 1000, 3, 17),        # stream
        (42, P.STREAM_DPD_FORCE, 1001, 3, 17),       # step
        (42, P.STREAM_DPD_FORCE, 1000 + 2**32, 3, 17),  # high word of step
        (42, P.STREAM_DPD_FORCE, 1000, 3, 18),       # pair
        (42, P.STREAM_DPD_FORCE, 1000, 4, 17),       # pair
        (42, P.STREAM_DPD_FORCE, 1000, 17, 17),      # pair (self)
    ]
    draws = [P.pair_normals(*base)] + [P.pair_normals(*v) for v in variants]
    flat = np.array(draws).ravel()
    assert np.unique(flat).size == flat.size
    # The single-particle layout never coincides with a pair layout.
    particle = P.particle_normals(42, P.STREAM_DPD_FORCE, 1000, 3)
    assert particle not in draws
    assert particle != P.pair_normals(42, P.STREAM_DPD_FORCE, 1000, 3, 3)
    # Only the low 32 bits of seed and stream enter the key (documented convention).
    assert P.pair_normals(42 + 2**32, P.STREAM_DPD_FORCE, 1000, 3, 17) == P.pair_normals(*base)


def test_particle_counters_never_collide_with_pair_counters():
    # Second counter word: pair -> max(tag_a, tag_b) <= MAX_TAG < 0xFFFFFFFF == particle.
    for a, b in [(0, 0), (P.MAX_TAG, P.MAX_TAG), (0, P.MAX_TAG), (123, 45)]:
        assert int(P.pair_counter_key(1, 1, 1, a, b)[1]) <= P.MAX_TAG
    assert int(P.particle_counter_key(1, 1, 1, P.MAX_TAG)[1]) == 0xFFFFFFFF
    assert P.MAX_TAG == 2**32 - 2


def test_tag_validation():
    with pytest.raises(ValueError):
        P.pair_noise_array(1, 1, 1, [2**32 - 1], [0])
    with pytest.raises(ValueError):
        P.pair_noise_array(1, 1, 1, [-1], [0])
    with pytest.raises(ValueError):
        P.pair_noise_array(1, 1, 1, [1, 2], [0])
    with pytest.raises(TypeError):
        P.pair_noise_array(1, 1, 1, [1.0], [0.0])
    assert P.pair_noise_array(1, 1, 1, [], []).shape == (0, 4)


# --------------------------------------------------------------------------------------
# Statistics. N = 50_000 pairs x 4 words = 200_000 values. For i.i.d. samples the
# standard error of the sample mean is sqrt(var / N) = 1 / sqrt(N), and that of the sample
# variance is sqrt((mu4 - var**2) / N), with mu4 = 3 (normal) or 9/5 (uniform on
# (-sqrt 3, sqrt 3)). Tolerance: 5 standard errors (two-sided false-failure probability
# ~6e-7 per check; the seed is fixed anyway, so the test is deterministic).
# --------------------------------------------------------------------------------------
N_PAIRS = 50_000


def _sample(gaussian, seed=2024, step=77):
    rng = np.random.default_rng(seed)
    a = rng.integers(0, 1_000_000, size=N_PAIRS)
    b = rng.integers(0, 1_000_000, size=N_PAIRS)
    return P.pair_noise_array(seed, P.STREAM_DPD_FORCE, step, a, b, gaussian)


@pytest.mark.parametrize("gaussian, mu4", [(True, 3.0), (False, 9.0 / 5.0)])
def test_mean_and_variance(gaussian, mu4):
    z = _sample(gaussian)
    x = z.ravel()
    n = x.size
    se_mean = 1.0 / math.sqrt(n)
    se_var = math.sqrt((mu4 - 1.0) / n)
    assert abs(x.mean()) < 5 * se_mean
    assert abs(x.var() - 1.0) < 5 * se_var
    # Each of the four output slots separately, and their mutual correlations.
    m = z.shape[0]
    for k in range(4):
        assert abs(z[:, k].mean()) < 5 / math.sqrt(m)
        assert abs(z[:, k].var() - 1.0) < 5 * math.sqrt((mu4 - 1.0) / m)
    corr = np.corrcoef(z, rowvar=False)
    off = corr[~np.eye(4, dtype=bool)]
    assert np.all(np.abs(off) < 5 / math.sqrt(m))
    if not gaussian:
        assert np.all(np.abs(x) < math.sqrt(3.0))


def test_uniforms_strictly_inside_unit_interval():
    assert P.uint32_to_open_unit(0) == 2.0 ** -33
    assert P.uint32_to_open_unit(U32) == 1.0 - 2.0 ** -33
    assert 0.0 < P.uint32_to_open_unit(0) and P.uint32_to_open_unit(U32) < 1.0
    assert P.uint32_to_open_unit(U32) == R.uint32_to_open_unit(U32)
    # Box-Muller at the extreme words stays finite.
    assert math.isfinite(math.sqrt(-2.0 * math.log(P.uint32_to_open_unit(0))))
    rng = np.random.default_rng(5)
    u = np.array([P.pair_uniforms(9, 1, s, t, t + 1)
                  for s, t in rng.integers(0, 2**31, size=(20_000, 2)).tolist()]).ravel()
    assert np.all(u > 0.0) and np.all(u < 1.0)
    assert abs(u.mean() - 0.5) < 5 * math.sqrt(1.0 / 12.0 / u.size)


def test_kolmogorov_smirnov():
    z = _sample(True).ravel()
    assert stats.kstest(z, "norm").pvalue > 1e-3
    w = _sample(False).ravel()
    s3 = math.sqrt(3.0)
    assert stats.kstest(w, "uniform", args=(-s3, 2 * s3)).pvalue > 1e-3
    # Particle (Langevin) draws too.
    p = P.particle_noise_array(2024, P.STREAM_LANGEVIN, 3, np.arange(N_PAIRS), True).ravel()
    assert stats.kstest(p, "norm").pvalue > 1e-3
    assert abs(p.mean()) < 5 / math.sqrt(p.size)
    assert abs(p.var() - 1.0) < 5 * math.sqrt(2.0 / p.size)


# --------------------------------------------------------------------------------------
# Use from other compiled kernels, including prange loops.
# --------------------------------------------------------------------------------------
@numba.njit(parallel=True)
def _prange_kernel(seed, stream, step, tags_a, tags_b, gaussian):
    n = tags_a.shape[0]
    out = np.empty((n, 4))
    for i in numba.prange(n):
        z0, z1, z2, z3 = P.pair_noise(seed, stream, step, tags_a[i], tags_b[i], gaussian)
        out[i, 0] = z0
        out[i, 1] = z1
        out[i, 2] = z2
        out[i, 3] = z3
    return out


@numba.njit
def _serial_particle_kernel(seed, stream, step, tags, gaussian):
    out = np.empty((tags.shape[0], 4))
    for i in range(tags.shape[0]):
        z = P.particle_noise(seed, stream, step, tags[i], gaussian)
        for k in range(4):
            out[i, k] = z[k]
    return out


def test_pair_noise_inside_prange():
    rng = np.random.default_rng(11)
    a = rng.integers(0, 10_000, size=2048)
    b = rng.integers(0, 10_000, size=2048)
    for gaussian in (True, False):
        got = _prange_kernel(5, P.STREAM_DPD_FORCE, 12, a, b, gaussian)
        want = P.pair_noise_array(5, P.STREAM_DPD_FORCE, 12, a, b, gaussian)
        np.testing.assert_allclose(got, want, rtol=1e-14, atol=1e-15)
        # Storage order of the pair is irrelevant.
        np.testing.assert_array_equal(got, _prange_kernel(5, P.STREAM_DPD_FORCE, 12, b, a, gaussian))


def test_tag_dtype_does_not_matter_inside_kernels():
    tags = np.arange(0, 5000, 7)
    ref = _serial_particle_kernel(3, P.STREAM_LANGEVIN, 4, tags.astype(np.int64), True)
    for dtype in (np.int32, np.uint32, np.uint64):
        np.testing.assert_array_equal(
            _serial_particle_kernel(3, P.STREAM_LANGEVIN, 4, tags.astype(dtype), True), ref)
    np.testing.assert_allclose(ref, P.particle_noise_array(3, P.STREAM_LANGEVIN, 4, tags),
                               rtol=1e-14, atol=1e-15)
