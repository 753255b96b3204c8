"""Updates of one DPDE pair (layer 1 of the DPDE sweeps, SER and force loop).

Notation (:mod:`dissipy.forces.dpde_thermostat`): ``e = e_ij``, ``v = v_ij``,
``u = e . v``, ``w = (I - e e^T) v``, ``mu_inv = 1/m_i + 1/m_j``, ``chi`` the pair weight,
``b_i = 1/T_i = s_i'(eps_i)`` (k_B = 1), ``Theta_ij = 2 / (b_i + b_j)`` (so that
``beta_ij = 1/Theta_ij``), ``gamma_ij = sigma^2 (b_i + b_j) / 4``. Every function returns
the momentum impulse ``(px, py, pz)`` on ``i`` (``-p`` goes to ``j``) and/or the change of
the internal energies; nothing here writes memory or raises. Invalid states are reported
through the returned flags and counted by the loop drivers in an ``int64`` counters array
(layout ``CNT_*`` below).

Energy bookkeeping of a mechanical move: an impulse ``p`` changes the pair's kinetic energy
by exactly ``dKE = p . v + mu_inv |p|^2 / 2`` (= ``(|v'|^2 - |v|^2) / (2 mu_inv)``), and each
partner receives ``-dKE / 2``, so ``KE + eps_i + eps_j`` is conserved to round-off and the
impulse is along ``e`` (and ``w``), so ``p_i + p_j`` is conserved too.

* :func:`ssa_mech_pair`: Shardlow's S1 step of the pair dynamics on ``v_ij`` with the
  friction frozen at the current internal energies (LAMMPS ``fix shardlow`` with
  ``pair dpd/fdt/energy``; Larentzos et al., Comput. Phys. Commun. 185, 1987 (2014)).
* :func:`metropolis_mech_pair`: the Metropolized move of Stoltz (J. Comput. Phys. 340, 451
  (2017), arXiv:1612.04154): an exact Ornstein–Uhlenbeck proposal at frozen friction,
  ``u' = alpha_n u + sqrt(var_n) G`` with ``alpha_n = exp(-gamma_n chi^2 dt mu_inv)``,
  ``var_n = (1 - alpha_n^2) Theta_n mu_inv`` (the stationary variance of the frozen OU
  process), energies ``E_k = eps_k - Delta``, ``Delta = (u'^2 - u^2) / (4 mu_inv)``, and the
  Metropolis–Hastings ratio with the reverse proposal computed at ``(E_i, E_j)``.
* :func:`conduction_pair`, :func:`metropolis_conduction_pair`: the heat exchange
  ``eps_i += d (b_i - b_j) + sqrt(2 d) zeta``, ``eps_j -= same``, ``d = kappa chi^2 dt``
  (an Euler step of the conduction SDE; Metropolized it is a MALA move in ``eps_i`` at fixed
  ``eps_i + eps_j``).
* :func:`ser_pair_impulse`: the explicit pair impulse of SER (Homman et al., J. Chem. Phys.
  144, 024112 (2016)).
* :func:`force_pair`: F^D + F^R and ``d eps/dt`` for the velocity-Verlet DPDE force loop
  (LAMMPS ``fix dpd/energy``).

The invariant law used by the Metropolis tests. For an isolated pair with frozen positions
the mechanical dynamics keeps the total momentum, ``E = mu u^2/2 (+ mu |w|^2/2) + eps_i +
eps_j`` and ``eps_i - eps_j`` constant, so, with ``a = eps_i + mu |v|^2/4`` and
``b = eps_j + mu |v|^2/4`` fixed, the invariant law of the relative velocity is
``rho(v) dv ∝ exp(s_i(a - mu |v|^2/4) + s_j(b - mu |v|^2/4)) dv`` on
``mu |v|^2 / 4 < min(a, b)`` (the change of variables (u, eps_i, eps_j) -> (u, E, eps_i -
eps_j) has a constant Jacobian). For ideal laws ``s = C ln eps`` and ``a = b``,
``t = mu u^2 / (4 a)`` follows ``Beta(1/2, C_i + C_j + 1)`` (``Beta(3/2, ...)`` for ``|v|``
with the perpendicular part), so ``<mu u^2> = 2 a / (C_i + C_j + 3/2)``. Conduction alone
keeps ``eps_i + eps_j = E``: ``eps_i / E ~ Beta(C_i + 1, C_j + 1)``.

On the dimension of the noise in the Hastings ratio: the proposal density of a
``d``-dimensional isotropic Gaussian move is ``(2 pi var)^(-d/2) exp(-|G|^2/2)``, so the
ratio of the reverse to the forward density carries ``(var_n / var_r)^(d/2)``, i.e.
``(sigma_n / sigma_r)^d``. Simol's first power is right for the scalar move along ``e``;
the perpendicular move lives in the plane (``d = 2``) and carries ``var_n / var_r``.
"""

import math

import numba as nb

from ..statelaws.dispatch import entropy_and_inverse_temperature
from .fd_pair import shardlow_s1_impulse

#: counters of the DPDE kernels (an ``int64`` array of ``NCOUNTERS``, accumulated)
CNT_MECH_MOVES = 0       # mechanical pair moves attempted
CNT_MECH_REJECTED = 1    # ... rejected by the Metropolis test (including the next line)
CNT_MECH_NEGATIVE = 2    # ... that would have made an internal energy <= 0 (or invalid)
CNT_COND_MOVES = 3       # conduction moves attempted
CNT_COND_REJECTED = 4
CNT_COND_NEGATIVE = 5
CNT_INVALID = 6          # pairs skipped because a current internal energy is invalid
CNT_FIRST_TAG = 7        # tag of the first particle met in an invalid state (-1: none)
NCOUNTERS = 8


@nb.njit(cache=True, inline="always")
def valid_inverse_temperature(b):
    """Whether ``b = 1/T`` is a usable inverse temperature (finite and > 0; NaN is not)."""
    return b > 0.0 and b < math.inf


@nb.njit(cache=True, inline="always")
def _accept(log_a, uniform):
    """Metropolis test ``U < min(1, A)``: ``log A >= 0`` or ``log U < log A`` (NaN: false).

    The logarithm of the uniform is taken only when needed.
    """
    return log_a >= 0.0 or math.log(uniform) < log_a


@nb.njit(cache=True, inline="always")
def pair_friction(sigma, b_i, b_j):
    """``gamma_ij = sigma^2 beta_ij / 2`` with ``beta_ij = (b_i + b_j) / 2`` [mass/time]."""
    return 0.25 * sigma * sigma * (b_i + b_j)


@nb.njit(cache=True, inline="always")
def in_plane(x1, x2, x3, ex, ey, ez):
    """``(I - e e^T) x``: for ``x`` a standard normal vector, a standard normal in the plane."""
    d = x1 * ex + x2 * ey + x3 * ez
    return x1 - d * ex, x2 - d * ey, x3 - d * ez


@nb.njit(cache=True, inline="always")
def perp_ou_move(vx, vy, vz, u, ex, ey, ez, alpha, sd, x1, x2, x3):
    """The in-plane part of an OU proposal: ``w' = alpha w + sd (I - e e) x``.

    Returns ``(w, w', |n|^2)`` as ``wx, wy, wz, w1x, w1y, w1z, nn`` with ``w = v - u e`` and
    ``n = (I - e e) x`` (for the Hastings ratio).
    """
    nx, ny, nz = in_plane(x1, x2, x3, ex, ey, ez)
    wx = vx - u * ex
    wy = vy - u * ey
    wz = vz - u * ez
    return (wx, wy, wz, alpha * wx + sd * nx, alpha * wy + sd * ny, alpha * wz + sd * nz,
            nx * nx + ny * ny + nz * nz)


@nb.njit(cache=True, inline="always")
def ssa_mech_pair(v, e, mu_inv, sigma, sigma_perp, b_i, b_j, chi, dt, noise):
    """Energy-conserving S1 pair step at frozen friction: ``(px, py, pz, deps)``.

    ``p = S1(u, gamma_ij, sigma, xi) e + S1(w, gamma_perp,ij, sigma_perp, (I - e e) x)``
    (:func:`dissipy.forces.fd_pair.shardlow_s1_impulse`, linear, hence applied component by
    component to the in-plane vectors), ``deps = -(p . v + mu_inv |p|^2 / 2) / 2`` for each
    partner. ``v = v_ij``, ``e = e_ij`` (3-tuples), ``noise = (xi, x1, x2, x3)`` (standard
    normals along ``e`` and of the vector ``x``).
    """
    vx, vy, vz = v
    ex, ey, ez = e
    xi, x1, x2, x3 = noise
    u = ex * vx + ey * vy + ez * vz
    dp = shardlow_s1_impulse(u, mu_inv, pair_friction(sigma, b_i, b_j), sigma, chi, dt, xi)
    px = dp * ex
    py = dp * ey
    pz = dp * ez
    if sigma_perp > 0.0:
        gp = pair_friction(sigma_perp, b_i, b_j)
        nx, ny, nz = in_plane(x1, x2, x3, ex, ey, ez)
        px += shardlow_s1_impulse(vx - u * ex, mu_inv, gp, sigma_perp, chi, dt, nx)
        py += shardlow_s1_impulse(vy - u * ey, mu_inv, gp, sigma_perp, chi, dt, ny)
        pz += shardlow_s1_impulse(vz - u * ez, mu_inv, gp, sigma_perp, chi, dt, nz)
    dke = px * vx + py * vy + pz * vz + 0.5 * mu_inv * (px * px + py * py + pz * pz)
    return px, py, pz, -0.5 * dke


@nb.njit(cache=True, inline="always")
def _frozen_ou(sigma, b_i, b_j, k, mu_inv):
    """``(alpha, var)`` of the frozen pair OU step: ``k = chi^2 dt mu_inv``.

    ``alpha = exp(-gamma_ij k)``, ``var = (1 - alpha^2) Theta_ij mu_inv`` with
    ``Theta_ij = 2/(b_i + b_j) = sigma^2 / (2 gamma_ij)``.
    """
    x = pair_friction(sigma, b_i, b_j) * k
    return math.exp(-x), -math.expm1(-2.0 * x) * 2.0 / (b_i + b_j) * mu_inv


@nb.njit(cache=True, inline="always")
def metropolis_mech_pair(v, e, coef, state_i, state_j, law_i, law_j, noise, uniform):
    """Metropolized mechanical move (Stoltz 2017).

    Parameters
    ----------
    v, e : tuple
        ``v_ij = (vx, vy, vz)`` and ``e_ij = (ex, ey, ez)``.
    coef : tuple
        ``(mu_inv, sigma, sigma_perp, chi, dt)``: ``1/m_i + 1/m_j``, noise amplitudes along
        ``e`` and in the plane, weight ``chi(r)``, time step.
    state_i, state_j : tuple
        ``(eps, 1/T, s(eps))`` of each partner (the entropy at the current energy: a sweep
        keeps it per particle instead of evaluating it again for every move).
    law_i, law_j : tuple
        ``(kind, row, table)``: each partner's state law
        (:meth:`dissipy.statelaws.StateLaws.compile`, the entries of its type).
    noise : tuple
        ``(g, x1, x2, x3)``: the standard normals along ``e`` and of the vector.
    uniform : float
        The acceptance uniform.

    Returns ``(px, py, pz, deps, accepted, negative, c_i, c_j, s_i', s_j')``: the proposed
    impulse on ``i``, the change of each internal energy ``-Delta``, whether the move is
    accepted, whether it was refused because an internal energy would leave the law's domain
    (``Delta >= min(eps_i, eps_j)`` or an invalid temperature), and ``1/T`` and ``s`` at the
    proposed energies (NaN when ``negative``). Requires ``sigma > 0`` or ``sigma_perp > 0``; a zero
    amplitude leaves its component unchanged and out of the ratio.

    Proposal (exact OU at the current friction), along ``e`` and, when ``sigma_perp > 0``,
    in the plane::

        u' = alpha_n u + sqrt(var_n) g ;  w' = alpha_n,perp w + sqrt(var_n,perp) n
        Delta = mu (|v'|^2 - |v|^2) / 4 ;  E_i = eps_i - Delta ; E_j = eps_j - Delta

    Hastings ratio (reverse coefficients ``alpha_r, var_r`` at ``(E_i, E_j)``)::

        log A = s_i(E_i) + s_j(E_j) - s_i(eps_i) - s_j(eps_j)
                + g^2/2 - (u - alpha_r u')^2 / (2 var_r) + log(var_n / var_r) / 2
                + |n|^2/2 - |w - alpha_r,perp w'|^2 / (2 var_r,perp) + log(var_n,perp / var_r,perp)

    accepted when ``log U < log A`` for the uniform ``U = uniform`` (NaN: rejected).
    """
    vx, vy, vz = v
    ex, ey, ez = e
    mu_inv, sigma, sigma_perp, chi, dt = coef
    eps_i, b_i, s_i = state_i
    eps_j, b_j, s_j = state_j
    kind_i, row_i, table_i = law_i
    kind_j, row_j, table_j = law_j
    g, x1, x2, x3 = noise
    k = chi * chi * dt * mu_inv
    u = ex * vx + ey * vy + ez * vz
    a_n = 1.0
    var_n = 0.0
    if sigma > 0.0:
        a_n, var_n = _frozen_ou(sigma, b_i, b_j, k, mu_inv)
    par = var_n > 0.0          # (an amplitude that underflows moves nothing)
    u1 = u
    if par:
        u1 = a_n * u + math.sqrt(var_n) * g
    du = u1 - u
    px = du * ex
    py = du * ey
    pz = du * ez
    dke2 = u1 * u1 - u * u                               # (|v'|^2 - |v|^2)
    perp = sigma_perp > 0.0
    wx = wy = wz = 0.0
    w1x = w1y = w1z = 0.0
    nn = 0.0
    varp_n = 0.0
    ap_n = 1.0
    if perp:
        ap_n, varp_n = _frozen_ou(sigma_perp, b_i, b_j, k, mu_inv)
        perp = varp_n > 0.0
    if perp:
        wx, wy, wz, w1x, w1y, w1z, nn = perp_ou_move(vx, vy, vz, u, ex, ey, ez, ap_n,
                                                      math.sqrt(varp_n), x1, x2, x3)
        px += w1x - wx
        py += w1y - wy
        pz += w1z - wz
        dke2 += (w1x * w1x + w1y * w1y + w1z * w1z) - (wx * wx + wy * wy + wz * wz)
    mu = 1.0 / mu_inv
    px *= mu                                             # impulse = mu (v' - v)
    py *= mu
    pz *= mu
    delta = 0.25 * mu * dke2                             # Delta = dKE / 2
    nan = math.nan
    if not (delta < eps_i and delta < eps_j):
        return px, py, pz, -delta, False, True, nan, nan, nan, nan
    e_i = eps_i - delta
    e_j = eps_j - delta
    sn_i, c_i = entropy_and_inverse_temperature(kind_i, row_i, table_i, e_i)
    sn_j, c_j = entropy_and_inverse_temperature(kind_j, row_j, table_j, e_j)
    if not (valid_inverse_temperature(c_i) and valid_inverse_temperature(c_j)):
        return px, py, pz, -delta, False, True, nan, nan, nan, nan
    log_a = sn_i + sn_j - s_i - s_j
    if par:
        a_r, var_r = _frozen_ou(sigma, c_i, c_j, k, mu_inv)
        gr = u - a_r * u1
        log_a += 0.5 * (g * g - gr * gr / var_r) + 0.5 * math.log(var_n / var_r)
    if perp:
        ap_r, varp_r = _frozen_ou(sigma_perp, c_i, c_j, k, mu_inv)
        rx = wx - ap_r * w1x
        ry = wy - ap_r * w1y
        rz = wz - ap_r * w1z
        log_a += 0.5 * (nn - (rx * rx + ry * ry + rz * rz) / varp_r) + math.log(varp_n / varp_r)
    return px, py, pz, -delta, _accept(log_a, uniform), False, c_i, c_j, sn_i, sn_j


@nb.njit(cache=True, inline="always")
def conduction_pair(kappa, alpha, chi, dt, b_i, b_j, zeta):
    """Heat ``d eps_i = kappa chi^2 (b_i - b_j) dt + sqrt(2 kappa) chi sqrt(dt) zeta``.

    ``alpha = sqrt(2 kappa)``; ``zeta`` is the conduction noise oriented from ``i``
    (antisymmetric); ``eps_j`` changes by the opposite amount.
    """
    return kappa * chi * chi * dt * (b_i - b_j) + alpha * chi * math.sqrt(dt) * zeta


@nb.njit(cache=True, inline="always")
def metropolis_conduction_pair(coef, state_i, state_j, law_i, law_j, zeta, uniform):
    """Metropolized conduction move (Stoltz 2017): ``(delta, accepted, negative, c_i, c_j,
    s_i', s_j')`` (``1/T`` and ``s`` at the proposed energies).

    ``coef = (kappa, alpha, chi, dt)``; ``state_k = (eps_k, 1/T_k, s_k)``, ``law_k = (kind,
    row, table)`` as in :func:`metropolis_mech_pair`; ``zeta`` the conduction noise,
    ``uniform`` the acceptance uniform.

    Proposal ``eps_i' = eps_i + delta``, ``eps_j' = eps_j - delta`` with ``delta`` of
    :func:`conduction_pair`; refused (``negative``) if an energy would be ``<= 0`` or
    invalid; else, with ``d = kappa chi^2 dt``, ``s = sqrt(2 d)`` and ``c = 1/T`` at the
    proposal::

        zeta_r = (eps_i - eps_i' - d (c_i - c_j)) / s
        log A  = s_i(eps_i') + s_j(eps_j') - s_i(eps_i) - s_j(eps_j) + zeta^2/2 - zeta_r^2/2

    (the noise amplitude does not depend on the state: no ratio of amplitudes). Requires
    ``kappa > 0``.
    """
    kappa, alpha, chi, dt = coef
    eps_i, b_i, s_i = state_i
    eps_j, b_j, s_j = state_j
    kind_i, row_i, table_i = law_i
    kind_j, row_j, table_j = law_j
    d = kappa * chi * chi * dt
    s = alpha * chi * math.sqrt(dt)
    delta = d * (b_i - b_j) + s * zeta
    e_i = eps_i + delta
    e_j = eps_j - delta
    nan = math.nan
    if not (e_i > 0.0 and e_j > 0.0):
        return delta, False, True, nan, nan, nan, nan
    sn_i, c_i = entropy_and_inverse_temperature(kind_i, row_i, table_i, e_i)
    sn_j, c_j = entropy_and_inverse_temperature(kind_j, row_j, table_j, e_j)
    if not (valid_inverse_temperature(c_i) and valid_inverse_temperature(c_j)):
        return delta, False, True, nan, nan, nan, nan
    zr = (-delta - d * (c_i - c_j)) / s
    log_a = sn_i + sn_j - s_i - s_j + 0.5 * (zeta * zeta - zr * zr)
    return delta, _accept(log_a, uniform), False, c_i, c_j, sn_i, sn_j


@nb.njit(cache=True, inline="always")
def ser_pair_impulse(v, e, sigma, sigma_perp, b_i, b_j, chi, dt, noise):
    """SER pair impulse ``f_ij`` (on ``i``; ``f_ji = -f_ij``), from the velocities ``v``::

        f_ij = [-gamma_ij chi^2 u dt + sigma chi sqrt(dt) xi] e
               + [-gamma_perp,ij chi^2 dt w + sigma_perp chi sqrt(dt) (I - e e) x]

    ``v = v_ij``, ``e = e_ij`` (3-tuples), ``noise = (xi, x1, x2, x3)``.
    """
    vx, vy, vz = v
    ex, ey, ez = e
    xi, x1, x2, x3 = noise
    u = ex * vx + ey * vy + ez * vz
    sq = math.sqrt(dt)
    a = -pair_friction(sigma, b_i, b_j) * chi * chi * u * dt + sigma * chi * sq * xi
    fx = a * ex
    fy = a * ey
    fz = a * ez
    if sigma_perp > 0.0:
        gp = pair_friction(sigma_perp, b_i, b_j) * chi * chi * dt
        sp = sigma_perp * chi * sq
        nx, ny, nz = in_plane(x1, x2, x3, ex, ey, ez)
        fx += -gp * (vx - u * ex) + sp * nx
        fy += -gp * (vy - u * ey) + sp * ny
        fz += -gp * (vz - u * ez) + sp * nz
    return fx, fy, fz


@nb.njit(cache=True, inline="always")
def force_pair(v, e, mu_inv, sigma, sigma_perp, b_i, b_j, chi, inv_sqrt_dt, noise):
    """DPDE dissipative + random force on ``i`` and the heating rate of each partner.

    ``(fx, fy, fz, rate)`` with ``F = [-gamma_ij chi^2 u + sigma chi xi/sqrt(dt)] e`` (+ the
    perpendicular analogue) and::

        rate = d eps_i/dt = d eps_j/dt
             = 1/2 [gamma_ij chi^2 u^2 - 1/2 sigma^2 chi^2 mu_inv - sigma chi u xi/sqrt(dt)]
               + 1/2 [gamma_perp chi^2 |w|^2 - sigma_perp^2 chi^2 mu_inv
                      - sigma_perp chi w . n / sqrt(dt)]

    (the Itô energy balance of the pair: ``d KE = -2 rate dt`` on average and in the noise).
    ``v = v_ij``, ``e = e_ij`` (3-tuples), ``noise = (xi, x1, x2, x3)``.
    """
    vx, vy, vz = v
    ex, ey, ez = e
    xi, x1, x2, x3 = noise
    u = ex * vx + ey * vy + ez * vz
    c2 = chi * chi
    r = sigma * chi * xi * inv_sqrt_dt
    gam = pair_friction(sigma, b_i, b_j)
    fpar = -gam * c2 * u + r
    fx = fpar * ex
    fy = fpar * ey
    fz = fpar * ez
    rate = 0.5 * (gam * c2 * u * u - 0.5 * sigma * sigma * c2 * mu_inv - u * r)
    if sigma_perp > 0.0:
        gp = pair_friction(sigma_perp, b_i, b_j) * c2
        sp = sigma_perp * chi * inv_sqrt_dt
        nx, ny, nz = in_plane(x1, x2, x3, ex, ey, ez)
        wx = vx - u * ex
        wy = vy - u * ey
        wz = vz - u * ez
        fx += -gp * wx + sp * nx
        fy += -gp * wy + sp * ny
        fz += -gp * wz + sp * nz
        rate += 0.5 * (gp * (wx * wx + wy * wy + wz * wz)
                       - sigma_perp * sigma_perp * c2 * mu_inv
                       - sp * (wx * nx + wy * ny + wz * nz))
    return fx, fy, fz, rate
