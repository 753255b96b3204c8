"""Intramolecular forces: bonds and angles of several styles (numba kernels + NumPy references).

Energies (``k_B = 1``; simulation units; ``r = |r_ij|``, ``r_ij = q_i - q_j``)::

    bond  "harmonic" (i, j):   E = k/2 (r - r0)^2
    bond  "fene"     (i, j):   E = -k R0^2/2 ln(1 - (r/R0)^2)
                                   + 4 eps [(sigma/r)^12 - (sigma/r)^6] + eps   (r < 2^(1/6) sigma)
    angle "harmonic" (i, j, k): E = k/2 (theta - theta0)^2
    angle "cosine"   (i, j, k): E = k (1 + cos theta)
                               cos theta = r_ij . r_kj / (|r_ij| |r_kj|)

with ``j`` the central atom of an angle, ``theta`` and ``theta0`` in radians. Units: harmonic
bond ``k`` [energy/length^2], ``r0`` [length]; FENE ``k`` [energy/length^2], ``R0`` (``r_max``)
[length], ``eps`` [energy], ``sigma`` [length] (the WCA term only when ``eps > 0``); harmonic
angle ``k`` [energy/rad^2], ``theta0`` [rad]; cosine angle ``k`` [energy].

FENE is the finitely extensible non-linear elastic spring of Kremer & Grest, J. Chem. Phys.
92, 5057 (1990), as LAMMPS ``bond_style fene`` (same ``K``, ``R0``, ``epsilon``, ``sigma``);
the cosine angle is LAMMPS ``angle_style cosine`` (same ``K``), minimum at 180 degrees (the
usual semi-flexible DPD chain stiffness). A FENE bond with ``r >= R0`` has no finite energy:
the kernel leaves its FENE part out, counts it in ``status`` (:data:`ST_BAD`, ...) and goes
on; the caller turns the count into a :class:`~dissipy.SimulationError`
(:func:`bond_status_error`). LAMMPS warns and clamps instead.

The style of each bond (angle) *type* is an index (:data:`BOND_HARMONIC`, :data:`BOND_FENE`;
:data:`ANGLE_HARMONIC`, :data:`ANGLE_COSINE`) with a dense row of coefficients
(:data:`NBOND_COEFFS`, :data:`NANGLE_COEFFS` columns): harmonic bond ``[k, r0, 0, 0]``, FENE
``[k, R0, eps, sigma]``; harmonic angle ``[k, theta0]``, cosine ``[k, 0]``. The styles are
declared (names, parameters, units) in :data:`dissipy.molecules.topology.BOND_STYLES` and
:data:`~dissipy.molecules.topology.ANGLE_STYLES`; :func:`bond_term` and :func:`angle_term`
are the one dispatch on the index.

.. note::
   LAMMPS ``bond_style harmonic`` and ``angle_style harmonic`` write ``E = K (r - r0)^2`` and
   ``E = K (theta - theta0)^2`` *without* the factor 1/2 (and take ``theta0`` in degrees), so
   ``K_lammps = k / 2``. FENE and cosine use LAMMPS's ``K`` as is.

Forces (``F_a = -dE/dq_a``)::

    bond:   F_i = g r_ij,  F_j = -F_i,   g = -(dE/dr) / r
            harmonic g = -k (r - r0) / r;  FENE g = -k / (1 - (r/R0)^2)
                                               + 24 eps [2 (sigma/r)^12 - (sigma/r)^6] / r^2
    angle:  F_i = a (r_kj / (|r_ij| |r_kj|) - cos theta r_ij / |r_ij|^2)
            F_k = a (r_ij / (|r_ij| |r_kj|) - cos theta r_kj / |r_kj|^2)
            F_j = -(F_i + F_k),          a = -dE/dcos theta
            harmonic a = k (theta - theta0) / sin theta;  cosine a = -k

(from ``d theta = -d cos theta / sin theta``; Allen & Tildesley, *Computer Simulation of
Liquids*, 2nd ed., Oxford 2017, appendix C on the calculation of forces; the same expressions
as LAMMPS ``angle_harmonic``). ``theta`` is evaluated as
``atan2(|r_ij x r_kj|, r_ij . r_kj)``, accurate near 0 and pi where ``acos`` is not. Near a
collinear angle ``sin theta`` is clamped to ``>= 1e-8`` in the force prefactor (LAMMPS
clamps it to ``>= 0.001``, a larger value): the gradient of ``theta`` is undefined at
``sin theta = 0`` (the force there is set by the clamp, is finite and, for ``theta0 = pi``
where the energy is smooth, tends to the exact zero).

Degenerate geometry: a bond of length 0 contributes its energy (harmonic ``k r0^2 / 2``, FENE
0 without WCA) and no force (the direction is undefined); a FENE bond of length 0 *with* the
WCA term has an infinite energy and is counted in ``status`` as non-finite; an angle with a
zero-length arm contributes neither energy nor force. The kernels never raise; the caller
validates tags, type indices and coefficients in Python (:class:`~dissipy.molecules.Topology`
and the convenience :func:`bonded_energy_forces` do).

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

from ..errors import InputError, SimulationError
from ..state.geometry import add_pair_virial, box_scalars, pair_separation

#: lower clamp of sin(theta) in the angle-force prefactor (LAMMPS uses 0.001)
SIN_CLAMP = 1e-8


#: bond style indices (one per bond type: ``bond_style[t]``)
BOND_HARMONIC = 0
BOND_FENE = 1
#: angle style indices (``angle_style[t]``)
ANGLE_HARMONIC = 0
ANGLE_COSINE = 1
#: columns of the dense coefficient rows (module docstring)
NBOND_COEFFS = 4
NANGLE_COEFFS = 2
#: slots of the ``status`` array of :func:`bond_forces` (int64, length :data:`NSTATUS`):
#: number of bad bonds, index of the first one, and why it is bad (:data:`BAD_STRETCHED`,
#: :data:`BAD_NONFINITE`)
ST_BAD = 0
ST_FIRST = 1
ST_WHAT = 2
NSTATUS = 3
#: a FENE bond at ``r >= R0`` (no finite energy)
BAD_STRETCHED = 1
#: a bond whose length, energy or force is NaN or infinite (NaN positions, WCA at r = 0)
BAD_NONFINITE = 2


# ------------------------------------------------------------------------------- kernels
@nb.njit(cache=True, inline="always")
def bond_term(style, c, r2):
    """Energy and force factor of one bond of squared length ``r2``: ``(u, g, bad)``.

    The force on ``i`` is ``g r_ij`` (``g = -(dE/dr) / r``); ``bad``: 0, or
    :data:`BAD_STRETCHED` for a FENE bond at ``r >= R0`` (its FENE part is then left out:
    ``u`` and ``g`` hold the WCA part only). ``c`` is the type's coefficient row (module
    docstring). ``r2 = 0``: zero force (``g r_ij = 0``), and with the WCA term an infinite
    energy (flagged by :func:`bond_forces`). Never raises (no division by zero).
    """
    bad = 0
    if style == BOND_FENE:
        k = c[0]
        rmax = c[1]
        eps = c[2]
        sigma = c[3]
        u = 0.0
        g = 0.0
        x = r2 / (rmax * rmax)
        if x < 1.0:
            u = -0.5 * k * rmax * rmax * math.log(1.0 - x)
            g = -k / (1.0 - x)
        else:
            bad = BAD_STRETCHED
        # WCA: the repulsive Lennard-Jones core, cut and shifted at its minimum 2^(1/6) sigma
        if eps > 0.0 and r2 < 1.2599210498948732 * sigma * sigma:
            if r2 > 0.0:
                sr2 = sigma * sigma / r2
                sr6 = sr2 * sr2 * sr2
                u += 4.0 * eps * (sr6 * sr6 - sr6) + eps
                g += 24.0 * eps * sr6 * (2.0 * sr6 - 1.0) / r2
            else:  # the WCA core at r = 0: infinite (the caller flags it as non-finite)
                u = math.inf
        return u, g, bad
    # harmonic
    k = c[0]
    r = math.sqrt(r2)
    dr = r - c[1]
    u = 0.5 * k * dr * dr
    g = 0.0
    if r > 0.0:
        g = -k * dr / r
    return u, g, bad


@nb.njit(cache=True)
def bond_forces(pos, L, periodic, row_of_tag, bonds, bond_type, bond_style, bond_coeffs,
                forces, virial, status):
    """Accumulate the bond forces and virial (every style); return the bond energy.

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
        Bond type of each bond (row of ``bond_style`` and ``bond_coeffs``).
    bond_style : (nbt,) int64
        Style index of each bond type (:data:`BOND_HARMONIC`, :data:`BOND_FENE`).
    bond_coeffs : (nbt, NBOND_COEFFS) float64
        Coefficients of each bond type (module docstring).
    forces : (N, 3) float64
        Accumulated (``+=``) forces [energy/length].
    virial : (6,) float64
        Accumulated ``sum r_ij (x) F_ij`` as ``(xx, yy, zz, xy, xz, yz)`` [energy].
    status : (NSTATUS,) int64
        Overwritten: ``[number of bad bonds, index of the first, why]`` (:data:`ST_BAD`,
        :data:`BAD_STRETCHED`, :data:`BAD_NONFINITE`); ``status[ST_BAD] == 0``: all good.

    Returns
    -------
    float
        The bond energy [energy] (without the FENE part of bad bonds).

    Notes
    -----
    Never raises. A bad bond's finite part (a stretched FENE bond's WCA term) is applied; a
    non-finite force is not applied to ``forces`` and ``virial``.
    """
    lx, ly, lz, hx, hy, hz = box_scalars(L, periodic)
    energy = 0.0
    status[ST_BAD] = 0
    status[ST_FIRST] = -1
    status[ST_WHAT] = 0
    for m in range(bonds.shape[0]):
        i = row_of_tag[bonds[m, 0]]
        j = row_of_tag[bonds[m, 1]]
        t = bond_type[m]
        dx, dy, dz = pair_separation(pos, i, j, L, lx, ly, lz, hx, hy, hz)
        u, g, bad = bond_term(bond_style[t], bond_coeffs[t], dx * dx + dy * dy + dz * dz)
        fx = g * dx
        fy = g * dy
        fz = g * dz
        if not (math.isfinite(u) and math.isfinite(fx) and math.isfinite(fy)
                and math.isfinite(fz)):
            bad = BAD_NONFINITE
        if bad:
            if status[ST_BAD] == 0:
                status[ST_FIRST] = m
                status[ST_WHAT] = bad
            status[ST_BAD] += 1
            if bad == BAD_NONFINITE:
                continue
        energy += u
        forces[i, 0] += fx
        forces[i, 1] += fy
        forces[i, 2] += fz
        forces[j, 0] -= fx
        forces[j, 1] -= fy
        forces[j, 2] -= fz
        add_pair_virial(virial, dx, dy, dz, fx, fy, fz)
    return energy


@nb.njit(cache=True, inline="always")
def angle_term(style, c, x1, y1, z1, x2, y2, z2):
    """Energy and forces of one angle with arms ``r_ij = (x1, y1, z1)``, ``r_kj = (x2, y2,
    z2)``: ``(u, F_i (3 values), F_k (3 values))``, ``F_j = -(F_i + F_k)``.

    ``c`` is the type's coefficient row (module docstring); a zero-length arm gives zeros.
    Never raises.
    """
    rsq1 = x1 * x1 + y1 * y1 + z1 * z1
    rsq2 = x2 * x2 + y2 * y2 + z2 * z2
    if not (rsq1 > 0.0 and rsq2 > 0.0):
        return 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
    r1 = math.sqrt(rsq1)
    r2 = math.sqrt(rsq2)
    dot = x1 * x2 + y1 * y2 + z1 * z2
    r12 = r1 * r2
    cth = dot / r12
    if style == ANGLE_COSINE:
        u = c[0] * (1.0 + cth)
        a = -c[0]
    else:  # harmonic
        cx = y1 * z2 - z1 * y2
        cy = z1 * x2 - x1 * z2
        cz = x1 * y2 - y1 * x2
        cross = math.sqrt(cx * cx + cy * cy + cz * cz)
        theta = math.atan2(cross, dot)
        s = max(cross / r12, SIN_CLAMP)
        dth = theta - c[1]
        u = 0.5 * c[0] * dth * dth
        a = c[0] * dth / s
    a11 = -a * cth / rsq1
    a12 = a / r12
    a22 = -a * cth / rsq2
    return (u, a11 * x1 + a12 * x2, a11 * y1 + a12 * y2, a11 * z1 + a12 * z2,
            a22 * x2 + a12 * x1, a22 * y2 + a12 * y1, a22 * z2 + a12 * z1)


@nb.njit(cache=True)
def angle_forces(pos, L, periodic, row_of_tag, angles, angle_type, angle_style, angle_coeffs,
                 forces, virial):
    """Accumulate the angle forces and virial (every style); return the angle energy.

    Parameters
    ----------
    pos, L, periodic, row_of_tag, forces, virial
        As in :func:`bond_forces`.
    angles : (M, 3) int64
        Tags ``(i, j, k)`` of each angle, ``j`` the central atom.
    angle_type : (M,) int64
        Angle type of each angle.
    angle_style : (nat,) int64
        Style index of each angle type (:data:`ANGLE_HARMONIC`, :data:`ANGLE_COSINE`).
    angle_coeffs : (nat, NANGLE_COEFFS) float64
        Coefficients of each angle type (module docstring).

    Returns
    -------
    float
        The angle energy [energy].

    Notes
    -----
    Harmonic: ``sin theta`` is clamped to ``>= SIN_CLAMP = 1e-8`` in the force prefactor
    (module docstring). An angle with a zero-length arm is skipped. Never raises.
    """
    lx, ly, lz, hx, hy, hz = box_scalars(L, periodic)
    energy = 0.0
    for m in range(angles.shape[0]):
        i = row_of_tag[angles[m, 0]]
        j = row_of_tag[angles[m, 1]]
        kk = row_of_tag[angles[m, 2]]
        t = angle_type[m]
        x1, y1, z1 = pair_separation(pos, i, j, L, lx, ly, lz, hx, hy, hz)
        x2, y2, z2 = pair_separation(pos, kk, j, L, lx, ly, lz, hx, hy, hz)
        u, f1x, f1y, f1z, f3x, f3y, f3z = angle_term(angle_style[t], angle_coeffs[t], x1, y1,
                                                     z1, x2, y2, z2)
        energy += u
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


#: ``status`` slots of :func:`bonded_block_forces` past those of :func:`bond_forces`: the
#: number of selected terms with a site this process does not hold, the first such term
#: (bonds ``m``, angles ``n_bonds + m``)
ST_MISSING = 3
ST_MISSING_FIRST = 4
NSTATUS_BLOCKS = 5
#: columns of the per-block partial sums of :func:`bonded_block_forces`: energy, virial
NBONDED_PART = 7


@nb.njit(cache=True)
def bonded_block_forces(pos, L, periodic, row_of_tag, bonds, bond_type, bond_style,
                        bond_coeffs, bond_sel, angles, angle_type, angle_style, angle_coeffs,
                        angle_sel, row_block, forces, parts, status):
    """The bonds ``bond_sel`` then the angles ``angle_sel`` (ascending indices): forces
    accumulated on every site as :func:`bond_forces` and :func:`angle_forces` do, energy and
    virial summed per block of the designated site.

    Each term's energy ``u`` and virial (6 entries, as :func:`bond_forces`) are added to
    ``parts[row_block[d]]`` (columns :data:`NBONDED_PART`: energy, virial), ``d`` the row of
    the designated site (a bond's first site, an angle's central site), when ``row_block[d]
    >= 0`` (the blocks this process owns; -1 elsewhere): the bonds of a block in index
    order, then its angles. The totals are then the block sums added in block order
    (:func:`dissipy.state.ordered_sums.column_totals`): the same bits however the blocks are
    shared by MPI ranks (:meth:`dissipy.parallel.Domain.bonded_forces`). The forces on a
    site are its terms in index order, bonds then angles, as one pass of :func:`bond_forces`
    and :func:`angle_forces` over every term adds them.

    Parameters
    ----------
    pos, L, periodic, row_of_tag, bonds, bond_type, bond_style, bond_coeffs, forces
        As in :func:`bond_forces` (``row_of_tag[tag] = -1``: a site not held here).
    bond_sel, angle_sel : int64 arrays
        The terms to evaluate, ascending.
    angles, angle_type, angle_style, angle_coeffs
        As in :func:`angle_forces`.
    row_block : (N,) int64
        Block of each row whose terms' sums this process takes, else -1.
    parts : (n_blocks, NBONDED_PART) float64
        Accumulated (``+=``).
    status : (NSTATUS_BLOCKS,) int64
        Overwritten: slots of :func:`bond_forces` (counted for the bonds of ``row_block >=
        0`` only: each bond once over the ranks), then :data:`ST_MISSING` and
        :data:`ST_MISSING_FIRST` (a selected term with a site whose row is -1: skipped).

    Notes
    -----
    Never raises.
    """
    lx, ly, lz, hx, hy, hz = box_scalars(L, periodic)
    status[ST_BAD] = 0
    status[ST_FIRST] = -1
    status[ST_WHAT] = 0
    status[ST_MISSING] = 0
    status[ST_MISSING_FIRST] = -1
    for q in range(bond_sel.shape[0]):
        m = bond_sel[q]
        i = row_of_tag[bonds[m, 0]]
        j = row_of_tag[bonds[m, 1]]
        if i < 0 or j < 0:
            if status[ST_MISSING] == 0:
                status[ST_MISSING_FIRST] = m
            status[ST_MISSING] += 1
            continue
        t = bond_type[m]
        dx, dy, dz = pair_separation(pos, i, j, L, lx, ly, lz, hx, hy, hz)
        u, g, bad = bond_term(bond_style[t], bond_coeffs[t], dx * dx + dy * dy + dz * dz)
        fx = g * dx
        fy = g * dy
        fz = g * dz
        if not (math.isfinite(u) and math.isfinite(fx) and math.isfinite(fy)
                and math.isfinite(fz)):
            bad = BAD_NONFINITE
        blk = row_block[i]
        if bad:
            if blk >= 0:
                if status[ST_BAD] == 0:
                    status[ST_FIRST] = m
                    status[ST_WHAT] = bad
                status[ST_BAD] += 1
            if bad == BAD_NONFINITE:
                continue
        forces[i, 0] += fx
        forces[i, 1] += fy
        forces[i, 2] += fz
        forces[j, 0] -= fx
        forces[j, 1] -= fy
        forces[j, 2] -= fz
        if blk >= 0:
            parts[blk, 0] += u
            parts[blk, 1] += dx * fx
            parts[blk, 2] += dy * fy
            parts[blk, 3] += dz * fz
            parts[blk, 4] += dx * fy
            parts[blk, 5] += dx * fz
            parts[blk, 6] += dy * fz
    nb_ = bonds.shape[0]
    for q in range(angle_sel.shape[0]):
        m = angle_sel[q]
        i = row_of_tag[angles[m, 0]]
        j = row_of_tag[angles[m, 1]]
        kk = row_of_tag[angles[m, 2]]
        if i < 0 or j < 0 or kk < 0:
            if status[ST_MISSING] == 0:
                status[ST_MISSING_FIRST] = nb_ + m
            status[ST_MISSING] += 1
            continue
        t = angle_type[m]
        x1, y1, z1 = pair_separation(pos, i, j, L, lx, ly, lz, hx, hy, hz)
        x2, y2, z2 = pair_separation(pos, kk, j, L, lx, ly, lz, hx, hy, hz)
        u, f1x, f1y, f1z, f3x, f3y, f3z = angle_term(angle_style[t], angle_coeffs[t], x1, y1,
                                                     z1, x2, y2, z2)
        forces[i, 0] += f1x
        forces[i, 1] += f1y
        forces[i, 2] += f1z
        forces[kk, 0] += f3x
        forces[kk, 1] += f3y
        forces[kk, 2] += f3z
        forces[j, 0] -= f1x + f3x
        forces[j, 1] -= f1y + f3y
        forces[j, 2] -= f1z + f3z
        blk = row_block[j]
        if blk >= 0:
            parts[blk, 0] += u
            parts[blk, 1] += x1 * f1x + x2 * f3x
            parts[blk, 2] += y1 * f1y + y2 * f3y
            parts[blk, 3] += z1 * f1z + z2 * f3z
            parts[blk, 4] += x1 * f1y + x2 * f3y
            parts[blk, 5] += x1 * f1z + x2 * f3z
            parts[blk, 6] += y1 * f1z + y2 * f3z


@nb.njit(cache=True)
def _harmonic_coeffs(params, width):
    out = np.zeros((params.shape[0], width))
    out[:, :2] = params[:, :2]
    return out


@nb.njit(cache=True)
def harmonic_bonds(pos, L, periodic, row_of_tag, bonds, bond_type, bond_params, forces, virial):
    """Accumulate harmonic bond forces and virial; return the bond energy.

    :func:`bond_forces` with every type harmonic.

    Parameters
    ----------
    pos, L, periodic, row_of_tag, bonds, bond_type, forces, virial
        As in :func:`bond_forces`.
    bond_params : (nbt, 2) float64
        ``[k, r0]`` per bond type (``k`` [energy/length^2], ``r0`` [length]).

    Returns
    -------
    float
        ``sum k/2 (r - r0)^2`` [energy].
    """
    status = np.zeros(NSTATUS, np.int64)
    return bond_forces(pos, L, periodic, row_of_tag, bonds, bond_type,
                       np.zeros(bond_params.shape[0], np.int64),
                       _harmonic_coeffs(bond_params, NBOND_COEFFS), forces, virial, status)


@nb.njit(cache=True)
def harmonic_angles(pos, L, periodic, row_of_tag, angles, angle_type, angle_params, forces,
                    virial):
    """Accumulate harmonic angle forces and virial; return the angle energy.

    :func:`angle_forces` with every type harmonic.

    Parameters
    ----------
    pos, L, periodic, row_of_tag, angles, angle_type, forces, virial
        As in :func:`angle_forces`.
    angle_params : (nat, 2) float64
        ``[k, theta0]`` per angle type (``k`` [energy/rad^2], ``theta0`` [rad]).

    Returns
    -------
    float
        ``sum k/2 (theta - theta0)^2`` [energy].
    """
    return angle_forces(pos, L, periodic, row_of_tag, angles, angle_type,
                        np.zeros(angle_params.shape[0], np.int64),
                        _harmonic_coeffs(angle_params, NANGLE_COEFFS), forces, virial)


def bond_status_error(status, bonded, positions, L, periodic, row_of_tag, step):
    """The :class:`~dissipy.SimulationError` that ``status`` of :func:`bond_forces` reports
    (None when it reports nothing), naming the first bad bond's tags, type, length and the
    step.

    Parameters
    ----------
    status : (NSTATUS,) int64
        As filled by :func:`bond_forces`.
    bonded : dict
        The compiled topology (:meth:`dissipy.molecules.Topology.compile`): ``bonds``,
        ``bond_type``, ``bond_coeffs`` and ``bond_type_names``.
    positions, L, periodic, row_of_tag
        As given to :func:`bond_forces`.
    step : int
        The step being computed.
    """
    n = int(status[ST_BAD])
    if n == 0:
        return None
    m = int(status[ST_FIRST])
    ti, tj = int(bonded["bonds"][m, 0]), int(bonded["bonds"][m, 1])
    t = int(bonded["bond_type"][m])
    d = _reference_min_image(positions[row_of_tag[ti]] - positions[row_of_tag[tj]], L,
                             periodic)
    r = float(np.sqrt(d @ d))
    names = bonded.get("bond_type_names")
    name = names[t] if names is not None else t
    others = f" ({n - 1} more bond(s) affected)" if n > 1 else ""
    where = f"bond {m} (tags {ti} and {tj}, type {name!r})"
    if int(status[ST_WHAT]) == BAD_STRETCHED:
        r_max = float(bonded["bond_coeffs"][t, 1])
        return SimulationError(
            f"FENE {where} stretched to r = {r:.6g} >= r_max = {r_max:.6g}{others}: its energy "
            "is infinite; reduce the timestep, relax the initial configuration (chains built "
            "with bonds shorter than r_max), or use a larger r_max", step, kind="force")
    return SimulationError(
        f"{where}: its length, energy or force became NaN or infinite (r = {r!r}){others}; "
        "reduce the timestep or check the bond parameters", step, kind="force")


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


def _bond_energy_derivative(style, c, r):
    """``(E(r), dE/dr)`` of one bond, written directly from the formulas (module docstring)."""
    if style == BOND_HARMONIC:
        k, r0 = float(c[0]), float(c[1])
        return 0.5 * k * (r - r0) ** 2, k * (r - r0)
    k, rmax, eps, sigma = (float(x) for x in c[:4])
    e = -0.5 * k * rmax ** 2 * np.log(1.0 - (r / rmax) ** 2)
    de = k * r / (1.0 - (r / rmax) ** 2)
    if eps > 0.0 and r < 2.0 ** (1.0 / 6.0) * sigma:
        e += 4.0 * eps * ((sigma / r) ** 12 - (sigma / r) ** 6) + eps
        de += 4.0 * eps * (-12.0 * sigma ** 12 / r ** 13 + 6.0 * sigma ** 6 / r ** 7)
    return e, de


def bond_forces_reference(pos, L, periodic, row_of_tag, bonds, bond_type, bond_style,
                          bond_coeffs):
    """Slow NumPy reference of :func:`bond_forces` (every style; bonds with ``r < R0``).

    ``F_i = -(dE/dr) r_ij / r`` with ``dE/dr`` differentiated by hand from each style's
    energy. Returns ``(energy, forces (N, 3), virial (6,))``.
    """
    pos = np.asarray(pos, dtype=float)
    f_out = np.zeros_like(pos)
    w = np.zeros((3, 3))
    energy = 0.0
    for (ti, tj), t in zip(np.asarray(bonds).reshape(-1, 2), np.asarray(bond_type).reshape(-1)):
        i, j = int(row_of_tag[ti]), int(row_of_tag[tj])
        rij = _reference_min_image(pos[i] - pos[j], L, periodic)
        r = float(np.linalg.norm(rij))
        e, de = _bond_energy_derivative(int(bond_style[t]), bond_coeffs[t], r)
        energy += e
        f_i = -de * rij / r
        f_out[i] += f_i
        f_out[j] -= f_i
        w += np.outer(rij, f_i)
    return energy, f_out, _virial6(w)


def angle_forces_reference(pos, L, periodic, row_of_tag, angles, angle_type, angle_style,
                           angle_coeffs):
    """Slow NumPy reference of :func:`angle_forces` (every style; non-collinear angles).

    ``theta = arccos(e1 . e2)``, ``E(theta)`` of the style and ``F = -(dE/dtheta) grad theta``
    with the gradient of :func:`harmonic_angles_reference` (Blondel & Karplus), independent of
    the kernel's ``dE/dcos theta`` form. Returns ``(energy, forces (N, 3), virial (6,))``.
    """
    pos = np.asarray(pos, dtype=float)
    f_out = np.zeros_like(pos)
    w = np.zeros((3, 3))
    energy = 0.0
    for (ti, tj, tk), t in zip(np.asarray(angles).reshape(-1, 3),
                               np.asarray(angle_type).reshape(-1)):
        i, j, kk = int(row_of_tag[ti]), int(row_of_tag[tj]), int(row_of_tag[tk])
        r1 = _reference_min_image(pos[i] - pos[j], L, periodic)
        r2 = _reference_min_image(pos[kk] - pos[j], L, periodic)
        n1, n2 = np.linalg.norm(r1), np.linalg.norm(r2)
        e1, e2 = r1 / n1, r2 / n2
        theta = float(np.arccos(np.clip(e1 @ e2, -1.0, 1.0)))
        k = float(angle_coeffs[t, 0])
        if int(angle_style[t]) == ANGLE_COSINE:
            energy += k * (1.0 + np.cos(theta))
            de = -k * np.sin(theta)
        else:
            th0 = float(angle_coeffs[t, 1])
            energy += 0.5 * k * (theta - th0) ** 2
            de = k * (theta - th0)
        n = np.cross(r1, r2)
        n /= np.linalg.norm(n)
        f_i = -de * np.cross(e1, n) / n1
        f_k = -de * np.cross(n, e2) / n2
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
