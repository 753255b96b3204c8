"""Modifiers: boundaries, extra forces and per-step updates that any integrator composes with.

A modifier is an object the :class:`~dissipy.Simulation` calls at fixed points of every step
(the role LAMMPS gives to fixes such as ``wall/piston``, ``nphug`` or ``eos/cv``). The
integrator's step order is unchanged; the hooks slot into it as::

    ... q += h v                     # the integrator's drift(s)
    boundaries                       # Modifier.after_drift: walls reflect particles
    neighbours
    F = ... + extra forces           # Modifier.extra_forces (in every force evaluation)
    ... the integrator's remaining steps
    end of step                      # Modifier.end_of_step: reactions, energy control

Conventions: ``after_drift`` sees positions at the time level ``sim.position_time`` (the
end of the step being made); ``extra_forces`` adds to ``state.forces`` and returns its
potential energy; ``energy`` is the term that makes ``E_total + sum(modifier energies)`` a
conserved quantity (e.g. minus the work done by a piston, or the chemical energy still
stored in unreacted particles); ``thermo`` gives extra thermo columns; ``state_dict`` /
``load_state_dict`` carry what a checkpoint needs to continue exactly.
"""

import numpy as np


class Modifier:
    """Base class: every hook does nothing.

    Subclasses set ``name`` (unique per simulation; used for checkpoint groups and thermo
    columns) and override the hooks they need.
    """

    name = "modifier"
    #: whether the modifier draws random numbers (the simulation then needs a seed)
    stochastic = False
    #: whether it runs on several MPI processes (:class:`dissipy.parallel.Domain`) with the
    #: bits of one; one whose outputs sum over particles gives rank 0 their sums in a
    #: ``gather_over_ranks(domain, sim)`` hook, which the domain calls at output steps
    distributed = False
    #: whether ``thermo`` and ``energy``, called on every rank of a distributed run, give
    #: the whole system's values there (scalars kept the same on every rank, or collective
    #: block sums): the thermo output then gathers no particle
    #: (:func:`dissipy.analysis.thermo.collective_thermo`)
    collective_thermo = False

    def attach(self, sim) -> None:
        """Validate against ``sim`` (state, box, types) before any step; compile arrays."""

    def cutoff(self, sim) -> float:
        """Range of the modifier's pair interactions [length] (0: none); the neighbour list
        covers it."""
        return 0.0

    def after_drift(self, sim) -> None:
        """Act on positions/velocities after each drift (before the neighbour step)."""

    def extra_forces(self, sim, forces: np.ndarray) -> float:
        """Add forces to ``forces`` (shape ``(n, 3)``); return their potential energy."""
        return 0.0

    def per_particle(self, sim, energy: np.ndarray, virial: np.ndarray) -> None:
        """Add the per-particle shares of the modifier's pair energy ``(n,)`` and virial
        ``(n, 6)`` (profiles, :mod:`dissipy.analysis.per_particle`); nothing by default."""

    def end_of_step(self, sim) -> None:
        """Act once at the end of every step (after the integrator's last sub-step)."""

    def energy(self, sim) -> float:
        """Energy term that completes the conserved total energy [energy] (0 by default)."""
        return 0.0

    def thermo(self, sim) -> dict:
        """Extra thermo columns (name -> float)."""
        return {}

    def state_dict(self) -> dict:
        """Arrays a checkpoint must hold to continue exactly (name -> array)."""
        return {}

    def load_state_dict(self, d: dict) -> None:
        """Restore :meth:`state_dict`."""

    def to_dict(self) -> dict:
        """Plain-data description (for checkpoints and logs)."""
        return {"modifier": self.name}
