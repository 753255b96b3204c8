"""Pair loop of a progress-dependent potential: reactant/product blend over the half list.

For a pair (i, j) of the half Verlet list, with ``u_R, F_R`` and ``u_P, F_P`` the reactant
and product pair potentials and forces (:func:`dissipy.forces.dispatch.conservative_pair`,
``F = -du/dr``; zero beyond each one's cut-off) and per-particle weights ``x_i``, the loop
evaluates the pair term::

    xbar_ij = (x_i + x_j) / 2
    u_ij    = c u_R(r) + xbar_ij (u_P(r) - u_R(r))
    f_ij    = c F_R(r) + xbar_ij (F_P(r) - F_R(r))        (force on i: f_ij e_ij, on j: -f_ij e_ij)

Two uses (:class:`dissipy.reaction.ReactivePotential`):

* ``c = 1, x = lambda``: the potential ``U(q, lambda) = sum_pairs (1 - lbar) u_R + lbar u_P``
  and its forces ``-grad_q U`` (``lambda`` held fixed);
* ``c = 0, x = Delta lambda``: the change of ``U`` and of the forces when ``lambda`` changes
  by ``Delta lambda`` at fixed positions (``U`` is linear in ``lambda``, so this is exact).

It also accumulates the virial ``sum_pairs r_ij (x) f_ij e_ij`` as ``(xx, yy, zz, xy, xz,
yz)`` and a per-particle share of the pair terms, ``share`` (``sum_i share_i = sum u_ij``):

* ``split = SPLIT_PAIR``: half of each pair term to each partner, ``share_i += u_ij / 2``;
* ``split = SPLIT_OWN``: the constant part half and half, the ``x`` part to the particle
  whose weight it is, ``share_i += c u_R / 2 + x_i (u_P - u_R) / 2``.

The pair store (``store``, ``pairs`` (m, 2), row offsets ``first``, a slot per listed pair):
with ``STORE_WRITE`` the loop also writes ``u_P - u_R`` and ``F_P - F_R`` of the ``h``-th
partner gathered for row ``i`` to ``pairs[first[i] + h]``; a later ``c = 0`` loop at the
same positions, list and types with ``STORE_READ`` takes them from there instead of
evaluating ``u_R, u_P`` again (only the gather, ``r`` and the products remain): the same
doubles in the same order, so the same bits as the loop without the store (the ``c u_R``,
``c F_R`` terms of ``c = 0`` are signed zeros, which leave every sum, each started from
+0.0, unchanged; only a non-finite ``u_R`` or ``F_R``, which makes them NaN, differs: then
the ``STORE_WRITE`` pass's energy and forces are not finite already).

Arrays are accumulated into (not zeroed). Pairs are visited in the schedule's order
(:mod:`dissipy.forces.driver`: colour, task, row, listed partner); the tasks of one colour
share no particle, so :func:`blend_pairs_parallel` runs them on threads with the same result,
bit for bit, as :func:`blend_pairs`; the energy and virial are summed per task and reduced
in task order. Compiled with ``error_model="numpy"``: a degenerate pair (``r = 0``) gives
NaN forces, which the simulation's finite check reports, instead of an exception.
"""

import math

import numba as nb
import numpy as np

from ..forces.dispatch import conservative_pair
from ..forces.partners import gather_partners

SPLIT_PAIR, SPLIT_OWN = 0, 1
STORE_NONE, STORE_WRITE, STORE_READ = 0, 1, 2
_NO_PAIRS = np.zeros((1, 2))  # the ``pairs``, ``first`` arguments when ``store = STORE_NONE``
_NO_FIRST = np.zeros(1, np.int64)


def _blend_factory():
    """The loop body shared by the serial and threaded entries (prange is range in the first)."""

    @nb.njit(inline="always")
    def _rows(lo, hi, pos, typeid, L, periodic, nbr, count, cut_sq, styles, prm_r, tab_r,
              prm_p, tab_p, c, x, split, forces, share, mode, pairs, first):
        cap = nbr.shape[1]
        hit_j = np.empty(cap, np.int64)
        hit_d = np.empty((5, cap))
        style_r = styles[0]
        style_p = styles[1]
        energy = 0.0
        wxx = wyy = wzz = wxy = wxz = wyz = 0.0
        for i in range(lo, hi):
            ti = typeid[i]
            xi = x[i]
            row = first[i] if mode != STORE_NONE else 0
            nh = gather_partners(i, pos, typeid, nbr, count, cut_sq, L, periodic, hit_j, hit_d)
            fix = 0.0
            fiy = 0.0
            fiz = 0.0
            si = 0.0
            for h in range(nh):
                j = hit_j[h]
                xj = x[j]
                if c == 0.0 and xi == 0.0 and xj == 0.0:
                    continue
                r2 = hit_d[3, h]
                r = math.sqrt(r2)
                xbar = 0.5 * (xi + xj)
                if mode == STORE_READ:  # c = 0: the stored differences, no pair potential
                    du = pairs[row + h, 0]
                    u = xbar * du
                    a = (xbar * pairs[row + h, 1]) / r
                    base = 0.0
                else:
                    tj = typeid[j]
                    ur = 0.0
                    fr = 0.0
                    up = 0.0
                    fp = 0.0
                    rc = prm_r[ti, tj, 0]
                    if r2 < rc * rc:
                        ur, fr, _ = conservative_pair(style_r, r, prm_r[ti, tj], tab_r)
                    rc = prm_p[ti, tj, 0]
                    if r2 < rc * rc:
                        up, fp, _ = conservative_pair(style_p, r, prm_p[ti, tj], tab_p)
                    du = up - ur
                    dfp = fp - fr
                    if mode == STORE_WRITE:
                        pairs[row + h, 0] = du
                        pairs[row + h, 1] = dfp
                    u = c * ur + xbar * du
                    a = (c * fr + xbar * dfp) / r
                    base = 0.5 * c * ur
                energy += u
                if split == SPLIT_PAIR:
                    si += 0.5 * u
                    share[j] += 0.5 * u
                else:
                    si += base + 0.5 * xi * du
                    share[j] += base + 0.5 * xj * du
                dx = hit_d[0, h]
                dy = hit_d[1, h]
                dz = hit_d[2, h]
                fx = a * dx
                fy = a * dy
                fz = a * dz
                wxx += dx * fx
                wyy += dy * fy
                wzz += dz * fz
                wxy += dx * fy
                wxz += dx * fz
                wyz += dy * fz
                fix += fx
                fiy += fy
                fiz += fz
                forces[j, 0] -= fx
                forces[j, 1] -= fy
                forces[j, 2] -= fz
            forces[i, 0] += fix
            forces[i, 1] += fiy
            forces[i, 2] += fiz
            share[i] += si
        return energy, wxx, wyy, wzz, wxy, wxz, wyz

    @nb.njit(inline="always")
    def _loop(pos, typeid, L, periodic, nbr, count, cut_sq, styles, prm_r, tab_r, prm_p,
              tab_p, c, x, split, forces, share, virial, schedule, part, mode, pairs, first):
        cell_start, task_cells, colour_start = schedule
        ntask = task_cells.shape[0]
        for col in range(colour_start.shape[0] - 1):
            for t in nb.prange(colour_start[col], colour_start[col + 1]):
                lo = cell_start[task_cells[t, 0]]
                hi = cell_start[task_cells[t, 1]]
                res = _rows(lo, hi, pos, typeid, L, periodic, nbr, count, cut_sq, styles,
                            prm_r, tab_r, prm_p, tab_p, c, x, split, forces, share, mode,
                            pairs, first)
                for k in range(7):
                    part[t, k] = res[k]
        energy = 0.0
        for t in range(ntask):  # reduction in task order (any thread count)
            energy += part[t, 0]
            for k in range(6):
                virial[k] += part[t, 1 + k]
        return energy

    return _loop


_BLEND = _blend_factory()


@nb.njit(cache=True, error_model="numpy")
def blend_pairs_kernel(pos, typeid, L, periodic, nbr, count, cut_sq, styles, prm_r, tab_r,
                       prm_p, tab_p, c, x, split, forces, share, virial, schedule, part, mode,
                       pairs, first):
    """The serial kernel of :func:`blend_pairs` (``part`` (ntasks, 7): written)."""
    return _BLEND(pos, typeid, L, periodic, nbr, count, cut_sq, styles, prm_r, tab_r, prm_p,
                  tab_p, c, x, split, forces, share, virial, schedule, part, mode, pairs,
                  first)


@nb.njit(cache=True, parallel=True, error_model="numpy")
def blend_pairs_parallel_kernel(pos, typeid, L, periodic, nbr, count, cut_sq, styles, prm_r,
                                tab_r, prm_p, tab_p, c, x, split, forces, share, virial,
                                schedule, part, mode, pairs, first):
    """The threaded kernel of :func:`blend_pairs` (same bits)."""
    return _BLEND(pos, typeid, L, periodic, nbr, count, cut_sq, styles, prm_r, tab_r, prm_p,
                  tab_p, c, x, split, forces, share, virial, schedule, part, mode, pairs,
                  first)


def blend_pairs(pos, typeid, L, periodic, nbr, count, cut_sq, styles, prm_r, tab_r, prm_p,
                tab_p, c, x, split, forces, share, virial, schedule, part=None,
                store=STORE_NONE, pairs=None, first=None):
    """Accumulate the blended pair terms (module docstring); return their energy.

    Parameters
    ----------
    pos : (n, 3) float64
        Positions [length].
    typeid : (n,) int32
    L, periodic : (3,) arrays
        Box lengths [length] and periodic flags.
    nbr, count : half Verlet list (:class:`dissipy.neighbor.verlet.NeighborList`).
    cut_sq : (nt, nt) float64
        ``max(r_cut,R, r_cut,P)^2`` per type pair [length^2].
    styles : (2,) int64
        Style ids of the reactant and product forces (:mod:`dissipy.forces.dispatch`).
    prm_r, prm_p : (nt, nt, NPARAM) float64
        Compiled parameter rows (:meth:`dissipy.forces.pair.PairForce.compile`).
    tab_r, tab_p : (ntables, npoints, 2) float64
        Tables of tabulated styles (:meth:`PairForce.tables`).
    c : float
        Weight of the reactant term (1: the potential; 0: a change of ``lambda``).
    x : (n,) float64
        Per-particle weights (``lambda`` or ``Delta lambda``).
    split : int
        ``SPLIT_PAIR`` or ``SPLIT_OWN`` (how ``share`` is filled).
    forces : (n, 3) float64
        Accumulated: force on each particle [force].
    share : (n,) float64
        Accumulated: per-particle share of the pair energy [energy].
    virial : (6,) float64
        Accumulated: ``sum_pairs r_ij (x) F_ij`` [energy].
    schedule : tuple
        ``NeighborList.schedule`` or :func:`dissipy.forces.driver.row_order`.
    part : (ntasks, 7) float64, optional
        Written: each task's energy and virial (allocated when not given); the energy and
        ``virial`` are their sums in task order.
    store : int
        The pair store (module docstring): ``STORE_NONE`` (default), ``STORE_WRITE``
        (fill ``pairs``) or ``STORE_READ`` (use ``pairs``; only with ``c = 0``, at the
        positions, list and types of the ``STORE_WRITE`` pass).
    pairs : (m, 2) float64
        The pair store: ``u_P - u_R`` and ``F_P - F_R`` of the ``h``-th gathered partner of
        row ``i`` at ``[first[i] + h]``; needed unless ``store = STORE_NONE``.
    first : (n + 1,) int64
        The row offsets of ``pairs``: ``first[0] = 0``, ``first[i + 1] = first[i] + count[i]``
        (:func:`store_offsets`), ``m >= first[n]``.

    Returns
    -------
    float
        ``sum_pairs u_ij`` [energy].
    """
    if part is None:
        part = np.empty((schedule[1].shape[0], 7))
    pairs, first = _check_store(store, pairs, first, c, count)
    return blend_pairs_kernel(pos, typeid, L, periodic, nbr, count, cut_sq, styles, prm_r,
                              tab_r, prm_p, tab_p, c, x, split, forces, share, virial, schedule,
                              part, store, pairs, first)


def blend_pairs_parallel(pos, typeid, L, periodic, nbr, count, cut_sq, styles, prm_r, tab_r,
                         prm_p, tab_p, c, x, split, forces, share, virial, schedule, part=None,
                         store=STORE_NONE, pairs=None, first=None):
    """:func:`blend_pairs` with the tasks of each colour on numba threads (same result).

    ``schedule`` must come from a coloured grid (``NeighborList.threaded()``).
    """
    if part is None:
        part = np.empty((schedule[1].shape[0], 7))
    pairs, first = _check_store(store, pairs, first, c, count)
    return blend_pairs_parallel_kernel(pos, typeid, L, periodic, nbr, count, cut_sq, styles,
                                       prm_r, tab_r, prm_p, tab_p, c, x, split, forces, share,
                                       virial, schedule, part, store, pairs, first)


def store_offsets(count):
    """``first`` (n + 1,) int64 of the pair store for the list counts ``count``: row ``i``'s
    slots are ``first[i] <= k < first[i + 1]``, one per listed partner."""
    first = np.zeros(count.shape[0] + 1, np.int64)
    np.cumsum(count, out=first[1:])
    return first


def _check_store(store, pairs, first, c, count):
    """``pairs, first`` for the kernel (dummies when unused); refuses a store that does not
    fit the list and a read with ``c != 0`` (the store holds no ``u_R``, ``F_R``)."""
    if store == STORE_NONE:
        return _NO_PAIRS, _NO_FIRST
    if store not in (STORE_WRITE, STORE_READ):
        raise ValueError(f"store = {store!r}: expected STORE_NONE, STORE_WRITE or STORE_READ")
    n = count.shape[0]
    if first is None or first.shape != (n + 1,) or first.dtype != np.int64:
        raise ValueError(f"first: expected ({n + 1},) int64 row offsets (store_offsets)")
    if pairs is None or pairs.ndim != 2 or pairs.shape[1] != 2 or pairs.dtype != np.float64 \
            or pairs.shape[0] < first[n]:
        raise ValueError(f"pairs: shape {None if pairs is None else pairs.shape}, expected "
                         f"(>= {int(first[n])}, 2) float64 (a slot per listed pair)")
    if store == STORE_READ and c != 0.0:
        raise ValueError(f"store = STORE_READ with c = {c!r}: a read needs c = 0")
    return pairs, first
