"""SER: the DPDE fluctuation/dissipation step with energy reinjection, all pairs at once.

Homman, Maillet, Roussel and Stoltz, J. Chem. Phys. 144, 024112 (2016). Unlike the
sequential sweeps of :mod:`.sweep`, every pair sees the same velocities ``v~`` (those after
the Verlet step) and the same internal temperatures, so the pairs are independent; the
accumulations of passes 1 and 2 follow the pair order of the list's schedule (colour,
task, row, partner, as the force loop of :mod:`.driver`), so :func:`ser_step_parallel`
runs the tasks of a colour on numba threads with the bits of the serial :func:`ser_step`::

    b_i   = 1/T_i(eps_i)                                   # pass 0, per particle
    f_ij  = [-gamma_ij chi^2 (e.v~_ij) dt + sigma chi sqrt(dt) G_ij] e_ij (+ perpendicular)
    dp_i  = sum_j f_ij                                     # pass 1 (f_ji = -f_ij)
    eps_i -= 1/2 sum_j f_ij . (v~_ij + dp_i/(2 m_i) - dp_j/(2 m_j))     # pass 2
    eps_i += sum_j [kappa chi^2 (b_i - b_j) dt + sqrt(2 kappa dt) chi zeta_ij]   # conduction
    p_i   = p~_i + dp_i                                    # then both applied

Pass 2 recomputes ``f_ij`` from the same noise (counter-based: a pure function of the seed,
step and tags) instead of storing per-pair arrays. Summed over particles the reinjected
energy is ``-sum_pairs f_ij . (v~_ij + dp_i/2m_i - dp_j/2m_j) = -(KE' - KE~)`` exactly
(``KE' - KE~ = sum_i dp_i . v~_i + |dp_i|^2 / 2 m_i``), so the step conserves the total
energy and momentum to round-off; the scheme as a whole conserves energy up to the Verlet
error. Internal energies may become negative (no Metropolis test): they are counted
(``CNT_MECH_NEGATIVE``) and the caller stops the run.

Noise: ``dpd_pair_noise`` on ``STREAM_DPDE_MECH`` and the conduction noise on
``STREAM_DPDE_COND`` (oriented to act on the lower tag), at level ``step``.
"""

import math

import numba as nb
import numpy as np

from ..random.batch import block_noise, pair_blocks
from ..random.dpd_noise import dpd_block_noise
from ..random.philox import STREAM_DPDE_COND, STREAM_DPDE_MECH
from ..statelaws.dispatch import inverse_temperature
from .dpde_pair import (CNT_COND_MOVES, CNT_FIRST_TAG, CNT_INVALID, CNT_MECH_MOVES,
                        CNT_MECH_NEGATIVE, conduction_pair, ser_pair_impulse,
                        valid_inverse_temperature)
from .dpde_thermostat import DE_ALPHA, DE_EXPONENT, DE_KAPPA, DE_RCUT, DE_SIGMA, DE_SIGMA_PERP
from .partners import gather_partners_plain, gather_partners_sheared, squared_cutoffs
from .thermostat import weight


@nb.njit(cache=True, error_model="numpy")
def _ser_rows(second, lo, hi, geo, fields, pairs, params, key, work):
    """Rows ``lo..hi-1`` of pass 1 (``second`` False: accumulate ``dp``) or pass 2 (``deps``).

    Parameters
    ----------
    geo, fields, key, work
        The groups of :func:`ser_step` (``key = (seed, step, gaussian)``).
    pairs : tuple
        ``(nbr, count)``: the half list and its row lengths.
    params : tuple
        ``(de, dt, with_perp)``: DPDE rows, the time step, whether some pair has a
        perpendicular noise.

    Returns the number of mechanical and conduction pair moves.
    """
    pos, L, periodic = geo
    vel, inv_mass, typeid, tags = fields
    nbr, count = pairs
    de, dt, with_perp = params
    seed, step, gaussian = key
    beta, dp, deps = work
    n_mech = 0
    n_cond = 0
    # per-task buffers: the partners within the cut-off of one row and their noise blocks
    cap = nbr.shape[1]
    hit_j = np.empty(cap, np.int64)
    hit_d = np.empty((5, cap))
    words = np.empty((4, cap), np.uint64)
    words_cond = np.empty((4, cap), np.uint64)
    cut_sq = squared_cutoffs(de, DE_RCUT)
    any_kappa = False
    for a in range(de.shape[0]):
        for b in range(de.shape[1]):
            if de[a, b, DE_KAPPA] > 0.0:
                any_kappa = True
    for i in range(lo, hi):
        ti = typeid[i]
        mi = inv_mass[i]
        tag_i = tags[i]
        b_i = beta[i]
        # pass a: the listed partners within the cut-off, in list order
        if L.shape[0] > 3:  # (the branch here: see gather_partners' docstring)
            nh = gather_partners_sheared(i, pos, typeid, nbr, count, cut_sq, L, periodic,
                                         hit_j, hit_d)
        else:
            nh = gather_partners_plain(i, pos, typeid, nbr, count, cut_sq, L, periodic, hit_j,
                                       hit_d)
        # pass b: their noise blocks at once (SIMD Philox, dissipy.random.batch)
        pair_blocks(seed, STREAM_DPDE_MECH, step, tag_i, tags, hit_j, nh, words)
        if second and any_kappa:
            pair_blocks(seed, STREAM_DPDE_COND, step, tag_i, tags, hit_j, nh, words_cond)
        # pass c: the pair terms
        for k in range(nh):
            j = hit_j[k]
            tj = typeid[j]
            rct = de[ti, tj, DE_RCUT]
            dx = hit_d[0, k]
            dy = hit_d[1, k]
            dz = hit_d[2, k]
            r = math.sqrt(hit_d[3, k])
            chi = weight(r, rct, de[ti, tj, DE_EXPONENT])
            ex = dx / r
            ey = dy / r
            ez = dz / r
            vx = vel[i, 0] - vel[j, 0]
            if L.shape[0] > 3:  # Lees-Edwards: the image's velocity jump
                vx += hit_d[4, k]
            vy = vel[i, 1] - vel[j, 1]
            vz = vel[i, 2] - vel[j, 2]
            sigma = de[ti, tj, DE_SIGMA]
            sperp = de[ti, tj, DE_SIGMA_PERP]
            if sigma > 0.0 or sperp > 0.0:
                g, x1, x2, x3 = dpd_block_noise(words, k, seed, STREAM_DPDE_MECH, step, tag_i,
                                                tags[j], gaussian, with_perp and sperp > 0.0)
                fx, fy, fz = ser_pair_impulse((vx, vy, vz), (ex, ey, ez), sigma, sperp, b_i,
                                              beta[j], chi, dt, (g, x1, x2, x3))
                n_mech += 1
                if not second:
                    dp[i, 0] += fx
                    dp[i, 1] += fy
                    dp[i, 2] += fz
                    dp[j, 0] -= fx
                    dp[j, 1] -= fy
                    dp[j, 2] -= fz
                else:
                    mj = inv_mass[j]
                    # -1/2 f_ij . (v~_ij + dp_i/(2 m_i) - dp_j/(2 m_j)) to each partner
                    h = -0.5 * (fx * (vx + 0.5 * (dp[i, 0] * mi - dp[j, 0] * mj))
                                + fy * (vy + 0.5 * (dp[i, 1] * mi - dp[j, 1] * mj))
                                + fz * (vz + 0.5 * (dp[i, 2] * mi - dp[j, 2] * mj)))
                    deps[i] += h
                    deps[j] += h
            kappa = de[ti, tj, DE_KAPPA]
            if second and kappa > 0.0:
                zeta = block_noise(words_cond, k, seed, STREAM_DPDE_COND, step, tag_i, tags[j],
                                   gaussian)
                if tag_i > tags[j]:
                    zeta = -zeta
                d = conduction_pair(kappa, de[ti, tj, DE_ALPHA], chi, dt, b_i, beta[j], zeta)
                deps[i] += d
                deps[j] -= d
                n_cond += 1
    return n_mech, n_cond


def _ser_factory():
    """The body of :func:`ser_step` and :func:`ser_step_parallel`."""

    @nb.njit(inline="always")
    def _ser_pass(second, geo, fields, nlist, params, key, work):
        """One pass over the tasks, colour by colour; returns its number of pair moves."""
        # (numba's parallel loops take flat tuples only: the schedule is unpacked here)
        nbr, count, schedule = nlist
        cell_start, task_cells, colour_start = schedule
        pairs = (nbr, count)
        ntask = task_cells.shape[0]
        moves = np.zeros(ntask, np.int64)
        for col in range(colour_start.shape[0] - 1):
            for t in nb.prange(colour_start[col], colour_start[col + 1]):
                n_mech, n_cond = _ser_rows(second, cell_start[task_cells[t, 0]],
                                           cell_start[task_cells[t, 1]], geo, fields, pairs,
                                           params, key, work)
                moves[t] = n_cond if second else n_mech
        return moves.sum()

    @nb.njit(inline="always")
    def body(geo, fields, nlist, thermo, key, dpde, work, counters):
        """The SER step; the groups as in :func:`ser_step`."""
        pos = geo[0]
        vel, inv_mass, typeid, tags = fields
        de, dt = thermo
        eps, law_kind, law_row, law_table = dpde
        beta, dp, deps = work
        n = pos.shape[0]
        # pass 0, per particle (on threads: integer counts only, order-free)
        invalid = 0
        for i in nb.prange(n):
            ti = typeid[i]
            beta[i] = inverse_temperature(law_kind[ti], law_row[ti], law_table[ti], eps[i])
            if not valid_inverse_temperature(beta[i]):
                invalid += 1
            dp[i, 0] = 0.0
            dp[i, 1] = 0.0
            dp[i, 2] = 0.0
            deps[i] = 0.0
        if invalid:
            counters[CNT_INVALID] += invalid
            if counters[CNT_FIRST_TAG] < 0:
                for i in range(n):
                    if not valid_inverse_temperature(beta[i]):
                        counters[CNT_FIRST_TAG] = tags[i]
                        break
            return
        with_perp = False
        for a in range(de.shape[0]):
            for b in range(de.shape[1]):
                if de[a, b, DE_SIGMA_PERP] > 0.0:
                    with_perp = True
        params = (de, dt, with_perp)
        n_mech = _ser_pass(False, geo, fields, nlist, params, key, work)
        n_cond = _ser_pass(True, geo, fields, nlist, params, key, work)
        negative = 0
        for i in nb.prange(n):
            mi = inv_mass[i]
            vel[i, 0] += dp[i, 0] * mi
            vel[i, 1] += dp[i, 1] * mi
            vel[i, 2] += dp[i, 2] * mi
            eps[i] += deps[i]
            if not eps[i] > 0.0:
                negative += 1
        counters[CNT_MECH_MOVES] += n_mech
        counters[CNT_COND_MOVES] += n_cond
        counters[CNT_MECH_NEGATIVE] += negative
        if negative and counters[CNT_FIRST_TAG] < 0:
            for i in range(n):
                if not eps[i] > 0.0:
                    counters[CNT_FIRST_TAG] = tags[i]
                    break

    return body, _ser_pass


_SER, _SER_PASS = _ser_factory()


@nb.njit(cache=True, error_model="numpy")
def ser_pass_kernel(second, geo, fields, nlist, params, key, work):
    """Pass 1 (``second`` False: ``dp``) or 2 (``deps``) of SER alone over ``nlist``'s
    schedule, adding to ``work`` (not zeroed); returns its pair moves. A distributed run
    calls it colour by colour (:meth:`dissipy.parallel.Domain.ser_step`)."""
    return _SER_PASS(second, geo, fields, nlist, params, key, work)


@nb.njit(cache=True, parallel=True, error_model="numpy")
def ser_pass_parallel_kernel(second, geo, fields, nlist, params, key, work):
    """:func:`ser_pass_kernel` with the tasks of a colour on numba threads (same bits)."""
    return _SER_PASS(second, geo, fields, nlist, params, key, work)


@nb.njit(cache=True, error_model="numpy")
def ser_step_kernel(geo, fields, nlist, thermo, key, dpde, work, counters):
    """The serial SER kernel (groups: :func:`ser_step`)."""
    _SER(geo, fields, nlist, thermo, key, dpde, work, counters)


@nb.njit(cache=True, parallel=True, error_model="numpy")
def ser_step_parallel_kernel(geo, fields, nlist, thermo, key, dpde, work, counters):
    """The threaded SER kernel (groups: :func:`ser_step`)."""
    _SER(geo, fields, nlist, thermo, key, dpde, work, counters)


def _ser_groups(pos, vel, inv_mass, typeid, tags, L, periodic, nbr, count, de, eps, law_kind,
                law_row, law_table, dt, seed, step, gaussian, beta, dp, deps, counters,
                schedule):
    return ((pos, L, periodic), (vel, inv_mass, typeid, tags), (nbr, count, schedule),
            (de, float(dt)), (seed, step, bool(gaussian)), (eps, law_kind, law_row, law_table),
            (beta, dp, deps), counters)


def ser_step(pos, vel, inv_mass, typeid, tags, L, periodic, nbr, count, de, eps, law_kind,
             law_row, law_table, dt, seed, step, gaussian, beta, dp, deps, counters,
             schedule):
    """One SER fluctuation/dissipation step of length ``dt`` (module docstring).

    ``vel`` and ``eps`` are updated in place; ``beta`` (N,), ``dp`` (N, 3) and ``deps`` (N,)
    are work arrays (overwritten). If an internal temperature is invalid before the step,
    nothing is changed and ``CNT_INVALID`` counts the particles; internal energies that end
    ``<= 0`` are counted in ``CNT_MECH_NEGATIVE`` (``CNT_FIRST_TAG``: the first one's tag).

    ``schedule``: the list's pair order (:func:`dissipy.forces.sweep.fd_sweep`).

    The kernel (:func:`ser_step_kernel`) takes these arguments in groups: ``geo = (pos, L,
    periodic)``, ``fields = (vel, inv_mass, typeid, tags)``, ``nlist = (nbr, count,
    schedule)``, ``thermo = (de, dt)``, ``key = (seed, step, gaussian)``, ``dpde = (eps,
    law_kind, law_row, law_table)``, ``work = (beta, dp, deps)`` and ``counters``.
    """
    ser_step_kernel(*_ser_groups(pos, vel, inv_mass, typeid, tags, L, periodic, nbr, count, de,
                                 eps, law_kind, law_row, law_table, dt, seed, step, gaussian,
                                 beta, dp, deps, counters, schedule))


def ser_step_parallel(pos, vel, inv_mass, typeid, tags, L, periodic, nbr, count, de, eps,
                      law_kind, law_row, law_table, dt, seed, step, gaussian, beta, dp, deps,
                      counters, schedule):
    """:func:`ser_step` with the tasks of each colour on numba threads (same result)."""
    ser_step_parallel_kernel(*_ser_groups(pos, vel, inv_mass, typeid, tags, L, periodic, nbr,
                                          count, de, eps, law_kind, law_row, law_table, dt,
                                          seed, step, gaussian, beta, dp, deps, counters,
                                          schedule))
