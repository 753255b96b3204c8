"""The fine-grained reference runs of the parametrization chain.

A :class:`ReferenceModel` is a liquid of flexible molecules (:mod:`dissipy.molecules`):
harmonic bonds and angles inside each molecule, Lennard-Jones between sites of different
molecules. Three protocols produce what the chain fits (lecture, "Parametrization of DPDE"):

:func:`equilibrium_frames`
    Langevin (BAOAB) at ``T``; every ``sample_every`` steps the molecules' centres of mass and
    the total intermolecular force on each (for force matching), and ``T_ext``, ``T_int``.
:func:`two_temperature`
    Equilibrate at ``T_int`` (Langevin), then scale every centre-of-mass velocity by one
    factor so that ``T_ext`` is exactly the requested value (internal motion untouched) and
    run NVE (velocity Verlet): ``T_ext - T_int`` relaxes to 0 by intermolecular collisions.
:func:`two_halves`
    Equilibrate at ``T``, then scale the internal velocities (relative to the centre of mass)
    of the molecules whose centre lies in ``x < Lx/2`` so that their internal energy rises by
    ``C_int dT/2`` per molecule, and lower the others by as much; run NVE and record the
    difference of the internal temperatures of the molecules *currently* in each half.

Temperatures (k_B = 1): ``T_ext = 2 KE_ext / (3 N_mol - 3)`` and the energy temperature
``T_int = mean_I(eps_I) / C_int`` with ``eps_I`` the internal kinetic plus intramolecular
potential energy and ``C_int`` the classical internal heat capacity from the normal modes
(:func:`dissipy.molecules.modes.classical_heat_capacity`); this is the quantity whose DPDE
counterpart is the mean internal energy of the mesoparticles.
"""

from dataclasses import dataclass, field

import numpy as np

from ... import validation as v
from ...dynamics.integrators import LangevinBAOAB, VelocityVerlet
from ...dynamics.minimize import relax_overlaps
from ...errors import InputError
from ...forces.styles.lj import LennardJones
from ...molecules.builders import molecular_liquid
from ...molecules.observables import (centres_of_mass, internal_energies, kinetic_split,
                                     molecule_index)
from ...molecules.template import MoleculeTemplate
from ...simulation import Simulation
from ...parametrize.relaxation import RelaxationCurve


@dataclass
class ReferenceModel:
    """A fine-grained molecular liquid and how to run it.

    Parameters
    ----------
    template : MoleculeTemplate
    lj : dict
        ``{(type_a, type_b): {"epsilon": [energy], "sigma": [length], "r_cut": [length]}}``,
        one entry per pair of site types (symmetric).
    n_molecules : int
    density : float
        Molecules per volume [1/length^3].
    timestep : float
        [time]; resolve the fastest bond vibration (about 1/30 of its period).
    friction : float
        Langevin friction of the equilibration runs [mass/time].
    skin : float
        Verlet skin [length].
    heat_capacity : float
        Classical internal heat capacity ``C_int`` per molecule [k_B] (from the normal modes).
    aspect : tuple
        Box edge ratios of the two-halves experiment.
    """

    template: MoleculeTemplate
    lj: dict
    n_molecules: int
    density: float
    timestep: float
    heat_capacity: float
    friction: float = 1.0
    skin: float = 0.3
    aspect: tuple = field(default=(2.0, 1.0, 1.0))

    def pair_force(self) -> LennardJones:
        """The intermolecular Lennard-Jones force."""
        lj = LennardJones()
        for pair, p in self.lj.items():
            lj.params[tuple(pair)] = dict(p)
        return lj

    def start(self, temperature: float, seed: int, equilibrate_steps: int,
              aspect=(1.0, 1.0, 1.0)) -> Simulation:
        """A Langevin simulation at ``temperature``, overlaps removed and equilibrated."""
        state, box, topo = molecular_liquid(self.template, self.n_molecules, self.density,
                                            temperature, seed, aspect)
        integ = LangevinBAOAB(self.timestep, kT=temperature, gamma=self.friction)
        sim = Simulation(state, box, forces=[self.pair_force()], integrator=integ,
                         seed=seed, skin=self.skin, topology=topo)
        relax_overlaps(sim)
        sim.run(v.integer("equilibrate_steps", equilibrate_steps, minimum=0))
        return sim

    def nve(self, sim: Simulation) -> Simulation:
        """Continue ``sim``'s state with velocity Verlet (NVE)."""
        return Simulation(sim.state, sim.box, forces=[self.pair_force()],
                          integrator=VelocityVerlet(self.timestep), skin=self.skin,
                          topology=sim.topology)

    def internal_temperature(self, sim, select=None) -> float:
        """Energy temperature ``mean(eps_I) / C_int`` of all molecules or of ``select``."""
        eps = internal_energies(sim)
        if select is not None:
            eps = eps[select]
        return float(eps.mean() / self.heat_capacity) if eps.size else float("nan")


@dataclass
class EquilibriumData:
    """Frames of centre-of-mass positions and intermolecular forces, and mean temperatures."""
    positions: np.ndarray     # (F, M, 3)
    forces: np.ndarray        # (F, M, 3)
    box: object
    T_ext: np.ndarray         # (F,)
    T_int: np.ndarray         # (F,) energy temperature
    T_int_kinetic: np.ndarray  # (F,)
    pressure: np.ndarray      # (F,) site-level (atomic) pressure
    mass: float


def equilibrium_frames(model: ReferenceModel, temperature: float, steps: int,
                       sample_every: int, seed: int, equilibrate_steps: int) -> EquilibriumData:
    """Langevin run at ``temperature`` sampling centre-of-mass data (module docstring)."""
    steps = v.integer("steps", steps, minimum=1)
    every = v.integer("sample_every", sample_every, minimum=1)
    sim = model.start(temperature, seed, equilibrate_steps)
    pos, frc, t_ext, t_int, t_kin, press = [], [], [], [], [], []
    for _ in range(steps // every):
        sim.run(every)
        frame = centres_of_mass(sim.state, sim.box)
        pos.append(frame.positions)
        frc.append(frame.forces)
        split = kinetic_split(sim.state)
        t_ext.append(split["T_ext"])
        t_kin.append(split["T_int"])
        t_int.append(model.internal_temperature(sim))
        press.append(sim.thermo()["pressure"])
    return EquilibriumData(np.array(pos), np.array(frc), sim.box, np.array(t_ext),
                           np.array(t_int), np.array(t_kin), np.array(press),
                           model.template.mass)


def _com_velocities(state):
    index, ids = molecule_index(state)
    m = state.masses
    mass = np.bincount(index, weights=m, minlength=len(ids))
    vel = np.zeros((len(ids), 3))
    np.add.at(vel, index, m[:, None] * state.velocities)
    return index, vel / mass[:, None]


def two_temperature(model: ReferenceModel, T_ext: float, T_int: float, steps: int,
                    sample_every: int, seed: int, equilibrate_steps: int):
    """Relaxation of ``T_ext - T_int`` after an external-temperature jump (module docstring).

    Returns
    -------
    RelaxationCurve
        ``difference = T_ext - T_int`` with series ``T_ext``, ``T_int`` (energy) and
        ``T_int_kinetic``.
    """

    v.positive_real("T_ext", T_ext)
    every = v.integer("sample_every", sample_every, minimum=1)
    sim = model.start(T_int, seed, equilibrate_steps)
    s = sim.state
    s.velocities -= (s.masses[:, None] * s.velocities).sum(axis=0) / s.masses.sum()
    index, vcom = _com_velocities(s)
    scale = np.sqrt(T_ext / kinetic_split(s)["T_ext"])
    s.velocities += (scale - 1.0) * vcom[index]
    nve = model.nve(sim)
    series = {"T_ext": [], "T_int": [], "T_int_kinetic": []}
    times = []
    for k in range(v.integer("steps", steps, minimum=1) // every + 1):
        if k:
            nve.run(every)
        split = kinetic_split(nve.state)
        times.append(nve.time)
        series["T_ext"].append(split["T_ext"])
        series["T_int_kinetic"].append(split["T_int"])
        series["T_int"].append(model.internal_temperature(nve))
    series = {key: np.array(val) for key, val in series.items()}
    return RelaxationCurve(time=np.array(times), difference=series["T_ext"] - series["T_int"],
                           series=series, label="fine-grained reference")


def two_halves(model: ReferenceModel, temperature: float, dT: float, steps: int,
               sample_every: int, seed: int, equilibrate_steps: int):
    """Relaxation of the internal-temperature difference between two halves of the box.

    Returns
    -------
    RelaxationCurve
        ``difference = T_int(x < Lx/2) - T_int(x >= Lx/2)``, molecules by their current
        centre of mass; series ``T_left``, ``T_right``, ``T_ext``.
    """

    dT = v.positive_real("dT", dT)
    if dT >= 2 * temperature:
        raise InputError(f"dT = {dT}: must be below 2 T = {2 * temperature} (both halves at a "
                         "positive internal temperature)")
    every = v.integer("sample_every", sample_every, minimum=1)
    sim = model.start(temperature, seed, equilibrate_steps, aspect=model.aspect)
    s = sim.state
    index, vcom = _com_velocities(s)
    half = 0.5 * sim.box.lengths[0] + sim.box.lo[0]
    left = centres_of_mass(s, sim.box).positions[:, 0] < half
    rel = s.velocities - vcom[index]
    ke_mol = 0.5 * np.bincount(index, weights=s.masses * (rel ** 2).sum(axis=1),
                               minlength=len(left))
    for sel, sign in ((left, 1.0), (~left, -1.0)):
        ke = ke_mol[sel].sum()
        target = ke + sign * model.heat_capacity * 0.5 * dT * sel.sum()
        if target <= 0:
            raise InputError(f"dT = {dT}: too large for the internal kinetic energy available")
        factor = np.sqrt(target / ke)
        rows = sel[index]
        s.velocities[rows] = vcom[index[rows]] + factor * rel[rows]
    nve = model.nve(sim)
    series = {"T_left": [], "T_right": [], "T_ext": []}
    times = []
    for k in range(v.integer("steps", steps, minimum=1) // every + 1):
        if k:
            nve.run(every)
        com = centres_of_mass(nve.state, nve.box).positions[:, 0]
        now_left = com < half
        times.append(nve.time)
        series["T_left"].append(model.internal_temperature(nve, now_left))
        series["T_right"].append(model.internal_temperature(nve, ~now_left))
        series["T_ext"].append(kinetic_split(nve.state)["T_ext"])
    series = {key: np.array(val) for key, val in series.items()}
    return RelaxationCurve(time=np.array(times), difference=series["T_left"] - series["T_right"],
                           series=series, label="fine-grained reference")
