"""MS-CG force matching (dissipy.parametrize.force_matching).

The reference forces of the synthetic tests are computed here by brute force over all pairs
(O(M^2) per frame, minimum image with ``Box.minimum_image``), independently of the cKDTree
pair search and of the basis code of the module. Seeds are fixed, so every statistical
tolerance below is checked on one deterministic sample; the tolerances are stated where used.
"""

import functools

import numpy as np
import pytest
from scipy.interpolate import BSpline

import dissipy as dp
from dissipy.errors import InputError
from dissipy.forces import TabulatedPair
from dissipy.forces.styles.table import read_lammps_table
from dissipy.parametrize.force_matching import ForceMatch, force_match

L_BOX = 5.0
RC = 1.5


# ----------------------------------------------------------------------------- references
def brute_forces(positions, box, f):
    """``F_I = sum_J f(r_IJ) e_IJ`` over all pairs ``r_IJ < RC`` (minimum image), O(M^2)."""
    out = np.zeros_like(positions)
    for k, x in enumerate(positions):
        d = box.minimum_image(x[:, None, :] - x[None, :, :])
        r = np.sqrt((d * d).sum(axis=-1))
        np.fill_diagonal(r, np.inf)
        fr = np.where(r < RC, f(np.minimum(r, RC)), 0.0)
        out[k] = (fr[..., None] * d / r[..., None]).sum(axis=1)
    return out


def f_poly(r):
    """A cubic polynomial vanishing at RC: exactly in the cubic-spline space."""
    x = 1.0 - r / RC
    return 10.0 * x * x - 3.0 * x ** 3


def u_poly(r):
    """``integral_r^RC f_poly``."""
    x = 1.0 - r / RC
    return RC * (10.0 / 3.0 * x ** 3 - 0.75 * x ** 4)


def f_smooth(r):
    """A smooth, non-polynomial force (soft core plus an attractive Gaussian well)."""
    x = 1.0 - r / RC
    return 12.0 * x * x - 4.0 * np.exp(-((r - 0.9) / 0.15) ** 2) * x


@functools.cache
def ideal_gas(n_frames, n_sites=200, seed=1):
    """Uniform random positions (an ideal gas: pairs at all distances) in a periodic box."""
    rng = np.random.default_rng(seed)
    return rng.random((n_frames, n_sites, 3)) * L_BOX


@functools.cache
def synthetic(name, n_frames, n_sites=200, seed=1):
    box = dp.Box.cubic(L_BOX)
    pos = ideal_gas(n_frames, n_sites, seed)
    f = {"poly": f_poly, "smooth": f_smooth}[name]
    return pos, brute_forces(pos, box, f)


def grid(fm, n=300):
    return np.linspace(fm.r_lo, fm.r_max, n)


def well_sampled(fm, min_count):
    """Mask on ``bin centres``: bins of the pair histogram with at least ``min_count`` pairs."""
    centres = 0.5 * (fm.histogram_edges[1:] + fm.histogram_edges[:-1])
    return centres, fm.histogram >= min_count


# ----------------------------------------------------------------------------- 1. exact recovery
def test_exact_recovery_of_a_force_in_the_spline_space():
    box = dp.Box.cubic(L_BOX)
    pos, frc = synthetic("poly", 6)
    fm = force_match(pos, frc, box, r_max=RC, n_basis=30, n_blocks=3)
    assert isinstance(fm, ForceMatch)
    r = grid(fm)
    # a cubic polynomial vanishing at RC is in the span: recovered to round-off
    assert np.max(np.abs(fm.force(r) - f_poly(r))) < 1e-8 * np.max(np.abs(f_poly(r)))
    assert np.max(np.abs(fm.potential(r) - u_poly(r))) < 1e-8 * np.max(np.abs(u_poly(r)))
    assert fm.residual < 1e-12 and fm.residual_per_site < 1e-6
    assert fm.force(RC) == 0.0 and fm.potential(RC) == 0.0
    # bookkeeping: every pair below RC in every frame, the smallest distance, the histogram
    d = [box.minimum_image(x[:, None] - x[None]) for x in pos]
    r_all = np.concatenate([np.sqrt((e * e).sum(-1))[np.triu_indices(len(x), 1)]
                            for e, x in zip(d, pos)])
    assert fm.n_pairs == np.count_nonzero(r_all < RC) == fm.histogram.sum()
    assert fm.r_sampled_min == pytest.approx(r_all.min(), rel=1e-12)
    assert fm.r_lo < fm.r_sampled_min and fm.n_pairs_below == 0
    assert (fm.n_frames, fm.n_sites, fm.n_basis, fm.n_blocks) == (6, 200, 30, 3)
    assert fm.coefficients.shape == (30,) and fm.block_coefficients.shape == (3, 30)


def test_exact_recovery_linear_basis_and_smooth_force():
    box = dp.Box.cubic(L_BOX)
    # hats reproduce a piecewise-linear force exactly: f = 8 (1 - r/RC)
    pos = ideal_gas(4)
    frc = brute_forces(pos, box, lambda r: 8.0 * (1.0 - r / RC))
    fm = force_match(pos, frc, box, r_max=RC, n_basis=12, basis="linear", n_blocks=2)
    r = grid(fm)
    assert np.max(np.abs(fm.force(r) - 8.0 * (1.0 - r / RC))) < 1e-9
    assert fm.residual < 1e-12
    # a smooth non-polynomial force is near the spline space: 40 cubic B-splines reproduce it
    # to the basis error (measured ~1e-5 of its scale; tolerance 2e-4) where pairs are sampled
    pos, frc = synthetic("smooth", 6)
    fm = force_match(pos, frc, box, r_max=RC, n_basis=40, n_blocks=3)
    centres, ok = well_sampled(fm, 20)
    scale = np.max(np.abs(f_smooth(centres)))
    assert np.max(np.abs(fm.force(centres[ok]) - f_smooth(centres[ok]))) < 2e-4 * scale
    assert fm.residual < 1e-7


def test_fit_equals_dense_least_squares_and_ridge_reference():
    """Frame-by-frame normal equations == ``lstsq`` on the full stacked design matrix."""
    box = dp.Box((4.0, 4.0, 4.0), periodic=(True, True, False))   # z not periodic
    rng = np.random.default_rng(5)
    pos = rng.random((3, 60, 3)) * 4.0
    frc = rng.normal(size=pos.shape)                                # not pair-additive
    fm = force_match(pos, frc, box, r_max=1.2, r_min=0.2, n_basis=10, n_blocks=3)
    # dense reference: A[(frame, I, a), k] = sum_J phi_k(r_IJ) e_IJ,a with the same knots
    rows = []
    for x in pos:
        d = box.minimum_image(x[:, None] - x[None])
        r = np.sqrt((d * d).sum(-1))
        np.fill_diagonal(r, 10.0)        # beyond r_max: no self pair
        a = np.zeros((60, 3, 10))
        for k in range(10):
            c = np.zeros(11)
            c[k] = 1.0
            spl = BSpline(fm.knots, c, 3, extrapolate=False)
            lo = fm.r_lo
            dsp = spl.derivative()
            phi = np.where(r < lo, spl(lo) + dsp(lo) * (r - lo),
                           np.nan_to_num(spl(np.clip(r, lo, 1.2))))
            phi = np.where(r < 1.2, phi, 0.0)
            a[:, :, k] = (phi[..., None] * d / r[..., None]).sum(axis=1)
        rows.append(a.reshape(-1, 10))
    a = np.vstack(rows)
    b = frc.reshape(-1)
    c_ref, *_ = np.linalg.lstsq(a, b, rcond=None)
    assert np.allclose(fm.coefficients, c_ref, rtol=1e-8, atol=1e-10 * np.abs(c_ref).max())
    chi2 = np.sum((a @ c_ref - b) ** 2)
    assert fm.residual == pytest.approx(chi2 / (b @ b), rel=1e-9)
    assert fm.residual_per_site == pytest.approx(np.sqrt(chi2 / 180), rel=1e-9)
    assert fm.n_pairs_below > 0              # r_min = 0.2 above some sampled distances
    # blocks of one frame each
    c_b0, *_ = np.linalg.lstsq(a[:180], b[:180], rcond=None)
    assert np.allclose(fm.block_coefficients[0], c_b0, rtol=1e-7, atol=1e-9 * np.abs(c_b0).max())
    # Tikhonov: (A^T A + lambda <diag A^T A> I) c = A^T b
    lam = 0.05
    fr = force_match(pos, frc, box, r_max=1.2, r_min=0.2, n_basis=10, n_blocks=1,
                     regularization=lam)
    ata = a.T @ a
    c_ridge = np.linalg.solve(ata + lam * np.trace(ata) / 10 * np.eye(10), a.T @ b)
    assert np.allclose(fr.coefficients, c_ridge, rtol=1e-9, atol=1e-12)
    assert np.isnan(fr.force_error(0.5))     # one block: no error estimate


def test_row_order_and_wrapping_do_not_matter():
    box = dp.Box.cubic(L_BOX)
    pos, frc = synthetic("smooth", 3)
    fm = force_match(pos, frc, box, r_max=RC, n_basis=20, n_blocks=1)
    rng = np.random.default_rng(0)
    perm = np.array([rng.permutation(200) for _ in range(3)])
    shift = rng.integers(-2, 3, size=pos.shape) * L_BOX             # periodic images
    pos2 = np.take_along_axis(pos, perm[..., None], axis=1) + shift
    frc2 = np.take_along_axis(frc, perm[..., None], axis=1)
    fm2 = force_match(pos2, frc2, box, r_max=RC, n_basis=20, n_blocks=1)
    assert np.allclose(fm2.coefficients, fm.coefficients, rtol=1e-9, atol=1e-9)
    assert fm2.n_pairs == fm.n_pairs


def test_open_box_without_periodic_axes():
    box = dp.Box((4.0, 4.0, 4.0), periodic=(False, False, False))
    pos = np.random.default_rng(9).random((3, 150, 3)) * 4.0
    frc = brute_forces(pos, box, f_poly)
    fm = force_match(pos, frc, box, r_max=RC, n_basis=12, n_blocks=3)
    r = grid(fm)
    assert np.max(np.abs(fm.force(r) - f_poly(r))) < 1e-8 * np.max(np.abs(f_poly(r)))
    assert fm.residual < 1e-12


# ----------------------------------------------------------------------------- extrapolation
def test_extrapolation_below_r_lo_and_beyond_r_max():
    box = dp.Box.cubic(L_BOX)
    pos, frc = synthetic("poly", 2)
    fm = force_match(pos, frc, box, r_max=RC, n_basis=20, n_blocks=1)
    lo, s = fm.r_lo, fm.extrapolation_slope
    h = 1e-6
    slope_fd = (fm.force(lo + 2 * h) - fm.force(lo + h)) / h
    assert s < 0 and s == pytest.approx(slope_fd, rel=1e-4)   # repulsive core: keeps growing
    r = np.linspace(0.0, lo, 7)
    assert np.allclose(fm.force(r), fm.force(lo) + s * (r - lo), rtol=1e-12)
    assert np.all(np.diff(fm.force(r)) < 0)
    # potential: continuous at r_lo, exact integral of the continuation (f = -dU/dr)
    assert fm.potential(lo - 1e-12) == pytest.approx(fm.potential(lo), abs=1e-9)
    rr = np.linspace(0.0, RC, 4001)
    u = fm.potential(rr)
    f_mid = fm.force(0.5 * (rr[1:] + rr[:-1]))
    assert np.allclose(-np.diff(u) / np.diff(rr), f_mid, rtol=1e-5, atol=1e-5)
    # beyond r_max: zero; array shapes are kept
    assert np.all(fm.force([RC, 2.0, 10.0]) == 0.0) and np.all(fm.potential([RC, 3.0]) == 0.0)
    assert fm.force(np.ones((2, 3))).shape == (2, 3) and np.ndim(fm.force(1.0)) == 0
    # an attractive edge (f increasing with r at r_lo): the continuation is constant instead
    pos = ideal_gas(2)
    frc = brute_forces(pos, box, lambda r: -5.0 * (1.0 - r / RC) ** 2)
    fa = force_match(pos, frc, box, r_max=RC, n_basis=10, n_blocks=1)
    assert fa.extrapolation_slope == 0.0
    assert np.allclose(fa.force([0.0, 0.5 * fa.r_lo]), fa.force(fa.r_lo), rtol=1e-12)


# ----------------------------------------------------------------------------- 2. noise
def test_noise_within_block_standard_error():
    """Gaussian noise sigma = 1 on every force component, 40 frames in 20 blocks.

    Tolerance: ``|f_noisy - f_true| < 4 err + |f_clean - f_true|`` on every well-sampled bin
    centre (>= 50 pairs), with ``err`` the block standard error and ``f_clean`` the fit of the
    noiseless forces on the same positions (its deviation is the basis error). With 20 blocks
    ``(f_noisy - f_clean)/err`` is roughly Student-t with 19 dof, so a 4 err excursion has a
    probability ~1e-3 per independent point. The estimated error must also be calibrated:
    the mean of ``((f_noisy - f_clean)/err)^2`` lies in [0.3, 3].
    """
    box = dp.Box.cubic(L_BOX)
    pos, frc = synthetic("smooth", 40)
    sigma = 1.0
    noisy = frc + np.random.default_rng(11).normal(scale=sigma, size=frc.shape)
    clean = force_match(pos, frc, box, r_max=RC, n_basis=30, n_blocks=20)
    fm = force_match(pos, noisy, box, r_max=RC, n_basis=30, n_blocks=20,
                     r_min=clean.r_lo)                      # same basis as the clean fit
    centres, ok = well_sampled(fm, 50)
    r = centres[ok]
    assert ok.sum() > 0.7 * ok.size
    err = fm.force_error(r)
    basis_err = np.abs(clean.force(r) - f_smooth(r))
    assert np.all(np.abs(fm.force(r) - f_smooth(r)) < 4.0 * err + basis_err + 1e-12)
    z2 = np.mean(((fm.force(r) - clean.force(r)) / err) ** 2)
    assert 0.3 < z2 < 3.0
    assert np.max(err) < 0.05 * np.max(np.abs(f_smooth(r)))   # and the noise is averaged out
    # the residual is the noise: |F - F_fit| RMS = sqrt(3) sigma (to a few %)
    assert fm.residual_per_site == pytest.approx(np.sqrt(3.0) * sigma, rel=0.03)
    assert fm.residual == pytest.approx(3 * sigma ** 2 * noisy[..., 0].size
                                        / np.sum(noisy ** 2), rel=0.06)
    # the potential error is finite and grows towards small r (integrated from r_max)
    ue = fm.potential_error(r)
    assert np.all(np.isfinite(ue)) and ue[0] > ue[-1]
    # ridge damping keeps the fit close where the data are plentiful
    fr = force_match(pos, noisy, box, r_max=RC, n_basis=30, n_blocks=20, r_min=clean.r_lo,
                     regularization=1e-4)
    assert np.max(np.abs(fr.force(r) - f_smooth(r))) < 0.1 * np.max(np.abs(f_smooth(r)))


# ----------------------------------------------------------------------------- 3. trajectory
RC_TAB = 1.2


def soft_morse(r, depth=3.0, a=2.5, r0=0.75):
    """``U = D (e^{-2a(r-r0)} - 2 e^{-a(r-r0)}) (1 - (r/rc)^2)^2``, vanishing smoothly at rc."""
    x = np.exp(-a * (r - r0))
    m = depth * (x * x - 2.0 * x)
    dm = depth * 2.0 * a * (x - x * x)
    w = 1.0 - (r / RC_TAB) ** 2
    s = w * w
    ds = -4.0 * w * r / RC_TAB ** 2
    return m * s, -(dm * s + m * ds)


@functools.cache
def tabulated_trajectory():
    """600 particles, density 3, kT = 1, LangevinBAOAB dt = 0.01, frames every 10 steps."""
    r = np.linspace(0.0, RC_TAB, 241)
    u, f = soft_morse(r)
    table = TabulatedPair()
    table.params[("A", "A")] = dict(r=r, U=u, F=f)
    box = dp.Box.cubic((600 / 3.0) ** (1.0 / 3.0))
    state = dp.random_state(box, n=600, types=["A"], seed=3)
    sim = dp.Simulation(state, box, forces=[table], seed=5,
                        integrator=dp.dynamics.LangevinBAOAB(0.01, kT=1.0, gamma=2.0))
    sim.run(50)
    pos, frc = [], []
    for _ in range(20):
        sim.run(10)
        order = np.argsort(sim.state.tags)     # rows are permuted at list rebuilds
        pos.append(sim.state.positions[order].copy())
        frc.append(sim.state.forces[order].copy())   # conservative forces only (BAOAB)
    return box, np.array(pos), np.array(frc)


def test_recovers_tabulated_potential_from_a_trajectory():
    """The forces are exactly pair-additive (the table), so the fit is limited by the basis.

    Tolerance, on histogram bins with >= 500 pairs: |f_fit - f| < 2e-5 max|f| and
    |U_fit - U| < 2e-5 max|U| (measured: 5e-7 and 6e-8; the table's cubic Hermite interpolation
    on dr = 0.005 and the 40-function spline basis both agree with the analytic soft Morse
    force to well below 1e-5 of its scale); the fitted minimum of U within 0.01.
    """
    box, pos, frc = tabulated_trajectory()
    fm = force_match(pos, frc, box, r_max=RC_TAB, n_basis=40, n_blocks=5)
    centres, ok = well_sampled(fm, 500)
    r = centres[ok]
    assert r.min() < 0.5 and r.max() > 1.15          # sampled well below the well
    u_true, f_true = soft_morse(r)
    assert np.max(np.abs(fm.force(r) - f_true)) < 2e-5 * np.max(np.abs(f_true))
    assert np.max(np.abs(fm.potential(r) - u_true)) < 2e-5 * np.max(np.abs(u_true))
    assert fm.residual < 1e-9
    rr = np.linspace(0.5, RC_TAB, 1401)
    assert rr[np.argmin(fm.potential(rr))] == pytest.approx(rr[np.argmin(soft_morse(rr)[0])],
                                                             abs=0.01)
    # block errors are tiny: the data are noise-free
    assert np.max(fm.force_error(r)) < 1e-5 * np.max(np.abs(f_true))


# ----------------------------------------------------------------------------- 4. tables
def test_lammps_table_roundtrip_and_pair_force_in_a_simulation(tmp_path):
    box5 = dp.Box.cubic(L_BOX)
    pos, frc = synthetic("smooth", 4)
    fm = force_match(pos, frc, box5, r_max=RC, n_basis=30, n_blocks=2)
    r, u, f = fm.table(npoints=300)
    assert r.size == 300 and r[0] == pytest.approx(max(0.5 * fm.r_lo, 1e-3 * RC))
    assert r[-1] == RC and u[-1] == 0.0 and f[-1] == 0.0
    assert np.allclose(-np.gradient(u, r)[5:-5], f[5:-5], rtol=1e-3, atol=1e-3)
    path = fm.write_lammps_table(tmp_path / "cg.table", keyword="CG_MM", npoints=300)
    r2, u2, f2 = read_lammps_table(path, "CG_MM")
    assert np.allclose(r2, r, rtol=1e-14) and np.allclose(u2, u, rtol=1e-14, atol=1e-14)
    assert np.allclose(f2, f, rtol=1e-14, atol=1e-14)
    tf = TabulatedPair()
    tf.params[("M", "M")] = dict(file=str(path), keyword="CG_MM")   # dissipy reads the file
    tf.compile(["M"])

    # pair_force(): a TabulatedPair whose forces in a Simulation match fm.force
    box = dp.Box.cubic(6.0)
    state = dp.lattice_state(box, (8, 8, 8), types=["M"], seed=2)
    state.positions += np.random.default_rng(3).uniform(-0.15, 0.15, state.positions.shape)
    pf = fm.pair_force(types=("M", "M"))
    assert isinstance(pf, TabulatedPair)
    sim = dp.Simulation(state, box, forces=[pf], seed=1,
                        integrator=dp.dynamics.LangevinBAOAB(0.005, kT=1.0, gamma=1.0))
    x = sim.state.positions
    d = box.minimum_image(x[:, None] - x[None])
    rr = np.sqrt((d * d).sum(-1))
    np.fill_diagonal(rr, np.inf)
    ref = (fm.force(rr)[..., None] * d / rr[..., None]).sum(axis=1)
    assert np.allclose(sim.state.forces, ref, rtol=1e-4, atol=1e-4 * np.abs(ref).max())
    sim.run(20)
    assert np.isfinite(sim.state.positions).all()


# ----------------------------------------------------------------------------- 5. bad input
GOOD_POS = ideal_gas(2, 20, 7)
GOOD_FRC = np.zeros_like(GOOD_POS)
BOX = dp.Box.cubic(L_BOX)


def _set(a, idx, value):
    a = a.copy()
    a[idx] = value
    return a


def _dup():
    p = GOOD_POS.copy()
    p[1, 4] = p[1, 9]
    return p


BAD = [
    (dict(positions=GOOD_POS[0]), "positions: expected shape (frames, sites, 3), got (20, 3)"),
    (dict(positions="abc"), "positions: expected a numeric array"),
    (dict(positions=GOOD_POS[:, :1]), "need at least 2 sites"),
    (dict(positions=_set(GOOD_POS, (1, 2, 0), np.nan)), "positions[1, 2, 0] = nan"),
    (dict(forces=GOOD_FRC[:1]), "forces: shape (1, 20, 3) differs from positions' (2, 20, 3)"),
    (dict(forces=_set(GOOD_FRC, (0, 3, 2), np.inf)), "forces[0, 3, 2] = inf"),
    (dict(box=(5.0, 5.0, 5.0)), "box = (5.0, 5.0, 5.0): expected a dissipy Box"),
    (dict(r_max=3.0), "r_max = 3.0: must be <= half the shortest periodic box edge (2.5)"),
    (dict(r_max=-1.0), "r_max = -1.0: must be > 0"),
    (dict(r_min=1.5), "r_min = 1.5: must be < r_max = 1.5"),
    (dict(r_min=-0.1), "r_min = -0.1: must be >= 0"),
    (dict(n_basis=3), "n_basis = 3: must be >= 4 with basis = 'bspline'"),
    (dict(n_basis=1, basis="linear"), "n_basis = 1: must be >= 2 with basis = 'linear'"),
    (dict(n_basis=2.5), "n_basis = 2.5: expected an integer"),
    (dict(basis="cubic"), "basis = 'cubic': must be one of 'bspline', 'linear'"),
    (dict(regularization=-1e-3), "regularization = -0.001: must be >= 0"),
    (dict(n_blocks=0), "n_blocks = 0: must be an integer >= 1"),
    (dict(n_blocks=3), "n_blocks = 3: must be <= the number of frames (2)"),
    (dict(positions=_dup()), "positions[1]: sites 4 and 9 are at the same position"),
    (dict(positions=GOOD_POS * 100.0, box=dp.Box.cubic(500.0), r_max=0.01),
     "no pair of sites is closer than r_max = 0.01"),
]


@pytest.mark.parametrize("change, message", BAD, ids=[m[:30] for _, m in BAD])
def test_bad_input_names_the_argument(change, message):
    args = dict(positions=GOOD_POS, forces=GOOD_FRC, box=BOX, r_max=RC, n_blocks=1)
    args.update(change)
    with pytest.raises(InputError) as info:
        force_match(**args)
    assert message in str(info.value)


def test_bad_table_arguments(tmp_path):
    fm = force_match(*synthetic("poly", 1), BOX, r_max=RC, n_basis=8, n_blocks=1)
    with pytest.raises(InputError, match="npoints = 2: must be an integer >= 4"):
        fm.table(npoints=2)
    with pytest.raises(InputError, match=r"r_start = 2.0: must be < r_max = 1.5"):
        fm.table(r_start=2.0)
    with pytest.raises(InputError, match="keyword = 'two words'"):
        fm.write_lammps_table(tmp_path / "t.table", keyword="two words")
    with pytest.raises(InputError, match="path = "):
        fm.write_lammps_table(tmp_path / "missing_dir" / "t.table")
    with pytest.raises(InputError, match=r"types = 'M': expected a pair of type names"):
        fm.pair_force(types="M")
