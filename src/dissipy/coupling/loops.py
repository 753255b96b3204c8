"""Pair loops of adaptive-resolution DPDE/SDPD (layer 2), serial, in the list's schedule order.

Conventions of :mod:`dissipy.sdpd` (``r_ij = q_i - q_j``, kernel factor ``F(r) = -W'(r)/r``)
and of the DPDE pair potential ``U(r)``, ``f(r) = -U'(r)``, of any conservative pair style,
evaluated by :func:`dissipy.forces.dispatch.conservative_pair` as the DPD loops do (the
soft ``U = (a r_c/2)(1 - r/r_c)^2``, ``f = a (1 - r/r_c)`` by default). With the pair weight ``w_ij = w_i w_j`` (:mod:`.weight`):

* :func:`coupled_forces`: ``F_ij = w_ij f(r) e_ij + (1 - w_ij) m_i m_j (P_i/rho_i^2 +
  P_j/rho_j^2) F(r) r_ij`` (``F_i += F_ij``, ``F_j -= F_ij``: momentum exactly), the weighted
  potential energy ``sum_pairs w_ij U_ij``, the particle shares ``phi_i = (1/2) sum_j w_ij
  U_ij`` and the virial ``sum_pairs r_ij (x) F_ij``. A pair with ``w_ij = 1`` is evaluated
  as the DPD driver does (:mod:`dissipy.forces.driver`) and one with ``w_ij = 0`` as the SDPD
  loop (:func:`dissipy.sdpd.loops.sdpd_forces`), with the same operations in the same order:
  the same bits: the SDPD part is the SDPD pair evaluator
  (:func:`dissipy.sdpd.pair.pressure_pair`), the DPD part the DPD one.
* :func:`coupled_increments`: from the positions before and after a drift, per particle
  ``A_i = sum_j (1 - wbar_ij) m_j (W(r_ij') - W(r_ij))`` (the SDPD-weighted density change),
  ``B_i = -(1/2) sum_j Ubar_ij (w_ij' - w_ij)`` (the internal-energy share of the potential
  energy a pair gains or loses when its weight changes), ``phi_i'`` and ``psi_i' = (1/2)
  sum_j (1 - w_ij') U_ij'`` at the new positions and
  whether the particle has any pair with ``wbar_ij < 1`` or ``w_ij' != w_ij``
  (``wbar``, ``Ubar``: the means of the two times). ``Ubar dw + wbar dU = d(wU)`` exactly,
  which is why these means are used (:doc:`coupling`, the documentation page).

The kernels never raise.
"""

import math

import numba as nb
import numpy as np

from ..forces.dispatch import conservative_pair
from ..forces.partners import gather_partners_plain
from ..sdpd.pair import pressure_pair, pressure_ratio
from ..sdpd.smoothing import kernel_w
from ..state.geometry import add_pair_virial, box_scalars, min_image


@nb.njit(inline="always")
def _task_rows(schedule, t):
    cell_start, task_cells, _ = schedule
    return cell_start[task_cells[t, 0]], cell_start[task_cells[t, 1]]


@nb.njit(cache=True, error_model="numpy")
def coupled_forces_kernel(geo, fields, nlist, cons, state, forces, phi, virial, pvir):
    """The force loop.

    Parameters
    ----------
    geo : tuple
        ``(pos, L, periodic)``.
    fields : tuple
        ``(masses, typeid, w)``: masses, types (one ``cut_sq`` entry per type pair), weights.
    nlist : tuple
        ``(nbr, count, schedule)`` of a half list.
    cons : tuple
        ``(cut_sq, style, prm, tables, kernel, h)``: squared range ``max(r_c, h)^2`` per type
        pair, the DPDE pair style id, its parameter row (``r_c = prm[0]``) and tables
        (:func:`dissipy.forces.dispatch.conservative_pair`), the SDPD kernel id and support
        [length].
    state : tuple
        ``(rho, P)``: kernel densities and SDPD pressures (only read for pairs with
        ``w_ij < 1``).
    forces, phi, virial, pvir : arrays
        Outputs (overwritten): (N, 3), (N,), (6,) (xx, yy, zz, xy, xz, yz) and (N,) the
        per-particle virial ``(1/2) sum_j r_ij . F_ij`` (half of each pair to each).

    Returns
    -------
    float
        ``sum_pairs w_ij U(r_ij)`` [energy].
    """
    pos, L, periodic = geo
    masses, typeid, w = fields
    nbr, count, schedule = nlist
    cut_sq, style, prm, tables, kernel, h = cons
    rc = prm[0]
    rho, P = state
    n = pos.shape[0]
    for i in range(n):
        forces[i, 0] = 0.0
        forces[i, 1] = 0.0
        forces[i, 2] = 0.0
        phi[i] = 0.0
        pvir[i] = 0.0
    for k in range(6):
        virial[k] = 0.0
    energy = 0.0
    colour_start = schedule[2]
    cap = nbr.shape[1]
    hit_j = np.empty(cap, np.int64)
    hit_d = np.empty((5, cap))
    for col in range(colour_start.shape[0] - 1):
        for t in range(colour_start[col], colour_start[col + 1]):
            lo, hi = _task_rows(schedule, t)
            for i in range(lo, hi):
                nh = gather_partners_plain(i, pos, typeid, nbr, count, cut_sq, L, periodic,
                                           hit_j, hit_d)
                wi = w[i]
                a_i = pressure_ratio(P[i], rho[i])
                fxi = fyi = fzi = 0.0
                for k in range(nh):
                    j = hit_j[k]
                    dx = hit_d[0, k]
                    dy = hit_d[1, k]
                    dz = hit_d[2, k]
                    r2 = hit_d[3, k]
                    r = math.sqrt(r2)
                    wij = wi * w[j]
                    dfx = dfy = dfz = 0.0
                    u = 0.0
                    if wij > 0.0 and r2 < rc * rc:
                        u, f, _ = conservative_pair(style, r, prm, tables)
                        inv_r = 1.0 / r
                        c = f * inv_r
                        dfx = c * dx
                        dfy = c * dy
                        dfz = c * dz
                    sfx = sfy = sfz = 0.0
                    if wij < 1.0:
                        c = pressure_pair(masses[i], masses[j], a_i,
                                          pressure_ratio(P[j], rho[j]), kernel, r, h)
                        sfx = c * dx
                        sfy = c * dy
                        sfz = c * dz
                    if wij == 1.0:
                        fx, fy, fz = dfx, dfy, dfz
                    elif wij == 0.0:
                        fx, fy, fz = sfx, sfy, sfz
                    else:
                        s = 1.0 - wij
                        fx = wij * dfx + s * sfx
                        fy = wij * dfy + s * sfy
                        fz = wij * dfz + s * sfz
                    if wij > 0.0:
                        wu = wij * u
                        energy += wu
                        phi[i] += 0.5 * wu
                        phi[j] += 0.5 * wu
                    fxi += fx
                    fyi += fy
                    fzi += fz
                    forces[j, 0] -= fx
                    forces[j, 1] -= fy
                    forces[j, 2] -= fz
                    add_pair_virial(virial, dx, dy, dz, fx, fy, fz)
                    pv = 0.5 * (dx * fx + dy * fy + dz * fz)
                    pvir[i] += pv
                    pvir[j] += pv
                forces[i, 0] += fxi
                forces[i, 1] += fyi
                forces[i, 2] += fzi
    return energy


@nb.njit(cache=True, error_model="numpy")
def coupled_increments_kernel(geo, fields, nlist, cons, out):
    """The increments of a drift (module docstring), over every listed pair.

    ``geo = (pos_old, pos_new, L, periodic)``; ``fields = (masses, w_old, w_new)``;
    ``nlist = (nbr, count)`` (a list valid at both times); ``cons = (style, prm, tables,
    kernel, h)`` (the DPDE pair style, as :func:`coupled_forces_kernel`);
    ``out = (A, B, phi_new, psi_new, touched)`` (overwritten; ``touched`` int8), with
    ``psi_i = (1/2) sum_j (1 - w_ij) U_ij`` the share of the configurational energy that
    ``eps_i`` holds (:mod:`dissipy.coupling.sweep`).
    """
    q0, q1, L, periodic = geo
    masses, w0, w1 = fields
    nbr, count = nlist
    style, prm, tables, kernel, h = cons
    rc = prm[0]
    A, B, phi, psi, touched = out
    lx, ly, lz, hx, hy, hz = box_scalars(L, periodic)
    n = q0.shape[0]
    for i in range(n):
        A[i] = 0.0
        B[i] = 0.0
        phi[i] = 0.0
        psi[i] = 0.0
        touched[i] = 0
    for i in range(n):
        for c in range(count[i]):
            j = nbr[i, c]
            dx = min_image(q0[i, 0] - q0[j, 0], lx, hx)
            dy = min_image(q0[i, 1] - q0[j, 1], ly, hy)
            dz = min_image(q0[i, 2] - q0[j, 2], lz, hz)
            r0 = math.sqrt(dx * dx + dy * dy + dz * dz)
            dx = min_image(q1[i, 0] - q1[j, 0], lx, hx)
            dy = min_image(q1[i, 1] - q1[j, 1], ly, hy)
            dz = min_image(q1[i, 2] - q1[j, 2], lz, hz)
            r1 = math.sqrt(dx * dx + dy * dy + dz * dz)
            wa = w0[i] * w0[j]
            wb = w1[i] * w1[j]
            u0 = u1 = 0.0
            if r0 < rc:
                u0 = conservative_pair(style, r0, prm, tables)[0]
            if r1 < rc:
                u1 = conservative_pair(style, r1, prm, tables)[0]
            if wb > 0.0:
                phi[i] += 0.5 * wb * u1
                phi[j] += 0.5 * wb * u1
            if wb < 1.0:
                psi[i] += 0.5 * (1.0 - wb) * u1
                psi[j] += 0.5 * (1.0 - wb) * u1
            dw = wb - wa
            if dw != 0.0:
                b = -0.25 * (u0 + u1) * dw
                B[i] += b
                B[j] += b
                if u0 + u1 != 0.0:
                    touched[i] = 1
                    touched[j] = 1
            s = 1.0 - 0.5 * (wa + wb)
            if s != 0.0:
                dW = kernel_w(kernel, r1, h) - kernel_w(kernel, r0, h)
                if dW != 0.0:
                    A[i] += s * masses[j] * dW
                    A[j] += s * masses[i] * dW
                    touched[i] = 1
                    touched[j] = 1
