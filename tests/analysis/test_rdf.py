"""Tests for dissipy.analysis.rdf (radial distribution function).

Statistical tests use fixed seeds and tolerances of 4 standard deviations of the
counting error (stated per test).  For uniform independent positions on a torus the
number of unordered pairs in a shell, H, has variance mu (1 - p) ~ mu (mu its mean, p the
probability for one pair): given particle i, whether j and k fall in i's shell are
independent events with probability p regardless of where i is, so the covariance terms
of this U-statistic vanish and H is Poisson-like.  Hence sd(g_k) ~ 1/sqrt(mu_k).
"""

import itertools

import numpy as np
import pytest

from dissipy.analysis.rdf import RDFAccumulator, radial_distribution, rdf_bin_edges
from dissipy.errors import InputError


# --------------------------------------------------------------------------- reference
def brute_force_rdf(pos, box, periodic, r_max, n_bins, types=None, type_pair=None):
    """O(N^2) reference: all pair vectors, explicit minimum image, same normalisation."""
    pos = np.asarray(pos, float)
    box = np.asarray(box, float)
    per = np.asarray(periodic, bool)
    n = len(pos)
    if types is None:
        in_a = in_b = np.ones(n, bool)
        same = True
    else:
        types = np.asarray(types)
        in_a, in_b = types == type_pair[0], types == type_pair[1]
        same = type_pair[0] == type_pair[1]
    d = pos[:, None, :] - pos[None, :, :]
    d[..., per] -= box[per] * np.round(d[..., per] / box[per])
    r = np.sqrt((d ** 2).sum(-1))
    ordered = in_a[:, None] & in_b[None, :] & ~np.eye(n, dtype=bool) & (r <= r_max)
    edges = np.linspace(0, r_max, n_bins + 1)
    hist, _ = np.histogram(r[ordered], bins=edges)
    n_a, n_b = in_a.sum(), in_b.sum()
    rho = (n_a - 1) / box.prod() if same else n_b / box.prod()
    shell = 4 / 3 * np.pi * np.diff(edges ** 3)
    return 0.5 * (edges[1:] + edges[:-1]), hist / (n_a * rho * shell)


def shell_volumes(r_max, n_bins):
    return 4 / 3 * np.pi * np.diff(rdf_bin_edges(r_max, n_bins) ** 3)


# --------------------------------------------------------------------------- hand-made
def test_hand_made_configuration():
    # Box 4 x 4 x 4.  Pair distances (minimum image):
    #   0-1: dx = 2.95 -> -1.05          r = 1.05
    #   0-2: dy = 1.25                   r = 1.25
    #   0-3: dz = 1.45                   r = 1.45
    #   1-2: (1.05, 1.25, 0)             r = sqrt(2.665) = 1.6325
    #   1-3: (1.05, 0, 1.45)             r = sqrt(3.205) = 1.7903
    #   2-3: (0, 1.25, 1.45)             r = sqrt(3.665) = 1.9144 > r_max (excluded)
    pos = np.array([[0.5, 0.5, 0.5], [3.45, 0.5, 0.5], [0.5, 1.75, 0.5], [0.5, 0.5, 1.95]])
    box = (4.0, 4.0, 4.0)
    r_max, n_bins = 1.9, 19                      # bins of width 0.1
    r, g = radial_distribution(pos, box, (True, True, True), r_max, n_bins)
    shell = shell_volumes(r_max, n_bins)
    expected = np.zeros(n_bins)
    for k in (10, 12, 14, 16, 17):
        expected[k] = 2 / (4 * 3 / 64 * shell[k])    # 2 ordered pairs / (N rho V_k)
    np.testing.assert_allclose(r, np.arange(n_bins) * 0.1 + 0.05)
    np.testing.assert_allclose(g, expected, rtol=1e-12)
    # x non-periodic: 0-1, 1-2 and 1-3 no longer interact through the x boundary
    _, g = radial_distribution(pos, box, (False, True, True), r_max, n_bins)
    expected[[10, 16, 17]] = 0.0
    np.testing.assert_allclose(g, expected, rtol=1e-12)
    np.testing.assert_allclose(g, brute_force_rdf(pos, box, (False, True, True), r_max,
                                                  n_bins)[1], rtol=1e-12)


@pytest.mark.parametrize("periodic", list(itertools.product([True, False], repeat=3)))
@pytest.mark.parametrize("type_pair", [None, (0, 0), (0, 1), (2, 1)])
def test_matches_brute_force(periodic, type_pair):
    rng = np.random.default_rng(20240611)
    box = np.array([3.0, 4.0, 5.0])
    lo = np.array([-1.0, 2.0, 0.5])
    n = 80
    pos = lo + rng.random((n, 3)) * box
    # move some particles by whole periods along periodic axes (must be wrapped back)
    shifts = rng.integers(-2, 3, size=(n, 3)) * box * np.asarray(periodic)
    pos_out = pos + shifts
    types = rng.integers(0, 3, size=n)
    kw = {} if type_pair is None else dict(types=types, type_pair=type_pair)
    r, g = radial_distribution(pos_out, box, periodic, 1.45, 29, box_lo=lo, **kw)
    r_ref, g_ref = brute_force_rdf(pos, box, periodic, 1.45, 29,
                                   types if type_pair else None, type_pair)
    np.testing.assert_allclose(r, r_ref, rtol=1e-14)
    np.testing.assert_allclose(g, g_ref, rtol=1e-12, atol=0)
    assert g.sum() > 0


def test_string_type_labels():
    rng = np.random.default_rng(3)
    pos = rng.random((40, 3)) * 3
    types = np.where(rng.random(40) < 0.5, "A", "B")
    _, g = radial_distribution(pos, (3, 3, 3), (True,) * 3, 1.4, 14, types=types,
                               type_pair=("A", "B"))
    _, g_ref = brute_force_rdf(pos, (3, 3, 3), (True,) * 3, 1.4, 14, types, ("A", "B"))
    np.testing.assert_allclose(g, g_ref, rtol=1e-12)


# --------------------------------------------------------------------------- ideal gas
def test_ideal_gas_is_one_within_poisson_error():
    rng = np.random.default_rng(12345)
    n, box, r_max, n_bins = 2000, 10.0, 3.0, 30
    pos = rng.random((n, 3)) * box
    r, g = radial_distribution(pos, (box,) * 3, (True,) * 3, r_max, n_bins)
    mu = n * (n - 1) / 2 * shell_volumes(r_max, n_bins) / box ** 3   # expected pairs per bin
    sd = 1 / np.sqrt(mu)
    assert np.all(np.abs(g - 1) < 4 * sd)
    # volume-weighted average over all bins: sd = 1/sqrt(sum mu) ~ 0.002
    g_all = (g * mu).sum() / mu.sum()
    assert abs(g_all - 1) < 4 / np.sqrt(mu.sum())


def test_ideal_gas_cross_types_is_one():
    rng = np.random.default_rng(777)
    n, box, r_max, n_bins = 3000, 10.0, 3.0, 15
    pos = rng.random((n, 3)) * box
    types = (rng.random(n) < 0.3).astype(int)
    n_a, n_b = (types == 1).sum(), (types == 0).sum()
    _, g = radial_distribution(pos, (box,) * 3, (True,) * 3, r_max, n_bins, types=types,
                               type_pair=(1, 0))
    mu = n_a * n_b * shell_volumes(r_max, n_bins) / box ** 3
    assert np.all(np.abs(g - 1) < 4 / np.sqrt(mu))


def test_self_pair_normalisation_small_n():
    # With rho = (N-1)/V the ideal-gas expectation is exactly 1 even for N = 50, whereas
    # rho = N/V would give 1 - 1/N = 0.98.  400 frames: total pairs ~ 1.9e5, sd ~ 0.0023.
    rng = np.random.default_rng(42)
    n, r_max, n_bins, frames = 50, 0.45, 3, 400
    acc = RDFAccumulator(r_max, n_bins)
    for _ in range(frames):
        acc.add(rng.random((n, 3)), (1.0, 1.0, 1.0), (True, True, True))
    _, g, err = acc.result()
    w = shell_volumes(r_max, n_bins)
    g_all = (g * w).sum() / w.sum()
    mu_total = frames * n * (n - 1) / 2 * w.sum()
    sd = 1 / np.sqrt(mu_total)
    assert abs(g_all - 1) < 4 * sd
    assert abs(g_all - (1 - 1 / n)) > 4 * sd
    # the per-frame-scatter standard error agrees with the Poisson estimate (within 30 %)
    mu_bin = frames * n * (n - 1) / 2 * w
    np.testing.assert_allclose(err, 1 / np.sqrt(mu_bin), rtol=0.3)


def test_ideal_gas_slab_without_edge_correction():
    # z non-periodic (walls at 0 and Lz): no edge correction, so E[g(r)] = 1 - r / (2 Lz),
    # averaged over a bin with weight r^2: <r>_k = 3 (b^4 - a^4) / (4 (b^3 - a^3)).
    # Tolerance: 4 x the accumulator's standard error from 20 frames (Student t, 19 dof:
    # P(|t| > 4) ~ 8e-4 per bin).
    rng = np.random.default_rng(2718)
    box = np.array([8.0, 8.0, 5.0])
    r_max, n_bins, n = 3.9, 6, 1000
    acc = RDFAccumulator(r_max, n_bins)
    for _ in range(20):
        acc.add(rng.random((n, 3)) * box + 1.0, box, (True, True, False), box_lo=(1, 1, 1))
    _, g, err = acc.result()
    a, b = rdf_bin_edges(r_max, n_bins)[:-1], rdf_bin_edges(r_max, n_bins)[1:]
    r_mean = 0.75 * (b ** 4 - a ** 4) / (b ** 3 - a ** 3)
    expected = 1 - r_mean / (2 * box[2])
    assert np.all(np.abs(g - expected) < 4 * err)
    assert np.all(err < 0.02)
    assert g[-1] < 0.7                            # clearly not the periodic answer 1
    # r_max = 3.9 exceeds Lz/2 = 2.5 (allowed: z is not periodic) but not Lx/2 = 4
    with pytest.raises(ValueError, match="r_max"):
        RDFAccumulator(4.0, 4).add(rng.random((n, 3)) * box, box, (True, True, False))


# --------------------------------------------------------------------------- lattice
def test_simple_cubic_lattice_peaks_and_coordination():
    a, m = 1.0, 6
    grid = np.arange(m) * a
    pos = np.array(list(itertools.product(grid, grid, grid))) - 3.0 + 0.25
    n, box = len(pos), m * a
    lo = (-3.0, -3.0, -3.0)
    r_max, n_bins = 2.5, 123                   # no lattice distance on a bin edge
    r, g = radial_distribution(pos, (box,) * 3, (True,) * 3, r_max, n_bins, box_lo=lo)
    width = r_max / n_bins
    shells = {1.0: 6, np.sqrt(2): 12, np.sqrt(3): 8, 2.0: 6, np.sqrt(5): 24, np.sqrt(6): 24}
    # g is non-zero exactly in the bins that contain a lattice distance
    nonzero = np.flatnonzero(g > 0)
    expected_bins = sorted(int(d / width) for d in shells)
    assert nonzero.tolist() == expected_bins
    # n(R) = sum_k rho g_k V_k with rho = (N - 1)/V gives the neighbour count per shell
    rho = (n - 1) / box ** 3
    per_bin = rho * g * shell_volumes(r_max, n_bins)
    for d, z in shells.items():
        assert per_bin[int(d / width)] == pytest.approx(z, rel=1e-12)
    cumulative = np.cumsum(per_bin)
    first = int(1.2 / width)                   # between first (1) and second (sqrt 2) shell
    assert cumulative[first] == pytest.approx(6.0, rel=1e-12)


def test_accumulator_single_frame_equals_function_and_nan_stderr():
    rng = np.random.default_rng(9)
    pos = rng.random((100, 3)) * 4
    acc = RDFAccumulator(1.5, 10)
    acc.add(pos, (4, 4, 4), (True, True, True))
    r, g, err = acc.result()
    r2, g2 = radial_distribution(pos, (4, 4, 4), (True, True, True), 1.5, 10)
    np.testing.assert_array_equal(r, r2)
    np.testing.assert_allclose(g, g2, rtol=1e-15)
    assert np.all(np.isnan(err))
    acc.add(pos, (4, 4, 4), (True, True, True))
    _, g3, err3 = acc.result()
    np.testing.assert_allclose(g3, g2, rtol=1e-14)
    np.testing.assert_allclose(err3, 0.0, atol=1e-12)
    assert acc.n_frames == 2


# --------------------------------------------------------------------------- bad inputs
@pytest.mark.parametrize("r_max", [2.0, 2.5, 0.0, -1.0, np.nan, np.inf, "1"])
def test_bad_r_max(r_max):
    pos = np.random.default_rng(0).random((10, 3)) * 4
    with pytest.raises(InputError, match="r_max"):    # InputError subclasses ValueError
        radial_distribution(pos, (4.0, 5.0, 6.0), (True, True, True), r_max, 10)


def test_r_max_limited_only_by_periodic_axes():
    pos = np.random.default_rng(0).random((10, 3)) * 4
    radial_distribution(pos, (4.0, 5.0, 6.0), (False, True, True), 2.4, 10)
    with pytest.raises(ValueError, match=r"r_max=2\.6.*2\.5"):
        radial_distribution(pos, (4.0, 5.0, 6.0), (False, True, True), 2.6, 10)
    radial_distribution(pos, (4.0, 5.0, 6.0), (False, False, False), 50.0, 10)


def test_bad_inputs():
    pos = np.random.default_rng(0).random((10, 3)) * 4
    box, per = (4.0, 4.0, 4.0), (True, True, True)
    with pytest.raises(ValueError, match="positions"):
        radial_distribution(pos[:, :2], box, per, 1.0, 10)
    with pytest.raises(ValueError, match="positions"):
        radial_distribution(np.full((3, 3), np.nan), box, per, 1.0, 10)
    with pytest.raises(ValueError, match="box_lengths"):
        radial_distribution(pos, (4.0, -1.0, 4.0), per, 1.0, 10)
    with pytest.raises(ValueError, match="periodic"):
        radial_distribution(pos, box, (True, True), 1.0, 10)
    with pytest.raises(ValueError, match="periodic"):
        radial_distribution(pos, box, (1, 1, 1), 1.0, 10)
    with pytest.raises(ValueError, match="n_bins"):
        radial_distribution(pos, box, per, 1.0, 0)
    with pytest.raises(ValueError, match="box_lo"):
        radial_distribution(pos, box, per, 1.0, 10, box_lo=(0, 0))
    with pytest.raises(ValueError, match="types"):
        radial_distribution(pos, box, per, 1.0, 10, types=np.zeros(9), type_pair=(0, 0))
    with pytest.raises(ValueError, match="type_pair"):
        radial_distribution(pos, box, per, 1.0, 10, types=np.zeros(10))
    with pytest.raises(ValueError, match="types"):
        radial_distribution(pos, box, per, 1.0, 10, type_pair=(0, 0))
    with pytest.raises(ValueError, match=r"type_pair\[1\]=5"):
        radial_distribution(pos, box, per, 1.0, 10, types=np.zeros(10), type_pair=(0, 5))
    with pytest.raises(ValueError, match="at least 2"):
        radial_distribution(pos[:1], box, per, 1.0, 10)
    with pytest.raises(ValueError, match="n_frames=0"):
        RDFAccumulator(1.0, 10).result()
    with pytest.raises(ValueError, match="type_pair"):
        RDFAccumulator(1.0, 10, type_pair="AB")
