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
"""

import numpy as np

from ..errors import InputError
from ..forces.dpde_pair import (CNT_COND_MOVES, CNT_COND_NEGATIVE, CNT_COND_REJECTED,
                                CNT_MECH_MOVES, CNT_MECH_NEGATIVE, CNT_MECH_REJECTED)
from ..forces.driver import pair_forces, pair_forces_parallel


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
    s = sim.state
    f = np.zeros_like(s.positions)
    virial = np.zeros((2, 6))
    kernel = pair_forces_parallel if sim.nlist.threaded() else pair_forces
    _, lap = kernel(s.positions, s.velocities, s.typeid, s.tags, sim.box.L,
                         sim.box.periodic_array, sim.nlist.nbr, sim.nlist.count, sim.cut_sq,
                         sim.styles, sim.pair_params, sim.tables, False, sim.thermostat_params,
                         sim.integrator.timestep, sim.seed, 0, True, True, f, virial,
                         sim.nlist.schedule)
    return float(np.einsum("ij,ij->", f, f) / lap) if lap != 0 else float("nan")


def kinetic_tensor(state) -> np.ndarray:
    """``sum_i m_i v_i (x) v_i`` as (xx, yy, zz, xy, xz, yz)."""
    m, vel = state.masses, state.velocities
    t = np.einsum("i,ij,ik->jk", m, vel, vel)
    return np.array([t[0, 0], t[1, 1], t[2, 2], t[0, 1], t[0, 2], t[1, 2]])


def thermo_quantities(sim) -> dict:
    """Observables of ``sim`` at its current step (reduced or the simulation's units).

    Keys: ``step``, ``time``, ``T_kin``, ``T_conf``, ``pressure`` (conservative virial),
    ``pressure_all`` (all pair forces, NaN for splitting schemes), ``P_xx`` ... ``P_yz``
    (conservative), ``E_pot``, ``E_kin``, ``E_total``, ``p_x``, ``p_y``, ``p_z`` (total momentum),
    and for DPDE the columns of :func:`dpde_quantities`. With modifiers (walls, reactions):
    ``E_conserved = E_total + sum of the modifiers' energy terms`` (e.g. minus the work done
    by a piston) and each modifier's own columns.
    """
    s = sim.state
    volume = sim.box.volume
    kin = kinetic_tensor(s)
    p_cons = (kin + sim.virial[0]) / volume
    e_kin = s.kinetic_energy()
    out = {
        "step": sim.step,
        "time": sim.time,
        "T_kin": kinetic_temperature(s, sim.integrator.conserves_momentum),
        # the bonded terms of molecular systems have no Laplacian here: T_conf is not defined
        "T_conf": (configurational_temperature(sim) if getattr(sim, "bonded", None) is None
                   else float("nan")),
        "pressure": float(p_cons[:3].mean()),
        "pressure_all": (float(((kin + sim.virial[1]) / volume)[:3].mean())
                         if sim.virial_has_thermostat else float("nan")),
    }
    for k, name in enumerate(("P_xx", "P_yy", "P_zz", "P_xy", "P_xz", "P_yz")):
        out[name] = float(p_cons[k])
    momentum = s.total_momentum()
    out.update({"E_pot": float(sim.potential_energy), "E_kin": e_kin,
                "E_total": float(sim.potential_energy) + e_kin,
                "p_x": float(momentum[0]), "p_y": float(momentum[1]), "p_z": float(momentum[2])})
    if is_dpde(sim):
        out.update(dpde_quantities(sim, out["E_total"]))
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
    e = float(sim.potential_energy) + s.kinetic_energy() + float(s.internal_energy.sum())
    if getattr(sim, "modifiers", None):
        e += sim.modifier_energy()
    return (e - e0) / abs(e0)


def _rate(rejected, moves) -> float:
    return float(rejected) / float(moves) if moves else float("nan")


def dpde_quantities(sim, e_mech: float) -> dict:
    """DPDE thermo columns (module docstring); ``e_mech = E_pot + E_kin``."""
    integ = sim.integrator
    b = integ.inverse_temperatures(sim.state)
    e_int = float(sim.state.internal_energy.sum())
    e_total = e_mech + e_int
    e0 = integ.energy_reference
    c = integ.counters
    moves = c[CNT_MECH_MOVES] + c[CNT_COND_MOVES]
    rejected = c[CNT_MECH_REJECTED] + c[CNT_COND_REJECTED]
    out = {"T_int": float(1.0 / b.mean()), "T_int_mean": float((1.0 / b).mean()),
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
