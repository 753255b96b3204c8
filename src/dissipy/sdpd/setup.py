"""Building SDPD states: a fluid of particles of size K at a given density and temperature.

The particle mass is ``m = K m*``; the particles sit on a simple cubic lattice of spacing
``a = (m / rho)^(1/3)`` (rounded to fill the box), with Maxwell–Boltzmann velocities at the
temperature ``T`` (k_B = 1, total momentum removed) and internal energies
``eps_i = eps(T, rho_i)`` from the equation of state at the kernel-summed density
``rho_i`` of the lattice, so that every internal temperature starts at ``T`` exactly.
"""

import numpy as np

from .. import validation as v
from ..errors import InputError
from ..neighbor.verlet import NeighborList
from ..state.builders import maxwell_boltzmann
from ..state.state import State
from .density import NORMALIZED, normalize
from .loops import sdpd_density


def lattice_cells(box, particle_mass, density):
    """Cells per axis of the simple cubic lattice of spacing ``(m/rho)^(1/3)`` in ``box``."""
    a = (v.positive_real("particle_mass", particle_mass)
         / v.positive_real("density", density)) ** (1.0 / 3.0)
    cells = np.maximum(1, np.rint(np.asarray(box.L) / a)).astype(int)
    return cells


def kernel_density(state, box, model):
    """``rho_i = sum_j m_j W(r_ij)`` of ``state`` (a fresh neighbour list; no permutation of
    ``state``) [mass/length^3], normalised to the box volume when ``model.density`` is
    ``'normalized'`` (:mod:`dissipy.sdpd.density`)."""
    s = state.copy()
    nl = NeighborList(model.h, 0.0)
    nl.build(s, box)
    rho = np.empty(s.n)
    nt = len(s.type_names)
    sdpd_density(s.positions, s.masses, s.typeid, box.L, box.periodic_array, nl.nbr, nl.count,
                 np.full((nt, nt), model.h ** 2), model.kernel, model.h, rho, nl.schedule)
    out = np.empty(state.n)
    # back to the rows of ``state`` (matched through the tags)
    pos_of_tag = np.empty(int(state.tags.max()) + 1, np.int64)
    pos_of_tag[state.tags] = np.arange(state.n)
    out[pos_of_tag[s.tags]] = rho
    if model.density == NORMALIZED:
        if not np.all(box.periodic_array):
            raise InputError("density = 'normalized' needs a fully periodic box (it scales the "
                             "kernel densities to the box volume); use density = 'kernel'")
        normalize(out, state.masses, box.volume)
    return out


def _energies_at(state, model, T, rho, select, out):
    """``out[k] = eps(T, rho[k])`` for the selected particles, type by type (reactive SDPD:
    ``(1 - lambda_k) eps_R + lambda_k eps_P`` for a type with a product law,
    :mod:`dissipy.sdpd.reactive`)."""
    products = model.product_eos.product if getattr(model, "product_eos", None) else {}
    for t, name in enumerate(state.type_names):
        sel = select & (state.typeid == t)
        if sel.any():
            args = (np.full(int(sel.sum()), T), rho[sel], float(state.masses[sel][0]))
            out[sel] = model.eos[name].energy(*args)
            if name in products and hasattr(state, "progress"):
                lam = state.progress[sel]
                out[sel] = (1.0 - lam) * out[sel] + lam * products[name].energy(*args)


def set_internal_energies(state, box, model, temperature):
    """``state.internal_energy = eps(T, rho_i)`` per particle, ``rho_i`` the kernel density
    (also stored in ``state.density``); returns the internal energies [energy]."""
    T = v.positive_real("temperature", temperature)
    rho = kernel_density(state, box, model)
    eps = np.empty(state.n)
    _energies_at(state, model, T, rho, np.ones(state.n, bool), eps)
    if not np.all(np.isfinite(eps)):
        raise InputError(f"temperature = {T!r}: some internal energies are not finite (the "
                         "state lies outside the domain of the equation of state)")
    state.internal_energy = eps
    state.density = rho
    return eps


def fluid_state(box, model, density, particle_mass, temperature, type_name="F", seed=None,
                type_names=None):
    """A simple-cubic lattice of SDPD particles filling ``box`` (module docstring).

    Parameters
    ----------
    box : Box
    model : SDPDModel
    density : float
        Mass density [mass/length^3] (the lattice spacing is rounded to fill the box; the
        actual mean density is ``N m / V``).
    particle_mass : float
        ``m = K m*`` [mass].
    temperature : float
        [energy] (k_B = 1): kinetic and internal.
    type_name : str
        Type of every particle.
    seed : int
        Required: seeds the velocities.
    type_names : sequence of str, optional
        All the type names of the state (default ``[type_name]``), e.g. with wall types.
    """
    s = v.seed("seed", seed)
    cells = lattice_cells(box, particle_mass, density)
    grid = np.stack(np.meshgrid(*[np.arange(c) for c in cells], indexing="ij"), -1)
    pos = box.lo_array + (grid.reshape(-1, 3) + 0.5) / cells * box.L
    names = list(type_names) if type_names is not None else [type_name]
    if type_name not in names:
        raise InputError(f"type_name = {type_name!r}: not in type_names {names}")
    n = pos.shape[0]
    m = np.full(n, float(particle_mass))
    rng = np.random.Generator(np.random.Philox(s))
    vel = maxwell_boltzmann(m, v.positive_real("temperature", temperature), rng)
    state = State(pos, vel, m, np.full(n, names.index(type_name), np.int32), names)
    set_internal_energies(state, box, model, temperature)
    return state


def channel_state(box, model, density, particle_mass, temperature, wall_thickness,
                  axis="z", fluid_type="F", wall_type="W", seed=None):
    """A fluid between walls of frozen particles (plane Poiseuille or Couette channels).

    The lattice of :func:`fluid_state` fills the box; the particles with
    ``q_axis - lo_axis < wall_thickness`` become the wall (type ``wall_type``, zero velocity,
    internal energy of ``temperature``). On a periodic axis this one slab bounds the fluid
    on both sides (through the periodic image). ``wall_thickness`` [length] should be at
    least the smoothing length, so that fluid particles near the wall see a full kernel.
    """
    axes = {"x": 0, "y": 1, "z": 2}
    if axis not in axes:
        raise InputError(f"axis = {axis!r}: expected one of {sorted(axes)}")
    a = axes[axis]
    w = v.positive_real("wall_thickness", wall_thickness)
    if w >= box.L[a]:
        raise InputError(f"wall_thickness = {w!r}: must be shorter than the box edge "
                         f"{box.L[a]!r} along {axis}")
    state = fluid_state(box, model, density, particle_mass, temperature, type_name=fluid_type,
                        seed=seed, type_names=[fluid_type, wall_type])
    wall = (state.positions[:, a] - box.lo_array[a]) < w
    state.typeid[wall] = 1
    state.velocities[wall] = 0.0
    mobile = ~wall
    state.velocities[mobile] -= (state.masses[mobile, None] * state.velocities[mobile]).sum(0) \
        / state.masses[mobile].sum()
    set_internal_energies(state, box, model, temperature)
    return state


def reset_temperature(sim, temperature):
    """Put every mobile particle of ``sim`` at ``temperature`` (kinetic and internal).

    Velocities: the mobile particles' drift is removed and the rest rescaled to the kinetic
    temperature ``T`` (``3 N - 3`` degrees of freedom without frozen particles, ``3 N`` with);
    internal energies: ``eps_i = eps(T, rho_i)`` at the current densities. Then the forces
    and the energy reference ``E_0`` are recomputed. A crude thermalisation step (e.g. a
    few times during an equilibration), not a thermostat: the dynamics between calls is the
    SDPD one.
    """
    T = v.positive_real("temperature", temperature)
    s, integ = sim.state, sim.integrator
    frozen = integ.arrays["frozen_type"][s.typeid]
    mob = ~frozen
    m = s.masses[mob, None]
    vel = s.velocities[mob]
    if not frozen.any():
        vel = vel - (m * vel).sum(axis=0) / m.sum()
    dof = 3 * int(mob.sum()) - (0 if frozen.any() else 3)
    t_now = float((m * vel * vel).sum()) / dof
    s.velocities[mob] = vel * np.sqrt(T / t_now) if t_now > 0 else vel
    _energies_at(s, integ.model, T, s.density, mob, s.internal_energy)
    integ.initial_forces(sim)


def couette_state(box, model, density, particle_mass, temperature, wall_thickness,
                  wall_speed, axis="z", flow_axis="x", fluid_type="F", wall_type="W",
                  seed=None):
    """Two plane Couette channels between moving walls of frozen particles, fully periodic.

    Slabs of thickness ``wall_thickness`` at ``q_axis - lo in [0, w)`` and ``[L/2, L/2 + w)``
    move along ``flow_axis`` at ``-wall_speed/2`` and ``+wall_speed/2`` [velocity]; the fluid
    fills the two gaps of width ``L/2 - w``, sheared in opposite senses (rate
    ``wall_speed/(L/2 - w)`` without slip). The model needs ``frozen_types`` with
    ``wall_type`` and an equation of state for it.
    """
    axes = {"x": 0, "y": 1, "z": 2}
    for name, ax in (("axis", axis), ("flow_axis", flow_axis)):
        if ax not in axes:
            raise InputError(f"{name} = {ax!r}: expected one of {sorted(axes)}")
    if flow_axis == axis:
        raise InputError(f"flow_axis = {flow_axis!r}: must differ from axis = {axis!r}")
    a, f = axes[axis], axes[flow_axis]
    w = v.positive_real("wall_thickness", wall_thickness)
    u = v.real("wall_speed", wall_speed)
    half = 0.5 * box.L[a]
    if w >= half:
        raise InputError(f"wall_thickness = {w!r}: must be shorter than half the box edge "
                         f"along {axis} ({half!r})")
    state = fluid_state(box, model, density, particle_mass, temperature, type_name=fluid_type,
                        seed=seed, type_names=[fluid_type, wall_type])
    z = state.positions[:, a] - box.lo_array[a]
    lower, upper = z < w, (z >= half) & (z < half + w)
    wall = lower | upper
    state.typeid[wall] = 1
    state.velocities[wall] = 0.0
    state.velocities[lower, f] = -0.5 * u
    state.velocities[upper, f] = 0.5 * u
    mobile = ~wall
    state.velocities[mobile] -= (state.masses[mobile, None] * state.velocities[mobile]).sum(0) \
        / state.masses[mobile].sum()
    set_internal_energies(state, box, model, temperature)
    return state


__all__ = ["channel_state", "couette_state", "fluid_state", "kernel_density", "lattice_cells",
           "reset_temperature", "set_internal_energies"]
