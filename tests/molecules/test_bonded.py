"""Harmonic bond and angle kernels (:mod:`dissipy.molecules.bonded`).

The numba kernels are checked against the slow NumPy references (written from the formulas
with an independent gradient form), against central finite differences of the energy, against
hand-computed cases, and against the invariances of an isolated molecule (zero net force and
torque; virial = sum_a q_a (x) F_a over the unwrapped positions). Molecules straddle the
boundary of a periodic box, and rows are a random permutation of tags.
"""

import math

import numpy as np
import pytest

from dissipy.errors import InputError
from dissipy.molecules.bonded import (bonded_energy_forces, harmonic_angles,
                                      harmonic_angles_reference, harmonic_bonds,
                                      harmonic_bonds_reference)

BOX = np.array([5.0, 6.0, 7.0])
BOND_PARAMS = np.array([[40.0, 1.0], [25.0, 0.8]])
ANGLE_PARAMS = np.array([[6.0, 1.9], [3.0, 2.4]])


def random_system(seed, n_mol=5, n_atoms=4):
    """Chains of ``n_atoms`` (bonds a-a+1, angles a-a+1-a+2), some straddling the box corner.

    Returns ``dict(unwrapped, wrapped, rows, row_of_tag, bonds, bond_type, angles, angle_type)``
    with ``rows[row_of_tag[t]] = wrapped[t]`` (tags = unwrapped atom indices).
    """
    rng = np.random.default_rng(seed)
    atoms, bonds, angles = [], [], []
    for mol in range(n_mol):
        center = rng.uniform(0.0, 1.0, 3) * BOX if mol % 2 else rng.uniform(-0.5, 0.5, 3)
        q = center.copy()
        base = len(atoms)
        for a in range(n_atoms):
            atoms.append(q.copy())
            step = rng.normal(size=3)
            q = q + rng.uniform(0.7, 1.2) * step / np.linalg.norm(step)
            if a:
                bonds.append((base + a - 1, base + a))
            if a >= 2:
                angles.append((base + a - 2, base + a - 1, base + a))
    unwrapped = np.array(atoms)
    wrapped = np.mod(unwrapped, BOX)
    n = len(atoms)
    perm = rng.permutation(n)  # row r holds tag perm[r]
    row_of_tag = np.empty(n, np.int64)
    row_of_tag[perm] = np.arange(n)
    bonds = np.array(bonds, np.int64)
    angles = np.array(angles, np.int64)
    return {"unwrapped": unwrapped, "wrapped": wrapped, "rows": wrapped[perm].copy(),
            "row_of_tag": row_of_tag,
            "bonds": bonds, "bond_type": rng.integers(0, 2, len(bonds)).astype(np.int64),
            "angles": angles, "angle_type": rng.integers(0, 2, len(angles)).astype(np.int64)}


def run_kernel(kernel, pos, periodic, row_of_tag, items, types, params):
    forces = np.zeros_like(pos)
    virial = np.zeros(6)
    e = kernel(np.ascontiguousarray(pos), BOX, np.asarray(periodic, np.bool_), row_of_tag, items,
               types, params, forces, virial)
    return e, forces, virial


CASES = [(harmonic_bonds, harmonic_bonds_reference, "bonds", "bond_type", BOND_PARAMS),
         (harmonic_angles, harmonic_angles_reference, "angles", "angle_type", ANGLE_PARAMS)]


@pytest.mark.parametrize("kernel, reference, items, types, params", CASES,
                         ids=["bonds", "angles"])
@pytest.mark.parametrize("periodic", [(True, True, True), (True, False, True),
                                      (False, False, False)])
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_kernel_matches_numpy_reference(kernel, reference, items, types, params, periodic,
                                        seed):
    s = random_system(seed)
    pos = s["rows"] if any(periodic) else s["unwrapped"][np.argsort(s["row_of_tag"])]
    per = np.array(periodic)
    if any(periodic) and not all(periodic):
        # non-periodic axes must hold unwrapped coordinates
        pos = pos.copy()
        unwrapped_rows = s["unwrapped"][np.argsort(s["row_of_tag"])]
        pos[:, ~per] = unwrapped_rows[:, ~per]
    e, f, w = run_kernel(kernel, pos, per, s["row_of_tag"], s[items], s[types], params)
    e_ref, f_ref, w_ref = reference(pos, BOX, per, s["row_of_tag"], s[items], s[types], params)
    assert e > 0.0
    assert e == pytest.approx(e_ref, rel=1e-12)
    scale = np.abs(f_ref).max()
    np.testing.assert_allclose(f, f_ref, rtol=0, atol=1e-11 * scale)
    np.testing.assert_allclose(w, w_ref, rtol=0, atol=1e-11 * np.abs(w_ref).max())


@pytest.mark.parametrize("seed", [3, 4])
def test_periodic_wrapped_equals_unwrapped_isolated(seed):
    """Straddling molecules: the periodic kernels on wrapped rows reproduce the isolated result."""
    s = random_system(seed)
    n = s["unwrapped"].shape[0]
    identity = np.arange(n, dtype=np.int64)
    for kernel, _, items, types, params in CASES:
        e_p, f_p, w_p = run_kernel(kernel, s["rows"], (True, True, True), s["row_of_tag"],
                                   s[items], s[types], params)
        e_u, f_u, w_u = run_kernel(kernel, s["unwrapped"], (False, False, False), identity,
                                   s[items], s[types], params)
        assert e_p == pytest.approx(e_u, rel=1e-12)
        np.testing.assert_allclose(f_p[s["row_of_tag"]], f_u, rtol=0,
                                   atol=1e-11 * np.abs(f_u).max())
        np.testing.assert_allclose(w_p, w_u, rtol=0, atol=1e-11 * np.abs(w_u).max())


def test_forces_are_minus_gradient_of_energy():
    s = random_system(5, n_mol=2, n_atoms=5)
    q = s["unwrapped"]
    args = (s["bonds"], s["bond_type"], BOND_PARAMS, s["angles"], s["angle_type"], ANGLE_PARAMS)
    _, f = bonded_energy_forces(q, *args)
    h = 1e-6
    grad = np.zeros_like(q)
    for a in range(q.shape[0]):
        for d in range(3):
            p = q.copy()
            p[a, d] += h
            ep, _ = bonded_energy_forces(p, *args)
            p[a, d] -= 2 * h
            em, _ = bonded_energy_forces(p, *args)
            grad[a, d] = (ep - em) / (2 * h)
    np.testing.assert_allclose(f, -grad, rtol=0, atol=1e-6 * np.abs(f).max())


def test_zero_net_force_and_torque_isolated_molecule():
    s = random_system(6, n_mol=1, n_atoms=6)
    q = s["unwrapped"]
    _, f = bonded_energy_forces(q, s["bonds"], s["bond_type"], BOND_PARAMS, s["angles"],
                                s["angle_type"], ANGLE_PARAMS)
    scale = np.abs(f).max() * np.abs(q).max()
    assert scale > 0.0
    np.testing.assert_allclose(f.sum(axis=0), 0.0, atol=1e-12 * np.abs(f).max())
    np.testing.assert_allclose(np.cross(q, f).sum(axis=0), 0.0, atol=1e-12 * scale)


def test_virial_equals_sum_q_outer_f_unwrapped():
    """Isolated molecule: trace W = sum q.F and W = sum q (x) F (unwrapped); periodic too."""
    s = random_system(7, n_mol=3)
    q = s["unwrapped"]
    n = q.shape[0]
    identity = np.arange(n, dtype=np.int64)
    for kernel, _, items, types, params in CASES:
        _, f, w = run_kernel(kernel, q, (False, False, False), identity, s[items], s[types],
                             params)
        outer = q.T @ f
        expected = np.array([outer[0, 0], outer[1, 1], outer[2, 2], outer[0, 1], outer[0, 2],
                             outer[1, 2]])
        tol = 1e-11 * np.abs(q).max() * np.abs(f).max()
        assert w[:3].sum() == pytest.approx(float(np.sum(q * f)), abs=tol)
        np.testing.assert_allclose(w, expected, rtol=0, atol=tol)
        # the tensor is symmetric (no net torque): xy = yx etc.
        np.testing.assert_allclose([outer[1, 0], outer[2, 0], outer[2, 1]], expected[3:],
                                   rtol=0, atol=tol)
        _, _, w_p = run_kernel(kernel, s["rows"], (True, True, True), s["row_of_tag"], s[items],
                               s[types], params)
        np.testing.assert_allclose(w_p, expected, rtol=0, atol=tol)


def test_energy_and_force_vanish_at_equilibrium():
    r0, th0 = 1.3, 1.9
    q = np.array([[r0, 0.0, 0.0], [0.0, 0.0, 0.0],
                  [r0 * math.cos(th0), r0 * math.sin(th0), 0.0]])
    e, f = bonded_energy_forces(q, [[0, 1], [1, 2]], [0, 0], [[10.0, r0]], [[0, 1, 2]], [0],
                                [[5.0, th0]])
    assert e == pytest.approx(0.0, abs=1e-28)
    np.testing.assert_allclose(f, 0.0, atol=1e-13)


def test_single_bond_by_hand_across_boundary():
    """r_ij = (0.3, 0.4, 0) through the x and y boundaries: r = 0.5, k = 2, r0 = 0.4."""
    k, r0 = 2.0, 0.4
    pos = np.array([[0.1, 0.3, 3.0], [4.8, 5.9, 3.0]])  # min image: (0.3, 0.4, 0)
    rows = np.array([1, 0], np.int64)  # tag 0 -> row 1, tag 1 -> row 0
    forces = np.zeros((2, 3))
    virial = np.zeros(6)
    e = harmonic_bonds(pos[::-1].copy(), BOX, np.array([True, True, True]), rows,
                       np.array([[0, 1]], np.int64), np.zeros(1, np.int64),
                       np.array([[k, r0]]), forces, virial)
    # r = 0.5, E = k/2 (0.1)^2 = 0.01, F_i = -k (r - r0) e = -0.2 (0.6, 0.8, 0)
    assert e == pytest.approx(0.01, rel=1e-12)
    f_i = np.array([-0.12, -0.16, 0.0])
    np.testing.assert_allclose(forces[1], f_i, atol=1e-14)  # tag 0 is row 1
    np.testing.assert_allclose(forces[0], -f_i, atol=1e-14)
    rij = np.array([0.3, 0.4, 0.0])
    np.testing.assert_allclose(virial, [rij[0] * f_i[0], rij[1] * f_i[1], 0.0, rij[0] * f_i[1],
                                        0.0, 0.0], atol=1e-14)
    np.testing.assert_allclose(virial, [-0.036, -0.064, 0.0, -0.048, 0.0, 0.0], atol=1e-14)


def test_single_angle_by_hand():
    """Right angle (r_ij = x, r_kj = 2y), theta0 = pi/3, k = 3: F_i = (0, k pi/6, 0)."""
    k, th0 = 3.0, math.pi / 3
    q = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 2.0, 0.0]])
    e, f = bonded_energy_forces(q, None, None, None, [[0, 1, 2]], [0], [[k, th0]])
    assert e == pytest.approx(0.5 * k * (math.pi / 6) ** 2, rel=1e-14)
    # dtheta/dq_i = -y / |r_ij|, dtheta/dq_k = -x / |r_kj|: forces close the angle
    np.testing.assert_allclose(f[0], [0.0, k * math.pi / 6, 0.0], atol=1e-14)
    np.testing.assert_allclose(f[2], [k * math.pi / 12, 0.0, 0.0], atol=1e-14)
    np.testing.assert_allclose(f[1], -(f[0] + f[2]), atol=1e-14)


def test_forces_and_virial_are_accumulated():
    s = random_system(8, n_mol=2)
    q = s["unwrapped"]
    identity = np.arange(q.shape[0], dtype=np.int64)
    per = np.zeros(3, np.bool_)
    f0 = np.random.default_rng(0).normal(size=q.shape)
    w0 = np.arange(6.0)
    f, w = f0.copy(), w0.copy()
    e = harmonic_bonds(q, BOX, per, identity, s["bonds"], s["bond_type"], BOND_PARAMS, f, w)
    e += harmonic_angles(q, BOX, per, identity, s["angles"], s["angle_type"], ANGLE_PARAMS, f, w)
    e_ref, f_ref = bonded_energy_forces(q, s["bonds"], s["bond_type"], BOND_PARAMS, s["angles"],
                                        s["angle_type"], ANGLE_PARAMS)
    assert e == pytest.approx(e_ref, rel=1e-14)
    np.testing.assert_allclose(f - f0, f_ref, atol=1e-12 * np.abs(f_ref).max())
    assert not np.allclose(w, w0)


def test_collinear_angle_is_finite():
    q = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 0.0], [-2.0, 0.0, 0.0]])
    # theta0 = pi: smooth minimum, zero energy and force
    e, f = bonded_energy_forces(q, None, None, None, [[0, 1, 2]], [0], [[4.0, math.pi]])
    assert e == pytest.approx(0.0, abs=1e-28)
    np.testing.assert_allclose(f, 0.0, atol=1e-12)
    # theta0 != pi: energy by formula, finite forces (sin theta clamped), no exception
    e, f = bonded_energy_forces(q, None, None, None, [[0, 1, 2]], [0], [[4.0, 2.0]])
    assert e == pytest.approx(2.0 * (math.pi - 2.0) ** 2, rel=1e-14)
    assert np.all(np.isfinite(f))
    # nearly collinear, theta0 = pi: force is the smooth k (theta - pi) / r limit
    eps = 1e-7
    q2 = np.array([[1.0, eps, 0.0], [0.0, 0.0, 0.0], [-1.0, 0.0, 0.0]])
    _, f2 = bonded_energy_forces(q2, None, None, None, [[0, 1, 2]], [0], [[4.0, math.pi]])
    # theta = pi - eps (to O(eps^3)); dtheta/dq_i,y = -1 => F_i,y = -k (theta - pi) (-1) = -k eps
    assert f2[0, 1] == pytest.approx(-4.0 * eps, rel=1e-6)


def test_degenerate_geometry_does_not_raise():
    q = np.zeros((3, 3))
    e, f = bonded_energy_forces(q, [[0, 1]], [0], [[2.0, 0.5]], [[0, 1, 2]], [0], [[1.0, 2.0]])
    assert e == pytest.approx(0.5 * 2.0 * 0.25)  # bond energy only; the angle is skipped
    np.testing.assert_array_equal(f, 0.0)


def test_convenience_rejects_bad_topology():
    q = np.zeros((3, 3)) + np.arange(3)[:, None]
    with pytest.raises(InputError, match="bonds"):
        bonded_energy_forces(q, [[0, 3]], [0], [[1.0, 1.0]])
    with pytest.raises(InputError, match="bond_type"):
        bonded_energy_forces(q, [[0, 1]], [1], [[1.0, 1.0]])
    with pytest.raises(InputError, match="angles"):
        bonded_energy_forces(q, None, None, None, [[0, 1]], [0], [[1.0, 1.0]])
    with pytest.raises(InputError, match="positions"):
        bonded_energy_forces(np.zeros((3, 2)), [[0, 1]], [0], [[1.0, 1.0]])
