"""Tests of the Ziggurat standard normals on Philox words (dissipy.random.ziggurat).

Statistical tolerances. All samples come from fixed seeds, so every test is deterministic;
the thresholds say how unlikely a failure would be for a correct generator:

* KS and chi-square tests pass when p > 1e-3.
* Moments and correlations: within 5 standard errors (two-sided false-failure probability
  6e-7 per check for a normal statistic). For n i.i.d. N(0, 1) values the standard errors
  are 1/sqrt(n) (mean), sqrt(2/n) (variance), sqrt(6/n) (skewness), sqrt(24/n) (excess
  kurtosis) and 1/sqrt(n) (a sample correlation of independent pairs); a count with
  binomial probability p has standard error sqrt(n p (1 - p)).
"""

import glob
import math
import os
import warnings

import numba
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import stats

from dissipy.random import philox as P
from dissipy.random import reference as R
from dissipy.random import ziggurat as Z

U32 = 0xFFFFFFFF
N = Z.N_LAYERS


# --------------------------------------------------------------------------------------
# Pure-Python reference of the same algorithm, written plainly with Python ints and the
# math module (uses the module's tables, whose properties are tested separately below).
# --------------------------------------------------------------------------------------
X = [float(v) for v in Z._X]
RATIO = [float(v) for v in Z._RATIO]
F = [float(v) for v in Z._F]
DF = [float(v) for v in Z._DF]
RR = float(Z.ZIG_R)


def ref_open_unit32(w):
    return (float(w) + 0.5) * 2.0 ** -32


def ref_normal_from_words(w0, w1, w2, w3):
    a = (w0 & U32) | ((w1 & U32) << 32)
    i = a & 0xFF                                   # layer: bits 0..7
    s = a - (1 << 64) if a >= (1 << 63) else a     # as a signed 64-bit integer
    j = s >> 11                                    # signed 53-bit integer, bits 11..63
    u = (float(j) + 0.5) * 2.0 ** -52              # in (-1, 1), symmetric grid
    x = u * X[i]
    if abs(u) < RATIO[i]:
        return x, True
    if i == 0:                                     # tail beyond r
        e1 = -math.log(ref_open_unit32(w2)) * (1.0 / RR)
        e2 = -math.log(ref_open_unit32(w3))
        if e2 + e2 > e1 * e1:
            t = RR + e1
            return (-t if u < 0.0 else t), True
        return math.nan, False
    b = (w2 & U32) | ((w3 & U32) << 32)            # wedge of layer i
    u2 = (float(b >> 12) + 0.5) * 2.0 ** -52
    y = F[i] + u2 * DF[i]
    if y < math.exp(-0.5 * x * x):
        return x, True
    return math.nan, False


def ref_normal_from_counter(c0, c1, c2, c3, k0, k1, max_blocks=Z.MAX_BLOCKS):
    w = None
    for b in range(max_blocks):
        w = R.philox4x32_10(c0, c1, c2, c3 ^ (b << 24), k0, k1)
        z, ok = ref_normal_from_words(*w)
        if ok:
            return z, b + 1
    if w is None:
        return 0.0, max_blocks + 1
    u0, u1 = ref_open_unit32(w[0]), ref_open_unit32(w[1])
    return math.sqrt(-2.0 * math.log(u0)) * math.cos(2.0 * math.pi * u1), max_blocks + 1


def ref_pair_normal(seed, stream, step, a, b):
    return ref_normal_from_counter(*R.pair_counter_key(seed, stream, step, a, b))[0]


def ref_particle_normal(seed, stream, step, tag):
    return ref_normal_from_counter(*R.particle_counter_key(seed, stream, step, tag))[0]


def same_float(x, y):
    return (math.isnan(x) and math.isnan(y)) or x == y


# --------------------------------------------------------------------------------------
# Compiled helpers (plain njit, as a user kernel would call the functions).
# --------------------------------------------------------------------------------------
@numba.njit
def _grid(seed, stream, n_steps, n_pairs, step0):
    """z[s, p] = pair_normal(seed, stream, step0 + s, p, p + 1 + p % 7)."""
    out = np.empty((n_steps, n_pairs))
    for s in range(n_steps):
        for p in range(n_pairs):
            out[s, p] = Z.pair_normal(seed, stream, step0 + s, p, p + 1 + p % 7)
    return out


@numba.njit
def _grid_pairs(seed, step, a, b):
    out = np.empty(a.shape[0])
    for k in range(a.shape[0]):
        out[k] = Z.pair_normal(seed, 1, step, a[k], b[k])
    return out


@numba.njit
def _words_array(w):
    n = w.shape[0]
    z = np.empty(n)
    ok = np.empty(n, dtype=np.bool_)
    for k in range(n):
        z[k], ok[k] = Z.normal_from_words(w[k, 0], w[k, 1], w[k, 2], w[k, 3])
    return z, ok


@numba.njit
def _blocks_needed(seed, stream, step, n_pairs):
    """Blocks used by pair_normal(seed, stream, step, p, p + 1), p < n_pairs."""
    nb = np.empty(n_pairs, dtype=np.int64)
    z = np.empty(n_pairs)
    for p in range(n_pairs):
        c0, c1, c2, c3, k0, k1 = P.pair_counter_key(seed, stream, step, p, p + 1)
        z[p], nb[p] = Z._normal_from_counter(c0, c1, c2, c3, k0, k1, Z.MAX_BLOCKS)
    return z, nb


@numba.njit
def _tail_counts(seed, n_steps, n_pairs):
    """Counts of |z| > 3, > r and > 4 over n_steps * n_pairs pair draws."""
    c3 = 0
    cr = 0
    c4 = 0
    for s in range(n_steps):
        for p in range(n_pairs):
            a = abs(Z.pair_normal(seed, 1, s, p, p + 1))
            if a > 3.0:
                c3 += 1
                if a > Z.ZIG_R:
                    cr += 1
                    if a > 4.0:
                        c4 += 1
    return c3, cr, c4


@numba.njit(parallel=True)
def _prange_normals(seed, stream, step, tags_a, tags_b):
    out = np.empty(tags_a.shape[0])
    for k in numba.prange(tags_a.shape[0]):
        out[k] = Z.pair_normal(seed, stream, step, tags_a[k], tags_b[k])
    return out


def _crafted_words(rng, n, layer, umin):
    """n word blocks with layer index ``layer`` and |u| >= umin (signs random)."""
    jmin = int(math.ceil(umin * 2.0 ** 52 - 0.5))
    mag = rng.integers(jmin, 2 ** 52, size=n, dtype=np.int64)      # |j + 1/2| >= umin 2**52
    neg = rng.integers(0, 2, size=n).astype(bool)
    j = np.where(neg, -mag - 1, mag)                                 # j + 1/2 = -(mag + 1/2)
    a = (j.astype(np.uint64) << np.uint64(11)) | np.uint64(layer)
    w = np.empty((n, 4), dtype=np.uint64)
    w[:, 0] = a & np.uint64(U32)
    w[:, 1] = a >> np.uint64(32)
    w[:, 2:] = rng.integers(0, 2 ** 32, size=(n, 2), dtype=np.uint64)
    return w


@pytest.fixture(scope="module")
def sample():
    """10**6 pair normals: 1000 steps x 1000 pairs."""
    return _grid(20240917, P.STREAM_DPD_FORCE, 1000, 1000, 0)


# --------------------------------------------------------------------------------------
# Tables.
# --------------------------------------------------------------------------------------
def test_solver_reproduces_published_constants():
    # Marsaglia & Tsang (2000), 256 boxes (their v is printed to 12 digits)...
    r, v, _ = Z.ziggurat_tables(256, "marsaglia")
    assert abs(r - 3.6541528853610088) < 4e-16 * r
    assert abs(v - 0.00492867323399) < 1e-12
    # ... and Doornik (2005), 128 boxes: R = 3.442619855899, V = 9.91256303526217e-3.
    # Doornik's pair is self-consistent (v(R) = V to 15 digits) but R was solved to ~1e-12
    # only; the solver here closes the top box to rounding.
    assert Z._box_area(3.442619855899, "marsaglia") == pytest.approx(9.91256303526217e-3, rel=1e-14)
    r, v, _ = Z.ziggurat_tables(128, "marsaglia")
    assert abs(r - 3.442619855899) < 5e-12
    assert abs(v - 9.91256303526217e-3) < 1e-13
    for n, tail in [(128, "marsaglia"), (256, "marsaglia"), (256, "exponential")]:
        assert abs(Z._closure(Z.ziggurat_tables(n, tail)[0], n, tail)) < 1e-14


def test_tables_equal_area_boxes():
    r, v = Z.ZIG_R, Z.ZIG_V
    x = np.asarray(Z._X)
    f = lambda t: math.exp(-0.5 * t * t)  # noqa: E731
    assert x.shape == (N + 1,) and x[1] == r and x[N] == 0.0
    assert np.all(np.diff(x) < 0.0)
    # Base box: strip [0, r] x [0, f(r)] plus the exponential tail envelope, area f(r)/r.
    assert v == pytest.approx(f(r) * (r + 1.0 / r), rel=1e-15)
    assert x[0] == pytest.approx(r + 1.0 / r, rel=1e-15)
    # Boxes 1..N-1 have area v: X[i] (f(X[i+1]) - f(X[i])). f differences are computed via
    # expm1 to avoid cancellation; the top box closes to rounding.
    for i in range(1, N):
        lo, hi = x[i], x[i + 1]
        height = f(lo) * math.expm1(-0.5 * (hi * hi - lo * lo))
        assert lo * height == pytest.approx(v, rel=1e-13), i
    # Restart-exactness of the tail (module docstring): an attempt ends in the tail with
    # probability (1/N) (1 - r / X[0]) alpha, alpha = r exp(r**2/2) T(r) the acceptance of
    # the exponential proposal, T(r) = int_r^inf f; every other region is accepted with
    # density f / (N v). So the tail's share of the output is the normal one iff
    # (1 - r / X[0]) alpha v = T(r).
    t_r = math.sqrt(math.pi / 2) * math.erfc(r / math.sqrt(2))
    alpha = r * math.exp(0.5 * r * r) * t_r
    assert (1.0 - Z._RATIO[0]) * alpha * v == pytest.approx(t_r, rel=1e-13)
    # The boxes cover the half-Gaussian: acceptance sqrt(pi/2) / (N v) < 1.
    acc = math.sqrt(math.pi / 2) / (N * v)
    assert 0.993 < acc < 0.9934
    np.testing.assert_array_equal(np.asarray(Z._RATIO), x[1:] / x[:-1])
    assert Z._RATIO[N - 1] == 0.0
    assert np.all(np.asarray(Z._F)[1:] == np.exp(-0.5 * x[1:] ** 2))
    assert Z._F[N] == 1.0


def test_step_limit_constant():
    assert Z.MAX_STEP == 2 ** 56 and Z.MAX_BLOCKS == 256


# --------------------------------------------------------------------------------------
# Bit-for-bit agreement with the reference.
# --------------------------------------------------------------------------------------
def test_normal_from_words_matches_reference_random_words():
    rng = np.random.default_rng(1)
    w = rng.integers(0, 2 ** 32, size=(20_000, 4), dtype=np.uint64)
    z, ok = _words_array(w)
    for k, row in enumerate(w.tolist()):
        zr, okr = ref_normal_from_words(*row)
        assert ok[k] == okr and same_float(z[k], zr), row


@pytest.mark.parametrize("layer", [0, 1, 2, 100, 254, 255])
def test_normal_from_words_matches_reference_slow_paths(layer):
    # Words forced past the fast path: tail (layer 0) and wedges, both outcomes.
    rng = np.random.default_rng(layer)
    w = _crafted_words(rng, 3000, layer, Z._RATIO[layer])
    z, ok = _words_array(w)
    assert 0 < ok.sum() < ok.size  # both accepted and rejected attempts occur
    for k, row in enumerate(w.tolist()):
        zr, okr = ref_normal_from_words(*row)
        assert ok[k] == okr and same_float(z[k], zr), row
    assert np.all(np.isnan(z[~ok]))
    # Accepted values lie outside the rectangle (in the wedge or the tail).
    lo = Z.ZIG_R if layer == 0 else Z._X[layer + 1]
    assert np.all(np.abs(z[ok]) >= lo)
    if layer > 0:
        assert np.all(np.abs(z[ok]) <= Z._X[layer])


def test_normal_from_words_extreme_words():
    cases = [(0, 0, 0, 0), (U32, U32, U32, U32), (0, 0, 0, U32), (0, 0, U32, 0),
             (0xFF, 0x7FFFFFFF, 0, U32), (0xFF, 0x7FFFFFFF, U32, 0), (0xFF, 0x80000000, 0, 0),
             (0, 0x7FFFFFFF, 0, U32), (0, 0x80000000, 0, U32), (0, 0x7FFFFFFF, 0, 0)]
    for row in cases:
        z, ok = Z.normal_from_words(*row)
        zr, okr = ref_normal_from_words(*row)
        assert ok == okr and same_float(z, zr), row
        if ok:
            assert math.isfinite(z)
    # Deepest tail value: U(w2) = 2**-33 and U(w3) = 2**-33 accept (2 e2 > e1**2).
    z, ok = Z.normal_from_words(0, 0x7FFFFFFF, 0, 0)
    assert ok and z == pytest.approx(Z.ZIG_R + 33 * math.log(2) / Z.ZIG_R, rel=1e-12)
    # Tail rejected: e1 large, e2 ~ 0.
    assert not Z.normal_from_words(0, 0x7FFFFFFF, 0, U32)[1]
    # Top layer, |u| ~ 1, y ~ 1 > f(x): wedge rejected.
    assert not Z.normal_from_words(0xFF, 0x7FFFFFFF, U32, U32)[1]


@settings(max_examples=200, deadline=None)
@given(st.integers(0, U32), st.integers(1, 8), st.integers(0, Z.MAX_STEP - 1),
       st.integers(0, P.MAX_TAG), st.integers(0, P.MAX_TAG))
def test_pair_and_particle_normal_match_reference(seed, stream, step, a, b):
    assert Z.pair_normal(seed, stream, step, a, b) == ref_pair_normal(seed, stream, step, a, b)
    assert Z.particle_normal(seed, stream, step, a) == ref_particle_normal(seed, stream, step, a)


def test_pair_normal_matches_reference_many_counters():
    z = _grid(5, P.STREAM_DPD_FORCE, 20, 200, 2 ** 40 - 3).ravel()
    want = [ref_pair_normal(5, P.STREAM_DPD_FORCE, 2 ** 40 - 3 + s, p, p + 1 + p % 7)
            for s in range(20) for p in range(200)]
    assert z.tolist() == want


# --------------------------------------------------------------------------------------
# Multi-block path.
# --------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def blocks():
    return _blocks_needed(77, P.STREAM_DPD_FORCE, 12345, 1_000_000)


def test_block_count_statistics(blocks):
    z, nb = blocks
    n = nb.size
    assert nb.min() == 1 and nb.max() < 6
    # One block fails with probability q = 1 - sqrt(pi/2) / (N v); #(nb >= 2) ~ Bin(n, q).
    q = 1.0 - math.sqrt(math.pi / 2) / (N * Z.ZIG_V)
    k2 = int((nb >= 2).sum())
    assert abs(k2 - n * q) < 5 * math.sqrt(n * q * (1 - q))
    k3 = int((nb >= 3).sum())
    assert abs(k3 - n * q * q) < 5 * math.sqrt(n * q * q) + 1
    np.testing.assert_array_equal(z[::997], [Z.pair_normal(77, P.STREAM_DPD_FORCE, 12345, p, p + 1)
                                             for p in range(0, n, 997)])


def test_multi_block_draws_are_exact_and_deterministic(blocks):
    z, nb = blocks
    idx = np.flatnonzero(nb >= 2)
    assert idx.size > 1000 and np.any(nb >= 3)
    # Later blocks are the counters with (b << 24) XOR-ed into word 3, b = 1, 2, ...
    for p in idx[:300].tolist():
        c = tuple(int(v) for v in P.pair_counter_key(77, P.STREAM_DPD_FORCE, 12345, p, p + 1))
        z0, ok0 = Z.normal_from_words(*P.philox4x32_10(*c))
        assert not ok0
        k = int(nb[p]) - 1
        wk = P.philox4x32_10(c[0], c[1], c[2], c[3] ^ (k << 24), c[4], c[5])
        zk, okk = Z.normal_from_words(*wk)
        assert okk and zk == z[p]
        assert ref_pair_normal(77, P.STREAM_DPD_FORCE, 12345, p, p + 1) == z[p]
        assert Z.pair_normal(77, P.STREAM_DPD_FORCE, 12345, p + 1, p) == z[p]
        assert Z.pair_normal(77, P.STREAM_DPD_FORCE, 12345, p, p + 1) == z[p]
    # The draws that needed more than one block are N(0, 1) too (no selection bias).
    assert stats.kstest(z[idx], "norm").pvalue > 1e-3
    assert abs(z[idx].mean()) < 5 / math.sqrt(idx.size)


def test_fallback_after_max_blocks_is_box_muller(blocks):
    z, nb = blocks
    for p in np.flatnonzero(nb >= 2)[:50].tolist():
        c = P.pair_counter_key(77, P.STREAM_DPD_FORCE, 12345, p, p + 1)
        zf, used = Z._normal_from_counter(*c, 1)
        assert used == 2
        # Box-Muller of words 0, 1 of the last (here: the first) block, i.e. the value of
        # pair_noise_scalar(..., gaussian=True).
        assert zf == P.pair_noise_scalar(77, P.STREAM_DPD_FORCE, 12345, p, p + 1, True)
        assert same_float(zf, ref_normal_from_counter(*(int(v) for v in c), max_blocks=1)[0])
    assert Z._normal_from_counter(1, 2, 3, 4, 5, 6, 0) == (0.0, 1)
    assert ref_normal_from_counter(1, 2, 3, 4, 5, 6, 0) == (0.0, 1)


# --------------------------------------------------------------------------------------
# The law.
# --------------------------------------------------------------------------------------
def test_kolmogorov_smirnov(sample):
    z = sample.ravel()
    assert z.size == 10 ** 6
    assert stats.kstest(z, "norm").pvalue > 1e-3


def test_chi_square_with_tails(sample):
    # 96 equiprobable bins on (-3, 3) plus (-inf,-4], (-4,-3.5], (-3.5,-3] and mirror:
    # expected counts 10**6 * (0.9973 / 96) = 10389 per central bin, 1117 on (3, 3.5),
    # 201 on (3.5, 4) and 31.7 beyond 4, all above 5, so the statistic is chi-square with
    # 101 degrees of freedom to good accuracy; p > 1e-3 means it is below 150.7.
    z = sample.ravel()
    n = z.size
    p3 = stats.norm.cdf(-3.0)
    inner = stats.norm.ppf(np.linspace(p3, 1 - p3, 97))
    inner[0], inner[-1] = -3.0, 3.0
    edges = np.concatenate([[-np.inf, -4.0, -3.5], inner, [3.5, 4.0, np.inf]])
    observed = np.histogram(z, bins=edges)[0]
    expected = n * np.diff(stats.norm.cdf(edges))
    assert expected.min() > 5 and observed.sum() == n
    chi2 = ((observed - expected) ** 2 / expected).sum()
    assert stats.chi2.sf(chi2, edges.size - 2) > 1e-3


def test_moments(sample):
    z = sample.ravel()
    n = z.size
    assert abs(z.mean()) < 5 / math.sqrt(n)
    assert abs(z.var() - 1.0) < 5 * math.sqrt(2.0 / n)
    assert abs(stats.skew(z)) < 5 * math.sqrt(6.0 / n)
    assert abs(stats.kurtosis(z)) < 5 * math.sqrt(24.0 / n)   # excess kurtosis
    assert np.all(np.isfinite(z))
    assert np.abs(z).max() < Z.ZIG_R + 33 * math.log(2) / Z.ZIG_R


def test_tail_masses():
    # 10**7 draws: P(|z| > t) for t = 3, r, 4 against the normal, 5 binomial SE.
    n_steps, n_pairs = 2000, 5000
    n = n_steps * n_pairs
    counts = _tail_counts(99, n_steps, n_pairs)
    for t, k in zip((3.0, Z.ZIG_R, 4.0), counts):
        p = 2 * stats.norm.sf(t)
        assert abs(k - n * p) < 5 * math.sqrt(n * p * (1 - p)), (t, k, n * p)


def test_tail_branch_law():
    # Attempts forced into the tail (layer 0, |u| >= r / X[0]): the acceptance rate is
    # that of Marsaglia's proposal, alpha = r exp(r**2/2) int_r^inf exp(-t**2/2) dt, and
    # the accepted |z| follow the normal truncated to (r, inf).
    r = Z.ZIG_R
    w = _crafted_words(np.random.default_rng(3), 200_000, 0, Z._RATIO[0])
    z, ok = _words_array(w)
    alpha = r * math.exp(0.5 * r * r) * math.sqrt(math.pi / 2) * math.erfc(r / math.sqrt(2))
    n = ok.size
    assert abs(ok.sum() - n * alpha) < 5 * math.sqrt(n * alpha * (1 - alpha))
    a = np.abs(z[ok])
    sf_r = stats.norm.sf(r)
    assert stats.kstest(a, lambda t: 1.0 - stats.norm.sf(t) / sf_r).pvalue > 1e-3
    # Sign of the output is the sign of u, independent of the magnitude.
    neg = w[ok, 1] >= 2 ** 31
    assert np.array_equal(z[ok] < 0, neg)
    assert abs(neg.mean() - 0.5) < 5 * math.sqrt(0.25 / neg.size)


@pytest.mark.parametrize("layer", [1, 100, 255])
def test_wedge_branch_acceptance(layer):
    # Attempts forced into the wedge of box i: accepted with probability
    # (area under f in the wedge) / (wedge area).
    x0, x1 = Z._X[layer], Z._X[layer + 1]
    f0, f1 = math.exp(-0.5 * x0 * x0), math.exp(-0.5 * x1 * x1)
    under = math.sqrt(math.pi / 2) * (math.erf(x0 / math.sqrt(2)) - math.erf(x1 / math.sqrt(2)))
    p = (under - f0 * (x0 - x1)) / ((x0 - x1) * (f1 - f0))
    w = _crafted_words(np.random.default_rng(layer), 100_000, layer, Z._RATIO[layer])
    _, ok = _words_array(w)
    n = ok.size
    assert abs(ok.sum() - n * p) < 5 * math.sqrt(n * p * (1 - p))


def test_particle_normal_law():
    z = np.array([Z.particle_normal(4, P.STREAM_LANGEVIN, 6, t) for t in range(20_000)])
    assert stats.kstest(z, "norm").pvalue > 1e-3


# --------------------------------------------------------------------------------------
# Independence across neighbouring counters.
# --------------------------------------------------------------------------------------
def test_independence_neighbouring_steps_and_pairs(sample):
    # sample[s, p] is the pair (p, p + 1 + p % 7) at step s.
    m = sample[:-1, :].size
    for x, y in [(sample[:-1, :], sample[1:, :]), (sample[:, :-1], sample[:, 1:])]:
        x, y = x.ravel(), y.ravel()
        assert abs(np.corrcoef(x, y)[0, 1]) < 5 / math.sqrt(m)
        assert abs(np.corrcoef(x * x, y * y)[0, 1]) < 5 / math.sqrt(m)
    # Pair (a, b) against (a, b + 1), same step.
    a = np.arange(0, 200_000)
    za = np.array(_grid_pairs(8, 31, a, a + 5))
    zb = np.array(_grid_pairs(8, 31, a, a + 6))
    assert abs(np.corrcoef(za, zb)[0, 1]) < 5 / math.sqrt(a.size)
    assert abs(np.corrcoef(za * za, zb * zb)[0, 1]) < 5 / math.sqrt(a.size)
    # And against the Box-Muller value of the same first block (a different consumer).
    zs = np.array([P.pair_noise_scalar(8, 1, 31, t, t + 5, True) for t in range(20_000)])
    assert abs(np.corrcoef(za[:20_000], zs)[0, 1]) < 5 / math.sqrt(zs.size)


# --------------------------------------------------------------------------------------
# Symmetry, determinism, distinctness, use in kernels, caching.
# --------------------------------------------------------------------------------------
def test_symmetry_and_determinism():
    rng = np.random.default_rng(9)
    for a, b in rng.integers(0, P.MAX_TAG + 1, size=(500, 2)).tolist():
        z = Z.pair_normal(42, 1, 100, a, b)
        assert z == Z.pair_normal(42, 1, 100, b, a) == Z.pair_normal(42, 1, 100, a, b)
        assert z == Z.pair_normal(np.uint64(42), np.int32(1), np.uint64(100), np.uint64(a),
                                  np.int64(b))
        assert Z.pair_noise_fast(42, 1, 100, a, b, True) == z


def test_distinct_inputs_give_distinct_draws():
    base = (42, P.STREAM_DPD_FORCE, 1000, 3, 17)
    variants = [(43, 1, 1000, 3, 17), (42, 2, 1000, 3, 17), (42, 1, 1001, 3, 17),
                (42, 1, 1000 + 2 ** 32, 3, 17), (42, 1, 1000, 3, 18), (42, 1, 1000, 4, 17),
                (42, 1, 1000, 17, 17)]
    draws = [Z.pair_normal(*base)] + [Z.pair_normal(*v) for v in variants]
    draws.append(Z.particle_normal(42, 1, 1000, 3))
    assert len(set(draws)) == len(draws)


def test_pair_noise_fast():
    rng = np.random.default_rng(12)
    for seed, step, a, b in rng.integers(0, 2 ** 31, size=(300, 4)).tolist():
        assert (Z.pair_noise_fast(seed, 1, step, a, b, False)
                == P.pair_noise_scalar(seed, 1, step, a, b, False))
        assert Z.pair_noise_fast(seed, 1, step, a, b, True) == Z.pair_normal(seed, 1, step, a, b)
        assert (Z.pair_noise_fast(seed, 1, step, a, b, False)
                == Z.pair_noise_fast(seed, 1, step, b, a, False))


def test_inside_prange():
    rng = np.random.default_rng(11)
    a = rng.integers(0, 10_000, size=4096)
    b = rng.integers(0, 10_000, size=4096)
    got = _prange_normals(5, P.STREAM_DPD_FORCE, 12, a, b)
    np.testing.assert_array_equal(got, _prange_normals(5, P.STREAM_DPD_FORCE, 12, b, a))
    np.testing.assert_array_equal(got, [Z.pair_normal(5, P.STREAM_DPD_FORCE, 12, x, y)
                                        for x, y in zip(a.tolist(), b.tolist())])


def test_kernels_are_cached_to_disk():
    # The tables are global NumPy arrays frozen into the code as constants, which numba can
    # cache: compiling a fresh signature issues no "cannot cache" warning and writes an
    # index file next to the others.
    with warnings.catch_warnings():
        warnings.simplefilter("error", numba.NumbaWarning)
        Z.normal_from_words(np.uint16(1), np.uint16(2), np.uint16(3), np.uint16(4))
        Z.pair_normal(np.uint16(1), np.uint16(2), np.uint16(3), np.uint16(4), np.uint16(5))
    for fn in (Z.normal_from_words, Z.pair_normal):
        path = fn.stats.cache_path
        assert glob.glob(os.path.join(path, f"ziggurat.{fn.__name__}-*.nbi"))


# --------------------------------------------------------------------------------------
# Hand-run timing (not a test): python tests/random/test_ziggurat.py
# --------------------------------------------------------------------------------------
def _print_timings(n=4_000_000, repeats=15):
    import time

    @numba.njit
    def raw(n):
        acc = 0
        for k in range(n):
            w = P.philox4x32_10(k & 1023, (k & 1023) + 1 + (k >> 20), k >> 10, 0, 7, 1)
            acc ^= w[0]
        return float(acc)

    @numba.njit
    def scalar(n, g):
        acc = 0.0
        for k in range(n):
            acc += P.pair_noise_scalar(7, 1, k >> 10, k & 1023, (k & 1023) + 1 + (k >> 20), g)
        return acc

    @numba.njit
    def zig(n):
        acc = 0.0
        for k in range(n):
            acc += Z.pair_normal(7, 1, k >> 10, k & 1023, (k & 1023) + 1 + (k >> 20))
        return acc

    @numba.njit
    def fast(n, g):
        acc = 0.0
        for k in range(n):
            acc += Z.pair_noise_fast(7, 1, k >> 10, k & 1023, (k & 1023) + 1 + (k >> 20), g)
        return acc

    cases = [("philox4x32_10 (one block)", lambda m: raw(m)),
             ("pair_noise_scalar(gaussian=True)", lambda m: scalar(m, True)),
             ("pair_noise_scalar(gaussian=False)", lambda m: scalar(m, False)),
             ("pair_normal", lambda m: zig(m)),
             ("pair_noise_fast(gaussian=True)", lambda m: fast(m, True)),
             ("pair_noise_fast(gaussian=False)", lambda m: fast(m, False))]
    for _, fn in cases:
        fn(1000)
    best = dict.fromkeys([c[0] for c in cases], math.inf)
    for _ in range(repeats):  # interleaved, best of `repeats`, to damp machine noise
        for name, fn in cases:
            t = time.perf_counter()
            fn(n)
            best[name] = min(best[name], time.perf_counter() - t)
    for name, _ in cases:
        print(f"{name:36s} {best[name] / n * 1e9:6.2f} ns/call")


if __name__ == "__main__":
    _print_timings()
