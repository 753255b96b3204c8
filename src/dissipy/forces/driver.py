"""The generic pair-force loop over a half neighbour list (written once, used by every scheme).

For each listed pair within its cut-offs the driver evaluates the conservative styles
(:func:`dissipy.forces.dispatch.conservative_pair`) and, when asked, the DPD dissipative and
random forces::

    F^C_ij = F(r) e_ij
    F^D_ij = -gamma chi^2 (e.v_ij) e_ij - gamma_perp chi^2 (I - e e^T) v_ij
    F^R_ij = [sigma chi xi_ij e_ij + sigma_perp chi (I - e e^T) xi_vec_ij] / sqrt(dt)

and accumulates ``F_i += F_ij``, ``F_j -= F_ij``.
For DPDE (:func:`pair_forces_dpde`, a compile-time branch of the same loop body,
:func:`_pair_loop_factory`) the friction is
``gamma_ij = sigma^2 (1/T_i + 1/T_j) / 4`` from the internal energies and the loop also
accumulates the heating rates ``d eps_i/dt`` (:func:`dissipy.forces.dpde_pair.force_pair`
and conduction ``kappa chi^2 (1/T_i - 1/T_j) + sqrt(2 kappa) chi zeta_ij / sqrt(dt)``).
It also returns the potential energy, the virial tensor ``sum_pairs r_ij (x) F_ij`` of the
conservative forces and of all forces, and (for the configurational temperature) the sum of
the Laplacian of the potential energy.

Pair order and threads
----------------------
The loop visits the pairs in the order of the list's *schedule*
(:attr:`dissipy.neighbor.verlet.NeighborList.schedule`): colour by colour, task by task
within a colour (a task is an x-row of cells), row by row within a task (cell by cell,
then by tag), listed partner by listed partner within a row. Tasks of one colour share no
particle (:func:`dissipy.neighbor.cells.cell_colouring`), so :func:`pair_forces_parallel`
and :func:`pair_forces_dpde_parallel` run them on numba threads (``prange``) with no race,
and every force, heating rate and virial entry is summed in the same order as in the
serial :func:`pair_forces` / :func:`pair_forces_dpde`: the result is bit-identical for any
thread count and for either entry point. The potential energy, the
virial, the Laplacian and the DPDE counters are accumulated per task and reduced in task
order afterwards. Every entry point takes the schedule (one signature per kernel, so one
compilation); :func:`row_order` is the schedule of plain row order.

Each row is treated in three passes: the listed partners within the cut-off are gathered
branch-free (:func:`dissipy.forces.partners.gather_partners`), their noise blocks are drawn
at once (:func:`dissipy.random.batch.pair_blocks`, vectorised Philox), then the pair terms
are evaluated in list order. The noise values and the order are those of drawing pair by
pair: this changes the speed only.
"""

import functools
import math

import numba as nb
import numpy as np

from ..errors import SimulationError
from ..kernels import named_after, specialised
from ..random.batch import block_noise, pair_blocks
from ..random.dpd_noise import dpd_block_noise
from ..random.philox import STREAM_DPD_FORCE, STREAM_DPDE_COND, STREAM_DPDE_MECH
from ..statelaws.base import NLAW, NTABLE_COLUMNS
from ..statelaws.dispatch import inverse_temperature
from .dispatch import LJ, SOFT, conservative_pair
from .dpde_pair import (CNT_FIRST_TAG, CNT_INVALID, NCOUNTERS, force_pair,
                        valid_inverse_temperature)
from .dpde_thermostat import DE_ALPHA, DE_KAPPA
from .partners import (BAD_COINCIDENT, BAD_POSITION, FL_BAD_ROWS, FL_PARTNER, FL_TAG,
                       FL_WHAT, NFLAGS, gather_partners_plain,
                       gather_partners_sheared, scan_rows)
from .thermostat import (TH_EXPONENT, TH_GAMMA, TH_GAMMA_PERP, TH_RCUT, TH_SIGMA,
                         TH_SIGMA_PERP, weight)


def blowup_error(flags, step):
    """The :class:`~dissipy.SimulationError` that the blow-up ``flags`` of a pair kernel or
    sweep call (:data:`dissipy.forces.partners.NFLAGS`) report at ``step`` (``None`` when
    they report nothing)."""
    n = int(flags[FL_BAD_ROWS])
    if n == 0:
        return None
    tag, what = int(flags[FL_TAG]), int(flags[FL_WHAT])
    others = f" ({n - 1} more particle(s) affected)" if n > 1 else ""
    if what == BAD_COINCIDENT:
        return SimulationError(
            f"particles tag {tag} and tag {int(flags[FL_PARTNER])} are at the same position "
            f"(r = 0: their pair force has no direction, it became NaN){others}; reduce the "
            "timestep, or start from a configuration without coincident particles",
            step, kind="force")
    if what == BAD_POSITION:
        return SimulationError(
            f"the position of particle tag {tag} became NaN or infinite{others}; reduce the "
            "timestep or check the pair parameters", step, kind="nan")
    return SimulationError(
        f"the pair force on (or the velocity of) particle tag {tag} became NaN or infinite "
        f"(an overflow, or NaN velocities){others}; reduce the timestep or check the pair "
        "parameters", step, kind="force")


def row_order(n):
    """The schedule of plain row order: one task (one "cell") of all ``n`` rows, one colour.

    For calling the pair kernels on arrays that do not come from a
    :class:`~dissipy.neighbor.verlet.NeighborList` (whose :attr:`schedule` they take
    otherwise). Serial kernels only: the threaded ones need a coloured schedule.
    """
    task_cells = np.zeros((1, 2), np.int64)
    task_cells[0, 1] = 1
    return np.array([0, int(n)], np.int64), task_cells, np.array([0, 1], np.int64)


@nb.njit(inline="always")
def _dpd_pair(v, e, chi, th, pair, inv_sqrt_dt, words, key, tags):
    """Isothermal DPD dissipative + random force of one pair (stage 3 of a row).

    ``F^D + F^R = (-gamma chi^2 (e.v) + sigma chi xi / sqrt(dt)) e
    + P_perp (-gamma_perp chi^2 v + sigma_perp chi xi_vec / sqrt(dt))``, with
    ``P_perp w = w - (e.w) e``.

    Parameters
    ----------
    v : tuple
        ``v_ij = v_i - v_j`` (x, y, z).
    e : tuple
        ``e_ij`` (x, y, z).
    chi : float
        Weight ``chi(r_ij)``.
    th : (nt, nt, NTHERMO) float64
        Thermostat rows.
    pair : tuple
        ``(ti, tj, h)``: the pair's types and its column in the row's buffers.
    inv_sqrt_dt : float
        ``1/sqrt(dt)``.
    words : (4, capacity) uint64
        The row's noise blocks.
    key : tuple
        Noise key ``(seed, stream, step, gaussian)``.
    tags : tuple
        ``(tag_i, tag_j)``.

    Returns
    -------
    gx, gy, gz : float
        The force on ``i``.
    """
    vx, vy, vz = v
    ex, ey, ez = e
    ti, tj, h = pair
    tag_i, tag_j = tags
    seed, stream, step, gaussian = key
    ev = ex * vx + ey * vy + ez * vz
    gperp = th[ti, tj, TH_GAMMA_PERP]
    xi, x1, x2, x3 = dpd_block_noise(words, h, seed, stream, step, tag_i, tag_j, gaussian,
                                     gperp > 0.0)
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
    return gx, gy, gz


@nb.njit(inline="always")
def _dpde_pair(v, e, chi, th, pair, inv_sqrt_dt, words, words_cond, key, tags, mu_inv, b):
    """DPDE force and heating rates of one pair (stage 3 of a row).

    The friction ``gamma_ij = sigma^2 (b_i + b_j) / 4`` (:func:`.dpde_pair.force_pair`)
    and, when ``kappa > 0``, the conduction
    ``q = kappa chi^2 (b_i - b_j) + alpha chi zeta / sqrt(dt)`` (``zeta`` acts on the lower
    tag: antisymmetric noise).

    Parameters
    ----------
    v, e, chi, th, pair, inv_sqrt_dt, tags
        As in :func:`_dpd_pair` (``th`` holds DPDE rows).
    words, words_cond : (4, capacity) uint64
        The row's ``STREAM_DPDE_MECH`` and ``STREAM_DPDE_COND`` blocks.
    key : tuple
        Noise key ``(seed, stream, step, gaussian)`` (``stream``: the mechanical one).
    mu_inv : float
        ``1/m_i + 1/m_j``.
    b : tuple
        ``(1/T_i, 1/T_j)``.

    Returns
    -------
    gx, gy, gz : float
        The force on ``i``.
    rate_i, rate_j : float
        ``d eps_i/dt``, ``d eps_j/dt`` from this pair.
    """
    ti, tj, h = pair
    tag_i, tag_j = tags
    b_i, b_j = b
    seed, stream, step, gaussian = key
    sperp = th[ti, tj, TH_SIGMA_PERP]
    xi, x1, x2, x3 = dpd_block_noise(words, h, seed, stream, step, tag_i, tag_j, gaussian,
                                     sperp > 0.0)
    gx, gy, gz, rate = force_pair(v, e, mu_inv, th[ti, tj, TH_SIGMA], sperp, b_i, b_j, chi,
                                  inv_sqrt_dt, (xi, x1, x2, x3))
    kappa = th[ti, tj, DE_KAPPA]
    q = 0.0
    if kappa > 0.0:
        # conduction noise acts on the lower tag (antisymmetric)
        zeta = block_noise(words_cond, h, seed, STREAM_DPDE_COND, step, tag_i, tag_j,
                           gaussian)
        if tag_i > tag_j:
            zeta = -zeta
        q = (kappa * chi * chi * (b_i - b_j)
             + th[ti, tj, DE_ALPHA] * chi * zeta * inv_sqrt_dt)
    return gx, gy, gz, rate + q, rate - q


#: columns of the per-task partial sums of the force loop: energy, Laplacian, the 6 + 6
#: virial entries (conservative, dissipative + random); and the integer ones: invalid DPDE
#: pairs, their first tag, and the blow-up flags (rows, tag, partner, what)
NPART, NIPART = 14, 6


@nb.njit(cache=True)
def reduce_task_parts(part, ipart, first_tag, flags, virial):
    """Sum the per-task partial sums of a force loop in task order.

    ``part`` (ntasks, NPART), ``ipart`` (ntasks, NIPART) as the loop leaves them (rows in
    the schedule's task order; a distributed run gathers every rank's rows into that order
    first, so the sums are the same bits on any number of ranks). Writes ``virial`` (2, 6)
    and the blow-up ``flags`` (the first flagged task's particle, the count of all);
    returns ``(energy, laplacian, n_invalid, first_tag)`` (``first_tag``: the given one if
    set, else the first task's).
    """
    energy = 0.0
    laplacian = 0.0
    tot = np.zeros(12)
    n_invalid = 0
    flags[FL_BAD_ROWS] = 0
    flags[FL_TAG] = flags[FL_PARTNER] = -1
    flags[FL_WHAT] = 0
    for t in range(part.shape[0]):
        energy += part[t, 0]
        laplacian += part[t, 1]
        for k in range(12):
            tot[k] += part[t, 2 + k]
        n_invalid += ipart[t, 0]
        if first_tag < 0:
            first_tag = ipart[t, 1]
        if ipart[t, 2] > 0:
            if flags[FL_BAD_ROWS] == 0:
                flags[FL_TAG] = ipart[t, 3]
                flags[FL_PARTNER] = ipart[t, 4]
                flags[FL_WHAT] = ipart[t, 5]
            flags[FL_BAD_ROWS] += ipart[t, 2]
    for k in range(6):
        virial[0, k] = tot[k]
        virial[1, k] = tot[k] + tot[6 + k]
    return energy, laplacian, n_invalid, first_tag


def _pair_loop_factory(DPDE, STYLE, THERMOSTAT):
    """The generic pair loop, specialised on closure constants.

    ``DPDE`` selects the model (the isothermal loop carries no DPDE code), ``STYLE`` the one
    conservative style (``SOFT``, ``LJ``; ``-1``: any number of forces, dispatched pair by
    pair) and ``THERMOSTAT`` whether the DPD friction and noise act; numba folds the branches
    on them. Without the thermostat, ``_rows`` (the work of one task) is a plain call, not
    inlined: compiled once per specialisation, it serves the serial and the threaded kernel,
    and the threaded kernel's ``prange`` body stays a call (the cost of numba's parallel
    passes grows with the body); with the thermostat it is inlined (faster there, see the
    measurement below). The constants must be closure constants of ``_rows`` (arguments
    passed as constants are typed as literals but not folded). The loop over the tasks of one colour is a
    ``prange``: threads in the kernel compiled with ``parallel=True``, a plain ``range`` in
    the serial one.

    Every function of the loop takes its arguments in groups (tuples, unpacked at no cost;
    :func:`pair_forces` builds them):

    * ``geo = (pos, L, periodic)``: geometry (positions, box lengths, periodic flags);
    * ``fields = (vel, typeid, tags)``: per-particle fields;
    * ``nlist = (nbr, count, schedule)``: the half list and its pair order, ``schedule =
      (cell_start, task_cells, colour_start)``;
    * ``cons = (cut_sq, styles, prm, tables)``: the conservative forces' parameter tables;
    * ``thermo = (th, dt)``: thermostat rows and time step;
    * ``key = (seed, step, gaussian)``: the noise key (the loop adds the stream);
    * ``dpde = (inv_mass, eps, law_kind, law_row, law_table, deps, counters)``: DPDE fields,
      state laws and outputs (read, and ``deps``, ``counters`` written, only when ``DPDE``);
    * ``out = (forces, virial, flags, part, ipart, zero)``: outputs (``flags``: the blow-up
      flags ``FL_*``; ``part``/``ipart``: per-task partial sums; ``zero``: zero the forces
      first).

    An array written in a ``prange`` body must not come from a tuple built in the kernel:
    numba's parallel passes do not see that the tuple's element is the array, and drop the
    stores as dead (seen: a zero virial); tuples the kernel was given are safe.
    """

    @nb.njit(inline="always")
    def _conservative(r, r2, inv_r, ti, tj, styles, prm, tables, want_laplacian, energy,
                      laplacian):
        """Stage 3a: ``F(r)`` of the conservative styles (along ``e_ij``); adds their energy
        and Laplacian to ``energy``, ``laplacian`` (in force order) and returns all three."""
        nforces = styles.shape[0] if STYLE < 0 else 1
        fc = 0.0  # conservative F(r), along e_ij
        for k in range(nforces):
            rc = prm[k, ti, tj, 0]
            if r2 < rc * rc:
                style = styles[k] if STYLE < 0 else STYLE
                u, f, d2u = conservative_pair(style, r, prm[k, ti, tj], tables)
                energy += u
                fc += f
                if want_laplacian:
                    laplacian += 2.0 * (d2u - 2.0 * f * inv_r)
        return fc, energy, laplacian

    def _rows(lo, hi, geo, fields, pairs, cons, thermo, key, dpde, want_laplacian, out):
        """Rows ``lo`` to ``hi - 1`` (one task); returns its partial sums and counters.

        The three passes of each row: gather the partners within the cut-off
        (:func:`gather_partners`), draw their noise blocks (:func:`pair_blocks`), then the
        pair terms (:func:`_conservative`, :func:`_dpd_pair` / :func:`_dpde_pair`).
        """
        pos, L, periodic = geo
        vel, typeid, tags = fields
        nbr, count = pairs
        cut_sq, styles, prm, tables = cons
        th, dt = thermo
        seed, step, gaussian = key
        inv_mass, eps, law_kind, law_row, law_table, deps, _ = dpde
        forces = out[0]
        # per-task buffers: the partners within the cut-off of one row and their noise blocks
        cap = nbr.shape[1]
        hit_j = np.empty(cap, np.int64)
        hit_d = np.empty((5, cap))
        words = np.empty((4, cap), np.uint64)
        words_cond = np.empty((4, cap if DPDE else 0), np.uint64)
        any_kappa = False
        if DPDE and THERMOSTAT:
            for a in range(th.shape[0]):
                for b in range(th.shape[1]):
                    if th[a, b, DE_KAPPA] > 0.0:
                        any_kappa = True
        stream = STREAM_DPDE_MECH if DPDE else STREAM_DPD_FORCE
        noise = (seed, stream, step, gaussian)
        energy = 0.0
        laplacian = 0.0
        # conservative virial (c*) and the dissipative + random part (t*), kept in registers
        cxx = cyy = czz = cxy = cxz = cyz = 0.0
        txx = tyy = tzz = txy = txz = tyz = 0.0
        inv_sqrt_dt = 1.0 / math.sqrt(dt) if THERMOSTAT else 0.0
        n_invalid = 0
        first_tag = -1
        # blow-up sentinel: the sum of every row's force and position (NaN or inf if one is)
        check = 0.0
        for i in range(lo, hi):
            ti = typeid[i]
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
            # pass 1: the listed partners within the cut-off, in list order
            # (the branch here, not inside an inlined gather_partners: see its docstring)
            if L.shape[0] > 3:
                nh = gather_partners_sheared(i, pos, typeid, nbr, count, cut_sq, L, periodic,
                                             hit_j, hit_d)
            else:
                nh = gather_partners_plain(i, pos, typeid, nbr, count, cut_sq, L, periodic,
                                           hit_j, hit_d)
            # pass 2: their noise blocks at once (SIMD Philox, dissipy.random.batch)
            if THERMOSTAT:
                pair_blocks(seed, stream, step, tag_i, tags, hit_j, nh, words)
                if any_kappa:
                    pair_blocks(seed, STREAM_DPDE_COND, step, tag_i, tags, hit_j, nh,
                                words_cond)
            # pass 3: the pair forces
            for h in range(nh):
                j = hit_j[h]
                tj = typeid[j]
                dx = hit_d[0, h]
                dy = hit_d[1, h]
                dz = hit_d[2, h]
                r2 = hit_d[3, h]
                r = math.sqrt(r2)
                inv_r = 1.0 / r
                fc, energy, laplacian = _conservative(r, r2, inv_r, ti, tj, styles, prm,
                                                      tables, want_laplacian, energy,
                                                      laplacian)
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
                if THERMOSTAT:
                    rct = th[ti, tj, TH_RCUT]
                    if r2 < rct * rct:
                        chi = weight(r, rct, th[ti, tj, TH_EXPONENT])
                        e = (dx * inv_r, dy * inv_r, dz * inv_r)
                        v = (vix - vel[j, 0], viy - vel[j, 1], viz - vel[j, 2])
                        if L.shape[0] > 3:  # Lees-Edwards: the image's velocity jump
                            v = (v[0] + hit_d[4, h], v[1], v[2])
                        pair = (ti, tj, h)
                        tags_ij = (tag_i, tags[j])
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
                            gx, gy, gz, ri, rj = _dpde_pair(v, e, chi, th, pair, inv_sqrt_dt,
                                                            words, words_cond, noise, tags_ij,
                                                            inv_mass[i] + inv_mass[j],
                                                            (b_i, b_j))
                            rate_i += ri
                            deps[j] += rj
                        else:
                            gx, gy, gz = _dpd_pair(v, e, chi, th, pair, inv_sqrt_dt, words,
                                                   noise, tags_ij)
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
            # (a pair at r = 0 gives 0 * inf = NaN)
            check += (fix + fiy + fiz) + (pos[i, 0] + pos[i, 1] + pos[i, 2])
            forces[i, 0] += fix
            forces[i, 1] += fiy
            forces[i, 2] += fiz
            if DPDE:
                deps[i] += rate_i
        n_bad = bad_tag = bad_partner = bad_what = 0
        if not math.isfinite(check):  # cold: find the rows (their forces are final here)
            n_bad, bad_tag, bad_partner, bad_what = scan_rows(lo, hi, pos, forces, typeid, tags,
                                                              nbr, count, cut_sq, L, periodic)
        return (energy, laplacian, cxx, cyy, czz, cxy, cxz, cyz, txx, tyy, tzz, txy, txz, tyz,
                n_invalid, first_tag, n_bad, bad_tag, bad_partner, bad_what)

    # measured (one thread, N = 24 000, threaded kernel): the conservative-only loop is 1.5x
    # faster as a plain call than inlined (4.3 vs 6.6 ms), the loop with the DPD noise 1.3x
    # slower (12 vs 9 ms), so only the latter is inlined
    _rows = named_after(dpde=DPDE, style=STYLE, thermostat=THERMOSTAT)(_rows)
    _rows = nb.njit(inline="always" if THERMOSTAT else "never", error_model="numpy")(_rows)

    @nb.njit(inline="always")
    def _task(t, part, ipart, cells, geo, fields, pairs, cons, thermo, key, dpde,
              want_laplacian, out):
        """Run task ``t`` (the range of cells ``task_cells[t]`` of ``cells = (cell_start,
        task_cells)``); store its partial sums in row ``t`` of ``part`` (floats) and
        ``ipart`` (integer counters). ``pairs = (nbr, count)``; the other groups as in
        :func:`_pair_loop_factory`. (``part`` and ``ipart`` are not passed in a tuple:
        numba's parallel passes would not see that the tuple's arrays are ``part`` and
        ``ipart``, and would drop these stores as dead.)"""
        cell_start, task_cells = cells
        c0 = task_cells[t, 0]
        c1 = task_cells[t, 1]
        (e, lap, cxx, cyy, czz, cxy, cxz, cyz, txx, tyy, tzz, txy, txz, tyz, n_invalid,
         first_tag, n_bad, bad_tag, bad_partner, bad_what) = _rows(
            cell_start[c0], cell_start[c1], geo, fields, pairs, cons, thermo, key, dpde,
            want_laplacian, out)
        part[t, 0] = e
        part[t, 1] = lap
        part[t, 2] = cxx
        part[t, 3] = cyy
        part[t, 4] = czz
        part[t, 5] = cxy
        part[t, 6] = cxz
        part[t, 7] = cyz
        part[t, 8] = txx
        part[t, 9] = tyy
        part[t, 10] = tzz
        part[t, 11] = txy
        part[t, 12] = txz
        part[t, 13] = tyz
        ipart[t, 0] = n_invalid
        ipart[t, 1] = first_tag
        ipart[t, 2] = n_bad
        ipart[t, 3] = bad_tag
        ipart[t, 4] = bad_partner
        ipart[t, 5] = bad_what

    @nb.njit(inline="always")
    def _pair_loop(geo, fields, nlist, cons, thermo, key, dpde, want_laplacian, out):
        """Accumulate pair forces into ``forces`` (zeroed here).

        Parameters
        ----------
        geo : tuple
            ``(pos, L, periodic)``: positions (N, 3), box lengths (3,), periodic flags (3,).
        fields : tuple
            ``(vel, typeid, tags)``: velocities (N, 3), types (N,), tags (N,) int64.
        nlist : tuple
            ``(nbr, count, schedule)``: the half list (N, capacity), its row lengths (N,),
            and ``schedule = (cell_start, task_cells, colour_start)``, int64 arrays of shapes
            ``(ncells + 1,)``, ``(ntasks, 2)`` (cell range of each task) and
            ``(ncolours + 1,)``: the pair order (module docstring).
        cons : tuple
            ``(cut_sq, styles, prm, tables)``. ``cut_sq`` (nt, nt): square of the largest
            cut-off of any force (and the thermostat) per type pair; list entries beyond it
            are skipped at once. ``styles`` (nforces,) int64: style id of each conservative
            force object. ``prm`` (nforces, nt, nt, NPARAM): parameter rows;
            ``prm[k, a, b, 0]`` is the cut-off. ``tables``: the tabulated styles' tables.
        thermo : tuple
            ``(th, dt)``: ``th`` (nt, nt, NTHERMO) thermostat rows (used when
            ``THERMOSTAT``; DPDE rows when ``DPDE``) and the time step.
        key : tuple
            ``(seed, step, gaussian)``: the noise key (module :mod:`dissipy.random.dpd_noise`).
        dpde : tuple
            ``(inv_mass, eps, law_kind, law_row, law_table, deps, counters)``, read (and
            ``deps`` (N,), ``counters`` (NCOUNTERS,) written) only when ``DPDE`` (closure
            constant: DPDE friction and noise, heating rates into ``deps``).
        want_laplacian : bool
            Whether to sum the Laplacian of the potential energy.
        out : tuple
            ``(forces, virial, flags, part, ipart, zero)``: forces (N, 3); ``virial``
            (2, 6): ``[conservative, all]`` virial sums ``(xx, yy, zz, xy, xz, yz)``;
            ``flags`` (NFLAGS,) int64: the blow-up flags ``FL_*`` (overwritten;
            :func:`blowup_error` reads them); ``part`` (ntasks, NPART) and ``ipart``
            (ntasks, NIPART): each task's partial sums (overwritten; reduced here in task
            order by :func:`reduce_task_parts`, and by a distributed run across ranks);
            ``zero``: whether ``forces`` (and ``deps``) are zeroed first (False: add to
            them, as a distributed run does colour after colour).

        Returns
        -------
        energy, laplacian : float
            Potential energy and, if ``want_laplacian``, ``sum_pairs 2 (U'' + 2 U'/r)`` (3D
            Laplacian summed over both particles of each pair; 0 otherwise).
        """
        # (numba's parallel loops take flat tuples only: the schedule is unpacked here)
        nbr, count, schedule = nlist
        cell_start, task_cells, colour_start = schedule
        pairs = (nbr, count)
        cells = (cell_start, task_cells)
        forces, virial, flags, part, ipart, zero = out
        deps = dpde[5]
        counters = dpde[6]
        if zero:
            forces[:, :] = 0.0
            if DPDE:
                deps[:] = 0.0
        part[:, :] = 0.0
        ipart[:, :] = 0
        for col in range(colour_start.shape[0] - 1):
            for t in nb.prange(colour_start[col], colour_start[col + 1]):
                _task(t, part, ipart, cells, geo, fields, pairs, cons, thermo, key, dpde,
                      want_laplacian, out)
        energy, laplacian, n_invalid, first_tag = reduce_task_parts(
            part, ipart, counters[CNT_FIRST_TAG], flags, virial)
        if DPDE:
            counters[CNT_INVALID] += n_invalid
            counters[CNT_FIRST_TAG] = first_tag
        return energy, laplacian

    return _pair_loop


#: the specialised loops, by (style, thermostat): module globals, so that the kernels can
#: name them (dissipy.kernels); only those a kernel inlines are ever compiled
_LOOP_SOFT = _pair_loop_factory(False, SOFT, False)
_LOOP_SOFT_TH = _pair_loop_factory(False, SOFT, True)
_LOOP_LJ = _pair_loop_factory(False, LJ, False)
_LOOP_LJ_TH = _pair_loop_factory(False, LJ, True)
_LOOP_ANY = _pair_loop_factory(False, -1, False)
_LOOP_ANY_TH = _pair_loop_factory(False, -1, True)
_LOOP_DPDE_SOFT = _pair_loop_factory(True, SOFT, True)
_LOOP_DPDE_ANY = _pair_loop_factory(True, -1, True)


def _style_hint(styles):
    """The style id the loop is specialised on: the one style of a single soft or LJ force,
    else -1 (the generic copy, which dispatches on ``styles`` pair by pair)."""
    if styles.shape[0] == 1 and int(styles[0]) in (SOFT, LJ):
        return int(styles[0])
    return -1


@functools.cache
def _dpd_kernel(style_hint, with_thermostat, threaded):
    """The compiled DPD pair loop for one ``(style_hint, with_thermostat)``, serial or threaded.

    A specialised kernel (:mod:`dissipy.kernels`): compiled the first time a run needs it
    (a soft-repulsion Shardlow run compiles the soft loop without thermostat only); the
    branches on the constants are pruned before the one loop left is inlined. Its
    arguments are the groups of :func:`_pair_loop_factory` (but ``dpde``: the kernel makes
    placeholders).
    """
    STYLE, THERMOSTAT, THREADED = style_hint, with_thermostat, threaded

    def pair_forces_kernel(geo, fields, nlist, cons, thermo, key, want_laplacian, out):
        cache_key = THREADED  # noqa: F841 (dissipy.kernels: serial and threaded keys differ)
        dpde = _no_dpde()
        if STYLE == SOFT:
            if THERMOSTAT:
                return _LOOP_SOFT_TH(geo, fields, nlist, cons, thermo, key, dpde,
                                     want_laplacian, out)
            return _LOOP_SOFT(geo, fields, nlist, cons, thermo, key, dpde, want_laplacian, out)
        if STYLE == LJ:
            if THERMOSTAT:
                return _LOOP_LJ_TH(geo, fields, nlist, cons, thermo, key, dpde,
                                   want_laplacian, out)
            return _LOOP_LJ(geo, fields, nlist, cons, thermo, key, dpde, want_laplacian, out)
        if THERMOSTAT:
            return _LOOP_ANY_TH(geo, fields, nlist, cons, thermo, key, dpde, want_laplacian,
                                out)
        return _LOOP_ANY(geo, fields, nlist, cons, thermo, key, dpde, want_laplacian, out)

    return specialised(pair_forces_kernel, threaded)


@nb.njit(inline="always")
def _no_dpde():
    """Placeholder DPDE arrays for the isothermal loop (never read: the DPDE branch folds)."""
    return (np.zeros(1), np.zeros(1), np.zeros(1, np.int64), np.zeros((1, NLAW)),
            np.zeros((1, 2, NTABLE_COLUMNS)), np.zeros(1), np.zeros(NCOUNTERS, np.int64))


@functools.cache
def _dpde_kernel(style_hint, threaded):
    """The compiled DPDE pair loop for one style hint (soft or generic), serial or threaded.

    Arguments: the groups of :func:`_pair_loop_factory`, ``thermo = (de, dt)`` (DPDE rows).
    """
    STYLE, THREADED = style_hint, threaded

    def pair_forces_dpde_kernel(geo, fields, nlist, cons, thermo, key, dpde, out):
        cache_key = THREADED  # noqa: F841 (dissipy.kernels: serial and threaded keys differ)
        if STYLE == SOFT:
            return _LOOP_DPDE_SOFT(geo, fields, nlist, cons, thermo, key, dpde, False, out)
        return _LOOP_DPDE_ANY(geo, fields, nlist, cons, thermo, key, dpde, False, out)

    return specialised(pair_forces_dpde_kernel, threaded)


def _groups(pos, vel, typeid, tags, L, periodic, nbr, count, cut_sq, styles, prm, tables, th,
            dt, seed, step, gaussian, schedule):
    """The argument groups of the kernels (:func:`_pair_loop_factory`) from flat arguments."""
    return ((pos, L, periodic), (vel, typeid, tags), (nbr, count, schedule),
            (cut_sq, styles, prm, tables), (th, dt), (seed, step, bool(gaussian)))


def pair_forces(pos, vel, typeid, tags, L, periodic, nbr, count, cut_sq, styles, prm, tables,
                with_thermostat, th, dt, seed, step, gaussian, want_laplacian, forces, virial,
                schedule, flags=None, parts=None, zero=True):
    """Accumulate pair forces into ``forces`` (zeroed here); return ``(energy, laplacian)``.

    The loop body (:func:`_pair_loop_factory`) is compiled with compile-time constants for
    the common cases (one soft or one LJ force, with or without the thermostat), so the
    style dispatch and the thermostat test fold away there; every other combination runs
    the generic copy. Only the copy a run calls is compiled (:func:`_dpd_kernel`).
    ``schedule`` is the list's ``(cell_start, task_cells, colour_start)``
    (:attr:`dissipy.neighbor.verlet.NeighborList.schedule`), which sets the pair order
    (module docstring); :func:`row_order` for plain row order. Serial;
    :func:`pair_forces_parallel` gives the same bits on threads. See
    :func:`_pair_loop_factory` for the parameters (this entry takes them flat, as its
    callers hold them, and groups them for the kernel).

    ``flags`` (optional, ``(NFLAGS,)`` int64) receives the blow-up flags ``FL_*`` of
    :mod:`.partners`: particles found with a NaN or infinite force or position (e.g. two
    particles at ``r = 0``); :func:`blowup_error` turns them into a
    :class:`~dissipy.SimulationError`.
    The kernel never raises.
    """
    return _dpd_kernel(_style_hint(styles), bool(with_thermostat), False)(
        *_groups(pos, vel, typeid, tags, L, periodic, nbr, count, cut_sq, styles, prm, tables,
                 th, dt, seed, step, gaussian, schedule),
        bool(want_laplacian), _out(forces, virial, flags, schedule, parts, zero))


def pair_forces_parallel(pos, vel, typeid, tags, L, periodic, nbr, count, cut_sq, styles, prm,
                         tables, with_thermostat, th, dt, seed, step, gaussian, want_laplacian,
                         forces, virial, schedule, flags=None, parts=None, zero=True):
    """:func:`pair_forces` with the tasks of each colour on numba threads (same result).

    ``schedule`` is required and must come from a coloured grid
    (:attr:`dissipy.neighbor.verlet.NeighborList.colourable`).
    """
    return _dpd_kernel(_style_hint(styles), bool(with_thermostat), True)(
        *_groups(pos, vel, typeid, tags, L, periodic, nbr, count, cut_sq, styles, prm, tables,
                 th, dt, seed, step, gaussian, schedule),
        bool(want_laplacian), _out(forces, virial, flags, schedule, parts, zero))


def _out(forces, virial, flags, schedule, parts, zero):
    """The kernels' ``out`` group: ``flags`` (the caller's array, or a scratch one), the
    per-task partial sums (``parts = (part, ipart)`` of the caller, or scratch ones sized
    for the schedule's tasks) and whether to zero the forces first."""
    if parts is None:
        ntask = schedule[1].shape[0]
        parts = (np.empty((ntask, NPART)), np.empty((ntask, NIPART), np.int64))
    return (forces, virial, np.zeros(NFLAGS, np.int64) if flags is None else flags,
            parts[0], parts[1], bool(zero))


def _dpde_style_hint(styles):
    return SOFT if styles.shape[0] == 1 and int(styles[0]) == SOFT else -1


def pair_forces_dpde(pos, vel, inv_mass, typeid, tags, L, periodic, nbr, count, cut_sq, styles,
                     prm, tables, de, eps, law_kind, law_row, law_table, dt, seed, step,
                     gaussian, forces, virial, deps, counters, schedule, flags=None, parts=None,
                     zero=True):
    """Conservative + DPDE dissipative/random forces, and the heating rates ``deps``.

    As :func:`pair_forces` with the thermostat on, but ``de`` holds DPDE rows
    (:meth:`dissipy.forces.DPDEThermostat.compile`), the friction follows from the internal
    energies ``eps`` through the state laws, and ``deps`` (N,) receives ``d eps_i/dt``
    (zeroed here). Noise: ``STREAM_DPDE_MECH`` (and ``STREAM_DPDE_COND``, oriented to act on
    the lower tag) at level ``step``. A pair with an invalid internal temperature is skipped
    and counted in ``counters[CNT_INVALID]``. ``schedule``, ``flags``: as :func:`pair_forces`.
    """
    return _dpde_kernel(_dpde_style_hint(styles), False)(
        *_groups(pos, vel, typeid, tags, L, periodic, nbr, count, cut_sq, styles, prm, tables,
                 de, dt, seed, step, gaussian, schedule),
        (inv_mass, eps, law_kind, law_row, law_table, deps, counters),
        _out(forces, virial, flags, schedule, parts, zero))


def pair_forces_dpde_parallel(pos, vel, inv_mass, typeid, tags, L, periodic, nbr, count,
                              cut_sq, styles, prm, tables, de, eps, law_kind, law_row,
                              law_table, dt, seed, step, gaussian, forces, virial, deps,
                              counters, schedule, flags=None, parts=None, zero=True):
    """:func:`pair_forces_dpde` with the tasks of each colour on numba threads (same result)."""
    return _dpde_kernel(_dpde_style_hint(styles), True)(
        *_groups(pos, vel, typeid, tags, L, periodic, nbr, count, cut_sq, styles, prm, tables,
                 de, dt, seed, step, gaussian, schedule),
        (inv_mass, eps, law_kind, law_row, law_table, deps, counters),
        _out(forces, virial, flags, schedule, parts, zero))
