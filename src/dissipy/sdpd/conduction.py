"""Heat conduction between SDPD particles: a pairwise exchange of internal energy.

Español & Revenga, Phys. Rev. E 67, 026705 (2003) give every SDPD particle a heat flux
``-2 kappa sum_j F_ij/(d_i d_j) (T_i - T_j)`` (``d`` the number density, ``F`` the kernel
factor of :mod:`.smoothing`) with its own noise. In the energy formulation (Faure, Maillet,
Roussel & Stoltz, Phys. Rev. E 94, 043305 (2016)) it becomes one more elementary pair
dynamics, conserving ``eps_i + eps_j`` exactly::

    d eps_i = kappa_ij (T_j - T_i) dt + sqrt(2 k_B kappa_ij T_i T_j) dW_ij ,
    d eps_j = -d eps_i ,                       kappa_ij = 2 kappa chi_ij ,
    chi_ij  = m_i m_j F(r_ij) / (rho_i rho_j) = F(r_ij) / (d_i d_j)          (Itô)

with ``kappa`` the thermal conductivity of the fluid (Fourier's law ``q = -kappa grad T``)
[energy / (time length temperature)], i.e. [1/(length time)] with k_B = 1, and
``dW_ji = -dW_ij``. Positions and velocities do not change.

*Fluctuation-dissipation.* On the pair's fibre (positions, momenta and every other particle
fixed, ``E = eps_i + eps_j`` fixed) the SDPD invariant law
``g(E, P) prod_k exp(S_k / k_B) / T_k`` (the lecture's; :mod:`.pair`) reduces, in
``x = eps_i``, to ``pi(x) ∝ exp(Phi)``, ``Phi = (S_i + S_j)/k_B - ln T_i - ln T_j``. For
``dx = b dt + sqrt(2 D) dW`` (Itô; generator ``L f = b f' + D f''``) the adjoint
``L* pi = -(b pi)' + (D pi)''`` vanishes with zero flux iff ``b = D' + D Phi'``. With
``dS_k/d eps_k = 1/T_k`` and ``dT_k/d eps_k = 1/C_k`` (at fixed density)::

    Phi' = (1/T_i - 1/T_j)/k_B - 1/(C_i T_i) + 1/(C_j T_j) .

* Fourier form, ``D = k_B kappa_ij T_i T_j``: ``D' = k_B kappa_ij (T_j/C_i - T_i/C_j)`` and
  ``D Phi' = kappa_ij (T_j - T_i) - k_B kappa_ij (T_j/C_i - T_i/C_j)``, so
  ``b = kappa_ij (T_j - T_i)``: the ``1/T`` factor of the SDPD measure exactly cancels the
  Itô drift of the state-dependent noise, and the drift is Español & Revenga's heat flux
  with no heat-capacity correction. This is the form used here.
* DPDE form (the lecture's ``d eps_i = kappa (1/T_i - 1/T_j) chi dt + alpha chi^(1/2) dW``,
  ``alpha^2 = 2 k_B kappa``, ``D`` constant): it keeps ``exp(S_i + S_j)``, the DPDE law. For
  the SDPD law its drift would need the correction
  ``b = kappa [(1 - k_B/C_i)/T_i - (1 - k_B/C_j)/T_j]`` (the ``-ln T`` terms of ``Phi``),
  an ``O(k_B/C)`` change, as the ``d_ij`` of the viscous pair move.

A frozen (wall) partner is a heat bath: ``1/C_j = 0`` and ``S_j(E - x) = S_j - x/T_j``, and
the same calculation gives the same formulas with ``T_j`` fixed.

*Coarse-graining.* With ``grad_i W(r_ij) = -F(r_ij) r_ij`` the SPH Laplacian
``lap T_i = -2 sum_j F_ij (T_i - T_j)/d_j`` is exact for quadratic fields in the continuum
(``int F x^2 d^3r = int W d^3r = 1``), so ``d eps_i/dt = V_i kappa lap T_i`` with
``V_i = 1/d_i`` gives ``kappa_ij = 2 kappa F_ij/(d_i d_j) = 2 kappa chi_ij``. The energy per
unit volume of the fluid is ``rho c_v T`` (``m c_v = C + 1.5 k_B corr``: the particle's own
kinetic part, :mod:`.eos`, exchanged locally with ``eps`` by the viscous pair moves), so a
temperature mode ``exp(i k.x)`` of wavelength much larger than ``h`` decays at
``kappa k^2/(rho c_v)``: thermal diffusivity ``D_T = kappa/(rho c_v)``. At finite ``k h``
the kernel gives ``k_eff^2 = 2 int F(r) (1 - sin(kr)/(kr)) d^3r = k^2 (1 - k^2 <r^4 F>/30
+ ...)`` (:func:`kernel_wavenumber_squared`; Lucy: ``k^2 (1 - (kh)^2/48 + ...)``). A fluid
whose pressure depends on ``T`` relaxes the mode at constant pressure (``c_p`` instead of
``c_v``); the Tait law has no thermal pressure.

*Integration* (one more pair move of the Shardlow-like splitting: every pair in the order of
the list's schedule, after the viscous sweep; :func:`sdpd_conduction_sweep`). At frozen
coefficients (``T``, ``C``, ``D`` of the current state) the drift is linear in ``x``,
``b = -lambda (x - x*)`` with ``lambda = kappa_ij (1/C_i + 1/C_j)`` and
``x* - x = (T_j - T_i)/(1/C_i + 1/C_j)``; the step is the exact Ornstein-Uhlenbeck step of
that frozen process::

    delta = (T_j - T_i)/(1/C_i + 1/C_j) (1 - exp(-lambda dt))
            + sqrt(D (1 - exp(-2 lambda dt))/lambda) zeta ,   eps_i += delta, eps_j -= delta

(weakly first order, like the Euler step; its drift never overshoots the common temperature,
whatever ``dt``, for the separable equations of state). ``SDPD_SSA``: a move that would take
an internal energy out of its equation of state's domain is not applied and is counted
(``CNT_COND_NEGATIVE``; the integrator stops the run). ``SDPD_METROPOLIS``: the step is a
proposal, accepted with the Metropolis-Hastings ratio of ``pi`` (the reverse proposal at the
proposed state); invalid proposals are rejected (``CNT_COND_REJECTED`` and
``CNT_COND_NEGATIVE``), so ``eps`` stays in the domain and the law is exact.

Noise: ``zeta`` is :func:`dissipy.random.ziggurat.pair_noise_fast` on ``STREAM_SDPD_COND``
(at level ``step``), taken as acting on the particle with the lower tag (antisymmetric);
Metropolis uniforms are word 1 of ``STREAM_SDPD_ACCEPT`` (word 0 is the viscous move's).
Results depend neither on the storage order nor on the thread count.
"""

import functools
import math

import numba as nb
import numpy as np

from ..forces.dpde_pair import CNT_COND_MOVES, CNT_COND_NEGATIVE, CNT_COND_REJECTED
from ..forces.partners import gather_partners
from ..kernels import named_after, specialised
from ..random.batch import block_noise, block_uniform, pair_blocks
from ..random.philox import STREAM_SDPD_ACCEPT, STREAM_SDPD_COND
from ..random.ziggurat import pair_noise_fast
from .eos_kernels import eos_entropy, eos_state
from .pair import log_target, pair_chi
from .smoothing import kernel_f, kernel_id
from .sweep import (SDPD_METROPOLIS, SDPD_SSA, _temperature, _valid, colour_task_driver,
                    linear_energies, row_state)

__all__ = ["conduction_step", "conduction_noise", "sdpd_conduction_sweep",
           "sdpd_conduction_sweep_parallel", "kernel_wavenumber_squared"]


@nb.njit(cache=True, inline="always")
def conduction_step(kpair, T_i, T_j, ic_i, ic_j, dt):
    """``(shift, std)`` of the frozen-coefficient conduction step of one pair.

    ``delta = shift + std zeta`` is the gain of internal energy of ``i`` (``j`` loses it),
    ``zeta`` a standard normal (module docstring)::

        lambda = kpair (ic_i + ic_j)
        shift  = (T_j - T_i) (1 - exp(-lambda dt)) / (ic_i + ic_j)
        std    = sqrt(kpair T_i T_j (1 - exp(-2 lambda dt)) / lambda)

    Parameters
    ----------
    kpair : float
        ``kappa_ij = 2 kappa chi_ij`` [energy/(time temperature)] (> 0).
    T_i, T_j : float
        Temperatures [energy] (k_B = 1).
    ic_i, ic_j : float
        ``1/C`` [1/k_B] (zero for a frozen partner: a heat bath).
    dt : float
        Time step.
    """
    a = ic_i + ic_j
    lam = kpair * a
    x = lam * dt
    D = kpair * T_i * T_j
    if x > 0.0:
        return (T_j - T_i) * (-math.expm1(-x)) / a, math.sqrt(D * (-math.expm1(-2.0 * x)) / lam)
    return kpair * (T_j - T_i) * dt, math.sqrt(2.0 * D * dt)


@nb.njit(cache=True)
def conduction_noise(seed, step, tag_i, tag_j):
    """``zeta`` of the pair ``(i, j)`` seen from ``i`` (antisymmetric), drawn pair by pair
    (the bits of the sweep's blocks; for tests and references)."""
    z = pair_noise_fast(seed, np.int64(STREAM_SDPD_COND), step, tag_i, tag_j, True)  # typed
    return -z if tag_i > tag_j else z


@nb.njit(inline="always")
def _partner_state(fr, T, S, gain, kind, row, table, m, eps, rho):
    """``(T', 1/C', S')`` of a partner whose internal energy changes by ``gain``; a frozen
    partner is a bath (``T`` fixed, ``S' = S + gain/T``); NaN ``T'`` when invalid."""
    if fr:
        return T, 0.0, S + gain / T
    T1, _, C1 = eos_state(kind, row, table, m, eps + gain, rho)
    if not (T1 > 0.0 and T1 < math.inf and C1 > 0.0):
        return math.nan, math.nan, math.nan
    return T1, 1.0 / C1, eos_entropy(kind, row, table, m, eps + gain, rho)


@nb.njit(inline="always")
def _metropolis_conduction(kpair, dt, state_i, state_j, pair, kind, row, table, masses, rho,
                           zeta, uniform):
    """Proposal and test of one conduction move: ``(delta, ok, negative)``.

    ``state_k = (eps_k, T_k, 1/C_k, S_k)``, ``pair = (i, j, ti, tj, frozen_i, frozen_j)``::

        log A = Phi(x') - Phi(x) + (zeta^2 - zeta_r^2)/2 + ln(std/std_r),
        zeta_r = (-delta - shift_r)/std_r          (shift_r, std_r at the proposal)
    """
    eps_i, T_i, ic_i, S_i = state_i
    eps_j, T_j, ic_j, S_j = state_j
    i, j, ti, tj, fr_i, fr_j = pair
    shift, std = conduction_step(kpair, T_i, T_j, ic_i, ic_j, dt)
    delta = shift + std * zeta
    if not (std > 0.0):
        return delta, False, False
    T1i, jc_i, S1i = _partner_state(fr_i, T_i, S_i, delta, kind[ti], row[ti], table[ti],
                                    masses[i], eps_i, rho[i])
    T1j, jc_j, S1j = _partner_state(fr_j, T_j, S_j, -delta, kind[tj], row[tj], table[tj],
                                    masses[j], eps_j, rho[j])
    if not (T1i > 0.0 and T1j > 0.0):       # NaN: out of the domain
        return delta, False, True
    shift_r, std_r = conduction_step(kpair, T1i, T1j, jc_i, jc_j, dt)
    zr = (-delta - shift_r) / std_r
    log_a = (log_target(S1i, T1i, S1j, T1j) - log_target(S_i, T_i, S_j, T_j)
             + 0.5 * (zeta * zeta - zr * zr) + math.log(std / std_r))
    ok = log_a >= 0.0 or math.log(uniform) < log_a
    return delta, ok, False


def _task_factory(SCHEME):
    """The rows of one task for the closure constant ``SCHEME`` (as
    :func:`dissipy.sdpd.sweep._sweep_task_factory`)."""

    @nb.njit(error_model="numpy")
    @named_after(scheme=SCHEME)
    def _conduction_task(t, cells, part, geo, fields, pairs, sph, eos, params, key):
        """The rows of task ``t``, in order; its counters into row ``t`` of ``part``
        (moves, rejected, negative, invalid, first tag). Groups: :func:`_conduction_body`,
        ``eos = (eps, kind, row, table, lin_c, lin_C)``."""
        cell_start, task_cells = cells
        pos, L, periodic = geo
        masses, frozen, typeid, tags = fields
        nbr, count = pairs
        cut_sq, kernel, h, rho = sph
        eps, kind, row, table, lin_c, lin_C = eos
        kappa, dt = params
        seed, step = key
        cap = nbr.shape[1]
        hit_j = np.empty(cap, np.int64)
        hit_d = np.empty((5, cap))
        words = np.empty((4, cap), np.uint64)
        words_acc = np.empty((4, cap if SCHEME == SDPD_METROPOLIS else 0), np.uint64)
        n_mv = n_rej = n_neg = n_inv = 0
        first = -1
        for i in range(cell_start[task_cells[t, 0]], cell_start[task_cells[t, 1]]):
            ti = typeid[i]
            fr_i = frozen[i]
            eps_i = eps[i]
            T_i, C_i, S_i = row_state(lin_c, lin_C, i, kind, row, table, masses, eps_i, rho,
                                      ti, SCHEME == SDPD_METROPOLIS)
            nh = gather_partners(i, pos, typeid, nbr, count, cut_sq, L, periodic, hit_j,
                                 hit_d)
            pair_blocks(seed, STREAM_SDPD_COND, step, tags[i], tags, hit_j, nh, words)
            if SCHEME == SDPD_METROPOLIS:
                pair_blocks(seed, STREAM_SDPD_ACCEPT, step, tags[i], tags, hit_j, nh,
                            words_acc)
            for k in range(nh):
                j = hit_j[k]
                tj = typeid[j]
                fr_j = frozen[j]
                kap = kappa[ti, tj]
                if (fr_i and fr_j) or not (kap > 0.0):
                    continue
                eps_j = eps[j]
                T_j, C_j = _temperature(lin_c, lin_C, j, kind, row, table, masses, eps_j,
                                        rho, tj)
                if not (_valid(T_i, C_i, fr_i) and _valid(T_j, C_j, fr_j)):
                    n_inv += 1
                    if first < 0:
                        first = tags[i] if not _valid(T_i, C_i, fr_i) else tags[j]
                    continue
                ic_i = 0.0 if fr_i else 1.0 / C_i
                ic_j = 0.0 if fr_j else 1.0 / C_j
                r = math.sqrt(hit_d[3, k])
                chi = pair_chi(1.0, masses[i], masses[j], rho[i], rho[j], kernel, r, h)
                kpair = 2.0 * kap * chi
                if not (kpair > 0.0):
                    continue
                zeta = block_noise(words, k, seed, STREAM_SDPD_COND, step, tags[i], tags[j],
                                   True)
                if tags[i] > tags[j]:
                    zeta = -zeta
                n_mv += 1
                T1i, C1i = T_i, C_i
                if SCHEME == SDPD_SSA:
                    shift, std = conduction_step(kpair, T_i, T_j, ic_i, ic_j, dt)
                    delta = shift + std * zeta
                    T1j, C1j = T_j, C_j
                    if not fr_i:
                        T1i, C1i = _temperature(lin_c, lin_C, i, kind, row, table, masses,
                                                eps_i + delta, rho, ti)
                    if not fr_j:
                        T1j, C1j = _temperature(lin_c, lin_C, j, kind, row, table, masses,
                                                eps_j - delta, rho, tj)
                    ok = _valid(T1i, C1i, fr_i) and _valid(T1j, C1j, fr_j)
                    if not ok:
                        n_neg += 1
                        if first < 0:
                            first = tags[i] if not _valid(T1i, C1i, fr_i) else tags[j]
                else:
                    S_j = 0.0
                    if not fr_j:
                        S_j = eos_entropy(kind[tj], row[tj], table[tj], masses[j], eps_j,
                                          rho[j])
                    uni = block_uniform(words_acc, 1, k)
                    delta, ok, neg = _metropolis_conduction(
                        kpair, dt, (eps_i, T_i, ic_i, S_i), (eps_j, T_j, ic_j, S_j),
                        (i, j, ti, tj, fr_i, fr_j), kind, row, table, masses, rho, zeta, uni)
                    if not ok:
                        n_rej += 1
                        if neg:
                            n_neg += 1
                if ok:
                    if not fr_i:
                        eps_i += delta
                        if SCHEME == SDPD_METROPOLIS:
                            T_i, C_i = _temperature(lin_c, lin_C, i, kind, row, table, masses,
                                                    eps_i, rho, ti)
                            S_i = eos_entropy(kind[ti], row[ti], table[ti], masses[i],
                                              eps_i, rho[i])
                        else:
                            T_i, C_i = T1i, C1i
                    if not fr_j:
                        eps[j] = eps_j - delta
            eps[i] = eps_i
        part[t, 0] = n_mv
        part[t, 1] = n_rej
        part[t, 2] = n_neg
        part[t, 3] = n_inv
        part[t, 4] = first

    return _conduction_task


_DRIVE = colour_task_driver(_task_factory, CNT_COND_MOVES, CNT_COND_REJECTED,
                            CNT_COND_NEGATIVE)


@nb.njit(inline="always")
def _conduction_body(geo, fields, nlist, sph, eos, params, key, scheme, counters):
    """The conduction sweep over the colours and tasks of the schedule (the driver of the
    viscous sweep, :func:`dissipy.sdpd.sweep.colour_task_driver`).

    Groups: ``geo = (pos, L, periodic)``, ``fields = (masses, frozen, typeid, tags)``,
    ``nlist = (nbr, count, schedule)``, ``sph = (cut_sq, kernel, h, rho)``,
    ``eos = (eps, kind, row, table)`` (``eps`` updated), ``params = (kappa, dt)``,
    ``key = (seed, step)``; ``counters`` accumulated in place.
    """
    masses, typeid = fields[0], fields[2]
    nbr, count, schedule = nlist
    eps, kind, row, table = eos
    lin_c, lin_C = linear_energies(typeid, kind, row, table, masses, sph[3])
    _DRIVE(schedule, (nbr, count), geo, fields, sph, (eps, kind, row, table, lin_c, lin_C),
           params, key, scheme, counters)


@functools.cache
def _conduction_kernel(scheme, threaded):
    """The compiled conduction sweep of one scheme, serial or threaded."""
    SCHEME, THREADED = scheme, threaded

    def sdpd_conduction_kernel(geo, fields, nlist, sph, eos, params, key, counters):
        cache_key = THREADED  # noqa: F841 (dissipy.kernels: serial and threaded keys differ)
        _conduction_body(geo, fields, nlist, sph, eos, params, key, SCHEME, counters)

    return specialised(sdpd_conduction_kernel, threaded)


def _call(threaded, pos, masses, frozen, typeid, tags, L, periodic, nbr, count, cut_sq, kernel,
          h, rho, eps, kind, row, table, kappa, dt, seed, step, scheme, counters, schedule):
    _conduction_kernel(int(scheme), threaded)(
        (pos, L, periodic), (masses, frozen, typeid, tags), (nbr, count, schedule),
        (cut_sq, kernel, h, rho), (eps, kind, row, table), (kappa, float(dt)),
        (seed, step), counters)


def sdpd_conduction_sweep(pos, masses, frozen, typeid, tags, L, periodic, nbr, count, cut_sq,
                          kernel, h, rho, eps, kind, row, table, kappa, dt, seed, step, scheme,
                          counters, schedule):
    """One conduction sweep of length ``dt`` over every pair, in the schedule's order.

    Parameters
    ----------
    pos : (N, 3) float64
        Positions (not changed).
    masses : (N,) float64
    frozen : (N,) bool
        Frozen (wall) particles: heat baths at their temperature (``eps`` not changed).
    typeid, tags : (N,) int
    L, periodic, nbr, count, cut_sq, kernel, h
        As :func:`dissipy.sdpd.sweep.sdpd_sweep`.
    rho : (N,) float64
        Densities [mass/length^3] of the current positions.
    eps : (N,) float64
        Internal energies [energy], updated in place.
    kind, row, table
        The equations of state (:meth:`dissipy.sdpd.eos.EquationsOfState.compile`).
    kappa : (nt, nt) float64
        Thermal conductivity of each type pair [energy/(time length temperature)];
        pairs with ``kappa = 0`` are skipped.
    dt : float
    seed, step : int
        The noise key.
    scheme : int
        ``SDPD_SSA`` or ``SDPD_METROPOLIS``.
    counters : (NCOUNTERS,) int64
        Accumulated in place: ``CNT_COND_MOVES``, ``CNT_COND_REJECTED``,
        ``CNT_COND_NEGATIVE``, ``CNT_INVALID`` (pairs met in an invalid state),
        ``CNT_FIRST_TAG``.
    schedule : tuple
        ``(cell_start, task_cells, colour_start)`` of the list (or
        :func:`dissipy.forces.driver.row_order`).
    """
    _call(False, pos, masses, frozen, typeid, tags, L, periodic, nbr, count, cut_sq, kernel, h,
          rho, eps, kind, row, table, kappa, dt, seed, step, scheme, counters, schedule)


def sdpd_conduction_sweep_parallel(pos, masses, frozen, typeid, tags, L, periodic, nbr, count,
                                   cut_sq, kernel, h, rho, eps, kind, row, table, kappa, dt,
                                   seed, step, scheme, counters, schedule):
    """:func:`sdpd_conduction_sweep` with the tasks of each colour on numba threads (same
    bits)."""
    _call(True, pos, masses, frozen, typeid, tags, L, periodic, nbr, count, cut_sq, kernel, h,
          rho, eps, kind, row, table, kappa, dt, seed, step, scheme, counters, schedule)


def kernel_wavenumber_squared(kernel, h, k, n=4001):
    """``k_eff^2 = 2 int F(r) (1 - sin(k r)/(k r)) d^3 r`` [1/length^2]: the rate factor of a
    mode ``exp(i k.x)`` under the continuum SPH Laplacian of the conduction (``k^2`` for
    ``k h -> 0``); ``kernel`` a name of :mod:`.smoothing`. Simpson's rule on ``n`` nodes."""
    kid = kernel_id(kernel, "kernel") if isinstance(kernel, str) else int(kernel)
    r = np.linspace(0.0, h, n)
    f = np.array([kernel_f(kid, x, h) for x in r])
    kr = k * r
    g = 1.0 - np.sinc(kr / np.pi)
    y = 2.0 * f * g * 4.0 * np.pi * r * r
    w = np.ones(n)
    w[1:-1:2] = 4.0
    w[2:-1:2] = 2.0
    return float((r[1] - r[0]) / 3.0 * np.dot(w, y))
