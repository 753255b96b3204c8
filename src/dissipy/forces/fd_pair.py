"""Closed-form updates of one pair's fluctuation/dissipation dynamics (layer 1 of the sweeps).

The elementary dynamics of the pair (lecture, "DPD: numerical schemes"), with
``mu = m_i m_j / (m_i + m_j)`` and ``u = e_ij . v_ij``::

    d(mu u) = -gamma chi^2 u dt + sigma chi dW,       sigma^2 = 2 gamma k_B T

(the same for each perpendicular component with ``gamma_perp``). Each function returns the
momentum impulse ``dp`` along the direction considered: ``p_i += dp``, ``p_j -= dp``, so the
pair's momentum is conserved exactly.

* :func:`shardlow_s1_impulse`: Shardlow's S1 step (explicit half step, then an implicit half
  step solved in closed form), one noise number used in both halves. For an isolated pair this
  is a Crank–Nicolson step of the Ornstein–Uhlenbeck process whose stationary variance is
  exactly ``k_B T / mu`` for any dt. T. Shardlow, SIAM J. Sci. Comput. 24, 1267 (2003).
* :func:`exact_ou_impulse`: the exact solution of the Ornstein–Uhlenbeck process over dt
  (E. A. J. F. Peters, Europhys. Lett. 66, 311 (2004)).
"""

import math

import numba as nb


@nb.njit(cache=True, inline="always")
def shardlow_s1_impulse(u, mu_inv, gamma, sigma, chi, dt, xi):
    """Impulse of the S1 pair step for velocity component ``u`` (noise ``xi``)."""
    s = 0.5 * sigma * chi * math.sqrt(dt) * xi          # s = (sigma/2) chi sqrt(dt) xi
    g = 0.5 * gamma * chi * chi * dt                    # g = (gamma/2) chi^2 dt
    a = s - g * u                                       # explicit half step
    u1 = u + a * mu_inv
    b = (s - g * u1) / (1.0 + g * mu_inv)               # implicit half step, closed form
    return a + b


@nb.njit(cache=True, inline="always")
def exact_ou_impulse(u, mu_inv, gamma, kT, chi, dt, xi):
    """Impulse of the exact Ornstein–Uhlenbeck step for velocity component ``u``."""
    mu = 1.0 / mu_inv
    w = gamma * chi * chi * dt * mu_inv                  # W = gamma chi^2 dt / mu
    damp = -math.expm1(-w)                              # 1 - exp(-W)
    spread = -math.expm1(-2.0 * w)                      # 1 - exp(-2W)
    return -mu * damp * u + math.sqrt(kT * mu * spread) * xi
