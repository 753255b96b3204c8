"""Intramolecular forces: harmonic bonds and harmonic angles (numba kernels + NumPy references).

Energies (``k_B = 1``; simulation units)::

    bond  (i, j):     E = k/2 (r - r0)^2,          r = |r_ij|,  r_ij = q_i - q_j
    angle (i, j, k):  E = k/2 (theta - theta0)^2,  cos theta = r_ij . r_kj / (|r_ij| |r_kj|)

with ``j`` the central atom of an angle, ``theta`` and ``theta0`` in radians. Units: bond ``k``
[energy/length^2], ``r0`` [length]; angle ``k`` [energy/rad^2], ``theta0`` [rad].

.. note::
   LAMMPS ``bond_style harmonic`` and ``angle_style harmonic`` write ``E = K (r - r0)^2`` and
   ``E = K (theta - theta0)^2`` *without* the factor 1/2 (and take ``theta0`` in degrees), so
   ``K_lammps = k / 2``.

Forces (``F_a = -dE/dq_a``)::

    bond:   F_i = -k (r - r0) r_ij / r,   F_j = -F_i
    angle:  F_i = a (r_kj / (|r_ij| |r_kj|) - cos theta r_ij / |r_ij|^2)
            F_k = a (r_ij / (|r_ij| |r_kj|) - cos theta r_kj / |r_kj|^2)
            F_j = -(F_i + F_k),          a = k (theta - theta0) / sin theta

(from ``d theta = -d cos theta / sin theta``; Allen & Tildesley, *Computer Simulation of
Liquids*, 2nd ed., Oxford 2017, appendix C on the calculation of forces; the same expressions
as LAMMPS ``angle_harmonic``). ``theta`` is evaluated as
``atan2(|r_ij x r_kj|, r_ij . r_kj)``, accurate near 0 and pi where ``acos`` is not. Near a
collinear angle ``sin theta`` is clamped to ``>= 1e-8`` in the force prefactor (LAMMPS
clamps it to ``>= 0.001``, a larger value): the gradient of ``theta`` is undefined at
``sin theta = 0`` (the force there is set by the clamp, is finite and, for ``theta0 = pi``
where the energy is smooth, tends to the exact zero).

Degenerate geometry: a bond of length 0 contributes its energy ``k r0^2 / 2`` and no force (the
direction is undefined); an angle with a zero-length arm contributes neither energy nor force.
The kernels never raise; the caller validates tags and type indices in Python (the
convenience :func:`bonded_energy_forces` does).

Conventions (all of dissipy): ``r_ij = q_i - q_j`` with the minimum image on periodic axes
(:func:`dissipy.state.geometry.min_image`, valid for ``|q_i - q_j| < 1.5 L``); the virial
accumulates ``sum r_ij (x) F_ij`` stored as ``(xx, yy, zz, xy, xz, yz)``, for an angle
``r_ij (x) F_i + r_kj (x) F_k`` (which equals ``sum_a q_a (x) F_a`` over the unwrapped
positions of the three atoms, since ``F_i + F_j + F_k = 0``). Bonds and angles list particle
*tags* (global ids), not rows, because rows are permuted by the neighbour-list sort;
``row_of_tag[tag]`` is the current row of a tag. Forces and virial are *accumulated* (``+=``).
"""

import math

import numba as nb
import numpy as np

from ..errors import InputError
from ..state.geometry import box_scalars, min_image

#: lower clamp of sin(theta) in the angle-force prefactor (LAMMPS uses 0.001)
SIN_CLAMP = 1e-8


# ------------------------------------------------------------------------------- kernels
@nb.njit(cache=True)
def harmonic_bonds(pos, L, periodic, row_of_tag, bonds, bond_type, bond_params, forces, virial):
    """Accumulate harmonic bond forces and virial; return the bond energy.

    Parameters
    ----------
    pos : (N, 3) float64
        Positions [length].
    L : (3,) float64
        Box lengths [length].
    periodic : (3,) bool
        Periodic axes (minimum image applied there).
    row_of_tag : (ntag,) int64
        Current row of each tag.
    bonds : (M, 2) int64
        Tags ``(i, j)`` of each bond.
    bond_type : (M,) int64
        Row of ``bond_params`` of each bond.
    bond_params : (nbt, 2) float64
        ``[k, r0]`` per bond type (``k`` [energy/length^2], ``r0`` [length]).
    forces : (N, 3) float64
        Accumulated (``+=``) forces [energy/length].
    virial : (6,) float64
        Accumulated ``sum r_ij (x) F_ij`` as ``(xx, yy, zz, xy, xz, yz)`` [energy].

    Returns
    -------
    float
        ``sum k/2 (r - r0)^2`` [energy].
    """
    lx, ly, lz, hx, hy, hz = box_scalars(L, periodic)
    energy = 0.0
    for m in range(bonds.shape[0]):
        i = row_of_tag[bonds[m, 0]]
        j = row_of_tag[bonds[m, 1]]
        t = bond_type[m]
        k = bond_params[t, 0]
        r0 = bond_params[t, 1]
        dx = min_image(pos[i, 0] - pos[j, 0], lx, hx)
        dy = min_image(pos[i, 1] - pos[j, 1], ly, hy)
        dz = min_image(pos[i, 2] - pos[j, 2], lz, hz)
        r = math.sqrt(dx * dx + dy * dy + dz * dz)
        dr = r - r0
        energy += 0.5 * k * dr * dr
        if r > 0.0:
            f = -k * dr / r
            fx = f * dx
            fy = f * dy
            fz = f * dz
            forces[i, 0] += fx
            forces[i, 1] += fy
            forces[i, 2] += fz
            forces[j, 0] -= fx
            forces[j, 1] -= fy
            forces[j, 2] -= fz
            virial[0] += dx * fx
            virial[1] += dy * fy
            virial[2] += dz * fz
            virial[3] += dx * fy
            virial[4] += dx * fz
            virial[5] += dy * fz
    return energy


@nb.njit(cache=True)
def harmonic_angles(pos, L, periodic, row_of_tag, angles, angle_type, angle_params, forces,
                    virial):
    """Accumulate harmonic angle forces and virial; return the angle energy.

    Parameters
    ----------
    pos, L, periodic, row_of_tag, forces, virial
        As in :func:`harmonic_bonds`.
    angles : (M, 3) int64
        Tags ``(i, j, k)`` of each angle, ``j`` the central atom.
    angle_type : (M,) int64
        Row of ``angle_params`` of each angle.
    angle_params : (nat, 2) float64
        ``[k, theta0]`` per angle type (``k`` [energy/rad^2], ``theta0`` [rad]).

    Returns
    -------
    float
        ``sum k/2 (theta - theta0)^2`` [energy].

    Notes
    -----
    ``sin theta`` is clamped to ``>= SIN_CLAMP = 1e-8`` in the force prefactor (module
    docstring); an angle with a zero-length arm is skipped.
    """
    lx, ly, lz, hx, hy, hz = box_scalars(L, periodic)
    energy = 0.0
    for m in range(angles.shape[0]):
        i = row_of_tag[angles[m, 0]]
        j = row_of_tag[angles[m, 1]]
        kk = row_of_tag[angles[m, 2]]
        t = angle_type[m]
        kth = angle_params[t, 0]
        th0 = angle_params[t, 1]
        x1 = min_image(pos[i, 0] - pos[j, 0], lx, hx)
        y1 = min_image(pos[i, 1] - pos[j, 1], ly, hy)
        z1 = min_image(pos[i, 2] - pos[j, 2], lz, hz)
        x2 = min_image(pos[kk, 0] - pos[j, 0], lx, hx)
        y2 = min_image(pos[kk, 1] - pos[j, 1], ly, hy)
        z2 = min_image(pos[kk, 2] - pos[j, 2], lz, hz)
        rsq1 = x1 * x1 + y1 * y1 + z1 * z1
        rsq2 = x2 * x2 + y2 * y2 + z2 * z2
        if not (rsq1 > 0.0 and rsq2 > 0.0):
            continue
        r1 = math.sqrt(rsq1)
        r2 = math.sqrt(rsq2)
        dot = x1 * x2 + y1 * y2 + z1 * z2
        cx = y1 * z2 - z1 * y2
        cy = z1 * x2 - x1 * z2
        cz = x1 * y2 - y1 * x2
        cross = math.sqrt(cx * cx + cy * cy + cz * cz)
        theta = math.atan2(cross, dot)
        r12 = r1 * r2
        c = dot / r12
        s = cross / r12
        s = max(s, SIN_CLAMP)
        dth = theta - th0
        energy += 0.5 * kth * dth * dth
        a = kth * dth / s
        a11 = -a * c / rsq1
        a12 = a / r12
        a22 = -a * c / rsq2
        f1x = a11 * x1 + a12 * x2
        f1y = a11 * y1 + a12 * y2
        f1z = a11 * z1 + a12 * z2
        f3x = a22 * x2 + a12 * x1
        f3y = a22 * y2 + a12 * y1
        f3z = a22 * z2 + a12 * z1
        forces[i, 0] += f1x
        forces[i, 1] += f1y
        forces[i, 2] += f1z
        forces[kk, 0] += f3x
        forces[kk, 1] += f3y
        forces[kk, 2] += f3z
        forces[j, 0] -= f1x + f3x
        forces[j, 1] -= f1y + f3y
        forces[j, 2] -= f1z + f3z
        virial[0] += x1 * f1x + x2 * f3x
        virial[1] += y1 * f1y + y2 * f3y
        virial[2] += z1 * f1z + z2 * f3z
        virial[3] += x1 * f1y + x2 * f3y
        virial[4] += x1 * f1z + x2 * f3z
        virial[5] += y1 * f1z + y2 * f3z
    return energy


# ------------------------------------------------------------------- NumPy references
def _reference_min_image(d, L, periodic):
    """``d - L round(d / L)`` on periodic axes (any ``|d|``)."""
    d = np.array(d, dtype=float)
    L = np.asarray(L, dtype=float)
    per = np.asarray(periodic, dtype=bool)
    d[per] -= L[per] * np.round(d[per] / L[per])
    return d


def _virial6(outer):
    return np.array([outer[0, 0], outer[1, 1], outer[2, 2], outer[0, 1], outer[0, 2],
                     outer[1, 2]])


def harmonic_bonds_reference(pos, L, periodic, row_of_tag, bonds, bond_type, bond_params,
                             forces=None, virial=None):
    """Slow NumPy reference of :func:`harmonic_bonds`.

    Returns ``(energy, forces_added (N, 3), virial (6,))``; ``forces`` and ``virial`` are
    accepted for signature compatibility and left untouched.
    """
    pos = np.asarray(pos, dtype=float)
    f_out = np.zeros_like(pos)
    w = np.zeros((3, 3))
    energy = 0.0
    for (ti, tj), t in zip(np.asarray(bonds).reshape(-1, 2), np.asarray(bond_type).reshape(-1)):
        i, j = int(row_of_tag[ti]), int(row_of_tag[tj])
        k, r0 = (float(x) for x in bond_params[t])
        rij = _reference_min_image(pos[i] - pos[j], L, periodic)
        r = float(np.linalg.norm(rij))
        energy += 0.5 * k * (r - r0) ** 2
        if r == 0.0:
            continue
        # dE/dq_i = k (r - r0) dr/dq_i,  dr/dq_i = r_ij / r
        f_i = -k * (r - r0) * rij / r
        f_out[i] += f_i
        f_out[j] -= f_i
        w += np.outer(rij, f_i)
    return energy, f_out, _virial6(w)


def harmonic_angles_reference(pos, L, periodic, row_of_tag, angles, angle_type, angle_params,
                              forces=None, virial=None):
    """Slow NumPy reference of :func:`harmonic_angles`.

    ``theta = arccos(e1 . e2)``; the gradient is written in the form
    ``d theta / d q_i = (e1 x n) / |r_ij|``, ``d theta / d q_k = (n x e2) / |r_kj|`` with
    ``n = (r_ij x r_kj) / |r_ij x r_kj|`` (Blondel & Karplus, J. Comput. Chem. 17, 1132
    (1996)), independent of the kernel's ``d cos theta / sin theta`` form; valid away from
    collinear angles. Returns ``(energy, forces_added (N, 3), virial (6,))``.
    """
    pos = np.asarray(pos, dtype=float)
    f_out = np.zeros_like(pos)
    w = np.zeros((3, 3))
    energy = 0.0
    for (ti, tj, tk), t in zip(np.asarray(angles).reshape(-1, 3),
                               np.asarray(angle_type).reshape(-1)):
        i, j, kk = int(row_of_tag[ti]), int(row_of_tag[tj]), int(row_of_tag[tk])
        kth, th0 = (float(x) for x in angle_params[t])
        r1 = _reference_min_image(pos[i] - pos[j], L, periodic)
        r2 = _reference_min_image(pos[kk] - pos[j], L, periodic)
        n1, n2 = np.linalg.norm(r1), np.linalg.norm(r2)
        e1, e2 = r1 / n1, r2 / n2
        theta = float(np.arccos(np.clip(e1 @ e2, -1.0, 1.0)))
        energy += 0.5 * kth * (theta - th0) ** 2
        n = np.cross(r1, r2)
        n /= np.linalg.norm(n)
        dth_i = np.cross(e1, n) / n1
        dth_k = np.cross(n, e2) / n2
        f_i = -kth * (theta - th0) * dth_i
        f_k = -kth * (theta - th0) * dth_k
        f_out[i] += f_i
        f_out[kk] += f_k
        f_out[j] -= f_i + f_k
        w += np.outer(r1, f_i) + np.outer(r2, f_k)
    return energy, f_out, _virial6(w)


# ----------------------------------------------------------------- Python convenience
def _topology(n, items, types, params, width, what):
    """Validated ``(items (M, width) int64, types (M,) int64, params (nt, 2) float64)``."""
    if items is None:
        items = np.zeros((0, width), np.int64)
    items = np.asarray(items)
    if items.size == 0:
        items = np.zeros((0, width), np.int64)
    if items.ndim != 2 or items.shape[1] != width or not np.issubdtype(items.dtype, np.integer):
        raise InputError(f"{what}s: expected an integer array of shape (M, {width}), got "
                         f"shape {items.shape} dtype {items.dtype}")
    m = items.shape[0]
    if m and (items.min() < 0 or items.max() >= n):
        raise InputError(f"{what}s: atom indices must lie in [0, {n}), got "
                         f"[{int(items.min())}, {int(items.max())}]")
    if m and np.any([len(set(row)) < width for row in items.tolist()]):
        raise InputError(f"{what}s: an entry repeats an atom ({items.tolist()})")
    if types is None:
        types = np.zeros(m, np.int64)
    types = np.asarray(types).reshape(-1)
    if types.size == 0:
        types = np.zeros(0, np.int64)
    if types.shape[0] != m or not np.issubdtype(types.dtype, np.integer):
        raise InputError(f"{what}_type: expected {m} integers, got {types.tolist()!r}")
    if params is None:
        params = np.zeros((0, 2))
    params = np.asarray(params, dtype=float)
    if params.size == 0:
        params = np.zeros((0, 2))
    if params.ndim == 1 and params.shape[0] == 2:
        params = params.reshape(1, 2)
    if params.ndim != 2 or params.shape[1] != 2 or not np.all(np.isfinite(params)):
        second = "r0" if width == 2 else "theta0"
        raise InputError(f"{what}_params: expected finite rows [k, {second}], got "
                         f"{params.tolist()!r}")
    if m and (types.min() < 0 or types.max() >= params.shape[0]):
        raise InputError(f"{what}_type: indices must lie in [0, {params.shape[0]}) (rows of "
                         f"{what}_params), got {types.tolist()!r}")
    return (np.ascontiguousarray(items, dtype=np.int64), np.ascontiguousarray(types, np.int64),
            np.ascontiguousarray(params))


def _positions(positions):
    pos = np.array(positions, dtype=float)
    if pos.ndim != 2 or pos.shape[1] != 3 or pos.shape[0] < 1 or not np.all(np.isfinite(pos)):
        raise InputError(f"positions: expected a finite array of shape (n, 3), got shape "
                         f"{pos.shape}")
    return pos


def bonded_energy_forces(positions, bonds, bond_type, bond_params, angles=None, angle_type=None,
                         angle_params=None):
    """Energy and forces of one isolated (non-periodic) molecule.

    Parameters
    ----------
    positions : (n, 3) array_like
        Atom positions [length]; tags are the row indices ``0 .. n-1``.
    bonds, bond_type, bond_params
        ``(M, 2)`` atom indices, ``(M,)`` type indices (None: all 0), ``(nbt, 2)`` rows
        ``[k, r0]``; see :func:`harmonic_bonds`. ``bonds`` may be None or empty.
    angles, angle_type, angle_params
        ``(M, 3)`` atom indices ``(i, j, k)`` (``j`` central), types, rows ``[k, theta0]``
        (radians); may be None.

    Returns
    -------
    energy : float
        [energy].
    forces : (n, 3) ndarray
        ``-dE/dq`` [energy/length].
    """
    pos = _positions(positions)
    n = pos.shape[0]
    b, bt, bp = _topology(n, bonds, bond_type, bond_params, 2, "bond")
    a, at, ap = _topology(n, angles, angle_type, angle_params, 3, "angle")
    return _energy_forces(pos, b, bt, bp, a, at, ap)


def _energy_forces(pos, b, bt, bp, a, at, ap):
    """Unchecked :func:`bonded_energy_forces` on validated arrays."""
    n = pos.shape[0]
    box = np.ones(3)
    periodic = np.zeros(3, dtype=np.bool_)
    rows = np.arange(n, dtype=np.int64)
    forces = np.zeros((n, 3))
    virial = np.zeros(6)
    pos = np.ascontiguousarray(pos, dtype=float)
    e = 0.0
    if b.shape[0]:
        e += harmonic_bonds(pos, box, periodic, rows, b, bt, bp, forces, virial)
    if a.shape[0]:
        e += harmonic_angles(pos, box, periodic, rows, a, at, ap, forces, virial)
    return float(e), forces
