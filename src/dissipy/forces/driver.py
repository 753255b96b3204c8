"""The generic pair-force loop over a half neighbour list (written once, used by every scheme).

For each listed pair within its cut-offs the driver evaluates the conservative styles
(:func:`dissipy.forces.dispatch.conservative_pair`) and, when asked, the DPD dissipative and
random forces::

    F^C_ij = F(r) e_ij
    F^D_ij = -gamma chi^2 (e.v_ij) e_ij - gamma_perp chi^2 (I - e e^T) v_ij
    F^R_ij = [sigma chi xi_ij e_ij + sigma_perp chi (I - e e^T) xi_vec_ij] / sqrt(dt)

and accumulates ``F_i += F_ij``, ``F_j -= F_ij`` (serial loop: no race, a fixed order).
It also returns the potential energy, the virial tensor ``sum_pairs r_ij (x) F_ij`` of the
conservative forces and of all forces, and (for the configurational temperature) the sum of
the Laplacian of the potential energy.
"""

import math

import numba as nb
import numpy as np

from ..random.dpd_noise import dpd_pair_noise
from ..random.philox import STREAM_DPD_FORCE
from ..state.geometry import box_scalars, min_image
from .dispatch import LJ, SOFT, conservative_pair
from .thermostat import (TH_EXPONENT, TH_GAMMA, TH_GAMMA_PERP, TH_RCUT, TH_SIGMA,
                         TH_SIGMA_PERP, weight)


@nb.njit(cache=True)
def pair_forces(pos, vel, typeid, tags, L, periodic, nbr, count, cut_sq,
                styles, prm, tables, with_thermostat, th, dt, seed, step, gaussian,
                want_laplacian, forces, virial):
    """Accumulate pair forces into ``forces`` (zeroed here).

    The loop body (:func:`_pair_loop`) is inlined with compile-time constants for the common
    cases (one soft or one LJ force, with or without the thermostat), so the style dispatch
    and the thermostat test fold away there; every other combination runs the generic copy.
    See :func:`_pair_loop` for the parameters.
    """
    single = styles[0] if styles.shape[0] == 1 else -1
    if single == SOFT:
        if with_thermostat:
            return _pair_loop(pos, vel, typeid, tags, L, periodic, nbr, count, cut_sq, styles, prm,
                              tables, th, dt, seed, step, gaussian, want_laplacian, forces,
                              virial, SOFT, True)
        return _pair_loop(pos, vel, typeid, tags, L, periodic, nbr, count, cut_sq, styles, prm,
                          tables, th, dt, seed, step, gaussian, want_laplacian, forces,
                          virial, SOFT, False)
    if single == LJ:
        if with_thermostat:
            return _pair_loop(pos, vel, typeid, tags, L, periodic, nbr, count, cut_sq, styles, prm,
                              tables, th, dt, seed, step, gaussian, want_laplacian, forces,
                              virial, LJ, True)
        return _pair_loop(pos, vel, typeid, tags, L, periodic, nbr, count, cut_sq, styles, prm,
                          tables, th, dt, seed, step, gaussian, want_laplacian, forces,
                          virial, LJ, False)
    if with_thermostat:
        return _pair_loop(pos, vel, typeid, tags, L, periodic, nbr, count, cut_sq, styles, prm,
                          tables, th, dt, seed, step, gaussian, want_laplacian, forces,
                          virial, -1, True)
    return _pair_loop(pos, vel, typeid, tags, L, periodic, nbr, count, cut_sq, styles, prm,
                      tables, th, dt, seed, step, gaussian, want_laplacian, forces,
                      virial, -1, False)


@nb.njit(cache=True, inline="always")
def _pair_loop(pos, vel, typeid, tags, L, periodic, nbr, count, cut_sq, styles, prm, tables,
               th, dt, seed, step, gaussian, want_laplacian, forces, virial, style_hint,
               with_thermostat):
    """Accumulate pair forces into ``forces`` (zeroed here).

    Parameters
    ----------
    cut_sq : (nt, nt) float64
        Square of the largest cut-off of any force (and the thermostat) per type pair;
        list entries beyond it are skipped at once.
    styles : (nforces,) int64
        Style id of each conservative force object.
    prm : (nforces, nt, nt, NPARAM) float64
        Parameter rows; ``prm[k, a, b, 0]`` is the cut-off.
    th : (nt, nt, NTHERMO) float64
        Thermostat rows (used when ``with_thermostat``).
    virial : (2, 6) float64
        Output: ``[conservative, all]`` virial sums ``(xx, yy, zz, xy, xz, yz)``.

    Returns
    -------
    energy, laplacian : float
        Potential energy and, if ``want_laplacian``, ``sum_pairs 2 (U'' + 2 U'/r)`` (3D
        Laplacian summed over both particles of each pair; 0 otherwise).
    """
    n = pos.shape[0]
    nforces = styles.shape[0] if style_hint < 0 else 1
    lx, ly, lz, hx, hy, hz = box_scalars(L, periodic)
    forces[:, :] = 0.0
    energy = 0.0
    laplacian = 0.0
    # conservative virial (c*) and the dissipative + random part (t*), kept in registers
    cxx = cyy = czz = cxy = cxz = cyz = 0.0
    txx = tyy = tzz = txy = txz = tyz = 0.0
    inv_sqrt_dt = 1.0 / math.sqrt(dt) if with_thermostat else 0.0
    for i in range(n):
        ti = typeid[i]
        xi_ = pos[i, 0]
        yi_ = pos[i, 1]
        zi_ = pos[i, 2]
        vix = vel[i, 0]
        viy = vel[i, 1]
        viz = vel[i, 2]
        tag_i = tags[i]
        fix = 0.0
        fiy = 0.0
        fiz = 0.0
        for c in range(count[i]):
            j = nbr[i, c]
            tj = typeid[j]
            dx = min_image(xi_ - pos[j, 0], lx, hx)
            dy = min_image(yi_ - pos[j, 1], ly, hy)
            dz = min_image(zi_ - pos[j, 2], lz, hz)
            r2 = dx * dx + dy * dy + dz * dz
            if r2 >= cut_sq[ti, tj]:
                continue
            r = math.sqrt(r2)
            inv_r = 1.0 / r
            fc = 0.0  # conservative F(r), along e_ij
            for k in range(nforces):
                rc = prm[k, ti, tj, 0]
                if r2 < rc * rc:
                    style = styles[k] if style_hint < 0 else style_hint
                    u, f, d2u = conservative_pair(style, r, prm[k, ti, tj], tables)
                    energy += u
                    fc += f
                    if want_laplacian:
                        laplacian += 2.0 * (d2u - 2.0 * f * inv_r)
            a = fc * inv_r
            fx = a * dx
            fy = a * dy
            fz = a * dz
            cxx += dx * fx
            cyy += dy * fy
            czz += dz * fz
            cxy += dx * fy
            cxz += dx * fz
            cyz += dy * fz
            if with_thermostat:
                rct = th[ti, tj, TH_RCUT]
                if r2 < rct * rct:
                    chi = weight(r, rct, th[ti, tj, TH_EXPONENT])
                    ex = dx * inv_r
                    ey = dy * inv_r
                    ez = dz * inv_r
                    vx = vix - vel[j, 0]
                    vy = viy - vel[j, 1]
                    vz = viz - vel[j, 2]
                    ev = ex * vx + ey * vy + ez * vz
                    gperp = th[ti, tj, TH_GAMMA_PERP]
                    xi, x1, x2, x3 = dpd_pair_noise(seed, STREAM_DPD_FORCE, step, tag_i,
                                                    tags[j], gaussian, gperp > 0.0)
                    # F^D + F^R along e_ij
                    fpar = (-th[ti, tj, TH_GAMMA] * chi * chi * ev
                            + th[ti, tj, TH_SIGMA] * chi * xi * inv_sqrt_dt)
                    gx = fpar * ex
                    gy = fpar * ey
                    gz = fpar * ez
                    if gperp > 0.0:
                        # perpendicular part: P_perp w = w - (e.w) e
                        ex3 = ex * x1 + ey * x2 + ez * x3
                        a = -gperp * chi * chi
                        b = th[ti, tj, TH_SIGMA_PERP] * chi * inv_sqrt_dt
                        gx += a * (vx - ev * ex) + b * (x1 - ex3 * ex)
                        gy += a * (vy - ev * ey) + b * (x2 - ex3 * ey)
                        gz += a * (vz - ev * ez) + b * (x3 - ex3 * ez)
                    txx += dx * gx
                    tyy += dy * gy
                    tzz += dz * gz
                    txy += dx * gy
                    txz += dx * gz
                    tyz += dy * gz
                    fx += gx
                    fy += gy
                    fz += gz
            fix += fx
            fiy += fy
            fiz += fz
            forces[j, 0] -= fx
            forces[j, 1] -= fy
            forces[j, 2] -= fz
        forces[i, 0] += fix
        forces[i, 1] += fiy
        forces[i, 2] += fiz
    virial[0, 0] = cxx
    virial[0, 1] = cyy
    virial[0, 2] = czz
    virial[0, 3] = cxy
    virial[0, 4] = cxz
    virial[0, 5] = cyz
    virial[1, 0] = cxx + txx
    virial[1, 1] = cyy + tyy
    virial[1, 2] = czz + tzz
    virial[1, 3] = cxy + txy
    virial[1, 4] = cxz + txz
    virial[1, 5] = cyz + tyz
    return energy, laplacian
