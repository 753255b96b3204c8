"""SDPD on the GPU: kernel densities, equation-of-state passes, SPH forces, the coloured
Shardlow-like and Metropolized fluctuation/dissipation sweeps, the SER step, and the SPH
and SDPD steps (numba-cuda).

The physics is that of :mod:`dissipy.sdpd` (energy formulation; Español & Revenga, Phys.
Rev. E 67, 026705 (2003); Faure, Maillet, Roussel & Stoltz, Phys. Rev. E 94, 043305
(2016)); the per-pair and per-particle evaluators are the CPU's numba functions
(:func:`dissipy.sdpd.smoothing.kernel_w`, :func:`~dissipy.sdpd.smoothing.kernel_f`,
:func:`dissipy.sdpd.eos_kernels.eos_state`, ``eos_entropy``, ``eos_energy``,
``eos_linear_energy``, :func:`dissipy.sdpd.pair.fd_coefficients`, the S1 pair move
``dissipy.sdpd.sweep._ssa_move`` and the pair noise
:func:`dissipy.sdpd.noise.sdpd_pair_noise`), compiled for the device by numba-cuda. Only
the loops are new:

* densities ``rho_i = m_i W(0) + sum_{j != i} m_j W(r_ij)`` and forces
  ``F_i = sum_j m_i m_j (P_i/rho_i^2 + P_j/rho_j^2) F(r_ij) r_ij`` [force]: one thread per
  particle over the 27 cells of the full stencil (each pair evaluated on both sides, no
  atomics, deterministic); the virial as per-particle halves ``W_i = 1/2 sum_j r_ij (x)
  F_ij`` (xx, yy, zz, xy, xz, yz) [energy], reduced on the host at output steps;
* per-particle passes ``S_i = S(eps_i, rho_i)``, ``eps_i = eps(S_i, rho_i)`` and
  ``(T_i, P_i, C_i)``, with invalid states flagged per particle plus a count (read by the
  host after each step, which then raises the CPU path's error);
* with ``density = "normalized"`` (:mod:`dissipy.sdpd.density`) the sums
  ``g = sum_j (m_j/rho_j) / V`` and ``P_w = sum_i m_i P_i / (rho_i V)`` on the device, in
  row order (chunks of :data:`CHUNK` rows, then the chunks in order: deterministic), the
  densities scaled by ``g``, the force pressures ``g (P_i - P_w)`` and ``P_w V`` added to
  the virial's diagonal;
* the Shardlow-like sweep: tasks are single cells, visiting the pairs ``(i, j)``, ``i`` in
  the cell in row order, then the half-stencil columns in order (column 0, the cell
  itself, with ``j > i`` only), then ``j`` in row order, within ``r_ij < h``; cells are
  coloured so that the cells of one colour touch disjoint particles, one thread per cell,
  colours in sequence (:func:`dissipy.gpu.colouring.colour_schedule`). Each pair sees the
  velocities and energies left by the pairs before it, as on the CPU; the order differs
  from the CPU's x-row tasks (except on 3 x 3 x 3 cells, where the two coincide), which
  changes the realisation of the noise, not its law;
* the heat-conduction sweep (:mod:`dissipy.sdpd.conduction`; :func:`conduct`): the pair
  moves ``eps_i += delta``, ``eps_j -= delta`` of
  :func:`dissipy.sdpd.conduction.conduction_step`, Shardlow-like or Metropolized
  (``dissipy.sdpd.conduction._metropolis_conduction``), over the cells, pairs and colours of
  the viscous sweep, after it (or after the SER step), as the CPU integrators do.

The pair noise is keyed on ``(seed, STREAM_SDPD_*, step, min tag, max tag)`` as on the
CPU (``step``: the step number at the start of the step, the CPU scheme's level), so a
pair receives the same numbers on both. :class:`SDPDStep` composes the passes in the CPU's
order; :func:`make_step` is its builder for :mod:`dissipy.gpu.integrators`;
:func:`unsupported` lists the SDPD options the GPU does not run (walls of frozen
particles, body forces). The SER step (:func:`ser`) needs no colours: one thread per
particle over the full stencil, as the forces.

Data layout: the contract of :mod:`dissipy.gpu` (rows sorted by (cell, tag), ``cell_start``
(ncells + 1), ``sorted_cell`` (N), the half stencil ``stencil``/``shift`` and the full one
``full_stencil``/``full_shift``; cell ``c = cx + ncx (cy + ncy cz)``; >= 3 cells per axis).

Under numba-cuda's simulator (``NUMBA_ENABLE_CUDASIM=1``) a kernel's arrays are Python
wrappers that compiled CPU functions cannot take; ``_raw``
(:func:`dissipy.gpu.runtime.array_view`) unwraps them there and is the identity on the
device. The row evaluators hold the loops, so that a simulated thread makes one compiled
call (the simulator runs the kernels' own lines as Python).
"""

import math

import numba as nb
import numpy as np
from numba import cuda

from ..errors import InputError, SimulationError
from ..forces.dpde_pair import (CNT_COND_MOVES, CNT_COND_NEGATIVE, CNT_COND_REJECTED,
                                CNT_FIRST_TAG, CNT_INVALID, CNT_MECH_MOVES, CNT_MECH_NEGATIVE,
                                CNT_MECH_REJECTED, ser_pair_impulse)
from ..sdpd.conduction import _metropolis_conduction, conduction_noise, conduction_step
from ..sdpd.density import NORMALIZED
from ..sdpd.eos_kernels import eos_energy, eos_entropy, eos_linear_energy, eos_state
from ..sdpd.noise import sdpd_pair_noise
from ..sdpd.pair import fd_coefficients
from ..sdpd.smoothing import kernel_f, kernel_w
from ..random.philox import STREAM_SDPD_ACCEPT, pair_uniforms
from ..sdpd.sweep import VISC_ETA, VISC_ZETA, _metropolis_move, _ssa_move, _temperature, _valid
from . import runtime
from .cells import full_stencil_table
from .colouring import colour_schedule

SIMULATOR = runtime.simulating()
THREADS = 128
#: wraps an array argument of a kernel before it is passed to a CPU njit function
#: (:func:`dissipy.gpu.runtime.array_view`: the identity on the device)
_raw = runtime.array_view()


def _grid(n):
    """``(blocks, threads)`` covering ``n`` rows: blocks of :data:`THREADS`, or one block of
    ``n`` threads when fewer (a colour of a few cells launches no idle threads)."""
    n = max(1, int(n))
    t = min(THREADS, n)
    return (n + t - 1) // t, t


# ----------------------------------------------------------------------- row evaluators
@nb.njit(cache=True, error_model="numpy")
def density_row(i, pos, masses, cell_start, sorted_cell, stencil, shift, kernel, h):
    """``rho_i = m_i W(0) + sum_{j != i, r_ij < h} m_j W(r_ij)`` [mass/length^3] over the
    full stencil of row ``i``'s cell (``r_ij = q_i - (q_j + shift)``)."""
    c = sorted_cell[i]
    h2 = h * h
    xi = pos[i, 0]
    yi = pos[i, 1]
    zi = pos[i, 2]
    acc = masses[i] * kernel_w(kernel, 0.0, h)
    for k in range(stencil.shape[1]):
        nc = stencil[c, k]
        if nc < 0:
            continue
        sx = shift[c, k, 0]
        sy = shift[c, k, 1]
        sz = shift[c, k, 2]
        for j in range(cell_start[nc], cell_start[nc + 1]):
            if j == i:
                continue
            dx = xi - (pos[j, 0] + sx)
            dy = yi - (pos[j, 1] + sy)
            dz = zi - (pos[j, 2] + sz)
            r2 = dx * dx + dy * dy + dz * dz
            if r2 < h2:
                acc += masses[j] * kernel_w(kernel, math.sqrt(r2), h)
    return acc


@nb.njit(cache=True, error_model="numpy")
def force_row(i, pos, masses, rho, P, cell_start, sorted_cell, stencil, shift, kernel, h,
              forces, vpart):
    """SPH force on row ``i`` into ``forces[i]`` [force] (overwritten) and half its pairs'
    virial into ``vpart[i]`` (6,) [energy]: ``F_i = sum_j m_i m_j (P_i/rho_i^2 +
    P_j/rho_j^2) F(r_ij) r_ij`` (the expression of :func:`dissipy.sdpd.loops.sdpd_forces`)."""
    c = sorted_cell[i]
    h2 = h * h
    xi = pos[i, 0]
    yi = pos[i, 1]
    zi = pos[i, 2]
    a_i = P[i] / (rho[i] * rho[i])
    fx = fy = fz = 0.0
    w0 = w1 = w2 = w3 = w4 = w5 = 0.0
    for k in range(stencil.shape[1]):
        nc = stencil[c, k]
        if nc < 0:
            continue
        sx = shift[c, k, 0]
        sy = shift[c, k, 1]
        sz = shift[c, k, 2]
        for j in range(cell_start[nc], cell_start[nc + 1]):
            if j == i:
                continue
            dx = xi - (pos[j, 0] + sx)
            dy = yi - (pos[j, 1] + sy)
            dz = zi - (pos[j, 2] + sz)
            r2 = dx * dx + dy * dy + dz * dz
            if r2 < h2:
                cf = (masses[i] * masses[j] * (a_i + P[j] / (rho[j] * rho[j]))
                      * kernel_f(kernel, math.sqrt(r2), h))
                gx = cf * dx
                gy = cf * dy
                gz = cf * dz
                fx += gx
                fy += gy
                fz += gz
                w0 += dx * gx
                w1 += dy * gy
                w2 += dz * gz
                w3 += dx * gy
                w4 += dx * gz
                w5 += dy * gz
    forces[i, 0] = fx
    forces[i, 1] = fy
    forces[i, 2] = fz
    vpart[i, 0] = 0.5 * w0
    vpart[i, 1] = 0.5 * w1
    vpart[i, 2] = 0.5 * w2
    vpart[i, 3] = 0.5 * w3
    vpart[i, 4] = 0.5 * w4
    vpart[i, 5] = 0.5 * w5


@nb.njit(cache=True, error_model="numpy")
def state_row(i, eps, rho, masses, typeid, kind, row, table, T, P, C):
    """``(T_i, P_i, C_i)`` into ``T, P, C``; returns whether the state is bad (the test of
    :func:`dissipy.sdpd.loops.particle_state`)."""
    t = typeid[i]
    Ti, Pi, Ci = eos_state(kind[t], row[t], table[t], masses[i], eps[i], rho[i])
    T[i] = Ti
    P[i] = Pi
    C[i] = Ci
    return not (Ti > 0.0 and Ti < math.inf and Ci > 0.0 and math.isfinite(Pi))


@nb.njit(cache=True, error_model="numpy")
def entropy_row(i, eps, rho, masses, typeid, kind, row, table, S):
    """``S_i = S(eps_i, rho_i)`` [k_B] into ``S``."""
    t = typeid[i]
    S[i] = eos_entropy(kind[t], row[t], table[t], masses[i], eps[i], rho[i])


@nb.njit(cache=True, error_model="numpy")
def isentropic_row(i, S, rho, masses, typeid, kind, row, table, frozen_type, eps):
    """``eps_i = eps(S_i, rho_i)`` unless frozen; returns whether the result is not finite
    (``eps_i`` is then left unchanged, as :func:`dissipy.sdpd.loops.isentropic_energy`)."""
    t = typeid[i]
    if frozen_type[t]:
        return False
    e = eos_energy(kind[t], row[t], table[t], masses[i], S[i], rho[i])
    if not math.isfinite(e):
        return True
    eps[i] = e
    return False


@nb.njit(cache=True, error_model="numpy")
def linear_row(i, rho, masses, typeid, kind, row, table, lin_c, lin_C):
    """The linear fast path ``eps = eps_c + C T`` of row ``i`` at its density
    (:func:`dissipy.sdpd.eos_kernels.eos_linear_energy`)."""
    t = typeid[i]
    a, b = eos_linear_energy(kind[t], row[t], table[t], masses[i], rho[i])
    lin_c[i] = a
    lin_C[i] = b


@nb.njit(cache=True, error_model="numpy")
def sweep_cell(c, geo, fields, sph, eos, params, key):
    """The pair moves of cell task ``c`` in the order of the module docstring: the S1 move
    (``dissipy.sdpd.sweep._ssa_move``) or, ``metropolis``, the Metropolized one
    (``dissipy.sdpd.sweep._metropolis_move``, acceptance uniform: word 0 of the pair's
    ``STREAM_SDPD_ACCEPT`` block, as the CPU sweep).

    Parameters
    ----------
    c : int
        The cell.
    geo : tuple
        ``(pos, cell_start, stencil, shift)``: positions and the half stencil.
    fields : tuple
        ``(vel, masses, inv_mass, frozen_type, typeid, tags)`` (``vel`` updated;
        ``inv_mass`` zero for frozen particles).
    sph : tuple
        ``(kernel, h, rho)``.
    eos : tuple
        ``(eps, kind, row, table, lin_c, lin_C)``: internal energies (updated), the
        equations of state, the linear fast path.
    params : tuple
        ``(visc, dt, metropolis)``: viscosities (nt, nt, 2), the time step, the scheme.
    key : tuple
        ``(seed, step)`` of the pair noise.

    Returns
    -------
    tuple
        ``(moves, rejected, negative, invalid, bad_tag)``: pair moves attempted, moves
        rejected by the Metropolis test (invalid proposals included), moves refused or
        rejected because an energy would leave its domain, pairs met in an invalid state or
        with ``d_ij >= 1``, and the smallest tag of the S1 refusals and invalid pairs (-1:
        none).
    """
    pos, cell_start, stencil, shift = geo
    vel, masses, inv_mass, frozen_type, typeid, tags = fields
    kernel, h, rho = sph
    eps, kind, row, table, lin_c, lin_C = eos
    visc, dt, metropolis = params
    seed, step = key
    h2 = h * h
    n_mv = n_rej = n_neg = n_inv = 0
    bad_tag = -1
    for i in range(cell_start[c], cell_start[c + 1]):
        ti = typeid[i]
        fr_i = frozen_type[ti]
        mi = inv_mass[i]
        for k in range(stencil.shape[1]):
            nc = stencil[c, k]
            if nc < 0:
                continue
            sx = shift[c, k, 0]
            sy = shift[c, k, 1]
            sz = shift[c, k, 2]
            j0 = i + 1 if k == 0 else cell_start[nc]
            for j in range(j0, cell_start[nc + 1]):
                dx = pos[i, 0] - (pos[j, 0] + sx)
                dy = pos[i, 1] - (pos[j, 1] + sy)
                dz = pos[i, 2] - (pos[j, 2] + sz)
                r2 = dx * dx + dy * dy + dz * dz
                if not r2 < h2:
                    continue
                tj = typeid[j]
                fr_j = frozen_type[tj]
                eta = visc[ti, tj, VISC_ETA]
                zeta = visc[ti, tj, VISC_ZETA]
                if (fr_i and fr_j) or (eta == 0.0 and zeta == 0.0):
                    continue
                eps_i = eps[i]
                eps_j = eps[j]
                T_i, C_i = _temperature(lin_c, lin_C, i, kind, row, table, masses, eps_i,
                                        rho, ti)
                T_j, C_j = _temperature(lin_c, lin_C, j, kind, row, table, masses, eps_j,
                                        rho, tj)
                if not (_valid(T_i, C_i, fr_i) and _valid(T_j, C_j, fr_j)):
                    n_inv += 1
                    bad_tag = _min_tag(bad_tag, tags[i] if not _valid(T_i, C_i, fr_i)
                                       else tags[j])
                    continue
                ic_i = 0.0 if fr_i else 1.0 / C_i
                ic_j = 0.0 if fr_j else 1.0 / C_j
                r = math.sqrt(r2)
                inv_r = 1.0 / r
                unit = (dx * inv_r, dy * inv_r, dz * inv_r)
                chi = masses[i] * masses[j] * kernel_f(kernel, r, h) / (rho[i] * rho[j])
                mj = inv_mass[j]
                mu_inv = mi + mj
                v_ij = (vel[i, 0] - vel[j, 0], vel[i, 1] - vel[j, 1], vel[i, 2] - vel[j, 2])
                s_par, s_perp, b_i, b_j, d = fd_coefficients(eta, zeta, T_i, T_j, ic_i,
                                                             ic_j)
                if not (d < 1.0):
                    n_inv += 1
                    bad_tag = _min_tag(bad_tag, tags[i])
                    continue
                noise = sdpd_pair_noise(seed, step, tags[i], tags[j], s_perp > 0.0)
                n_mv += 1
                pair = (i, j, ti, tj, fr_i, fr_j)
                if metropolis:
                    S_i = eos_entropy(kind[ti], row[ti], table[ti], masses[i], eps_i, rho[i])
                    S_j = 0.0
                    if not fr_j:
                        S_j = eos_entropy(kind[tj], row[tj], table[tj], masses[j], eps_j,
                                          rho[j])
                    uni = pair_uniforms(seed, STREAM_SDPD_ACCEPT, step, tags[i], tags[j])[0]
                    px, py, pz, delta, ok, neg, _, _, _, _ = _metropolis_move(
                        v_ij, unit, (mu_inv, chi, dt, eta, zeta), (eps_i, T_i, ic_i, S_i),
                        (eps_j, T_j, ic_j, S_j), pair, kind, row, table, masses, rho, noise,
                        uni)
                    de = -delta
                    if not ok:
                        n_rej += 1
                        if neg:
                            n_neg += 1
                        continue
                else:
                    px, py, pz, de, ok, T1i, C1i, _, _ = _ssa_move(
                        v_ij, unit, (mu_inv, s_par, s_perp, b_i, b_j, chi, dt),
                        (eps_i, T_i, C_i, eps_j, T_j, C_j), pair, lin_c, lin_C, kind, row,
                        table, masses, rho, noise)
                    if not ok:
                        n_neg += 1
                        bad_tag = _min_tag(bad_tag, tags[i] if not _valid(T1i, C1i, fr_i)
                                           else tags[j])
                        continue
                vel[i, 0] += px * mi
                vel[i, 1] += py * mi
                vel[i, 2] += pz * mi
                vel[j, 0] -= px * mj
                vel[j, 1] -= py * mj
                vel[j, 2] -= pz * mj
                if not fr_i:
                    eps[i] = eps_i + de
                if not fr_j:
                    eps[j] = eps_j + de
    return n_mv, n_rej, n_neg, n_inv, bad_tag


@nb.njit(cache=True, error_model="numpy")
def ser_start_row(i, eps, rho, masses, typeid, frozen_type, kind, row, table, T, icap):
    """SER pass 0 (:func:`dissipy.sdpd.ser.sdpd_ser`): ``T_i`` and ``1/C_i`` (0 for frozen
    rows); returns whether the state is invalid."""
    t = typeid[i]
    Ti, _, Ci = eos_state(kind[t], row[t], table[t], masses[i], eps[i], rho[i])
    fr = frozen_type[t]
    T[i] = Ti
    icap[i] = 0.0 if fr else 1.0 / Ci
    return not (Ti > 0.0 and Ti < math.inf and (fr or Ci > 0.0))


@nb.njit(cache=True, error_model="numpy")
def ser_pair_row(i, second, geo, fields, sph, temps, params, key, dp, deps):
    """SER pass 1 (``dp_i = sum_j f_ij``) or, ``second``, pass 2 (``deps_i = -1/2 sum_j
    f_ij . (v_ij + dp_i/(2 m_i) - dp_j/(2 m_j))``) for row ``i`` over the full stencil,
    with the CPU's pair impulse (:func:`dissipy.forces.dpde_pair.ser_pair_impulse`, SDPD
    coefficients) and noise. Every pair sees the state at the start, so the pairs are
    independent: row ``i`` sums its own pairs (each pair is evaluated on both sides, ``f_ji
    = -f_ij``), no atomics. Returns ``(moves, refused)`` over the pairs with ``tag_j >
    tag_i`` (each pair counted once; refused: ``d_ij >= 1``).

    ``geo = (pos, cell_start, sorted_cell, full_stencil, full_shift)``, ``fields`` and
    ``sph`` as :func:`sweep_cell`, ``temps = (T, icap)`` of pass 0, ``params = (visc,
    dt)``, ``key = (seed, step)``.
    """
    pos, cell_start, sorted_cell, stencil, shift = geo
    vel, masses, inv_mass, frozen_type, typeid, tags = fields
    kernel, h, rho = sph
    T, icap = temps
    visc, dt = params
    seed, step = key
    h2 = h * h
    c = sorted_cell[i]
    ti = typeid[i]
    fr_i = frozen_type[ti]
    hi_ = 0.5 * inv_mass[i]
    ax = ay = az = ae = 0.0
    nm = nr = 0
    for k in range(stencil.shape[1]):
        nc = stencil[c, k]
        if nc < 0:
            continue
        sx = shift[c, k, 0]
        sy = shift[c, k, 1]
        sz = shift[c, k, 2]
        for j in range(cell_start[nc], cell_start[nc + 1]):
            if j == i:
                continue
            dx = pos[i, 0] - (pos[j, 0] + sx)
            dy = pos[i, 1] - (pos[j, 1] + sy)
            dz = pos[i, 2] - (pos[j, 2] + sz)
            r2 = dx * dx + dy * dy + dz * dz
            if not r2 < h2:
                continue
            tj = typeid[j]
            eta = visc[ti, tj, VISC_ETA]
            zeta = visc[ti, tj, VISC_ZETA]
            if (fr_i and frozen_type[tj]) or (eta == 0.0 and zeta == 0.0):
                continue
            s_par, s_perp, b_i, b_j, d = fd_coefficients(eta, zeta, T[i], T[j], icap[i],
                                                         icap[j])
            once = tags[j] > tags[i]
            if not (d < 1.0):
                if once:
                    nr += 1
                continue
            r = math.sqrt(r2)
            ex = dx / r
            ey = dy / r
            ez = dz / r
            chi = masses[i] * masses[j] * kernel_f(kernel, r, h) / (rho[i] * rho[j])
            vx = vel[i, 0] - vel[j, 0]
            vy = vel[i, 1] - vel[j, 1]
            vz = vel[i, 2] - vel[j, 2]
            noise = sdpd_pair_noise(seed, step, tags[i], tags[j], s_perp > 0.0)
            fx, fy, fz = ser_pair_impulse((vx, vy, vz), (ex, ey, ez), s_par, s_perp, b_i,
                                          b_j, math.sqrt(chi), dt, noise)
            if not second:
                if once:
                    nm += 1
                ax += fx
                ay += fy
                az += fz
            else:
                hj_ = 0.5 * inv_mass[j]
                ae += -0.5 * (fx * (vx + dp[i, 0] * hi_ - dp[j, 0] * hj_)
                              + fy * (vy + dp[i, 1] * hi_ - dp[j, 1] * hj_)
                              + fz * (vz + dp[i, 2] * hi_ - dp[j, 2] * hj_))
    if not second:
        dp[i, 0] = ax
        dp[i, 1] = ay
        dp[i, 2] = az
    else:
        deps[i] = ae
    return nm, nr


@nb.njit(cache=True, error_model="numpy")
def ser_apply_row(i, vel, dp, deps, eps, rho, masses, inv_mass, typeid, frozen_type, kind,
                  row, table):
    """``p_i += dp_i``, ``eps_i += deps_i`` unless frozen; returns whether the new energy
    lies outside the equation of state's domain (as the CPU's SER)."""
    t = typeid[i]
    if frozen_type[t]:
        return False
    for a in range(3):
        vel[i, a] += dp[i, a] * inv_mass[i]
    e = eps[i] + deps[i]
    Ti, _, _ = eos_state(kind[t], row[t], table[t], masses[i], e, rho[i])
    eps[i] = e
    return not (Ti > 0.0 and Ti < math.inf)


@nb.njit(cache=True, error_model="numpy")
def conduct_cell(c, geo, fields, sph, eos, params, key):
    """The heat-conduction moves of cell task ``c`` (:mod:`dissipy.sdpd.conduction`), in
    the order of :func:`sweep_cell`: ``delta = shift + std zeta`` from
    :func:`dissipy.sdpd.conduction.conduction_step` (``eps_i += delta``, ``eps_j -=
    delta``), or, ``metropolis``, the Metropolized move
    (``dissipy.sdpd.conduction._metropolis_conduction``, uniform: word 1 of the pair's
    ``STREAM_SDPD_ACCEPT`` block), the CPU's pair by pair.

    ``geo = (pos, cell_start, stencil, shift)``, ``fields = (masses, frozen_type, typeid,
    tags)``, ``sph = (kernel, h, rho)``, ``eos`` as :func:`sweep_cell`, ``params = (kappa,
    dt, metropolis)`` (``kappa`` (nt, nt)), ``key = (seed, step)``. Returns ``(moves,
    rejected, negative, invalid, bad_tag)`` as :func:`sweep_cell`.
    """
    pos, cell_start, stencil, shift = geo
    masses, frozen_type, typeid, tags = fields
    kernel, h, rho = sph
    eps, kind, row, table, lin_c, lin_C = eos
    kappa, dt, metropolis = params
    seed, step = key
    h2 = h * h
    n_mv = n_rej = n_neg = n_inv = 0
    bad_tag = -1
    for i in range(cell_start[c], cell_start[c + 1]):
        ti = typeid[i]
        fr_i = frozen_type[ti]
        for k in range(stencil.shape[1]):
            nc = stencil[c, k]
            if nc < 0:
                continue
            sx = shift[c, k, 0]
            sy = shift[c, k, 1]
            sz = shift[c, k, 2]
            j0 = i + 1 if k == 0 else cell_start[nc]
            for j in range(j0, cell_start[nc + 1]):
                dx = pos[i, 0] - (pos[j, 0] + sx)
                dy = pos[i, 1] - (pos[j, 1] + sy)
                dz = pos[i, 2] - (pos[j, 2] + sz)
                r2 = dx * dx + dy * dy + dz * dz
                if not r2 < h2:
                    continue
                tj = typeid[j]
                fr_j = frozen_type[tj]
                kap = kappa[ti, tj]
                if (fr_i and fr_j) or not (kap > 0.0):
                    continue
                eps_i = eps[i]
                eps_j = eps[j]
                T_i, C_i = _temperature(lin_c, lin_C, i, kind, row, table, masses, eps_i,
                                        rho, ti)
                T_j, C_j = _temperature(lin_c, lin_C, j, kind, row, table, masses, eps_j,
                                        rho, tj)
                if not (_valid(T_i, C_i, fr_i) and _valid(T_j, C_j, fr_j)):
                    n_inv += 1
                    bad_tag = _min_tag(bad_tag, tags[i] if not _valid(T_i, C_i, fr_i)
                                       else tags[j])
                    continue
                ic_i = 0.0 if fr_i else 1.0 / C_i
                ic_j = 0.0 if fr_j else 1.0 / C_j
                r = math.sqrt(r2)
                chi = masses[i] * masses[j] * kernel_f(kernel, r, h) / (rho[i] * rho[j])
                kpair = 2.0 * kap * chi
                if not (kpair > 0.0):
                    continue
                zeta = conduction_noise(seed, step, tags[i], tags[j])
                n_mv += 1
                if metropolis:
                    S_i = eos_entropy(kind[ti], row[ti], table[ti], masses[i], eps_i, rho[i])
                    S_j = 0.0
                    if not fr_j:
                        S_j = eos_entropy(kind[tj], row[tj], table[tj], masses[j], eps_j,
                                          rho[j])
                    uni = pair_uniforms(seed, STREAM_SDPD_ACCEPT, step, tags[i], tags[j])[1]
                    delta, ok, neg = _metropolis_conduction(
                        kpair, dt, (eps_i, T_i, ic_i, S_i), (eps_j, T_j, ic_j, S_j),
                        (i, j, ti, tj, fr_i, fr_j), kind, row, table, masses, rho, zeta, uni)
                    if not ok:
                        n_rej += 1
                        if neg:
                            n_neg += 1
                        continue
                else:
                    shift_, std = conduction_step(kpair, T_i, T_j, ic_i, ic_j, dt)
                    delta = shift_ + std * zeta
                    T1i, C1i, T1j, C1j = T_i, C_i, T_j, C_j
                    if not fr_i:
                        T1i, C1i = _temperature(lin_c, lin_C, i, kind, row, table, masses,
                                                eps_i + delta, rho, ti)
                    if not fr_j:
                        T1j, C1j = _temperature(lin_c, lin_C, j, kind, row, table, masses,
                                                eps_j - delta, rho, tj)
                    if not (_valid(T1i, C1i, fr_i) and _valid(T1j, C1j, fr_j)):
                        n_neg += 1
                        bad_tag = _min_tag(bad_tag, tags[i] if not _valid(T1i, C1i, fr_i)
                                           else tags[j])
                        continue
                if not fr_i:
                    eps[i] = eps_i + delta
                if not fr_j:
                    eps[j] = eps_j - delta
    return n_mv, n_rej, n_neg, n_inv, bad_tag


@nb.njit(cache=True, inline="always")
def _min_tag(a, b):
    if a < 0 or b < a:
        return b
    return a


# ------------------------------------------------------------------------ CUDA kernels
# Plain Python functions (compiled to PTX by ptx_cases, wrapped by cuda.jit below).
def density_kernel(pos, masses, cell_start, sorted_cell, stencil, shift, kernel, h, rho):
    """One thread per row: ``rho[i]`` (:func:`density_row`, full stencil)."""
    i = cuda.grid(1)
    if i < rho.shape[0]:
        rho[i] = density_row(i, _raw(pos), _raw(masses), _raw(cell_start), _raw(sorted_cell),
                             _raw(stencil), _raw(shift), kernel, h)


def forces_kernel(pos, masses, rho, P, cell_start, sorted_cell, stencil, shift, kernel, h,
                  forces, vpart):
    """One thread per row: ``forces[i]``, ``vpart[i]`` (:func:`force_row`, full stencil)."""
    i = cuda.grid(1)
    if i < forces.shape[0]:
        force_row(i, _raw(pos), _raw(masses), _raw(rho), _raw(P), _raw(cell_start),
                  _raw(sorted_cell), _raw(stencil), _raw(shift), kernel, h, _raw(forces),
                  _raw(vpart))


def state_kernel(eps, rho, masses, typeid, kind, row, table, T, P, C, bad, flag, slot):
    """One thread per row: ``T, P, C``; ``bad[i] = 1`` and ``flag[slot] += 1`` for a bad
    state."""
    i = cuda.grid(1)
    if i < eps.shape[0]:
        b = state_row(i, _raw(eps), _raw(rho), _raw(masses), _raw(typeid), _raw(kind),
                      _raw(row), _raw(table), _raw(T), _raw(P), _raw(C))
        bad[i] = 1 if b else 0
        if b:
            cuda.atomic.add(flag, slot, 1)


def entropy_kernel(eps, rho, masses, typeid, kind, row, table, S):
    """One thread per row: ``S[i]`` (:func:`entropy_row`)."""
    i = cuda.grid(1)
    if i < eps.shape[0]:
        entropy_row(i, _raw(eps), _raw(rho), _raw(masses), _raw(typeid), _raw(kind),
                    _raw(row), _raw(table), _raw(S))


def isentropic_kernel(S, rho, masses, typeid, kind, row, table, frozen_type, eps, bad, flag,
                      slot):
    """One thread per row: ``eps[i] = eps(S_i, rho_i)``; flags as :func:`state_kernel`."""
    i = cuda.grid(1)
    if i < eps.shape[0]:
        b = isentropic_row(i, _raw(S), _raw(rho), _raw(masses), _raw(typeid), _raw(kind),
                           _raw(row), _raw(table), _raw(frozen_type), _raw(eps))
        bad[i] = 1 if b else 0
        if b:
            cuda.atomic.add(flag, slot, 1)


def linear_kernel(rho, masses, typeid, kind, row, table, lin_c, lin_C):
    """One thread per row: the sweep's linear fast path (:func:`linear_row`)."""
    i = cuda.grid(1)
    if i < rho.shape[0]:
        linear_row(i, _raw(rho), _raw(masses), _raw(typeid), _raw(kind), _raw(row),
                   _raw(table), _raw(lin_c), _raw(lin_C))


def sweep_kernel(cells, first, count, pos, cell_start, stencil, shift, vel, masses,
                 inv_mass, frozen_type, typeid, tags, kernel, h, rho, eps, kind, row, table,
                 lin_c, lin_C, visc, dt, metropolis, seed, step, counters):
    """One thread per cell ``cells[first + t]``, ``t < count`` (one colour):
    :func:`sweep_cell`; its counts added to ``counters`` (``CNT_*`` layout, with
    ``counters[CNT_FIRST_TAG]`` the smallest bad tag, ``2**62`` for none)."""
    t = cuda.grid(1)
    if t < count:
        c = cells[first + t]
        geo = (_raw(pos), _raw(cell_start), _raw(stencil), _raw(shift))
        fields = (_raw(vel), _raw(masses), _raw(inv_mass), _raw(frozen_type), _raw(typeid),
                  _raw(tags))
        eos = (_raw(eps), _raw(kind), _raw(row), _raw(table), _raw(lin_c), _raw(lin_C))
        n_mv, n_rej, n_neg, n_inv, bad_tag = sweep_cell(
            c, geo, fields, (kernel, h, _raw(rho)), eos, (_raw(visc), dt, metropolis),
            (seed, step))
        if n_mv > 0:
            cuda.atomic.add(counters, CNT_MECH_MOVES, n_mv)
        if n_rej > 0:
            cuda.atomic.add(counters, CNT_MECH_REJECTED, n_rej)
        if n_neg > 0:
            cuda.atomic.add(counters, CNT_MECH_NEGATIVE, n_neg)
        if n_inv > 0:
            cuda.atomic.add(counters, CNT_INVALID, n_inv)
        if bad_tag >= 0:
            cuda.atomic.min(counters, CNT_FIRST_TAG, bad_tag)


def conduct_kernel(cells, first, count, pos, cell_start, stencil, shift, masses, frozen_type,
                   typeid, tags, kernel, h, rho, eps, kind, row, table, lin_c, lin_C, kappa,
                   dt, metropolis, seed, step, counters):
    """One thread per cell of one colour: :func:`conduct_cell`; counts into ``counters``
    (``CNT_COND_*``, ``CNT_INVALID``, the smallest bad tag)."""
    t = cuda.grid(1)
    if t < count:
        c = cells[first + t]
        geo = (_raw(pos), _raw(cell_start), _raw(stencil), _raw(shift))
        fields = (_raw(masses), _raw(frozen_type), _raw(typeid), _raw(tags))
        eos = (_raw(eps), _raw(kind), _raw(row), _raw(table), _raw(lin_c), _raw(lin_C))
        n_mv, n_rej, n_neg, n_inv, bad_tag = conduct_cell(
            c, geo, fields, (kernel, h, _raw(rho)), eos, (_raw(kappa), dt, metropolis),
            (seed, step))
        if n_mv > 0:
            cuda.atomic.add(counters, CNT_COND_MOVES, n_mv)
        if n_rej > 0:
            cuda.atomic.add(counters, CNT_COND_REJECTED, n_rej)
        if n_neg > 0:
            cuda.atomic.add(counters, CNT_COND_NEGATIVE, n_neg)
        if n_inv > 0:
            cuda.atomic.add(counters, CNT_INVALID, n_inv)
        if bad_tag >= 0:
            cuda.atomic.min(counters, CNT_FIRST_TAG, bad_tag)


def ser_start_kernel(eps, rho, masses, typeid, frozen_type, kind, row, table, tags, T, icap,
                     counters):
    """One thread per row: SER pass 0; an invalid state counted in ``CNT_INVALID``."""
    i = cuda.grid(1)
    if i < eps.shape[0]:
        b = ser_start_row(i, _raw(eps), _raw(rho), _raw(masses), _raw(typeid),
                          _raw(frozen_type), _raw(kind), _raw(row), _raw(table), _raw(T),
                          _raw(icap))
        if b:
            cuda.atomic.add(counters, CNT_INVALID, 1)
            cuda.atomic.min(counters, CNT_FIRST_TAG, tags[i])


def ser_pass_kernel(second, pos, cell_start, sorted_cell, stencil, shift, vel, masses,
                    inv_mass, frozen_type, typeid, tags, kernel, h, rho, T, icap, visc, dt,
                    seed, step, dp, deps, counters):
    """One thread per row: SER pass 1 or 2 (:func:`ser_pair_row`); pass 1 adds the pair
    moves and the refused pairs to ``counters``."""
    i = cuda.grid(1)
    if i < deps.shape[0]:
        geo = (_raw(pos), _raw(cell_start), _raw(sorted_cell), _raw(stencil), _raw(shift))
        fields = (_raw(vel), _raw(masses), _raw(inv_mass), _raw(frozen_type), _raw(typeid),
                  _raw(tags))
        nm, nr = ser_pair_row(i, second, geo, fields, (kernel, h, _raw(rho)),
                              (_raw(T), _raw(icap)), (_raw(visc), dt), (seed, step),
                              _raw(dp), _raw(deps))
        if nm > 0:
            cuda.atomic.add(counters, CNT_MECH_MOVES, nm)
        if nr > 0:
            cuda.atomic.add(counters, CNT_INVALID, nr)


def ser_apply_kernel(vel, dp, deps, eps, rho, masses, inv_mass, typeid, frozen_type, kind,
                     row, table, tags, counters):
    """One thread per row: the SER update; an energy leaving its domain counted in
    ``CNT_MECH_NEGATIVE``."""
    i = cuda.grid(1)
    if i < eps.shape[0]:
        b = ser_apply_row(i, _raw(vel), _raw(dp), _raw(deps), _raw(eps), _raw(rho),
                          _raw(masses), _raw(inv_mass), _raw(typeid), _raw(frozen_type),
                          _raw(kind), _raw(row), _raw(table))
        if b:
            cuda.atomic.add(counters, CNT_MECH_NEGATIVE, 1)
            cuda.atomic.min(counters, CNT_FIRST_TAG, tags[i])


def kick_kernel(vel, forces, inv_mass, half_dt):
    """``v_i += half_dt F_i / m_i`` (``inv_mass`` zero for frozen rows)."""
    i = cuda.grid(1)
    if i < vel.shape[0]:
        a = half_dt * inv_mass[i]
        vel[i, 0] += a * forces[i, 0]
        vel[i, 1] += a * forces[i, 1]
        vel[i, 2] += a * forces[i, 2]


_JIT = {}


def _kernel(fn):
    """The ``cuda.jit`` dispatcher of a kernel function (made once, on first use)."""
    k = _JIT.get(fn.__name__)
    if k is None:
        k = _JIT[fn.__name__] = cuda.jit(fn)
    return k


def ptx_cases():
    """``(name, function, argument types)`` of every kernel, for the PTX check (sm_90;
    ``tests/gpu/ptx_compile.py``), named ``sdpd.<kernel>`` as the other GPU modules' cases."""
    from numba import types as T  # lazy: only the PTX harness needs the type objects
    f8, i8 = T.float64, T.int64
    a1, a2, a3 = T.float64[::1], T.float64[:, ::1], T.float64[:, :, ::1]
    i1, i2 = T.int64[::1], T.int64[:, ::1]
    ti = T.int32[::1]
    eos = (i1, T.float64[:, ::1], T.float64[:, :, :, ::1])
    return [
        ("sdpd.density", density_kernel, (a2, a1, i1, i1, i2, a3, i8, f8, a1)),
        ("sdpd.forces", forces_kernel, (a2, a1, a1, a1, i1, i1, i2, a3, i8, f8, a2, a2)),
        ("sdpd.state", state_kernel,
         (a1, a1, a1, ti) + eos + (a1, a1, a1, T.uint8[::1], i1, i8)),
        ("sdpd.entropy", entropy_kernel, (a1, a1, a1, ti) + eos + (a1,)),
        ("sdpd.isentropic", isentropic_kernel,
         (a1, a1, a1, ti) + eos + (T.boolean[::1], a1, T.uint8[::1], i1, i8)),
        ("sdpd.linear", linear_kernel, (a1, a1, ti) + eos + (a1, a1)),
        ("sdpd.sweep", sweep_kernel,
         (i1, i8, i8, a2, i1, i2, a3, a2, a1, a1, T.boolean[::1], ti, i1, i8, f8, a1, a1)
         + eos + (a1, a1, a3, f8, T.boolean, i8, i8, i1)),
        ("sdpd.conduct", conduct_kernel,
         (i1, i8, i8, a2, i1, i2, a3, a1, T.boolean[::1], ti, i1, i8, f8, a1, a1) + eos
         + (a1, a1, a2, f8, T.boolean, i8, i8, i1)),
        ("sdpd.ser_start", ser_start_kernel,
         (a1, a1, a1, ti, T.boolean[::1]) + eos + (i1, a1, a1, i1)),
        ("sdpd.ser_pass", ser_pass_kernel,
         (T.boolean, a2, i1, i1, i2, a3, a2, a1, a1, T.boolean[::1], ti, i1, i8, f8, a1, a1,
          a1, a3, f8, i8, i8, a2, a1, i1)),
        ("sdpd.ser_apply", ser_apply_kernel,
         (a2, a2, a1, a1, a1, a1, a1, ti, T.boolean[::1]) + eos + (i1, i1)),
        ("sdpd.kick", kick_kernel, (a2, a2, a1, f8)),
        ("sdpd.drift", drift_kernel, (a2, a2, f8)),
        ("sdpd.part", part_kernel, (a2, a2)),
        ("sdpd.ratio_partials", ratio_partials_kernel, (a1, a1, a1, T.boolean, a1)),
        ("sdpd.ratio_total", ratio_total_kernel, (a1, f8, a1, i8)),
        ("sdpd.normalize", normalize_kernel, (a1, a1)),
        ("sdpd.force_pressure", force_pressure_kernel, (a1, a1, a1)),
        ("sdpd.volume_virial", volume_virial_kernel, (a2, a1, f8)),
    ]


# ----------------------------------------------------------------------- host launchers
def new_flag():
    """A device counter of bad rows (1,) int64, zero."""
    return cuda.to_device(np.zeros(1, np.int64))


def density(pos, masses, cell_start, sorted_cell, full_stencil, full_shift, kernel, h, rho):
    """Kernel densities into the device array ``rho`` (N,) [mass/length^3]."""
    n = rho.shape[0]
    _kernel(density_kernel)[_grid(n)](pos, masses, cell_start, sorted_cell, full_stencil,
                                      full_shift, int(kernel), float(h), rho)


def forces(pos, masses, rho, P, cell_start, sorted_cell, full_stencil, full_shift, kernel, h,
           forces_out, vpart):
    """SPH forces into ``forces_out`` (N, 3) (overwritten) and the per-row virial halves into
    ``vpart`` (N, 6); ``vpart`` summed over rows is the CPU's pair virial."""
    n = forces_out.shape[0]
    _kernel(forces_kernel)[_grid(n)](pos, masses, rho, P, cell_start, sorted_cell,
                                     full_stencil, full_shift, int(kernel), float(h),
                                     forces_out, vpart)


def particle_state(eps, rho, masses, typeid, eos, T, P, C, bad, flag, slot=0):
    """``T, P, C`` of every row (``eos = (kind, row, table)`` device arrays); bad rows get
    ``bad[i] = 1`` and are counted in ``flag[slot]``."""
    n = eps.shape[0]
    _kernel(state_kernel)[_grid(n)](eps, rho, masses, typeid, *eos, T, P, C, bad, flag,
                                    int(slot))


def particle_entropy(eps, rho, masses, typeid, eos, S):
    """``S_i = S(eps_i, rho_i)`` into ``S``."""
    n = eps.shape[0]
    _kernel(entropy_kernel)[_grid(n)](eps, rho, masses, typeid, *eos, S)


def isentropic_energy(S, rho, masses, typeid, eos, frozen_type, eps, bad, flag, slot=0):
    """``eps_i = eps(S_i, rho_i)`` for the rows not frozen; flags as
    :func:`particle_state`."""
    n = eps.shape[0]
    _kernel(isentropic_kernel)[_grid(n)](S, rho, masses, typeid, *eos, frozen_type, eps,
                                         bad, flag, int(slot))


def sweep(cells, colour_start, pos, cell_start, stencil, shift, vel, masses, inv_mass,
          frozen_type, typeid, tags, kernel, h, rho, eps, eos, lin_c, lin_C, visc, dt, seed,
          step, counters, metropolis=False):
    """One SDPD fluctuation/dissipation sweep of length ``dt`` (module docstring), colour
    after colour, on device arrays, Shardlow-like or (``metropolis``) Metropolized; ``vel``
    and ``eps`` updated, counts added to ``counters`` (``lin_c, lin_C`` scratch (N,), filled
    here from ``rho``)."""
    n = eps.shape[0]
    _kernel(linear_kernel)[_grid(n)](rho, masses, typeid, *eos, lin_c, lin_C)
    k = _kernel(sweep_kernel)
    bounds = np.asarray(colour_start)
    for col in range(bounds.shape[0] - 1):
        first, count = int(bounds[col]), int(bounds[col + 1] - bounds[col])
        k[_grid(count)](cells, first, count, pos, cell_start, stencil, shift, vel, masses,
                        inv_mass, frozen_type, typeid, tags, int(kernel), float(h), rho, eps,
                        *eos, lin_c, lin_C, visc, float(dt), bool(metropolis), int(seed),
                        int(step), counters)


def conduct(cells, colour_start, pos, cell_start, stencil, shift, masses, frozen_type,
            typeid, tags, kernel, h, rho, eps, eos, lin_c, lin_C, kappa, dt, seed, step,
            counters, metropolis=False):
    """One heat-conduction sweep of length ``dt`` (:mod:`dissipy.sdpd.conduction`,
    :func:`dissipy.sdpd.conduction.sdpd_conduction_sweep` on the CPU) colour after colour
    on device arrays: the cells ``cells[colour_start[k]:colour_start[k + 1]]`` of colour
    ``k``, one thread each (:func:`conduct_cell`), Shardlow-like or, ``metropolis``,
    Metropolized.

    ``eps`` (N,) [energy] is updated in place; ``lin_c, lin_C`` (N,) are filled here from
    ``rho`` (the linearised energies, :func:`linear_row`); ``kappa`` (nt, nt) the
    conductivities [energy/(time length temperature)]; ``counters`` the step's status
    (``CNT_COND_MOVES``, ``CNT_COND_REJECTED``, ``CNT_COND_NEGATIVE``, ``CNT_INVALID``,
    ``CNT_FIRST_TAG`` the smallest bad tag) accumulated with atomics (integers: the sums
    do not depend on the threads' order). Noise: ``STREAM_SDPD_COND`` and word 1 of
    ``STREAM_SDPD_ACCEPT`` at level ``step``, as on the CPU.
    """
    n = eps.shape[0]
    _kernel(linear_kernel)[_grid(n)](rho, masses, typeid, *eos, lin_c, lin_C)
    k = _kernel(conduct_kernel)
    bounds = np.asarray(colour_start)
    for col in range(bounds.shape[0] - 1):
        first, count = int(bounds[col]), int(bounds[col + 1] - bounds[col])
        k[_grid(count)](cells, first, count, pos, cell_start, stencil, shift, masses,
                        frozen_type, typeid, tags, int(kernel), float(h), rho, eps, *eos,
                        lin_c, lin_C, kappa, float(dt), bool(metropolis), int(seed),
                        int(step), counters)


def ser(pos, cell_start, sorted_cell, full_stencil, full_shift, vel, masses, inv_mass,
        frozen_type, typeid, tags, kernel, h, rho, eps, eos, visc, dt, seed, step, counters,
        scratch):
    """One SDPD SER step of length ``dt`` (:func:`dissipy.sdpd.ser.sdpd_ser`: all pairs at
    once, energy reinjected) on device arrays, one thread per row over the full stencil
    (no colours: the pairs are independent); ``vel`` and ``eps`` updated, counts added to
    ``counters``. ``scratch = (T, icap, dp, deps)`` device arrays (N,), (N,), (N, 3), (N,).

    Unlike the CPU kernel, which returns at once when pass 0 meets an invalid state, the
    passes run anyway (without a host round trip); the count makes the step raise the
    CPU's error all the same."""
    T, icap, dp, deps = scratch
    n = eps.shape[0]
    kind, row, table = eos
    _kernel(ser_start_kernel)[_grid(n)](eps, rho, masses, typeid, frozen_type, kind, row,
                                        table, tags, T, icap, counters)
    k = _kernel(ser_pass_kernel)
    for second in (False, True):
        k[_grid(n)](second, pos, cell_start, sorted_cell, full_stencil, full_shift, vel,
                    masses, inv_mass, frozen_type, typeid, tags, int(kernel), float(h), rho,
                    T, icap, visc, float(dt), int(seed), int(step), dp, deps, counters)
    _kernel(ser_apply_kernel)[_grid(n)](vel, dp, deps, eps, rho, masses, inv_mass, typeid,
                                        frozen_type, kind, row, table, tags, counters)


def kick(vel, forces_in, inv_mass, half_dt):
    """``v += half_dt F/m`` on device arrays."""
    n = vel.shape[0]
    _kernel(kick_kernel)[_grid(n)](vel, forces_in, inv_mass, float(half_dt))


NO_TAG = np.int64(2 ** 62)


def new_counters():
    """Device counters in the CPU layout (:mod:`dissipy.forces.dpde_pair`), with the
    first-tag slot at :data:`NO_TAG` (the sweep keeps the smallest bad tag there)."""
    c = np.zeros(8, np.int64)
    c[CNT_FIRST_TAG] = NO_TAG
    return cuda.to_device(c)


def host_counters(counters):
    """The device counters as the CPU's array (``-1`` in the first-tag slot for none)."""
    c = counters.copy_to_host()
    if c[CNT_FIRST_TAG] == NO_TAG:
        c[CNT_FIRST_TAG] = -1
    return c



def drift_kernel(pos, vel, dt):
    """``q_i += dt v_i`` (wrapped into the box by the rebuild that follows)."""
    i = cuda.grid(1)
    if i < pos.shape[0]:
        pos[i, 0] += dt * vel[i, 0]
        pos[i, 1] += dt * vel[i, 1]
        pos[i, 2] += dt * vel[i, 2]


def part_kernel(vpart, part):
    """The thermo partial sums of the engine (``part`` (N, NPART): energy 0, the pair
    virial in columns 2..7, the rest 0) from the SPH virial halves ``vpart`` (N, 6)."""
    i = cuda.grid(1)
    if i < part.shape[0]:
        for a in range(part.shape[1]):
            part[i, a] = 0.0
        for a in range(6):
            part[i, 2 + a] = vpart[i, a]


#: rows summed by one thread of the first pass of :func:`ratio_sum`
CHUNK = 256


def ratio_partials_kernel(num, fac, den, use_fac, partial):
    """Thread ``b``: ``partial[b] = sum_{i in chunk b} num_i (fac_i) / den_i`` in row order
    (chunks of :data:`CHUNK` rows; ``fac`` only when ``use_fac``)."""
    b = cuda.grid(1)
    if b < partial.shape[0]:
        n = num.shape[0]
        acc = 0.0
        for i in range(b * CHUNK, min(n, (b + 1) * CHUNK)):
            x = num[i] / den[i]
            if use_fac:
                x = num[i] * fac[i] / den[i]
            acc += x
        partial[b] = acc


def ratio_total_kernel(partial, scale, out, slot):
    """One thread: ``out[slot] = scale * sum_b partial[b]`` (the partials in order)."""
    if cuda.grid(1) == 0:
        acc = 0.0
        for b in range(partial.shape[0]):
            acc += partial[b]
        out[slot] = scale * acc


def normalize_kernel(rho, scal):
    """``rho_i *= g`` with ``g = scal[0]`` (:func:`dissipy.sdpd.density.normalize`)."""
    i = cuda.grid(1)
    if i < rho.shape[0]:
        rho[i] *= scal[0]


def force_pressure_kernel(P, scal, out):
    """``out_i = g (P_i - P_w)``, ``g = scal[0]``, ``P_w = scal[1]``
    (:func:`dissipy.sdpd.density.force_pressures`)."""
    i = cuda.grid(1)
    if i < P.shape[0]:
        out[i] = scal[0] * (P[i] - scal[1])


def volume_virial_kernel(part, scal, volume):
    """``P_w V`` on the diagonal of row 0's virial partials (the CPU adds it to task 0's)."""
    if cuda.grid(1) == 0:
        for a in range(3):
            part[0, 2 + a] += scal[1] * volume


def ratio_sum(num, fac, den, partial, out, slot, scale):
    """``out[slot] = scale sum_i num_i (fac_i) / den_i`` on the device, deterministic (row
    order: chunks of :data:`CHUNK` rows, then the chunks in order); ``fac`` may be None;
    ``partial``: scratch of ``ceil(N / CHUNK)`` floats."""
    use_fac = fac is not None
    nb_ = partial.shape[0]
    _kernel(ratio_partials_kernel)[_grid(nb_)](num, fac if use_fac else num, den, use_fac,
                                               partial)
    _kernel(ratio_total_kernel)[1, 1](partial, float(scale), out, int(slot))


def drift(pos, vel, dt):
    """``pos += dt vel`` on device arrays."""
    n = pos.shape[0]
    _kernel(drift_kernel)[_grid(n)](pos, vel, float(dt))


# ------------------------------------------------------------------- what the GPU runs
#: the SDPD integrators with a GPU step (input names)
GPU_INTEGRATORS = ("sph", "sdpd_shardlow", "sdpd_metropolis", "sdpd_ser")


def unsupported(sim) -> list:
    """``(key, why)`` of every SDPD feature of ``sim`` that the GPU path does not run
    (empty: all supported; nothing is checked for a non-SDPD integrator)."""
    from ..sdpd.body_force import BodyForce  # lazy: the sdpd modifiers are only needed here
    from ..sdpd.integrators import SPH  # lazy: as above
    integ = sim.integrator
    if not isinstance(integ, SPH):
        return []
    out = []
    if integ.name not in GPU_INTEGRATORS:
        out.append(("dynamics.integrator", f"integrator = {integ.name!r} (the GPU runs the "
                                           f"SDPD integrators {list(GPU_INTEGRATORS)})"))
    model = integ.model
    if getattr(model, "reactive", False):
        out.append(("sdpd.product_eos", "product equations of state (reactive SDPD, "
                                        "dissipy.sdpd.reactive)"))
    if model.frozen_types:
        out.append(("sdpd.frozen_types", f"frozen_types = {list(model.frozen_types)} (walls "
                                         "of frozen particles)"))
    for m in getattr(sim, "modifiers", ()):
        if isinstance(m, BodyForce):
            out.append(("body_forces", f"the body force {m.name!r}"))
    if getattr(sim, "bonded", None) is not None:
        out.append(("system.molecules", "bonds and angles between SDPD particles"))
    L = np.asarray(sim.pair_L)
    if L.shape[0] > 3:
        out.append(("dynamics.lees_edwards", "Lees-Edwards shear"))
    return out


def check_supported(sim, key="device"):
    """Raise :class:`InputError` (``param="device"``) naming every SDPD feature of ``sim``
    the GPU path does not run (:func:`unsupported`), before anything is put on the device."""
    bad = unsupported(sim)
    if bad:
        what = "; ".join(f"{k}: {why}" for k, why in bad)
        raise InputError(f"{key} = \"gpu\" does not support {what}. Use {key} = \"cpu\" "
                         "for this input", param="device")


# ------------------------------------------------------------------------ the GPU step
#: slots of the step's status array after the counters (CNT_* layout, 8 entries)
ST_ISENTROPIC, ST_STATE_VERLET, ST_STATE_SWEEP = 8, 9, 10
NSTATUS = 11


class SDPDStep:
    """The GPU step of :class:`dissipy.sdpd.SPH`, :class:`dissipy.sdpd.SDPDShardlow`,
    :class:`dissipy.sdpd.SDPDMetropolis` and :class:`dissipy.sdpd.SDPDSER`, in the CPU's
    order
    (:mod:`dissipy.sdpd.integrators`)::

        S = S(eps, rho) ; v += dt/2 F/m ; q += dt v ; rebuild (wrap, (cell, tag) sort)
        rho(q) ; eps = eps(S, rho) ; (T, P, C) ; F(q, P) ; v += dt/2 F/m
        [sdpd_shardlow, sdpd_metropolis:] sweep(dt) at noise level dev.step
                                  ([sdpd_ser:] the SER step instead of the sweep) ;
        [kappa > 0:] conduct(dt)  (Metropolized for sdpd_metropolis, Shardlow-like for
                                  sdpd_shardlow and sdpd_ser) ;
        (T, P, C) ; F(q, P)

    ``dev`` holds the contract's arrays (:class:`dissipy.gpu.engine.DeviceSystem`) with the
    fields ``internal_energy``, ``density`` and ``entropy``; ``integ`` the attached CPU
    integrator (model arrays, counters, error checks). The status (bad-state counts and the
    sweep's counters) is read once per step, 88 bytes, and turned into the CPU's errors
    (:class:`~dissipy.SimulationError`); the integrator's counters follow the device's.
    """

    def __init__(self, dev, integ):
        self.integ = integ
        self.dt = float(integ.timestep)
        self.sweeps = integ.scheme is not None
        self.metropolis = bool(getattr(integ, "metropolized", False))
        self.all_pairs = integ.name == "sdpd_ser"       # SER instead of the sweep
        self.conducts = bool(getattr(integ, "conducts", False))
        model = integ.model
        self.kernel, self.h = int(model.kernel), float(model.h)
        a = integ.arrays
        to = cuda.to_device
        self.eos = tuple(to(np.ascontiguousarray(a[k])) for k in ("kind", "row", "table"))
        self.visc = to(np.ascontiguousarray(a["visc"], np.float64))
        self.frozen_type = to(np.ascontiguousarray(a["frozen_type"]))
        self.kappa = to(np.ascontiguousarray(a["kappa"], np.float64))
        n = dev.n
        for name in ("internal_energy", "density", "entropy"):
            if name not in dev.fields:
                dev.add_field(name, np.zeros(n))
        self.T, self.P, self.C = (cuda.device_array(n) for _ in range(3))
        self.lin_c, self.lin_C = cuda.device_array(n), cuda.device_array(n)
        self.vpart = cuda.device_array((n, 6))
        if self.all_pairs:
            self.ser_scratch = (cuda.device_array(n), cuda.device_array(n),
                                cuda.device_array((n, 3)), cuda.device_array(n))
        self.bad = [cuda.device_array(n, np.uint8) for _ in range(3)]
        status = np.zeros(NSTATUS, np.int64)
        status[:8] = integ.counters
        if status[CNT_FIRST_TAG] < 0:
            status[CNT_FIRST_TAG] = NO_TAG
        self.status = to(status)
        self.cells, self.colour_start = colour_schedule(dev.ncell, dev.periodic)
        self.d_cells = to(self.cells)
        # density = "normalized": g and P_w on the device (scal), the force pressures
        self.normalized = model.density == NORMALIZED
        self.volume = float(np.prod(np.asarray(dev.L, np.float64)))
        if self.normalized:
            self.scal = to(np.array([float(integ.density_scale), 0.0]))
            self.partial = cuda.device_array(max(1, (n + CHUNK - 1) // CHUNK))
            self.P_force = cuda.device_array(n)

    # ----------------------------------------------------------------------- pieces
    def _state(self, dev, which):
        f = dev.fields
        particle_state(f["internal_energy"], f["density"], dev.masses, dev.typeid, self.eos,
                       self.T, self.P, self.C, self.bad[which - ST_ISENTROPIC], self.status,
                       which)

    def _forces(self, dev):
        f = dev.fields
        P = self.P
        if self.normalized:  # P'_i = g (P_i - P_w), P_w = sum_i m_i P_i / rho_i / V
            ratio_sum(dev.masses, self.P, f["density"], self.partial, self.scal, 1,
                      1.0 / self.volume)
            _kernel(force_pressure_kernel)[_grid(dev.n)](self.P, self.scal, self.P_force)
            P = self.P_force
        forces(dev.pos, dev.masses, f["density"], P, dev.cell_start, dev.sorted_cell,
               dev.full_stencil, dev.full_shift, self.kernel, self.h, dev.forces, self.vpart)

    def __call__(self, dev, thermo=False):
        """One step from ``dev.step`` (module docstring); raises the CPU's errors."""
        dt = self.dt
        f = dev.fields
        particle_entropy(f["internal_energy"], f["density"], dev.masses, dev.typeid, self.eos,
                         f["entropy"])
        kick(dev.vel, dev.forces, dev.inv_mass, 0.5 * dt)
        drift(dev.pos, dev.vel, dt)
        dev.rebuild()
        f = dev.fields                      # (the rebuild may swap the arrays)
        density(dev.pos, dev.masses, dev.cell_start, dev.sorted_cell, dev.full_stencil,
                dev.full_shift, self.kernel, self.h, f["density"])
        if self.normalized:  # rho~ = g rho, g = sum_j m_j / rho_j / V
            ratio_sum(dev.masses, None, f["density"], self.partial, self.scal, 0,
                      1.0 / self.volume)
            _kernel(normalize_kernel)[_grid(dev.n)](f["density"], self.scal)
        isentropic_energy(f["entropy"], f["density"], dev.masses, dev.typeid, self.eos,
                          self.frozen_type, f["internal_energy"], self.bad[0], self.status,
                          ST_ISENTROPIC)
        self._state(dev, ST_STATE_VERLET)
        self._forces(dev)
        kick(dev.vel, dev.forces, dev.inv_mass, 0.5 * dt)
        if self.all_pairs:
            ser(dev.pos, dev.cell_start, dev.sorted_cell, dev.full_stencil, dev.full_shift,
                dev.vel, dev.masses, dev.inv_mass, self.frozen_type, dev.typeid, dev.tags,
                self.kernel, self.h, f["density"], f["internal_energy"], self.eos, self.visc,
                dt, dev.seed, dev.step, self.status, self.ser_scratch)
        elif self.sweeps:
            sweep(self.d_cells, self.colour_start, dev.pos, dev.cell_start, dev.stencil,
                  dev.shift, dev.vel, dev.masses, dev.inv_mass, self.frozen_type, dev.typeid,
                  dev.tags, self.kernel, self.h, f["density"], f["internal_energy"], self.eos,
                  self.lin_c, self.lin_C, self.visc, dt, dev.seed, dev.step, self.status,
                  metropolis=self.metropolis)
        if self.sweeps and self.conducts:
            conduct(self.d_cells, self.colour_start, dev.pos, dev.cell_start, dev.stencil,
                    dev.shift, dev.masses, self.frozen_type, dev.typeid, dev.tags,
                    self.kernel, self.h, f["density"], f["internal_energy"], self.eos,
                    self.lin_c, self.lin_C, self.kappa, dt, dev.seed, dev.step, self.status,
                    metropolis=self.metropolis)
        if self.sweeps:
            self._state(dev, ST_STATE_SWEEP)
            self._forces(dev)
        if thermo and hasattr(dev, "part"):
            _kernel(part_kernel)[_grid(dev.n)](self.vpart, dev.part)
            if self.normalized:
                _kernel(volume_virial_kernel)[1, 1](dev.part, self.scal, self.volume)
                self.integ.density_scale = float(self.scal.copy_to_host()[0])
            dev.virial_has_thermostat = False
            dev.thermo_ready = True
        self.check(dev)

    def virial(self):
        """The virial of the last force evaluation (xx, yy, zz, xy, xz, yz) [energy]: the
        pair virial, plus ``P_w V`` on the diagonal with normalised densities."""
        w = self.vpart.copy_to_host().sum(axis=0)
        if self.normalized:
            w[:3] += self.scal.copy_to_host()[1] * self.volume
        return w

    def check(self, dev):
        """Read the status; raise the CPU's errors (in the CPU's order) at step
        ``dev.step + 1``."""
        from types import SimpleNamespace  # lazy: a stand-in for the Simulation (errors)
        from ..sdpd.integrators import HINT  # lazy: the CPU's advice, only on errors
        st = self.status.copy_to_host()
        step = int(dev.step) + 1
        if st[ST_ISENTROPIC]:
            row, desc = self._first(dev, 0)
            raise SimulationError(f"{st[ST_ISENTROPIC]} particle(s) left the domain of their "
                                  f"equation of state in the isentropic update (first: "
                                  f"{desc}); {HINT}", step, kind="internal_energy")
        if st[ST_STATE_VERLET]:
            row, desc = self._first(dev, 1)
            raise SimulationError(f"{st[ST_STATE_VERLET]} particle(s) have an invalid "
                                  f"thermodynamic state (first: {desc}); {HINT}", step,
                                  kind="internal_energy")
        c = st[:8].copy()
        if c[CNT_FIRST_TAG] == NO_TAG:
            c[CNT_FIRST_TAG] = -1
        self.integ.counters = c
        if self.sweeps:
            self.integ.check(SimpleNamespace(step=int(dev.step)))
        if st[ST_STATE_SWEEP]:
            row, desc = self._first(dev, 2)
            raise SimulationError(f"{st[ST_STATE_SWEEP]} particle(s) have an invalid "
                                  f"thermodynamic state (first: {desc}); {HINT}", step,
                                  kind="internal_energy")

    def _first(self, dev, which):
        """The first flagged row of check ``which`` and its description."""
        bad = self.bad[which].copy_to_host()
        row = int(np.flatnonzero(bad)[0])
        tag = int(dev.tags.copy_to_host()[row])
        rho = float(dev.fields["density"].copy_to_host()[row])
        eps = float(dev.fields["internal_energy"].copy_to_host()[row])
        return row, f"tag {tag}, internal_energy = {eps!r}, density = {rho!r}"


def make_step(dev, sim):
    """The GPU step builder of the SDPD integrators (:data:`GPU_INTEGRATORS`) for the
    registry :mod:`dissipy.gpu.integrators`: checks :func:`unsupported`, uploads the model
    and returns ``step(dev, thermo)``."""
    check_supported(sim)
    return SDPDStep(dev, sim.integrator)


__all__ = ["GPU_INTEGRATORS", "SDPDStep", "SIMULATOR", "check_supported", "conduct", "ser",
           "density", "drift", "forces", "full_stencil_table", "host_counters",
           "isentropic_energy", "kick", "make_step", "new_counters", "new_flag",
           "particle_entropy", "particle_state", "ptx_cases", "sweep", "unsupported"]
