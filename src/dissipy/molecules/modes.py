"""Normal modes of one isolated molecule (harmonic bonds and angles of :mod:`.bonded`).

Harmonic analysis about an energy minimum ``q0`` (Wilson, Decius & Cross, *Molecular
Vibrations*, McGraw-Hill 1955, chapters 2 and 4)::

    E(q0 + u) ~ E(q0) + u^T H u / 2,          H_{ab} = d^2 E / dq_a dq_b   [energy/length^2]
    mass-weighted:  Hm = M^-1/2 H M^-1/2,      M = diag(m_1, m_1, m_1, m_2, ...)
    Hm c_k = omega_k^2 c_k,                    omega_k [1/time] = sqrt(energy/mass)/length

The rigid motions (3 translations, 3 rotations, or 2 for a linear molecule) are removed *by
construction*: with ``D`` the orthonormal mass-weighted translation/rotation vectors (Eckart
conditions, WDC chapter 11), ``B`` an orthonormal basis of the complement of ``D``, the
vibrational frequencies are the square roots of the eigenvalues of ``B^T Hm B``
(``3n - n_rigid`` of them) and the mass-weighted eigenvectors are ``B U``; no small
eigenvalue is thresholded away. Linearity is detected from the principal moments of inertia
(``I_min <= LINEAR_TOLERANCE I_max``, ``1e-10``); a linear molecule has no rotation about its
axis.

State laws of the internal energy (``k_B = 1``): classically each harmonic mode holds
``T`` (kinetic ``T/2`` + potential ``T/2``) and each rotation ``T/2``, so the internal energy
(internal kinetic + intramolecular potential) of a classical flexible molecule has
``C_int = n_vibrational + rotational_dof / 2``; quantum mechanically each mode is a
Bose-Einstein oscillator of energy ``hbar omega_k`` (:class:`dissipy.statelaws.BoseEinsteinLaw`).
"""

from dataclasses import dataclass

import numpy as np
import scipy.linalg
import scipy.optimize

from ..errors import InputError
from ..statelaws import BoseEinsteinLaw
from .bonded import _energy_forces, _positions, _topology, harmonic_angles

#: relative threshold on I_min / I_max below which a molecule is linear
LINEAR_TOLERANCE = 1e-10
#: relative threshold on omega_k / max(omega) below which a mode counts as zero-frequency
ZERO_FREQUENCY_TOLERANCE = 1e-6


@dataclass(frozen=True)
class NormalModes:
    """Vibrational normal modes of one molecule.

    Attributes
    ----------
    frequencies : (n_vibrational,) ndarray
        Angular frequencies ``omega_k`` [1/time, i.e. sqrt(energy/mass)/length], ascending.
        A negative eigenvalue ``omega^2 < 0`` (not a minimum) is reported as ``-sqrt(|omega^2|)``.
    vectors : (3n, n_vibrational) ndarray
        Orthonormal mass-weighted eigenvectors (columns), orthogonal to the rigid motions;
        the Cartesian displacement of mode k is ``M^-1/2 vectors[:, k]``.
    n_rigid : int
        6, 5 for a linear molecule, 3 for a single atom.
    linear : bool
        Whether the molecule is linear (two or more atoms on a line).
    n_vibrational : int
        ``3n - n_rigid``.
    rotational_dof : int
        3 (nonlinear), 2 (linear), 0 (single atom).
    eigenvalues : (n_vibrational,) ndarray
        ``omega_k^2`` [energy/(mass length^2)].
    """

    frequencies: np.ndarray
    vectors: np.ndarray
    n_rigid: int
    linear: bool
    n_vibrational: int
    rotational_dof: int
    eigenvalues: np.ndarray


# ---------------------------------------------------------------------------- helpers
def _masses(masses, n):
    m = np.array(masses, dtype=float).reshape(-1)
    if m.shape[0] != n or not np.all(np.isfinite(m)) or not np.all(m > 0.0):
        raise InputError(f"masses: expected {n} finite positive values, got {m.tolist()!r}")
    return m


def _force_scale(pos, b, bt, bp, a, at, ap):
    """A characteristic force [energy/length] for the convergence tests of the minimiser."""
    if b.shape[0]:
        lengths = np.linalg.norm(pos[b[:, 0]] - pos[b[:, 1]], axis=1)
        ell = max(float(np.mean(lengths)), float(np.mean(np.abs(bp[bt, 1]))))
    elif pos.shape[0] > 1:
        ell = float(np.mean(np.linalg.norm(pos - pos.mean(axis=0), axis=1)))
    else:
        ell = 1.0
    if not ell > 0.0:
        ell = 1.0
    scale = 0.0
    if b.shape[0]:
        scale = max(scale, float(np.max(np.abs(bp[bt, 0]))) * ell)
    if a.shape[0]:
        scale = max(scale, float(np.max(np.abs(ap[at, 0]))) / ell)
    return scale if scale > 0.0 else 1.0


def _center_of_mass(pos, m):
    return (m[:, None] * pos).sum(axis=0) / m.sum()


def minimize_molecule(positions, masses, bonds, bond_type, bond_params, angles=None,
                      angle_type=None, angle_params=None, max_newton=20):
    """Positions of the molecule at a minimum of its bonded energy.

    BFGS (``scipy.optimize.minimize``, analytic gradient) from ``positions``, then Newton
    steps ``u = -H^+ g`` (pseudo-inverse of :func:`molecule_hessian`, which ignores the
    rigid-motion null space) to polish the result to round-off. The centre of mass
    (``masses``) of the input is kept.

    Parameters
    ----------
    positions : (n, 3) array_like
        Starting positions [length].
    masses : (n,) array_like
        Masses [mass] (only the centre of mass is used).
    bonds, bond_type, bond_params, angles, angle_type, angle_params
        As in :func:`dissipy.molecules.bonded.bonded_energy_forces`.
    max_newton : int
        Largest number of Newton polishing steps.

    Returns
    -------
    positions : (n, 3) ndarray
        The minimum [length].
    max_force : float
        Residual ``max_a |F_a|`` there [energy/length].
    """
    pos0 = _positions(positions)
    n = pos0.shape[0]
    m = _masses(masses, n)
    b, bt, bp = _topology(n, bonds, bond_type, bond_params, 2, "bond")
    a, at, ap = _topology(n, angles, angle_type, angle_params, 3, "angle")
    com = _center_of_mass(pos0, m)

    def fun(x):
        e, f = _energy_forces(x.reshape(n, 3), b, bt, bp, a, at, ap)
        return e, -f.reshape(-1)

    def fmax(x):
        return float(np.max(np.linalg.norm(fun(x)[1].reshape(n, 3), axis=1)))

    scale = _force_scale(pos0, b, bt, bp, a, at, ap)
    x = pos0.reshape(-1).copy()
    if b.shape[0] or a.shape[0]:
        res = scipy.optimize.minimize(fun, x, jac=True, method="BFGS",
                                      options={"gtol": 1e-10 * scale, "maxiter": 10000})
        if np.all(np.isfinite(res.x)) and res.fun <= fun(x)[0]:
            x = res.x
        best = fmax(x)
        for _ in range(max_newton):
            if best <= 1e-14 * scale:
                break
            h = _hessian(x.reshape(n, 3), b, bt, bp, a, at, ap, 1e-5 * _length(x, n))
            g = fun(x)[1]
            step = -np.linalg.lstsq(h, g, rcond=1e-10)[0]
            trial = x + step
            f_trial = fmax(trial)
            if not f_trial < best:
                break
            x, best = trial, f_trial
    else:
        best = 0.0
    pos = x.reshape(n, 3)
    pos = pos - _center_of_mass(pos, m) + com
    return pos, fmax(pos.reshape(-1))


def _length(x, n):
    p = x.reshape(n, 3)
    size = float(np.max(np.abs(p - p.mean(axis=0)))) if n > 1 else 0.0
    return size if size > 0.0 else 1.0


def _bond_hessian(pos, b, bt, bp, h):
    """Analytic: block ``k [(1 - r0/r) I + (r0/r) e e^T]`` on (i,i), (j,j), minus on (i,j)."""
    for (i, j), t in zip(b, bt):
        k, r0 = bp[t]
        d = pos[i] - pos[j]
        r = float(np.linalg.norm(d))
        if r == 0.0:
            continue
        e = d / r
        blk = k * ((1.0 - r0 / r) * np.eye(3) + (r0 / r) * np.outer(e, e))
        h[3 * i:3 * i + 3, 3 * i:3 * i + 3] += blk
        h[3 * j:3 * j + 3, 3 * j:3 * j + 3] += blk
        h[3 * i:3 * i + 3, 3 * j:3 * j + 3] -= blk
        h[3 * j:3 * j + 3, 3 * i:3 * i + 3] -= blk


def _angle_forces(pos, a, at, ap):
    n = pos.shape[0]
    f = np.zeros((n, 3))
    harmonic_angles(np.ascontiguousarray(pos), np.ones(3), np.zeros(3, np.bool_),
                    np.arange(n, dtype=np.int64), a, at, ap, f, np.zeros(6))
    return f


def _hessian(pos, b, bt, bp, a, at, ap, step):
    n = pos.shape[0]
    h = np.zeros((3 * n, 3 * n))
    _bond_hessian(pos, b, bt, bp, h)
    if a.shape[0]:
        atoms = np.unique(a)
        for atom in atoms:
            for d in range(3):
                p = pos.copy()
                p[atom, d] += step
                fp = _angle_forces(p, a, at, ap)
                p[atom, d] -= 2.0 * step
                fm = _angle_forces(p, a, at, ap)
                # H[:, c] = dg/dq_c = -(F(q + h) - F(q - h)) / 2h
                h[:, 3 * atom + d] -= (fp - fm).reshape(-1) / (2.0 * step)
    return 0.5 * (h + h.T)


def molecule_hessian(positions, bonds, bond_type, bond_params, angles=None, angle_type=None,
                     angle_params=None, step=1e-5):
    """Cartesian Hessian ``d^2 E / dq_a dq_b`` [energy/length^2] of one isolated molecule.

    The bond part is analytic, ``k [(1 - r0/r) I + (r0/r) e e^T]`` per bond; the angle part is
    central differences of the analytic angle forces,
    ``H[:, c] = -(F(q + step e_c) - F(q - step e_c)) / (2 step)`` (error ``O(step^2)``);
    the result is symmetrised.

    Parameters
    ----------
    positions : (n, 3) array_like
        [length].
    bonds, bond_type, bond_params, angles, angle_type, angle_params
        As in :func:`dissipy.molecules.bonded.bonded_energy_forces`.
    step : float
        Finite-difference displacement [length] (absolute).

    Returns
    -------
    (3n, 3n) ndarray
        Symmetric; rows/columns ordered ``(x_0, y_0, z_0, x_1, ...)``.
    """
    pos = _positions(positions)
    n = pos.shape[0]
    b, bt, bp = _topology(n, bonds, bond_type, bond_params, 2, "bond")
    a, at, ap = _topology(n, angles, angle_type, angle_params, 3, "angle")
    if not (np.isfinite(step) and step > 0.0):
        raise InputError(f"molecule_hessian: step = {step!r}: must be a finite length > 0")
    return _hessian(pos, b, bt, bp, a, at, ap, float(step))


def _rigid_basis(pos, m):
    """``(D (3n, n_rigid) orthonormal, linear, rotational_dof)`` in mass-weighted coordinates."""
    n = pos.shape[0]
    sq = np.sqrt(m)
    vecs = []
    for d in range(3):
        t = np.zeros((n, 3))
        t[:, d] = sq
        vecs.append(t.reshape(-1))
    if n == 1:
        return np.linalg.qr(np.array(vecs).T)[0], False, 0
    rel = pos - _center_of_mass(pos, m)
    inertia = (m * (rel * rel).sum(axis=1)).sum() * np.eye(3) \
        - np.einsum("a,ai,aj->ij", m, rel, rel)
    moments, axes = np.linalg.eigh(inertia)  # ascending
    linear = bool(moments[0] <= LINEAR_TOLERANCE * moments[-1])
    for k in range(1 if linear else 0, 3):
        w = axes[:, k]
        vecs.append((sq[:, None] * np.cross(w, rel)).reshape(-1))
    dmat = np.array(vecs).T
    dmat = dmat / np.linalg.norm(dmat, axis=0)
    q, _ = np.linalg.qr(dmat)
    return q, linear, 2 if linear else 3


def normal_modes(positions, masses, hessian):
    """Vibrational normal modes with the rigid motions projected out exactly (Eckart).

    Parameters
    ----------
    positions : (n, 3) array_like
        Equilibrium positions [length] (defines the rotations and linearity).
    masses : (n,) array_like
        [mass].
    hessian : (3n, 3n) array_like
        Cartesian Hessian [energy/length^2] (:func:`molecule_hessian`).

    Returns
    -------
    NormalModes
        ``omega_k = sqrt(eig(B^T M^-1/2 H M^-1/2 B))``, ascending, with ``B`` an orthonormal
        basis of the complement of the mass-weighted translations and rotations (the module
        docstring; WDC chapters 2 and 11).
    """
    pos = _positions(positions)
    n = pos.shape[0]
    m = _masses(masses, n)
    h = np.asarray(hessian, dtype=float)
    if h.shape != (3 * n, 3 * n) or not np.all(np.isfinite(h)):
        raise InputError(f"hessian: expected a finite ({3 * n}, {3 * n}) array, got shape "
                         f"{h.shape}")
    h = 0.5 * (h + h.T)
    d, linear, rot = _rigid_basis(pos, m)
    n_rigid = d.shape[1]
    full, _ = np.linalg.qr(d, mode="complete")
    basis = full[:, n_rigid:]
    inv_sq = 1.0 / np.sqrt(np.repeat(m, 3))
    hm = inv_sq[:, None] * h * inv_sq[None, :]
    if basis.shape[1]:
        lam, u = scipy.linalg.eigh(basis.T @ hm @ basis)
        vectors = basis @ u
    else:
        lam, vectors = np.zeros(0), np.zeros((3 * n, 0))
    omega = np.sign(lam) * np.sqrt(np.abs(lam))
    return NormalModes(frequencies=omega, vectors=vectors, n_rigid=int(n_rigid), linear=linear,
                       n_vibrational=int(basis.shape[1]), rotational_dof=int(rot),
                       eigenvalues=lam)


def modes_of_molecule(positions, masses, bonds, bond_type, bond_params, angles=None,
                      angle_type=None, angle_params=None, minimize=True, step=1e-5):
    """:func:`minimize_molecule` (if ``minimize``), :func:`molecule_hessian`, :func:`normal_modes`.

    Returns
    -------
    NormalModes
    """
    pos = _positions(positions)
    if minimize:
        pos, _ = minimize_molecule(pos, masses, bonds, bond_type, bond_params, angles,
                                   angle_type, angle_params)
    h = molecule_hessian(pos, bonds, bond_type, bond_params, angles, angle_type, angle_params,
                         step=step)
    return normal_modes(pos, masses, h)


# ------------------------------------------------------------------------- state laws
def _check_vibrational(modes, what, rel_tol=ZERO_FREQUENCY_TOLERANCE):
    if not isinstance(modes, NormalModes):
        raise InputError(f"{what}: expected a NormalModes (from normal_modes), got "
                         f"{type(modes).__name__}")
    w = np.asarray(modes.frequencies, dtype=float)
    if w.size == 0:
        raise InputError(f"{what}: the molecule has no vibrational modes (n_vibrational = 0); "
                         "its internal energy has no harmonic part")
    top = float(np.max(np.abs(w)))
    bad = np.flatnonzero(~(w > rel_tol * top)) if top > 0.0 else np.arange(w.size)
    if bad.size:
        raise InputError(
            f"{what}: vibrational mode(s) {bad.tolist()} have zero (or imaginary) frequency "
            f"omega = {w[bad].tolist()} (|omega| <= {rel_tol:g} max omega = {top!r}): no "
            "restoring force along them (e.g. a linear molecule without an angle term, or a "
            "geometry that is not a minimum); add the missing bonded terms or minimise first")
    return w


def bose_einstein_law(modes, hbar, rotational_dof=None, temperature_range=None):
    """:class:`~dissipy.statelaws.BoseEinsteinLaw` of the molecule's internal energy.

    Parameters
    ----------
    modes : NormalModes
    hbar : float
        Reduced Planck constant in simulation units [energy time], so that the mode energies
        ``E_k = hbar omega_k`` are [energy].
    rotational_dof : float, optional
        Overrides ``modes.rotational_dof`` (classical rotations, ``C_v += r/2``).
    temperature_range : (float, float), optional
        Passed to :class:`~dissipy.statelaws.BoseEinsteinLaw`.

    Raises
    ------
    InputError
        If a vibrational mode has zero (or imaginary) frequency, naming the modes.
    """
    w = _check_vibrational(modes, "bose_einstein_law")
    hb = _positive(hbar, "bose_einstein_law: hbar")
    rot = modes.rotational_dof if rotational_dof is None else rotational_dof
    return BoseEinsteinLaw(hb * w, rotational_dof=rot, temperature_range=temperature_range)


def _positive(x, what):
    try:
        v = float(x)
    except (TypeError, ValueError):
        raise InputError(f"{what} = {x!r}: expected a real number") from None
    if not (np.isfinite(v) and v > 0.0):
        raise InputError(f"{what} = {x!r}: must be a finite number > 0")
    return v


def classical_heat_capacity(modes):
    """``C_int = n_vibrational + rotational_dof / 2`` [k_B].

    The heat capacity of the internal energy (internal kinetic + intramolecular potential
    energy, centre-of-mass translation excluded) that a classical engine samples: each
    harmonic mode contributes ``k_B`` (equipartition of its kinetic and potential energy),
    each classical rotation ``k_B / 2``. Equivalently ``(3n - 3)/2 + n_vibrational/2``.

    Raises
    ------
    InputError
        If a vibrational mode has zero frequency (no restoring force: it would hold only
        its kinetic ``k_B/2``, and the harmonic count is wrong).
    """
    _check_vibrational(modes, "classical_heat_capacity")
    return float(modes.n_vibrational + 0.5 * modes.rotational_dof)


def classical_energy(modes, temperature):
    """``C_int T`` [energy] (``k_B = 1``; energy measured from the minimum, at rest)."""
    return classical_heat_capacity(modes) * np.asarray(temperature, dtype=float)


def quantum_energy(modes, hbar, temperature):
    """``sum_k E_k / (exp(E_k / T) - 1) + (rotational_dof / 2) T`` [energy], ``E_k = hbar omega_k``.

    Bose-Einstein mode energies without the zero-point energy ``sum_k E_k / 2`` (as
    :class:`~dissipy.statelaws.BoseEinsteinLaw`), plus classical rotations; at high T it
    approaches ``classical_energy - sum_k E_k / 2``.
    """
    w = _check_vibrational(modes, "quantum_energy")
    hb = _positive(hbar, "quantum_energy: hbar")
    t = np.asarray(temperature, dtype=float)
    if not np.all(t > 0.0):
        raise InputError(f"quantum_energy: temperature must be > 0, got {t.tolist()!r}")
    e = hb * w
    with np.errstate(over="ignore"):
        modes_e = (e / np.expm1(e / t.reshape(-1, 1))).sum(axis=1)
    return (modes_e + 0.5 * modes.rotational_dof * t.reshape(-1)).reshape(t.shape)
