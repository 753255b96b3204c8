"""Sequential pairwise fluctuation/dissipation sweep over a half neighbour list.

Pairs are visited in list order (row ``i`` ascending, then its listed partners); each pair
sees the velocities already updated by the pairs before it. Because rows are sorted by
(cell, tag) at every list rebuild (:mod:`dissipy.neighbor.cells`), this order depends only on
positions and tags, not on how the user stored the particles. The noise of a pair is keyed on
(seed, stream, step) and counted by its tags (convention: :mod:`dissipy.random.dpd_noise`).

Schemes (pair updates in :mod:`.fd_pair`): ``SHARDLOW_S1`` and ``EXACT_OU`` (Peters).
"""

import math

import numba as nb

from ..random.dpd_noise import dpd_pair_noise
from ..random.philox import (STREAM_PETERS, STREAM_PETERS_SECOND_HALF, STREAM_SHARDLOW,
                             STREAM_SHARDLOW_SECOND_HALF)
from ..state.geometry import box_scalars, min_image
from .fd_pair import exact_ou_impulse, shardlow_s1_impulse
from .thermostat import (TH_EXPONENT, TH_GAMMA, TH_GAMMA_PERP, TH_RCUT, TH_SIGMA,
                         TH_SIGMA_PERP, weight)

SHARDLOW_S1, EXACT_OU = 0, 1


@nb.njit(cache=True, inline="always")
def _impulse(scheme, u, mu_inv, gamma, sigma, kT, chi, dt, xi):
    if scheme == SHARDLOW_S1:
        return shardlow_s1_impulse(u, mu_inv, gamma, sigma, chi, dt, xi)
    return exact_ou_impulse(u, mu_inv, gamma, kT, chi, dt, xi)


@nb.njit(cache=True)
def fd_sweep(pos, vel, inv_mass, typeid, tags, L, periodic, nbr, count, th, kT, dt,
             seed, step, gaussian, scheme, second_half=False):
    """Apply one fluctuation/dissipation step of length ``dt`` to every pair, in order.

    The noise stream is ``STREAM_SHARDLOW`` (S1) or ``STREAM_PETERS`` (exact OU); with
    ``second_half`` (the second half-sweep of a symmetric splitting) it is the matching
    ``*_SECOND_HALF`` stream, so the two half-sweeps of a step draw independent numbers.

    Dispatches to :func:`_sweep` inlined with compile-time constants (scheme, whether any
    pair has a perpendicular friction), so those tests fold away in the pair loop.
    """
    with_perp = False
    for a in range(th.shape[0]):
        for b in range(th.shape[1]):
            if th[a, b, TH_GAMMA_PERP] > 0.0:
                with_perp = True
    if scheme == SHARDLOW_S1:
        stream = STREAM_SHARDLOW_SECOND_HALF if second_half else STREAM_SHARDLOW
    else:
        stream = STREAM_PETERS_SECOND_HALF if second_half else STREAM_PETERS
    if scheme == SHARDLOW_S1:
        if with_perp:
            _sweep(pos, vel, inv_mass, typeid, tags, L, periodic, nbr, count, th, kT, dt, seed,
                   step, gaussian, stream, SHARDLOW_S1, True)
        else:
            _sweep(pos, vel, inv_mass, typeid, tags, L, periodic, nbr, count, th, kT, dt, seed,
                   step, gaussian, stream, SHARDLOW_S1, False)
    else:
        if with_perp:
            _sweep(pos, vel, inv_mass, typeid, tags, L, periodic, nbr, count, th, kT, dt, seed,
                   step, gaussian, stream, EXACT_OU, True)
        else:
            _sweep(pos, vel, inv_mass, typeid, tags, L, periodic, nbr, count, th, kT, dt, seed,
                   step, gaussian, stream, EXACT_OU, False)


@nb.njit(cache=True, inline="always")
def _sweep(pos, vel, inv_mass, typeid, tags, L, periodic, nbr, count, th, kT, dt, seed, step,
           gaussian, stream, scheme, with_perp):
    lx, ly, lz, hx, hy, hz = box_scalars(L, periodic)
    n = pos.shape[0]
    for i in range(n):
        ti = typeid[i]
        xi_ = pos[i, 0]
        yi_ = pos[i, 1]
        zi_ = pos[i, 2]
        mi = inv_mass[i]
        tag_i = tags[i]
        # v_i stays in registers while row i's pairs are processed (no pair of row i touches
        # another row's v_i, since j != i)
        vix = vel[i, 0]
        viy = vel[i, 1]
        viz = vel[i, 2]
        for c in range(count[i]):
            j = nbr[i, c]
            tj = typeid[j]
            rct = th[ti, tj, TH_RCUT]
            dx = min_image(xi_ - pos[j, 0], lx, hx)
            dy = min_image(yi_ - pos[j, 1], ly, hy)
            dz = min_image(zi_ - pos[j, 2], lz, hz)
            r2 = dx * dx + dy * dy + dz * dz
            if r2 >= rct * rct:
                continue
            r = math.sqrt(r2)
            chi = weight(r, rct, th[ti, tj, TH_EXPONENT])
            inv_r = 1.0 / r
            ex = dx * inv_r
            ey = dy * inv_r
            ez = dz * inv_r
            mj = inv_mass[j]
            mu_inv = mi + mj
            vx = vix - vel[j, 0]
            vy = viy - vel[j, 1]
            vz = viz - vel[j, 2]
            u = ex * vx + ey * vy + ez * vz
            gperp = th[ti, tj, TH_GAMMA_PERP] if with_perp else 0.0
            xi, x1, x2, x3 = dpd_pair_noise(seed, stream, step, tag_i, tags[j], gaussian,
                                            gperp > 0.0)
            dp = _impulse(scheme, u, mu_inv, th[ti, tj, TH_GAMMA], th[ti, tj, TH_SIGMA], kT,
                          chi, dt, xi)
            px = dp * ex
            py = dp * ey
            pz = dp * ez
            if gperp > 0.0:
                # perpendicular plane: the update is linear and isotropic there, so apply it
                # along a = w/|w| (w: in-plane relative velocity) and b = e x a, with the
                # in-plane noise projected on them (each N(0, 1), independent)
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
                gp = th[ti, tj, TH_SIGMA_PERP]
                da = _impulse(scheme, wn, mu_inv, gperp, gp, kT, chi, dt, na)
                db = _impulse(scheme, 0.0, mu_inv, gperp, gp, kT, chi, dt, nb_)
                px += da * ax + db * bx
                py += da * ay + db * by
                pz += da * az + db * bz
            vix += px * mi
            viy += py * mi
            viz += pz * mi
            vel[j, 0] -= px * mj
            vel[j, 1] -= py * mj
            vel[j, 2] -= pz * mj
        vel[i, 0] = vix
        vel[i, 1] = viy
        vel[i, 2] = viz
