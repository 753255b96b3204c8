"""SER for SDPD: the fluctuation/dissipation step with energy reinjection, all pairs at once.

The scheme of Homman, Maillet, Roussel & Stoltz (J. Chem. Phys. 144, 024112 (2016)) for
DPDE (:mod:`dissipy.forces.ser`), with the SDPD pair coefficients of :mod:`.pair`. Every
pair sees the same velocities ``v~`` and the same temperatures and heat capacities (of the
state at the start of the step), so the pairs are independent and the loop is parallel
without changing the result; the accumulations follow the list's schedule::

    T_i, C_i from (eps_i, rho_i)                                    # pass 0, per particle
    f_ij = [-gamma_par u dt + sigma_par sqrt(dt) G] e + [-gamma_perp dt w + sigma_perp
           sqrt(dt) (I - e e) x]      (u = e . v~_ij, w = (I - e e) v~_ij)
    dp_i = sum_j f_ij                                               # pass 1
    eps_i -= 1/2 sum_j f_ij . (v~_ij + dp_i/(2 m_i) - dp_j/(2 m_j))  # pass 2 (reinjection)
    p_i = p~_i + dp_i

Summed over particles the reinjected energy is minus the exact change of kinetic energy,
so energy and momentum are conserved to round-off. The noise (:mod:`dissipy.sdpd.noise`, at
level ``step``, counted by the tags) is drawn again in pass 2 rather than stored. An
internal energy leaving its equation of state's domain is counted (``CNT_MECH_NEGATIVE``);
the caller stops the run. Frozen particles (``1/m = 0``) neither move nor change energy.
"""

import math

import numba as nb
import numpy as np

from ..forces.dpde_pair import (CNT_FIRST_TAG, CNT_INVALID, CNT_MECH_MOVES, CNT_MECH_NEGATIVE,
                                ser_pair_impulse)
from ..forces.partners import gather_partners
from .eos_kernels import eos_state
from .noise import block_pair_noise, row_blocks
from .pair import fd_coefficients, pair_chi
from .sweep import VISC_ETA, VISC_ZETA, sdpd_groups


@nb.njit(inline="always")
def _pass(second, geo, fields, nlist, sph, temps, params, key, dp, deps):
    """One pass over the tasks, colour by colour (``second``: the energy pass); returns the
    numbers of pair moves and of pairs refused (``d_ij >= 1``).

    Parameters
    ----------
    geo, fields, nlist, sph, params, key
        The groups of :func:`sdpd_ser`.
    temps : tuple
        ``(T, icap)``: temperatures and ``1/C`` (0 for frozen particles) at the start.
    dp : (N, 3) float64
        Impulses: accumulated in the first pass, read in the second.
    deps : (N,) float64
        Internal energy changes (second pass). (``dp`` and ``deps`` are written in the
        ``prange`` body, so they are not passed in a tuple built by the caller: numba's
        parallel passes would drop the stores.)
    """
    pos, L, periodic = geo
    vel, masses, inv_mass, frozen, typeid, tags = fields
    nbr, count, schedule = nlist
    cut_sq, kernel, h, rho = sph
    T, icap = temps
    visc, dt = params
    seed, step = key
    cell_start, task_cells, colour_start = schedule
    ntask = task_cells.shape[0]
    moves = np.zeros((ntask, 2), np.int64)   # pair moves, pairs refused (d_ij >= 1)
    cap = nbr.shape[1]
    for col in range(colour_start.shape[0] - 1):
        for t in nb.prange(colour_start[col], colour_start[col + 1]):
            hit_j = np.empty(cap, np.int64)
            hit_d = np.empty((5, cap))
            words = np.empty((4, cap), np.uint64)
            perp = np.empty((3, 4, cap), np.uint64)
            nm = nr = 0
            for i in range(cell_start[task_cells[t, 0]], cell_start[task_cells[t, 1]]):
                ti = typeid[i]
                nh = gather_partners(i, pos, typeid, nbr, count, cut_sq, L, periodic, hit_j,
                                     hit_d)
                row_blocks(seed, step, tags[i], tags, hit_j, nh, words, perp, True)
                for k in range(nh):
                    j = hit_j[k]
                    tj = typeid[j]
                    eta = visc[ti, tj, VISC_ETA]
                    zeta = visc[ti, tj, VISC_ZETA]
                    if (frozen[i] and frozen[j]) or (eta == 0.0 and zeta == 0.0):
                        continue
                    s_par, s_perp, b_i, b_j, d = fd_coefficients(eta, zeta, T[i], T[j],
                                                                 icap[i], icap[j])
                    if not (d < 1.0):
                        nr += 1
                        continue
                    r = math.sqrt(hit_d[3, k])
                    ex = hit_d[0, k] / r
                    ey = hit_d[1, k] / r
                    ez = hit_d[2, k] / r
                    chi = pair_chi(1.0, masses[i], masses[j], rho[i], rho[j], kernel, r, h)
                    vx = vel[i, 0] - vel[j, 0]
                    if L.shape[0] > 3:  # Lees-Edwards: the image's velocity jump
                        vx += hit_d[4, k]
                    vy = vel[i, 1] - vel[j, 1]
                    vz = vel[i, 2] - vel[j, 2]
                    g, x1, x2, x3 = block_pair_noise(words, perp, k, seed, step, tags[i],
                                                     tags[j], s_perp > 0.0)
                    fx, fy, fz = ser_pair_impulse((vx, vy, vz), (ex, ey, ez), s_par, s_perp,
                                                  b_i, b_j, math.sqrt(chi), dt, (g, x1, x2, x3))
                    if not second:
                        nm += 1
                        dp[i, 0] += fx
                        dp[i, 1] += fy
                        dp[i, 2] += fz
                        dp[j, 0] -= fx
                        dp[j, 1] -= fy
                        dp[j, 2] -= fz
                    else:
                        hi_ = 0.5 * inv_mass[i]
                        hj_ = 0.5 * inv_mass[j]
                        de = -0.5 * (fx * (vx + dp[i, 0] * hi_ - dp[j, 0] * hj_)
                                     + fy * (vy + dp[i, 1] * hi_ - dp[j, 1] * hj_)
                                     + fz * (vz + dp[i, 2] * hi_ - dp[j, 2] * hj_))
                        deps[i] += de
                        deps[j] += de
            moves[t, 0] = nm
            moves[t, 1] = nr
    return moves[:, 0].sum(), moves[:, 1].sum()


@nb.njit(inline="always")
def _start_body(fields, rho, eos, T, icap, bad):
    """Pass 0: ``T_i`` and ``1/C_i`` (0 for frozen particles) of every row; ``bad[i]``: an
    invalid state (``T_i`` not in ``(0, inf)`` or ``C_i <= 0`` for a mobile particle)."""
    vel, masses, inv_mass, frozen, typeid, tags = fields
    eps, kind, row, table = eos
    for i in nb.prange(eps.shape[0]):
        t = typeid[i]
        Ti, _, Ci = eos_state(kind[t], row[t], table[t], masses[i], eps[i], rho[i])
        T[i] = Ti
        icap[i] = 0.0 if frozen[i] else 1.0 / Ci
        bad[i] = not (Ti > 0.0 and Ti < math.inf and (frozen[i] or Ci > 0.0))


@nb.njit(inline="always")
def _apply_body(fields, rho, eos, dp, deps, bad):
    """``p_i += dp_i``, ``eps_i += deps_i`` on every mobile row; ``bad[i]``: the new internal
    energy lies outside the equation of state's domain."""
    vel, masses, inv_mass, frozen, typeid, tags = fields
    eps, kind, row, table = eos
    for i in range(eps.shape[0]):
        bad[i] = False
        if frozen[i]:
            continue
        for a in range(3):
            vel[i, a] += dp[i, a] * inv_mass[i]
        e = eps[i] + deps[i]
        t = typeid[i]
        Ti, _, _ = eos_state(kind[t], row[t], table[t], masses[i], e, rho[i])
        eps[i] = e
        bad[i] = not (Ti > 0.0 and Ti < math.inf)


@nb.njit(inline="always")
def _count_bad(bad, tags, counters, slot):
    """Add the rows flagged in ``bad`` to ``counters[slot]`` (the first one's tag to
    ``CNT_FIRST_TAG`` if unset); returns their number."""
    nbad = 0
    for i in range(bad.shape[0]):
        if bad[i]:
            nbad += 1
            if counters[CNT_FIRST_TAG] < 0:
                counters[CNT_FIRST_TAG] = tags[i]
    counters[slot] += nbad
    return nbad


@nb.njit(inline="always")
def _ser_body(geo, fields, nlist, sph, eos, params, key, counters):
    """The SDPD SER step; the groups as in :func:`sdpd_ser`."""
    tags = fields[5]
    rho = sph[3]
    n = geo[0].shape[0]
    T = np.empty(n)
    icap = np.empty(n)
    bad = np.zeros(n, np.bool_)
    _start_body(fields, rho, eos, T, icap, bad)
    if _count_bad(bad, tags, counters, CNT_INVALID) > 0:
        return
    dp = np.zeros((n, 3))
    deps = np.zeros(n)
    temps = (T, icap)
    nm, nr = _pass(False, geo, fields, nlist, sph, temps, params, key, dp, deps)
    counters[CNT_MECH_MOVES] += nm
    counters[CNT_INVALID] += nr
    _pass(True, geo, fields, nlist, sph, temps, params, key, dp, deps)
    _apply_body(fields, rho, eos, dp, deps, bad)
    _count_bad(bad, tags, counters, CNT_MECH_NEGATIVE)


@nb.njit(cache=True, error_model="numpy")
def sdpd_ser_kernel(geo, fields, nlist, sph, eos, params, key, counters):
    """The serial SDPD SER kernel (groups: :func:`sdpd_ser`)."""
    _ser_body(geo, fields, nlist, sph, eos, params, key, counters)


@nb.njit(cache=True, parallel=True, error_model="numpy")
def sdpd_ser_parallel_kernel(geo, fields, nlist, sph, eos, params, key, counters):
    """The threaded SDPD SER kernel (groups: :func:`sdpd_ser`)."""
    _ser_body(geo, fields, nlist, sph, eos, params, key, counters)


# ---------------------------------------------------- the same step in pieces (MPI ranks)
@nb.njit(cache=True, error_model="numpy")
def sdpd_ser_start(fields, rho, eos, T, icap, bad):
    """Pass 0 of :func:`sdpd_ser` alone (:func:`_start_body`): a distributed run counts the
    flagged rows it owns."""
    _start_body(fields, rho, eos, T, icap, bad)


@nb.njit(cache=True, error_model="numpy")
def sdpd_ser_pass_kernel(second, geo, fields, nlist, sph, temps, params, key, dp, deps):
    """Pass 1 (``second`` False) or 2 of :func:`sdpd_ser` over ``nlist``'s schedule (one
    colour of a rank's tasks); returns ``(pair moves, pairs refused)``."""
    return _pass(second, geo, fields, nlist, sph, temps, params, key, dp, deps)


@nb.njit(cache=True, parallel=True, error_model="numpy")
def sdpd_ser_pass_parallel_kernel(second, geo, fields, nlist, sph, temps, params, key, dp,
                                  deps):
    """:func:`sdpd_ser_pass_kernel` with the tasks on numba threads (same bits)."""
    return _pass(second, geo, fields, nlist, sph, temps, params, key, dp, deps)


@nb.njit(cache=True, error_model="numpy")
def sdpd_ser_apply(fields, rho, eos, dp, deps, bad):
    """The last part of :func:`sdpd_ser` alone (:func:`_apply_body`)."""
    _apply_body(fields, rho, eos, dp, deps, bad)


def sdpd_ser(pos, vel, masses, inv_mass, frozen, typeid, tags, L, periodic, nbr, count, cut_sq,
             kernel, h, rho, eps, kind, row, table, visc, dt, seed, step, counters, schedule):
    """One SER fluctuation/dissipation step of length ``dt`` (arguments as
    :func:`dissipy.sdpd.sweep.sdpd_sweep`, without ``gaussian`` and ``scheme``).

    Pairs with ``d_ij >= 1`` are skipped and counted (``CNT_INVALID``); an invalid state at
    the start is counted there too and nothing is changed.

    The kernel (:func:`sdpd_ser_kernel`) takes the arguments in groups: ``geo = (pos, L,
    periodic)``, ``fields = (vel, masses, inv_mass, frozen, typeid, tags)``, ``nlist = (nbr,
    count, schedule)``, ``sph = (cut_sq, kernel, h, rho)``, ``eos = (eps, kind, row,
    table)``, ``params = (visc, dt)``, ``key = (seed, step)`` and ``counters``
    (:func:`dissipy.sdpd.sweep.sdpd_groups`).
    """
    sdpd_ser_kernel(*sdpd_groups(pos, vel, masses, inv_mass, frozen, typeid, tags, L, periodic, nbr,
                             count, cut_sq, kernel, h, rho, eps, kind, row, table, visc, dt,
                             seed, step, schedule), counters)


def sdpd_ser_parallel(pos, vel, masses, inv_mass, frozen, typeid, tags, L, periodic, nbr, count,
                      cut_sq, kernel, h, rho, eps, kind, row, table, visc, dt, seed, step,
                      counters, schedule):
    """:func:`sdpd_ser` with the tasks of each colour on numba threads (same bits)."""
    sdpd_ser_parallel_kernel(*sdpd_groups(pos, vel, masses, inv_mass, frozen, typeid, tags, L,
                                      periodic, nbr, count, cut_sq, kernel, h, rho, eps, kind,
                                      row, table, visc, dt, seed, step, schedule), counters)
