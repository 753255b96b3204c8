"""Integrators for DPD and Langevin dynamics, each a composition of named steps.

Every integrator has ``timestep`` [time], a ``step(sim)`` method whose docstring gives the
step order, and flags the simulation uses: ``stochastic`` (needs a seed) and
``conserves_momentum`` (sets the degrees of freedom of the kinetic temperature).
Steps used (``sim`` helpers and :mod:`.steps` kernels):

* ``kick(h)``: ``v += h F/m``; ``drift(h)``: ``q += h v``;
* ``neighbours``: rebuild the Verlet list if needed (may reorder particles);
* ``forces(v)``: conservative forces, plus DPD friction/noise evaluated with velocities ``v``
  when the integrator puts the thermostat in the force;
* ``fd_sweep(dt)``: the sequential pairwise fluctuation/dissipation sweep
  (:mod:`dissipy.forces.sweep`), in the neighbour list's pair order (colour, task, row,
  partner), on numba threads for large coloured systems (same result);
* ``O(h)``: the exact Ornstein–Uhlenbeck velocity step of Langevin dynamics.
"""

import numpy as np

from .. import validation as v
from ..errors import InputError
from ..forces.driver import blowup_error
from ..forces.sweep import EXACT_OU, SHARDLOW_S1, fd_sweep, fd_sweep_parallel
from ..forces.thermostat import TH_RCUT, DPDThermostat
from .steps import drift_rows, kick_rows, ou_velocities, predicted_velocities


class Integrator:
    """Base class: holds the timestep and, for DPD schemes, the thermostat.

    Hooks the :class:`~dissipy.Simulation` constructor calls, in this order:
    ``attach(sim)`` (compile and validate the integrator's own parameters against the
    state), ``cutoffs(sim)`` (the ``(nt, nt)`` cut-offs of the interactions the integrator
    owns, for the neighbour list), then, once the list is built, ``initial_forces(sim)``.
    """

    name = ""
    stochastic = False
    conserves_momentum = True
    thermostat_in_force = False
    #: the step is ``v += dt/2 F/m ; q += dt v ; [walls, neighbours] ; F ; v += dt/2 F/m``
    #: around its other sub-steps, with ``state.forces`` still the first kick's forces when
    #: the walls act: walls then reflect at the instant of impact
    #: (:func:`dissipy.dynamics.walls.reflect_impact`)
    verlet_drift = False

    def attach(self, sim) -> None:
        """Compile the DPD thermostat (if any) into ``sim.thermostat_params``."""
        if self.thermostat is not None:
            sim.thermostat_params = self.thermostat.compile(sim.state.type_names)

    def cutoffs(self, sim) -> np.ndarray:
        """``(nt, nt)`` cut-offs of the thermostat (zeros without one) [length]."""
        return sim.thermostat_params[..., TH_RCUT]

    def initial_forces(self, sim) -> None:
        """Forces at step 0 (with the DPD forces when the scheme puts them in the force)."""
        sim.compute_forces(sim.state.velocities, with_thermostat=self.thermostat_in_force)

    def __init__(self, timestep: float, thermostat: DPDThermostat | None = None):
        self.timestep = v.positive_real(f"{type(self).__name__}.timestep", timestep)
        if thermostat is not None and not isinstance(thermostat, DPDThermostat):
            raise InputError(f"{type(self).__name__}.thermostat: expected a DPDThermostat, "
                             f"got {type(thermostat).__name__}")
        self.thermostat = thermostat
        if thermostat is not None:
            self.stochastic = True

    def step(self, sim):  # pragma: no cover - abstract
        """Advance ``sim`` by one timestep."""
        raise NotImplementedError

    def to_dict(self) -> dict:
        """Plain-data description."""
        d = {"integrator": self.name, "timestep": self.timestep}
        if self.thermostat is not None:
            d["thermostat"] = self.thermostat.to_dict()
        return d


class GrootWarren(Integrator):
    """Groot–Warren modified velocity Verlet with parameter ``lam`` (lambda).

    Step order::

        v_half = v + dt/2 F/m           # kick
        q     += dt v_half              # drift
        neighbours
        v_pred = v_half + (lam - 1/2) dt F/m   # = v + lam dt F/m
        F      = F^C(q) + F^D(q, v_pred) + F^R(q)
        v      = v_half + dt/2 F/m      # kick

    ``lam = 0.5`` is plain velocity Verlet with the DPD force evaluated at the half-step
    velocity (what LAMMPS ``pair dpd`` + ``fix nve`` does); Groot and Warren recommended 0.65.
    R. D. Groot and P. B. Warren, J. Chem. Phys. 107, 4423 (1997).
    """

    name = "groot_warren"
    thermostat_in_force = True
    verlet_drift = True

    def __init__(self, timestep, thermostat=None, lam: float = 0.65):
        super().__init__(timestep, thermostat)
        self.lam = v.real(f"{type(self).__name__}.lam", lam)
        if not 0.0 <= self.lam <= 1.0:
            raise InputError(f"{type(self).__name__}.lam = {lam!r}: must lie in [0, 1]")
        self._vpred = None

    def step(self, sim):
        """One step (see the class docstring for the order)."""
        s = sim.state
        dt = self.timestep
        kick_rows(s.velocities, s.forces, sim.inv_mass, 0.5 * dt)
        drift_rows(s.positions, s.velocities, dt)
        sim.update_neighbors()
        s = sim.state
        if self.lam == 0.5 or self.thermostat is None:
            v_force = s.velocities
        else:
            if self._vpred is None or self._vpred.shape != s.velocities.shape:
                self._vpred = np.empty_like(s.velocities)
            predicted_velocities(s.velocities, s.forces, sim.inv_mass, (self.lam - 0.5) * dt,
                                 self._vpred)
            v_force = self._vpred
        sim.compute_forces(v_force, with_thermostat=self.thermostat is not None)
        kick_rows(s.velocities, s.forces, sim.inv_mass, 0.5 * dt)

    def to_dict(self):
        """Plain-data description."""
        return {**super().to_dict(), "lam": self.lam}


class VelocityVerlet(GrootWarren):
    """Velocity Verlet; with a thermostat, DPD forces use the half-step velocities.

    Step order::

        v += dt/2 F/m ; q += dt v ; neighbours ; F = F(q, v) ; v += dt/2 F/m

    Without a thermostat this is the symplectic velocity Verlet (NVE).
    """

    name = "velocity_verlet"

    def __init__(self, timestep, thermostat=None):
        super().__init__(timestep, thermostat, lam=0.5)

    def to_dict(self):
        """Plain-data description."""
        d = super().to_dict()
        d.pop("lam")
        return d


class _SweepThenVerlet(Integrator):
    scheme = -1
    verlet_drift = True

    def __init__(self, timestep, thermostat, splitting: str = "lie"):
        if thermostat is None:
            raise InputError(f"{type(self).__name__}.thermostat: required (a DPDThermostat); "
                             "for a run without friction use VelocityVerlet")
        super().__init__(timestep, thermostat)
        self.splitting = v.one_of(f"{type(self).__name__}.splitting", splitting,
                                  ("lie", "strang"))

    def _sweep(self, sim, h, second_half):
        s = sim.state
        sweep = fd_sweep_parallel if sim.nlist.threaded() else fd_sweep
        before = (s.positions, s.velocities, sim.inv_mass, s.typeid, s.tags, sim.pair_L,
                  sim.box.periodic_array, sim.nlist.nbr, sim.nlist.count,
                  sim.thermostat_params, self.thermostat.kT, h, sim.seed, sim.step,
                  self.thermostat.gaussian, self.scheme, second_half)
        if sim.domain is not None:  # colour by colour, velocities exchanged after each
            sim.domain.sweep(sim, sweep, before, (sim.force_flags,), [s.velocities],
                             sim.force_flags, sim.step + 1)
            return
        sweep(*before, sim.nlist.schedule, sim.force_flags)
        if sim.force_flags[0]:  # a velocity became NaN or infinite (e.g. a pair at r = 0)
            raise blowup_error(sim.force_flags, sim.step + 1)

    def step(self, sim):
        """One step (see the class docstring for the order)."""
        dt = self.timestep
        strang = self.splitting == "strang"
        self._sweep(sim, 0.5 * dt if strang else dt, False)
        s = sim.state
        kick_rows(s.velocities, s.forces, sim.inv_mass, 0.5 * dt)
        drift_rows(s.positions, s.velocities, dt)
        sim.update_neighbors()
        s = sim.state
        sim.compute_forces(s.velocities, with_thermostat=False)
        kick_rows(s.velocities, s.forces, sim.inv_mass, 0.5 * dt)
        if strang:
            self._sweep(sim, 0.5 * dt, True)

    def to_dict(self):
        """Plain-data description."""
        return {**super().to_dict(), "splitting": self.splitting}


class Shardlow(_SweepThenVerlet):
    """Shardlow's S1 splitting: a sequential pairwise fluctuation/dissipation sweep, then Verlet.

    Step order (``splitting="lie"``, the default, Shardlow's S1)::

        fd_sweep(dt)     # each pair in turn: S1 closed-form step of its OU dynamics on v_ij
        v += dt/2 F^C/m ; q += dt v ; neighbours ; F^C = F^C(q) ; v += dt/2 F^C/m

    (The sweep comes first, as in LAMMPS ``fix shardlow``.) With ``splitting="strang"`` the
    sweep is split in two half steps around the Verlet step (``fd_sweep(dt/2)``, Verlet,
    ``fd_sweep(dt/2)`` with an independent noise stream): second order in dt for static
    averages, at the cost of a second sweep. The isolated-pair update keeps
    ``<u^2> = k_B T/mu`` exactly for any dt. T. Shardlow, SIAM J. Sci. Comput. 24, 1267
    (2003); the lecture's recommended scheme.

    Parameters
    ----------
    timestep : float
        [time]
    thermostat : DPDThermostat
    splitting : {"lie", "strang"}
    """

    name = "shardlow"
    scheme = SHARDLOW_S1


class PetersOU(_SweepThenVerlet):
    """Sequential sweep of exact pairwise Ornstein–Uhlenbeck steps, then Verlet.

    Step order as :class:`Shardlow`, with the pair update
    ``dp = -mu (1 - e^{-W}) u + sqrt(kT mu (1 - e^{-2W})) xi``, ``W = gamma chi^2 dt / mu``.
    E. A. J. F. Peters, Europhys. Lett. 66, 311 (2004).
    """

    name = "peters"
    scheme = EXACT_OU


class LangevinBAOAB(Integrator):
    """Langevin dynamics ``dp = -grad V dt - gamma p/m dt + sqrt(2 gamma kT) dW``, BAOAB splitting.

    Step order::

        B: v += dt/2 F/m ; A: q += dt/2 v ; O: v <- e^{-gamma dt/m} v + noise ;
        A: q += dt/2 v ; neighbours ; F = F^C(q) ; B: v += dt/2 F/m

    Not Galilean invariant and does not conserve momentum (the kinetic temperature counts
    3N degrees of freedom). B. Leimkuhler and C. Matthews, Appl. Math. Res. Express (2013).

    Parameters
    ----------
    timestep : float
        [time]
    kT : float
        Temperature [energy].
    gamma : float or dict
        Friction [mass/time], one value or one per type name.
    noise : {"gaussian", "uniform"}
    """

    name = "langevin"
    stochastic = True
    conserves_momentum = False

    def __init__(self, timestep, kT=1.0, gamma=1.0, noise="gaussian"):
        super().__init__(timestep, None)
        self.stochastic = True
        self.kT = v.positive_real("LangevinBAOAB.kT", kT)
        if isinstance(gamma, dict):
            self.gamma = {str(k): v.nonnegative_real(f"LangevinBAOAB.gamma[{k!r}]", g)
                          for k, g in gamma.items()}
        else:
            self.gamma = v.nonnegative_real("LangevinBAOAB.gamma", gamma)
        self.noise = v.one_of("LangevinBAOAB.noise", noise, ("gaussian", "uniform"))
        self._gamma_rows = None  # ((list, build count, n), friction per row)

    def gamma_per_particle(self, state) -> np.ndarray:
        """Friction of every particle [mass/time]."""
        if isinstance(self.gamma, dict):
            unknown = set(self.gamma) - set(state.type_names)
            if unknown:
                raise InputError(f"LangevinBAOAB.gamma: unknown types {sorted(unknown)}; "
                                 f"known: {state.type_names}")
            missing = set(state.type_names) - set(self.gamma)
            if missing:
                raise InputError(f"LangevinBAOAB.gamma: no friction for types {sorted(missing)}")
            per_type = np.array([self.gamma[t] for t in state.type_names])
            return per_type[state.typeid]
        return np.full(state.n, self.gamma)

    def step(self, sim):
        """One step (see the class docstring for the order)."""
        s = sim.state
        dt = self.timestep
        kick_rows(s.velocities, s.forces, sim.inv_mass, 0.5 * dt)
        drift_rows(s.positions, s.velocities, 0.5 * dt)
        # per-type frictions follow the rows, which a neighbour-list rebuild may reorder
        key = (id(sim.nlist), sim.nlist.builds, s.n)
        if self._gamma_rows is None or self._gamma_rows[0] != key:
            self._gamma_rows = (key, self.gamma_per_particle(s))
        gamma = self._gamma_rows[1]
        ou_velocities(s.velocities, sim.inv_mass, s.tags, gamma, self.kT, dt, sim.seed, sim.step,
                      self.noise == "gaussian")
        drift_rows(s.positions, s.velocities, 0.5 * dt)
        sim.update_neighbors()
        s = sim.state
        sim.compute_forces(s.velocities, with_thermostat=False)
        kick_rows(s.velocities, s.forces, sim.inv_mass, 0.5 * dt)

    def to_dict(self):
        """Plain-data description."""
        return {"integrator": self.name, "timestep": self.timestep, "kT": self.kT,
                "gamma": self.gamma, "noise": self.noise}

