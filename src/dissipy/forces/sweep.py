"""Sequential pairwise fluctuation/dissipation sweep over a half neighbour list.

Pairs are visited in the order of the list's schedule
(:attr:`dissipy.neighbor.verlet.NeighborList.schedule`): colour by colour, task by task
within a colour (a task is an x-row of cells, :func:`dissipy.neighbor.cells.cell_colouring`),
row by row within a task (rows are sorted by (cell, tag)), listed partner by listed partner
within a row; each pair sees the velocities (and, for DPDE, the internal energies) already
updated by the pairs before it. This order depends only on positions and tags, not on how
the user stored the particles, nor on the thread count: the tasks of one colour share no
particle, so :func:`fd_sweep_parallel` and :func:`dpde_sweep_parallel` run them on numba
threads (``prange``) and every particle still sees its pair updates in the same order
(the parallel Shardlow sweep of Larentzos et al., Comput. Phys. Commun. 185, 1987 (2014),
with the colours of :mod:`dissipy.neighbor.cells`). DPDE counters are accumulated per task
and reduced in task order (:func:`dissipy.forces.driver.row_order`: the schedule of plain row
order). The noise of a pair is keyed on (seed, stream, step) and
counted by its tags (convention: :mod:`dissipy.random.dpd_noise`).

One loop driver (the loop of :func:`_sweep_factory`) serves isothermal DPD and DPDE ("DPD,
DPDE and SDPD differ in evaluators and state fields, not in loops"); the scheme id selects
the pair evaluator at compile time:

* ``SHARDLOW_S1``, ``EXACT_OU`` (isothermal DPD; :mod:`.fd_pair`), entry :func:`fd_sweep`;
* ``DPDE_SSA``, ``DPDE_METROPOLIS`` (DPDE; :mod:`.dpde_pair`), entry :func:`dpde_sweep`.
  Per pair, in this order: thermal conduction (if ``kappa > 0``), then the mechanical
  move; ``1/T`` of both partners is evaluated from their *current* internal energies
  (the composition of the elementary pair dynamics; LAMMPS freezes theta over the sweep
  instead). Counters (:data:`dissipy.forces.dpde_pair.NCOUNTERS`) accumulate attempted,
  rejected and would-be-negative moves; the kernel never raises.
"""

import functools
import math

import numba as nb
import numpy as np

from ..kernels import named_after, specialised
from ..random.batch import block_noise, block_uniform, pair_blocks
from ..random.dpd_noise import dpd_block_noise
from ..random.philox import (STREAM_DPDE_ACCEPT, STREAM_DPDE_COND, STREAM_DPDE_MECH,
                             STREAM_PETERS, STREAM_PETERS_SECOND_HALF, STREAM_SHARDLOW,
                             STREAM_SHARDLOW_SECOND_HALF)
from ..statelaws.base import NLAW, NTABLE_COLUMNS
from ..statelaws.dispatch import entropy_and_inverse_temperature, inverse_temperature
from .dpde_pair import (CNT_COND_MOVES, CNT_COND_NEGATIVE, CNT_COND_REJECTED, CNT_FIRST_TAG,
                        CNT_INVALID, CNT_MECH_MOVES, CNT_MECH_NEGATIVE, CNT_MECH_REJECTED,
                        NCOUNTERS, conduction_pair, metropolis_conduction_pair,
                        metropolis_mech_pair, ssa_mech_pair, valid_inverse_temperature)
from .dpde_thermostat import DE_ALPHA, DE_KAPPA, DE_SIGMA, DE_SIGMA_PERP
from .fd_pair import exact_ou_impulse, shardlow_s1_impulse
from .partners import (FL_BAD_ROWS, FL_PARTNER, FL_TAG, FL_WHAT, NFLAGS,
                       gather_partners_plain, gather_partners_sheared, scan_rows,
                       squared_cutoffs)
from .thermostat import (TH_EXPONENT, TH_GAMMA, TH_GAMMA_PERP, TH_RCUT, TH_SIGMA,
                         TH_SIGMA_PERP, weight)

SHARDLOW_S1, EXACT_OU, DPDE_SSA, DPDE_METROPOLIS = 0, 1, 2, 3


@nb.njit(cache=True, error_model="numpy")
def _impulse(scheme, u, mu_inv, gamma, sigma, kT, chi, dt, xi):
    if scheme == SHARDLOW_S1:
        return shardlow_s1_impulse(u, mu_inv, gamma, sigma, chi, dt, xi)
    return exact_ou_impulse(u, mu_inv, gamma, kT, chi, dt, xi)


@nb.njit(cache=True, inline="always")
def perp_impulse(scheme, e, v, u, chi, gperp, gp, mu_inv, kT, dt, x1, x2, x3):
    """The impulse in the plane perpendicular to ``e_ij`` (isothermal DPD), shared by the
    CPU sweeps and the GPU's (:mod:`dissipy.gpu.sweeps`).

    The update is linear and isotropic in the plane, so it is applied along ``a = w/|w|``
    (``w``: in-plane relative velocity) and ``b = e x a``, with the in-plane part of the
    noise vector projected on them. ``scheme``: ``SHARDLOW_S1`` or ``EXACT_OU``.
    """
    ex, ey, ez = e
    vx, vy, vz = v
    wx = vx - u * ex
    wy = vy - u * ey
    wz = vz - u * ez
    xe = x1 * ex + x2 * ey + x3 * ez
    nx = x1 - xe * ex
    ny = x2 - xe * ey
    nz = x3 - xe * ez
    wn = math.sqrt(wx * wx + wy * wy + wz * wz)
    if wn > 0.0:
        ax, ay, az = wx / wn, wy / wn, wz / wn
    else:  # any unit vector in the plane
        an = math.sqrt(ex * ex + ey * ey)
        if an == 0.0:
            ax, ay, az = 1.0, 0.0, 0.0
        else:
            ax, ay, az = ey / an, -ex / an, 0.0
    bx = ey * az - ez * ay
    by = ez * ax - ex * az
    bz = ex * ay - ey * ax
    na = nx * ax + ny * ay + nz * az
    nb_ = nx * bx + ny * by + nz * bz
    da = _impulse(scheme, wn, mu_inv, gperp, gp, kT, chi, dt, na)
    db = _impulse(scheme, 0.0, mu_inv, gperp, gp, kT, chi, dt, nb_)
    return da * ax + db * bx, da * ay + db * by, da * az + db * bz


def _sweep_factory(SCHEME, PERP=False):
    """The pair loop of every sweep, specialised on the constants ``SCHEME`` and ``PERP``.

    ``SCHEME`` and (DPD only) ``PERP`` (whether some pair has a perpendicular friction) are
    closure constants, so numba removes the branches of the other schemes before typing
    (dead-branch pruning of constant conditions): each specialisation holds only its own
    pair update. ``_rows`` (the work of one task) is a plain call, not inlined: compiled
    once per specialisation, it serves the serial and the threaded kernel
    (:func:`_fd_kernel`, :func:`_dpde_kernel`), and the threaded kernel's ``prange`` body
    stays small (measured: as fast as or faster than inlined, see docs/performance.md;
    the per-pair evaluators inside it stay ``inline="always"``). The isothermal DPD ones
    carry no DPDE code, so their compile time and machine code are those of a DPD-only
    loop. The DPDE specialisations read the perpendicular flag from the ``with_perp``
    argument. ``th`` holds DPD thermostat rows (``TH_*``) for the DPD schemes and DPDE rows
    (``DE_*``, the same slots for r_cut, sigma, sigma_perp and the exponent) for DPDE.
    The returned colour loop is inlined into the kernels, which numba caches. The loop over
    the tasks of one colour is a ``prange``: threads in the entries compiled with
    ``parallel=True``, a plain ``range`` in the serial ones; the order of the updates of
    every particle is the same either way.

    Every function of the loop takes its arguments in groups (tuples, unpacked at no cost):

    * ``geo = (pos, L, periodic)``: geometry (positions, box lengths, periodic flags);
    * ``fields = (vel, inv_mass, typeid, tags)``: per-particle fields (``vel`` updated);
    * ``nlist = (nbr, count, schedule)``: the half list, its row lengths and its pair order
      ``schedule = (cell_start, task_cells, colour_start)``;
    * ``params = (th, kT, dt, with_perp)``: parameter rows, ``k_B T`` (DPD; unused by DPDE),
      the time step and whether a DPDE pair may have a perpendicular noise;
    * ``key = (seed, stream, step, gaussian)``: the noise key;
    * ``dpde = (eps, law_kind, law_row, law_table)``: internal energies (updated) and state
      laws (DPDE only; placeholders otherwise).

    Per pair: the DPDE update (conduction, then the mechanical move; in the loop) or
    :func:`_dpd_pair` (the impulse along ``e_ij``, and :func:`perp_impulse` in the
    perpendicular plane); the per-pair helpers are inlined and take arrays as such (an
    array taken from a tuple inside the pair loop costs a reference count per pair).
    """

    @nb.njit(inline="always")
    def _dpd_pair(pair, e, v, chi, mu_inv, th, coef, words, key, tags):
        """Isothermal DPD pair: the impulse ``p`` on ``i`` (``-p`` on ``j``) of the scheme's
        step (S1 or exact OU, :mod:`.fd_pair`) along ``e_ij``, plus the perpendicular part
        when ``PERP``. ``pair = (ti, tj, h)`` (types, column in the row's buffers), ``e``,
        ``v``: ``e_ij`` and ``v_ij`` (3-tuples), ``th`` the thermostat rows,
        ``coef = (kT, dt)``, ``tags = (tag_i, tag_j)``. (Arrays are passed as such: taken
        from a tuple in the pair loop, each would cost a reference count per pair.)"""
        kT, dt = coef
        ti, tj, h = pair
        tag_i, tag_j = tags
        seed, stream, step, gaussian = key
        ex, ey, ez = e
        vx, vy, vz = v
        u = ex * vx + ey * vy + ez * vz
        gperp = th[ti, tj, TH_GAMMA_PERP] if PERP else 0.0
        xi, x1, x2, x3 = dpd_block_noise(words, h, seed, stream, step, tag_i, tag_j,
                                         gaussian, gperp > 0.0)
        dp = _impulse(SCHEME, u, mu_inv, th[ti, tj, TH_GAMMA], th[ti, tj, TH_SIGMA], kT,
                      chi, dt, xi)
        px = dp * ex
        py = dp * ey
        pz = dp * ez
        if gperp > 0.0:
            qx, qy, qz = perp_impulse(SCHEME, e, v, u, chi, gperp, th[ti, tj, TH_SIGMA_PERP],
                                      mu_inv, kT, dt, x1, x2, x3)
            px += qx
            py += qy
            pz += qz
        return px, py, pz

    @nb.njit(error_model="numpy")
    @named_after(scheme=SCHEME, perp=PERP)
    def _rows(lo, hi, geo, fields, pairs, params, key, dpde, cache):
        """Rows ``lo`` to ``hi - 1`` (one task), in order; returns the task's DPDE counters.

        The three passes of each row: gather the partners within the cut-off
        (:func:`gather_partners`), draw their noise blocks (:func:`pair_blocks`), then the
        pair updates in list order (the DPDE pair inline, or :func:`_dpd_pair`).
        ``cache`` (Metropolized DPDE): ``(s(eps_k), 1/T(eps_k))`` of every row at its current
        energy, kept up to date move by move (the values a new evaluation would give).
        """
        pos, L, periodic = geo
        vel, inv_mass, typeid, tags = fields
        nbr, count = pairs
        th, kT, dt, with_perp = params
        coef = (kT, dt)
        seed, stream, step, gaussian = key
        eps, law_kind, law_row, law_table = dpde
        # per-task buffers: the partners within the cut-off of one row and their noise blocks
        cap = nbr.shape[1]
        hit_j = np.empty(cap, np.int64)
        hit_d = np.empty((5, cap))
        words = np.empty((4, cap), np.uint64)
        ndpde = cap if SCHEME >= DPDE_SSA else 0
        words_cond = np.empty((4, ndpde), np.uint64)
        words_accept = np.empty((4, ndpde if SCHEME == DPDE_METROPOLIS else 0), np.uint64)
        cut_sq = squared_cutoffs(th, TH_RCUT)
        any_kappa = False
        if SCHEME >= DPDE_SSA:
            for a in range(th.shape[0]):
                for b in range(th.shape[1]):
                    if th[a, b, DE_KAPPA] > 0.0:
                        any_kappa = True
        # DPDE counters, kept in registers
        n_mech = n_mech_rej = n_mech_neg = n_cond = n_cond_rej = n_cond_neg = n_invalid = 0
        first_tag = -1
        # blow-up sentinel: the sum of every row's velocity and position (NaN or inf if one is)
        check = 0.0
        for i in range(lo, hi):
            ti = typeid[i]
            mi = inv_mass[i]
            tag_i = tags[i]
            # v_i (and eps_i) stay in registers while row i's pairs are processed (no pair of
            # row i touches another row's v_i, since j != i)
            vix = vel[i, 0]
            viy = vel[i, 1]
            viz = vel[i, 2]
            eps_i = 0.0
            s_i = bc_i = 0.0
            if SCHEME >= DPDE_SSA:
                eps_i = eps[i]
            if SCHEME == DPDE_METROPOLIS:
                s_i = cache[0, i]
                bc_i = cache[1, i]
            # pass 1 (positions do not change in a sweep): the listed partners within the
            # cut-off, in list order
            if L.shape[0] > 3:  # (the branch here: see gather_partners' docstring)
                nh = gather_partners_sheared(i, pos, typeid, nbr, count, cut_sq, L, periodic,
                                             hit_j, hit_d)
            else:
                nh = gather_partners_plain(i, pos, typeid, nbr, count, cut_sq, L, periodic, hit_j,
                                           hit_d)
            # pass 2: their noise blocks at once (SIMD Philox, dissipy.random.batch)
            pair_blocks(seed, stream, step, tag_i, tags, hit_j, nh, words)
            if any_kappa:
                pair_blocks(seed, STREAM_DPDE_COND, step, tag_i, tags, hit_j, nh, words_cond)
            if SCHEME == DPDE_METROPOLIS:
                pair_blocks(seed, STREAM_DPDE_ACCEPT, step, tag_i, tags, hit_j, nh,
                            words_accept)
            # pass 3: the pair updates, in list order
            for h in range(nh):
                j = hit_j[h]
                tj = typeid[j]
                rct = th[ti, tj, TH_RCUT]
                dx = hit_d[0, h]
                dy = hit_d[1, h]
                dz = hit_d[2, h]
                r = math.sqrt(hit_d[3, h])
                chi = weight(r, rct, th[ti, tj, TH_EXPONENT])
                inv_r = 1.0 / r
                e = (dx * inv_r, dy * inv_r, dz * inv_r)
                mj = inv_mass[j]
                v = (vix - vel[j, 0], viy - vel[j, 1], viz - vel[j, 2])
                if L.shape[0] > 3:  # Lees-Edwards: the image's velocity jump
                    v = (v[0] + hit_d[4, h], v[1], v[2])
                if SCHEME >= DPDE_SSA:
                    # ---------------------------------------------------------------- DPDE pair
                    # conduction (if kappa > 0), then the mechanical move
                    mu_inv = mi + mj
                    eps_j = eps[j]
                    s_j = 0.0
                    if SCHEME == DPDE_METROPOLIS:
                        b_i = bc_i
                        b_j = cache[1, j]
                        s_j = cache[0, j]
                    else:
                        b_i = inverse_temperature(law_kind[ti], law_row[ti], law_table[ti],
                                                  eps_i)
                        b_j = inverse_temperature(law_kind[tj], law_row[tj], law_table[tj],
                                                  eps_j)
                    if not (valid_inverse_temperature(b_i) and valid_inverse_temperature(b_j)):
                        n_invalid += 1
                        if first_tag < 0:
                            first_tag = tag_i if not valid_inverse_temperature(b_i) else tags[j]
                        continue
                    if SCHEME == DPDE_METROPOLIS:
                        u_mech = block_uniform(words_accept, 0, h)
                        u_cond = block_uniform(words_accept, 1, h)
                    else:
                        u_mech = u_cond = 0.5
                    kappa = th[ti, tj, DE_KAPPA]
                    if kappa > 0.0:
                        # conduction: zeta acts on the lower tag (antisymmetric noise)
                        zeta = block_noise(words_cond, h, seed, STREAM_DPDE_COND, step, tag_i,
                                           tags[j], gaussian)
                        if tag_i > tags[j]:
                            zeta = -zeta
                        n_cond += 1
                        alpha = th[ti, tj, DE_ALPHA]
                        if SCHEME == DPDE_SSA:
                            d = conduction_pair(kappa, alpha, chi, dt, b_i, b_j, zeta)
                            if eps_i + d > 0.0 and eps_j - d > 0.0:
                                eps_i += d
                                eps_j -= d
                                b_i = inverse_temperature(law_kind[ti], law_row[ti],
                                                          law_table[ti], eps_i)
                                b_j = inverse_temperature(law_kind[tj], law_row[tj],
                                                          law_table[tj], eps_j)
                            else:
                                n_cond_neg += 1
                                if first_tag < 0:
                                    first_tag = tag_i if eps_i + d <= 0.0 else tags[j]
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
                    sigma = th[ti, tj, DE_SIGMA]
                    sperp = th[ti, tj, DE_SIGMA_PERP]
                    if sigma > 0.0 or sperp > 0.0:
                        g, x1, x2, x3 = dpd_block_noise(words, h, seed, stream, step, tag_i,
                                                        tags[j], gaussian,
                                                        with_perp and sperp > 0.0)
                        n_mech += 1
                        apply = True
                        if SCHEME == DPDE_SSA:
                            px, py, pz, de_ = ssa_mech_pair(v, e, mu_inv, sigma, sperp, b_i, b_j,
                                                            chi, dt, (g, x1, x2, x3))
                            if not (eps_i + de_ > 0.0 and eps_j + de_ > 0.0):
                                apply = False
                                n_mech_neg += 1
                                if first_tag < 0:
                                    first_tag = tag_i if not eps_i + de_ > 0.0 else tags[j]
                        else:
                            px, py, pz, de_, ok, neg, c_i, c_j, sn_i, sn_j = \
                                metropolis_mech_pair(
                                    v, e, (mu_inv, sigma, sperp, chi, dt), (eps_i, b_i, s_i),
                                    (eps_j, b_j, s_j),
                                    (law_kind[ti], law_row[ti], law_table[ti]),
                                    (law_kind[tj], law_row[tj], law_table[tj]),
                                    (g, x1, x2, x3), u_mech)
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
                    if SCHEME == DPDE_METROPOLIS:
                        cache[0, j] = s_j
                        cache[1, j] = b_j
                        bc_i = b_i
                    continue
                # ------------------------------------------------------- isothermal DPD pair
                px, py, pz = _dpd_pair((ti, tj, h), e, v, chi, mi + mj, th, coef, words, key,
                                       (tag_i, tags[j]))
                vix += px * mi
                viy += py * mi
                viz += pz * mi
                vel[j, 0] -= px * mj
                vel[j, 1] -= py * mj
                vel[j, 2] -= pz * mj
            vel[i, 0] = vix
            vel[i, 1] = viy
            vel[i, 2] = viz
            if SCHEME >= DPDE_SSA:
                eps[i] = eps_i
            if SCHEME == DPDE_METROPOLIS:
                cache[0, i] = s_i
                cache[1, i] = bc_i
            # (a pair at r = 0 gives a NaN impulse)
            check += (vix + viy + viz) + (pos[i, 0] + pos[i, 1] + pos[i, 2])
        n_bad = bad_tag = bad_partner = bad_what = 0
        if not math.isfinite(check):  # cold: find the rows (the task's velocities are final)
            n_bad, bad_tag, bad_partner, bad_what = scan_rows(lo, hi, pos, vel, typeid, tags,
                                                              nbr, count, cut_sq, L, periodic)
        return (n_mech, n_mech_rej, n_mech_neg, n_cond, n_cond_rej, n_cond_neg, n_invalid,
                first_tag, n_bad, bad_tag, bad_partner, bad_what)

    @nb.njit(inline="always")
    def _task(t, ipart, cells, geo, fields, pairs, params, key, dpde, cache):
        """Run task ``t`` (the range of cells ``task_cells[t]`` of ``cells = (cell_start,
        task_cells)``); store its counters in row ``t`` of ``ipart``. ``pairs = (nbr,
        count)``."""
        cell_start, task_cells = cells
        cnt = _rows(cell_start[task_cells[t, 0]], cell_start[task_cells[t, 1]], geo, fields,
                    pairs, params, key, dpde, cache)
        for k in range(12):
            ipart[t, k] = cnt[k]

    @nb.njit(inline="always")
    def _sweep(geo, fields, nlist, params, key, dpde, counters, flags):
        """The sweep over the colours and tasks of ``nlist``'s schedule; the groups as in
        :func:`_sweep_factory`, ``counters`` (NCOUNTERS,) int64 accumulated (DPDE),
        ``flags`` (NFLAGS,) int64 the blow-up flags (:mod:`.partners`, overwritten)."""
        # (numba's parallel loops take flat tuples only: the schedule is unpacked here)
        nbr, count, schedule = nlist
        cell_start, task_cells, colour_start = schedule
        pairs = (nbr, count)
        cells = (cell_start, task_cells)
        ntask = task_cells.shape[0]
        ipart = np.zeros((ntask, 12), np.int64)
        eps, law_kind, law_row, law_table = dpde
        # Metropolized DPDE: s and 1/T of every row at its energy, updated move by move (a
        # move then evaluates the law at its two proposed energies only)
        ncache = eps.shape[0] if SCHEME == DPDE_METROPOLIS else 0
        cache = np.empty((2, ncache))
        if SCHEME == DPDE_METROPOLIS:
            typeid = fields[2]
            for k in nb.prange(ncache):
                tk = typeid[k]
                cache[0, k], cache[1, k] = entropy_and_inverse_temperature(
                    law_kind[tk], law_row[tk], law_table[tk], eps[k])
        for col in range(colour_start.shape[0] - 1):
            for t in nb.prange(colour_start[col], colour_start[col + 1]):
                _task(t, ipart, cells, geo, fields, pairs, params, key, dpde, cache)
        if SCHEME >= DPDE_SSA:
            # reduction in task order (the same for any thread count)
            first_tag = counters[CNT_FIRST_TAG]
            for t in range(ntask):
                counters[CNT_MECH_MOVES] += ipart[t, 0]
                counters[CNT_MECH_REJECTED] += ipart[t, 1]
                counters[CNT_MECH_NEGATIVE] += ipart[t, 2]
                counters[CNT_COND_MOVES] += ipart[t, 3]
                counters[CNT_COND_REJECTED] += ipart[t, 4]
                counters[CNT_COND_NEGATIVE] += ipart[t, 5]
                counters[CNT_INVALID] += ipart[t, 6]
                if first_tag < 0:
                    first_tag = ipart[t, 7]
            counters[CNT_FIRST_TAG] = first_tag
        flags[FL_BAD_ROWS] = 0
        flags[FL_TAG] = flags[FL_PARTNER] = -1
        flags[FL_WHAT] = 0
        for t in range(ntask):
            if ipart[t, 8] > 0:
                if flags[FL_BAD_ROWS] == 0:
                    flags[FL_TAG] = ipart[t, 9]
                    flags[FL_PARTNER] = ipart[t, 10]
                    flags[FL_WHAT] = ipart[t, 11]
                flags[FL_BAD_ROWS] += ipart[t, 8]

    return _sweep


_SW_S1 = _sweep_factory(SHARDLOW_S1, False)
_SW_S1_PERP = _sweep_factory(SHARDLOW_S1, True)
_SW_OU = _sweep_factory(EXACT_OU, False)
_SW_OU_PERP = _sweep_factory(EXACT_OU, True)
_SW_SSA = _sweep_factory(DPDE_SSA)
_SW_METROPOLIS = _sweep_factory(DPDE_METROPOLIS)


@functools.cache
def _fd_kernel(scheme, perp, threaded):
    """The compiled isothermal sweep for one ``(scheme, perp)``, serial or threaded.

    A specialised kernel (:mod:`dissipy.kernels`), compiled the first time a run needs it:
    numba prunes the branches of the other loops on the closure constants ``SCHEME`` and
    ``PERP`` before inlining the one left. Arguments: the groups of :func:`_sweep_factory`,
    with ``params = (th, kT, dt)``.
    """
    SCHEME, PERP, THREADED = scheme, perp, threaded

    def fd_sweep_kernel(geo, fields, nlist, params, key, flags):
        # DPDE arrays are not used by the DPD schemes (their code folds away)
        cache_key = THREADED  # noqa: F841 (dissipy.kernels: serial and threaded keys differ)
        dpde = (np.zeros(1), np.zeros(1, np.int64), np.zeros((1, NLAW)),
                np.zeros((1, 2, NTABLE_COLUMNS)))
        counters = np.zeros(NCOUNTERS, np.int64)
        th, kT, dt = params
        if SCHEME == SHARDLOW_S1:
            if PERP:
                _SW_S1_PERP(geo, fields, nlist, (th, kT, dt, True), key, dpde, counters, flags)
            else:
                _SW_S1(geo, fields, nlist, (th, kT, dt, False), key, dpde, counters, flags)
        else:
            if PERP:
                _SW_OU_PERP(geo, fields, nlist, (th, kT, dt, True), key, dpde, counters, flags)
            else:
                _SW_OU(geo, fields, nlist, (th, kT, dt, False), key, dpde, counters, flags)

    return specialised(fd_sweep_kernel, threaded)


def _fd_arguments(th, scheme, second_half):
    """``(perp, stream)``: whether some pair has a perpendicular friction, and the stream."""
    perp = bool((th[:, :, TH_GAMMA_PERP] > 0.0).any())
    if scheme == SHARDLOW_S1:
        stream = STREAM_SHARDLOW_SECOND_HALF if second_half else STREAM_SHARDLOW
    else:
        stream = STREAM_PETERS_SECOND_HALF if second_half else STREAM_PETERS
    return perp, stream


def fd_sweep(pos, vel, inv_mass, typeid, tags, L, periodic, nbr, count, th, kT, dt,
             seed, step, gaussian, scheme, second_half, schedule, flags=None):
    """Apply one fluctuation/dissipation step of length ``dt`` to every pair, in order.

    The noise stream is ``STREAM_SHARDLOW`` (S1) or ``STREAM_PETERS`` (exact OU); with
    ``second_half`` (the second half-sweep of a symmetric splitting) it is the matching
    ``*_SECOND_HALF`` stream, so the two half-sweeps of a step draw independent numbers.

    Runs the loop of :func:`_sweep_factory` specialised on compile-time constants (scheme,
    whether any pair has a perpendicular friction), so those tests fold away in the pair
    loop; only the specialisation a run uses is compiled (:func:`_fd_kernel`, which takes
    these arguments in groups).

    ``schedule`` is the list's ``(cell_start, task_cells, colour_start)``
    (:attr:`dissipy.neighbor.verlet.NeighborList.schedule`): the pair order (module
    docstring). Serial; :func:`fd_sweep_parallel` gives the same bits.

    ``flags`` (optional, ``(NFLAGS,)`` int64) receives the blow-up flags of
    :mod:`.partners` (particles found with a NaN or infinite velocity or position, e.g.
    after a pair at ``r = 0``); :func:`dissipy.forces.driver.blowup_error` reads them. The
    kernel never raises.
    """
    perp, stream = _fd_arguments(th, scheme, second_half)
    _fd_kernel(int(scheme), perp, False)(
        (pos, L, periodic), (vel, inv_mass, typeid, tags), (nbr, count, schedule),
        (th, float(kT), float(dt)), (seed, stream, step, bool(gaussian)),
        np.zeros(NFLAGS, np.int64) if flags is None else flags)


def fd_sweep_parallel(pos, vel, inv_mass, typeid, tags, L, periodic, nbr, count, th, kT, dt,
                      seed, step, gaussian, scheme, second_half, schedule, flags=None):
    """:func:`fd_sweep` with the tasks of each colour on numba threads (same result).

    ``schedule`` is required and must come from a coloured grid
    (:attr:`dissipy.neighbor.verlet.NeighborList.colourable`).
    """
    perp, stream = _fd_arguments(th, scheme, second_half)
    _fd_kernel(int(scheme), perp, True)(
        (pos, L, periodic), (vel, inv_mass, typeid, tags), (nbr, count, schedule),
        (th, float(kT), float(dt)), (seed, stream, step, bool(gaussian)),
        np.zeros(NFLAGS, np.int64) if flags is None else flags)


@functools.cache
def _dpde_kernel(scheme, threaded):
    """The compiled DPDE sweep for one scheme (SSA or Metropolized), serial or threaded
    (closure constants as in :func:`_fd_kernel`). Arguments: the groups of
    :func:`_sweep_factory`, with ``params = (de, dt, with_perp)``, ``key = (seed, step,
    gaussian)`` (the kernel adds ``STREAM_DPDE_MECH``) and ``counters``."""
    SCHEME, THREADED = scheme, threaded

    def dpde_sweep_kernel(geo, fields, nlist, dpde_params, key, dpde, counters):
        cache_key = THREADED  # noqa: F841 (dissipy.kernels: serial and threaded keys differ)
        de, dt, with_perp = dpde_params
        params = (de, 1.0, dt, with_perp)  # kT: unused by the DPDE loops
        seed, step, gaussian = key
        noise = (seed, STREAM_DPDE_MECH, step, gaussian)
        flags = np.zeros(NFLAGS, np.int64)  # (the DPDE schemes report through counters)
        if SCHEME == DPDE_SSA:
            _SW_SSA(geo, fields, nlist, params, noise, dpde, counters, flags)
        else:
            _SW_METROPOLIS(geo, fields, nlist, params, noise, dpde, counters, flags)

    return specialised(dpde_sweep_kernel, threaded)


def dpde_sweep(pos, vel, inv_mass, typeid, tags, L, periodic, nbr, count, de, eps, law_kind,
               law_row, law_table, dt, seed, step, gaussian, scheme, counters, schedule):
    """One DPDE fluctuation/dissipation (+ conduction) sweep of length ``dt``, in pair order.

    Parameters
    ----------
    de : (nt, nt, NDPDE) float64
        :meth:`dissipy.forces.DPDEThermostat.compile` rows.
    eps : (N,) float64
        Internal energies [energy], updated in place.
    law_kind, law_row, law_table
        :meth:`dissipy.statelaws.StateLaws.compile` arrays (per type).
    scheme : int
        ``DPDE_SSA`` or ``DPDE_METROPOLIS``.
    counters : (NCOUNTERS,) int64
        Accumulated in place (layout :mod:`dissipy.forces.dpde_pair`).

    Noise: the mechanical move draws ``dpd_pair_noise`` on ``STREAM_DPDE_MECH``; conduction
    ``pair_noise_fast`` on ``STREAM_DPDE_COND``, taken as acting on the particle with the
    lower tag (antisymmetric); the Metropolis uniforms are words 0 (mechanical) and 1
    (conduction) of ``pair_uniforms`` on ``STREAM_DPDE_ACCEPT``. All at level ``step``.

    SSA (not Metropolized): a move that would make an internal energy ``<= 0`` is not
    applied and is counted (``CNT_*_NEGATIVE``); the caller stops the run. Metropolized: such
    a move is rejected and counted, and the run goes on.

    ``schedule``: as :func:`fd_sweep`; :func:`dpde_sweep_parallel` gives the same bits on
    threads. The kernel (:func:`_dpde_kernel`) takes these arguments in groups.
    """
    _dpde_kernel(int(scheme), False)(*_dpde_groups(
        pos, vel, inv_mass, typeid, tags, L, periodic, nbr, count, de, eps, law_kind, law_row,
        law_table, dt, seed, step, gaussian, counters, schedule))


def dpde_sweep_parallel(pos, vel, inv_mass, typeid, tags, L, periodic, nbr, count, de, eps,
                        law_kind, law_row, law_table, dt, seed, step, gaussian, scheme,
                        counters, schedule):
    """:func:`dpde_sweep` with the tasks of each colour on numba threads (same result)."""
    _dpde_kernel(int(scheme), True)(*_dpde_groups(
        pos, vel, inv_mass, typeid, tags, L, periodic, nbr, count, de, eps, law_kind, law_row,
        law_table, dt, seed, step, gaussian, counters, schedule))


def _dpde_groups(pos, vel, inv_mass, typeid, tags, L, periodic, nbr, count, de, eps, law_kind,
                 law_row, law_table, dt, seed, step, gaussian, counters, schedule):
    """The argument groups of :func:`_dpde_kernel` from the flat arguments."""
    return ((pos, L, periodic), (vel, inv_mass, typeid, tags), (nbr, count, schedule),
            (de, float(dt), _any_perp(de)), (seed, step, bool(gaussian)),
            (eps, law_kind, law_row, law_table), counters)


def _any_perp(de):
    """Whether some DPDE pair has a perpendicular noise amplitude."""
    return bool((de[:, :, DE_SIGMA_PERP] > 0.0).any())
