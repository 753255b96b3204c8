"""DPDE side of the calibration of ``sigma`` and ``kappa`` from relaxation times.

Lecture by G. Stoltz, "Parametrization of DPDE": once the conservative forces (e.g. by force
matching) and the internal state law (e.g. from the normal modes of a molecule) of the
mesoparticles are known, the two remaining DPDE parameters are fixed by non-equilibrium
*relaxation* experiments done both with the fine-grained (molecular) reference and with
DPDE, and compared through their relaxation times (:mod:`.relaxation`):

* ``sigma`` [force time^(1/2)], the magnitude of the pair fluctuations. The reference and
  DPDE are started with the external (centre-of-mass) degrees of freedom at ``T_ext`` and
  the internal ones at ``T_int``; ``T_ext(t) - T_int(t)`` relaxes to zero, and ``sigma`` is
  chosen so that DPDE does it on the reference's time scale (:func:`dpde_two_temperature`).
  The DPDE friction is ``gamma_ij = sigma^2 beta_ij / 2`` with
  ``beta_ij = (1/T_i + 1/T_j)/2`` (J. Bonet Avalos and A. D. Mackie, Europhys. Lett. 40, 141
  (1997); P. Español, Europhys. Lett. 40, 631 (1997)), so the rate of the energy exchange
  scales like ``sigma^2 / (2 T)`` and ``tau(sigma) ~ a sigma^b`` with ``b`` near ``-2``.
* ``kappa`` [energy^2/time], the heat conduction between internal energies. The internal
  energies are started at ``T + dT/2`` in one half of the box and ``T - dT/2`` in the other,
  and the difference of the internal temperatures between the halves relaxes
  (:func:`dpde_two_halves`). Without conduction it still relaxes (particles diffuse and the
  mechanical part of DPDE exchanges energy through the velocities); relaxation rates add, so
  ``1/tau(kappa) = 1/tau_0 + c kappa``.

:func:`calibrate` solves ``tau(p) = target_tau`` for one parameter from a few runs (not a
grid search) and propagates the errors.

The internal temperature that is compared with the reference's (energy-based) one is the
*equilibrium* temperature of the mean internal energy, :func:`equilibrium_temperature`: the
``T`` at which the canonical mean ``<eps>_T`` of one particle's internal energy, with the
marginal law ``p(eps) ∝ exp(s(eps) - eps/T)`` (k_B = 1), equals the measured mean. For the
ideal law ``s = C ln eps`` it is ``mean eps / (C + 1)``.

Units: the simulation's (reduced in the examples): temperatures are energies (k_B = 1),
times [time], ``density`` [1/length^3].
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from ... import validation as v
from ...dynamics.dpde import DPDEMetropolis, DPDEShardlow
from ...dynamics.integrators import LangevinBAOAB
from ...errors import InputError
from ...forces.dpde_thermostat import DPDEThermostat
from ...forces.pair import PairForce
from ...simulation import Simulation
from ...state.box import Box
from ...state.builders import random_state, set_internal_temperature
from ...statelaws import StateLaw, StateLaws
from ...statelaws.canonical import canonical_mean_energy, equilibrium_temperature  # noqa: F401
from ...parametrize.relaxation import RelaxationCurve, RelaxationFit, fit_relaxation
from . import distributed as dist

#: DPDE integrators a MesoModel may name
INTEGRATORS = {"dpde_metropolis": DPDEMetropolis, "dpde_shardlow": DPDEShardlow}
#: friction of the position equilibration: m / (EQUILIBRATE_RELAXATION_STEPS dt), as the
#: ``system.fill.equilibrate_steps`` of the input files
EQUILIBRATE_RELAXATION_STEPS = 25
#: default number of Langevin steps that equilibrate the random positions
EQUILIBRATE_STEPS = 300
#: seed streams
_SEED_POSITIONS, _SEED_LANGEVIN, _SEED_INTERNAL, _SEED_DPDE, _SEED_INTERNAL_2 = range(5)


def _derived_seed(seed: int, *stream: int) -> int:
    """A seed in ``[0, 2**32)`` for the draws ``stream`` of a run seeded with ``seed``."""
    ss = np.random.SeedSequence([int(seed), *[int(s) for s in stream]])
    return int(ss.generate_state(1, np.uint32)[0])


# ---------------------------------------------------------------------------------- model
@dataclass
class MesoModel:
    """A one-type DPDE system: conservative forces, state law and simulation settings.

    Attributes
    ----------
    forces : list of PairForce
        Conservative pair forces, with their parameters set for the pair
        ``(type_name, type_name)`` (e.g. :class:`~dissipy.forces.TabulatedPair` from force
        matching, or :class:`~dissipy.forces.SoftRepulsion`).
    law : StateLaw
        Internal state law of the mesoparticles (``IdealLaw``, ``BoseEinsteinLaw``, ...).
    mass : float
        Mesoparticle mass [mass].
    density : float
        Number density [1/length^3].
    n_particles : int
        Number of mesoparticles.
    r_cut : float
        Cut-off of the DPDE thermostat (friction, noise, conduction) [length].
    timestep : float
        [time]
    integrator : {"dpde_metropolis", "dpde_shardlow"}
        :class:`~dissipy.dynamics.DPDEMetropolis` (default) or
        :class:`~dissipy.dynamics.DPDEShardlow`.
    box_aspect : (float, float, float)
        Ratios ``Lx : Ly : Lz`` of the periodic box (its volume is ``n_particles / density``);
        use a long ``x`` for :func:`dpde_two_halves`.
    type_name : str
        Name of the particle type.
    skin : float
        Verlet-list skin [length].
    """

    forces: list
    law: StateLaw
    mass: float = 1.0
    density: float = 3.0
    n_particles: int = 500
    r_cut: float = 1.0
    timestep: float = 0.04
    integrator: str = "dpde_metropolis"
    box_aspect: tuple = (1.0, 1.0, 1.0)
    type_name: str = "M"
    skin: float = 0.4

    def __post_init__(self):
        self.forces = list(self.forces)
        for k, f in enumerate(self.forces):
            if not isinstance(f, PairForce):
                raise InputError(f"MesoModel.forces[{k}]: expected a dissipy pair force, got "
                                 f"{type(f).__name__}")
        if not isinstance(self.law, StateLaw):
            raise InputError(f"MesoModel.law: expected a dissipy StateLaw, got "
                             f"{type(self.law).__name__}")
        self.mass = v.positive_real("MesoModel.mass", self.mass)
        self.density = v.positive_real("MesoModel.density", self.density)
        self.n_particles = v.integer("MesoModel.n_particles", self.n_particles, minimum=2)
        self.r_cut = v.positive_real("MesoModel.r_cut", self.r_cut)
        self.timestep = v.positive_real("MesoModel.timestep", self.timestep)
        self.integrator = v.one_of("MesoModel.integrator", self.integrator, INTEGRATORS)
        aspect = tuple(self.box_aspect)
        if len(aspect) != 3:
            raise InputError(f"MesoModel.box_aspect = {self.box_aspect!r}: expected three ratios")
        self.box_aspect = tuple(v.positive_real(f"MesoModel.box_aspect[{d}]", x)
                                for d, x in enumerate(aspect))
        self.type_name = str(self.type_name)
        self.skin = v.nonnegative_real("MesoModel.skin", self.skin)

    def box(self) -> Box:
        """The periodic box of volume ``n_particles / density`` with ``box_aspect``."""
        volume = self.n_particles / self.density
        scale = (volume / float(np.prod(self.box_aspect))) ** (1.0 / 3.0)
        return Box(tuple(scale * a for a in self.box_aspect))

    def laws(self) -> StateLaws:
        """``StateLaws({type_name: law})``."""
        return StateLaws({self.type_name: self.law})

    def thermostat(self, sigma: float, kappa: float) -> DPDEThermostat:
        """The DPDE thermostat with ``sigma``, ``kappa`` and :attr:`r_cut`."""
        th = DPDEThermostat()
        th.params[(self.type_name, self.type_name)] = dict(sigma=sigma, kappa=kappa,
                                                           r_cut=self.r_cut)
        return th


# ------------------------------------------------------------------------------ running
def _kinetic_temperature(state) -> float:
    """``2 KE / (3N - 3)`` [energy] (DPDE conserves the total momentum)."""
    return 2.0 * state.kinetic_energy() / (3 * state.n - 3)


def _set_kinetic_temperature(state, temperature: float) -> None:
    """Remove the total momentum and rescale to ``2 KE / (3N - 3) = temperature`` exactly."""
    m = state.masses
    vel = state.velocities
    vel -= (m[:, None] * vel).sum(axis=0) / m.sum()
    ke = state.kinetic_energy()
    if not ke > 0:
        raise InputError("cannot rescale the velocities: the kinetic energy is zero")
    vel *= math.sqrt(temperature / _kinetic_temperature(state))


def whole_state(sim):
    """The whole state of ``sim`` on every rank, rows in single-process order: ``sim.state``
    on one process; distributed, the owned rows gathered on rank 0 and broadcast."""
    if sim.domain is None:
        return sim.state
    got = sim.domain.gather(sim)
    return sim.domain.comm.bcast(None if got is None else got[0])


def _domain(comm):
    """A :class:`~dissipy.parallel.Domain` of ``comm``, or None (one process)."""
    if comm is None:
        return None
    from ...parallel import Domain  # lazy: MPI runs only

    return Domain(comm)


def decomposes(model: MesoModel, comm) -> tuple:
    """``(True, "")`` when the DPDE runs of ``model`` can be cut over the ranks of ``comm``
    (enough cells of the list radius along every axis), else ``(False, why)``: the test
    builds the equilibration's and the DPDE run's simulations with a domain, on a random
    state, and runs nothing."""
    def build(domain):
        box = model.box()
        state = random_state(box, n=model.n_particles, types=[model.type_name],
                             masses=model.mass, temperature=1.0, seed=0)
        integ = LangevinBAOAB(model.timestep, kT=1.0, gamma=1.0)
        Simulation(state, box, forces=model.forces, integrator=integ, seed=0,
                   skin=model.skin, domain=domain)
        th = model.thermostat(1.0, 0.0)
        integ = INTEGRATORS[model.integrator](model.timestep, th, model.laws())
        set_internal_temperature(state, model.laws(), 1.0, seed=0)
        Simulation(state, box, forces=model.forces, integrator=integ, seed=0,
                   skin=model.skin, domain=type(domain)(domain.comm))

    return dist.decomposes(comm, build)


def equilibrated_state(model: MesoModel, temperature: float, seed: int,
                       equilibrate_steps: int = EQUILIBRATE_STEPS, comm=None):
    """Random positions at ``model.density``, relaxed by Langevin dynamics at ``temperature``.

    ``random_state`` (uniform positions, Maxwell-Boltzmann velocities at ``temperature``),
    then ``equilibrate_steps`` steps of :class:`~dissipy.dynamics.LangevinBAOAB` at
    ``k_B T = temperature`` with the model's forces and timestep and friction
    ``m / (25 dt)`` (velocities relax in 25 steps); finally the total momentum is removed
    and the velocities rescaled to the kinetic temperature ``temperature`` (3N - 3 degrees of
    freedom) exactly; forces and image counters are reset.

    ``comm``: the Langevin run is distributed over its ranks, and the whole state is
    returned on every rank (the bits of one process).

    Returns
    -------
    (Box, State)
    """
    temperature = v.positive_real("temperature", temperature)
    seed = v.seed("seed", seed)
    steps = v.integer("equilibrate_steps", equilibrate_steps, minimum=0)
    box = model.box()
    state = random_state(box, n=model.n_particles, types=[model.type_name],
                         masses=model.mass, temperature=temperature,
                         seed=_derived_seed(seed, _SEED_POSITIONS))
    if steps:
        dt = model.timestep
        integ = LangevinBAOAB(dt, kT=temperature,
                              gamma=model.mass / (EQUILIBRATE_RELAXATION_STEPS * dt))
        sim = Simulation(state, box, forces=model.forces, integrator=integ,
                         seed=_derived_seed(seed, _SEED_LANGEVIN), skin=model.skin,
                         domain=_domain(comm))
        sim.run(steps)
        state = whole_state(sim)
    state.forces[:] = 0.0
    state.image[:] = 0
    _set_kinetic_temperature(state, temperature)
    return box, state


def _dpde_simulation(model, state, box, sigma, kappa, seed, comm=None):
    th = model.thermostat(sigma, kappa)
    integ = INTEGRATORS[model.integrator](model.timestep, th, model.laws())
    return Simulation(state, box, forces=model.forces, integrator=integ,
                      seed=_derived_seed(seed, _SEED_DPDE), skin=model.skin,
                      domain=_domain(comm))


class _Whole:
    """What a record reads of a distributed simulation: the whole state (gathered on rank
    0), the potential energy of one process and the time."""

    def __init__(self, sim, state, energy):
        self.state, self.potential_energy, self.time = state, energy, sim.time


def _observe(sim, record):
    """``record(sim)``; distributed, computed on rank 0 from the gathered whole state (the
    single-process rows) and broadcast, so that every rank has the values of one process."""
    if sim.domain is None:
        return record(sim)
    energy = sim.domain.evaluation_totals(sim)[0]  # collective, the sum of one process
    got = sim.domain.gather(sim)
    return dist.root(sim.domain.comm, lambda: record(_Whole(sim, got[0], energy)))


def _sample(sim, steps, sample_every, record):
    steps = v.integer("steps", steps, minimum=1)
    every = v.integer("sample_every", sample_every, minimum=1)
    rows = [_observe(sim, record)]
    for _ in range(steps // every):
        sim.run(every)
        rows.append(_observe(sim, record))
    keys = rows[0].keys()
    return {k: np.array([r[k] for r in rows], dtype=float) for k in keys}


def _mechanics(sim):
    s = sim.state
    ke = s.kinetic_energy()
    e_int = float(s.internal_energy.sum())
    return {"time": sim.time, "T_ext": 2.0 * ke / (3 * s.n - 3),
            "E_total": float(sim.potential_energy) + ke + e_int, "E_int": e_int}


def dpde_two_temperature(model: MesoModel, sigma: float, kappa: float, T_ext: float,
                         T_int: float, steps: int, sample_every: int, seed: int,
                         equilibrate_steps: int = EQUILIBRATE_STEPS,
                         comm=None) -> RelaxationCurve:
    """Relaxation of ``T_ext - T_int`` in DPDE from a two-temperature start.

    Protocol (lecture: "initialise internal and external degrees of freedom at different
    temperatures"):

    1. positions: :func:`equilibrated_state` at ``T_int`` (Langevin, ``equilibrate_steps``),
       so that the configuration is equilibrated as the reference's is;
    2. velocities: total momentum removed, rescaled to the kinetic temperature ``T_ext``
       exactly (``2 KE / (3N - 3) = T_ext``);
    3. internal energies: independent canonical draws at ``T_int``
       (:func:`~dissipy.set_internal_temperature` with a seed);
    4. DPDE (``model.integrator``) with ``sigma``, ``kappa`` and ``model.r_cut``, for
       ``steps`` steps, sampled every ``sample_every`` steps (and at ``t = 0``).

    Recorded: ``T_ext = 2 KE / (3N - 3)``, ``T_int = equilibrium_temperature(law, mean eps)``
    (:func:`equilibrium_temperature`), ``difference = T_ext - T_int``, and the total energy
    ``E_total = E_pot + KE + sum eps`` (constant up to the Verlet error) and ``E_int``.

    Notes for fitting: the velocities rescaled on a configuration equilibrated at ``T_int``
    start a fast exchange between kinetic and potential energy (a few tenths of a time unit
    for the soft fluid), so fit from a ``t_min`` past it; and run long enough that the
    default window (3 tau) of every run that is compared fits in the curve
    (``RelaxationFit.truncated``). The curve is not exactly exponential (the friction
    follows the internal temperatures, and at finite ``dt`` the Verlet bias of the kinetic
    temperature leaves a small offset), so ``tau`` depends somewhat on the window.

    Parameters
    ----------
    model : MesoModel
    sigma : float
        [force time^(1/2)]
    kappa : float
        [energy^2/time]
    T_ext, T_int : float
        Start temperatures [energy].
    steps, sample_every : int
        Number of DPDE steps (rounded down to a multiple of ``sample_every``) and sampling
        interval.
    seed : int
        Seeds every draw of the run (positions, Langevin noise, internal energies, DPDE).
    equilibrate_steps : int
    comm : dissipy.parallel.comm.Comm, optional
        Run the equilibration and the DPDE run distributed over the ranks of ``comm``
        (every rank calls this function); the curve is that of one process, bit for bit,
        on every rank. The box must be cut-able (:func:`decomposes`).

    Returns
    -------
    RelaxationCurve
        ``series``: ``T_ext``, ``T_int``, ``E_total``, ``E_int``.
    """
    seed = v.seed("seed", seed)
    T_ext = v.positive_real("T_ext", T_ext)
    T_int = v.positive_real("T_int", T_int)
    box, state = equilibrated_state(model, T_int, seed, equilibrate_steps, comm)
    _set_kinetic_temperature(state, T_ext)
    set_internal_temperature(state, model.laws(), T_int, seed=_derived_seed(seed, _SEED_INTERNAL))
    sim = _dpde_simulation(model, state, box, sigma, kappa, seed, comm)
    law = model.law

    def record(sim):
        out = _mechanics(sim)
        out["T_int"] = equilibrium_temperature(law, float(sim.state.internal_energy.mean()))
        return out

    data = _sample(sim, steps, sample_every, record)
    time = data.pop("time")
    diff = data["T_ext"] - data["T_int"]
    return RelaxationCurve(time, diff, data,
                           label=f"DPDE two-temperature: sigma={sigma:g}, kappa={kappa:g}, "
                                 f"T_ext={T_ext:g}, T_int={T_int:g}, N={model.n_particles}, "
                                 f"seed={seed}")


def dpde_two_halves(model: MesoModel, sigma: float, kappa: float, T: float, dT: float,
                    steps: int, sample_every: int, seed: int,
                    equilibrate_steps: int = EQUILIBRATE_STEPS,
                    comm=None) -> RelaxationCurve:
    """Relaxation of the internal-temperature difference between the two halves of the box.

    Protocol: :func:`equilibrated_state` at ``T`` (velocities at kinetic temperature ``T``
    exactly); internal energies drawn canonically at ``T + dT/2`` for the particles with
    ``x < Lx/2`` and at ``T - dT/2`` for the others (positions at the start, wrapped into
    the box); then DPDE with ``sigma``, ``kappa``.

    Recorded every ``sample_every`` steps: ``difference = T_left - T_right``, where
    ``T_left`` is the equilibrium temperature (:func:`equilibrium_temperature`) of the mean
    internal energy of the particles *currently* in the left half (``x < Lx/2``) and
    ``T_right`` that of the others. It is a spatial profile, the measure the reference makes
    with molecular centres of mass; with periodic boundaries there are two interfaces, and
    the difference relaxes by conduction (``kappa``), by the mechanical exchange through the
    velocities and by the diffusion of the particles. Use a box long in ``x``
    (``model.box_aspect``) so that the slowest mode dominates.

    Parameters
    ----------
    model : MesoModel
    sigma, kappa : float
    T, dT : float
        Mean temperature and initial difference [energy] (``dT < 2 T``).
    steps, sample_every, seed, equilibrate_steps, comm
        As :func:`dpde_two_temperature`.

    Returns
    -------
    RelaxationCurve
        ``series``: ``T_left``, ``T_right``, ``n_left``, ``T_ext``, ``E_total``, ``E_int``.
    """
    seed = v.seed("seed", seed)
    T = v.positive_real("T", T)
    dT = v.real("dT", dT)
    if not abs(dT) < 2.0 * T:
        raise InputError(f"dpde_two_halves: |dT| = {abs(dT)} must be below 2 T = {2 * T}")
    box, state = equilibrated_state(model, T, seed, equilibrate_steps, comm)
    laws = model.laws()
    lo_x, lx = box.lo[0], box.lengths[0]

    def left_mask(s):
        return np.mod(s.positions[:, 0] - lo_x, lx) < 0.5 * lx

    left = left_mask(state)
    hot = set_internal_temperature(state, laws, T + 0.5 * dT,
                                   seed=_derived_seed(seed, _SEED_INTERNAL)).copy()
    cold = set_internal_temperature(state, laws, T - 0.5 * dT,
                                    seed=_derived_seed(seed, _SEED_INTERNAL_2)).copy()
    state.internal_energy = np.where(left, hot, cold)
    sim = _dpde_simulation(model, state, box, sigma, kappa, seed, comm)
    law = model.law

    def record(sim):
        out = _mechanics(sim)
        s = sim.state
        mask = left_mask(s)
        eps = s.internal_energy
        out["n_left"] = int(mask.sum())
        out["T_left"] = (equilibrium_temperature(law, float(eps[mask].mean()))
                         if mask.any() else math.nan)
        out["T_right"] = (equilibrium_temperature(law, float(eps[~mask].mean()))
                          if (~mask).any() else math.nan)
        return out

    data = _sample(sim, steps, sample_every, record)
    time = data.pop("time")
    diff = data["T_left"] - data["T_right"]
    return RelaxationCurve(time, diff, data,
                           label=f"DPDE two halves: sigma={sigma:g}, kappa={kappa:g}, T={T:g}, "
                                 f"dT={dT:g}, N={model.n_particles}, seed={seed}")


class RelaxationRunner:
    """``run(p) -> RelaxationFit`` for :func:`calibrate`: replicas of a DPDE experiment.

    Each call runs ``replicas`` independent experiments with parameter ``p`` (fresh seeds
    derived from ``seed``, the call number and the replica number, so that no two runs share
    noise) and fits them together (:func:`~.relaxation.fit_relaxation`; errors from the
    spread between replicas when ``replicas >= 2``).

    Parameters
    ----------
    experiment : callable
        ``experiment(p, seed) -> RelaxationCurve``.
    seed : int
    replicas : int
    t_max, t_min : float, optional
        Fit window (see :func:`~.relaxation.fit_relaxation`).

    Attributes
    ----------
    history : list of (float, RelaxationFit, list of RelaxationCurve)
        Every call, in order.
    """

    def __init__(self, experiment: Callable, seed: int, replicas: int = 4, t_max=None,
                 t_min: float = 0.0):
        self.experiment = experiment
        self.seed = v.seed("seed", seed)
        self.replicas = v.integer("replicas", replicas, minimum=1)
        self.t_max = t_max
        self.t_min = t_min
        self.history = []

    def __call__(self, p: float) -> RelaxationFit:
        call = len(self.history)
        curves = [self.experiment(p, _derived_seed(self.seed, 100 + call, r))
                  for r in range(self.replicas)]
        fit = fit_relaxation(curves, t_max=self.t_max, t_min=self.t_min)
        self.history.append((float(p), fit, curves))
        return fit


def sigma_runner(model: MesoModel, T_ext: float, T_int: float, steps: int, sample_every: int,
                 seed: int, replicas: int = 4, kappa: float = 0.0, t_max=None,
                 t_min: float = 0.0, equilibrate_steps: int = EQUILIBRATE_STEPS
                 ) -> RelaxationRunner:
    """:class:`RelaxationRunner` of :func:`dpde_two_temperature` as a function of ``sigma``."""
    def experiment(sigma, s):
        return dpde_two_temperature(model, sigma, kappa, T_ext, T_int, steps, sample_every, s,
                                    equilibrate_steps)
    return RelaxationRunner(experiment, seed, replicas, t_max, t_min)


def kappa_runner(model: MesoModel, sigma: float, T: float, dT: float, steps: int,
                 sample_every: int, seed: int, replicas: int = 4, t_max=None,
                 t_min: float = 0.0, equilibrate_steps: int = EQUILIBRATE_STEPS
                 ) -> RelaxationRunner:
    """:class:`RelaxationRunner` of :func:`dpde_two_halves` as a function of ``kappa``."""
    def experiment(kappa, s):
        return dpde_two_halves(model, sigma, kappa, T, dT, steps, sample_every, s,
                               equilibrate_steps)
    return RelaxationRunner(experiment, seed, replicas, t_max, t_min)


# ---------------------------------------------------------------------------- calibration
@dataclass
class Calibration:
    """Result of :func:`calibrate`.

    Attributes
    ----------
    kind : {"sigma", "kappa"}
    value : float
        Calibrated parameter (0.0 when not determined).
    error : float
        Its standard error (NaN when not determined).
    determined : bool
    reason : str
        Why the parameter is not determined ("" otherwise).
    points : list of (float, float, float)
        ``(p, tau, tau_error)`` of every run, in order.
    parameters : dict
        Model fitted to the points: ``sigma``: ``log_a``, ``b`` (``tau = exp(log_a) p^b``),
        ``kappa``: ``rate0``, ``c`` (``1/tau = rate0 + c p``); ``covariance`` of the two,
        ``chi2``, ``dof``.
    target_tau, target_error : float
        The reference's relaxation time and its error [time].
    upper_bound : float or None
        ``kappa`` only, not determined: the largest ``kappa`` compatible with the target at
        the resolution threshold (None if it could not be estimated).
    fits : list
        What ``run`` returned, in order.
    warnings : list of str
        Doubts about the runs, e.g. fits whose window was cut by the end of the curve
        (``RelaxationFit.truncated``: run longer, so that every run is fitted over the same
        window relative to its ``tau``).
    """

    kind: str
    value: float
    error: float
    determined: bool
    reason: str
    points: list
    parameters: dict
    target_tau: float
    target_error: float
    upper_bound: float | None = None
    fits: list = field(default_factory=list, repr=False)
    warnings: list = field(default_factory=list)

    def curve(self, p):
        """Fitted ``tau(p)`` [time] (for plotting against :attr:`points`)."""
        p = np.asarray(p, dtype=float)
        if self.kind == "sigma":
            return np.exp(self.parameters["log_a"]) * p ** self.parameters["b"]
        with np.errstate(divide="ignore"):
            return 1.0 / (self.parameters["rate0"] + self.parameters["c"] * p)


def _tau_of(result):
    if isinstance(result, RelaxationFit) or hasattr(result, "tau"):
        tau, err = float(result.tau), float(result.tau_error)
    else:
        tau, err = (float(x) for x in result)
    if not (np.isfinite(tau) and tau > 0 and np.isfinite(err) and err >= 0):
        raise InputError(f"calibrate: run returned tau = {tau!r} +- {err!r}; expected a "
                         "positive tau and a finite error")
    return tau, err


def _weights(err):
    """``1/err^2``, with zero errors floored (all zero: equal weights)."""
    err = np.asarray(err, dtype=float)
    floor = 1e-9 * (float(err.max()) if err.max() > 0 else 1.0)
    return 1.0 / np.maximum(err, floor) ** 2


def _weighted_line(x, y, err):
    """Weighted least squares ``y = c0 + c1 x``: ``(coef, cov, chi2, dof)``.

    ``cov = (X^T W X)^{-1}`` (errors taken as known), scaled by ``chi2/dof`` when that is
    above 1 and ``dof >= 2`` (a conservative guard against underestimated errors).
    """
    x, y, err = (np.asarray(a, dtype=float) for a in (x, y, err))
    w = _weights(err)
    X = np.stack([np.ones_like(x), x], axis=1)
    A = X.T @ (X * w[:, None])
    cov = np.linalg.inv(A)
    coef = cov @ (X.T @ (w * y))
    chi2 = float(np.sum(w * (y - X @ coef) ** 2))
    dof = x.size - 2
    if dof >= 2 and chi2 > dof:
        cov = cov * (chi2 / dof)
    return coef, cov, chi2, dof


def calibrate(target_tau: float, target_error: float, run: Callable, guess: float,
              kind: str = "sigma", max_runs: int = 5, rel_tol: float = 0.05,
              bracket: float = 0.15, resolve_n_se: float = 2.0) -> Calibration:
    """Calibrate one DPDE parameter ``p`` so that the relaxation time is ``target_tau``.

    Parameters
    ----------
    target_tau, target_error : float
        Relaxation time of the reference and its standard error [time].
    run : callable
        ``run(p)`` -> :class:`~.relaxation.RelaxationFit` (or ``(tau, tau_error)``): a DPDE
        relaxation experiment at parameter value ``p`` (e.g. :func:`sigma_runner`,
        :func:`kappa_runner`). Its errors should be honest (replicas).
    guess : float
        Starting value of ``p`` (> 0).
    kind : {"sigma", "kappa"}
    max_runs : int
        At most this many calls of ``run``.
    rel_tol : float
        Extra runs are made while the solution lies outside the range of the values run so
        far by more than this relative margin (it was extrapolated).
    bracket : float
        ``sigma``: relative offsets of the two bracketing runs (``1 -+ bracket``).
    resolve_n_se : float
        ``kappa``: the parameter is determined only if ``1/target_tau - 1/tau(0)`` exceeds
        this many combined standard errors.

    Returns
    -------
    Calibration

    Notes
    -----
    ``kind="sigma"``. The DPDE friction is ``gamma = sigma^2 beta / 2`` (Bonet Avalos &
    Mackie 1997; Español 1997), so the energy exchange rate between the external and internal
    degrees of freedom scales like ``sigma^2``. Model: ``tau(sigma) = a sigma^b`` with ``a``
    and ``b`` free (``b`` near -2; it differs because of the velocity correlations the
    friction creates and of the time step). Steps:

    1. run at ``guess``: ``tau_0``;
    2. rescale with ``b = -2``: ``sigma_1 = guess sqrt(tau_0 / target_tau)``;
    3. run at ``(1 - bracket) sigma_1`` and ``(1 + bracket) sigma_1``;
    4. fit ``ln tau = ln a + b ln sigma`` by weighted least squares over all runs (weights
       ``(tau / tau_error)^2``), solve ``sigma* = (target_tau / a)^(1/b)``;
    5. while ``sigma*`` lies outside the range run so far (by more than ``rel_tol``) and
       ``max_runs`` allows, run at ``sigma*`` and refit.

    Error (delta method, with ``x = ln sigma - xbar``, ``ln tau = alpha + b x``,
    ``x* = (ln target_tau - alpha)/b``)::

        Var(ln sigma*) = [ (target_error/target_tau)^2 + Var(alpha) + x*^2 Var(b)
                           + 2 x* Cov(alpha, b) ] / b^2,      error = sigma* sqrt(Var).

    The covariance of a line fit is ``(X^T W X)^{-1}`` with the run errors taken as known
    (they come from replicas), scaled by ``chi2/dof`` when that exceeds 1 and ``dof >= 2``;
    with a single run (``max_runs=1``) ``b = -2`` is fixed and its uncertainty ignored.
    The errors are honest only if the runs' are: with three runs the slope ``b`` is fitted
    with one degree of freedom, so its error cannot be checked against the scatter.

    ``kind="kappa"``. Relaxation rates add: ``1/tau(kappa) = 1/tau_0 + c kappa``,
    ``kappa >= 0``. Steps: run at ``kappa = 0``; if ``Delta = 1/target_tau - 1/tau_0`` is
    not larger than ``resolve_n_se`` combined standard errors ``se`` (errors of the rates
    ``tau_error / tau^2``), the reference relaxes no faster than DPDE without conduction and
    ``kappa`` is not resolved: ``determined=False``, ``value=0.0``, and (one more run at
    ``guess`` gives ``c``) ``upper_bound = max(Delta + resolve_n_se se, 0) / c``. Otherwise:
    run at ``guess``, solve the line through the two points, run at the solution, fit the
    line by weighted least squares over all runs, ``kappa* = (1/target_tau - rate0)/c``,
    with ``Var(kappa*) = [Var(1/target_tau) + Var(rate0) + kappa*^2 Var(c)
    + 2 kappa* Cov(rate0, c)] / c^2``; extra runs as for ``sigma``.

    References: G. Stoltz, lecture "Parametrization of DPDE"; J. Bonet Avalos and A. D.
    Mackie, Europhys. Lett. 40, 141 (1997); P. Español, Europhys. Lett. 40, 631 (1997).
    """
    target_tau = v.positive_real("target_tau", target_tau)
    target_error = v.nonnegative_real("target_error", target_error)
    guess = v.positive_real("guess", guess)
    kind = v.one_of("kind", kind, ("sigma", "kappa"))
    max_runs = v.integer("max_runs", max_runs, minimum=1)
    rel_tol = v.nonnegative_real("rel_tol", rel_tol)
    bracket = v.positive_real("bracket", bracket)
    if not bracket < 1.0:
        raise InputError(f"bracket = {bracket}: must be < 1")
    points, fits, notes = [], [], []

    def do(p):
        result = run(float(p))
        fits.append(result)
        tau, err = _tau_of(result)
        points.append((float(p), tau, err))
        if getattr(result, "truncated", False):
            notes.append(f"the run at {kind} = {p:.4g} (tau = {tau:.4g}) ended before its "
                         "relaxation had decayed to 5 %: its fit window is shorter relative "
                         "to tau than the others'; run longer")
        return tau, err

    common = dict(target_tau=target_tau, target_error=target_error, fits=fits,
                  warnings=notes)
    if kind == "sigma":
        return _calibrate_sigma(do, points, guess, max_runs, rel_tol, bracket, common)
    return _calibrate_kappa(do, points, guess, max_runs, rel_tol, resolve_n_se, common)


def _outside(p, values, rel_tol):
    return p < min(values) * (1.0 - rel_tol) or p > max(values) * (1.0 + rel_tol)


def _calibrate_sigma(do, points, guess, max_runs, rel_tol, bracket, common):
    target, t_err = common["target_tau"], common["target_error"]
    tau0, _ = do(guess)
    s1 = guess * math.sqrt(tau0 / target)
    if max_runs >= 3:
        do((1.0 - bracket) * s1)
        do((1.0 + bracket) * s1)
    elif max_runs == 2:
        do(s1)

    def solve():
        p = np.array([q[0] for q in points])
        tau = np.array([q[1] for q in points])
        err = np.array([q[2] for q in points])
        x = np.log(p)
        y = np.log(tau)
        ey = err / tau
        if np.unique(p).size >= 2:
            xbar = float(np.average(x, weights=_weights(ey)))
            coef, cov, chi2, dof = _weighted_line(x - xbar, y, ey)
            alpha, b = float(coef[0]), float(coef[1])
        else:   # one value of sigma: b = -2 fixed
            b = -2.0
            w = _weights(ey)
            xbar = float(np.average(x, weights=w))
            alpha = float(np.average(y + 2.0 * (x - xbar), weights=w))
            cov = np.array([[1.0 / w.sum(), 0.0], [0.0, 0.0]])
            chi2, dof = float(np.sum(w * (y + 2.0 * (x - xbar) - alpha) ** 2)), len(points) - 1
        if not b < 0:
            return None, dict(log_a=alpha - b * xbar, b=b, covariance=cov, chi2=chi2, dof=dof,
                              x_mean=xbar)
        xs = (math.log(target) - alpha) / b
        var = ((t_err / target) ** 2 + cov[0, 0] + xs ** 2 * cov[1, 1]
               + 2.0 * xs * cov[0, 1]) / b ** 2
        sigma = math.exp(xbar + xs)
        # covariance of (log a, b): log a = alpha - b xbar
        jac = np.array([[1.0, -xbar], [0.0, 1.0]])
        params = dict(log_a=alpha - b * xbar, b=b, covariance=jac @ cov @ jac.T, chi2=chi2,
                      dof=dof, x_mean=xbar)
        return (sigma, sigma * math.sqrt(max(var, 0.0))), params

    sol, params = solve()
    while (sol is not None and len(points) < max_runs
           and _outside(sol[0], [q[0] for q in points], rel_tol)):
        do(sol[0])
        sol, params = solve()
    if sol is None:
        return Calibration("sigma", 0.0, math.nan, False,
                           f"the fitted tau(sigma) = a sigma^b does not decrease with sigma "
                           f"(b = {params['b']:.3g}); the runs {points} cannot be inverted",
                           list(points), params, **common)
    return Calibration("sigma", sol[0], sol[1], True, "", list(points), params, **common)


def _calibrate_kappa(do, points, guess, max_runs, rel_tol, n_se, common):
    target, t_err = common["target_tau"], common["target_error"]
    r_t, e_rt = 1.0 / target, t_err / target ** 2
    tau0, e0 = do(0.0)
    r0, e_r0 = 1.0 / tau0, e0 / tau0 ** 2
    delta = r_t - r0
    se = math.hypot(e_rt, e_r0)

    def fit():
        p = np.array([q[0] for q in points])
        rate = np.array([1.0 / q[1] for q in points])
        err = np.array([q[2] / q[1] ** 2 for q in points])
        coef, cov, chi2, dof = _weighted_line(p, rate, err)
        return float(coef[0]), float(coef[1]), cov, chi2, dof

    if not delta > n_se * se:
        params = dict(rate0=r0, c=math.nan, covariance=np.full((2, 2), math.nan),
                      chi2=math.nan, dof=0)
        upper = None
        if max_runs >= 2:
            do(guess)
            rate0, c, cov, chi2, dof = fit()
            params = dict(rate0=rate0, c=c, covariance=cov, chi2=chi2, dof=dof)
            if c > 0:
                upper = max(delta + n_se * se, 0.0) / c
        faster = ("the reference relaxes no faster than DPDE without conduction"
                  if delta <= 0 else "the reference relaxes only insignificantly faster than "
                  "DPDE without conduction")
        bound = ("" if upper is None else
                 f"; kappa < {upper:.3g} at {n_se:g} standard errors")
        reason = (f"1/target_tau - 1/tau(kappa=0) = {delta:.3g} +- {se:.3g} [1/time] is not "
                  f"larger than {n_se:g} combined standard errors: {faster}, so kappa cannot "
                  f"be resolved{bound}")
        return Calibration("kappa", 0.0, math.nan, False, reason, list(points), params,
                           upper_bound=upper, **common)

    if max_runs >= 2:
        do(guess)
    if len(points) == 1:   # no slope: nothing to solve with
        params = dict(rate0=r0, c=math.nan, covariance=np.full((2, 2), math.nan),
                      chi2=math.nan, dof=0)
        return Calibration("kappa", 0.0, math.nan, False,
                           "max_runs = 1: a run at kappa > 0 is needed to find the slope",
                           list(points), params, **common)

    def solve():
        rate0, c, cov, chi2, dof = fit()
        params = dict(rate0=rate0, c=c, covariance=cov, chi2=chi2, dof=dof)
        if not c > 0:
            return None, params
        k = max((r_t - rate0) / c, 0.0)
        var = (e_rt ** 2 + cov[0, 0] + k ** 2 * cov[1, 1] + 2.0 * k * cov[0, 1]) / c ** 2
        return (k, math.sqrt(max(var, 0.0))), params

    sol, params = solve()
    if sol is not None and len(points) < max_runs:
        do(sol[0] if sol[0] > 0 else guess)
        sol, params = solve()
    while (sol is not None and len(points) < max_runs
           and _outside(sol[0], [q[0] for q in points if q[0] > 0], rel_tol)):
        do(sol[0])
        sol, params = solve()
    if sol is None:
        return Calibration("kappa", 0.0, math.nan, False,
                           f"the relaxation rate does not increase with kappa (c = "
                           f"{params['c']:.3g}); the runs {points} cannot be inverted",
                           list(points), params, **common)
    return Calibration("kappa", sol[0], sol[1], True, "", list(points), params, **common)
