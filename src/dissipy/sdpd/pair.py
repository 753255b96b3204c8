"""The SDPD terms of one pair (layer 1): the conservative pressure force, the pair weight
of the fluctuation/dissipation and its coefficients, energy formulation.

*Conservative force* (Español & Revenga, Phys. Rev. E 67, 026705 (2003)): with the kernel factor
``F(r) = -W'(r)/r`` of :mod:`.smoothing` and ``r_ij = q_i - q_j``,

    F_ij = m_i m_j (P_i/rho_i^2 + P_j/rho_j^2) F(r_ij) r_ij = c_ij r_ij   [force]

(:func:`pressure_ratio` gives ``P/rho^2``, :func:`pressure_pair` the factor ``c_ij``), the
gradient of ``-sum_i eps_i(S_i, rho_i(q))`` at fixed entropies. The SDPD loops
(:func:`dissipy.sdpd.loops.sdpd_forces`) and the adaptive-resolution loops
(:mod:`dissipy.coupling.loops`) both evaluate it here.

*Fluctuation/dissipation*: Faure, Maillet, Roussel & Stoltz, Phys. Rev. E 94, 043305 (2016); Español & Revenga,
Phys. Rev. E 67, 026705 (2003); Metropolis: Faure & Stoltz, Appl. Math. Mech. 39, 83 (2018).
Notation: ``e = r_ij/r``, ``v = v_i - v_j``, ``P_par = e e^T``, ``P_perp = I - e e^T``,
``mu_inv = 1/m_i + 1/m_j``, ``F = F(r_ij)`` the kernel factor of :mod:`.smoothing`, k_B = 1.

    dp_i = -gamma^th_ij P^th v dt + sigma^th_ij P^th dB_ij ,  dp_j = -dp_i
    d eps_i = d eps_j = -(1/2) d(kinetic energy of the pair)        (theta in {par, perp})

with, for shear and bulk viscosities eta, zeta [mass/(length time)],

    chi_ij   = m_i m_j F / (rho_i rho_j)                           [length]
    gamma0_par = 10 eta/3 + 4 zeta ,  gamma0_perp = 5 eta/3 - zeta
    d_ij     = T_i T_j / (T_i + T_j)^2 (1/C_i + 1/C_j)               (heat-capacity correction)
    gamma^th = gamma0^th chi_ij (1 - d_ij)
    sigma^th = 2 sqrt(gamma0^th chi_ij T_i T_j / (T_i + T_j))

(Español–Revenga's ``a = 5 eta/3 - zeta``, ``b = 5 (zeta + eta/3)``: ``gamma_par ∝ a + b``,
``gamma_perp ∝ a``.) *Derivation of d_ij.* Along one direction the pair's relative velocity
``u`` follows ``du = -(gamma/mu_r) u dt + (sigma/mu_r) dB`` (``mu_r = 1/mu_inv``) while
``eps_i`` and ``eps_j`` both change by ``-mu_r d(u^2)/4``. The law
``exp(S_i/k_B + S_j/k_B) / (T_i T_j)`` of the lecture, written in ``u``, is invariant iff the
zero-flux condition ``b = D' + D Phi'`` holds with ``b = -gamma u/mu_r``,
``D = sigma^2/(2 mu_r^2)``, ``Phi = S_i + S_j - ln T_i - ln T_j``. With ``sigma^2 ∝
T_i T_j/(T_i + T_j)`` (it depends on ``u`` through the temperatures, hence ``D' != 0``) this
gives ``gamma = sigma^2 (1/T_i + 1/T_j)/4 (1 - d_ij)`` with the ``d_ij`` above (using
``dT_k/d eps_k = 1/C_k``), which confirms the published formula (see the Derivations page
of the documentation, section "Friction and noise with the heat-capacity correction").

This is the DPDE pair dynamics of :mod:`dissipy.forces.dpde_pair` with ``sigma`` as above,
weight ``sqrt(chi_ij)`` and effective inverse temperatures ``b_k = (1 - d_ij)/T_k``, so the
Shardlow-like step reuses :func:`dissipy.forces.dpde_pair.ssa_mech_pair`. A frozen (wall)
particle has ``1/m = 0`` and ``1/C = 0``: a heat bath at its fixed temperature.
"""

import math

import numba as nb

from .smoothing import kernel_f


@nb.njit(cache=True, inline="always")
def pressure_ratio(P, rho):
    """``P/rho^2`` of one particle [energy length^3/mass^2] (pressure [energy/length^3],
    density [mass/length^3]): its share of the pressure force (module docstring)."""
    return P / (rho * rho)


@nb.njit(cache=True, inline="always")
def pressure_pair(m_i, m_j, a_i, a_j, kernel, r, h):
    """The factor ``c_ij = m_i m_j (a_i + a_j) F(r)`` of the pressure force ``F_ij = c_ij
    r_ij`` on ``i`` (module docstring).

    Parameters
    ----------
    m_i, m_j : float
        Masses [mass].
    a_i, a_j : float
        ``P/rho^2`` of each particle (:func:`pressure_ratio`).
    kernel : int
        :data:`dissipy.sdpd.smoothing.KERNELS` id.
    r, h : float
        Distance and support radius [length] (zero for ``r >= h``).

    Returns
    -------
    float
        ``c_ij`` [force/length].
    """
    return m_i * m_j * (a_i + a_j) * kernel_f(kernel, r, h)


@nb.njit(cache=True, inline="always")
def pair_chi(share, m_i, m_j, rho_i, rho_j, kernel, r, h):
    """The weight ``chi_ij = s m_i m_j F(r) / (rho_i rho_j)`` of the pair's friction and
    noise (module docstring; the noise amplitude is ``sigma0 sqrt(chi_ij)``).

    ``share`` is the pair's share ``s`` of the SDPD representation: 1 in SDPD (the product
    is then exactly ``m_i m_j F/(rho_i rho_j)``), ``1 - w_ij`` in adaptive resolution
    (:mod:`dissipy.coupling.sweep`); masses [mass], densities [mass/length^3], distance and
    support ``r``, ``h`` [length]; ``chi`` [length] (``gamma0 chi`` is a friction [mass/time]).
    """
    return share * m_i * m_j * kernel_f(kernel, r, h) / (rho_i * rho_j)


@nb.njit(cache=True, inline="always")
def fd_coefficients(eta, zeta, T_i, T_j, inv_C_i, inv_C_j):
    """``(sigma0_par, sigma0_perp, b_i, b_j, d_ij)`` of a pair, before the weight.

    ``sigma0^th = 2 sqrt(gamma0^th T_i T_j/(T_i + T_j))`` (the noise is
    ``sigma0 sqrt(chi_ij)``), ``b_k = (1 - d_ij)/T_k``. ``d_ij >= 1`` (heat capacities too
    small) is returned as is; the caller refuses the pair.
    """
    s = T_i + T_j
    H = T_i * T_j / s
    d = H / s * (inv_C_i + inv_C_j)
    g_par = 10.0 / 3.0 * eta + 4.0 * zeta
    g_perp = 5.0 / 3.0 * eta - zeta
    s_par = 2.0 * math.sqrt(g_par * H) if g_par > 0.0 else 0.0
    s_perp = 2.0 * math.sqrt(g_perp * H) if g_perp > 0.0 else 0.0
    return s_par, s_perp, (1.0 - d) / T_i, (1.0 - d) / T_j, d


@nb.njit(cache=True, inline="always")
def frozen_ou(sigma0, b_i, b_j, k):
    """``(alpha, var)`` of the exact OU step of one direction at frozen coefficients.

    ``k = chi dt mu_inv``; ``gamma = sigma0^2 (b_i + b_j)/4 chi``,
    ``alpha = exp(-gamma dt mu_inv)``, ``var = (1 - alpha^2) Theta mu_inv`` with
    ``Theta = sigma^2/(2 gamma) = 2/(b_i + b_j)``; ``mu_inv`` is folded into the caller's
    ``k`` and the returned variance is per unit ``mu_inv``.
    """
    x = 0.25 * sigma0 * sigma0 * (b_i + b_j) * k
    return math.exp(-x), -math.expm1(-2.0 * x) * 2.0 / (b_i + b_j)


@nb.njit(cache=True, inline="always")
def log_target(S_i, T_i, S_j, T_j):
    """``log`` of the pair's invariant density ``exp(S_i + S_j)/(T_i T_j)`` (k_B = 1)."""
    return S_i + S_j - math.log(T_i) - math.log(T_j)
