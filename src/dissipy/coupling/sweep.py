"""The fluctuation/dissipation sweep of adaptive-resolution DPDE/SDPD (layer 2), serial.

Every listed pair in turn (rows ascending, partners in list order), two Shardlow S1 moves at
frozen coefficients (:func:`dissipy.forces.dpde_pair.ssa_mech_pair`), each conserving energy
and momentum to round-off (each partner takes half the loss of kinetic energy):

1. the DPDE move weighted by ``w_ij``: noise ``sigma_D``, weight ``chi = sqrt(w_ij)
   (1 - r/r_c)``, friction ``sigma_D^2 (b_i + b_j)/4 chi^2`` (Español, Europhys. Lett. 40,
   631 (1997); Avalos & Mackie, Europhys. Lett. 40, 141 (1997)), noise on ``STREAM_DPDE_MECH``;
2. the SDPD move weighted by ``1 - w_ij`` (:mod:`dissipy.sdpd.pair`): ``chi = sqrt((1 -
   w_ij) m_i m_j F(r) / (rho_i rho_j))``, ``sigma0`` from the viscosities, inverse
   temperatures ``(1 - d_ij)/T_k`` (the heat-capacity correction), noise of
   :func:`dissipy.sdpd.noise.sdpd_pair_noise`.

Both use the *blended* temperature of each particle, from the entropy ``S_i = w_i
S^D(eps_i - psi_i) + (1 - w_i) S^S(eps_i + phi_i, rho_i)`` (``S^D = C ln``, the ideal DPDE
law, at the DPDE internal energy ``eps_i - psi_i``: ``eps_i`` less the share ``psi_i =
(1/2) sum_j (1 - w_ij) U_ij`` of the configurational energy it holds; ``S^S`` the SDPD
equation of state at the full internal energy ``eps_i + phi_i``; both at fixed positions)::

    1/T_i = w_i / T^D_i + (1 - w_i) / T^S_i,
    1/C_i = T_i^2 [ w_i / (C T^D_i^2) + (1 - w_i) / (C^S_i T^S_i^2) ]

(``dT_i/d eps_i = 1/C_i``), recomputed before each move from the current ``eps``.

*The target law.* The two methods do not sample the same law of the internal energies:
the DPDE move preserves ``exp(S_i + S_j)`` (reference measure ``d eps``), the SDPD move of
:mod:`dissipy.sdpd.pair` ``exp(S_i + S_j)/(T_i T_j)`` (reference ``dS``, Español-Revenga's
entropy variables). Their ratio matters when ``C`` is small. Both coupled moves therefore
target one law, ``exp(sum_i Sigma_i)`` on the energy shell, with
``Sigma_i = S_i - (1 - w_i) ln T_i``: the DPDE law where ``w = 1``, the SDPD law where
``w = 0``. A move with noise variance ``sigma^2(eps_i, eps_j)`` preserves it at fixed
positions iff its friction is ``sigma^2 (b_i + b_j)/4 + (d_i sigma^2 + d_j sigma^2)/4``
with ``b_k = d Sigma_k / d eps_k = (1 - (1 - w_k)/C_k)/T_k`` (zero-flux condition of the
pair's Fokker-Planck equation). The DPDE move has a constant ``sigma`` and uses these
``b_k``. The SDPD move uses ``fd_coefficients``' ``(1 - d_ij)/T_k``, which hold the
``d sigma^2`` term for the SDPD target, plus ``w_k/(C_k T_k)``, the difference of the two
targets. This holds up to the time-step error of S1 (documentation page "Adaptive
resolution"; tested on one pair against quadrature). A move that would leave a
non-positive ``eps`` or an invalid SDPD state is not applied and is counted.
"""

import functools
import math

import numba as nb
import numpy as np

from ..forces.dpde_pair import ssa_mech_pair
from ..random.philox import STREAM_DPDE_MECH
from ..random.ziggurat import pair_noise_fast
from ..kernels import specialised
from ..sdpd.eos_kernels import any_table, closed_state, eos_state
from ..sdpd.noise import sdpd_pair_noise
from ..sdpd.pair import fd_coefficients, pair_chi
from ..state.geometry import box_scalars, min_image

#: counters: moves applied, refused (non-positive or invalid energy), pairs with an invalid
#: blended state
CNT_MOVES, CNT_REFUSED, CNT_INVALID = 0, 1, 2
NCOUNT = 3


def _blend_helpers(TABLE):
    """``(blended_state, _bl, _ok)`` for the closure constant ``TABLE``: with ``TABLE``
    false the SDPD law is evaluated by :func:`dissipy.sdpd.eos_kernels.closed_state`, which
    does not compile the tabulated branch (a closed-form law: the same operations, the same
    bits)."""
    state_fn = eos_state if TABLE else closed_state

    @nb.njit(inline="always")
    def blended_state(e_int, phi, psi, rho, m, w, C, kind, row, table):
        """``(T, 1/C)`` of the blended entropy (module docstring); NaN when invalid."""
        T_d = (e_int - psi) / C
        if w > 0.0 and not T_d > 0.0:
            return math.nan, math.nan
        if w == 1.0:
            return T_d, 1.0 / C
        T_s, _, C_s = state_fn(kind, row, table, m, e_int + phi, rho)
        if not (T_s > 0.0 and C_s > 0.0 and T_s < math.inf):
            return math.nan, math.nan
        if w == 0.0:
            return T_s, 1.0 / C_s
        b = w / T_d + (1.0 - w) / T_s
        T = 1.0 / b
        inv_c = T * T * (w / (C * T_d * T_d) + (1.0 - w) / (C_s * T_s * T_s))
        return T, inv_c

    @nb.njit(inline="always")
    def _bl(e, i, per, C, kind, row, table):
        """:func:`blended_state` of particle ``i`` at internal energy ``e``."""
        phi, psi, rho, masses, w = per
        return blended_state(e, phi[i], psi[i], rho[i], masses[i], w[i], C, kind, row, table)

    @nb.njit(inline="always")
    def _ok(e_i, e_j, i, j, per, C, kind, row, table):
        """Whether both new internal energies give a valid blended state."""
        T_i, _ = _bl(e_i, i, per, C, kind, row, table)
        T_j, _ = _bl(e_j, j, per, C, kind, row, table)
        return T_i > 0.0 and T_j > 0.0

    return blended_state, _bl, _ok


blended_state, _bl, _ok = _blend_helpers(True)


@nb.njit(inline="always")
def _apply(vel, eps, i, j, m_i, m_j, px, py, pz, de):
    vel[i, 0] += px / m_i
    vel[i, 1] += py / m_i
    vel[i, 2] += pz / m_i
    vel[j, 0] -= px / m_j
    vel[j, 1] -= py / m_j
    vel[j, 2] -= pz / m_j
    eps[i] += de
    eps[j] += de


def _body_factory(TABLE):
    """The sweep (:func:`coupled_sweep_kernel`) with the helpers of :func:`_blend_helpers`."""
    _bl, _ok = _blend_helpers(TABLE)[1:]

    @nb.njit(inline="always")
    def _sweep_body(geo, fields, nlist, cons, fd, key, eps, counts):
        pos, L, periodic = geo
        vel, masses, tags, w, rho, phi, psi = fields
        nbr, count = nlist
        rc, kernel, h, C, kind, row, table = cons
        sigma_d, eta, zeta, dt = fd
        seed, step = key
        lx, ly, lz, hx, hy, hz = box_scalars(L, periodic)
        per = (phi, psi, rho, masses, w)
        for i in range(pos.shape[0]):
            for c in range(count[i]):
                j = nbr[i, c]
                dx = min_image(pos[i, 0] - pos[j, 0], lx, hx)
                dy = min_image(pos[i, 1] - pos[j, 1], ly, hy)
                dz = min_image(pos[i, 2] - pos[j, 2], lz, hz)
                r = math.sqrt(dx * dx + dy * dy + dz * dz)
                if not (r < rc or r < h) or r == 0.0:
                    continue
                e = (dx / r, dy / r, dz / r)
                m_i, m_j = masses[i], masses[j]
                mu_inv = 1.0 / m_i + 1.0 / m_j
                wij = w[i] * w[j]
                # the two moves share one code path (one inlined copy of the blended state, of
                # ssa_mech_pair and of _apply instead of two: half the compile time, same bits)
                for move in range(2):
                    if move == 0:                                   # DPDE, weight w_ij
                        if not (wij > 0.0 and r < rc and sigma_d > 0.0):
                            continue
                    elif not (wij < 1.0 and r < h and eta > 0.0):   # SDPD, weight 1 - w_ij
                        continue
                    T_i, ic_i = _bl(eps[i], i, per, C, kind, row, table)
                    T_j, ic_j = _bl(eps[j], j, per, C, kind, row, table)
                    if not (T_i > 0.0 and T_j > 0.0):
                        counts[CNT_INVALID] += 1
                        continue
                    if move == 0:
                        s_par, s_perp = sigma_d, 0.0
                        b_i = (1.0 - (1.0 - w[i]) * ic_i) / T_i     # d/d eps of the target
                        b_j = (1.0 - (1.0 - w[j]) * ic_j) / T_j
                        chi = math.sqrt(wij) * (1.0 - r / rc)
                        # the stream typed (np.int64), not a literal: the compiled
                        # pair_noise_fast of sdpd_pair_noise's streams serves it too
                        xi = pair_noise_fast(seed, np.int64(STREAM_DPDE_MECH), step, tags[i],
                                             tags[j], True)
                        noise = (xi, 0.0, 0.0, 0.0)
                    else:
                        s_par, s_perp, b_i, b_j, d = fd_coefficients(eta, zeta, T_i, T_j, ic_i,
                                                                     ic_j)
                        if not d < 1.0:
                            counts[CNT_INVALID] += 1
                            continue
                        b_i += w[i] * ic_i / T_i    # from the SDPD target to the blended one
                        b_j += w[j] * ic_j / T_j
                        chi = math.sqrt(pair_chi(1.0 - wij, m_i, m_j, rho[i], rho[j], kernel, r,
                                                 h))
                        noise = sdpd_pair_noise(seed, step, tags[i], tags[j], s_perp > 0.0)
                    v = (vel[i, 0] - vel[j, 0], vel[i, 1] - vel[j, 1], vel[i, 2] - vel[j, 2])
                    px, py, pz, de = ssa_mech_pair(v, e, mu_inv, s_par, s_perp, b_i, b_j, chi,
                                                   dt, noise)
                    if _ok(eps[i] + de, eps[j] + de, i, j, per, C, kind, row, table):
                        _apply(vel, eps, i, j, m_i, m_j, px, py, pz, de)
                        counts[CNT_MOVES] += 1
                    else:
                        counts[CNT_REFUSED] += 1

    return _sweep_body


_body_table = _body_factory(True)
_body_closed = _body_factory(False)


@functools.cache
def _sweep_kernel(table_law):
    """The compiled sweep (:mod:`dissipy.kernels`), with or without the tabulated equation
    of state (``table_law``: :func:`dissipy.sdpd.eos_kernels.any_table`)."""
    TABLE, THREADED = table_law, False

    def coupled_sweep_kernel(geo, fields, nlist, cons, fd, key, eps, counts):
        cache_key = THREADED  # noqa: F841 (dissipy.kernels: serial and threaded keys differ)
        if TABLE:
            _body_table(geo, fields, nlist, cons, fd, key, eps, counts)
        else:
            _body_closed(geo, fields, nlist, cons, fd, key, eps, counts)

    return specialised(coupled_sweep_kernel, False)


def coupled_sweep_kernel(geo, fields, nlist, cons, fd, key, eps, counts):
    """One sweep of length ``dt`` (module docstring).

    ``geo = (pos, L, periodic)``; ``fields = (vel, masses, tags, w, rho, phi, psi)`` (``vel``
    updated in place); ``nlist = (nbr, count)``; ``cons = (rc, kernel, h, C, kind, row,
    table)`` (one particle type: the SDPD law's packed entry); ``fd = (sigma_D, eta, zeta,
    dt)``; ``key = (seed, step)``; ``eps`` updated in place; ``counts`` (NCOUNT,) int64
    accumulated.
    """
    _sweep_kernel(any_table(cons[4]))(geo, fields, nlist, cons, fd, key, eps, counts)
