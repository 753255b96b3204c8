"""Geometry kernels shared by every loop: minimum image and wrapping.

Sign convention (used by all of dissipy): ``r_ij = q_i - q_j``, ``e_ij = r_ij / |r_ij|``,
``v_ij = v_i - v_j``; a pair force ``F_ij`` is the force on ``i`` due to ``j`` and
``F_ji = -F_ij``.
"""

import numba as nb
import numpy as np


@nb.njit(cache=True, inline="always")
def _image(d, length, periodic):
    if periodic:
        half = 0.5 * length
        if d > half:
            d -= length
        elif d < -half:
            d += length
    return d


@nb.njit(cache=True, inline="always")
def separation(pos, i, j, L, periodic):
    """Minimum-image ``r_ij = q_i - q_j`` as three floats (valid for ``|dx| < 1.5 L``)."""
    dx = _image(pos[i, 0] - pos[j, 0], L[0], periodic[0])
    dy = _image(pos[i, 1] - pos[j, 1], L[1], periodic[1])
    dz = _image(pos[i, 2] - pos[j, 2], L[2], periodic[2])
    return dx, dy, dz


@nb.njit(cache=True, inline="always")
def box_scalars(L, periodic):
    """``(Lx, Ly, Lz, hx, hy, hz)`` with ``h = L/2`` on periodic axes and ``inf`` otherwise.

    Loops hoist these out of their inner loop and call :func:`min_image`.
    """
    hx = 0.5 * L[0] if periodic[0] else np.inf
    hy = 0.5 * L[1] if periodic[1] else np.inf
    hz = 0.5 * L[2] if periodic[2] else np.inf
    return L[0], L[1], L[2], hx, hy, hz


@nb.njit(cache=True, inline="always")
def min_image(d, length, half):
    """One minimum-image shift of ``d`` (``half = inf`` on a non-periodic axis)."""
    if d > half:
        return d - length
    if d < -half:
        return d + length
    return d


@nb.njit(cache=True)
def wrap_positions(pos, image, lo, L, periodic):
    """Wrap periodic coordinates into ``[lo, lo + L)`` and count box crossings in ``image``.

    Returns the number of particles outside the box along a non-periodic axis (lost), and the
    row of the first one (or -1).
    """
    lost = 0
    first = -1
    for i in range(pos.shape[0]):
        for d in range(3):
            x = pos[i, d] - lo[d]
            if periodic[d]:
                if x < 0.0 or x >= L[d]:
                    k = np.floor(x / L[d])
                    x -= k * L[d]
                    if x < 0.0:  # round-off: (x - lo)/L rounded up to an integer
                        x += L[d]
                        k -= 1.0
                    if x >= L[d]:
                        x -= L[d]
                        k += 1.0
                    pos[i, d] = lo[d] + x
                    if pos[i, d] >= lo[d] + L[d]:
                        pos[i, d] = lo[d]
                    image[i, d] += np.int32(k)
            elif not (x >= 0.0 and x <= L[d]):
                lost += 1
                if first < 0:
                    first = i
    return lost, first
