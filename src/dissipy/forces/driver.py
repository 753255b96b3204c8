"""The generic pair-force loop over a half neighbour list (written once, used by every scheme).

For each listed pair within its cut-offs the driver evaluates the conservative styles
(:func:`dissipy.forces.dispatch.conservative_pair`) and, when asked, the DPD dissipative and
random forces::

    F^C_ij = F(r) e_ij
    F^D_ij = -gamma chi^2 (e.v_ij) e_ij - gamma_perp chi^2 (I - e e^T) v_ij
    F^R_ij = [sigma chi xi_ij e_ij + sigma_perp chi (I - e e^T) xi_vec_ij] / sqrt(dt)

and accumulates ``F_i += F_ij``, ``F_j -= F_ij`` (serial loop: no race, a fixed order).
For DPDE (:func:`pair_forces_dpde`, a compile-time branch of the same loop body,
:func:`_pair_loop_factory`) the friction is
``gamma_ij = sigma^2 (1/T_i + 1/T_j) / 4`` from the internal energies and the loop also
accumulates the heating rates ``d eps_i/dt`` (:func:`dissipy.forces.dpde_pair.force_pair`
and conduction ``kappa chi^2 (1/T_i - 1/T_j) + sqrt(2 kappa) chi zeta_ij / sqrt(dt)``).
It also returns the potential energy, the virial tensor ``sum_pairs r_ij (x) F_ij`` of the
conservative forces and of all forces, and (for the configurational temperature) the sum of
the Laplacian of the potential energy.
"""

import math

import numba as nb
import numpy as np

from ..random.dpd_noise import dpd_pair_noise
from ..random.philox import STREAM_DPD_FORCE, STREAM_DPDE_COND, STREAM_DPDE_MECH
from ..random.ziggurat import pair_noise_fast
from ..state.geometry import box_scalars, min_image
from ..statelaws.base import NLAW, NTABLE_COLUMNS
from ..statelaws.dispatch import inverse_temperature
from .dispatch import LJ, SOFT, conservative_pair
from .dpde_pair import (CNT_FIRST_TAG, CNT_INVALID, NCOUNTERS, force_pair,
                        valid_inverse_temperature)
from .dpde_thermostat import DE_ALPHA, DE_KAPPA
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
    # DPDE arrays, unused here (the DPDE branch folds away)
    inv_mass = np.zeros(1)
    eps = np.zeros(1)
    law_kind = np.zeros(1, np.int64)
    law_row = np.zeros((1, NLAW))
    law_table = np.zeros((1, 2, NTABLE_COLUMNS))
    deps = np.zeros(1)
    counters = np.zeros(NCOUNTERS, np.int64)
    single = styles[0] if styles.shape[0] == 1 else -1
    if single == SOFT:
        if with_thermostat:
            return _pair_loop(pos, vel, typeid, tags, L, periodic, nbr, count, cut_sq, styles, prm,
                              tables, th, dt, seed, step, gaussian, want_laplacian, forces,
                              virial, SOFT, True, inv_mass, eps, law_kind, law_row,
                              law_table, deps, counters)
        return _pair_loop(pos, vel, typeid, tags, L, periodic, nbr, count, cut_sq, styles, prm,
                          tables, th, dt, seed, step, gaussian, want_laplacian, forces,
                          virial, SOFT, False, inv_mass, eps, law_kind, law_row,
                          law_table, deps, counters)
    if single == LJ:
        if with_thermostat:
            return _pair_loop(pos, vel, typeid, tags, L, periodic, nbr, count, cut_sq, styles, prm,
                              tables, th, dt, seed, step, gaussian, want_laplacian, forces,
                              virial, LJ, True, inv_mass, eps, law_kind, law_row,
                              law_table, deps, counters)
        return _pair_loop(pos, vel, typeid, tags, L, periodic, nbr, count, cut_sq, styles, prm,
                          tables, th, dt, seed, step, gaussian, want_laplacian, forces,
                          virial, LJ, False, inv_mass, eps, law_kind, law_row,
                          law_table, deps, counters)
    if with_thermostat:
        return _pair_loop(pos, vel, typeid, tags, L, periodic, nbr, count, cut_sq, styles, prm,
                          tables, th, dt, seed, step, gaussian, want_laplacian, forces,
                          virial, -1, True, inv_mass, eps, law_kind, law_row,
                          law_table, deps, counters)
    return _pair_loop(pos, vel, typeid, tags, L, periodic, nbr, count, cut_sq, styles, prm,
                      tables, th, dt, seed, step, gaussian, want_laplacian, forces,
                      virial, -1, False, inv_mass, eps, law_kind, law_row,
                      law_table, deps, counters)


@nb.njit(cache=True, error_model="numpy")
def pair_forces_dpde(pos, vel, inv_mass, typeid, tags, L, periodic, nbr, count, cut_sq, styles,
                     prm, tables, de, eps, law_kind, law_row, law_table, dt, seed, step,
                     gaussian, forces, virial, deps, counters):
    """Conservative + DPDE dissipative/random forces, and the heating rates ``deps``.

    As :func:`pair_forces` with the thermostat on, but ``de`` holds DPDE rows
    (:meth:`dissipy.forces.DPDEThermostat.compile`), the friction follows from the internal
    energies ``eps`` through the state laws, and ``deps`` (N,) receives ``d eps_i/dt``
    (zeroed here). Noise: ``STREAM_DPDE_MECH`` (and ``STREAM_DPDE_COND``, oriented to act on
    the lower tag) at level ``step``. A pair with an invalid internal temperature is skipped
    and counted in ``counters[CNT_INVALID]``.
    """
    if styles.shape[0] == 1 and styles[0] == SOFT:
        return _pair_loop_dpde(pos, vel, typeid, tags, L, periodic, nbr, count, cut_sq, styles,
                               prm, tables, de, dt, seed, step, gaussian, False, forces, virial,
                               SOFT, True, inv_mass, eps, law_kind, law_row, law_table, deps,
                               counters)
    return _pair_loop_dpde(pos, vel, typeid, tags, L, periodic, nbr, count, cut_sq, styles,
                           prm, tables, de, dt, seed, step, gaussian, False, forces, virial, -1,
                           True, inv_mass, eps, law_kind, law_row, law_table, deps, counters)


def _pair_loop_factory(DPDE):
    """The generic pair loop; ``DPDE`` (closure constant) selects the DPDE thermostat branch.

    As a closure constant, ``DPDE`` is known before the pair evaluators are inlined, so the
    branch of the other model is pruned first: the isothermal copies carry no DPDE code (and
    compile as fast as before DPDE existed). ``style_hint`` and ``with_thermostat`` are
    constants of the inlined call sites, folded as before.
    """

    @nb.njit(inline="always")
    def _pair_loop(pos, vel, typeid, tags, L, periodic, nbr, count, cut_sq, styles, prm,
                   tables, th, dt, seed, step, gaussian, want_laplacian, forces, virial,
                   style_hint, with_thermostat, inv_mass, eps, law_kind, law_row, law_table,
                   deps, counters):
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
            Thermostat rows (used when ``with_thermostat``); DPDE rows when ``DPDE``.
        DPDE (closure constant)
            DPDE friction and noise, heating rates into ``deps`` (``inv_mass``, ``eps`` and the
            law arrays are read only then).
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
        n_invalid = 0
        first_tag = counters[CNT_FIRST_TAG]
        if DPDE:
            deps[:] = 0.0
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
            rate_i = 0.0
            eps_i = 0.0
            if DPDE:
                eps_i = eps[i]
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
                        if DPDE:
                            b_i = inverse_temperature(law_kind[ti], law_row[ti], law_table[ti],
                                                      eps_i)
                            b_j = inverse_temperature(law_kind[tj], law_row[tj], law_table[tj],
                                                      eps[j])
                            if not (valid_inverse_temperature(b_i)
                                    and valid_inverse_temperature(b_j)):
                                n_invalid += 1
                                if first_tag < 0:
                                    first_tag = (tag_i if not valid_inverse_temperature(b_i)
                                                 else tags[j])
                                b_i = b_j = math.nan  # NaN forces: the caller stops the run
                            sperp = th[ti, tj, TH_SIGMA_PERP]
                            xi, x1, x2, x3 = dpd_pair_noise(seed, STREAM_DPDE_MECH, step, tag_i,
                                                            tags[j], gaussian, sperp > 0.0)
                            gx, gy, gz, rate = force_pair(vx, vy, vz, ex, ey, ez,
                                                          inv_mass[i] + inv_mass[j],
                                                          th[ti, tj, TH_SIGMA], sperp, b_i, b_j,
                                                          chi, inv_sqrt_dt, xi, x1, x2, x3)
                            kappa = th[ti, tj, DE_KAPPA]
                            q = 0.0
                            if kappa > 0.0:
                                # conduction noise acts on the lower tag (antisymmetric)
                                zeta = pair_noise_fast(seed, STREAM_DPDE_COND, step, tag_i,
                                                       tags[j], gaussian)
                                if tag_i > tags[j]:
                                    zeta = -zeta
                                q = (kappa * chi * chi * (b_i - b_j)
                                     + th[ti, tj, DE_ALPHA] * chi * zeta * inv_sqrt_dt)
                            rate_i += rate + q
                            deps[j] += rate - q
                        else:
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
            if DPDE:
                deps[i] += rate_i
        if DPDE:
            counters[CNT_INVALID] += n_invalid
            counters[CNT_FIRST_TAG] = first_tag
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

    return _pair_loop


_pair_loop = _pair_loop_factory(False)
_pair_loop_dpde = _pair_loop_factory(True)
