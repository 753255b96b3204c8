"""Sequential pairwise sweeps on the GPU: DPD (Shardlow S1, Peters exact OU), DPDE
(Shardlow-like, Metropolized) and the DPDE SER step, with numba-cuda.

Pair order. The rows are sorted by (cell, tag) (the device cell build reproduces
:func:`dissipy.neighbor.cells.sort_by_cell`), and the task of cell ``c`` visits, in this
order, for each row ``i`` of ``c`` (increasing row), for each column ``k`` of the half
stencil of :func:`dissipy.neighbor.cells.stencil_table` (column 0: ``c`` itself, then the 13
forward cells), each row ``j`` of that cell (``j > i`` in column 0), the pairs within the
cut-off. Each pair sees the velocities (and internal energies) already updated by the pairs
before it, as in the CPU sweep (:mod:`dissipy.forces.sweep`). The cells are coloured
(:mod:`dissipy.gpu.colouring`) so that the tasks of one colour touch disjoint particles; one
GPU thread runs one task, one kernel launch runs one colour, the colours run in sequence. The
result depends only on positions, tags and the grid, not on the thread schedule: every
particle sees its pair updates in one fixed order. This order differs from the CPU's (x-row
tasks, pair lists), so a GPU run is another realisation of the same scheme (same law), with
the same noise for each pair: ``(seed, stream, step, min tag, max tag)`` through
:mod:`dissipy.random.philox` (convention :mod:`dissipy.random.dpd_noise`).

One evaluator per pair: the kernels call the CPU's ``numba.njit`` pair functions
(:mod:`dissipy.forces.fd_pair`, :mod:`dissipy.forces.dpde_pair`, the state laws of
:mod:`dissipy.statelaws.dispatch`, the Philox and Ziggurat functions), which numba-cuda
compiles as device functions. The work of one task is itself a ``numba.njit`` function
(:func:`fd_cell_task`, :func:`dpde_cell_task`, :func:`ser_cell_task`) written without
allocation, so that it compiles for the GPU and runs compiled on the CPU under the
simulator (``NUMBA_ENABLE_CUDASIM=1``); the CUDA kernels are thin wrappers (one thread, one
task) that store the task's counters.

Bad states never raise in a kernel. Each task stores 12 ``int64`` per-task partials, the
layout of the CPU sweep's task partials: DPDE counters (moves attempted, rejected,
would-be-negative, for the mechanical and conduction moves, invalid pairs, first tag) and
the blow-up flags of :mod:`dissipy.forces.partners` (rows with a NaN or infinite velocity
or position, the first one's tag, its partner at ``r = 0``, what happened). A reduction
kernel sums them with integer atomics (exact, order-free) and finds the first task in the
sweep order with a first tag or a bad row (atomic minimum of its position); the host
launchers copy those few numbers back and fill the CPU's ``counters`` and ``flags``
arrays, which :func:`dissipy.forces.driver.blowup_error` and the DPDE integrators'
``check`` turn into the CPU path's errors.

Launchers take the device arrays of the data-layout contract (``pos``, ``vel``,
``inv_mass``, ``typeid``, ``tags``, ``cell_start``, ``stencil``, ``shift``; DPDE: ``eps``)
and a :class:`SweepSchedule` (the colouring on the device, with the per-task partials).

References: T. Shardlow, SIAM J. Sci. Comput. 24, 1267 (2003); E. A. J. F. Peters,
Europhys. Lett. 66, 311 (2004); G. Stoltz, J. Comput. Phys. 340, 451 (2017); A. Homman et
al., J. Chem. Phys. 144, 024112 (2016); the parallel (coloured) Shardlow sweep of
T. Larentzos et al., Comput. Phys. Commun. 185, 1987 (2014).
"""

import functools
import math

import numba as nb
import numpy as np
from numba import cuda

from ..forces.dpde_pair import (CNT_COND_MOVES, CNT_COND_NEGATIVE, CNT_COND_REJECTED,
                                CNT_FIRST_TAG, CNT_INVALID, CNT_MECH_MOVES, CNT_MECH_NEGATIVE,
                                CNT_MECH_REJECTED, conduction_pair, metropolis_conduction_pair,
                                metropolis_mech_pair, ser_pair_impulse, ssa_mech_pair,
                                valid_inverse_temperature)
from ..forces.dpde_thermostat import (DE_ALPHA, DE_EXPONENT, DE_KAPPA, DE_RCUT, DE_SIGMA,
                                      DE_SIGMA_PERP)
from ..errors import InputError
from ..forces.driver import blowup_error
from ..forces.partners import (BAD_COINCIDENT, BAD_FORCE, BAD_POSITION, FL_BAD_ROWS,
                               FL_PARTNER, FL_TAG, FL_WHAT, NFLAGS)
from ..forces.sweep import (DPDE_METROPOLIS, DPDE_SSA, EXACT_OU, SHARDLOW_S1, _any_perp,
                            _impulse, perp_impulse)
from ..forces.thermostat import (TH_EXPONENT, TH_GAMMA, TH_GAMMA_PERP, TH_RCUT, TH_SIGMA,
                                 TH_SIGMA_PERP, weight)
from ..random.dpd_noise import dpd_pair_noise
from ..random.philox import (STREAM_DPDE_ACCEPT, STREAM_DPDE_COND, STREAM_DPDE_MECH,
                             STREAM_PETERS, STREAM_PETERS_SECOND_HALF, STREAM_SHARDLOW,
                             STREAM_SHARDLOW_SECOND_HALF, pair_uniforms)
from ..random.ziggurat import pair_noise_fast
from ..statelaws.dispatch import entropy_and_inverse_temperature, inverse_temperature
from . import runtime
from .colouring import colour_schedule
from .steps import drift, kick

#: per-task partials: DPDE counters (0-6: as the ``CNT_*`` counts), first tag (7), and the
#: blow-up flags (8: bad rows, 9: tag, 10: partner tag, 11: BAD_*), as the CPU sweep's
NPART = 12
P_FIRST_TAG, P_BAD, P_BAD_TAG, P_BAD_PARTNER, P_BAD_WHAT = 7, 8, 9, 10, 11
#: the reduced partials: sums of columns 0-6 and 8, and the first tasks (sweep order)
#: with a first tag (7) and with a bad row (9); NONE: no such task
NACC = 10
NONE = np.int64(2 ** 62)
#: threads per block of every kernel here
THREADS = 64
#: a kernel's array as the CPU ``njit`` functions take it
#: (:func:`dissipy.gpu.runtime.array_view`)
_np = runtime.array_view()


_COUNTER_OF_PART = (CNT_MECH_MOVES, CNT_MECH_REJECTED, CNT_MECH_NEGATIVE, CNT_COND_MOVES,
                    CNT_COND_REJECTED, CNT_COND_NEGATIVE, CNT_INVALID)


# ------------------------------------------------------------------ per-pair helpers
@nb.njit(cache=True, error_model="numpy")
def pair_geometry(dx, dy, dz, r2, rc, exponent):
    """``(ex, ey, ez, chi)``: ``e_ij = r_ij / r`` and the weight ``chi(r)`` of a pair at
    ``r_ij = (dx, dy, dz)``, ``r2 = |r_ij|^2 < rc^2`` (``r = 0`` gives NaN, never raises)."""
    r = math.sqrt(r2)
    inv_r = 1.0 / r
    return dx * inv_r, dy * inv_r, dz * inv_r, weight(r, rc, exponent)


@nb.njit(cache=True, error_model="numpy")
def fd_pair_impulse(scheme, e, v, chi, mu_inv, coef, kT, dt, key, tag_i, tag_j):
    """Impulse ``p`` on ``i`` (``-p`` on ``j``) of one isothermal DPD pair move.

    ``e``, ``v``: ``e_ij`` and ``v_ij``; ``coef = (gamma, sigma, gamma_perp, sigma_perp)``;
    ``key = (seed, stream, step, gaussian)``. Noise: :func:`dissipy.random.dpd_noise.
    dpd_pair_noise` (perpendicular vector only when ``gamma_perp > 0``), the CPU's.
    """
    seed, stream, step, gaussian = key
    gamma, sigma, gperp, sperp = coef
    ex, ey, ez = e
    vx, vy, vz = v
    u = ex * vx + ey * vy + ez * vz
    xi, x1, x2, x3 = dpd_pair_noise(seed, stream, step, tag_i, tag_j, gaussian, gperp > 0.0)
    dp = _impulse(scheme, u, mu_inv, gamma, sigma, kT, chi, dt, xi)
    px = dp * ex
    py = dp * ey
    pz = dp * ez
    if gperp > 0.0:
        qx, qy, qz = perp_impulse(scheme, e, v, u, chi, gperp, sperp, mu_inv, kT, dt, x1, x2,
                                  x3)
        px += qx
        py += qy
        pz += qz
    return px, py, pz


@nb.njit(cache=True, error_model="numpy")
def scan_cell(c, pos, vel, tags, cell_start, stencil, shift):
    """Blow-up flags of the rows of cell ``c``: ``(n_bad, tag, partner tag, BAD_*)``.

    The cold path (as :func:`dissipy.forces.partners.scan_rows`): the rows whose position or
    velocity is not finite; the reported one is the first with a half-stencil partner at
    ``r = 0`` (the cause), else the first bad row.
    """
    n_bad = 0
    tag = -1
    partner = -1
    what = 0
    for i in range(cell_start[c], cell_start[c + 1]):
        pos_ok = (math.isfinite(pos[i, 0]) and math.isfinite(pos[i, 1])
                  and math.isfinite(pos[i, 2]))
        if pos_ok and math.isfinite(vel[i, 0] + vel[i, 1] + vel[i, 2]):
            continue
        n_bad += 1
        if what == BAD_COINCIDENT:
            continue
        if not pos_ok:
            if tag < 0:
                tag = tags[i]
                what = BAD_POSITION
            continue
        for k in range(stencil.shape[1]):
            nc = stencil[c, k]
            if nc < 0:
                continue
            j0 = i + 1 if k == 0 else cell_start[nc]
            for j in range(j0, cell_start[nc + 1]):
                dx = pos[i, 0] - (pos[j, 0] + shift[c, k, 0])
                dy = pos[i, 1] - (pos[j, 1] + shift[c, k, 1])
                dz = pos[i, 2] - (pos[j, 2] + shift[c, k, 2])
                if dx * dx + dy * dy + dz * dz == 0.0 and what != BAD_COINCIDENT:
                    tag = tags[i]
                    partner = tags[j]
                    what = BAD_COINCIDENT
        if tag < 0:
            tag = tags[i]
            what = BAD_FORCE
    return n_bad, tag, partner, what


# ------------------------------------------------------------------ the tasks (one cell)
@nb.njit(cache=True, error_model="numpy")
def fd_cell_task(c, pos, vel, inv_mass, typeid, tags, cell_start, stencil, shift, th, kT, dt,
                 key, scheme):
    """The isothermal DPD sweep task of cell ``c`` (module docstring: the pair order).

    ``th``: DPD thermostat rows (``TH_*``), ``kT`` [energy], ``dt`` [time], ``key = (seed,
    stream, step, gaussian)``, ``scheme``: ``SHARDLOW_S1`` or ``EXACT_OU``. Updates ``vel``;
    returns the blow-up flags of the cell's rows (:func:`scan_cell`).
    """
    check = 0.0
    for i in range(cell_start[c], cell_start[c + 1]):
        ti = typeid[i]
        mi = inv_mass[i]
        tag_i = tags[i]
        xi = pos[i, 0]
        yi = pos[i, 1]
        zi = pos[i, 2]
        vix = vel[i, 0]
        viy = vel[i, 1]
        viz = vel[i, 2]
        for k in range(stencil.shape[1]):
            nc = stencil[c, k]
            if nc < 0:
                continue
            sx = shift[c, k, 0]
            sy = shift[c, k, 1]
            sz = shift[c, k, 2]
            j0 = i + 1 if k == 0 else cell_start[nc]
            for j in range(j0, cell_start[nc + 1]):
                tj = typeid[j]
                dx = xi - (pos[j, 0] + sx)
                dy = yi - (pos[j, 1] + sy)
                dz = zi - (pos[j, 2] + sz)
                r2 = dx * dx + dy * dy + dz * dz
                rct = th[ti, tj, TH_RCUT]
                if not r2 < rct * rct:
                    continue
                ex, ey, ez, chi = pair_geometry(dx, dy, dz, r2, rct, th[ti, tj, TH_EXPONENT])
                mj = inv_mass[j]
                px, py, pz = fd_pair_impulse(
                    scheme, (ex, ey, ez), (vix - vel[j, 0], viy - vel[j, 1], viz - vel[j, 2]),
                    chi, mi + mj, (th[ti, tj, TH_GAMMA], th[ti, tj, TH_SIGMA],
                                   th[ti, tj, TH_GAMMA_PERP], th[ti, tj, TH_SIGMA_PERP]),
                    kT, dt, key, tag_i, tags[j])
                vix += px * mi
                viy += py * mi
                viz += pz * mi
                vel[j, 0] -= px * mj
                vel[j, 1] -= py * mj
                vel[j, 2] -= pz * mj
        vel[i, 0] = vix
        vel[i, 1] = viy
        vel[i, 2] = viz
        check += (vix + viy + viz) + (xi + yi + zi)
    if math.isfinite(check):
        return 0, -1, -1, 0
    return scan_cell(c, pos, vel, tags, cell_start, stencil, shift)


@nb.njit(cache=True, error_model="numpy")
def dpde_cell_task(c, pos, vel, inv_mass, typeid, tags, cell_start, stencil, shift, de, dt,
                   with_perp, key, scheme, eps, law_kind, law_row, law_table, cache):
    """The DPDE sweep task of cell ``c``: per pair, conduction (``kappa > 0``), then the
    mechanical move, as the CPU sweep (:func:`dissipy.forces.sweep.dpde_sweep`).

    ``de``: DPDE rows (``DE_*``); ``key = (seed, step, gaussian)``; ``scheme``:
    ``DPDE_SSA`` or ``DPDE_METROPOLIS``; ``eps`` updated; ``cache`` (2, N) (Metropolized:
    ``s`` and ``1/T`` of every row at its current energy, kept up to date; unused by SSA).
    Returns the task's 8 counters (``CNT_*`` order of the partials, first tag last).
    """
    seed, step, gaussian = key
    metro = scheme == DPDE_METROPOLIS
    n_mech = n_mech_rej = n_mech_neg = n_cond = n_cond_rej = n_cond_neg = n_invalid = 0
    first_tag = -1
    for i in range(cell_start[c], cell_start[c + 1]):
        ti = typeid[i]
        mi = inv_mass[i]
        tag_i = tags[i]
        xi = pos[i, 0]
        yi = pos[i, 1]
        zi = pos[i, 2]
        vix = vel[i, 0]
        viy = vel[i, 1]
        viz = vel[i, 2]
        eps_i = eps[i]
        s_i = 0.0
        bc_i = 0.0
        if metro:
            s_i = cache[0, i]
            bc_i = cache[1, i]
        for k in range(stencil.shape[1]):
            nc = stencil[c, k]
            if nc < 0:
                continue
            sx = shift[c, k, 0]
            sy = shift[c, k, 1]
            sz = shift[c, k, 2]
            j0 = i + 1 if k == 0 else cell_start[nc]
            for j in range(j0, cell_start[nc + 1]):
                tj = typeid[j]
                dx = xi - (pos[j, 0] + sx)
                dy = yi - (pos[j, 1] + sy)
                dz = zi - (pos[j, 2] + sz)
                r2 = dx * dx + dy * dy + dz * dz
                rct = de[ti, tj, DE_RCUT]
                if not r2 < rct * rct:
                    continue
                tag_j = tags[j]
                ex, ey, ez, chi = pair_geometry(dx, dy, dz, r2, rct, de[ti, tj, DE_EXPONENT])
                e = (ex, ey, ez)
                mj = inv_mass[j]
                v = (vix - vel[j, 0], viy - vel[j, 1], viz - vel[j, 2])
                mu_inv = mi + mj
                eps_j = eps[j]
                s_j = 0.0
                if metro:
                    b_i = bc_i
                    b_j = cache[1, j]
                    s_j = cache[0, j]
                else:
                    b_i = inverse_temperature(law_kind[ti], law_row[ti], law_table[ti], eps_i)
                    b_j = inverse_temperature(law_kind[tj], law_row[tj], law_table[tj], eps_j)
                if not (valid_inverse_temperature(b_i) and valid_inverse_temperature(b_j)):
                    n_invalid += 1
                    if first_tag < 0:
                        first_tag = tag_i if not valid_inverse_temperature(b_i) else tag_j
                    continue
                u_mech = 0.5
                u_cond = 0.5
                if metro:
                    u_mech, u_cond, _u2, _u3 = pair_uniforms(seed, STREAM_DPDE_ACCEPT, step,
                                                             tag_i, tag_j)
                kappa = de[ti, tj, DE_KAPPA]
                if kappa > 0.0:
                    # conduction: zeta acts on the lower tag (antisymmetric noise)
                    zeta = pair_noise_fast(seed, STREAM_DPDE_COND, step, tag_i, tag_j, gaussian)
                    if tag_i > tag_j:
                        zeta = -zeta
                    n_cond += 1
                    alpha = de[ti, tj, DE_ALPHA]
                    if not metro:
                        d = conduction_pair(kappa, alpha, chi, dt, b_i, b_j, zeta)
                        if eps_i + d > 0.0 and eps_j - d > 0.0:
                            eps_i += d
                            eps_j -= d
                            b_i = inverse_temperature(law_kind[ti], law_row[ti], law_table[ti],
                                                      eps_i)
                            b_j = inverse_temperature(law_kind[tj], law_row[tj], law_table[tj],
                                                      eps_j)
                        else:
                            n_cond_neg += 1
                            if first_tag < 0:
                                first_tag = tag_i if eps_i + d <= 0.0 else tag_j
                    else:
                        d, ok, neg, c_i, c_j, sn_i, sn_j = metropolis_conduction_pair(
                            (kappa, alpha, chi, dt), (eps_i, b_i, s_i), (eps_j, b_j, s_j),
                            (law_kind[ti], law_row[ti], law_table[ti]),
                            (law_kind[tj], law_row[tj], law_table[tj]), zeta, u_cond)
                        if ok:
                            eps_i += d
                            eps_j -= d
                            b_i = c_i
                            b_j = c_j
                            s_i = sn_i
                            s_j = sn_j
                        else:
                            n_cond_rej += 1
                            if neg:
                                n_cond_neg += 1
                sigma = de[ti, tj, DE_SIGMA]
                sperp = de[ti, tj, DE_SIGMA_PERP]
                if sigma > 0.0 or sperp > 0.0:
                    g, x1, x2, x3 = dpd_pair_noise(seed, STREAM_DPDE_MECH, step, tag_i, tag_j,
                                                   gaussian, with_perp and sperp > 0.0)
                    n_mech += 1
                    apply = True
                    if not metro:
                        px, py, pz, de_ = ssa_mech_pair(v, e, mu_inv, sigma, sperp, b_i, b_j,
                                                        chi, dt, (g, x1, x2, x3))
                        if not (eps_i + de_ > 0.0 and eps_j + de_ > 0.0):
                            apply = False
                            n_mech_neg += 1
                            if first_tag < 0:
                                first_tag = tag_i if not eps_i + de_ > 0.0 else tag_j
                    else:
                        px, py, pz, de_, ok, neg, c_i, c_j, sn_i, sn_j = metropolis_mech_pair(
                            v, e, (mu_inv, sigma, sperp, chi, dt), (eps_i, b_i, s_i),
                            (eps_j, b_j, s_j), (law_kind[ti], law_row[ti], law_table[ti]),
                            (law_kind[tj], law_row[tj], law_table[tj]), (g, x1, x2, x3),
                            u_mech)
                        if not ok:
                            apply = False
                            n_mech_rej += 1
                            if neg:
                                n_mech_neg += 1
                        else:
                            b_i = c_i
                            b_j = c_j
                            s_i = sn_i
                            s_j = sn_j
                    if apply:
                        vix += px * mi
                        viy += py * mi
                        viz += pz * mi
                        vel[j, 0] -= px * mj
                        vel[j, 1] -= py * mj
                        vel[j, 2] -= pz * mj
                        eps_i += de_
                        eps_j += de_
                eps[j] = eps_j
                if metro:
                    cache[0, j] = s_j
                    cache[1, j] = b_j
                    bc_i = b_i
        vel[i, 0] = vix
        vel[i, 1] = viy
        vel[i, 2] = viz
        eps[i] = eps_i
        if metro:
            cache[0, i] = s_i
            cache[1, i] = bc_i
    return (n_mech, n_mech_rej, n_mech_neg, n_cond, n_cond_rej, n_cond_neg, n_invalid,
            first_tag)


@nb.njit(cache=True, error_model="numpy")
def ser_cell_task(second, c, pos, vel, inv_mass, typeid, tags, cell_start, stencil, shift, de,
                  dt, with_perp, key, beta, dp, deps):
    """Pass 1 (``second`` False: ``dp``) or 2 (``deps``, conduction) of the SER step
    (:mod:`dissipy.forces.ser`) over the pairs of cell ``c``'s task; returns its number of
    mechanical (pass 1) or conduction (pass 2) pair moves. ``key = (seed, step, gaussian)``.
    """
    seed, step, gaussian = key
    moves = 0
    for i in range(cell_start[c], cell_start[c + 1]):
        ti = typeid[i]
        mi = inv_mass[i]
        tag_i = tags[i]
        b_i = beta[i]
        for k in range(stencil.shape[1]):
            nc = stencil[c, k]
            if nc < 0:
                continue
            j0 = i + 1 if k == 0 else cell_start[nc]
            for j in range(j0, cell_start[nc + 1]):
                tj = typeid[j]
                dx = pos[i, 0] - (pos[j, 0] + shift[c, k, 0])
                dy = pos[i, 1] - (pos[j, 1] + shift[c, k, 1])
                dz = pos[i, 2] - (pos[j, 2] + shift[c, k, 2])
                r2 = dx * dx + dy * dy + dz * dz
                rct = de[ti, tj, DE_RCUT]
                if not r2 < rct * rct:
                    continue
                tag_j = tags[j]
                ex, ey, ez, chi = pair_geometry(dx, dy, dz, r2, rct, de[ti, tj, DE_EXPONENT])
                vx = vel[i, 0] - vel[j, 0]
                vy = vel[i, 1] - vel[j, 1]
                vz = vel[i, 2] - vel[j, 2]
                sigma = de[ti, tj, DE_SIGMA]
                sperp = de[ti, tj, DE_SIGMA_PERP]
                if sigma > 0.0 or sperp > 0.0:
                    g, x1, x2, x3 = dpd_pair_noise(seed, STREAM_DPDE_MECH, step, tag_i, tag_j,
                                                   gaussian, with_perp and sperp > 0.0)
                    fx, fy, fz = ser_pair_impulse((vx, vy, vz), (ex, ey, ez), sigma, sperp,
                                                  b_i, beta[j], chi, dt, (g, x1, x2, x3))
                    if not second:
                        moves += 1
                        dp[i, 0] += fx
                        dp[i, 1] += fy
                        dp[i, 2] += fz
                        dp[j, 0] -= fx
                        dp[j, 1] -= fy
                        dp[j, 2] -= fz
                    else:
                        mj = inv_mass[j]
                        h = -0.5 * (fx * (vx + 0.5 * (dp[i, 0] * mi - dp[j, 0] * mj))
                                    + fy * (vy + 0.5 * (dp[i, 1] * mi - dp[j, 1] * mj))
                                    + fz * (vz + 0.5 * (dp[i, 2] * mi - dp[j, 2] * mj)))
                        deps[i] += h
                        deps[j] += h
                kappa = de[ti, tj, DE_KAPPA]
                if second and kappa > 0.0:
                    zeta = pair_noise_fast(seed, STREAM_DPDE_COND, step, tag_i, tag_j, gaussian)
                    if tag_i > tag_j:
                        zeta = -zeta
                    d = conduction_pair(kappa, de[ti, tj, DE_ALPHA], chi, dt, b_i, beta[j],
                                        zeta)
                    deps[i] += d
                    deps[j] -= d
                    moves += 1
    return moves


# ------------------------------------------------------------------ kernels (Python sources)
def _fd_colour(colour_cells, first, n, part, pos, vel, inv_mass, typeid, tags, cell_start,
               stencil, shift, th, kT, dt, seed, stream, step, gaussian, scheme):
    """One colour of the isothermal DPD sweep: thread ``t`` runs the task of cell
    ``colour_cells[first + t]``, ``t < n``; its partials go to row ``first + t``."""
    t = cuda.grid(1)
    if t < n:
        p = first + t
        n_bad, tag, partner, what = fd_cell_task(
            colour_cells[p], _np(pos), _np(vel), _np(inv_mass), _np(typeid), _np(tags),
            _np(cell_start), _np(stencil), _np(shift), _np(th), kT, dt,
            (seed, stream, step, gaussian), scheme)
        for q in range(P_FIRST_TAG):
            part[p, q] = 0
        part[p, P_FIRST_TAG] = -1
        part[p, P_BAD] = n_bad
        part[p, P_BAD_TAG] = tag
        part[p, P_BAD_PARTNER] = partner
        part[p, P_BAD_WHAT] = what


def _dpde_colour(colour_cells, first, n, part, pos, vel, inv_mass, typeid, tags, cell_start,
                 stencil, shift, de, dt, with_perp, seed, step, gaussian, scheme, eps,
                 law_kind, law_row, law_table, cache):
    """One colour of the DPDE sweep (Shardlow-like or Metropolized); partials as
    :func:`_fd_colour` (the DPDE counters; no blow-up flags, as on the CPU)."""
    t = cuda.grid(1)
    if t < n:
        p = first + t
        cnt = dpde_cell_task(colour_cells[p], _np(pos), _np(vel), _np(inv_mass), _np(typeid),
                             _np(tags), _np(cell_start), _np(stencil), _np(shift), _np(de), dt,
                             with_perp, (seed, step, gaussian), scheme, _np(eps),
                             _np(law_kind), _np(law_row), _np(law_table), _np(cache))
        part[p, 0] = cnt[0]
        part[p, 1] = cnt[1]
        part[p, 2] = cnt[2]
        part[p, 3] = cnt[3]
        part[p, 4] = cnt[4]
        part[p, 5] = cnt[5]
        part[p, 6] = cnt[6]
        part[p, P_FIRST_TAG] = cnt[7]
        part[p, P_BAD] = 0
        part[p, P_BAD_TAG] = -1
        part[p, P_BAD_PARTNER] = -1
        part[p, P_BAD_WHAT] = 0


def _ser_colour(colour_cells, first, n, part, second, pos, vel, inv_mass, typeid, tags,
                cell_start, stencil, shift, de, dt, with_perp, seed, step, gaussian, beta, dp,
                deps):
    """One colour of SER pass 1 or 2; the moves go to column 0 (pass 1) or 3 (pass 2)."""
    t = cuda.grid(1)
    if t < n:
        p = first + t
        moves = ser_cell_task(second, colour_cells[p], _np(pos), _np(vel), _np(inv_mass),
                              _np(typeid), _np(tags), _np(cell_start), _np(stencil),
                              _np(shift), _np(de), dt, with_perp, (seed, step, gaussian),
                              _np(beta), _np(dp), _np(deps))
        if second:
            part[p, 3] = moves
        else:
            for q in range(NPART):
                part[p, q] = 0
            part[p, P_FIRST_TAG] = -1
            part[p, P_BAD_TAG] = -1
            part[p, P_BAD_PARTNER] = -1
            part[p, 0] = moves


def _reduce_partials(part, n, acc):
    """Sum the partials of the ``n`` tasks into ``acc`` (integer atomics: exact) and find the
    first task (sweep order) with a first tag (``acc[7]``) and with bad rows (``acc[9]``)."""
    p = cuda.grid(1)
    if p < n:
        for q in range(P_FIRST_TAG):
            if part[p, q] != 0:
                cuda.atomic.add(acc, q, part[p, q])
        if part[p, P_FIRST_TAG] >= 0:
            cuda.atomic.min(acc, P_FIRST_TAG, p)
        if part[p, P_BAD] > 0:
            cuda.atomic.add(acc, P_BAD, part[p, P_BAD])
            cuda.atomic.min(acc, 9, p)


def _metropolis_cache(eps, typeid, law_kind, law_row, law_table, cache):
    """``cache[:, k] = (s(eps_k), 1/T(eps_k))`` for every row ``k`` (one thread per row)."""
    k = cuda.grid(1)
    if k < eps.shape[0]:
        tk = typeid[k]
        s, b = entropy_and_inverse_temperature(law_kind[tk], _np(law_row)[tk],
                                               _np(law_table)[tk], eps[k])
        cache[0, k] = s
        cache[1, k] = b


def _ser_begin(eps, typeid, law_kind, law_row, law_table, beta, dp, deps, acc):
    """SER pass 0, one thread per row: ``beta = 1/T(eps)``, ``dp = deps = 0``; invalid
    temperatures counted in ``acc[0]``, the first invalid row in ``acc[1]`` (atomic min)."""
    i = cuda.grid(1)
    if i < eps.shape[0]:
        ti = typeid[i]
        b = inverse_temperature(law_kind[ti], _np(law_row)[ti], _np(law_table)[ti], eps[i])
        beta[i] = b
        dp[i, 0] = 0.0
        dp[i, 1] = 0.0
        dp[i, 2] = 0.0
        deps[i] = 0.0
        if not valid_inverse_temperature(b):
            cuda.atomic.add(acc, 0, 1)
            cuda.atomic.min(acc, 1, i)


def _ser_end(vel, eps, inv_mass, dp, deps, acc):
    """SER, last pass, one thread per row: ``v += dp / m``, ``eps += deps``; internal
    energies ``<= 0`` counted in ``acc[2]``, the first such row in ``acc[3]``."""
    i = cuda.grid(1)
    if i < eps.shape[0]:
        mi = inv_mass[i]
        vel[i, 0] += dp[i, 0] * mi
        vel[i, 1] += dp[i, 1] * mi
        vel[i, 2] += dp[i, 2] * mi
        e = eps[i] + deps[i]
        eps[i] = e
        if not e > 0.0:
            cuda.atomic.add(acc, 2, 1)
            cuda.atomic.min(acc, 3, i)


def _pair_noise_kernel(seed, stream, step, tag_i, tag_j, gaussian, with_perp, out):
    """The DPD pair noise ``(xi, x1, x2, x3)`` of pairs ``(tag_i[k], tag_j[k])`` and the
    Metropolis uniforms (words 0 and 1) into ``out[k, 0:6]``: the GPU's draws, to compare
    with the CPU's."""
    k = cuda.grid(1)
    if k < out.shape[0]:
        a, b, c, d = dpd_pair_noise(seed, stream, step, tag_i[k], tag_j[k], gaussian, with_perp)
        u0, u1, _u2, _u3 = pair_uniforms(seed, stream, step, tag_i[k], tag_j[k])
        out[k, 0] = a
        out[k, 1] = b
        out[k, 2] = c
        out[k, 3] = d
        out[k, 4] = u0
        out[k, 5] = u1


_KERNELS = {"fd_colour": _fd_colour, "dpde_colour": _dpde_colour, "ser_colour": _ser_colour,
            "reduce_partials": _reduce_partials, "metropolis_cache": _metropolis_cache,
            "ser_begin": _ser_begin, "ser_end": _ser_end, "pair_noise": _pair_noise_kernel}


@functools.cache
def kernel(name):
    """The ``cuda.jit`` kernel ``name`` of this module (compiled at its first launch)."""
    return cuda.jit(_KERNELS[name])


def ptx_cases():
    """``(name, python function, argument types)`` of every kernel here, for the PTX
    compile check (``tests/gpu``): C-contiguous arrays, as the device arrays are."""
    f8, i8, b1 = nb.float64, nb.int64, nb.boolean
    a1, a2, a3 = f8[::1], f8[:, ::1], f8[:, :, ::1]
    i1, i2 = i8[::1], i8[:, ::1]
    t1 = nb.int32[::1]  # typeid (DeviceSystem's)
    sched = (i1, i8, i8, i2)
    geo = (a2, a2, a1, t1, i1, i1, i2, a3)
    laws = (i1, a2, a3)
    return [
        ("sweeps.fd_colour", _fd_colour, sched + geo + (a3, f8, f8, i8, i8, i8, b1, i8)),
        ("sweeps.dpde_colour", _dpde_colour,
         sched + geo + (a3, f8, b1, i8, i8, b1, i8, a1) + laws + (a2,)),
        ("sweeps.ser_colour", _ser_colour,
         sched + (b1,) + geo + (a3, f8, b1, i8, i8, b1, a1, a2, a1)),
        ("sweeps.reduce_partials", _reduce_partials, (i2, i8, i1)),
        ("sweeps.metropolis_cache", _metropolis_cache, (a1, t1) + laws + (a2,)),
        ("sweeps.ser_begin", _ser_begin, (a1, t1) + laws + (a1, a2, a1, i1)),
        ("sweeps.ser_end", _ser_end, (a2, a1, a1, a2, a1, i1)),
        ("sweeps.pair_noise", _pair_noise_kernel, (i8, i8, i8, i1, i1, b1, b1, a2)),
    ]


# ------------------------------------------------------------------ host side
def _blocks(n):
    return max(1, (int(n) + THREADS - 1) // THREADS)


def _is_device(x):
    """Whether ``x`` is a device array (numba's, another CUDA library's, the simulator's)."""
    return bool(getattr(x, "__cuda_ndarray__", False)) or hasattr(x, "__cuda_array_interface__")


def _host(x):
    """``x`` as a host NumPy array (copied back if on the device)."""
    return np.asarray(x.copy_to_host() if _is_device(x) else x)


def _device(x, dtype=None):
    """``x`` on the device: device arrays as they are, host arrays copied (C order)."""
    if _is_device(x):
        return x
    return cuda.to_device(np.ascontiguousarray(x, dtype=dtype))


class SweepSchedule:
    """The coloured cell tasks of one grid on the device, with their per-task partials.

    Parameters
    ----------
    ncell : (3,) int
        Cells per axis (each >= 3; :func:`dissipy.gpu.colouring.colour_schedule`).
    periodic : (3,) bool

    Attributes
    ----------
    colour_start : (ncolours + 1,) int64, host
    colour_cells : (ncells,) int64, device
    part : (ncells, NPART) int64, device (one row per task, in sweep order)
    acc : (NACC,) int64, device (the reduced partials)
    """

    def __init__(self, ncell, periodic):
        cells, start = colour_schedule(ncell, periodic)
        self.ncell = np.asarray(ncell, dtype=np.int64).copy()
        self.periodic = np.asarray(periodic, dtype=bool).copy()
        self.colour_start = start
        self.colour_cells_host = cells
        self.colour_cells = cuda.to_device(cells)
        self.ntasks = int(cells.shape[0])
        self.part = cuda.device_array((self.ntasks, NPART), np.int64)
        self.acc = cuda.device_array(NACC, np.int64)
        self._work = {}

    @property
    def ncolours(self):
        return int(self.colour_start.shape[0] - 1)

    def matches(self, ncell, periodic):
        """Whether this schedule is the one of grid ``ncell`` with flags ``periodic``."""
        return (np.array_equal(self.ncell, np.asarray(ncell, dtype=np.int64))
                and np.array_equal(self.periodic, np.asarray(periodic, dtype=bool)))

    def work(self, name, shape, dtype=np.float64):
        """A device work array ``name`` of ``shape`` (kept, reallocated when it changes)."""
        arr = self._work.get(name)
        if arr is None or tuple(arr.shape) != tuple(shape):
            arr = cuda.device_array(shape, dtype)
            self._work[name] = arr
        return arr

    def run_colours(self, name, args_before, args_after):
        """Launch kernel ``name`` once per colour, in order: ``(*args_before, colour_cells,
        first, n, part, *args_after)``; ``args_before`` is empty for the sweeps here."""
        k = kernel(name)
        for col in range(self.ncolours):
            first = int(self.colour_start[col])
            n = int(self.colour_start[col + 1]) - first
            k[_blocks(n), THREADS](*args_before, self.colour_cells, first, n, self.part,
                                   *args_after)

    def reduce(self):
        """Reduce the partials of the last sweep: ``(sums (7,), first tag, n_bad,
        (bad tag, partner, what))`` as host integers."""
        init = np.zeros(NACC, np.int64)
        init[P_FIRST_TAG] = NONE
        init[9] = NONE
        self.acc.copy_to_device(init)
        kernel("reduce_partials")[_blocks(self.ntasks), THREADS](self.part, self.ntasks,
                                                                  self.acc)
        acc = self.acc.copy_to_host()
        first_tag = -1
        if acc[P_FIRST_TAG] != NONE:
            first_tag = int(self.part[int(acc[P_FIRST_TAG])].copy_to_host()[P_FIRST_TAG])
        bad = (-1, -1, 0)
        if acc[9] != NONE:
            row = self.part[int(acc[9])].copy_to_host()
            bad = (int(row[P_BAD_TAG]), int(row[P_BAD_PARTNER]), int(row[P_BAD_WHAT]))
        return acc[:P_FIRST_TAG].copy(), first_tag, int(acc[P_BAD]), bad


@functools.lru_cache(maxsize=8)
def _schedule_cached(ncell, periodic):
    return SweepSchedule(np.array(ncell), np.array(periodic))


def sweep_schedule(ncell, periodic):
    """The :class:`SweepSchedule` of a grid (cached: one per grid and periodicity)."""
    return _schedule_cached(tuple(int(x) for x in ncell), tuple(bool(x) for x in periodic))


def _add_counters(counters, sums, first_tag):
    """Accumulate reduced DPDE partials into the CPU layout's ``counters`` (in place)."""
    for q, slot in enumerate(_COUNTER_OF_PART):
        counters[slot] += sums[q]
    if counters[CNT_FIRST_TAG] < 0 and first_tag >= 0:
        counters[CNT_FIRST_TAG] = first_tag


def fd_sweep_gpu(pos, vel, inv_mass, typeid, tags, cell_start, stencil, shift, schedule, th,
                 kT, dt, seed, step, gaussian, scheme, second_half=False, flags=None):
    """One isothermal DPD sweep on the device (the GPU :func:`dissipy.forces.sweep.fd_sweep`).

    Parameters
    ----------
    pos, vel, inv_mass, typeid, tags, cell_start, stencil, shift
        Device arrays of the data-layout contract (rows sorted by (cell, tag), the half
        stencil and its image shifts); ``vel`` is updated.
    schedule : SweepSchedule
        The colouring of the grid (:func:`sweep_schedule`).
    th : (nt, nt, NTHERMO) float64
        DPD thermostat rows (host or device).
    kT, dt : float
        Temperature [energy] and the sweep's time step [time].
    seed, step : int
        The noise key (the CPU scheme's: ``sim.seed``, ``sim.step``).
    gaussian : bool
    scheme : int
        ``SHARDLOW_S1`` or ``EXACT_OU``; the stream is the CPU's (``*_SECOND_HALF`` with
        ``second_half``).
    flags : (NFLAGS,) int64, optional
        Receives the blow-up flags (:data:`dissipy.forces.partners.NFLAGS`), as the CPU
        sweep's; :func:`dissipy.forces.driver.blowup_error` reads them.

    Returns
    -------
    flags : (NFLAGS,) int64
    """
    if int(scheme) == SHARDLOW_S1:
        stream = STREAM_SHARDLOW_SECOND_HALF if second_half else STREAM_SHARDLOW
    else:
        stream = STREAM_PETERS_SECOND_HALF if second_half else STREAM_PETERS
    schedule.run_colours("fd_colour", (), (
        pos, vel, inv_mass, typeid, tags, cell_start, stencil, shift, _device(th, np.float64),
        float(kT), float(dt), int(seed), int(stream), int(step), bool(gaussian), int(scheme)))
    _sums, _first, n_bad, (tag, partner, what) = schedule.reduce()
    if flags is None:
        flags = np.zeros(NFLAGS, np.int64)
    flags[FL_BAD_ROWS] = n_bad
    flags[FL_TAG] = tag
    flags[FL_PARTNER] = partner
    flags[FL_WHAT] = what
    return flags


def _law_arrays(law_kind, law_row, law_table):
    return (_device(law_kind, np.int64), _device(law_row, np.float64),
            _device(law_table, np.float64))


def dpde_sweep_gpu(pos, vel, inv_mass, typeid, tags, cell_start, stencil, shift, schedule, de,
                   eps, law_kind, law_row, law_table, dt, seed, step, gaussian, scheme,
                   counters, with_perp=None):
    """One DPDE sweep on the device (the GPU :func:`dissipy.forces.sweep.dpde_sweep`).

    Arguments as :func:`fd_sweep_gpu`, with ``de`` the DPDE rows, ``eps`` (device, updated)
    the internal energies, the state-law arrays of :meth:`dissipy.statelaws.StateLaws.
    compile`, ``scheme`` ``DPDE_SSA`` or ``DPDE_METROPOLIS``, and ``counters``
    ``(NCOUNTERS,)`` int64 (host) accumulated in place, in the CPU layout
    (:mod:`dissipy.forces.dpde_pair`): the integrators' ``check`` turns them into errors.
    ``with_perp``: whether some pair has ``sigma_perp > 0`` (None: read from ``de``).
    Noise: ``STREAM_DPDE_MECH``, ``STREAM_DPDE_COND``, ``STREAM_DPDE_ACCEPT`` at ``step``.
    """
    if with_perp is None:
        with_perp = _any_perp(_host(de))
    kind, row, table = _law_arrays(law_kind, law_row, law_table)
    n = int(eps.shape[0])
    metro = int(scheme) == DPDE_METROPOLIS
    cache = schedule.work("metropolis_cache", (2, n if metro else 1))
    if metro:
        kernel("metropolis_cache")[_blocks(n), THREADS](eps, typeid, kind, row, table, cache)
    schedule.run_colours("dpde_colour", (), (
        pos, vel, inv_mass, typeid, tags, cell_start, stencil, shift, _device(de, np.float64),
        float(dt), bool(with_perp), int(seed), int(step), bool(gaussian), int(scheme), eps,
        kind, row, table, cache))
    sums, first_tag, _n_bad, _bad = schedule.reduce()
    _add_counters(counters, sums, first_tag)
    return counters


def ser_step_gpu(pos, vel, inv_mass, typeid, tags, cell_start, stencil, shift, schedule, de,
                 eps, law_kind, law_row, law_table, dt, seed, step, gaussian, counters,
                 with_perp=None):
    """One SER step on the device (the GPU :func:`dissipy.forces.ser.ser_step`).

    Pass 0 (``1/T`` of every row), passes 1 (``dp``) and 2 (``deps``) over the coloured cell
    tasks (the pairs are independent; the colours make the accumulations race-free and
    deterministic), then ``v += dp/m``, ``eps += deps``. As on the CPU: with an invalid
    temperature before the step nothing changes and ``CNT_INVALID`` counts the rows;
    internal energies that end ``<= 0`` are counted in ``CNT_MECH_NEGATIVE``
    (``CNT_FIRST_TAG``: the first row's tag, in row order). Arguments as
    :func:`dpde_sweep_gpu`.
    """
    if with_perp is None:
        with_perp = _any_perp(_host(de))
    kind, row, table = _law_arrays(law_kind, law_row, law_table)
    n = int(eps.shape[0])
    beta = schedule.work("ser_beta", (n,))
    dp = schedule.work("ser_dp", (n, 3))
    deps = schedule.work("ser_deps", (n,))
    acc = schedule.work("ser_acc", (4,), np.int64)
    acc.copy_to_device(np.array([0, NONE, 0, NONE], np.int64))
    kernel("ser_begin")[_blocks(n), THREADS](eps, typeid, kind, row, table, beta, dp, deps, acc)
    a = acc.copy_to_host()
    if a[0]:
        counters[CNT_INVALID] += int(a[0])
        if counters[CNT_FIRST_TAG] < 0:
            counters[CNT_FIRST_TAG] = int(tags[int(a[1])])
        return counters
    common = (pos, vel, inv_mass, typeid, tags, cell_start, stencil, shift,
              _device(de, np.float64), float(dt), bool(with_perp), int(seed), int(step),
              bool(gaussian), beta, dp, deps)
    schedule.run_colours("ser_colour", (), (False,) + common)
    schedule.run_colours("ser_colour", (), (True,) + common)
    sums, _first, _n_bad, _bad = schedule.reduce()
    kernel("ser_end")[_blocks(n), THREADS](vel, eps, inv_mass, dp, deps, acc)
    a = acc.copy_to_host()
    counters[CNT_MECH_MOVES] += int(sums[0])
    counters[CNT_COND_MOVES] += int(sums[3])
    counters[CNT_MECH_NEGATIVE] += int(a[2])
    if a[2] and counters[CNT_FIRST_TAG] < 0:
        counters[CNT_FIRST_TAG] = int(tags[int(a[3])])
    return counters


def pair_noise_gpu(seed, stream, step, tags_i, tags_j, gaussian=True, with_perp=True):
    """The GPU's draws for pairs ``(tags_i[k], tags_j[k])``: an ``(n, 6)`` host array of
    ``(xi, x1, x2, x3)`` (:func:`dissipy.random.dpd_noise.dpd_pair_noise`) and words 0 and 1
    of :func:`dissipy.random.philox.pair_uniforms` (for comparison with the CPU's)."""
    ti = _device(tags_i, np.int64)
    tj = _device(tags_j, np.int64)
    out = cuda.device_array((int(ti.shape[0]), 6))
    kernel("pair_noise")[_blocks(ti.shape[0]), THREADS](
        int(seed), int(stream), int(step), ti, tj, bool(gaussian), bool(with_perp), out)
    return out.copy_to_host()


__all__ = ["SHARDLOW_S1", "EXACT_OU", "DPDE_SSA", "DPDE_METROPOLIS", "SweepSchedule",
           "sweep_schedule", "fd_sweep_gpu", "dpde_sweep_gpu", "ser_step_gpu",
           "pair_noise_gpu", "ptx_cases", "kernel", "make_fd_step", "make_dpde_step"]


# ------------------------------------------------------------------ GPU step builders
def _stale_cells(dev, memo):
    """Whether the device cell list may not match the rows (first step of a stretch: the
    engine uploads the host rows at each stretch, replacing ``dev.pos``)."""
    return memo.get("pos") is not dev.pos


def make_fd_step(dev, sim):
    """The GPU step of ``shardlow`` and ``peters`` (:mod:`dissipy.gpu.integrators`).

    As :class:`dissipy.dynamics.Shardlow`: ``fd_sweep(dt)`` (or ``dt/2`` with
    ``splitting="strang"``), then velocity Verlet with the conservative forces, then (Strang)
    the second half-sweep on its own stream. Noise level ``dev.step`` (the CPU's
    ``sim.step``). A NaN or infinite velocity after a sweep raises the CPU's
    :func:`dissipy.forces.driver.blowup_error`.
    """
    integ = sim.integrator
    dt = float(integ.timestep)
    scheme = int(integ.scheme)
    strang = getattr(integ, "splitting", "lie") == "strang"
    kT = float(integ.thermostat.kT)
    gaussian = bool(integ.thermostat.gaussian)
    schedule = sweep_schedule(dev.ncell, dev.periodic)
    flags = np.zeros(NFLAGS, np.int64)
    memo = {}

    def sweep(dev, h, second_half):
        fd_sweep_gpu(dev.pos, dev.vel, dev.inv_mass, dev.typeid, dev.tags, dev.cell_start,
                     dev.stencil, dev.shift, schedule, dev.th, kT, h, dev.seed, dev.step,
                     gaussian, scheme, second_half, flags)
        if flags[FL_BAD_ROWS]:
            raise blowup_error(flags, dev.step + 1)

    def step(dev, thermo):
        if _stale_cells(dev, memo):
            dev.rebuild()
        sweep(dev, 0.5 * dt if strang else dt, False)
        kick(dev, 0.5 * dt)
        drift(dev, dt)
        dev.rebuild()
        dev.compute_forces(dev.vel, False, thermo)
        kick(dev, 0.5 * dt)
        if strang:
            sweep(dev, 0.5 * dt, True)
        memo["pos"] = dev.pos

    return step


def make_dpde_step(dev, sim):
    """The GPU step of ``dpde_shardlow``, ``dpde_metropolis`` and ``dpde_ser``.

    As :mod:`dissipy.dynamics.dpde`: Verlet with the conservative forces, then the DPDE
    sweep (or the SER step) at noise level ``dev.step``, then the integrator's own
    ``check`` on the counters (the CPU's errors). The internal energies are the device field
    ``internal_energy`` (the State's). ``projection=True`` is refused (it needs the total
    energy at every step: CPU only).
    """
    integ = sim.integrator
    if getattr(integ, "projection", False):
        raise InputError(f"device = \"gpu\": {integ.name} with projection = true has no GPU "
                         "path; use projection = false or device = \"cpu\"", param="device")
    if "internal_energy" not in dev.fields:
        dev.add_field("internal_energy", sim.state.internal_energy, "internal_energy")
    dt = float(integ.timestep)
    gaussian = bool(integ.thermostat.gaussian)
    de = cuda.to_device(np.ascontiguousarray(integ.params, np.float64))
    with_perp = _any_perp(integ.params)
    laws = _law_arrays(integ.law_kind, integ.law_row, integ.law_table)
    schedule = sweep_schedule(dev.ncell, dev.periodic)
    ser = integ.name == "dpde_ser"
    scheme = -1 if ser else int(integ.scheme)

    class _At:  # what the integrator's check reads of the simulation: the step
        step = 0

    at = _At()

    def step(dev, thermo):
        kick(dev, 0.5 * dt)
        drift(dev, dt)
        dev.rebuild()
        dev.compute_forces(dev.vel, False, thermo)
        kick(dev, 0.5 * dt)
        args = (dev.pos, dev.vel, dev.inv_mass, dev.typeid, dev.tags, dev.cell_start,
                dev.stencil, dev.shift, schedule, de, dev.fields["internal_energy"]) + laws + (
                dt, dev.seed, dev.step, gaussian)
        if ser:
            ser_step_gpu(*args, integ.counters, with_perp)
        else:
            dpde_sweep_gpu(*args, scheme, integ.counters, with_perp)
        at.step = dev.step
        integ.check(at)

    return step
