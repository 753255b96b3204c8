"""Pass 1 of every pair loop: the listed partners of one row within the cut-off.

The pair loops (:mod:`.driver`, :mod:`.sweep`, :mod:`.ser`) treat a row ``i`` of the half
list in three passes: this gather, the noise blocks of the gathered pairs at once
(:func:`dissipy.random.batch.pair_blocks`), then the pair terms in list order. The gather is
branch-free (every candidate is written, the count advances only for a hit), which removes
the unpredictable cut-off branch from the pair loop.
"""

import math

import numba as nb
import numpy as np

from ..state.geometry import box_scalars, min_image


@nb.njit(cache=True)
def gather_partners_sheared(i, pos, typeid, nbr, count, cut_sq, L, periodic, hit_j,
                             hit_d):
    """:func:`gather_partners` under Lees-Edwards shear (``L`` of length 5; a call, not
    inlined)."""
    lx, ly, lz, hx, hy, hz = box_scalars(L, periodic)
    ti = typeid[i]
    xi = pos[i, 0]
    yi = pos[i, 1]
    zi = pos[i, 2]
    nh = 0
    offset = L[3]
    jump = L[4]
    for c in range(count[i]):
        j = nbr[i, c]
        dyr = yi - pos[j, 1]
        dy = min_image(dyr, ly, hy)
        # s = +1: j's image above (y + Ly), at x + offset, moving with vx + jump
        s = (dyr - dy) / ly
        dx = min_image(xi - pos[j, 0] - s * offset, lx, hx)
        dz = min_image(zi - pos[j, 2], lz, hz)
        r2 = dx * dx + dy * dy + dz * dz
        hit_j[nh] = j
        hit_d[0, nh] = dx
        hit_d[1, nh] = dy
        hit_d[2, nh] = dz
        hit_d[3, nh] = r2
        hit_d[4, nh] = -s * jump
        nh += r2 < cut_sq[ti, typeid[j]]
    return nh


@nb.njit(cache=True)
def gather_partners_plain(i, pos, typeid, nbr, count, cut_sq, L, periodic, hit_j, hit_d):
    """:func:`gather_partners` without shear (``L`` of length 3; a call, not inlined)."""
    lx, ly, lz, hx, hy, hz = box_scalars(L, periodic)
    ti = typeid[i]
    xi = pos[i, 0]
    yi = pos[i, 1]
    zi = pos[i, 2]
    nh = 0
    for c in range(count[i]):
        j = nbr[i, c]
        dx = min_image(xi - pos[j, 0], lx, hx)
        dy = min_image(yi - pos[j, 1], ly, hy)
        dz = min_image(zi - pos[j, 2], lz, hz)
        r2 = dx * dx + dy * dy + dz * dz
        hit_j[nh] = j
        hit_d[0, nh] = dx
        hit_d[1, nh] = dy
        hit_d[2, nh] = dz
        hit_d[3, nh] = r2
        nh += r2 < cut_sq[ti, typeid[j]]
    return nh


@nb.njit(cache=True, inline="always")
def gather_partners(i, pos, typeid, nbr, count, cut_sq, L, periodic, hit_j, hit_d):
    """Partners ``j`` of row ``i`` with ``r_ij^2 < cut_sq[type_i, type_j]``, in list order.

    Parameters
    ----------
    cut_sq : (nt, nt) float64
        Squared cut-off per type pair [length^2].
    hit_j : (capacity,) int64
        Output: the partners' rows.
    L : (3,) or (5,) float64
        Box lengths [length]; under Lees-Edwards shear
        (:class:`dissipy.dynamics.lees_edwards.LeesEdwards`) followed by the x offset of the
        image above (y + L_y) [length] and its x velocity [velocity].
    hit_d : (5, capacity) float64
        Output: ``r_ij = q_i - q_j`` (minimum image; x, y, z) and ``r_ij^2`` of each; under
        Lees-Edwards shear, row 4 is the x velocity to add to ``v_i - v_j`` (``-s`` times the
        image velocity, ``s = +1`` when ``j``'s image above is the nearest, ``-1`` below,
        ``0`` inside); not written otherwise.

    Returns
    -------
    int
        The number of partners gathered.

    The two cases are :func:`gather_partners_plain` and :func:`gather_partners_sheared`. A hot
    pair loop calls them itself, ``nh = gather_partners_sheared(...) if L.shape[0] > 3 else
    gather_partners_plain(...)`` written as an ``if``/``else`` in its row loop: this function,
    inlined into a large loop, makes numba increment and decrement the reference count of
    its nine array arguments once per row, at a branch its pruning pass does not resolve
    (0.17 us a row on the 2-core test machine, measured with rows of no partners: a fifth
    of the force loop at N = 1000; with the branch in the caller and two plain calls,
    0.01 us). Same arithmetic either way.
    """
    if L.shape[0] > 3:  # Lees-Edwards: the images across y slide along x
        return gather_partners_sheared(i, pos, typeid, nbr, count, cut_sq, L, periodic, hit_j,
                                        hit_d)
    return gather_partners_plain(i, pos, typeid, nbr, count, cut_sq, L, periodic, hit_j, hit_d)


@nb.njit(cache=True, inline="always")
def squared_cutoffs(rows, slot):
    """``rows[a, b, slot] ** 2`` as an ``(nt, nt)`` array (the cut-off slot of parameter rows)."""
    nt = rows.shape[0]
    out = np.empty((nt, nt))
    for a in range(nt):
        for b in range(nt):
            out[a, b] = rows[a, b, slot] * rows[a, b, slot]
    return out


#: the blow-up flags a pair loop (force loop or sweep) writes into ``flags`` (``int64``,
#: ``NFLAGS``; reset by each call): the number of particles found with a NaN or infinite
#: position or force (sweep: velocity; each task checks its rows when it ends), the tag of
#: the first (in pair order), the tag of its partner at ``r = 0`` (-1 if none) and what
#: happened there (``BAD_*``)
FL_BAD_ROWS, FL_TAG, FL_PARTNER, FL_WHAT = range(4)
NFLAGS = 4
#: what happened at the first bad particle (``flags[FL_WHAT]``)
BAD_COINCIDENT = 1  # a partner at r = 0: the pair force has no direction
BAD_POSITION = 2    # the particle's position is NaN or infinite
BAD_FORCE = 3       # a pair force (or a sweep's velocity) is NaN or infinite


@nb.njit(cache=True, error_model="numpy")
def scan_rows(lo, hi, pos, vec, typeid, tags, nbr, count, cut_sq, L, periodic):
    """The blow-up flags of rows ``lo`` to ``hi - 1``: ``(number of rows whose position or
    ``vec`` row (forces, or a sweep's velocities) is not finite, tag, partner tag, BAD_*)``.

    The reported row is the first bad one with a listed partner at ``r = 0`` (the cause: its
    NaN spreads to its partners' forces, and in a sweep further on), else the first bad row
    (partner -1). The cold path of the pair loops: they sum every row's force (velocity) and
    position into one number per task, branch-free, and call this only when that sum is not
    finite.
    """
    cap = nbr.shape[1]
    hit_j = np.empty(cap, np.int64)
    hit_d = np.empty((5, cap))
    n_bad = 0
    tag = partner = -1
    what = 0
    for i in range(lo, hi):
        pos_ok = (math.isfinite(pos[i, 0]) and math.isfinite(pos[i, 1])
                  and math.isfinite(pos[i, 2]))
        if pos_ok and math.isfinite(vec[i, 0] + vec[i, 1] + vec[i, 2]):
            continue
        n_bad += 1
        if what == BAD_COINCIDENT:
            continue
        if not pos_ok:
            if tag < 0:
                tag, what = tags[i], BAD_POSITION
            continue
        nh = gather_partners(i, pos, typeid, nbr, count, cut_sq, L, periodic, hit_j, hit_d)
        for h in range(nh):
            if hit_d[3, h] == 0.0:
                tag, partner, what = tags[i], tags[hit_j[h]], BAD_COINCIDENT
                break
        if tag < 0:
            tag, what = tags[i], BAD_FORCE
    return n_bad, tag, partner, what
