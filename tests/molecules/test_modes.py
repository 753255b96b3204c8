"""Normal modes of one molecule (:mod:`dissipy.molecules.modes`) against closed forms.

Valence force field of a symmetric XY2 (Wilson, Decius & Cross, *Molecular Vibrations*,
1955: the GF method of chapter 4 and the tabulated G-matrix elements), for the energy
conventions of dissipy::

    E = k_r/2 (dr1^2 + dr2^2) + k_t/2 dtheta^2  =>  F = diag(k_r, k_r, k_t)  (E = 1/2 S^T F S)

in the internal coordinates ``S = (dr1, dr2, dtheta)`` (bond length ``r``, angle ``theta``,
``mu_Y = 1/m_Y``, ``mu_X = 1/m_X``, ``c = cos theta``, ``s = sin theta``). Wilson's G matrix
(``G = B M^-1 B^T``, ``B`` the s-vectors) has::

    G_r1r1 = G_r2r2 = mu_Y + mu_X,     G_r1r2 = mu_X c,     |G_rt| = mu_X s / r  (each bond)
    G_tt = (2 / r^2) (mu_Y + mu_X (1 - c))

With the symmetry coordinates ``S1 = (dr1 + dr2)/sqrt 2`` and ``S2 = dtheta`` (species A1) and
``S3 = (dr1 - dr2)/sqrt 2`` (B2), ``G`` and ``F`` block-diagonalise::

    A1:  G11 = mu_Y + mu_X (1 + c),  |G12| = sqrt2 mu_X s / r,  G22 = G_tt;  F = diag(k_r, k_t)
    B2:  G33 = mu_Y + mu_X (1 - c),  F33 = k_r

and the secular equation ``|G F - lambda I| = 0`` (``lambda = omega^2``) gives::

    B2:  lambda_3 = k_r (mu_Y + mu_X (1 - c))
    A1:  lambda_1 + lambda_2 = k_r G11 + k_t G22
         lambda_1 lambda_2   = k_r k_t (G11 G22 - G12^2) = 2 k_r k_t mu_Y (mu_Y + 2 mu_X) / r^2

since ``G11 G22 - G12^2 = (2/r^2)[(mu_Y + mu_X)^2 - mu_X^2 c^2 - mu_X^2 s^2]
= (2/r^2) mu_Y (mu_Y + 2 mu_X)`` (the sign of ``G_rt`` is immaterial: only ``G12^2`` enters).
At ``theta = pi`` (linear Y-X-Y) the stretches become
``lambda = k_r mu_Y`` and ``k_r (mu_Y + 2 mu_X)`` and, with ``theta0 = pi``, the bend is doubly
degenerate with ``lambda = k_t G_tt = 2 k_t (mu_Y + 2 mu_X) / r^2``; without an angle term the
two bends have zero frequency. A diatomic has ``lambda = k / mu``, ``mu = m_1 m_2/(m_1 + m_2)``.
"""

import math

import numpy as np
import pytest

from dissipy.errors import InputError
from dissipy.molecules.bonded import bonded_energy_forces
from dissipy.molecules.modes import (NormalModes, bose_einstein_law, classical_energy,
                                     classical_heat_capacity, minimize_molecule,
                                     modes_of_molecule, molecule_hessian, normal_modes,
                                     quantum_energy)
from dissipy.statelaws import BoseEinsteinLaw

K_R, R0, M_Y, M_X = 3.0, 1.2, 2.0, 5.0
K_T, TH0 = 0.7, 1.9
BONDS = [[0, 1], [1, 2]]  # Y0 - X1 - Y2
ANGLES = [[0, 1, 2]]


def rotation(seed):
    q, r = np.linalg.qr(np.random.default_rng(seed).normal(size=(3, 3)))
    return q * np.sign(np.diag(r))


def xy2_geometry(theta, r=R0, seed=0, shift=(0.3, -1.1, 2.0)):
    q = np.array([[r, 0.0, 0.0], [0.0, 0.0, 0.0], [r * math.cos(theta), r * math.sin(theta), 0.0]])
    return q @ rotation(seed).T + np.asarray(shift)


def xy2_lambdas(k_r, k_t, theta, r, m_y, m_x):
    mu_y, mu_x = 1.0 / m_y, 1.0 / m_x
    c = math.cos(theta)
    g11 = mu_y + mu_x * (1.0 + c)
    g22 = 2.0 / r ** 2 * (mu_y + mu_x * (1.0 - c))
    tr = k_r * g11 + k_t * g22
    det = 2.0 * k_r * k_t * mu_y * (mu_y + 2.0 * mu_x) / r ** 2
    disc = math.sqrt(tr * tr - 4.0 * det)
    return np.sort([0.5 * (tr - disc), 0.5 * (tr + disc), k_r * (mu_y + mu_x * (1.0 - c))])


def bent_modes(minimize=True, seed=0):
    q = xy2_geometry(TH0, seed=seed)
    if minimize:
        q = q + 0.05 * np.random.default_rng(seed + 10).normal(size=q.shape)
    return modes_of_molecule(q, [M_Y, M_X, M_Y], BONDS, [0, 0], [[K_R, R0]], ANGLES, [0],
                             [[K_T, TH0]], minimize=minimize)


# ------------------------------------------------------------------------ (a) linear Y-X-Y
@pytest.mark.parametrize("minimize", [False, True])
def test_linear_triatomic_bonds_only(minimize):
    q = xy2_geometry(math.pi, seed=1)
    if minimize:  # stretched along the axis: the minimiser keeps it linear
        q = q + 0.1 * (q - q[1])
    md = modes_of_molecule(q, [M_Y, M_X, M_Y], BONDS, [0, 0], [[K_R, R0]], minimize=minimize)
    assert md.linear and md.n_rigid == 5 and md.n_vibrational == 4 and md.rotational_dof == 2
    w_sym = math.sqrt(K_R / M_Y)
    w_asym = math.sqrt(K_R * (1.0 / M_Y + 2.0 / M_X))
    assert md.frequencies[2] == pytest.approx(w_sym, rel=1e-8)
    assert md.frequencies[3] == pytest.approx(w_asym, rel=1e-8)
    assert np.all(np.abs(md.frequencies[:2]) < 1e-5 * w_sym)


def test_linear_triatomic_with_bend():
    q = xy2_geometry(math.pi, seed=2)
    q = q + 0.02 * np.random.default_rng(3).normal(size=q.shape)
    md = modes_of_molecule(q, [M_Y, M_X, M_Y], BONDS, [0, 0], [[K_R, R0]], ANGLES, [0],
                           [[K_T, math.pi]], minimize=True)
    assert md.linear and md.n_rigid == 5
    lam_bend = 2.0 * K_T * (1.0 / M_Y + 2.0 / M_X) / R0 ** 2
    expected = np.sort([lam_bend, lam_bend, K_R / M_Y, K_R * (1.0 / M_Y + 2.0 / M_X)])
    np.testing.assert_allclose(md.frequencies, np.sqrt(expected), rtol=1e-8)


# ---------------------------------------------------------------------- (b) bent XY2 (WDC)
@pytest.mark.parametrize("minimize, seed", [(False, 0), (True, 4)])
def test_bent_xy2_matches_wilson_gf(minimize, seed):
    md = bent_modes(minimize, seed)
    assert not md.linear and md.n_rigid == 6 and md.n_vibrational == 3
    assert md.rotational_dof == 3
    expected = np.sqrt(xy2_lambdas(K_R, K_T, TH0, R0, M_Y, M_X))
    np.testing.assert_allclose(md.frequencies, expected, rtol=1e-8)
    np.testing.assert_allclose(md.eigenvalues, expected ** 2, rtol=1e-8)


def test_wilson_closed_form_on_a_second_parameter_set():
    k_r, k_t, th0, r0, m_y, m_x = 7.0, 2.5, 1.6, 0.9, 1.0, 12.0
    q = xy2_geometry(th0, r=r0, seed=5)
    md = modes_of_molecule(q, [m_y, m_x, m_y], BONDS, [0, 0], [[k_r, r0]], ANGLES, [0],
                           [[k_t, th0]], minimize=False)
    np.testing.assert_allclose(md.frequencies,
                               np.sqrt(xy2_lambdas(k_r, k_t, th0, r0, m_y, m_x)), rtol=1e-8)


# -------------------------------------------------------------------------- (c) diatomic
def test_diatomic():
    k, r0, m1, m2 = 5.0, 1.1, 1.5, 4.0
    q = np.array([[0.2, 0.1, -0.3], [0.9, 0.5, 0.4]])  # not at r0: minimised
    md = modes_of_molecule(q, [m1, m2], [[0, 1]], [0], [[k, r0]])
    assert md.linear and md.n_rigid == 5 and md.n_vibrational == 1 and md.rotational_dof == 2
    assert md.frequencies[0] == pytest.approx(math.sqrt(k * (m1 + m2) / (m1 * m2)), rel=1e-10)


def test_single_atom():
    md = normal_modes([[1.0, 2.0, 3.0]], [2.0], np.zeros((3, 3)))
    assert md.n_rigid == 3 and md.n_vibrational == 0 and md.rotational_dof == 0
    with pytest.raises(InputError, match="no vibrational modes"):
        bose_einstein_law(md, 0.1)


# ------------------------------------------------------------ Eckart projection, Hessian
def test_modes_are_orthogonal_to_rigid_motions_and_sum_rule():
    """Random nonlinear 5-atom molecule: B^T B = I, D^T B = 0 and sum omega^2 = tr Hm."""
    rng = np.random.default_rng(11)
    q = rng.normal(size=(5, 3))
    masses = rng.uniform(1.0, 10.0, 5)
    # all 10 pairs bonded (a rigid, stressed network: no floppy mode) plus angles
    bonds = [[a, b] for a in range(5) for b in range(a + 1, 5)]
    angles = [[0, 1, 2], [1, 2, 3], [2, 3, 4], [0, 1, 3]]
    bp = [[30.0, 1.0], [20.0, 1.4]]
    ap = [[4.0, 1.8], [2.0, 2.1]]
    args = (bonds, [a % 2 for a in range(10)], bp, angles, [0, 1, 0, 1], ap)
    pos, fmax = minimize_molecule(q, masses, *args)
    assert fmax < 1e-9
    np.testing.assert_allclose((masses[:, None] * pos).sum(0), (masses[:, None] * q).sum(0),
                               atol=1e-12)
    h = molecule_hessian(pos, *args)
    md = normal_modes(pos, masses, h)
    assert md.n_rigid == 6 and md.n_vibrational == 9 and not md.linear
    v = md.vectors
    np.testing.assert_allclose(v.T @ v, np.eye(9), atol=1e-12)
    sq = np.sqrt(np.repeat(masses, 3))
    rel = pos - (masses[:, None] * pos).sum(0) / masses.sum()
    for d in range(3):
        t = np.zeros((5, 3))
        t[:, d] = 1.0
        w = np.zeros(3)
        w[d] = 1.0
        for motion in (t, np.cross(w, rel)):
            np.testing.assert_allclose((sq * motion.reshape(-1)) @ v, 0.0, atol=1e-12)
    hm = h / np.outer(sq, sq)
    assert np.sum(md.eigenvalues) == pytest.approx(np.trace(hm), rel=1e-8)
    assert np.all(md.frequencies > 0) and np.all(np.diff(md.frequencies) >= 0)
    # invariant under a rigid rotation + translation of the geometry
    rot = rotation(12)
    pos2 = pos @ rot.T + [1.0, -2.0, 0.5]
    md2 = normal_modes(pos2, masses, molecule_hessian(pos2, *args))
    np.testing.assert_allclose(md2.frequencies, md.frequencies, rtol=1e-8)


def test_hessian_matches_finite_differences_of_forces():
    rng = np.random.default_rng(13)
    q = xy2_geometry(2.0) + 0.1 * rng.normal(size=(3, 3))  # off the minimum
    args = (BONDS, [0, 0], [[K_R, R0]], ANGLES, [0], [[K_T, TH0]])
    h = molecule_hessian(q, *args)
    np.testing.assert_allclose(h, h.T, atol=0)
    step = 1e-5
    fd = np.zeros((9, 9))
    for c in range(9):
        p = q.reshape(-1).copy()
        p[c] += step
        fp = bonded_energy_forces(p.reshape(3, 3), *args)[1].reshape(-1)
        p[c] -= 2 * step
        fm = bonded_energy_forces(p.reshape(3, 3), *args)[1].reshape(-1)
        fd[:, c] = -(fp - fm) / (2 * step)
    np.testing.assert_allclose(h, 0.5 * (fd + fd.T), atol=1e-7 * np.abs(h).max())


def test_minimize_reaches_equilibrium_geometry():
    q = xy2_geometry(TH0) + 0.1 * np.random.default_rng(14).normal(size=(3, 3))
    pos, fmax = minimize_molecule(q, [M_Y, M_X, M_Y], BONDS, [0, 0], [[K_R, R0]], ANGLES, [0],
                                  [[K_T, TH0]])
    assert fmax < 1e-10
    r1, r2 = pos[0] - pos[1], pos[2] - pos[1]
    assert np.linalg.norm(r1) == pytest.approx(R0, rel=1e-10)
    assert np.linalg.norm(r2) == pytest.approx(R0, rel=1e-10)
    cos_t = r1 @ r2 / np.linalg.norm(r1) / np.linalg.norm(r2)
    assert math.acos(cos_t) == pytest.approx(TH0, rel=1e-9)


# --------------------------------------------------------------------- (d) state laws
def test_bose_einstein_law_high_and_low_temperature():
    md = bent_modes(minimize=False)
    hbar = 0.1
    law = bose_einstein_law(md, hbar)
    assert isinstance(law, BoseEinsteinLaw)
    np.testing.assert_allclose(law.mode_energies, hbar * md.frequencies, rtol=1e-15)
    assert law.rotational_dof == 3
    c_cl = classical_heat_capacity(md)
    assert c_cl == 3 + 1.5 == law.classical_heat_capacity
    e_max = hbar * md.frequencies.max()
    t_hi = 500.0 * e_max
    assert float(law.heat_capacity(t_hi)) == pytest.approx(c_cl, rel=1e-6)
    # low T: only the rotations remain
    t_lo = 0.01 * hbar * md.frequencies.min()
    assert float(law.heat_capacity(t_lo)) == pytest.approx(1.5, rel=1e-12)
    # quantum_energy is the law's energy; it tends to the classical one minus the zero point
    temps = np.array([t_lo, e_max, t_hi])
    np.testing.assert_allclose(quantum_energy(md, hbar, temps), law.energy(temps), rtol=1e-12)
    e_q, e_c = quantum_energy(md, hbar, t_hi), classical_energy(md, t_hi)
    assert abs(e_q - e_c) / e_c < 1e-3
    zero_point = 0.5 * hbar * md.frequencies.sum()
    assert e_q + zero_point == pytest.approx(e_c, rel=1e-6)
    assert classical_energy(md, 2.0) == pytest.approx(2.0 * c_cl)


def test_zero_frequency_mode_is_a_clear_input_error():
    q = xy2_geometry(math.pi)
    md = modes_of_molecule(q, [M_Y, M_X, M_Y], BONDS, [0, 0], [[K_R, R0]], minimize=False)
    with pytest.raises(InputError, match=r"mode\(s\) \[0, 1\].*zero"):
        bose_einstein_law(md, 0.1)
    with pytest.raises(InputError, match="zero"):
        classical_heat_capacity(md)
    with pytest.raises(InputError, match="NormalModes"):
        bose_einstein_law(np.ones(3), 0.1)
    assert isinstance(md, NormalModes)
