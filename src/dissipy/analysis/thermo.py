"""Thermodynamic observables of a simulation.

* ``T_kin = sum_i m_i v_i^2 / (k_B n_dof)`` with ``n_dof = 3N - 3`` when the dynamics conserves
  total momentum (DPD) and ``3N`` otherwise (Langevin).
* ``T_conf = sum_i |grad_i U|^2 / sum_i laplacian_i U`` (configurational temperature), from
  the conservative forces only.
* Pressure tensor ``P_ab = (sum_i m_i v_ia v_ib + W_ab) / V`` with the virial
  ``W_ab = sum_pairs r_ij,a F_ij,b``. Two variants: ``pressure`` uses the conservative forces
  only (available for every scheme); ``pressure_all`` also includes the dissipative and random
  forces of the last force evaluation, which exist only for schemes that put the thermostat
  in the force (velocity Verlet, Groot–Warren); it is NaN otherwise. In both, the kinetic
  part uses the current velocities.

DPDE (the state has ``internal_energy`` and the integrator has state ``laws``), with
``T_i = 1/s_i'(eps_i)`` (:func:`internal_temperatures`):

* ``T_int = (N^-1 sum_i 1/T_i)^-1``, the harmonic estimator of the lecture (equal to the
  temperature in equilibrium), and ``T_int_mean = N^-1 sum_i T_i`` (for the ideal law
  ``s = C ln eps`` it is ``(1 + 1/C) T`` in equilibrium);
* ``E_int = sum_i eps_i``; ``E_total`` then includes ``E_int``; ``E_drift = (E_total -
  E_0) / |E_0|`` (relative, ``E_0`` at step 0; with modifiers, ``E_conserved`` replaces
  ``E_total`` here);
* ``rejected`` and ``negative_moves``: cumulative numbers of rejected pair moves and of
  moves that would have made an internal energy ``<= 0`` (mechanical + conduction);
  ``rejection_rate`` (all moves), ``rejection_rate_mech``, ``rejection_rate_cond``
  (cumulative fractions, NaN before any move);
* with the energy projection on: ``E_projection`` (energy put into the internal energies
  at the last step, i.e. minus its Verlet error) and ``E_projection_sum`` (since step 0).

Every sum over particles is taken block by block, then in block order
(:mod:`dissipy.state.ordered_sums`), so its bits do not depend on how the system is split:
on the MPI ranks of a distributed run (:class:`dissipy.parallel.Domain`) every rank sums
its own blocks and one exact reduction gives every rank the single-process values, without
gathering any particle (:func:`collective_thermo` says when a simulation's columns allow
it; the others are computed on the gathered system, with the same sums).
"""

import numpy as np

from ..dynamics.lees_edwards import peculiar_velocities
from ..errors import InputError
from ..forces.dpde_pair import (CNT_COND_MOVES, CNT_COND_NEGATIVE, CNT_COND_REJECTED,
                                CNT_MECH_MOVES, CNT_MECH_NEGATIVE, CNT_MECH_REJECTED)
from ..forces.driver import NFLAGS, pair_forces, pair_forces_parallel
from ..state.ordered_sums import (block_partials, column_totals, mass_speed_squares,
                                   particle_sum)


def kinetic_temperature(state, conserves_momentum: bool = True) -> float:
    """Kinetic temperature [energy] with the right number of degrees of freedom."""
    ndof = 3 * state.n - (3 if conserves_momentum else 0)
    return 2.0 * state.kinetic_energy() / max(ndof, 1)


def configurational_temperature(sim) -> float:
    """``sum_i |F^C_i|^2 / sum_i lap_i U`` from a conservative-only force evaluation.

    Serial or threaded as the run's own force loop (same bits either way), so a threaded
    run compiles no serial copy for its thermo output. NaN without conservative pair forces
    (``0 / 0``; no kernel is run).
    """
    if not len(sim.forces):
        return float("nan")
    if getattr(sim, "domain_t_conf", None) is not None:  # computed over all MPI ranks
        return sim.domain_t_conf
    dom = getattr(sim, "domain", None)
    if dom is not None:  # collective: this rank's rows and task sums, reduced exactly
        f, parts = dom.configurational_temperature_parts(sim)
        lap = dom.reduce_parts(parts, np.zeros(NFLAGS, np.int64), np.zeros((2, 6)))[1]
        return t_conf_ratio(particle_sum(sim, force_squares(f)), lap)
    s = sim.state
    f = np.zeros_like(s.positions)
    virial = np.zeros((2, 6))
    kernel = pair_forces_parallel if sim.nlist.threaded() else pair_forces
    _, lap = kernel(s.positions, s.velocities, s.typeid, s.tags, sim.pair_L,
                         sim.box.periodic_array, sim.nlist.nbr, sim.nlist.count, sim.cut_sq,
                         sim.styles, sim.pair_params, sim.tables, False, sim.thermostat_params,
                         sim.integrator.timestep, sim.seed, 0, True, True, f, virial,
                         sim.nlist.schedule)
    return t_conf_ratio(particle_sum(sim, force_squares(f)), lap)


def force_squares(f) -> np.ndarray:
    """``|f_i|^2`` of every row, ``f_x^2 + f_y^2 + f_z^2`` in that order."""
    return f[:, 0] * f[:, 0] + f[:, 1] * f[:, 1] + f[:, 2] * f[:, 2]


def t_conf_ratio(force_squares_sum, laplacian_sum) -> float:
    """``T_conf`` from its two sums (NaN when the Laplacian sum is 0)."""
    return float(force_squares_sum / laplacian_sum) if laplacian_sum != 0 else float("nan")


def particle_count(sim) -> int:
    """Particles of the whole system (all ranks of a distributed run)."""
    dom = getattr(sim, "domain", None)
    return int(dom.n_global) if dom is not None else int(sim.state.n)


def collective_thermo(sim) -> bool:
    """Whether :func:`thermo_quantities` can run on every rank of a distributed ``sim``
    itself (collective, nothing gathered): the integrator adds no columns of its own, or
    says that its ``thermo_columns`` are collective (``collective_thermo``: SDPD), and
    every modifier's ``thermo`` and ``energy`` are whole-system values on every rank
    (:attr:`dissipy.dynamics.modifiers.Modifier.collective_thermo`). Bonded molecules
    allow it: their energy and virial are block sums (:meth:`Domain.bonded_totals
    <dissipy.parallel.Domain.bonded_totals>`)."""
    integ = sim.integrator
    return (getattr(integ, "collective_thermo", not hasattr(integ, "thermo_columns"))
            and all(getattr(m, "collective_thermo", False) for m in sim.modifiers))


def particle_totals(sim, values):
    """``(E_pot, virial, totals)``: the potential energy and virial (2, 6) of the last force
    evaluation, and the sums over all particles of the columns of ``values`` (n, k), block by
    block then in block order. On the ranks of a distributed run: collective, one exact
    reduction, the single-process values on every rank."""
    partials = block_partials(sim, values)
    dom = getattr(sim, "domain", None)
    if dom is None:
        return float(sim.potential_energy), np.asarray(sim.virial), column_totals(partials)
    e_pot, virial, (flat,) = dom.evaluation_totals(sim, (partials.ravel(),))
    return e_pot, virial, column_totals(flat.reshape(partials.shape))


def whole_kinetic_temperature(sim) -> float:
    """``T_kin`` of the whole system as :func:`thermo_quantities` gives it (block sums;
    collective on MPI ranks) [energy]."""
    n = particle_count(sim)
    ndof = 3 * n - (3 if sim.integrator.conserves_momentum else 0)
    return float(particle_sum(sim, mass_speed_squares(sim.state, peculiar_velocities(sim)))
                 ) / max(ndof, 1)


def _kinetic_columns(state, extra=(), peculiar=None) -> np.ndarray:
    """Per-particle columns: ``m |c|^2``
    (:func:`~dissipy.state.ordered_sums.mass_speed_squares`), the kinetic tensor
    ``m c_a c_b`` (xx, yy, zz, xy, xz, yz), the momentum ``m v``, then ``extra``; ``c`` the
    ``peculiar`` velocities (under shear: less the streaming profile), default ``v``."""
    m, v = state.masses, state.velocities
    c = v if peculiar is None else peculiar
    vx, vy, vz = c[:, 0], c[:, 1], c[:, 2]
    cols = [mass_speed_squares(state, c), m * vx * vx, m * vy * vy, m * vz * vz,
            m * vx * vy, m * vx * vz, m * vy * vz, m * v[:, 0], m * v[:, 1], m * v[:, 2],
            *extra]
    return np.stack(cols, axis=1) if state.n else np.zeros((0, len(cols)))


#: the pressure-tensor components, in the order of the virial rows
TENSOR_COLUMNS = ("P_xx", "P_yy", "P_zz", "P_xy", "P_xz", "P_yz")


def pressure_tensors(kin, virial, volume, with_thermostat: bool):
    """``(P_cons, P_all)`` (6,) each: ``(kinetic tensor + virial row) / V`` with the
    conservative virial and with that of all pair forces (NaN when the thermostat is not a
    force, ``with_thermostat`` False: splitting schemes)."""
    p_cons = (kin + virial[0]) / volume
    p_all = (kin + virial[1]) / volume if with_thermostat else np.full(6, np.nan)
    return p_cons, p_all


def stress_quantities(sim) -> dict:
    """``T_kin``, ``P_xx`` ... ``P_yz`` and ``P_xx_all`` ... ``P_yz_all`` as
    :func:`thermo_quantities` gives them (the same bits), without its configurational
    temperature: no pair loop, cheap enough for every step (``[output.stress]``)."""
    _, virial, tot = particle_totals(sim, _kinetic_columns(sim.state, (),
                                                            peculiar_velocities(sim)))
    n = particle_count(sim)
    ndof = 3 * n - (3 if sim.integrator.conserves_momentum else 0)
    p_cons, p_all = pressure_tensors(tot[1:7], virial, sim.box.volume,
                                     sim.virial_has_thermostat)
    out = {"T_kin": float(tot[0]) / max(ndof, 1)}
    out.update({name: float(p_cons[k]) for k, name in enumerate(TENSOR_COLUMNS)})
    out.update({name + "_all": float(p_all[k]) for k, name in enumerate(TENSOR_COLUMNS)})
    return out


def thermo_quantities(sim) -> dict:
    """Observables of ``sim`` at its current step (reduced or the simulation's units).

    Keys: ``step``, ``time``, ``T_kin``, ``T_conf``, ``pressure`` (conservative virial),
    ``pressure_all`` (all pair forces, NaN for splitting schemes), ``P_xx`` ... ``P_yz``
    (conservative), ``P_xx_all`` ... ``P_yz_all`` (all pair forces, NaN for splitting
    schemes), ``E_pot``, ``E_kin``, ``E_total``, ``p_x``, ``p_y``, ``p_z`` (total momentum),
    and for DPDE the columns of :func:`dpde_quantities`. With modifiers (walls, reactions):
    ``E_conserved = E_total + sum of the modifiers' energy terms`` (e.g. minus the work done
    by a piston) and each modifier's own columns. Under Lees-Edwards shear
    (:mod:`dissipy.dynamics.lees_edwards`) ``T_kin``, ``E_kin`` and the kinetic part of the
    pressure tensor use the peculiar velocities (less the streaming profile); the momentum is
    the lab one.
    """
    s = sim.state
    volume = sim.box.volume
    dpde = is_dpde(sim)
    extra = ()
    if dpde:
        b = sim.integrator.inverse_temperatures(s)
        extra = (s.internal_energy, b, 1.0 / b)
    # the bonded terms of molecular systems have no Laplacian here: T_conf is not defined
    t_conf = (configurational_temperature(sim) if getattr(sim, "bonded", None) is None
              else float("nan"))
    e_pot, virial, tot = particle_totals(sim, _kinetic_columns(s, extra,
                                                                peculiar_velocities(sim)))
    n = particle_count(sim)
    ndof = 3 * n - (3 if sim.integrator.conserves_momentum else 0)
    e_kin = 0.5 * tot[0]
    p_cons, p_all = pressure_tensors(tot[1:7], virial, volume, sim.virial_has_thermostat)
    out = {
        "step": sim.step,
        "time": sim.time,
        "T_kin": 2.0 * e_kin / max(ndof, 1),
        "T_conf": t_conf,
        "pressure": float(p_cons[:3].mean()),
        "pressure_all": (float(p_all[:3].mean()) if sim.virial_has_thermostat
                         else float("nan")),
    }
    for k, name in enumerate(TENSOR_COLUMNS):
        out[name] = float(p_cons[k])
    for k, name in enumerate(TENSOR_COLUMNS):
        out[name + "_all"] = float(p_all[k])
    out.update({"E_pot": float(e_pot), "E_kin": float(e_kin), "E_total": float(e_pot) + e_kin,
                "p_x": float(tot[7]), "p_y": float(tot[8]), "p_z": float(tot[9])})
    if dpde:
        out.update(dpde_quantities(sim, out["E_total"], tot[10:13], n))
    if hasattr(sim.integrator, "thermo_columns"):
        # integrators with their own energy bookkeeping (SDPD: E_total = E_kin + sum eps_i)
        out.update(sim.integrator.thermo_columns(sim))
    if getattr(sim, "modifiers", None):
        # E_conserved = E_total + the modifiers' energy terms (e.g. minus a piston's work)
        out["E_conserved"] = out["E_total"] + sim.modifier_energy()
        if "E_drift" in out:
            e0 = sim.integrator.energy_reference
            out["E_drift"] = (out["E_conserved"] - e0) / abs(e0) if e0 else float("nan")
        for m in sim.modifiers:
            out.update(m.thermo(sim))
    return out


def is_dpde(sim) -> bool:
    """Whether ``sim`` runs DPDE: internal energies in the state and laws in the integrator."""
    return (hasattr(sim.state, "internal_energy")
            and getattr(sim.integrator, "laws", None) is not None)


def has_internal_temperatures(sim) -> bool:
    """Whether every particle of ``sim`` has an internal temperature: DPDE, or SDPD (whose
    integrators evaluate ``T_i`` from the equation of state at ``(eps_i, rho_i)``)."""
    return is_dpde(sim) or (hasattr(sim.state, "internal_energy")
                            and hasattr(sim.integrator, "internal_temperatures"))


def internal_temperatures(sim) -> np.ndarray:
    """Internal temperature of every particle [energy], row order: ``T_i = 1/s_i'(eps_i)``
    (DPDE) or ``T(eps_i, rho_i)`` (SDPD).

    NaN where the internal energy lies outside its state law's domain. For the trajectory
    writers (``T_i`` beside ``state.internal_energy``).
    """
    if not has_internal_temperatures(sim):
        raise InputError("internal_temperatures: the simulation does not run DPDE or SDPD (it "
                         "needs state.internal_energy and a DPDE integrator with state laws "
                         "or an SDPD integrator)")
    if not is_dpde(sim):
        return sim.integrator.internal_temperatures(sim)
    return 1.0 / sim.integrator.inverse_temperatures(sim.state)


def energy_drift(sim) -> float | None:
    """``E_drift = (E_total - E_0) / abs(E_0)`` of a DPDE simulation (``None`` otherwise).

    ``E_total = E_pot + E_kin + sum_i eps_i`` (plus the modifiers' energy terms, as the thermo
    column ``E_conserved``), ``E_0`` its value at step 0; O(N), without a pair loop.
    """
    if not is_dpde(sim):
        return None
    e0 = sim.integrator.energy_reference
    if not e0:
        return None
    s = sim.state
    columns = np.stack([mass_speed_squares(s), s.internal_energy], axis=1)
    e_pot, _, tot = particle_totals(sim, columns)  # collective on MPI ranks
    e = float(e_pot) + 0.5 * tot[0] + tot[1]
    if getattr(sim, "modifiers", None):
        e += sim.modifier_energy()
    return (e - e0) / abs(e0)


def _rate(rejected, moves) -> float:
    return float(rejected) / float(moves) if moves else float("nan")


def dpde_quantities(sim, e_mech: float, sums, n: int) -> dict:
    """DPDE thermo columns (module docstring); ``e_mech = E_pot + E_kin``; ``sums``: the sums
    over the ``n`` particles of ``eps_i``, ``1/T_i`` and ``T_i`` (:func:`thermo_quantities`)."""
    integ = sim.integrator
    e_int = float(sums[0])
    e_total = e_mech + e_int
    e0 = integ.energy_reference
    c = integ.counters
    moves = c[CNT_MECH_MOVES] + c[CNT_COND_MOVES]
    rejected = c[CNT_MECH_REJECTED] + c[CNT_COND_REJECTED]
    out = {"T_int": float(1.0 / (sums[1] / n)), "T_int_mean": float(sums[2] / n),
           "E_int": e_int, "E_total": e_total,
           "E_drift": (e_total - e0) / abs(e0) if e0 else float("nan"),
           "rejected": int(rejected),
           "negative_moves": int(c[CNT_MECH_NEGATIVE] + c[CNT_COND_NEGATIVE]),
           "rejection_rate": _rate(rejected, moves),
           "rejection_rate_mech": _rate(c[CNT_MECH_REJECTED], c[CNT_MECH_MOVES]),
           "rejection_rate_cond": _rate(c[CNT_COND_REJECTED], c[CNT_COND_MOVES])}
    if getattr(integ, "projection", False):
        out["E_projection"] = float(integ.projection_last)
        out["E_projection_sum"] = float(integ.projection_sum)
    return out
