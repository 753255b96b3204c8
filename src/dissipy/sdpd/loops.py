"""SDPD loops over particles and over the pairs of a half neighbour list (layer 2).

Pair loops visit the list's schedule (:attr:`dissipy.neighbor.verlet.NeighborList.schedule`)
colour by colour, task by task, row by row, partner by partner, as the DPD/DPDE drivers do
(:mod:`dissipy.forces.driver`): tasks of one colour share no particle, so the ``*_parallel``
entries run them on numba threads and give the same bits as the serial ones (per-task
partial sums are reduced in task order). Partners are gathered by
:func:`dissipy.forces.partners.gather_partners` (``r_ij = q_i - q_j``, minimum image).

* :func:`particle_state`: ``T_i, P_i, C_i`` from ``(eps_i, rho_i)`` through the equations
  of state (:mod:`dissipy.sdpd.eos_kernels`); flags invalid states;
* :func:`particle_entropy`, :func:`isentropic_energy`: ``S_i(eps_i, rho_i)`` and its inverse
  ``eps_i(S_i, rho_i)`` (the isentropic update of the conservative step);
* :func:`sdpd_density`: ``rho_i = m_i W(0) + sum_j m_j W(r_ij)``;
* :func:`sdpd_forces`: ``F_i = sum_j m_i m_j (P_i/rho_i^2 + P_j/rho_j^2) F(r_ij) r_ij``
  (the pair evaluator :func:`dissipy.sdpd.pair.pressure_pair`) and the virial
  ``sum_pairs r_ij (x) F_ij``.
The kernels never raise; bad states come back as counts and the first bad row.
"""

import functools
import math

import numba as nb
import numpy as np

from ..forces.partners import gather_partners
from ..kernels import specialised
from ..state.geometry import add_pair_virial
from .eos_kernels import (any_table, closed_energy, closed_entropy, closed_state, eos_energy,
                          eos_entropy, eos_state)
from .pair import pressure_pair, pressure_ratio
from .smoothing import kernel_w


# ------------------------------------------------------------------------ per particle
# Each loop is a specialised kernel (:mod:`dissipy.kernels`) on ``TABLE``, whether a law is a
# table (:func:`.eos_kernels.any_table`): with closed-form laws only, the table branch of the
# equations of state is not compiled (several seconds of a cold start per loop).
@functools.cache
def _state_kernel(table_law):
    TABLE, THREADED = table_law, True

    def particle_state_kernel(eps, rho, masses, typeid, kind, row, table, T, P, C):
        cache_key = THREADED  # noqa: F841 (dissipy.kernels: serial and threaded keys differ)
        n = eps.shape[0]
        bad = np.zeros(n, np.bool_)
        for i in nb.prange(n):
            t = typeid[i]
            if TABLE:
                Ti, Pi, Ci = eos_state(kind[t], row[t], table[t], masses[i], eps[i], rho[i])
            else:
                Ti, Pi, Ci = closed_state(kind[t], row[t], table[t], masses[i], eps[i],
                                          rho[i])
            T[i] = Ti
            P[i] = Pi
            C[i] = Ci
            bad[i] = not (Ti > 0.0 and Ti < math.inf and Ci > 0.0 and math.isfinite(Pi))
        return _first_bad(bad)

    return specialised(particle_state_kernel, True)


def particle_state(eps, rho, masses, typeid, kind, row, table, T, P, C):
    """``T_i, P_i, C_i`` into the output arrays; returns ``(n_bad, first_bad_row)``.

    A state is bad when ``T_i`` is not finite and ``> 0`` or ``C_i`` not ``> 0``.
    """
    return _state_kernel(any_table(kind))(eps, rho, masses, typeid, kind, row, table, T, P, C)


@nb.njit(cache=True)
def _first_bad(bad):
    nbad = 0
    first = -1
    for i in range(bad.shape[0]):
        if bad[i]:
            nbad += 1
            if first < 0:
                first = i
    return nbad, first


@functools.cache
def _entropy_kernel(table_law):
    TABLE, THREADED = table_law, True

    def particle_entropy_kernel(eps, rho, masses, typeid, kind, row, table, S):
        cache_key = THREADED  # noqa: F841 (dissipy.kernels: serial and threaded keys differ)
        for i in nb.prange(eps.shape[0]):
            t = typeid[i]
            if TABLE:
                S[i] = eos_entropy(kind[t], row[t], table[t], masses[i], eps[i], rho[i])
            else:
                S[i] = closed_entropy(kind[t], row[t], table[t], masses[i], eps[i], rho[i])

    return specialised(particle_entropy_kernel, True)


def particle_entropy(eps, rho, masses, typeid, kind, row, table, S):
    """``S_i = S(eps_i, rho_i)`` [k_B] into ``S``."""
    _entropy_kernel(any_table(kind))(eps, rho, masses, typeid, kind, row, table, S)


@functools.cache
def _energy_kernel(table_law):
    TABLE, THREADED = table_law, True

    def isentropic_energy_kernel(S, rho, masses, typeid, kind, row, table, frozen, eps):
        cache_key = THREADED  # noqa: F841 (dissipy.kernels: serial and threaded keys differ)
        n = eps.shape[0]
        bad = np.zeros(n, np.bool_)
        for i in nb.prange(n):
            if frozen[i]:
                continue
            t = typeid[i]
            if TABLE:
                e = eos_energy(kind[t], row[t], table[t], masses[i], S[i], rho[i])
            else:
                e = closed_energy(kind[t], row[t], table[t], masses[i], S[i], rho[i])
            bad[i] = not math.isfinite(e)
            if not bad[i]:
                eps[i] = e
        return _first_bad(bad)

    return specialised(isentropic_energy_kernel, True)


def isentropic_energy(S, rho, masses, typeid, kind, row, table, frozen, eps):
    """``eps_i = eps(S_i, rho_i)`` for every particle not ``frozen``; returns
    ``(n_bad, first_bad_row)`` (bad: the result is not finite)."""
    return _energy_kernel(any_table(kind))(S, rho, masses, typeid, kind, row, table, frozen,
                                           eps)


# ------------------------------------------------------------------------------ pairs
@nb.njit(inline="always")
def _task_rows(schedule, t):
    cell_start, task_cells, _ = schedule
    return cell_start[task_cells[t, 0]], cell_start[task_cells[t, 1]]


@nb.njit(inline="always")
def _density_body(geo, fields, nlist, smoothing, rho, init):
    """The density loop; the groups as in :func:`sdpd_density_kernel`."""
    pos, L, periodic = geo
    masses, typeid = fields
    nbr, count, schedule = nlist
    cut_sq, kernel, h = smoothing
    n = pos.shape[0]
    if init:
        w0 = kernel_w(kernel, 0.0, h)
        for i in range(n):
            rho[i] = masses[i] * w0
    colour_start = schedule[2]
    cap = nbr.shape[1]
    for col in range(colour_start.shape[0] - 1):
        for t in nb.prange(colour_start[col], colour_start[col + 1]):
            hit_j = np.empty(cap, np.int64)
            hit_d = np.empty((5, cap))
            lo, hi = _task_rows(schedule, t)
            for i in range(lo, hi):
                nh = gather_partners(i, pos, typeid, nbr, count, cut_sq, L, periodic, hit_j,
                                     hit_d)
                acc = 0.0
                for k in range(nh):
                    j = hit_j[k]
                    w = kernel_w(kernel, math.sqrt(hit_d[3, k]), h)
                    acc += masses[j] * w
                    rho[j] += masses[i] * w
                rho[i] += acc


@nb.njit(cache=True)
def sdpd_density_kernel(geo, fields, nlist, smoothing, rho, init):
    """The serial density kernel.

    Parameters
    ----------
    geo : tuple
        ``(pos, L, periodic)``: positions, box lengths, periodic flags.
    fields : tuple
        ``(masses, typeid)``.
    nlist : tuple
        ``(nbr, count, schedule)``: the half list, its row lengths, its pair order.
    smoothing : tuple
        ``(cut_sq, kernel, h)``: squared ranges per type pair, kernel id, support radius.
    rho : (N,) float64
        Output (a plain argument: it is written in the ``prange`` body).
    init : bool
        Whether ``rho`` starts from the self terms ``m_i W(0)`` (False: the pairs of
        ``schedule`` are added to it, as a distributed run does colour after colour).
    """
    _density_body(geo, fields, nlist, smoothing, rho, init)


@nb.njit(cache=True, parallel=True)
def sdpd_density_parallel_kernel(geo, fields, nlist, smoothing, rho, init):
    """:func:`sdpd_density_kernel` with the tasks of each colour on threads (same bits)."""
    _density_body(geo, fields, nlist, smoothing, rho, init)


def sdpd_density(pos, masses, typeid, L, periodic, nbr, count, cut_sq, kernel, h, rho,
                 schedule, init=True):
    """``rho_i = m_i W(0) + sum_{j != i} m_j W(r_ij)`` [mass/length^3] into ``rho``.

    ``cut_sq``: ``(nt, nt)`` squared ranges (``h^2`` for the SDPD pairs); ``kernel``:
    :data:`dissipy.sdpd.smoothing.KERNELS` id; ``h`` the support radius [length];
    ``init``: as :func:`sdpd_density_kernel`. The kernel takes the arguments in groups.
    """
    sdpd_density_kernel((pos, L, periodic), (masses, typeid), (nbr, count, schedule),
                        (cut_sq, kernel, h), rho, bool(init))


def sdpd_density_parallel(pos, masses, typeid, L, periodic, nbr, count, cut_sq, kernel, h,
                          rho, schedule, init=True):
    """:func:`sdpd_density` with the tasks of each colour on threads (same bits)."""
    sdpd_density_parallel_kernel((pos, L, periodic), (masses, typeid), (nbr, count, schedule),
                                 (cut_sq, kernel, h), rho, bool(init))


@nb.njit(inline="always")
def _forces_body(geo, fields, nlist, smoothing, state, forces, virial, part, zero):
    """The force loop; the groups as in :func:`sdpd_forces_kernel`."""
    pos, L, periodic = geo
    masses, typeid = fields
    nbr, count, schedule = nlist
    cut_sq, kernel, h = smoothing
    rho, P = state
    n = pos.shape[0]
    if zero:
        for i in range(n):
            forces[i, 0] = 0.0
            forces[i, 1] = 0.0
            forces[i, 2] = 0.0
    colour_start = schedule[2]
    ntask = schedule[1].shape[0]
    cap = nbr.shape[1]
    for col in range(colour_start.shape[0] - 1):
        for t in nb.prange(colour_start[col], colour_start[col + 1]):
            hit_j = np.empty(cap, np.int64)
            hit_d = np.empty((5, cap))
            lo, hi = _task_rows(schedule, t)
            w = np.zeros(6)
            for i in range(lo, hi):
                nh = gather_partners(i, pos, typeid, nbr, count, cut_sq, L, periodic, hit_j,
                                     hit_d)
                a_i = pressure_ratio(P[i], rho[i])
                fxi = fyi = fzi = 0.0
                for k in range(nh):
                    j = hit_j[k]
                    dx = hit_d[0, k]
                    dy = hit_d[1, k]
                    dz = hit_d[2, k]
                    c = pressure_pair(masses[i], masses[j], a_i, pressure_ratio(P[j], rho[j]),
                                      kernel, math.sqrt(hit_d[3, k]), h)
                    fx = c * dx
                    fy = c * dy
                    fz = c * dz
                    fxi += fx
                    fyi += fy
                    fzi += fz
                    forces[j, 0] -= fx
                    forces[j, 1] -= fy
                    forces[j, 2] -= fz
                    add_pair_virial(w, dx, dy, dz, fx, fy, fz)
                forces[i, 0] += fxi
                forces[i, 1] += fyi
                forces[i, 2] += fzi
            for a in range(6):
                part[t, a] = w[a]
    for a in range(6):
        virial[a] = 0.0
    for t in range(ntask):
        for a in range(6):
            virial[a] += part[t, a]


@nb.njit(cache=True)
def sdpd_forces_kernel(geo, fields, nlist, smoothing, state, forces, virial, part, zero):
    """The serial force kernel: ``geo``, ``fields``, ``nlist``, ``smoothing`` as in
    :func:`sdpd_density_kernel`, ``state = (rho, P)`` (densities, pressures); the outputs
    ``forces`` (N, 3), ``virial`` (6,) and ``part`` (ntasks, 6), each task's virial, are
    plain arguments (written in the ``prange`` body); ``zero``: whether ``forces`` is zeroed
    first (False: the pairs are added to it, as a distributed run does colour after
    colour)."""
    _forces_body(geo, fields, nlist, smoothing, state, forces, virial, part, zero)


@nb.njit(cache=True, parallel=True)
def sdpd_forces_parallel_kernel(geo, fields, nlist, smoothing, state, forces, virial, part,
                                zero):
    """:func:`sdpd_forces_kernel` with the tasks of each colour on threads (same bits)."""
    _forces_body(geo, fields, nlist, smoothing, state, forces, virial, part, zero)


def sdpd_forces(pos, masses, typeid, L, periodic, nbr, count, cut_sq, kernel, h, rho, P,
                forces, virial, schedule, part=None, zero=True):
    """Conservative SPH forces into ``forces`` (overwritten) and their virial (6,).

    ``F_i = sum_j m_i m_j (P_i/rho_i^2 + P_j/rho_j^2) F(r_ij) r_ij`` [force], the gradient
    of ``-sum_i eps_i(S_i, rho_i(q))`` at fixed entropies; ``virial = sum_pairs r_ij (x)
    F_ij`` in the order xx, yy, zz, xy, xz, yz [energy], the sum in task order of the
    per-task virials ``part`` (ntasks, 6; allocated when not given). ``zero``: as
    :func:`sdpd_forces_kernel`. The kernel takes the arguments in groups.
    """
    if part is None:
        part = np.empty((schedule[1].shape[0], 6))
    sdpd_forces_kernel((pos, L, periodic), (masses, typeid), (nbr, count, schedule),
                       (cut_sq, kernel, h), (rho, P), forces, virial, part, bool(zero))


def sdpd_forces_parallel(pos, masses, typeid, L, periodic, nbr, count, cut_sq, kernel, h, rho,
                         P, forces, virial, schedule, part=None, zero=True):
    """:func:`sdpd_forces` with the tasks of each colour on threads (same bits)."""
    if part is None:
        part = np.empty((schedule[1].shape[0], 6))
    sdpd_forces_parallel_kernel((pos, L, periodic), (masses, typeid), (nbr, count, schedule),
                                (cut_sq, kernel, h), (rho, P), forces, virial, part,
                                bool(zero))
