"""Sequential pairwise fluctuation/dissipation sweep over a half neighbour list.

Pairs are visited in list order (row ``i`` ascending, then its listed partners); each pair
sees the velocities already updated by the pairs before it. Because rows are sorted by
(cell, tag) at every list rebuild (:mod:`dissipy.neighbor.cells`), this order depends only on
positions and tags, not on how the user stored the particles. The noise of a pair is keyed on
(seed, stream, step) and counted by its tags.

Schemes (pair updates in :mod:`.fd_pair`): ``SHARDLOW_S1`` and ``EXACT_OU`` (Peters).
"""

import math

import numba as nb

from ..random.philox import STREAM_PETERS, STREAM_SHARDLOW, pair_noise, pair_noise_scalar
from ..state.geometry import separation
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
             seed, step, gaussian, scheme):
    """Apply one fluctuation/dissipation step of length ``dt`` to every pair, in order."""
    stream = STREAM_SHARDLOW if scheme == SHARDLOW_S1 else STREAM_PETERS
    n = pos.shape[0]
    for i in range(n):
        ti = typeid[i]
        for c in range(count[i]):
            j = nbr[i, c]
            tj = typeid[j]
            rct = th[ti, tj, TH_RCUT]
            dx, dy, dz = separation(pos, i, j, L, periodic)
            r2 = dx * dx + dy * dy + dz * dz
            if r2 >= rct * rct:
                continue
            r = math.sqrt(r2)
            chi = weight(r, rct, th[ti, tj, TH_EXPONENT])
            ex = dx / r
            ey = dy / r
            ez = dz / r
            mi = inv_mass[i]
            mj = inv_mass[j]
            mu_inv = mi + mj
            vx = vel[i, 0] - vel[j, 0]
            vy = vel[i, 1] - vel[j, 1]
            vz = vel[i, 2] - vel[j, 2]
            u = ex * vx + ey * vy + ez * vz
            gperp = th[ti, tj, TH_GAMMA_PERP]
            if gperp > 0.0:
                xi, x1, x2, x3 = pair_noise(seed, stream, step, tags[i], tags[j], gaussian)
            else:
                xi = pair_noise_scalar(seed, stream, step, tags[i], tags[j], gaussian)
            dp = _impulse(scheme, u, mu_inv, th[ti, tj, TH_GAMMA], th[ti, tj, TH_SIGMA], kT,
                          chi, dt, xi)
            px = dp * ex
            py = dp * ey
            pz = dp * ez
            if gperp > 0.0:
                # perpendicular plane: orthonormal basis (b1, b2) of e_perp, noise projected
                wx = vx - u * ex
                wy = vy - u * ey
                wz = vz - u * ez
                xe = x1 * ex + x2 * ey + x3 * ez
                nx = x1 - xe * ex
                ny = x2 - xe * ey
                nz = x3 - xe * ez
                # the update is linear and isotropic in the plane: apply it per component of
                # the in-plane velocity w and the in-plane noise n (variance 1 per direction)
                # along the unit vectors of w and of the part of n orthogonal to w.
                wn = math.sqrt(wx * wx + wy * wy + wz * wz)
                if wn > 0.0:
                    ax, ay, az = wx / wn, wy / wn, wz / wn
                else:  # any unit vector in the plane
                    ax, ay, az = ey, -ex, 0.0
                    an = math.sqrt(ax * ax + ay * ay)
                    if an == 0.0:
                        ax, ay, az = 1.0, 0.0, 0.0
                    else:
                        ax, ay, az = ax / an, ay / an, 0.0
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
            vel[i, 0] += px * mi
            vel[i, 1] += py * mi
            vel[i, 2] += pz * mi
            vel[j, 0] -= px * mj
            vel[j, 1] -= py * mj
            vel[j, 2] -= pz * mj
