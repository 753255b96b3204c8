"""Hugoniostat: steady Hugoniot states of a small periodic cell, internal energies included.

A planar shock takes material from the state ``(e_0, P_0, v_0)`` ahead of the front to the
state ``(e, P, v)`` behind it (``e`` specific energy [energy/mass], ``v = 1/rho`` specific
volume [length^3/mass], ``P`` the normal stress ``P_xx`` along the shock axis). Mass,
momentum and energy conservation across a steady front (Rankine-Hugoniot) give::

    rho_0 U_s = rho (U_s - u_p)                    (mass)
    P - P_0   = rho_0 U_s u_p                      (momentum)
    e - e_0   = 1/2 (P + P_0) (v_0 - v)            (energy: the Hugoniot relation)

so that ``u_p = sqrt((P - P_0)(v_0 - v))`` and ``U_s = v_0 sqrt((P - P_0)/(v_0 - v))``. The
Hugoniot curve is the set of states ``(v, P, e)`` that satisfy the energy relation. Instead of
simulating a moving front (:class:`dissipy.shock.Piston`), a *Hugoniostat* finds one point of
the curve in a small periodic cell (Maillet et al. 2000; Ravelo et al. 2004; LAMMPS ``fix
nphug`` and ``fix msst`` do the same for atomistic models):

1. equilibrate a periodic sample at the reference state and measure ``e_0``, ``P_0 = <P_xx>``
   and ``v_0`` (:meth:`HugoniotReference.measure`);
2. compress it uniaxially and instantaneously along the shock axis to ``v = v_0 (1 - strain)``
   (:func:`compress`: affine rescaling of the positions and of the box edge along ``x``,
   velocities unchanged);
3. run it at fixed volume with the :class:`Hugoniostat`, which drives the energy to the
   Hugoniot energy ``E_H = M e_0 + 1/2 (P_xx + P_0)(V_0 - V)`` (``M`` the total mass,
   ``V = M v`` the cell volume, ``V_0 = M v_0``);
4. average once the control has converged (:func:`hugoniot_point` does steps 1-4).

Energy. ``E`` is the total energy in the centre-of-mass frame: the potential energy, the
kinetic energy ``sum_i m_i |v_i - V_cm|^2 / 2`` and, for DPD with energy conservation (DPDE,
the state has ``internal_energy`` and the integrator has state laws), the internal energies
``sum_i eps_i``. LAMMPS' Hugoniostats count only the mechanical energy; in a mesoscopic
model whose internal energies hold the heat of the coarse-grained degrees of freedom (the
reduced models of Stoltz 2006 and Maillet, Soulard, Stoltz 2007), the Hugoniot of the
material needs them. With them the heat capacity per particle of an ideal DPDE gas is
``3/2 + C + 1`` (internal law ``s = C ln eps``: ``<eps> = (C + 1) k_B T``; see the
Derivations page of the documentation, section "The invariant law, and the equilibrium law
of one internal energy"), not ``3/2``. The energy terms of the other modifiers are counted
too (the chemical energy still stored in a reacting material, :mod:`dissipy.reaction`), so
that releasing heat of reaction into the ``eps_i`` leaves ``E`` unchanged and the
Hugoniostat finds the Hugoniot of the reacting material.

Control law. At the end of every step (``dt`` the timestep, ``tau`` the relaxation time)::

    P_s  <- P_s + (P_xx - P_s) (1 - exp(-dt/tau_P))         # exponential smoothing of P_xx
    E_H   = M e_0 + 1/2 (P_s + P_0) (V_0 - V)
    dE    = (E_H - E) (1 - exp(-dt/tau))                    # = (E_H - E) dt/tau + O(dt^2)
    into = "internal":  eps_i <- eps_i (1 + dE / sum_j eps_j)        (every eps_i by one factor)
    into = "kinetic":   v_i   <- V_cm + lambda (v_i - V_cm),  lambda = sqrt(1 + dE/K_cm)

``P_xx = (sum_i m_i (v_ix - V_cm,x)^2 + W_xx) / V`` with ``W`` the conservative virial of
the last force evaluation (``sim.virial[0]``, the same as the thermo column ``P_xx`` when
the centre of mass is at rest). The internal-energy update is the rescaling of the DPDE
energy projection (:meth:`dissipy.dynamics.dpde._DPDEIntegrator.project`): for ideal laws it
multiplies every internal temperature by the same factor, and the DPDE fluctuation /
dissipation then shares the energy with the kinetic degrees of freedom. The velocity
rescaling keeps the total momentum exactly. Either way only the energy changes, never the
volume, and ``E_total + energy(sim)`` (:meth:`Hugoniostat.energy` is minus the energy added
so far) is conserved to the integrator's accuracy.

Stability and convergence (without noise). Near the fixed point ``P_xx`` responds to the
energy as ``dP_xx = (Gamma / V) dE`` (``Gamma`` the Grueneisen parameter), so the loop gain is
``g = Gamma (V_0 - V) / (2 V)``. With ``tau_P = 0`` the error decays at the rate
``(1 - g)/tau``; with ``tau_P = tau`` (the default) at ``(1 - sqrt(g))/tau``, without
oscillation. A Hugoniot state exists only for ``g < 1`` (the maximum compression; for an
ideal monatomic gas ``Gamma = 2/3`` and ``V/V_0 > 1/4``). Both are unbiased: in a stationary
state ``<dE> = 0`` gives ``<E> = M e_0 + 1/2 (<P_xx> + P_0)(V_0 - V)`` exactly, whatever the
smoothing, because the control is linear in ``P_xx``. The smoothing only filters the
pressure noise that the instantaneous control would feed into the energy (variance reduced by
about ``tau_c / tau_P`` for a pressure correlation time ``tau_c``). Choose ``tau`` longer
than the time the integrator needs to share the injected energy among the degrees of freedom
(for DPDE, the internal/kinetic exchange time) and than ``tau_c``; ``tau < dt`` is stable too
(the exponential factor is below 1) but does not average anything.

Integrator energy drift. The control also absorbs any energy the integrator itself makes or
loses: a drift rate ``D`` [energy/time] (velocity Verlet with the soft potential heats
slowly) leaves the steady offset ``<E - E_H> = D tau``. Use the DPDE energy projection
(``projection=True``, exact energy conservation) or a timestep small enough that ``D tau``
is below the statistical error; the thermo column ``<name>_energy_error`` shows the offset.

Dynamics. The Hugoniostat replaces the thermostat: run it with an energy-conserving
integrator, velocity Verlet without a thermostat for DPD (then ``into="kinetic"``) or any
DPDE scheme (then ``into="internal"``, the default). An isothermal DPD or Langevin
thermostat would hold the temperature and is refused.

Example
-------
DPDE (``th``, ``laws``, ``soft`` as in the package quick start)::

    from dissipy.shock.hugoniostat import (HugoniotReference, Hugoniostat, compress,
                                           hugoniot_point)
    dpde = lambda: dp.dynamics.DPDEMetropolis(0.04, th, laws, projection=True)
    sim0 = dp.Simulation(state, box, [soft], dpde(), seed=1)
    sim0.run(1000)
    ref = HugoniotReference.measure(sim0, 2000)
    state1, box1 = compress(sim0.state, sim0.box, strain=0.3)
    sim = dp.Simulation(state1, box1, [soft], dpde(), seed=2,
                        modifiers=[Hugoniostat(ref, tau=4.0)])
    sim.run(5000)
    print(sim.thermo()["hugoniostat_energy_error"])
    # or all in one, with block-average errors and u_p, U_s:
    point = hugoniot_point(state, box, [soft], dpde, 0.3, seed=1, tau=4.0)
    print(point.pressure, point.pressure_error, point.shock_velocity)

References
----------
J.-B. Maillet, M. Mareschal, L. Soulard, R. Ravelo, P. S. Lomdahl, T. C. Germann and
B. L. Holian, "Uniaxial Hugoniostat: a method for atomistic simulations of shocked
materials", Phys. Rev. E 63, 016121 (2000).
R. Ravelo, B. L. Holian, T. C. Germann and P. S. Lomdahl, "Constant-stress Hugoniostat
method for following the dynamical evolution of shocked matter", Phys. Rev. B 70, 014103
(2004).
G. Stoltz, "A reduced model for shock and detonation waves. I. The inert case", Europhys.
Lett. 76, 849 (2006).
J.-B. Maillet, L. Soulard and G. Stoltz, "A reduced model for shock and detonation waves.
II. The reactive case", Europhys. Lett. 78, 68001 (2007).
"""

import math
from dataclasses import dataclass, field

import numpy as np

from .. import validation as v
from ..analysis.thermo import is_dpde
from ..dynamics.modifiers import Modifier
from ..dynamics.steps import inverse_temperatures
from ..errors import InputError, SimulationError
from ..state.box import Box
from ..state.ordered_sums import block_partials, column_totals, particle_sums
from ..state.state import State
from ..dynamics.integrators import Integrator
from ..simulation import Simulation
from ..dynamics.integrators import LangevinBAOAB
from ..forces.thermostat import DPDThermostat

AXES = {"x": 0, "y": 1, "z": 2}
INTO = ("internal", "kinetic")


# ------------------------------------------------------------------------------ statistics
def block_average(samples, n_blocks: int = 10):
    """Mean of a (possibly correlated) time series and its standard error from block means.

    The series is cut into ``n_blocks`` consecutive blocks of equal length (the last
    ``len(samples) % n_blocks`` samples are dropped); when the blocks are longer than the
    correlation time their means are nearly independent and the standard error of the mean is
    ``std(block means, ddof=1) / sqrt(n_blocks)`` (H. Flyvbjerg and H. G. Petersen, J. Chem.
    Phys. 91, 461 (1989)). The error is itself uncertain by about ``1/sqrt(2 (n_blocks - 1))``
    (24 % for 10 blocks).

    Parameters
    ----------
    samples : array_like, shape (n,) or (n, k)
        Time series along axis 0.
    n_blocks : int
        Number of blocks (>= 2).

    Returns
    -------
    mean, stderr : float or ndarray of shape (k,)
    """
    x = np.asarray(samples, dtype=float)
    n_blocks = v.integer("n_blocks", n_blocks, minimum=2)
    length = x.shape[0] // n_blocks if x.ndim else 0
    if length < 1:
        raise InputError(f"block_average: {x.shape[0] if x.ndim else 0} samples cannot fill "
                         f"n_blocks = {n_blocks} blocks; sample more often or longer")
    blocks = x[: length * n_blocks].reshape((n_blocks, length) + x.shape[1:]).mean(axis=1)
    mean = blocks.mean(axis=0)
    err = blocks.std(axis=0, ddof=1) / math.sqrt(n_blocks)
    if np.ndim(mean) == 0:
        return float(mean), float(err)
    return mean, err


# ----------------------------------------------------------------------------- observables
def _axis(name: str, axis) -> int:
    if axis not in AXES:
        raise InputError(f"{name} = {axis!r}: expected 'x', 'y' or 'z' (the shock axis)")
    return AXES[axis]


def _mechanics(sim) -> dict:
    """The sums over particles and the last force evaluation's energy and virial that the
    Hugoniot relation takes, as one process sums them (block by block, then in block order:
    :mod:`dissipy.state.ordered_sums`); on MPI ranks one collective reduction."""
    s = sim.state
    m, v = s.masses, s.velocities
    mv = m[:, None] * v
    mvv = mv * v
    dpde = is_dpde(sim)
    cols = np.column_stack([m, mv, mvv[:, 0] + mvv[:, 1] + mvv[:, 2], mvv,
                            s.internal_energy if dpde else np.zeros(s.n)])
    partials = block_partials(sim, cols)
    dom = getattr(sim, "domain", None)
    if dom is None:
        e_pot, virial = float(sim.potential_energy), np.asarray(sim.virial)
        sums = column_totals(partials)
    else:
        e_pot, virial, (flat,) = dom.evaluation_totals(sim, (partials.ravel(),))
        sums = column_totals(flat.reshape(partials.shape))
    return {"e_pot": e_pot, "virial": virial, "mass": sums[0], "momentum": sums[1:4],
            "mv2": sums[4], "mv2_axes": sums[5:8], "internal": sums[8], "dpde": dpde}


def _cm_energy(sim, mech, modifier_energies) -> float:
    p = mech["momentum"]
    pp = p[0] * p[0] + p[1] * p[1] + p[2] * p[2]
    e = mech["e_pot"] + 0.5 * mech["mv2"] - pp / (2.0 * mech["mass"])
    if mech["dpde"]:
        e += mech["internal"]
    if modifier_energies:
        e += sum(float(m.energy(sim)) for m in getattr(sim, "modifiers", ())
                 if not isinstance(m, Hugoniostat))
    return float(e)


def _axis_stress(sim, mech, a) -> float:
    pa = mech["momentum"][a]
    kin = mech["mv2_axes"][a] - pa * pa / mech["mass"]
    return float((kin + float(mech["virial"][0][a])) / sim.box.volume)


def hugoniot_energy(sim, modifier_energies: bool = True) -> float:
    """Total energy in the centre-of-mass frame that enters the Hugoniot relation [energy].

    ``E = E_pot + sum_i m_i |v_i - V_cm|^2 / 2 (+ sum_i eps_i for DPDE) (+ E_mod)``, with
    ``E_pot`` of the last force evaluation (it includes the modifiers' potential energies)
    and, with ``modifier_energies``, ``E_mod`` the energy terms of the simulation's
    modifiers other than Hugoniostats (:meth:`Modifier.energy`): for a
    :class:`dissipy.reaction.Reaction` the chemical energy still stored, so that ``E`` is the
    material's whole energy, unchanged when heat of reaction is released into the ``eps_i``
    (the Hugoniot of a reacting material then counts the heat of reaction, as the
    Rankine-Hugoniot energy balance requires). The sums over particles are taken block by
    block (:mod:`dissipy.state.ordered_sums`): the same bits on any number of MPI ranks,
    where the call is collective.
    """
    return _cm_energy(sim, _mechanics(sim), modifier_energies)


def normal_stress(sim, axis: str = "x") -> float:
    """``P_aa = (sum_i m_i (v_ia - V_cm,a)^2 + W_aa) / V`` [pressure] along the shock axis.

    ``W`` is the conservative virial of the last force evaluation (``sim.virial[0]``). As
    :func:`hugoniot_energy`, collective on MPI ranks.
    """
    return _axis_stress(sim, _mechanics(sim), _axis("axis", axis))


def _stress_diagonal(sim) -> np.ndarray:
    s = sim.state
    m = s.masses
    p = s.total_momentum()
    kin = np.einsum("i,ij,ij->j", m, s.velocities, s.velocities) - p * p / float(m.sum())
    return (kin + sim.virial[0][:3]) / sim.box.volume


def _temperatures(sim):
    """``(T_kin, T_int)``: kinetic in the centre-of-mass frame (3N - 3 degrees of freedom),
    harmonic internal estimator (NaN without DPDE)."""
    s = sim.state
    p = s.total_momentum()
    k = s.kinetic_energy() - float(p @ p) / (2.0 * s.masses.sum())
    t_kin = 2.0 * k / max(3 * s.n - 3, 1)
    t_int = float("nan")
    if is_dpde(sim):
        t_int = float(1.0 / sim.integrator.inverse_temperatures(s).mean())
    return t_kin, t_int


# ------------------------------------------------------------------------------ compression
def compress(state: State, box: Box, strain: float, axis: str = "x"):
    """Uniaxial, instantaneous, affine compression along ``axis``: ``V = V_0 (1 - strain)``.

    ``q_a <- lo_a + (1 - strain)(q_a - lo_a)`` for every particle and ``L_a <- (1 - strain)
    L_a``; the other components, the velocities, the image counters (so unwrapped positions
    are compressed affinely too) and every other field are unchanged. The input objects are
    not modified (:class:`Box` is frozen; build the compressed :class:`~dissipy.Simulation`
    from the returned pair).

    Parameters
    ----------
    state : State
    box : Box
        ``axis`` must be periodic.
    strain : float
        Engineering strain ``1 - V/V_0`` in ``[0, 1)``.
    axis : {"x", "y", "z"}

    Returns
    -------
    state, box : State, Box
        A compressed copy of the state and the compressed box.
    """
    if not isinstance(state, State):
        raise InputError(f"compress: state must be a dissipy State, got {type(state).__name__}")
    if not isinstance(box, Box):
        raise InputError(f"compress: box must be a dissipy Box, got {type(box).__name__}")
    a = _axis("compress.axis", axis)
    strain = v.real("compress.strain", strain)
    if not 0.0 <= strain < 1.0:
        raise InputError(f"compress.strain = {strain!r}: must lie in [0, 1) "
                         "(V = V_0 (1 - strain); 0 is the reference state)")
    if not box.periodic[a]:
        raise InputError(f"compress: axis {axis!r} of the box is not periodic; the Hugoniostat "
                         "compresses a periodic bulk sample")
    factor = 1.0 - strain
    new = state.copy()
    lo = box.lo[a]
    new.positions[:, a] = lo + factor * (new.positions[:, a] - lo)
    lengths = list(box.lengths)
    lengths[a] *= factor
    return new, Box(tuple(lengths), periodic=box.periodic, lo=box.lo)


# ------------------------------------------------------------------------------ reference
@dataclass(frozen=True)
class HugoniotReference:
    """The unshocked state: specific energy, normal stress and specific volume.

    Parameters
    ----------
    energy : float
        ``e_0``, total energy per unit mass in the centre-of-mass frame [energy/mass]
        (:func:`hugoniot_energy` divided by the total mass; DPDE: internal energies included).
    pressure : float
        ``P_0``, the normal stress ``P_xx`` along the shock axis [pressure].
    volume : float
        ``v_0``, volume per unit mass [length^3/mass] (> 0).
    energy_error, pressure_error : float
        Standard errors of ``e_0`` and ``P_0`` (0 when given exactly).

    Notes
    -----
    ``e_0`` must be defined as the Hugoniostat's ``E`` (:func:`hugoniot_energy` with the same
    ``modifier_energies``): measure it with :meth:`measure` on the unshocked sample.
    """

    energy: float
    pressure: float
    volume: float
    energy_error: float = 0.0
    pressure_error: float = 0.0

    def __post_init__(self):
        object.__setattr__(self, "energy", v.real("HugoniotReference.energy", self.energy))
        object.__setattr__(self, "pressure", v.real("HugoniotReference.pressure",
                                                    self.pressure))
        object.__setattr__(self, "volume", v.positive_real("HugoniotReference.volume",
                                                           self.volume))
        for name in ("energy_error", "pressure_error"):
            object.__setattr__(self, name, v.nonnegative_real(f"HugoniotReference.{name}",
                                                              getattr(self, name)))

    @property
    def density(self) -> float:
        """``rho_0 = 1/v_0`` [mass/length^3]."""
        return 1.0 / self.volume

    @classmethod
    def from_simulation(cls, sim, axis: str = "x",
                        modifier_energies: bool = True) -> "HugoniotReference":
        """The instantaneous state of ``sim`` (exact for ``e_0`` of an energy-conserving run;
        ``P_0`` fluctuates: prefer :meth:`measure`)."""
        mass = float(sim.state.masses.sum())
        return cls(hugoniot_energy(sim, modifier_energies) / mass, normal_stress(sim, axis),
                   sim.box.volume / mass)

    @classmethod
    def measure(cls, sim, steps: int, every: int = 10, n_blocks: int = 10,
                axis: str = "x", modifier_energies: bool = True) -> "HugoniotReference":
        """Run ``sim`` for ``steps`` steps and average ``e`` and ``P_aa`` every ``every`` steps.

        The errors are block-average standard errors (:func:`block_average`, ``n_blocks``
        blocks); ``v_0`` is the box volume per unit mass. ``sim`` is advanced.
        """
        steps = v.integer("HugoniotReference.measure.steps", steps, minimum=1)
        every = v.integer("HugoniotReference.measure.every", every, minimum=1)
        _axis("HugoniotReference.measure.axis", axis)
        n_samples = steps // every
        if n_samples < n_blocks:
            raise InputError(f"HugoniotReference.measure: steps // every = {steps} // {every} "
                             f"= {n_samples} samples cannot fill n_blocks = {n_blocks} blocks")
        mass = float(sim.state.masses.sum())
        e, p = np.empty(n_samples), np.empty(n_samples)
        for k in range(n_samples):
            sim.run(every)
            e[k] = hugoniot_energy(sim, modifier_energies) / mass
            p[k] = normal_stress(sim, axis)
        e0, de0 = block_average(e, n_blocks)
        p0, dp0 = block_average(p, n_blocks)
        return cls(e0, p0, sim.box.volume / mass, de0, dp0)

    def to_dict(self) -> dict:
        """Plain-data description."""
        return {"energy": self.energy, "pressure": self.pressure, "volume": self.volume,
                "energy_error": self.energy_error, "pressure_error": self.pressure_error}


# ------------------------------------------------------------------------------ the control
class Hugoniostat(Modifier):
    """Drive the energy of a compressed periodic cell to the Hugoniot energy (module docstring).

    Parameters
    ----------
    reference : HugoniotReference
        ``e_0``, ``P_0``, ``v_0`` of the unshocked material.
    tau : float, optional
        Relaxation time of the energy control [time] (> 0); default ``100 dt``.
    into : {"internal", "kinetic"}, optional
        Where the energy goes: the internal energies (DPDE; every ``eps_i`` scaled by one
        factor) or the thermal velocities (scaled about the centre-of-mass velocity, total
        momentum kept). Default: ``"internal"`` for DPDE, ``"kinetic"`` otherwise.
    pressure_smoothing : float, optional
        Time constant ``tau_P`` of the exponential smoothing of ``P_xx`` [time] (>= 0; 0 uses
        the instantaneous value); default ``tau``.
    axis : {"x", "y", "z"}
        Shock (compression) axis.
    modifier_energies : bool
        Count the other modifiers' energy terms in ``E`` (:func:`hugoniot_energy`; e.g. the
        chemical energy stored in a reaction).
    name : str
        Thermo column prefix and checkpoint name.

    Notes
    -----
    Thermo columns (``<name>_...``): ``energy_error`` = ``(E - E_H)/N`` [energy per
    particle], ``pressure`` (the smoothed ``P_xx`` used in ``E_H``) [pressure], ``target``
    (``E_H``) [energy], ``added`` (energy added since step 0) [energy].
    """

    #: its sums over particles and the energy and virial taken block by block in one
    #: collective reduction per step (and one more for the energy it added)
    distributed = True
    #: its attach sums the masses of the whole state (a distributed run then builds it whole)
    attach_sums_particles = True
    #: its thermo columns (hugoniot_energy) are collective and its energy term a scalar
    #: kept the same on every rank: the thermo output gathers nothing
    collective_thermo = True

    def __init__(self, reference: HugoniotReference, tau: float | None = None,
                 into: str | None = None, pressure_smoothing: float | None = None,
                 axis: str = "x", modifier_energies: bool = True,
                 name: str = "hugoniostat"):
        cls = type(self).__name__
        if not isinstance(reference, HugoniotReference):
            raise InputError(f"{cls}.reference: expected a dissipy.shock.hugoniostat."
                             f"HugoniotReference (e.g. HugoniotReference.measure(sim, steps)), "
                             f"got {type(reference).__name__}")
        self.reference = reference
        self.tau_requested = None if tau is None else v.positive_real(f"{cls}.tau", tau)
        self.tau = self.tau_requested
        if into is not None and into not in INTO:
            raise InputError(f"{cls}.into = {into!r}: must be 'internal' (DPDE internal "
                             "energies) or 'kinetic' (thermal velocities), or None (default)")
        self.into_requested = into
        self.into = into
        self.smoothing_requested = (None if pressure_smoothing is None else
                                    v.nonnegative_real(f"{cls}.pressure_smoothing",
                                                       pressure_smoothing))
        self.pressure_smoothing = self.smoothing_requested
        self.axis = axis
        self._a = _axis(f"{cls}.axis", axis)
        if not isinstance(name, str) or not name.isidentifier():
            raise InputError(f"{cls}.name = {name!r}: expected an identifier (letters, digits, "
                             "underscores)")
        self.name = name
        if not isinstance(modifier_energies, (bool, np.bool_)):
            raise InputError(f"{cls}.modifier_energies = {modifier_energies!r}: expected True "
                             "or False")
        self.modifier_energies = bool(modifier_energies)
        self.added = 0.0          # energy added since step 0 [energy]
        self.last_added = 0.0     # at the last step
        self.pressure_used = float("nan")
        self.started = False
        self._relax = self._smooth = None
        self._n = 1
        self._mass = 1.0

    # -------------------------------------------------------------------------- hooks
    def attach(self, sim) -> None:
        """Resolve ``into``, ``tau``, ``tau_P``; check the box, the dynamics and the volume."""
        cls = type(self).__name__
        if not all(sim.box.periodic):
            raise InputError(f"{cls} {self.name!r}: the box must be periodic along x, y and z "
                             f"(box.periodic = {list(sim.box.periodic)}); the Hugoniostat "
                             "holds a bulk sample at fixed volume")
        integ = sim.integrator
        if isinstance(getattr(integ, "thermostat", None), DPDThermostat) or isinstance(
                integ, LangevinBAOAB):
            raise InputError(f"{cls} {self.name!r}: the integrator {type(integ).__name__} "
                             "holds the temperature with an isothermal thermostat, which "
                             "would fight the energy control; use an energy-conserving "
                             "integrator: VelocityVerlet(dt) without a thermostat (DPD) or a "
                             "DPDE scheme (e.g. DPDEMetropolis)")
        dpde = is_dpde(sim)
        into = self.into_requested or ("internal" if dpde else "kinetic")
        if into == "internal" and not dpde:
            raise InputError(f"{cls}.into = 'internal': the simulation has no internal "
                             "energies (it does not run DPDE: it needs state.internal_energy "
                             "and a DPDE integrator with state laws); use into='kinetic'")
        self.into = into
        dt = integ.timestep
        self.tau = self.tau_requested if self.tau_requested is not None else 100.0 * dt
        tau_p = self.tau if self.smoothing_requested is None else self.smoothing_requested
        self.pressure_smoothing = tau_p
        self._relax = -math.expm1(-dt / self.tau)
        self._smooth = 1.0 if tau_p == 0.0 else -math.expm1(-dt / tau_p)
        s = sim.state
        self._n = s.n
        self._mass = float(s.masses.sum())
        vol = sim.box.volume / self._mass
        v0 = self.reference.volume
        if vol > v0 * (1.0 + 1e-12):
            raise InputError(f"{cls} {self.name!r}: the sample's specific volume {vol!r} "
                             f"exceeds the reference v_0 = {v0!r} (expansion: no shock "
                             "state); compress it first, e.g. "
                             "dissipy.shock.hugoniostat.compress(state, box, strain)")
        if s.n < 2:
            raise InputError(f"{cls} {self.name!r}: needs at least 2 particles, got {s.n}")
        # a fresh run starts a fresh bookkeeping (a checkpoint restores it afterwards)
        self.added = self.last_added = 0.0
        self.pressure_used = float("nan")
        self.started = False

    def target_energy(self, sim, pressure: float) -> float:
        """``E_H = M e_0 + 1/2 (pressure + P_0)(V_0 - V)`` [energy] at the current volume."""
        ref = self.reference
        return self._mass * ref.energy + 0.5 * (pressure + ref.pressure) * (
            self._mass * ref.volume - sim.box.volume)

    def end_of_step(self, sim) -> None:
        """Smooth ``P_xx``, compute ``E_H`` and add ``dE = (E_H - E)(1 - exp(-dt/tau))``."""
        mech = _mechanics(sim)
        e = _cm_energy(sim, mech, self.modifier_energies)
        p = _axis_stress(sim, mech, self._a)
        if not self.started:
            self.pressure_used = p
            self.started = True
        else:
            self.pressure_used += (p - self.pressure_used) * self._smooth
        de = (self.target_energy(sim, self.pressure_used) - e) * self._relax
        done = self._inject_internal(sim, de, mech) if self.into == "internal" else \
            self._inject_kinetic(sim, de, mech)
        self.last_added = done
        self.added += done

    def _inject_kinetic(self, sim, de: float, mech) -> float:
        s = sim.state
        m, vel = s.masses, s.velocities
        p = mech["momentum"]
        vcm = p / mech["mass"]
        k_before = 0.5 * mech["mv2"]
        k_th = k_before - 0.5 * (p[0] * vcm[0] + p[1] * vcm[1] + p[2] * vcm[2])
        if not k_th + de > 0.0:
            raise SimulationError(f"Hugoniostat {self.name!r}: removing {-de!r} from a thermal "
                                  f"kinetic energy of {k_th!r} would leave none; use a longer "
                                  "tau", sim.step + 1,
                                  kind="modifier")
        lam = math.sqrt(1.0 + de / k_th)
        vel -= vcm
        vel *= lam
        vel += vcm
        mvv = m[:, None] * vel * vel
        return 0.5 * float(particle_sums(sim, (mvv[:, 0] + mvv[:, 1] + mvv[:, 2])[:, None])[0]) \
            - k_before

    def _inject_internal(self, sim, de: float, mech) -> float:
        s = sim.state
        eps = s.internal_energy
        before = float(mech["internal"])
        scale = 1.0 + de / before
        integ = sim.integrator
        b = np.empty(s.n)
        if not scale > 0.0:
            raise SimulationError(f"Hugoniostat {self.name!r}: removing {-de!r} from internal "
                                  f"energies summing to {before!r} would make them <= 0; use "
                                  "a longer tau", sim.step + 1,
                                  kind="modifier")
        bad, first = inverse_temperatures(eps * scale, s.typeid, integ.law_kind, integ.law_row,
                                          integ.law_table, b)
        if getattr(sim, "domain", None) is not None:  # counted by owners, over all ranks
            bad, tag = sim.domain.flagged(sim, bad, lambda: ~((b > 0.0) & (b < np.inf)),
                                          lambda row: int(s.tags[row]))
        elif bad:
            tag = int(s.tags[first])
        if bad:
            raise SimulationError(f"Hugoniostat {self.name!r}: scaling the internal energies "
                                  f"by {scale!r} takes particle tag {tag} outside its "
                                  "state law's domain; use a longer tau", sim.step + 1,
                                  kind="modifier")
        eps *= scale
        return float(particle_sums(sim, eps[:, None])[0]) - before

    def energy(self, sim) -> float:
        """Minus the energy added so far: ``E_total + energy(sim)`` is conserved."""
        return -self.added

    def thermo(self, sim) -> dict:
        """Columns ``<name>_energy_error``, ``_pressure``, ``_target``, ``_added``."""
        target = (self.target_energy(sim, self.pressure_used) if self.started
                  else float("nan"))
        p = self.name
        return {f"{p}_energy_error": (hugoniot_energy(sim, self.modifier_energies) - target)
                / self._n,
                f"{p}_pressure": self.pressure_used, f"{p}_target": target,
                f"{p}_added": self.added}

    def state_dict(self) -> dict:
        """Energy added (total, last step), smoothed pressure and whether it has started."""
        return {"control": np.array([self.added, self.last_added, self.pressure_used,
                                     1.0 if self.started else 0.0])}

    def load_state_dict(self, d: dict) -> None:
        """Restore :meth:`state_dict`."""
        added, last, p, started = (float(x) for x in np.asarray(d["control"]))
        self.added, self.last_added, self.pressure_used = added, last, p
        self.started = bool(started)

    def to_dict(self) -> dict:
        """Plain-data description."""
        return {"modifier": "hugoniostat", "name": self.name, "tau": self.tau,
                "into": self.into, "pressure_smoothing": self.pressure_smoothing,
                "axis": self.axis, "modifier_energies": self.modifier_energies,
                "reference": self.reference.to_dict()}


# ------------------------------------------------------------------------- one Hugoniot point
@dataclass(frozen=True)
class HugoniotPoint:
    """A steady Hugoniot state with block-average standard errors (``*_error``).

    Specific quantities are per unit mass (per particle for unit masses).

    Attributes
    ----------
    strain : float
        ``1 - v/v_0``.
    volume, density : float
        ``v`` [length^3/mass] and ``rho = 1/v``.
    pressure : float
        ``<P_xx>``, normal stress along the shock axis [pressure].
    pressure_transverse : float
        ``<(P_yy + P_zz)/2>`` [pressure]; the shear stress is ``(pressure -
        pressure_transverse)/2``.
    pressure_mean : float
        ``<(P_xx + P_yy + P_zz)/3>`` [pressure].
    temperature : float
        ``<T_kin>`` in the centre-of-mass frame [energy].
    internal_temperature : float
        ``<T_int>`` (harmonic estimator), NaN without DPDE [energy].
    energy : float
        ``<e>`` [energy/mass] (internal energies included for DPDE).
    control_offset : float
        ``<(E - E_H)/N>`` of the control [energy per particle] (its error in ``_error``):
        zero within a few errors once the transient is over (more ``relaxation_steps`` or
        a shorter ``tau`` otherwise), or ``D tau`` for an integrator energy drift ``D``.
    hugoniot_residual : float
        ``<e - e_0 - 1/2 (P_xx + P_0)(v_0 - v)>`` with the instantaneous ``P_xx``
        [energy/mass]: zero within its error in a converged Hugoniot state.
    particle_velocity, shock_velocity : float
        ``u_p = sqrt((P - P_0)(v_0 - v))``, ``U_s = v_0 sqrt((P - P_0)/(v_0 - v))``
        [velocity] (NaN unless ``P > P_0`` and ``v < v_0``); errors propagated from those of
        ``P`` and ``P_0``.
    reference : HugoniotReference
    samples : dict of ndarray
        The sampled series: ``time``, ``P_xx``, ``P_yy``, ``P_zz``, ``energy``, ``T_kin``,
        ``T_int``, ``control_error``.
    """

    strain: float
    volume: float
    density: float
    pressure: float
    pressure_error: float
    pressure_transverse: float
    pressure_transverse_error: float
    pressure_mean: float
    pressure_mean_error: float
    temperature: float
    temperature_error: float
    internal_temperature: float
    internal_temperature_error: float
    energy: float
    energy_error: float
    control_offset: float
    control_offset_error: float
    hugoniot_residual: float
    hugoniot_residual_error: float
    particle_velocity: float
    particle_velocity_error: float
    shock_velocity: float
    shock_velocity_error: float
    reference: HugoniotReference
    samples: dict = field(repr=False, compare=False)

    def to_dict(self) -> dict:
        """Plain data (samples left out)."""
        d = {k: getattr(self, k) for k in self.__dataclass_fields__ if k != "samples"}
        d["reference"] = self.reference.to_dict()
        return d


def rankine_hugoniot(pressure, volume, reference: HugoniotReference, pressure_error=0.0):
    """``(u_p, u_p_err, U_s, U_s_err)`` from the jump conditions [velocity].

    ``u_p = sqrt(dP dv)``, ``U_s = v_0 sqrt(dP/dv)`` with ``dP = P - P_0``, ``dv = v_0 - v``;
    the errors propagate ``sigma_dP^2 = pressure_error^2 + reference.pressure_error^2``:
    ``sigma_u/u_p = sigma_U/U_s = sigma_dP / (2 dP)``. NaN unless ``dP > 0`` and ``dv > 0``.
    """
    dp = pressure - reference.pressure
    dv = reference.volume - volume
    if not (dp > 0.0 and dv > 0.0):
        nan = float("nan")
        return nan, nan, nan, nan
    up = math.sqrt(dp * dv)
    us = reference.volume * math.sqrt(dp / dv)
    rel = math.hypot(pressure_error, reference.pressure_error) / (2.0 * dp)
    return up, up * rel, us, us * rel


def _integrator(what, integrator):
    if isinstance(integrator, Integrator):
        return integrator
    if callable(integrator):
        made = integrator()
        if isinstance(made, Integrator):
            return made
        raise InputError(f"hugoniot_point.{what}: the factory returned "
                         f"{type(made).__name__}, expected a dissipy integrator")
    raise InputError(f"hugoniot_point.{what}: expected a dissipy integrator or a function "
                     f"returning one (e.g. lambda: DPDEMetropolis(0.04, th, laws)), got "
                     f"{type(integrator).__name__}")


def hugoniot_point(state, box, forces, integrator, strain, *, seed=None,
                   reference_integrator=None, reference=None, equilibration_steps=1000,
                   reference_steps=2000, relaxation_steps=2000, sampling_steps=4000,
                   sample_every=10, n_blocks=10, tau=None, into=None,
                   pressure_smoothing=None, axis="x", skin=0.4) -> HugoniotPoint:
    """One point of the Hugoniot: equilibrate, measure, compress, Hugoniostat, average.

    Order::

        sim_0 = Simulation(state, box, forces, reference_integrator, seed)
        sim_0.run(equilibration_steps)
        reference = HugoniotReference.measure(sim_0, reference_steps)    # unless given
        state_1, box_1 = compress(sim_0.state, sim_0.box, strain, axis)
        sim_1 = Simulation(state_1, box_1, forces, integrator, seed + 1,
                           modifiers=[Hugoniostat(reference, tau, into, ...)])
        sim_1.run(relaxation_steps)                                       # transient
        every sample_every steps, for sampling_steps: P_aa, e, T_kin, T_int, E - E_H
        block averages (n_blocks) -> HugoniotPoint (with u_p, U_s)

    Parameters
    ----------
    state, box : State, Box
        The unshocked sample (not modified); ``box`` periodic.
    forces : sequence of PairForce
    integrator : Integrator or callable
        Dynamics of the Hugoniostat run (or a zero-argument function returning a fresh one):
        energy conserving, e.g. ``VelocityVerlet(0.02)`` (DPD) or ``DPDEMetropolis(0.04, th,
        laws)`` (DPDE).
    strain : float
        ``1 - v/v_0`` in ``[0, 1)``.
    seed : int, optional
        Required when a dynamics is stochastic (the compressed run uses ``seed + 1``).
    reference_integrator : Integrator or callable, optional
        Dynamics of the equilibration and reference runs (e.g. a DPD thermostat at ``T_0``);
        default ``integrator``.
    reference : HugoniotReference, optional
        Given instead of measured (``reference_steps`` is then not used).
    equilibration_steps, reference_steps, relaxation_steps, sampling_steps : int
    sample_every, n_blocks : int
        Sampling interval [steps] and number of blocks of the error estimates.
    tau, into, pressure_smoothing, axis
        Of the :class:`Hugoniostat`.
    skin : float
        Verlet-list skin [length].

    Returns
    -------
    HugoniotPoint
    """

    strain = v.real("hugoniot_point.strain", strain)
    if not 0.0 <= strain < 1.0:
        raise InputError(f"hugoniot_point.strain = {strain!r}: must lie in [0, 1)")
    _axis("hugoniot_point.axis", axis)
    steps = {name: v.integer(f"hugoniot_point.{name}", value, minimum=0) for name, value in
             (("equilibration_steps", equilibration_steps),
              ("reference_steps", reference_steps), ("relaxation_steps", relaxation_steps),
              ("sampling_steps", sampling_steps))}
    sample_every = v.integer("hugoniot_point.sample_every", sample_every, minimum=1)
    n_blocks = v.integer("hugoniot_point.n_blocks", n_blocks, minimum=2)
    n_samples = steps["sampling_steps"] // sample_every
    if n_samples < n_blocks:
        raise InputError(f"hugoniot_point: sampling_steps // sample_every = "
                         f"{steps['sampling_steps']} // {sample_every} = {n_samples} samples "
                         f"cannot fill n_blocks = {n_blocks} blocks")
    if reference is not None and not isinstance(reference, HugoniotReference):
        raise InputError(f"hugoniot_point.reference: expected a HugoniotReference or None, got "
                         f"{type(reference).__name__}")
    if reference is None and steps["reference_steps"] // sample_every < n_blocks:
        raise InputError(f"hugoniot_point: reference_steps // sample_every = "
                         f"{steps['reference_steps']} // {sample_every} samples cannot fill "
                         f"n_blocks = {n_blocks} blocks (or give reference=...)")
    if not isinstance(state, State):
        raise InputError(f"hugoniot_point.state: expected a dissipy State, got "
                         f"{type(state).__name__}")
    integ = _integrator("integrator", integrator)
    if reference_integrator is not None:
        integ_ref = _integrator("reference_integrator", reference_integrator)
    else:  # a factory gives each run its own integrator; an instance serves both
        integ_ref = integ if integ is integrator else _integrator("integrator", integrator)
    sim0 = Simulation(state.copy(), box, forces=forces, integrator=integ_ref, seed=seed,
                      skin=skin)
    sim0.run(steps["equilibration_steps"])
    if reference is None:
        reference = HugoniotReference.measure(sim0, steps["reference_steps"], sample_every,
                                              n_blocks, axis)
    state1, box1 = compress(sim0.state, sim0.box, strain, axis)
    control = Hugoniostat(reference, tau=tau, into=into,
                          pressure_smoothing=pressure_smoothing, axis=axis)
    seed1 = None if seed is None else (int(seed) + 1) % 2**32
    sim = Simulation(state1, box1, forces=forces, integrator=integ, seed=seed1, skin=skin,
                     modifiers=[control])
    sim.run(steps["relaxation_steps"])

    a = AXES[axis]
    mass = float(sim.state.masses.sum())
    n = sim.state.n
    vol = sim.box.volume / mass
    names = ("time", "P_xx", "P_yy", "P_zz", "energy", "T_kin", "T_int", "control_error")
    data = {k: np.empty(n_samples) for k in names}
    for k in range(n_samples):
        sim.run(sample_every)
        e = hugoniot_energy(sim)
        diag = _stress_diagonal(sim)
        t_kin, t_int = _temperatures(sim)
        data["time"][k] = sim.time
        data["P_xx"][k], data["P_yy"][k], data["P_zz"][k] = diag
        data["energy"][k] = e / mass
        data["T_kin"][k], data["T_int"][k] = t_kin, t_int
        data["control_error"][k] = (e - control.target_energy(sim, control.pressure_used)) / n
    # stress components along the shock axis and across it (axis may be y or z)
    key = ("P_xx", "P_yy", "P_zz")
    p_axis = data[key[a]]
    p_trans = 0.5 * sum(data[key[d]] for d in range(3) if d != a)
    p_mean = (data["P_xx"] + data["P_yy"] + data["P_zz"]) / 3.0
    residual = (data["energy"] - reference.energy
                - 0.5 * (p_axis + reference.pressure) * (reference.volume - vol))

    def avg(x):
        if not np.all(np.isfinite(x)):
            return float("nan"), float("nan")
        return block_average(x, n_blocks)

    p, dp = avg(p_axis)
    up, dup, us, dus = rankine_hugoniot(p, vol, reference, dp)
    return HugoniotPoint(
        strain=strain, volume=vol, density=1.0 / vol, pressure=p, pressure_error=dp,
        pressure_transverse=avg(p_trans)[0], pressure_transverse_error=avg(p_trans)[1],
        pressure_mean=avg(p_mean)[0], pressure_mean_error=avg(p_mean)[1],
        temperature=avg(data["T_kin"])[0], temperature_error=avg(data["T_kin"])[1],
        internal_temperature=avg(data["T_int"])[0],
        internal_temperature_error=avg(data["T_int"])[1],
        energy=avg(data["energy"])[0], energy_error=avg(data["energy"])[1],
        control_offset=avg(data["control_error"])[0],
        control_offset_error=avg(data["control_error"])[1],
        hugoniot_residual=avg(residual)[0], hugoniot_residual_error=avg(residual)[1],
        particle_velocity=up, particle_velocity_error=dup, shock_velocity=us,
        shock_velocity_error=dus, reference=reference, samples=data)
