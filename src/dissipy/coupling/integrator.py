"""The coupled velocity-Verlet step of adaptive-resolution DPDE/SDPD (layer 3).

Conventions: :mod:`dissipy.coupling.model`. One step of :class:`CoupledVerlet`::

    [coupled sweep(dt)]                      the coupled fluctuation/dissipation
                                              (dissipy.coupling.sweep), or
    [fd_sweep(dt)]                           a plain DPD thermostat (Shardlow S1), pairwise
    S_i = S(eps_i, rho_i)                     (used where w_i = 0; NaN elsewhere is harmless)
    v += dt/2 F/m ; q' = q + dt v ; neighbours
    w' = w(q') ; rho' = rho(q') ; (A, B, phi', touched) from q, q'   (dissipy.coupling.loops)
    w_i = w_i' = 0:  eps_i' = eps(S_i, rho_i')        isentropic, as pure SDPD (same bits)
    otherwise, if touched:                            Heun (trapezoid) on the pressure work
        eps* = eps + a_i A_i + B_i,   a_i = m_i P_i / rho_i^2 at (eps_i + phi_i, rho_i)
        eps_i' = eps_i + (a_i + a_i*) A_i / 2 + B_i   a_i* at (eps* + phi_i', rho_i')
    P' = P(eps' + phi', rho') ; F' = F(q', P') ; v += dt/2 F'/m

``A_i`` is the density change of particle ``i`` counted with the SDPD share ``1 - wbar_ij`` of
each pair and ``B_i = -(1/2) sum_j Ubar_ij dw_ij``; the potential part of the energy balance is
exact (``Ubar dw + wbar dU = d(wU)``), the pressure work second order, so the total energy
``E_kin + sum w_ij U_ij + sum eps_i`` drifts as ``dt^2`` (without the thermostat) and momentum
is conserved to round-off. With ``w = 1`` everywhere the step is velocity Verlet of the soft
potential (internal energies unchanged); with ``w = 0`` the SPH step of
:class:`dissipy.sdpd.SPH`. Serial; one particle type; fully periodic boxes.
"""

import numpy as np

from ..dynamics.integrators import Integrator
from ..dynamics.steps import drift_rows, kick_rows
from .. import validation as v
from ..errors import InputError, SimulationError
from ..forces.sweep import SHARDLOW_S1, fd_sweep
from ..neighbor.verlet import NeighborList
from ..sdpd.loops import isentropic_energy, particle_entropy, particle_state, sdpd_density
from .loops import coupled_forces_kernel, coupled_increments_kernel
from .model import CoupledModel
from .sweep import NCOUNT, coupled_sweep_kernel
from .thermoforce import ThermodynamicForce, thermodynamic_force_kernel
from .weight import particle_weights


class CoupledVerlet:
    """Velocity Verlet of the coupled DPDE/SDPD energy (module docstring).

    Parameters
    ----------
    model : CoupledModel
    timestep : float
        [time]
    thermostat : dissipy.forces.DPDThermostat, optional
        A plain DPD thermostat on the velocities (all pairs, both regions), applied as a
        Shardlow S1 sweep before each step; it does not conserve the energy and does not
        touch the internal energies (for comparison runs; exclusive with ``dpde_sigma`` and
        ``sdpd_viscosity``).
    seed : int
        Noise seed of the thermostat or of the fluctuation/dissipation.
    dpde_sigma : float
        Noise amplitude ``sigma`` of the DPDE pairs [energy^(1/2) mass^(1/2) / time^(1/2)]
        (weight ``1 - r/r_c``), with the coupled sweep (:mod:`dissipy.coupling.sweep`); 0:
        none.
    sdpd_viscosity : dict, optional
        ``{"eta": ..., "zeta": ...}`` of the SDPD pairs [mass/(length time)] in the coupled
        sweep; default none.
    skin : float
        Neighbour-list skin [length].
    thermodynamic_force : ThermodynamicForce, optional
        A one-body force in the buffers (:mod:`dissipy.coupling.thermoforce`), added to the
        pair forces; its potential ``sum_i phi_th(x_i)`` is part of :meth:`energies`. It
        must belong to the model's resolution weight. Default none (and a zero table gives
        the same bits as none).
    """

    def __init__(self, model, timestep, thermostat=None, seed=0, skin=0.3, dpde_sigma=0.0,
                 sdpd_viscosity=None, thermodynamic_force=None):
        if not isinstance(model, CoupledModel):
            raise InputError(f"CoupledVerlet.model: expected a CoupledModel, got "
                             f"{type(model).__name__}")
        self.model = model
        self.dt = float(timestep)
        if not self.dt > 0:
            raise InputError(f"CoupledVerlet.timestep = {timestep!r}: must be > 0")
        self.thermostat = thermostat
        if thermostat is not None and (dpde_sigma or sdpd_viscosity):
            raise InputError("CoupledVerlet: give either the DPD thermostat or the coupled "
                             "fluctuation/dissipation (dpde_sigma, sdpd_viscosity), not both")
        self.dpde_sigma = v.nonnegative_real("CoupledVerlet.dpde_sigma", dpde_sigma)
        visc = dict(sdpd_viscosity or {"eta": 0.0})
        unknown = set(visc) - {"eta", "zeta"}
        if unknown:
            raise InputError(f"CoupledVerlet.sdpd_viscosity: unknown keys {sorted(unknown)}; "
                             "valid: eta, zeta")
        self.eta = v.nonnegative_real("CoupledVerlet.sdpd_viscosity.eta", visc.get("eta", 0.0))
        self.zeta = v.nonnegative_real("CoupledVerlet.sdpd_viscosity.zeta",
                                       visc.get("zeta", 0.0))
        if self.zeta > 5.0 * self.eta / 3.0:
            raise InputError(f"CoupledVerlet.sdpd_viscosity.zeta = {self.zeta!r}: must be <= "
                             f"5 eta/3 = {5 * self.eta / 3!r}")
        self.counts = np.zeros(NCOUNT, np.int64)
        self.seed = int(seed)
        self.skin = float(skin)
        self.step_count = 0
        if thermodynamic_force is not None:
            if not isinstance(thermodynamic_force, ThermodynamicForce):
                raise InputError("CoupledVerlet.thermodynamic_force: expected a "
                                 f"ThermodynamicForce, got {type(thermodynamic_force).__name__}")
            if thermodynamic_force.weight.to_dict() != model.weight.to_dict():
                raise InputError("CoupledVerlet.thermodynamic_force: its weight "
                                 f"{thermodynamic_force.weight.to_dict()!r} is not the model's "
                                 f"{model.weight.to_dict()!r}")
        self.thermodynamic_force = thermodynamic_force
        self.thermodynamic_energy = 0.0

    # ------------------------------------------------------------------------------ setup
    def attach(self, state, box, nlist=None, temperature=None):
        """Compile for ``state`` (one type; permuted in place by the list) and evaluate.

        ``temperature``: if given, set the internal energies to that temperature in each
        particle's representation: ``eps_i = C T`` where ``w_i = 1``, else ``eps_i = e(T,
        rho_i) - phi_i`` of the SDPD equation of state (so ``T_i^SDPD = T``).
        """
        self.setup(state, box)
        self.nlist = nlist if nlist is not None else NeighborList(self.model.range, self.skin)
        self.nlist.build(state, box)
        self.evaluate(temperature)

    def setup(self, state, box):
        """Validate ``state`` and ``box`` and compile the model (no list, no evaluation)."""
        if len(state.type_names) != 1:
            raise InputError("CoupledVerlet: one particle type only (got "
                             f"{state.type_names})")
        if not np.all(box.periodic_array):
            raise InputError("CoupledVerlet: fully periodic boxes only")
        if not hasattr(state, "internal_energy"):
            raise InputError("CoupledVerlet: the state has no internal energies")
        self.state, self.box = state, box
        m = self.model
        arr = m.sdpd.compile(state, viscosity=False)
        self.kind, self.row, self.table = arr["kind"], arr["row"], arr["table"]
        self.pair = m.pair_arrays(state.type_names)   # (style, row, tables) of the DPDE pairs
        self.cut_sq = np.full((1, 1), m.range ** 2)
        self.h_sq = np.full((1, 1), m.sdpd.h ** 2)
        self.wrow = m.weight.row(box)
        if self.thermostat is not None:
            self.th = self.thermostat.compile(state.type_names)

    def evaluate(self, temperature=None):
        """Weights, densities, ``phi``, ``psi``, pressures and forces of the current state
        and list (``temperature``: as :meth:`attach`). Allocates the per-particle work
        arrays; a resumed run calls it on the restored state (the same bits as the step
        that preceded the checkpoint: every array here is a function of the positions, the
        internal energies and the list)."""
        state, m = self.state, self.model
        n = state.n
        self.phi = np.zeros(n)
        self.psi = np.zeros(n)
        self.P = np.zeros(n)
        self.virial = np.zeros(6)
        self.pvir = np.zeros(n)
        # step work arrays (preallocated; a list rebuild permutes the ones it must)
        self._A, self._B, self._touched = np.zeros(n), np.zeros(n), np.zeros(n, np.int8)
        self._q_old, self._w_old = np.empty((n, 3)), np.empty(n)
        self._a_old, self._rho_sq = np.empty(n), np.empty(n)
        for name in ("density", "entropy", "resolution_weight"):
            if not hasattr(state, name):
                setattr(state, name, np.zeros(n))
        particle_weights(state.positions, self.wrow, self.w)
        self._density()
        self._increments(state.positions, self.w, self._A, self._B, self._touched)
        if temperature is not None:
            T = float(temperature)
            eos = m.sdpd.eos[state.type_names[0]]
            sd = self.w < 1.0
            eps = np.full(n, m.heat_capacity * T)
            eps[sd] = (eos.energy(np.full(int(sd.sum()), T), state.density[sd],
                                  float(state.masses[0])) - self.phi[sd])
            state.internal_energy[:] = eps
        self._pressures(where="initial state")
        self._forces()

    @property
    def w(self):
        """The resolution weights ``w_i`` of the rows (``state.resolution_weight``, a state
        field: permuted with the rows, written to trajectories)."""
        return self.state.resolution_weight

    def _rebuild(self):
        """Rebuild the list if needed; the permutation of the rows, or None."""
        if self.nlist.needs_rebuild(self.state):
            return self.nlist.build(self.state, self.box)
        return None

    # ------------------------------------------------------------------------------ pieces
    def _density(self):
        s, m = self.state, self.model
        sdpd_density(s.positions, s.masses, s.typeid, self.box.L, self.box.periodic_array,
                     self.nlist.nbr, self.nlist.count, self.h_sq, m.sdpd.kernel, m.sdpd.h,
                     s.density, self.nlist.schedule)

    def _increments(self, q_old, w_old, A, B, touched):
        s, m = self.state, self.model
        coupled_increments_kernel((q_old, s.positions, self.box.L, self.box.periodic_array),
                                  (s.masses, w_old, self.w),
                                  (self.nlist.nbr, self.nlist.count),
                                  (*self.pair, m.sdpd.kernel, m.sdpd.h),
                                  (A, B, self.phi, self.psi, touched))

    def _state_at(self, e):
        s = self.state
        T, P, C = np.empty(s.n), np.empty(s.n), np.empty(s.n)
        particle_state(e, s.density, s.masses, s.typeid, self.kind, self.row, self.table,
                       T, P, C)
        return T, P

    def _pressures(self, where):
        s = self.state
        T, P = self._state_at(s.internal_energy + self.phi)
        bad = (self.w < 1.0) & ~(np.isfinite(P) & (T > 0.0))
        if np.any(bad):
            i = int(np.flatnonzero(bad)[0])
            msg = (f"{int(bad.sum())} particle(s) with w < 1 have an invalid SDPD state (first: "
                   f"tag {int(s.tags[i])}, eps + phi = {s.internal_energy[i] + self.phi[i]!r}, "
                   f"rho = {s.density[i]!r}, w = {self.w[i]!r})")
            if where == "initial state":
                raise InputError(msg + "; give internal energies inside the domain of the "
                                 "equation of state")
            raise SimulationError(msg + "; reduce the timestep", self.step_count)
        self.P = P

    def _entropy(self, e, S):
        s = self.state
        particle_entropy(e, s.density, s.masses, s.typeid, self.kind, self.row, self.table, S)

    def _forces(self):
        s, m = self.state, self.model
        self.potential = coupled_forces_kernel(
            (s.positions, self.box.L, self.box.periodic_array), (s.masses, s.typeid, self.w),
            (self.nlist.nbr, self.nlist.count, self.nlist.schedule),
            (self.cut_sq, *self.pair, m.sdpd.kernel, m.sdpd.h), (s.density, self.P),
            s.forces, self.phi, self.virial, self.pvir)
        thf = self.thermodynamic_force
        if thf is not None:
            self.thermodynamic_energy = thermodynamic_force_kernel(
                s.positions, thf.row(self.box), thf.values, thf.node_potential(), s.forces)

    def set_thermodynamic_force(self, values):
        """Replace the table of the thermodynamic force and re-evaluate the forces (the next
        half kick uses the new ones; the energy then includes the new potential)."""
        if self.thermodynamic_force is None:
            raise InputError("CoupledVerlet.set_thermodynamic_force: the integrator was made "
                             "without a thermodynamic_force")
        self.thermodynamic_force.set_values(values)
        self._forces()

    def _sweep(self):
        s, m = self.state, self.model
        coupled_sweep_kernel((s.positions, self.box.L, self.box.periodic_array),
                             (s.velocities, s.masses, s.tags, self.w, s.density, self.phi,
                              self.psi),
                             (self.nlist.nbr, self.nlist.count),
                             (m.r_cut, m.sdpd.kernel, m.sdpd.h, m.heat_capacity,
                              int(self.kind[0]), self.row[0], self.table[0]),
                             (self.dpde_sigma, self.eta, self.zeta, self.dt),
                             (self.seed, self.step_count), s.internal_energy, self.counts)

    # ------------------------------------------------------------------------------ step
    def step(self, nsteps=1):
        """Advance ``nsteps`` steps."""
        for _ in range(int(nsteps)):
            self._one_step()

    def _one_step(self):
        s, dt = self.state, self.dt
        if self.dpde_sigma > 0.0 or self.eta > 0.0:
            self._sweep()
        if self.thermostat is not None:
            fd_sweep(s.positions, s.velocities, 1.0 / s.masses, s.typeid, s.tags, self.box.L,
                     self.box.periodic_array, self.nlist.nbr, self.nlist.count, self.th,
                     self.thermostat.kT, dt, self.seed, self.step_count,
                     self.thermostat.gaussian, SHARDLOW_S1, False, self.nlist.schedule)
        # S_i = S(eps_i, rho_i) where w_i = 0, at every step as SPH does (same bits)
        self._entropy(s.internal_energy, s.entropy)
        inv_m = 1.0 / s.masses
        kick_rows(s.velocities, s.forces, inv_m, 0.5 * dt)
        q_old, w_old, a_old = self._q_old, self._w_old, self._a_old
        np.copyto(q_old, s.positions)
        np.copyto(w_old, self.w)
        np.multiply(s.masses, self.P, out=a_old)      # m P / rho^2, as (m P) / (rho rho)
        np.multiply(s.density, s.density, out=self._rho_sq)
        np.divide(a_old, self._rho_sq, out=a_old)
        drift_rows(s.positions, s.velocities, dt)
        perm = self._rebuild()
        if perm is not None:       # the state's fields (w among them) are permuted already
            s = self.state
            q_old, w_old, a_old = q_old[perm], w_old[perm], a_old[perm]
            self._q_old, self._w_old, self._a_old = q_old, w_old, a_old
            self.phi, self.P = self.phi[perm], self.P[perm]
            self.pvir, self.psi = self.pvir[perm], self.psi[perm]
            inv_m = 1.0 / s.masses
        particle_weights(s.positions, self.wrow, self.w)
        self._density()
        A, B, touched = self._A, self._B, self._touched
        self._increments(q_old, w_old, A, B, touched)
        eps = s.internal_energy
        pure = (w_old == 0.0) & (self.w == 0.0)
        nbad, first = isentropic_energy(s.entropy, s.density, s.masses, s.typeid, self.kind,
                                        self.row, self.table, ~pure, eps)
        if nbad:
            raise SimulationError(f"{nbad} SDPD particle(s) left the equation of state on "
                                  f"their isentrope (first: tag {int(s.tags[first])}); reduce "
                                  "the timestep", self.step_count + 1)
        mixed = (touched != 0) & ~pure
        if np.any(mixed):
            k = np.flatnonzero(mixed)
            e_star = eps.copy()
            e_star[k] = eps[k] + np.nan_to_num(a_old[k]) * A[k] + B[k]
            _, P_star = self._state_at(e_star + self.phi)
            a_star = s.masses[k] * P_star[k] / (s.density[k] * s.density[k])
            a0 = a_old[k]
            # a particle leaving w = 1 may have had no valid SDPD state there: first order
            a_mid = np.where(np.isfinite(a0), 0.5 * (a0 + a_star), a_star)
            eps[k] = eps[k] + a_mid * A[k] + B[k]
        self._pressures(where="step")
        self._forces()
        kick_rows(s.velocities, s.forces, inv_m, 0.5 * dt)
        self.step_count += 1

    # ------------------------------------------------------------------------ observables
    def energies(self) -> dict:
        """``kinetic``, ``potential`` (``sum w_ij U_ij``), ``internal`` (``sum eps_i``),
        ``thermodynamic`` (``sum_i phi_th(x_i)`` of the thermodynamic force, 0 without one)
        and ``total`` [energy]."""
        s = self.state
        kin = 0.5 * float(np.sum(s.masses[:, None] * s.velocities ** 2))
        internal = float(np.sum(s.internal_energy))
        th = float(self.thermodynamic_energy)
        return {"kinetic": kin, "potential": float(self.potential), "internal": internal,
                "thermodynamic": th, "total": kin + float(self.potential) + internal + th}

    def temperatures(self):
        """Per-particle internal temperatures ``(T^D, T^S, T)``: ``(eps_i - psi_i)/C`` (DPDE
        law), the SDPD law's ``T(eps_i + phi_i, rho_i)`` (NaN where invalid) and the blended
        ``1/T = w/T^D + (1 - w)/T^S`` of :mod:`dissipy.coupling.sweep`."""
        s = self.state
        T_sdpd, _ = self._state_at(s.internal_energy + self.phi)
        T_dpde = (s.internal_energy - self.psi) / self.model.heat_capacity
        with np.errstate(divide="ignore", invalid="ignore"):
            inv = np.where(self.w == 1.0, 1.0 / T_dpde, np.where(
                self.w == 0.0, 1.0 / T_sdpd, self.w / T_dpde + (1.0 - self.w) / T_sdpd))
        return T_dpde, T_sdpd, 1.0 / inv


class CoupledVerletIntegrator(Integrator):
    """:class:`CoupledVerlet` as a :class:`dissipy.Simulation` integrator
    (``dynamics.integrator = "coupled_verlet"``).

    The same step, the same bits: the :class:`CoupledVerlet` it holds (:attr:`engine`) makes
    it on ``sim.state`` with the simulation's neighbour list, seed and step (the noise is
    keyed on ``sim.step``, as :attr:`CoupledVerlet.step_count`), so ``Simulation.run`` gives
    the arrays of :meth:`CoupledVerlet.step` over the same steps. The simulation then adds
    the thermo columns, writers and checkpoints: the state fields (``internal_energy``,
    ``density``, ``resolution_weight``) go through :data:`dissipy.state.fields.FIELDS`;
    :meth:`state_dict` holds the sweep counters and ``E_0``, and the rest (``phi``, ``psi``,
    ``P``) is re-evaluated from the restored state (:meth:`CoupledVerlet.evaluate`).
    Serial, CPU, one particle type, a fully periodic box, no other pair forces, topology or
    modifiers (refused when the simulation is built).

    Parameters
    ----------
    timestep : float
        [time]
    model : CoupledModel
    thermostat, dpde_sigma, sdpd_viscosity, thermodynamic_force
        As :class:`CoupledVerlet`.
    temperature : float, optional
        Set the internal energies to this temperature when the simulation is built
        (:meth:`CoupledVerlet.attach`); None keeps the state's (a resumed run).
    """

    name = "coupled_verlet"

    def __init__(self, timestep, model, thermostat=None, dpde_sigma=0.0, sdpd_viscosity=None,
                 thermodynamic_force=None, temperature=None):
        super().__init__(timestep, thermostat)
        self.engine = CoupledVerlet(model, self.timestep, thermostat=thermostat,
                                    dpde_sigma=dpde_sigma, sdpd_viscosity=sdpd_viscosity,
                                    thermodynamic_force=thermodynamic_force)
        self.model = model
        self.stochastic = bool(thermostat is not None or self.engine.dpde_sigma > 0.0
                               or self.engine.eta > 0.0)
        self.temperature = (None if temperature is None
                            else v.positive_real("CoupledVerletIntegrator.temperature",
                                                 temperature))
        self.energy_reference = None

    # ---------------------------------------------------------------------- simulation hooks
    def attach(self, sim) -> None:
        """Validate the simulation's set-up and compile the model for its state."""
        cls = type(self).__name__
        if sim.forces:
            raise InputError(f"{cls}: the coupled model has its own pair forces (the DPDE "
                             "soft potential and the SDPD forces); give no other pair forces")
        if sim.modifiers:
            raise InputError(f"{cls}: modifiers (walls, body forces, reactions) are not "
                             f"coupled yet; got {[m.name for m in sim.modifiers]}")
        if sim.device != "cpu":
            raise InputError(f"{cls}: runs on the CPU only (device = {sim.device!r})",
                             param="device")
        super().attach(sim)
        self.engine.skin = sim.skin
        self.engine.setup(sim.state, sim.box)

    def cutoffs(self, sim) -> np.ndarray:
        """``(1, 1)``: the interaction range ``max(r_c, h)`` [length]."""
        return np.full((1, 1), self.model.range)

    def initial_forces(self, sim) -> None:
        """Weights, densities, internal energies (``temperature``), pressures, forces; E_0."""
        cls = type(self).__name__
        if sim.domain is not None or sim.bonded is not None or sim.shear is not None:
            raise InputError(f"{cls}: one process, no topology, no shear")
        self._sim = sim        # (a resumed run re-evaluates on the restored state)
        e = self.engine
        e.box, e.nlist, e.seed = sim.box, sim.nlist, sim.seed
        e._rebuild = self._rebuild_with_simulation
        self._follow(sim)
        self.engine.evaluate(self.temperature)
        self._publish(sim)
        self.energy_reference = self.total_energy(sim)

    def _follow(self, sim):
        """Point the engine at the simulation's state arrays and step (a list rebuild, a
        restored checkpoint or the user may give the simulation new arrays)."""
        self.engine.state, self.engine.step_count = sim.state, sim.step

    def _rebuild_with_simulation(self):
        """The simulation's list rebuild (no modifiers) in place of the engine's own; returns
        the permutation of the rows (new row of each old one) or None if no rebuild."""
        sim, e = self._sim, self.engine
        s = sim.state
        if not sim.nlist.needs_rebuild(s):
            return None
        tags = s.tags        # (the rows are permuted into new arrays)
        sim.update_neighbors(force=True)
        e.state = sim.state
        row = np.empty(int(tags.max()) + 1, np.int64)
        row[tags] = np.arange(tags.shape[0])
        return row[sim.state.tags]

    def _publish(self, sim):
        e = self.engine
        sim.potential_energy = float(e.potential) + float(e.thermodynamic_energy)
        sim.virial[0] = e.virial
        sim.virial[1] = e.virial
        sim.virial_has_thermostat = False

    def step(self, sim):
        """One :meth:`CoupledVerlet._one_step` (its class docstring gives the order)."""
        self._follow(sim)
        self.engine._one_step()
        self._publish(sim)

    # --------------------------------------------------------------------------- observables
    def total_energy(self, sim) -> float:
        """``E_kin + sum w_ij U_ij + sum eps_i + sum phi_th`` [energy]
        (:meth:`CoupledVerlet.energies`)."""
        return self.engine.energies()["total"]

    def internal_temperatures(self, sim) -> np.ndarray:
        """The blended per-particle temperatures ``T_i`` (:meth:`CoupledVerlet.temperatures`)."""
        return self.engine.temperatures()[2]

    def thermo_columns(self, sim) -> dict:
        """``E_internal``, ``E_total`` (kinetic + weighted pair + internal + thermodynamic
        force), ``E_drift`` (relative to step 0), ``T_int`` (mean blended ``T_i``),
        ``T_int_dpde`` and ``T_int_sdpd`` (mean over the pure regions, NaN if empty),
        ``n_dpde`` and ``n_sdpd`` (particles with ``w = 1`` and ``w = 0``), ``rho_mean``
        (mean kernel density of the particles with ``w < 1``)."""
        e = self.engine
        en = e.energies()
        T_d, T_s, T = e.temperatures()
        w = e.w
        pure_d, pure_s = w == 1.0, w == 0.0
        e0 = self.energy_reference

        def mean(x, mask):
            return float(np.mean(x[mask])) if np.any(mask) else float("nan")

        return {"E_internal": en["internal"], "E_total": en["total"],
                "E_drift": (en["total"] - e0) / abs(e0) if e0 else float("nan"),
                "T_int": float(np.mean(T)), "T_int_dpde": mean(T_d, pure_d),
                "T_int_sdpd": mean(T_s, pure_s), "n_dpde": int(pure_d.sum()),
                "n_sdpd": int(pure_s.sum()),
                "rho_mean": mean(sim.state.density, w < 1.0)}

    # ----------------------------------------------------------------------- persistence
    def to_dict(self) -> dict:
        """Plain-data description."""
        e = self.engine
        d = {"integrator": self.name, "timestep": self.timestep,
             "model": self.model.to_dict(), "dpde_sigma": e.dpde_sigma,
             "sdpd_viscosity": {"eta": e.eta, "zeta": e.zeta}}
        if self.thermostat is not None:
            d["thermostat"] = self.thermostat.to_dict()
        return d

    def state_dict(self) -> dict:
        """Arrays to continue exactly: the sweep counters and ``E_0``."""
        return {"counters": self.engine.counts.copy(),
                "energy_reference": np.array([np.nan if self.energy_reference is None
                                              else self.energy_reference])}

    def load_state_dict(self, d: dict) -> None:
        """Restore :meth:`state_dict`; re-evaluate the work arrays on the restored state."""
        self.engine.counts[:] = np.asarray(d["counters"], dtype=np.int64)
        e0 = float(np.asarray(d["energy_reference"]).ravel()[0])
        self.energy_reference = None if np.isnan(e0) else e0
        if self._sim is not None:
            self._follow(self._sim)
            self.engine.evaluate(None)
            self._publish(self._sim)

    _sim = None
