"""Geometry kernels shared by every loop: minimum image, wrapping, a pair's virial.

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


@nb.njit(cache=True, inline="always")
def min_image_select(d, length, half):
    """:func:`min_image` without a branch, the same bits: ``d - length s`` with ``s`` = 1, -1
    or 0 is exactly ``d - length``, ``d + length`` or ``d`` (signed zeros and NaN included).

    For loops over many pairs whose shifts are random (a box of a few list radii), where
    the branches of :func:`min_image` are mispredicted a quarter to half of the time.
    """
    return d - length * (np.float64(d > half) - np.float64(d < -half))


@nb.njit(cache=True, inline="always")
def pair_separation(pos, i, j, L, lx, ly, lz, hx, hy, hz):
    """``r_ij = q_i - q_j`` to the nearest image, with the scalars of :func:`box_scalars`.

    ``L`` of length 5 (Lees-Edwards shear, :mod:`dissipy.dynamics.lees_edwards`): the images
    across y slide along x by ``L[3]``, as in
    :func:`dissipy.forces.partners.gather_partners`; else the plain minimum image.
    """
    dyr = pos[i, 1] - pos[j, 1]
    dy = min_image(dyr, ly, hy)
    dxr = pos[i, 0] - pos[j, 0]
    if L.shape[0] > 3:
        dxr -= (dyr - dy) / ly * L[3]
    return min_image(dxr, lx, hx), dy, min_image(pos[i, 2] - pos[j, 2], lz, hz)


@nb.njit(cache=True, inline="always")
def _wrap_axis(pos, image, i, d, lo, length):
    """Wrap ``pos[i, d]`` into ``[lo, lo + length)``, count the crossings in ``image``;
    return their number ``k`` (``pos`` moved by ``-k length``)."""
    x = pos[i, d] - lo
    if x >= 0.0 and x < length:
        return 0
    k = np.floor(x / length)
    x -= k * length
    if x < 0.0:  # round-off: (x - lo)/L rounded up to an integer
        x += length
        k -= 1.0
    if x >= length:
        x -= length
        k += 1.0
    pos[i, d] = lo + x
    if pos[i, d] >= lo + length:
        pos[i, d] = lo
    image[i, d] += np.int32(k)
    return np.int64(k)


@nb.njit(cache=True)
def _wrap_axis_call(pos, image, i, d, lo, length):
    """:func:`_wrap_axis` as a plain call."""
    return _wrap_axis(pos, image, i, d, lo, length)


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
            if periodic[d]:
                # inside: nothing to do (the test of _wrap_axis); the wrap itself is a call,
                # not inlined: inlined, it made numba count references to ``pos`` and
                # ``image`` for every coordinate (atomic operations, 0.1 us a particle)
                x = pos[i, d] - lo[d]
                if not (x >= 0.0 and x < L[d]):
                    _wrap_axis_call(pos, image, i, d, lo[d], L[d])
            else:
                x = pos[i, d] - lo[d]
                if not (x >= 0.0 and x <= L[d]):
                    lost += 1
                    if first < 0:
                        first = i
    return lost, first


@nb.njit(cache=True)
def wrap_positions_sheared(pos, vel, image, lo, L, periodic, offset, jump):
    """:func:`wrap_positions` under Lees-Edwards shear (periodic x and y).

    A particle wrapped by ``k`` periods along y (``y -= k L_y``) takes the place of its image,
    which slides along x: ``x -= k offset`` and ``v_x -= k jump`` (``offset`` [length] and
    ``jump`` [velocity]: the x displacement and velocity of the image above, ``y + L_y``);
    then x and z are wrapped as usual. ``image[:, 0]`` counts the x periods crossed, the
    slides included.
    """
    lost = 0
    first = -1
    for i in range(pos.shape[0]):
        k = _wrap_axis(pos, image, i, 1, lo[1], L[1])
        if k != 0:
            pos[i, 0] -= k * offset
            vel[i, 0] -= k * jump
        _wrap_axis(pos, image, i, 0, lo[0], L[0])
        if periodic[2]:
            _wrap_axis(pos, image, i, 2, lo[2], L[2])
        else:
            z = pos[i, 2] - lo[2]
            if not (z >= 0.0 and z <= L[2]):
                lost += 1
                if first < 0:
                    first = i
    return lost, first


@nb.njit(cache=True, inline="always")
def add_pair_virial(w, dx, dy, dz, fx, fy, fz):
    """Add one pair's virial ``r_ij (x) F_ij`` to ``w`` (6,) in the order xx, yy, zz, xy,
    xz, yz [energy] (``r_ij = (dx, dy, dz)`` [length], ``F_ij = (fx, fy, fz)`` the force on
    ``i`` [force]): the one accumulation of the pair and bond loops."""
    w[0] += dx * fx
    w[1] += dy * fy
    w[2] += dz * fz
    w[3] += dx * fy
    w[4] += dx * fz
    w[5] += dy * fz
