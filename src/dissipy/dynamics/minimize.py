"""Remove overlaps before dynamics: capped steepest descent on the conservative energy.

Each iteration moves every particle along its force, ``q_i += h F_i`` with the step ``h``
chosen so that the largest displacement is ``max_move`` (and never more than ``h_max``),
then updates the neighbour list and the forces. It stops when the largest force falls below
``force_tolerance`` or after ``max_iterations``. This is not an accurate minimiser (use it to
make a random or lattice start safe for a timestep, as LAMMPS ``minimize`` or a soft start
is used); the velocities are left unchanged.
"""

import numpy as np

from .. import validation as v


def relax_overlaps(sim, max_iterations: int = 2000, max_move: float = 0.02,
                   force_tolerance: float = 50.0, h_max: float = 1e-3) -> dict:
    """Capped steepest descent on ``sim``'s conservative forces (bonded terms included).

    Parameters
    ----------
    sim : Simulation
    max_iterations : int
    max_move : float
        Largest displacement per iteration [length].
    force_tolerance : float
        Stop when ``max_i |F_i|`` is below this [force].
    h_max : float
        Largest step ``h`` [length/force].

    Returns
    -------
    dict
        ``iterations``, ``max_force``, ``potential_energy``.
    """
    iters = v.integer("max_iterations", max_iterations, minimum=0)
    max_move = v.positive_real("max_move", max_move)
    ftol = v.positive_real("force_tolerance", force_tolerance)
    h_max = v.positive_real("h_max", h_max)
    s = sim.state
    sim.compute_forces(s.velocities, with_thermostat=False)
    fmax = float(np.sqrt((sim.state.forces ** 2).sum(axis=1).max()))
    k = 0
    while k < iters and fmax > ftol:
        s = sim.state
        h = min(max_move / fmax, h_max)
        s.positions += h * s.forces
        sim.update_neighbors()
        s = sim.state
        sim.compute_forces(s.velocities, with_thermostat=False)
        fmax = float(np.sqrt((s.forces ** 2).sum(axis=1).max()))
        k += 1
    sim.update_neighbors(force=True)
    sim.integrator.initial_forces(sim)
    return {"iterations": k, "max_force": fmax, "potential_energy": sim.potential_energy}
