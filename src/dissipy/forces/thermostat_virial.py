"""Per-particle virial of the thermostat's pair moves (the dissipative and random pair forces).

The conservative per-particle virial (:mod:`dissipy.analysis.per_particle`) shares
``r_ij (x) F_ij`` half to each partner. A pair move of a splitting scheme exchanges the
momentum ``f_ij`` (on ``i``; ``-f_ij`` on ``j``) over one step ``dt``, i.e. the mean pair force
``f_ij / dt`` over the step; its virial, shared the same way, is::

    W^th_i,ab = 1/2 sum_j r_ij,a f_ij,b / dt          (ab = xx, yy, zz, xy, xz, yz)

with ``r_ij = q_i - q_j`` (minimum image) at the positions where the move was made. Summed over
the particles it is the thermostat's share of the virial ``sum_pairs r_ij (x) f_ij / dt``, the
term that the dissipative and random forces add to the pressure tensor (Irving–Kirkwood: the
momentum they carry between the two partners, as a conservative pair force does); for the
schemes that put those forces in the force evaluation (``Simulation.virial[1]``, the
``*_all`` thermo columns) it is the same formula with ``f_ij / dt`` the force.

Friction part and noise. ``f_ij`` is the sum of a friction part, a function of the state the
move starts from (``-gamma_ij chi^2 (e.v~_ij) dt e`` for SER), and a random part of zero mean
given that state, with a variance ``sigma^2 chi^2 dt``: its virial ``r (x) f^R / dt`` has zero
mean and a variance ``~ 1/dt``. The friction part's virial is the conditional mean of the
whole given the state (the random part averaged out exactly), hence an estimator of the same
mean momentum flux with a far smaller variance; it is what the profiles record by default.
``Simulation.thermostat_virial_random = True`` records the whole exchanged momentum instead
(the instantaneous flux of the step, noise included).

Recorded by :func:`record_ser_virial` for the SER step (:class:`dissipy.dynamics.DPDESER`),
whose pairs all see the same velocities ``v~`` and inverse temperatures: the impulses are
recomputed from them and from the same counter-based noise (a pure function of the seed,
step and tags), so the hot kernel is unchanged and the cost is paid only in the steps whose
profiles ask for it (:meth:`dissipy.Simulation.wants_thermostat_virial`). On MPI ranks the
step keeps its starting velocities and ``1/T_i``, which the output view gathers and replays
over the single-process list (:meth:`dissipy.parallel.Domain.global_view`): the bits of one
process.

In a uniform state at rest in its own frame the mean of ``W^th`` vanishes (the friction is
odd in the relative velocity, the noise has zero mean); it differs from zero where the flow
has a gradient (inside a shock front: the thermostat's share of the viscous stress).
"""

import math

import numba as nb
import numpy as np

from ..forces.dpde_pair import ser_pair_impulse
from ..forces.dpde_thermostat import DE_EXPONENT, DE_RCUT, DE_SIGMA, DE_SIGMA_PERP
from ..forces.partners import (gather_partners_plain, gather_partners_sheared,
                               squared_cutoffs)
from ..forces.thermostat import weight
from ..random.batch import pair_blocks
from ..random.dpd_noise import dpd_block_noise
from ..random.philox import STREAM_DPDE_MECH


@nb.njit(cache=True, error_model="numpy")
def ser_pair_virial(pos, vel, typeid, tags, L, periodic, nbr, count, de, dt, seed, step,
                    gaussian, beta, with_noise, out):
    """``W^th_i`` of one SER step (module docstring), recomputed from its inputs.

    Parameters
    ----------
    pos : (n, 3) float64
        Positions of the step [length].
    vel : (n, 3) float64
        The velocities ``v~`` the SER step started from [velocity].
    typeid, tags : (n,) int
    L, periodic
        The pair box vector (``Simulation.pair_L``) and periodic flags.
    nbr, count
        The half neighbour list of the step.
    de : (nt, nt, NDE) float64
        DPDE thermostat rows.
    dt : float
        Time step [time].
    seed, step : int
        The noise key the step used (``Simulation.seed``, ``Simulation.step`` before the step).
    gaussian : bool
    beta : (n,) float64
        ``1/T_i`` the step used (``DPDESER``'s work array) [1/energy].
    with_noise : bool
        Include the random part of the impulses (False: the friction part, module
        docstring).
    out : (n, 6) float64
        Output (overwritten): ``(xx, yy, zz, xy, xz, yz)`` [energy].

    Serial; never raises (rows with an invalid ``beta`` give NaN, as the step refused them).
    """
    n = pos.shape[0]
    out[:, :] = 0.0
    cap = nbr.shape[1]
    hit_j = np.empty(cap, np.int64)
    hit_d = np.empty((5, cap))
    words = np.empty((4, cap), np.uint64)
    cut_sq = squared_cutoffs(de, DE_RCUT)
    with_perp = False
    for a in range(de.shape[0]):
        for b in range(de.shape[1]):
            if de[a, b, DE_SIGMA_PERP] > 0.0:
                with_perp = True
    inv_dt = 1.0 / dt
    for i in range(n):
        ti = typeid[i]
        tag_i = tags[i]
        if L.shape[0] > 3:  # (the branch here: see gather_partners' docstring)
            nh = gather_partners_sheared(i, pos, typeid, nbr, count, cut_sq, L, periodic,
                                         hit_j, hit_d)
        else:
            nh = gather_partners_plain(i, pos, typeid, nbr, count, cut_sq, L, periodic, hit_j,
                                       hit_d)
        pair_blocks(seed, STREAM_DPDE_MECH, step, tag_i, tags, hit_j, nh, words)
        for k in range(nh):
            j = hit_j[k]
            tj = typeid[j]
            sigma = de[ti, tj, DE_SIGMA]
            sperp = de[ti, tj, DE_SIGMA_PERP]
            if not (sigma > 0.0 or sperp > 0.0):
                continue
            dx = hit_d[0, k]
            dy = hit_d[1, k]
            dz = hit_d[2, k]
            r = math.sqrt(hit_d[3, k])
            chi = weight(r, de[ti, tj, DE_RCUT], de[ti, tj, DE_EXPONENT])
            vx = vel[i, 0] - vel[j, 0]
            if L.shape[0] > 3:  # Lees-Edwards: the image's velocity jump
                vx += hit_d[4, k]
            vy = vel[i, 1] - vel[j, 1]
            vz = vel[i, 2] - vel[j, 2]
            g = x1 = x2 = x3 = 0.0
            if with_noise:
                g, x1, x2, x3 = dpd_block_noise(words, k, seed, STREAM_DPDE_MECH, step, tag_i,
                                                tags[j], gaussian, with_perp and sperp > 0.0)
            fx, fy, fz = ser_pair_impulse((vx, vy, vz), (dx / r, dy / r, dz / r), sigma, sperp,
                                          beta[i], beta[j], chi, dt, (g, x1, x2, x3))
            h = 0.5 * inv_dt
            w0 = h * dx * fx
            w1 = h * dy * fy
            w2 = h * dz * fz
            w3 = h * dx * fy
            w4 = h * dx * fz
            w5 = h * dy * fz
            out[i, 0] += w0
            out[i, 1] += w1
            out[i, 2] += w2
            out[i, 3] += w3
            out[i, 4] += w4
            out[i, 5] += w5
            out[j, 0] += w0
            out[j, 1] += w1
            out[j, 2] += w2
            out[j, 3] += w3
            out[j, 4] += w4
            out[j, 5] += w5


def record_ser_virial(sim, integrator, v_start, beta, step=None) -> None:
    """Store ``W^th`` of the SER step just made in ``sim.thermostat_virial``.

    ``v_start``: the velocities before the SER step; ``beta``: its ``1/T_i``. The random part
    is included when ``sim.thermostat_virial_random`` is True (default: the friction part,
    module docstring). ``step``: the noise level of the SER step (default ``sim.step``,
    i.e. called inside the step; a distributed run's output view passes it). Sets
    ``sim.thermostat_virial`` ((n, 6), rows of the current state) and
    ``sim.thermostat_virial_step`` (the step the virial belongs to, ``step + 1``).
    """
    s = sim.state
    step = int(sim.step if step is None else step)
    out = np.empty((s.n, 6))
    ser_pair_virial(s.positions, v_start, s.typeid, s.tags, sim.pair_L, sim.box.periodic_array,
                    sim.nlist.nbr, sim.nlist.count, integrator.params, float(integrator.timestep),
                    sim.seed, step, bool(integrator.thermostat.gaussian), beta,
                    bool(getattr(sim, "thermostat_virial_random", False)), out)
    sim.thermostat_virial = out
    sim.thermostat_virial_step = step + 1


__all__ = ["record_ser_virial", "ser_pair_virial"]
