"""The sequential SDPD fluctuation/dissipation sweep (Shardlow-like, optionally Metropolized).

Pairs are visited in the order of the list's schedule, as the DPD/DPDE sweeps
(:mod:`dissipy.forces.sweep`: colour by colour, task by task, row by row, partner by
partner); each pair sees the velocities and internal energies already updated by the pairs
before it, and the densities of the last conservative step (positions do not move in a
sweep). Noise: :mod:`dissipy.sdpd.noise` (``STREAM_SDPD_MECH`` along ``e_ij``, three Ziggurat
streams for the perpendicular vector) at level ``step``, counted by the pair's tags;
Metropolis uniforms on ``STREAM_SDPD_ACCEPT``.
Results depend neither on the storage order nor on the thread count.

Per pair (formulas :mod:`dissipy.sdpd.pair`):

* ``SDPD_SSA``: the S1 step of the pair at frozen coefficients
  (:func:`dissipy.forces.dpde_pair.ssa_mech_pair`); each partner receives half the loss
  of kinetic energy, so energy and momentum are conserved to round-off. A move that would
  leave an internal energy outside its equation of state's domain is not applied and is
  counted (``CNT_MECH_NEGATIVE``).
* ``SDPD_METROPOLIS``: exact OU proposal at frozen coefficients, Metropolis–Hastings test
  against ``exp(S_i + S_j)/(T_i T_j)`` with the reverse proposal at the proposed state
  (Faure & Stoltz 2018); invalid proposals are rejected.

Counters: the DPDE layout (:mod:`dissipy.forces.dpde_pair`); ``CNT_INVALID`` counts pairs
met with an invalid state or ``d_ij >= 1``.
"""

import functools
import math

import numba as nb
import numpy as np

from ..forces.dpde_pair import (CNT_FIRST_TAG, CNT_INVALID, CNT_MECH_MOVES, CNT_MECH_NEGATIVE,
                                CNT_MECH_REJECTED, perp_ou_move, ssa_mech_pair)
from ..forces.partners import gather_partners
from ..kernels import named_after, specialised
from ..random.batch import block_uniform, pair_blocks
from ..random.philox import STREAM_SDPD_ACCEPT
from .eos_kernels import (any_table, closed_entropy, closed_state, eos_entropy, eos_linear_energy,
                          eos_state)
from .noise import block_pair_noise, row_blocks
from .pair import fd_coefficients, frozen_ou, log_target, pair_chi

SDPD_SSA, SDPD_METROPOLIS = 0, 1
VISC_ETA, VISC_ZETA = 0, 1


@nb.njit(inline="always")
def _valid(T, C, frozen):
    return T > 0.0 and T < math.inf and (frozen or C > 0.0)



def _eos_helpers(TABLE):
    """The pair-move helpers of the sweeps that evaluate the equations of state, for the
    closure constant ``TABLE``: with ``TABLE`` false they call the closed-form dispatch
    (:func:`.eos_kernels.closed_state`, ``closed_entropy``), which does not compile the
    table branch (for runs whose laws are all closed forms; the same operations, so the
    same bits). Returns ``(_temperature, row_state, _metropolis_move, _ssa_move)``."""
    state_fn = eos_state if TABLE else closed_state
    entropy_fn = eos_entropy if TABLE else closed_entropy

    @nb.njit(inline="always")
    def _temperature(lin_c, lin_C, i, kind, row, table, masses, eps, rho, t):
        """``(T, C)`` of particle ``i`` at internal energy ``eps``: linear fast path
        ``T = (eps - eps_c)/C`` for the separable equations of state (density fixed in a sweep),
        the full inversion otherwise (NaN T when invalid)."""
        cap = lin_C[i]
        if cap > 0.0:
            T = (eps - lin_c[i]) / cap
            if not (T > 0.0 and T < math.inf):
                return math.nan, cap
            return T, cap
        T, _, C = state_fn(kind[t], row[t], table[t], masses[i], eps, rho[i])
        return T, C


    @nb.njit(inline="always")
    def row_state(lin_c, lin_C, i, kind, row, table, masses, eps_i, rho, t, entropy):
        """``(T_i, C_i, S_i)`` of the particle of a row at internal energy ``eps_i``, with
        ``t`` its entry of the equations of state: :func:`_temperature` and, when ``entropy``
        (the Metropolis schemes), ``S_i = S(eps_i, rho_i)`` [k_B] (else 0). The row prologue
        of the viscous and the conduction sweeps."""
        T_i, C_i = _temperature(lin_c, lin_C, i, kind, row, table, masses, eps_i, rho, t)
        S_i = 0.0
        if entropy:
            S_i = entropy_fn(kind[t], row[t], table[t], masses[i], eps_i, rho[i])
        return T_i, C_i, S_i


    @nb.njit(inline="always")
    def _metropolis_move(vel, unit, coef, state_i, state_j, pair, kind, row, table, masses, rho,
                         noise, uniform):
        """Proposal and test of one pair: ``(px, py, pz, delta, ok, negative, T_i', C_i', T_j',
        C_j')`` (``delta``: the loss of internal energy of each partner).

        Parameters
        ----------
        vel, unit : tuple
            ``v_ij`` and ``e_ij``.
        coef : tuple
            ``(mu_inv, chi, dt, eta, zeta)``: ``1/m_i + 1/m_j``, the pair weight, the time
            step, shear and bulk viscosity.
        state_i, state_j : tuple
            ``(eps_k, T_k, 1/C_k, S_k)``.
        pair : tuple
            ``(i, j, ti, tj, frozen_i, frozen_j)``.
        kind, row, table
            The equations of state (per type).
        masses, rho : (N,) float64
            Masses and densities. (Arrays are passed as such, not in a tuple: taken from a
            tuple inside the pair loop, each would cost a reference count per pair.)
        noise : tuple
            ``(g, x1, x2, x3)``.
        uniform : float
            The acceptance uniform.
        """
        nan = math.nan
        vx, vy, vz = vel
        ex, ey, ez = unit
        mu_inv, chi, dt, eta, zeta = coef
        g, x1, x2, x3 = noise
        eps_i, T_i, ic_i, S_i = state_i
        eps_j, T_j, ic_j, S_j = state_j
        i, j, ti, tj, fr_i, fr_j = pair
        ki, ri, tbi, m_i, rho_i = kind[ti], row[ti], table[ti], masses[i], rho[i]
        kj, rj, tbj, m_j, rho_j = kind[tj], row[tj], table[tj], masses[j], rho[j]
        s_par, s_perp, b_i, b_j, _ = fd_coefficients(eta, zeta, T_i, T_j, ic_i, ic_j)
        k = chi * dt * mu_inv
        u = ex * vx + ey * vy + ez * vz
        a_n, var_n = frozen_ou(s_par, b_i, b_j, k)
        u1 = a_n * u + math.sqrt(var_n * mu_inv) * g
        px = (u1 - u) * ex
        py = (u1 - u) * ey
        pz = (u1 - u) * ez
        dke2 = u1 * u1 - u * u
        perp = s_perp > 0.0
        wx = wy = wz = w1x = w1y = w1z = nn = 0.0
        ap_n = 1.0
        varp_n = 1.0
        if perp:
            ap_n, varp_n = frozen_ou(s_perp, b_i, b_j, k)
            wx, wy, wz, w1x, w1y, w1z, nn = perp_ou_move(vx, vy, vz, u, ex, ey, ez, ap_n,
                                                          math.sqrt(varp_n * mu_inv), x1, x2, x3)
            px += w1x - wx
            py += w1y - wy
            pz += w1z - wz
            dke2 += (w1x * w1x + w1y * w1y + w1z * w1z) - (wx * wx + wy * wy + wz * wz)
        mu = 1.0 / mu_inv
        px *= mu
        py *= mu
        pz *= mu
        delta = 0.25 * mu * dke2
        if not (var_n > 0.0):
            return px, py, pz, delta, False, False, nan, nan, nan, nan
        # proposed state (a frozen partner is a bath: fixed T, entropy change -delta/T)
        if fr_i:
            T1i, C1i, S1i = T_i, nan, S_i - delta / T_i
        else:
            T1i, _, C1i = state_fn(ki, ri, tbi, m_i, eps_i - delta, rho_i)
            S1i = entropy_fn(ki, ri, tbi, m_i, eps_i - delta, rho_i)
        if fr_j:
            T1j, C1j, S1j = T_j, nan, S_j - delta / T_j
        else:
            T1j, _, C1j = state_fn(kj, rj, tbj, m_j, eps_j - delta, rho_j)
            S1j = entropy_fn(kj, rj, tbj, m_j, eps_j - delta, rho_j)
        if not (_valid(T1i, C1i, fr_i) and _valid(T1j, C1j, fr_j)):
            return px, py, pz, delta, False, True, nan, nan, nan, nan
        jc_i = 0.0 if fr_i else 1.0 / C1i
        jc_j = 0.0 if fr_j else 1.0 / C1j
        r_par, r_perp, c_i, c_j, d1 = fd_coefficients(eta, zeta, T1i, T1j, jc_i, jc_j)
        if not (d1 < 1.0):
            return px, py, pz, delta, False, True, nan, nan, nan, nan
        log_a = log_target(S1i, T1i, S1j, T1j) - log_target(S_i, T_i, S_j, T_j)
        a_r, var_r = frozen_ou(r_par, c_i, c_j, k)
        gr = u - a_r * u1
        log_a += 0.5 * (g * g - gr * gr / (var_r * mu_inv)) + 0.5 * math.log(var_n / var_r)
        if perp:
            ap_r, varp_r = frozen_ou(r_perp, c_i, c_j, k)
            rx = wx - ap_r * w1x
            ry = wy - ap_r * w1y
            rz = wz - ap_r * w1z
            log_a += (0.5 * (nn - (rx * rx + ry * ry + rz * rz) / (varp_r * mu_inv))
                      + math.log(varp_n / varp_r))
        ok = log_a >= 0.0 or math.log(uniform) < log_a
        return px, py, pz, delta, ok, False, T1i, C1i, T1j, C1j


    @nb.njit(inline="always")
    def _ssa_move(vel, unit, coef, state, pair, lin_c, lin_C, kind, row, table, masses, rho,
                  noise):
        """The S1 move of one pair at frozen coefficients and the partners' new ``(T, C)``:
        ``(px, py, pz, de, ok, T_i', C_i', T_j', C_j')`` (``de``: the gain of internal energy of
        each partner, :func:`dissipy.forces.dpde_pair.ssa_mech_pair`).

        Parameters
        ----------
        vel, unit : tuple
            ``v_ij`` and ``e_ij``.
        coef : tuple
            ``(mu_inv, s_par, s_perp, b_i, b_j, chi, dt)`` (:func:`.pair.fd_coefficients`).
        state : tuple
            ``(eps_i, T_i, C_i, eps_j, T_j, C_j)``.
        pair, kind, row, table, masses, rho, noise
            As in :func:`_metropolis_move`.
        lin_c, lin_C : (N,) float64
            The linear fast path of :func:`_temperature`.
        """
        mu_inv, s_par, s_perp, b_i, b_j, chi, dt = coef
        eps_i, T_i, C_i, eps_j, T_j, C_j = state
        i, j, ti, tj, fr_i, fr_j = pair
        px, py, pz, de = ssa_mech_pair(vel, unit, mu_inv, s_par, s_perp, b_i, b_j, math.sqrt(chi),
                                       dt, noise)
        T1i, C1i, T1j, C1j = T_i, C_i, T_j, C_j
        if not fr_i:
            T1i, C1i = _temperature(lin_c, lin_C, i, kind, row, table, masses, eps_i + de, rho, ti)
        if not fr_j:
            T1j, C1j = _temperature(lin_c, lin_C, j, kind, row, table, masses, eps_j + de, rho, tj)
        ok = _valid(T1i, C1i, fr_i) and _valid(T1j, C1j, fr_j)
        return px, py, pz, de, ok, T1i, C1i, T1j, C1j

    return _temperature, row_state, _metropolis_move, _ssa_move


#: the helpers with every kind of equation of state, and with the closed-form kinds only
_HELPERS = {True: _eos_helpers(True), False: _eos_helpers(False)}
_temperature, row_state, _metropolis_move, _ssa_move = _HELPERS[True]


def _sweep_task_factory(SCHEME, TABLE=True):
    """The rows of one task for the closure constants ``SCHEME`` (its branches folded) and
    ``TABLE`` (whether a law may be a table: :func:`_eos_helpers`).

    A plain call, not inlined: shared by the serial and threaded kernels, and the threaded
    kernel's ``prange`` body stays small (the cost of numba's parallel passes grows with it).
    """

    _temperature, row_state, _metropolis_move, _ssa_move = _HELPERS[TABLE]
    entropy_fn = eos_entropy if TABLE else closed_entropy

    @nb.njit(error_model="numpy")
    @named_after(scheme=SCHEME, table=int(TABLE))
    def _sweep_task(t, cells, part, geo, fields, pairs, sph, eos, params, key):
        """The rows of task ``t``, in order; its counters into row ``t`` of ``part``.

        Parameters
        ----------
        t : int
            The task; ``cells = (cell_start, task_cells)`` give its rows.
        part : (ntasks, 5) int64
            Output: the task's counters (moves, rejected, negative, invalid, first tag).
        geo, fields, sph
            The groups of :func:`_sweep_body`.
        pairs : tuple
            ``(nbr, count)``.
        eos : tuple
            ``(eps, kind, row, table, lin_c, lin_C, eos_id)``: internal energies (updated),
            the equations of state, the linear fast path of :func:`_temperature`, and the
            entry of the equations of state of each particle (``typeid``, or one entry per
            particle in reactive SDPD, :mod:`dissipy.sdpd.reactive`).
        params : tuple
            ``(visc, dt, any_perp)``: viscosities, time step, whether some pair has a
            perpendicular friction.
        key : tuple
            ``(seed, step)``: the noise key.
        """
        cell_start, task_cells = cells
        pos, L, periodic = geo
        vel, masses, inv_mass, frozen, typeid, tags = fields
        nbr, count = pairs
        cut_sq, kernel, h, rho = sph
        eps, kind, row, table, lin_c, lin_C, eos_id = eos
        visc, dt, any_perp = params
        seed, step = key
        cap = nbr.shape[1]
        hit_j = np.empty(cap, np.int64)
        hit_d = np.empty((5, cap))
        words = np.empty((4, cap), np.uint64)
        perp = np.empty((3, 4, cap if any_perp else 0), np.uint64)
        words_acc = np.empty((4, cap if SCHEME == SDPD_METROPOLIS else 0), np.uint64)
        n_mv = n_rej = n_neg = n_inv = 0
        first = -1
        for i in range(cell_start[task_cells[t, 0]], cell_start[task_cells[t, 1]]):
            ti = typeid[i]
            ei = eos_id[i]
            fr_i = frozen[i]
            mi = inv_mass[i]
            eps_i = eps[i]
            T_i, C_i, S_i = row_state(lin_c, lin_C, i, kind, row, table, masses, eps_i, rho,
                                      ei, SCHEME == SDPD_METROPOLIS)
            # pass 1: partners within the cut-off; pass 2: their noise blocks
            nh = gather_partners(i, pos, typeid, nbr, count, cut_sq, L, periodic, hit_j,
                                 hit_d)
            row_blocks(seed, step, tags[i], tags, hit_j, nh, words, perp, any_perp)
            if SCHEME == SDPD_METROPOLIS:
                pair_blocks(seed, STREAM_SDPD_ACCEPT, step, tags[i], tags, hit_j, nh,
                            words_acc)
            # pass 3: the pair moves, in list order
            for k in range(nh):
                j = hit_j[k]
                tj = typeid[j]
                ej = eos_id[j]
                fr_j = frozen[j]
                eta = visc[ti, tj, VISC_ETA]
                zeta = visc[ti, tj, VISC_ZETA]
                if (fr_i and fr_j) or (eta == 0.0 and zeta == 0.0):
                    continue
                eps_j = eps[j]
                T_j, C_j = _temperature(lin_c, lin_C, j, kind, row, table, masses, eps_j,
                                        rho, ej)
                if not (_valid(T_i, C_i, fr_i) and _valid(T_j, C_j, fr_j)):
                    n_inv += 1
                    if first < 0:
                        first = tags[i] if not _valid(T_i, C_i, fr_i) else tags[j]
                    continue
                ic_i = 0.0 if fr_i else 1.0 / C_i
                ic_j = 0.0 if fr_j else 1.0 / C_j
                r = math.sqrt(hit_d[3, k])
                inv_r = 1.0 / r
                unit = (hit_d[0, k] * inv_r, hit_d[1, k] * inv_r, hit_d[2, k] * inv_r)
                chi = pair_chi(1.0, masses[i], masses[j], rho[i], rho[j], kernel, r, h)
                mj = inv_mass[j]
                mu_inv = mi + mj
                v_ij = (vel[i, 0] - vel[j, 0], vel[i, 1] - vel[j, 1], vel[i, 2] - vel[j, 2])
                if L.shape[0] > 3:  # Lees-Edwards: the image's velocity jump
                    v_ij = (v_ij[0] + hit_d[4, k], v_ij[1], v_ij[2])
                s_par, s_perp, b_i, b_j, d = fd_coefficients(eta, zeta, T_i, T_j, ic_i,
                                                             ic_j)
                if not (d < 1.0):
                    n_inv += 1
                    if first < 0:
                        first = tags[i]
                    continue
                noise = block_pair_noise(words, perp, k, seed, step, tags[i], tags[j],
                                         s_perp > 0.0)
                n_mv += 1
                pair = (i, j, ei, ej, fr_i, fr_j)  # (the entries of their equations of state)
                if SCHEME == SDPD_SSA:
                    px, py, pz, de, ok, T1i, C1i, _, _ = _ssa_move(
                        v_ij, unit, (mu_inv, s_par, s_perp, b_i, b_j, chi, dt),
                        (eps_i, T_i, C_i, eps_j, T_j, C_j), pair, lin_c, lin_C, kind, row,
                        table, masses, rho, noise)
                    if not ok:
                        n_neg += 1
                        if first < 0:
                            first = tags[i] if not _valid(T1i, C1i, fr_i) else tags[j]
                else:
                    S_j = 0.0
                    if not fr_j:
                        S_j = entropy_fn(kind[ej], row[ej], table[ej], masses[j], eps_j,
                                          rho[j])
                    uni = block_uniform(words_acc, 0, k)
                    px, py, pz, delta, ok, neg, T1i, C1i, _, _ = _metropolis_move(
                        v_ij, unit, (mu_inv, chi, dt, eta, zeta), (eps_i, T_i, ic_i, S_i),
                        (eps_j, T_j, ic_j, S_j), pair, kind, row, table, masses, rho, noise,
                        uni)
                    de = -delta
                    if not ok:
                        n_rej += 1
                        if neg:
                            n_neg += 1
                if ok:
                    vel[i, 0] += px * mi
                    vel[i, 1] += py * mi
                    vel[i, 2] += pz * mi
                    vel[j, 0] -= px * mj
                    vel[j, 1] -= py * mj
                    vel[j, 2] -= pz * mj
                    if not fr_i:
                        eps_i += de
                        T_i, C_i = T1i, C1i
                        if SCHEME == SDPD_METROPOLIS:
                            S_i = entropy_fn(kind[ei], row[ei], table[ei], masses[i],
                                              eps_i, rho[i])
                    if not fr_j:
                        eps[j] = eps_j + de
            eps[i] = eps_i
        part[t, 0] = n_mv
        part[t, 1] = n_rej
        part[t, 2] = n_neg
        part[t, 3] = n_inv
        part[t, 4] = first

    return _sweep_task


@nb.njit(inline="always")
def linear_energies(typeid, kind, row, table, masses, rho):
    """``(c_i, C_i)`` of every particle: the linearisation ``eps ~ c_i T + C_i`` of its
    equation of state at its density (:func:`dissipy.sdpd.eos_kernels.eos_linear_energy`),
    which the sweeps use to propose moves (one pass before the colours, in ``prange``)."""
    n = typeid.shape[0]
    lin_c = np.empty(n)
    lin_C = np.empty(n)
    for i in nb.prange(n):
        t = typeid[i]
        lin_c[i], lin_C[i] = eos_linear_energy(kind[t], row[t], table[t], masses[i], rho[i])
    return lin_c, lin_C


@nb.njit(inline="always")
def fold_task_counts(part, counters, moves, rejected, negative):
    """Add the per-task counts ``part[t] = (moves, rejected, negative, invalid, first tag)``
    of a sweep to ``counters`` in task order (the same sums for any thread count):
    ``part[:, 0..2]`` go to the counters at indices ``moves``, ``rejected``, ``negative``
    (the mechanical or the conduction ones), ``part[:, 3]`` to ``CNT_INVALID``, and the
    first task's offending tag to ``CNT_FIRST_TAG`` if none is set yet."""
    first = counters[CNT_FIRST_TAG]
    for t in range(part.shape[0]):
        counters[moves] += part[t, 0]
        counters[rejected] += part[t, 1]
        counters[negative] += part[t, 2]
        counters[CNT_INVALID] += part[t, 3]
        if first < 0:
            first = part[t, 4]
    counters[CNT_FIRST_TAG] = first


def colour_task_driver(task_factory, moves, rejected, negative, *consts):
    """The one loop driver of the SDPD pair sweeps over the list's schedule (the viscous
    sweep here, the heat conduction of :mod:`.conduction`): colour by colour, the tasks of a
    colour in ``prange``, each task's rows by ``task_factory(scheme)`` (one task function per
    scheme and ``consts``, the task factory's further constants, compiled as a call of its
    own), then the per-task counts folded in task order
    (:func:`fold_task_counts`, into the counters at ``moves``, ``rejected``, ``negative``).

    Returns an inlined function ``drive(schedule, pairs, geo, fields, sph, eos, params, key,
    scheme, counters)``: ``schedule = (cell_start, task_cells, colour_start)``, ``pairs =
    (nbr, count)``, the other groups passed to the task function as they are (``scheme`` a
    constant of the kernel: the other scheme's branch is pruned).
    """
    task_ssa = task_factory(SDPD_SSA, *consts)
    task_metropolis = task_factory(SDPD_METROPOLIS, *consts)

    @nb.njit(inline="always")
    def drive(schedule, pairs, geo, fields, sph, eos, params, key, scheme, counters):
        cell_start, task_cells, colour_start = schedule
        part = np.zeros((task_cells.shape[0], 5), np.int64)
        cells = (cell_start, task_cells)
        for col in range(colour_start.shape[0] - 1):
            for t in nb.prange(colour_start[col], colour_start[col + 1]):
                if scheme == SDPD_METROPOLIS:  # pruned: scheme is a constant of the kernel
                    task_metropolis(t, cells, part, geo, fields, pairs, sph, eos, params, key)
                else:
                    task_ssa(t, cells, part, geo, fields, pairs, sph, eos, params, key)
        fold_task_counts(part, counters, moves, rejected, negative)

    return drive


_DRIVE = colour_task_driver(_sweep_task_factory, CNT_MECH_MOVES, CNT_MECH_REJECTED,
                            CNT_MECH_NEGATIVE, True)
_DRIVE_CLOSED = colour_task_driver(_sweep_task_factory, CNT_MECH_MOVES, CNT_MECH_REJECTED,
                                   CNT_MECH_NEGATIVE, False)


def _sweep_body_factory(drive):
    """The sweep body (:func:`_sweep_body`) driving the tasks with ``drive``
    (:data:`_DRIVE`, or :data:`_DRIVE_CLOSED` for closed-form laws only)."""

    @nb.njit(inline="always")
    def _sweep_body(geo, fields, nlist, sph, eos, params, key, scheme, counters):
        """The sweep over the colours and tasks of the schedule (:func:`colour_task_driver`).

        Parameters
        ----------
        geo : tuple
            ``(pos, L, periodic)``: positions, box lengths, periodic flags.
        fields : tuple
            ``(vel, masses, inv_mass, frozen, typeid, tags)``: per-particle fields (``vel``
            updated).
        nlist : tuple
            ``(nbr, count, schedule)``: the half list, its row lengths and its pair order
            ``(cell_start, task_cells, colour_start)``.
        sph : tuple
            ``(cut_sq, kernel, h, rho)``: squared cut-offs per type pair, smoothing kernel id
            and length, densities.
        eos : tuple
            ``(eps, kind, row, table, eos_id)``: internal energies (updated), equations of state
            and each particle's entry in them.
        params : tuple
            ``(visc, dt)``.
        key : tuple
            ``(seed, step)``.
        scheme : int
            A constant of the kernel (the branch is pruned).
        counters : (NCOUNTERS,) int64
            Accumulated in place.
        """
        masses = fields[1]
        nbr, count, schedule = nlist
        rho = sph[3]
        eps, kind, row, table, eos_id = eos
        visc, dt = params
        # some pair has a perpendicular friction; np.bool_, not the literal False: typed as
        # a literal first, the flag made numba compile the task function twice (for
        # Literal[bool](False) and for bool, several seconds of a cold start)
        any_perp = np.bool_(False)
        for a in range(visc.shape[0]):
            for b in range(visc.shape[1]):
                if 5.0 / 3.0 * visc[a, b, VISC_ETA] - visc[a, b, VISC_ZETA] > 0.0:
                    any_perp = True
        lin_c, lin_C = linear_energies(eos_id, kind, row, table, masses, rho)
        # (numba's parallel loops take flat tuples only: the nested groups are rebuilt here)
        drive(schedule, (nbr, count), geo, fields, sph,
               (eps, kind, row, table, lin_c, lin_C, eos_id), (visc, dt, any_perp), key, scheme,
               counters)

    return _sweep_body


_sweep_body = _sweep_body_factory(_DRIVE)
_sweep_body_closed = _sweep_body_factory(_DRIVE_CLOSED)


def sdpd_groups(pos, vel, masses, inv_mass, frozen, typeid, tags, L, periodic, nbr, count, cut_sq,
            kernel, h, rho, eps, kind, row, table, visc, dt, seed, step, schedule):
    """The argument groups of the kernel (:func:`_sweep_body`) from flat arguments."""
    return ((pos, L, periodic), (vel, masses, inv_mass, frozen, typeid, tags),
            (nbr, count, schedule), (cut_sq, kernel, h, rho), (eps, kind, row, table),
            (visc, dt), (seed, step))


def _with_eos_id(groups, typeid, eos_id):
    """The groups of :func:`sdpd_groups` with ``eos_id`` (default ``typeid``) appended to
    the ``eos`` group."""
    g = list(groups)
    g[4] = g[4] + (typeid if eos_id is None else eos_id,)
    return g


def sdpd_sweep(pos, vel, masses, inv_mass, frozen, typeid, tags, L, periodic, nbr, count,
               cut_sq, kernel, h, rho, eps, kind, row, table, visc, dt, seed, step, gaussian,
               scheme, counters, schedule, eos_id=None):
    """One SDPD fluctuation/dissipation sweep of length ``dt`` over every pair, in order.

    Parameters
    ----------
    inv_mass : (N,) float64
        ``1/m_i``, zero for frozen particles.
    frozen : (N,) bool
        Frozen (wall) particles: they do not move, their internal energy is not changed
        (a heat bath at their temperature).
    rho : (N,) float64
        Densities of the current positions [mass/length^3].
    eps : (N,) float64
        Internal energies [energy], updated in place.
    kind, row, table
        :meth:`dissipy.sdpd.eos.EquationsOfState.compile` arrays.
    visc : (nt, nt, 2) float64
        Shear and bulk viscosity of each type pair (``VISC_ETA``, ``VISC_ZETA``).
    gaussian : bool
        Unused (the SDPD noise is always Gaussian: :mod:`dissipy.sdpd.noise`); kept so that
        the sweep has the argument list of the DPD/DPDE sweeps.
    scheme : int
        ``SDPD_SSA`` or ``SDPD_METROPOLIS``.
    counters : (NCOUNTERS,) int64
        Accumulated in place (layout :mod:`dissipy.forces.dpde_pair`).
    eos_id : (N,) int64, optional
        The entry of ``kind, row, table`` of each particle (default ``typeid``; reactive
        SDPD gives one entry per particle, :func:`dissipy.sdpd.reactive.particle_eos`).

    The kernel (:func:`_sweep_kernel`) takes these arguments in the groups of
    :func:`_sweep_body`.
    """
    _sweep_kernel(int(scheme), False, any_table(kind))(
        *_with_eos_id(sdpd_groups(pos, vel, masses, inv_mass, frozen, typeid, tags, L, periodic,
                                  nbr, count, cut_sq, kernel, h, rho, eps, kind, row, table,
                                  visc, dt, seed, step, schedule), typeid, eos_id),
        counters)


def sdpd_sweep_parallel(pos, vel, masses, inv_mass, frozen, typeid, tags, L, periodic, nbr,
                        count, cut_sq, kernel, h, rho, eps, kind, row, table, visc, dt, seed,
                        step, gaussian, scheme, counters, schedule, eos_id=None):
    """:func:`sdpd_sweep` with the tasks of each colour on numba threads (same bits)."""
    _sweep_kernel(int(scheme), True, any_table(kind))(
        *_with_eos_id(sdpd_groups(pos, vel, masses, inv_mass, frozen, typeid, tags, L, periodic,
                                  nbr, count, cut_sq, kernel, h, rho, eps, kind, row, table,
                                  visc, dt, seed, step, schedule), typeid, eos_id),
        counters)


@functools.cache
def _sweep_kernel(scheme, threaded, table_law=True):
    """The compiled sweep of one scheme, serial or threaded (:mod:`dissipy.kernels`): an
    S1 run compiles no Metropolis test, and the other way round; with ``table_law`` false
    (every law a closed form, :func:`.eos_kernels.any_table`) no tabulated equation of
    state either. Arguments: the groups of :func:`_sweep_body` and ``counters``."""
    SCHEME, THREADED, TABLE = scheme, threaded, table_law

    def sdpd_sweep_kernel(geo, fields, nlist, sph, eos, params, key, counters):
        cache_key = THREADED  # noqa: F841 (dissipy.kernels: serial and threaded keys differ)
        if TABLE:
            _sweep_body(geo, fields, nlist, sph, eos, params, key, SCHEME, counters)
        else:
            _sweep_body_closed(geo, fields, nlist, sph, eos, params, key, SCHEME, counters)

    return specialised(sdpd_sweep_kernel, threaded)
