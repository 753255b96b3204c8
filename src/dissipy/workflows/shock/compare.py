"""The same piston shock in a fine-grained molecular reference, its DPDE model and plain DPD.

The case for DPDE (lecture by G. Stoltz; Stoltz, Europhys. Lett. 76, 849 (2006)) is that a
mesoparticle standing for a whole molecule must keep the molecule's internal degrees of
freedom somewhere: the work of a shock heats them in the molecular system, so a mesoscale
model without internal energies puts all of that heat into the centre-of-mass motion (too hot)
or, thermostatted, removes it (too cold). :func:`compare_shock` runs one piston shock, at the
same density, temperature and piston speed, in

``reference``
    the fine-grained liquid of flexible molecules of the parametrization
    (:mod:`dissipy.workflows.parametrize.reference`): sites with Lennard-Jones between molecules,
    harmonic bonds and angles inside, velocity Verlet (NVE) with the walls;
``dpde``
    its DPDE model from ``dissipy parametrize`` (one mesoparticle per molecule, the
    force-matched table potential, the internal state law, sigma, kappa; the parametrization's
    DPDE integrator), internal energies drawn canonically at ``T0``;
``dpd``
    plain DPD with the same potential: the Shardlow-split DPD thermostat at ``T0`` with
    ``gamma = sigma^2 / (2 T0)`` (the DPDE friction at ``T_i = T0``), the conventional
    isothermal DPD whose heat cannot be stored internally;
``conservative``
    the same potential and nothing else (velocity Verlet): no internal energy, no thermostat.

Protocol (all models; box ``length x cross_section``, periodic y and z, walls along x)::

    reference start   molecules (dissipy.molecules.molecular_liquid) filling the box, overlaps
                      relaxed, Langevin at T0 between two fixed walls (shock.equilibrate_steps),
                      total momentum removed
    mesoscale start   the molecules' centres of mass and centre-of-mass velocities of that
                      start (the same configuration), then shock.cg_equilibrate_steps of
                      Langevin at T0 between fixed walls (relaxes to the model's own structure),
                      total momentum removed; DPDE: internal energies canonical at T0
    shock             the lower wall becomes a piston at u_p, the upper one stays fixed;
                      profiles every shock.every reference steps (the same times in all)

Profiles: :func:`dissipy.analysis.profiles.bin_profile` for the mesoscale models and the
molecule-level :func:`dissipy.shock.molecular_profiles.molecular_profile` for the reference
(molecules by centre of mass: densities in molecules per volume, centre-of-mass flow and
kinetic temperature per direction, internal energy per molecule, the molecular ``P_xx``).
The internal temperature ``T_int`` of the reference and of DPDE is the same function of the
mean internal energy per molecule, ``T_law(eps)`` with the DPDE state law
(:func:`dissipy.shock.molecular_profiles.energy_temperature`); plain DPD and the
conservative model have none (NaN).

Analysis: :func:`dissipy.shock.analysis.analyze_shock` of each run (front track and shock
speed ``U_s``, upstream and downstream states with block errors, Rankine-Hugoniot
residuals). Outputs in the output directory (default ``out/<input name>``)::

    parametrization/        the chain's output when shock.parametrization is not given
    up_<u_p>/<model>/profiles/profile_<step>.csv   every run's profiles (dissipy plot reads them)
    up_<u_p>/reference_T_int_kinetic/profiles/     the reference's, T_int = 2 KE_int / dof
    comparison.json         settings, the CG model, every run's shock analysis
    comparison.md           the side-by-side table (U_s, downstream density, u, P_xx, T_kin,
                            T_xx, T_perp, T_int per model and piston speed)
    compare_profiles.png    number density, u_x, T_kin and T_int against x at a common time
    compare_spacetime.png   T_kin(x, t) per model (the front's slope is 1/U_s)

Python::

    from dissipy.workflows.shock.compare import compare_shock
    summary = compare_shock("examples/shock_reduced.toml")
"""

import json
import math
import time as _time
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ...config.errors import ConfigError, Problem
from ...config.toml_writer import dumps
from ...errors import InputError, SimulationError
from .compare_schema import MODELS, load_shock_compare, parametrize_config
from ...statelaws import IdealLaw
from ...statelaws.bose_einstein import BoseEinsteinLaw
from ...forces.styles.table import read_lammps_table
from ..parametrize.command import parametrize
from ..parametrize import chain
from ...forces.styles.lj import LennardJones
from ...dynamics.walls import Piston, Wall
from ...dynamics.integrators import LangevinBAOAB
from ...dynamics.minimize import relax_overlaps
from ...molecules.builders import molecular_liquid
from ..parametrize.chain import template_from_config
from ...simulation import Simulation
from ...state.box import Box
from ...molecules.observables import centres_of_mass
from ...state.state import State
from ...io import figures as fg
from ...io.profile_writer import profile_path, write_profile
from ...units import UnitSystem
from ...dynamics.integrators import VelocityVerlet
from ...shock.molecular_profiles import molecular_profile, molecule_data
from ...dynamics.dpde import DPDE_INTEGRATORS
from ...dynamics.integrators import Shardlow
from ...forces.dpde_thermostat import DPDEThermostat
from ...forces.thermostat import DPDThermostat
from ...state.builders import set_internal_temperature
from ...statelaws import StateLaws
from ...shock.molecular_profiles import with_energy_temperature
from ...analysis.profiles import bin_profile
from ...shock.analysis import analyze_shock
from ...shock.analysis import smooth_bins
from ..parametrize.command import prepare_output
from ...forces.styles.table import TabulatedPair

#: files that mark a directory as holding a comparison (refused without ``overwrite``)
OUTPUTS = ("comparison.json", "comparison.md", "compare_profiles.png")
#: sub-directory of the chain's output when the input gives no ``shock.parametrization``
PARAMETRIZATION_DIR = "parametrization"
#: the parametrize input written there (its text decides whether a later run may reuse it)
PARAMETRIZE_INPUT = "parametrize_input.toml"
#: labels of the models in tables and figures
LABELS = {"reference": "fine-grained reference", "dpde": "DPDE", "dpd": "DPD (isothermal)",
          "conservative": "conservative only"}
COLOURS = {"reference": "k", "dpde": "tab:red", "dpd": "tab:blue", "conservative": "tab:green"}
#: seed streams of the runs
_SEED_REF_BUILD, _SEED_REF_LANGEVIN, _SEED_CG_LANGEVIN, _SEED_DPDE, _SEED_DPD, _SEED_EINT = \
    range(6)


def _seed(seed: int, *stream) -> int:
    ss = np.random.SeedSequence([int(seed), *[int(s) for s in stream]])
    return int(ss.generate_state(1, np.uint32)[0])


# --------------------------------------------------------------------------- the CG model
@dataclass
class CGModel:
    """The mesoscale model of a ``dissipy parametrize`` output (its ``dpde_input.toml``).

    Attributes
    ----------
    directory : Path
    type_name : str
        The mesoparticle type.
    mass : float
        Mesoparticle (molecule) mass [mass].
    law : StateLaw
        The internal state law.
    table_file, keyword : str
        The tabulated pair potential (LAMMPS format) and its section.
    pair_r_cut : float
        Cut-off of the potential [length].
    sigma, kappa : float
        DPDE fluctuation magnitude and conductivity.
    thermostat_r_cut : float
        Cut-off of the DPDE pair terms [length].
    integrator : str
        The DPDE integrator of the parametrization (``dpde_metropolis``, ...).
    timestep : float
        [time]
    results : dict
        ``results.json`` of the output (empty if absent): uncertainties, checks.
    density : float or None
        Density of the parametrization's runs (``system.fill.density``) [1/length^3].
    """

    directory: Path
    type_name: str
    mass: float
    law: object
    table_file: str
    keyword: str
    pair_r_cut: float
    sigma: float
    kappa: float
    thermostat_r_cut: float
    integrator: str
    timestep: float
    results: dict = field(default_factory=dict)
    density: float | None = None

    def pair_force(self):
        """The fitted potential as a :class:`~dissipy.forces.TabulatedPair`."""

        f = TabulatedPair()
        f.params[(self.type_name, self.type_name)] = dict(file=self.table_file,
                                                          keyword=self.keyword,
                                                          r_cut=self.pair_r_cut)
        return f

    def to_dict(self) -> dict:
        """Plain data (comparison.json)."""
        r = self.results
        return {"directory": str(self.directory), "mass": self.mass,
                "state_law": _law_dict(self.law), "sigma": self.sigma,
                "sigma_error": (r.get("sigma") or [None, None])[1],
                "kappa": self.kappa, "kappa_determined": r.get("kappa_determined"),
                "thermostat_r_cut": self.thermostat_r_cut, "pair_r_cut": self.pair_r_cut,
                "integrator": self.integrator, "timestep": self.timestep,
                "tau_sigma_reference": r.get("tau_sigma_reference")}


def _law_dict(law) -> dict:
    return json.loads(json.dumps(law.to_dict(), default=float))


def law_from_dict(d: dict, where: str = "state_law"):
    """A state law from its ``to_dict`` / ``[system.state_law.<type>]`` table.

    ``{"law": "ideal", "heat_capacity": C}`` or ``{"law": "bose_einstein", "mode_energies":
    [...], "rotational_dof": r, "temperature_range": [lo, hi]}``.
    """

    kind = d.get("law") if isinstance(d, dict) else None
    try:
        if kind == "ideal":
            return IdealLaw(d["heat_capacity"])
        if kind == "bose_einstein":
            rng = d.get("temperature_range")
            return BoseEinsteinLaw(d["mode_energies"], d.get("rotational_dof", 0.0),
                                   None if rng is None else tuple(rng))
    except KeyError as exc:
        raise InputError(f"{where}: missing key {exc.args[0]!r} of the {kind!r} law") from None
    raise InputError(f"{where}.law = {kind!r}: the shock comparison reads the laws dissipy "
                     "parametrize writes, 'ideal' or 'bose_einstein'")


def load_cg_model(directory) -> CGModel:
    """Read the mesoscale model of a ``dissipy parametrize`` output directory.

    Reads ``dpde_input.toml`` (mass, state law, table potential, DPDE thermostat, integrator,
    timestep; the table file relative to it) and, if present, ``results.json``.

    Raises
    ------
    InputError
        Naming the file and the key that is missing or not understood.
    """
    d = Path(directory)
    path = d / "dpde_input.toml"
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError) as exc:
        raise InputError(f"{path}: cannot read the parametrization's DPDE input ({exc})") from None

    def get(*keys):
        node = data
        for k in keys:
            try:
                node = node[k]
            except (KeyError, IndexError, TypeError):
                raise InputError(f"{path}: missing {'.'.join(str(x) for x in keys)}; not a "
                                 "dpde_input.toml written by dissipy parametrize") from None
        return node

    types = get("system", "types")
    if len(types) != 1:
        raise InputError(f"{path}: system.types = {types!r}: expected one mesoparticle type")
    t = types[0]
    table = get("pair", "table", 0)
    table_file = Path(table.get("file", ""))
    if not table_file.is_absolute():
        table_file = d / table_file
    if not table_file.is_file():
        raise InputError(f"{path}: pair.table[0].file = {table.get('file')!r}: no such file "
                         f"({table_file})")
    th = get("dynamics", "thermostat", 0)
    results = {}
    if (d / "results.json").is_file():
        try:
            results = json.loads((d / "results.json").read_text(encoding="utf-8"))
        except (OSError, ValueError):
            results = {}
    law = law_from_dict(get("system", "state_law", t), f"{path}: system.state_law.{t}")
    pair_r_cut = table.get("r_cut")
    if pair_r_cut is None:
        pair_r_cut = read_lammps_table(str(table_file), get("pair", "table", 0, "keyword"))[0][-1]
    keyword = str(get("pair", "table", 0, "keyword"))
    model = CGModel(directory=d, type_name=t, mass=float(get("system", "masses", t)), law=law,
                    table_file=str(table_file), keyword=keyword, pair_r_cut=float(pair_r_cut),
                    sigma=float(get("dynamics", "thermostat", 0, "sigma")),
                    kappa=float(th.get("kappa", 0.0)), thermostat_r_cut=float(th.get("r_cut", 1.0)),
                    integrator=str(get("dynamics", "integrator")),
                    timestep=float(get("dynamics", "timestep")), results=results,
                    density=data.get("system", {}).get("fill", {}).get("density"))
    try:
        model.pair_force()
    except InputError as exc:
        raise InputError(f"{path}: pair.table[0]: {exc}") from None
    return model


def obtain_parametrization(cfg, outdir: Path, log=print) -> CGModel:
    """The CG model: reused from ``shock.parametrization``, or from a previous run of this
    comparison, or made by running ``dissipy parametrize`` (module docstring).

    Without ``shock.parametrization`` the chain runs in ``<outdir>/parametrization`` on the
    input's parametrize sections (written there as ``parametrize_input.toml``); a later
    comparison whose parametrize sections are the same reuses it (no chain run).
    """
    given = cfg.parametrization_dir()
    if given is not None:
        model = load_cg_model(given)
        log(f"parametrization: reusing {given}")
        return model

    d = outdir / PARAMETRIZATION_DIR
    text = dumps(cfg.parametrize_data(),
                 f"Parametrize sections of {cfg.source}, written by the shock comparison.\n"
                 "Its output in this directory is reused while these sections do not change.")
    previous = d / PARAMETRIZE_INPUT
    if (d / "dpde_input.toml").is_file() and previous.is_file() and \
            previous.read_text(encoding="utf-8") == text:
        log(f"parametrization: reusing {d} (same parametrize sections)")
        return load_cg_model(d)
    parametrize_config(cfg)  # the chain's sections validate before anything runs
    d.mkdir(parents=True, exist_ok=True)
    previous.write_text(text, encoding="utf-8")
    log(f"parametrization: running dissipy parametrize in {d}")
    try:
        parametrize(previous, output=d, overwrite=True, log=log,
                    check=cfg.shock.check_parametrization)
    except BaseException:
        previous.unlink(missing_ok=True)  # never reuse a broken output
        raise
    return load_cg_model(d)


def check_consistency(cfg, cg: CGModel) -> None:
    """Refuse a reused parametrization of another molecule (mass), or at another density."""
    mass = chain.template_from_config(cfg).mass
    problems = []
    if abs(cg.mass - mass) > 1e-9 * mass:
        problems.append(Problem("shock.parametrization", f"its mesoparticle mass {cg.mass:g} "
                                f"is not the mass {mass:g} of [molecule]: a parametrization of "
                                "another molecule", cfg.shock.parametrization))
    rho = cfg.reference.density
    if cg.density is not None and abs(cg.density - rho) > 1e-9 * rho:
        problems.append(Problem("shock.parametrization", f"made at density {cg.density:g}, "
                                f"not reference.density = {rho:g}", cfg.shock.parametrization))
    if problems:
        raise ConfigError(problems, cfg.source)


# --------------------------------------------------------------------------- the set-up
@dataclass
class ShockSetup:
    """Sizes, times and seeds shared by every model's run (from ``[shock]``)."""
    lengths: tuple          # (Lx, Ly, Lz) [length]
    n_molecules: int
    temperature: float      # T0
    dt_reference: float
    dt_cg: float
    every_reference: int    # steps between profiles
    every_cg: int
    n_outputs: int          # profiles after the first (t = 0)
    bin_width: float
    seed: int

    @property
    def density(self) -> float:
        """Molecules per volume."""
        return self.n_molecules / float(np.prod(self.lengths))

    @property
    def interval(self) -> float:
        """Time between profiles [time]."""
        return self.every_reference * self.dt_reference

    def to_dict(self) -> dict:
        """Plain data."""
        return {"lengths": list(self.lengths), "n_molecules": self.n_molecules,
                "density": self.density, "temperature": self.temperature,
                "dt_reference": self.dt_reference, "dt_cg": self.dt_cg,
                "every_reference": self.every_reference, "every_cg": self.every_cg,
                "output_interval": self.interval, "n_outputs": self.n_outputs,
                "run_time": self.n_outputs * self.interval, "bin_width": self.bin_width,
                "seed": self.seed}


def make_setup(cfg, cg: CGModel | None) -> ShockSetup:
    """The :class:`ShockSetup` of ``cfg``; every problem (with the CG model's cut-offs and
    timestep) in one :class:`ConfigError`."""
    s, r = cfg.shock, cfg.reference
    lengths = (float(s.length), float(s.cross_section[0]), float(s.cross_section[1]))
    volume = float(np.prod(lengths))
    n = s.n_molecules if s.n_molecules is not None else int(round(
        (s.density if s.density is not None else r.density) * volume))
    problems = []
    if n < 10:
        problems.append(Problem("shock.n_molecules", f"{n} molecules in the box: too few for a "
                                "profile (at least 10)", n))
    if s.cg_timestep is not None:
        dt_cg = s.cg_timestep
    elif cg is not None:
        dt_cg = cg.timestep
    else:  # the chain has not run yet: the timestep it will write
        dt_cg = cfg.dpde.timestep if cfg.dpde is not None else r.timestep
    every_cg = s.every * r.timestep / dt_cg
    if abs(every_cg - round(every_cg)) > 1e-6 * every_cg or round(every_cg) < 1:
        problems.append(Problem("shock.every", f"{s.every} steps of reference.timestep = "
                                f"{r.timestep:g} is not a whole number of mesoscale steps "
                                f"(timestep {dt_cg:g}: {every_cg:.6g}); choose shock.every or "
                                "shock.cg_timestep so that it is", s.every))
    if cg is not None:
        for what, cut in (("the fitted potential's r_cut", cg.pair_r_cut),
                          ("the DPDE thermostat's r_cut", cg.thermostat_r_cut),
                          ("shock.dpd.r_cut", s.dpd.r_cut or 0.0)):
            for k, edge in enumerate(lengths[1:]):
                if 2.0 * cut > edge:
                    problems.append(Problem(f"shock.cross_section[{k}]", f"shorter than twice "
                                            f"{what} ({cut:g}) of the model in {cg.directory}",
                                            edge))
    if problems:
        raise ConfigError(problems, cfg.source)
    steps = int(round(s.time / r.timestep))
    return ShockSetup(lengths=lengths, n_molecules=int(n),
                      temperature=float(s.temperature or r.temperature),
                      dt_reference=float(r.timestep), dt_cg=float(dt_cg),
                      every_reference=int(s.every), every_cg=int(round(every_cg)),
                      n_outputs=steps // s.every, bin_width=float(s.bin_width),
                      seed=int(s.seed))


# --------------------------------------------------------------------------- the runs
def _lennard_jones(cfg):
    """The intermolecular Lennard-Jones force of ``[reference]``."""
    lj = LennardJones()
    for e in cfg.reference.lj:
        lj.params[tuple(e.types)] = {"epsilon": e.epsilon, "sigma": e.sigma, "r_cut": e.r_cut}
    return lj


def _walls(u_piston=None):

    lo = Wall("lo", "x", 0.0, name="wall_lo") if u_piston is None else Piston(u_piston)
    return [lo, Wall("hi", "x", 0.0, name="wall_hi")]


def _remove_drift(state):
    m = state.masses
    state.velocities -= (m[:, None] * state.velocities).sum(axis=0) / m.sum()


def equilibrated_reference(cfg, setup: ShockSetup, log=print):
    """The molecular start: ``(state, box, topology)`` at rest, equilibrated at ``T0``.

    :func:`dissipy.molecules.builders.molecular_liquid` fills the box (centres of mass on a
    grid, at least half a grid spacing from the walls), overlaps are relaxed, then
    ``shock.equilibrate_steps`` Langevin steps (``reference.friction``) between two fixed
    walls; the total momentum is removed.
    """

    lx, ly, lz = setup.lengths
    state, built, topo = molecular_liquid(template_from_config(cfg), setup.n_molecules,
                                          setup.density, setup.temperature,
                                          _seed(setup.seed, _SEED_REF_BUILD),
                                          aspect=setup.lengths)
    box = Box(tuple(float(x) for x in built.lengths), periodic=(False, True, True))
    x = state.positions[:, 0]
    if x.min() < 0.0 or x.max() > box.lengths[0]:
        raise InputError(f"shock: the molecules built in a box of length {lx:g} reach outside "
                         f"it along x ([{x.min():.3g}, {x.max():.3g}]); use a longer "
                         "shock.length or fewer molecules")
    sim = Simulation(state, box, forces=[_lennard_jones(cfg)],
                     integrator=LangevinBAOAB(setup.dt_reference, kT=setup.temperature,
                                              gamma=cfg.reference.friction),
                     seed=_seed(setup.seed, _SEED_REF_LANGEVIN), skin=cfg.reference.skin,
                     topology=topo, modifiers=_walls())
    relax_overlaps(sim)
    steps = cfg.shock.equilibrate_steps
    t0 = _time.perf_counter()
    sim.run(steps)
    log(f"  reference start: {setup.n_molecules} molecules ({sim.state.n} sites) in "
        f"{lx:g} x {ly:g} x {lz:g}, {steps} Langevin steps at T0 = {setup.temperature:g} "
        f"({_time.perf_counter() - t0:.1f} s)")
    s = sim.state
    _remove_drift(s)
    return s, box, topo


def mapped_start(state, box, cg: CGModel):
    """Mesoparticles at the molecules' centres of mass with their velocities (a State)."""
    frame = centres_of_mass(state, box)
    n = len(frame.ids)
    return State(frame.positions.copy(), frame.velocities.copy(), np.full(n, cg.mass),
                 np.zeros(n, dtype=np.int32), [cg.type_name])


@dataclass
class RunResult:
    """One model's run: its profiles and how long it took.

    ``extra`` holds further profile series of the same run (the reference's profiles with the
    kinetic internal temperature as ``T_int``, key ``"T_int_kinetic"``), written next to the
    run's directory as ``<model>_<key>/profiles/``.
    """

    model: str
    u_piston: float
    profiles: list
    directory: Path
    wall_time: float
    steps: int
    failed: str | None = None
    extra: dict = field(default_factory=dict)


def _record(sim, profile_fn, setup, every, out_dir, label, log):
    """Run ``sim`` for the outputs of ``setup``; ``profile_fn(sim)`` returns ``{"main":
    Profile, <extra>: Profile, ...}`` at each output, all written as CSV files."""

    series = {}
    t0 = _time.perf_counter()
    failed = None
    for k in range(setup.n_outputs + 1):
        if k:
            try:
                sim.run(every)
            except SimulationError as exc:
                failed = str(exc)
                log(f"    {label}: stopped at step {sim.step}: {exc}")
                break
        for key, p in profile_fn(sim).items():
            d = out_dir if key == "main" else out_dir.parent / f"{out_dir.name}_{key}"
            if key not in series:
                (d / "profiles").mkdir(parents=True, exist_ok=True)
            series.setdefault(key, []).append(p)
            write_profile(profile_path(d, p.step), p)
    main = series.pop("main", [])
    return main, series, _time.perf_counter() - t0, failed


def run_reference(cfg, setup, start, u_piston, out_dir, law, log=print) -> RunResult:
    """The fine-grained shock from ``start`` (a copy is run): NVE with piston and far wall.

    Molecule-level profiles (:func:`~dissipy.shock.molecular_profiles.molecular_profile`)
    with ``T_int`` from the internal energy per molecule and ``law`` (written to
    ``out_dir``), and the same with the kinetic internal temperature (``extra
    ["T_int_kinetic"]``, written to ``<out_dir>_T_int_kinetic``).
    """

    state, box, topo = start
    sim = Simulation(state.copy(), box, forces=[_lennard_jones(cfg)],
                     integrator=VelocityVerlet(setup.dt_reference), skin=cfg.reference.skin,
                     topology=topo, modifiers=_walls(u_piston))

    def profile(s):
        data = molecule_data(s)
        return {t: molecular_profile(s, "x", bin_width=setup.bin_width, law=law, t_int=kind,
                                     data=data)
                for t, kind in (("main", "energy"), ("T_int_kinetic", "kinetic"))}

    profiles, extra, wall, failed = _record(sim, profile, setup, setup.every_reference,
                                            out_dir, "reference", log)
    return RunResult("reference", u_piston, profiles, out_dir, wall, sim.step, failed, extra)


def cg_start(cfg, setup, start, cg: CGModel, log=print):
    """The mesoscale start: mapped from the reference start, relaxed by Langevin at ``T0``
    between fixed walls (``shock.cg_equilibrate_steps``), at rest."""

    state, box, _ = start
    meso = mapped_start(state, box, cg)
    sim = Simulation(meso, box, forces=[cg.pair_force()],
                     integrator=LangevinBAOAB(setup.dt_cg, kT=setup.temperature,
                                              gamma=cg.mass / (25.0 * setup.dt_cg)),
                     seed=_seed(setup.seed, _SEED_CG_LANGEVIN), skin=0.3, modifiers=_walls())
    relax_overlaps(sim)
    sim.run(cfg.shock.cg_equilibrate_steps)
    s = sim.state
    _remove_drift(s)
    s.forces[:] = 0.0
    return s, box


def run_cg(kind: str, cfg, setup, start, cg: CGModel, u_piston, out_dir, log=print):
    """One mesoscale model (``dpde``, ``dpd`` or ``conservative``) from the mesoscale start."""
    state0, box = start
    state = state0.copy()
    t0 = setup.temperature
    dt = setup.dt_cg
    pair = cg.pair_force()
    seed = _seed(setup.seed, _SEED_DPDE if kind == "dpde" else _SEED_DPD, int(1000 * u_piston))
    if kind == "dpde":
        laws = StateLaws({cg.type_name: cg.law})
        set_internal_temperature(state, laws, t0, seed=_seed(setup.seed, _SEED_EINT))
        th = DPDEThermostat()
        th.params[(cg.type_name, cg.type_name)] = dict(sigma=cg.sigma, kappa=cg.kappa,
                                                       r_cut=cg.thermostat_r_cut)
        classes = {c.name: c for c in DPDE_INTEGRATORS}
        if cg.integrator not in classes:
            raise InputError(f"{cg.directory}/dpde_input.toml: dynamics.integrator = "
                             f"{cg.integrator!r}: expected one of {sorted(classes)}")
        integ = classes[cg.integrator](dt, th, laws)
    elif kind == "dpd":
        gamma = cfg.shock.dpd.gamma or cg.sigma ** 2 / (2.0 * t0)
        th = DPDThermostat(kT=t0)
        th.params[(cg.type_name, cg.type_name)] = dict(
            gamma=gamma, r_cut=cfg.shock.dpd.r_cut or cg.thermostat_r_cut)
        integ = Shardlow(dt, th)
    elif kind == "conservative":
        integ = VelocityVerlet(dt)
    else:
        raise InputError(f"model = {kind!r}: expected one of {list(MODELS)}")
    sim = Simulation(state, box, forces=[pair], integrator=integ, seed=seed, skin=0.3,
                     modifiers=_walls(u_piston))

    def profile(s):
        p = bin_profile(s, "x", bin_width=setup.bin_width)
        return {"main": with_energy_temperature(p, cg.law) if kind == "dpde" else p}

    profiles, extra, wall, failed = _record(sim, profile, setup, setup.every_cg, out_dir,
                                            kind, log)
    return RunResult(kind, u_piston, profiles, out_dir, wall, sim.step, failed, extra)


# --------------------------------------------------------------------------- analysis
def _analyze(profiles, u_piston, cfg):

    a = cfg.shock.analysis
    return analyze_shock(profiles, piston_velocity=u_piston, piston_position0=0.0,
                         smooth=a.smooth, t_min=a.t_min, piston_margin=a.piston_margin,
                         front_margin=a.front_margin, wall_margin=a.wall_margin,
                         n_blocks=a.n_blocks, exclude=a.exclude, hold=a.hold)


def analyse(run: RunResult, cfg) -> dict:
    """:func:`dissipy.shock.analysis.analyze_shock` of one run, as plain data.

    Adds the number densities (molecules per volume) ``n0``, ``n1``, the kinetic
    temperatures along the axis ``T_xx0``, ``T_xx1`` and across it ``T_perp0``, ``T_perp1``
    and, for the reference, the kinetic internal temperatures ``T_int_kinetic0``,
    ``T_int_kinetic1`` (the same analysis of its ``T_int_kinetic`` profiles), each with
    ``_err``. Returns ``{"failed": message}`` when no shock can be analysed.
    """
    if len(run.profiles) < 4:
        return {"failed": run.failed or "fewer than 4 profiles"}
    try:
        res = _analyze(run.profiles, run.u_piston, cfg)
    except InputError as exc:
        return {"failed": str(exc)}
    d = res.to_dict()
    out = {k: d[k] for k in d if not isinstance(d[k], (dict, list))}
    for k, st in ((0, res.upstream), (1, res.downstream)):
        out[f"n{k}"], out[f"n{k}_err"] = st.n, st.err("n")
        out[f"T_xx{k}"], out[f"T_xx{k}_err"] = st.T_axis, st.err("T_axis")
        out[f"T_perp{k}"], out[f"T_perp{k}_err"] = st.T_perp, st.err("T_perp")
    kin = run.extra.get("T_int_kinetic")
    if kin:
        try:
            rk = _analyze(kin[:len(run.profiles)], run.u_piston, cfg)
            for k, st in ((0, rk.upstream), (1, rk.downstream)):
                out[f"T_int_kinetic{k}"], out[f"T_int_kinetic{k}_err"] = st.T_int, st.err("T_int")
        except InputError:
            pass
    used = [t for t, u in zip(res.times, res.used) if u]
    out["t_first"], out["t_last"] = (float(used[0]), float(used[-1])) if used else (None, None)
    out["fronts"] = [[float(t), float(x)] for t, x in zip(res.times, res.fronts)]
    if run.failed:
        out["run_stopped"] = run.failed
    return json.loads(json.dumps(out, default=float))


# --------------------------------------------------------------------------- outputs


def _common_time(runs: dict, analyses: dict, requested):
    """Time of the side-by-side snapshot: ``requested``, else the last output that every
    model's analysis used (before a front nears the far wall), else the last output."""
    times = [p.time for p in next(iter(runs.values())).profiles]
    if requested is not None:
        return min(times, key=lambda t: abs(t - requested))
    last = [a.get("t_last") for a in analyses.values() if a.get("t_last") is not None]
    target = min(last) if last else times[-1]
    return min(times, key=lambda t: abs(t - target))


def _profile_at(run: RunResult, t):
    return min(run.profiles, key=lambda p: abs(p.time - t))


def _units(units) -> UnitSystem:
    return units if isinstance(units, UnitSystem) else UnitSystem(units or "reduced")


#: what each panel of compare_profiles.png draws (title, symbol, dimension, definition)
PROFILE_PANELS = (
    ("number density", "n", "1/length^3",
     "n: molecules (reference, by centre of mass) or mesoparticles (the models) per volume"),
    ("flow velocity", "u_x", "velocity",
     "u_x: mass-weighted mean velocity along the shock axis x"),
    ("kinetic temperature", "T_kin", "temperature",
     "T_kin: kinetic temperature in the bin's frame, (T_xx + T_yy + T_zz)/3 (solid), T_xx "
     "along the shock axis dotted"),
    ("internal temperature", "T_int", "temperature",
     "T_int: temperature of the mean internal energy per molecule with the DPDE state law, "
     "T_law(eps) (solid; reference and DPDE only: plain DPD and the conservative model have "
     "no internal energy); dashed: the reference's kinetic internal temperature 2 KE_int/dof"),
)


def profiles_figure(comparisons: list, setup: ShockSetup, smooth: int = 3, units="reduced"):
    """The figure of :func:`plot_profiles` (not written): one row per piston speed; number
    density, u_x, T_kin and T_int against x at the common time, one colour per model."""
    units = _units(units)
    length, time = units.label("length"), units.label("time")
    velocity = units.label("velocity")
    rows = len(comparisons)
    fig, flat = fg.figure(4 * rows, ncols=4, width=4.0, height=3.1)
    axes = [flat[4 * k:4 * k + 4] for k in range(rows)]
    clipped = {}

    def sm(y):
        return smooth_bins(y, smooth)

    for row, comp in zip(axes, comparisons):
        t = comp["time"]
        x_piston = comp["u_piston"] * t
        drawn = [[] for _ in row]  # the values of each panel inside its x range

        def draw(k, x, y, **kw):
            x, y = np.asarray(x, float), np.asarray(y, float)
            row[k].plot(x, y, **kw)
            drawn[k].append(y[(x >= x_piston) & (x <= setup.lengths[0])])

        for name, run in comp["runs"].items():
            p = _profile_at(run, t)
            c, lab = COLOURS[name], LABELS[name]
            draw(0, p.center, sm(p.number_density), color=c, label=lab)
            draw(1, p.center, sm(p.velocity[:, 0]), color=c)
            draw(2, p.center, sm(p.T_kin_mean), color=c)
            draw(2, p.center, sm(p.T_kin[:, 0]), color=c, ls=":", lw=0.8)
            if np.isfinite(p.T_int).any():
                draw(3, p.center, sm(p.T_int), color=c)
            if run.extra.get("T_int_kinetic"):
                pk = min(run.extra["T_int_kinetic"], key=lambda q: abs(q.time - t))
                draw(3, pk.center, sm(pk.T_int), color=c, ls="--", lw=0.9)
        for ax in row[2:]:
            ax.axhline(setup.temperature, color="0.6", ls="--", lw=0.8)
        for k, (ax, (title, symbol, dim, _)) in enumerate(zip(row, PROFILE_PANELS)):
            ax.set_title(f"{title}; u_p = {comp['u_piston']:g} {velocity}, t = {t:g} {time}",
                         fontsize=9)
            ax.set_xlabel(fg.axis_label("position along the shock axis x", length))
            ax.set_ylabel(fg.axis_label(symbol, units.label(dim)))
            ax.set_xlim(x_piston, setup.lengths[0])
            values = [v for v in drawn[k] if v.size]
            if k >= 2:
                values.append(np.array([setup.temperature]))
            if values:  # one sample of the panel's bins, all its curves together
                n_out = fg.set_robust_ylim(ax, np.concatenate(values), skip=0.0)
                if n_out:
                    key = f"{symbol} (u_p = {comp['u_piston']:g})"
                    clipped[key] = clipped.get(key, 0) + n_out
            if k == 3 and not drawn[3]:
                ax.text(0.5, 0.5, "no model with internal energies", ha="center",
                        va="center", transform=ax.transAxes, fontsize=8, color="0.4")
    handles, labels = axes[0][0].get_legend_handles_labels()
    if handles:
        fig.legend(handles, labels, loc="outside upper center", ncol=len(labels), fontsize=9)
    fg.add_caption(fig, [
        f"Units: {units.name} (k_B = 1). Profiles at the common time t of each piston speed "
        f"u_p, between the piston (x = u_p t) and the fixed wall (x = L_x = "
        f"{setup.lengths[0]:g} {length}); each curve a centred moving average over {smooth} "
        f"bins of {setup.bin_width:g} {length}. " + "; ".join(d for *_, d in PROFILE_PANELS)
        + f". Grey dashed line: the initial temperature T0 = {setup.temperature:g} "
        f"{units.label('temperature')}.",
        fg.clipped_note(clipped, samples="the bins drawn")])
    return fig


def plot_profiles(path: Path, comparisons: list, setup: ShockSetup, smooth: int = 3,
                  units="reduced") -> Path:
    """``compare_profiles.png``: :func:`profiles_figure` (each curve a centred moving average
    over ``smooth`` bins, :func:`dissipy.shock.analysis.smooth_bins`)."""
    return fg.save(profiles_figure(comparisons, setup, smooth, units), path, dpi=110)


def spacetime_figure(comparisons: list, units="reduced"):
    """The figure of :func:`plot_spacetime` (not written): ``T_kin(x, t)`` per model, one row
    per piston speed, one colour scale per row (robust limits)."""
    units = _units(units)
    length, time = units.label("length"), units.label("time")
    temperature = units.label("temperature")
    rows = len(comparisons)
    cols = max(len(c["runs"]) for c in comparisons)
    fig, flat = fg.figure(rows * cols, ncols=cols, width=3.6, height=3.2)
    clipped = {}
    for r, comp in enumerate(comparisons):
        row = flat[r * cols:(r + 1) * cols]
        maps = {n: np.stack([p.T_kin_mean for p in run.profiles])
                for n, run in comp["runs"].items()}
        limits = [lim for lim in (fg.robust_limits(m) for m in maps.values()) if lim]
        vmin = max(0.0, min(lim[0] for lim in limits)) if limits else 0.0
        vmax = max(lim[1] for lim in limits) if limits else 1.0
        im = None
        for ax, (name, run) in zip(row, comp["runs"].items()):
            t = np.array([p.time for p in run.profiles])
            half = 0.5 * (t[1] - t[0]) if t.size > 1 else 0.5
            t_edges = np.concatenate([[t[0] - half], 0.5 * (t[1:] + t[:-1]), [t[-1] + half]])
            im = ax.pcolormesh(run.profiles[0].edges, t_edges, maps[name], vmin=vmin,
                               vmax=vmax, cmap="inferno", shading="flat")
            m = maps[name][np.isfinite(maps[name])]
            n_out = int(np.count_nonzero((m < vmin) | (m > vmax)))
            if n_out:
                clipped[f"{LABELS[name]}, u_p = {comp['u_piston']:g}"] = n_out
            ax.set_title(f"{LABELS[name]}, u_p = {comp['u_piston']:g} "
                         f"{units.label('velocity')}", fontsize=9)
            ax.set_xlabel(fg.axis_label("x", length))
            ax.set_ylabel(fg.axis_label("t", time))
        for ax in row[len(comp["runs"]):]:
            ax.set_axis_off()
        if im is not None:
            fig.colorbar(im, ax=list(row), label=fg.axis_label("T_kin", temperature))
    fg.add_caption(fig, [
        f"Units: {units.name} (k_B = 1). T_kin(x, t): kinetic temperature in each bin's "
        "frame, (T_xx + T_yy + T_zz)/3, against the position x along the shock axis and the "
        "time t since the piston started; the front is the edge between the cold (upstream) "
        "and hot (downstream) regions, its slope dt/dx is 1/U_s (U_s: shock speed). Empty "
        "bins are white.",
        fg.clipped_note(clipped, fate="drawn in the end colours of the colour map")])
    return fig


def plot_spacetime(path: Path, comparisons: list, units="reduced") -> Path:
    """``compare_spacetime.png``: :func:`spacetime_figure`."""
    return fg.save(spacetime_figure(comparisons, units), path, dpi=100)


def _fmt(a: dict, key: str, digits: int = 3) -> str:
    x = a.get(key)
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "-"
    e = a.get(key + "_err")
    if e is None or not isinstance(e, (int, float)) or not math.isfinite(e) or e == 0:
        return f"{x:.{digits}g}"
    return f"{x:.{digits}g} ± {e:.1g}"


def comparison_markdown(summary: dict) -> str:
    """The table of ``comparison.md`` (one block per piston speed)."""
    st = summary["setup"]
    cg = summary["cg_model"]
    lines = [f"# Shock comparison: {summary['title']}", "",
             f"Input `{summary['input']}`; parametrization `{cg['directory']}` "
             f"(sigma = {cg['sigma']:.4g}, kappa = {cg['kappa']:.4g}, law "
             f"{cg['state_law']}).", "",
             f"Box {' x '.join(f'{x:g}' for x in st['lengths'])} (x: walls), "
             f"{st['n_molecules']} molecules (density {st['density']:.4g}), T0 = "
             f"{st['temperature']:g}; profiles every {st['output_interval']:g} time units up "
             f"to t = {st['run_time']:g}, bins {st['bin_width']:g}. Downstream state "
             "(index 1) between piston and front, upstream (0) ahead of it "
             "(dissipy.shock.analysis; errors: block standard errors over output times).",
             "", "T_int: temperature of the mean internal energy per molecule with the DPDE "
             "state law (reference: internal kinetic + intramolecular energy; DPDE: eps); "
             "'-' where the model has no internal energy. T_int,kin: the reference's "
             "kinetic internal temperature 2 KE_int / (3 n - 3) per molecule (equipartition; "
             "it does not count the strain energy that compression puts into the bonds, "
             "which T_int does). n: molecules per volume; T_xx along the shock axis, T_perp "
             "across it.", ""]
    head = ("| model | U_s | n1 | u1 | P_xx1 | T_kin1 | T_xx1 | T_perp1 | T_int1 | "
            "T_int,kin1 | P_xx0 | T_kin0 | wall time [s] |")
    for run in summary["runs"]:
        lines += [f"## u_p = {run['u_piston']:g}", "", head,
                  "|" + "---|" * (head.count("|") - 1)]
        for name, m in run["models"].items():
            a = m["analysis"]
            if "failed" in a:
                lines.append(f"| {LABELS[name]} | analysis failed: {a['failed'][:80]} |"
                             + " |" * 11)
                continue
            cells = [_fmt(a, k) for k in ("U_s", "n1", "u1", "P1", "T_kin1", "T_xx1",
                                           "T_perp1", "T_int1", "T_int_kinetic1", "P0",
                                           "T_kin0")]
            lines.append(f"| {LABELS[name]} | " + " | ".join(cells)
                         + f" | {m['wall_time']:.0f} |")
        lines.append("")
    if summary.get("warnings"):
        lines += ["## Warnings", ""] + [f"* {w}" for w in summary["warnings"]] + [""]
    if summary.get("notes"):
        lines += ["## Notes", ""] + [f"* {n}" for n in summary["notes"]] + [""]
    return "\n".join(lines)


NOTES = (
    "P_xx of the reference is the molecular pressure (centre-of-mass kinetic part + molecular "
    "virial); the mesoscale models' P_xx has the conservative virial of the fitted potential "
    "only (no thermostat forces). A force-matched pair potential is not fitted to the "
    "pressure, so P0 may differ between the reference and the mesoscale models; the jump "
    "P1 - P0 = rho0 U_s u_p follows from U_s.",
    "DPD (isothermal) thermostats every pair towards T0: the heat of the shock is removed, so "
    "its downstream T_kin stays near T0 and it has no T_int. The conservative-only model keeps "
    "the heat in the three centre-of-mass degrees of freedom per molecule.",
    "The reference's T_int (energy temperature, eps / C_int for the classical law) also counts "
    "the strain that intermolecular forces put into the bonds of compressed molecules, which "
    "the DPDE state law (a function of eps alone) reads as heat; T_int,kin (2 KE_int / dof) "
    "does not. Where the two differ downstream, the difference is that strain energy.",
)


def compare_shock(input_path, output_dir=None, overwrite: bool = False, overrides=(),
                  log=print) -> dict:
    """Run the shock in every model of ``[shock].models`` and compare them (module docstring).

    Parameters
    ----------
    input_path : path-like
        TOML input: the parametrize sections plus ``[shock]``
        (:mod:`dissipy.workflows.shock.compare_schema`, ``examples/shock_reduced.toml``).
    output_dir : path-like, optional
        Default ``out/<input name>``.
    overwrite : bool
        Replace a previous comparison in ``output_dir`` (a parametrization made there is
        reused while the input's parametrize sections do not change).
    overrides : sequence of str
        ``KEY.PATH=VALUE`` strings, as ``--set`` (e.g. ``"shock.time=4.0"``).
    log : callable
        Progress messages (``print``; pass ``lambda *a: None`` for none).

    Returns
    -------
    dict
        The summary written to ``comparison.json``: ``setup``, ``cg_model`` and per piston
        speed ``runs[k]["models"][name]["analysis"]`` (the shock analysis: ``U_s``, ``n1``,
        ``rho1``, ``u1``, ``P1``, ``T_kin1``, ``T_xx1``, ``T_perp1``, ``T_int1`` and upstream
        values, each with ``_err``), ``files``.

    Raises
    ------
    ConfigError
        Problems of the input (all of them), before anything runs.
    """
    t_start = _time.perf_counter()
    cfg = load_shock_compare(input_path, overrides)
    outdir = Path(output_dir) if output_dir is not None else Path("out") / Path(input_path).stem
    if cfg.parametrization_dir() is not None:
        cg = load_cg_model(cfg.parametrization_dir())
        check_consistency(cfg, cg)
        make_setup(cfg, cg)  # every problem before the directory is touched
    else:
        make_setup(cfg, None)
        parametrize_config(cfg)  # the chain's sections, before the directory is touched
    outdir = prepare_output(outdir, overwrite, cfg.source, OUTPUTS, "comparison")
    cg = obtain_parametrization(cfg, outdir, log)
    setup = make_setup(cfg, cg)
    warnings = []
    r = cfg.reference
    if abs(setup.density - r.density) > 0.01 * r.density:
        warnings.append(f"shock density {setup.density:.4g} differs from reference.density = "
                        f"{r.density:g}, the state point of the fitted potential")
    if abs(setup.temperature - r.temperature) > 1e-12:
        warnings.append(f"shock temperature {setup.temperature:g} differs from "
                        f"reference.temperature = {r.temperature:g}, the state point of the "
                        "fitted potential")
    for w in warnings:
        log(f"warning: {w}")
    models = list(cfg.shock.models)
    log(f"shock comparison: models {models}, u_p = {cfg.shock.velocities}, "
        f"{setup.n_outputs * setup.interval:g} time units each, output in {outdir}")
    start = equilibrated_reference(cfg, setup, log)
    meso = cg_start(cfg, setup, start, cg, log) if set(models) - {"reference"} else None
    comparisons, summary_runs = [], []
    for u in cfg.shock.velocities:
        runs, analyses = {}, {}
        for name in models:
            d = outdir / f"up_{u:g}" / name
            if name == "reference":
                run = run_reference(cfg, setup, start, u, d, cg.law, log)
            else:
                run = run_cg(name, cfg, setup, meso, cg, u, d, log)
            runs[name] = run
            analyses[name] = analyse(run, cfg)
            a = analyses[name]
            msg = (f"U_s = {_fmt(a, 'U_s')}, n1 = {_fmt(a, 'n1')}, T_kin1 = "
                   f"{_fmt(a, 'T_kin1')}, T_int1 = {_fmt(a, 'T_int1')}"
                   if "failed" not in a else f"analysis failed: {a['failed']}")
            log(f"  u_p = {u:g} {name}: {run.steps} steps in {run.wall_time:.1f} s; {msg}")
        t_common = _common_time(runs, analyses, cfg.shock.compare_time)
        comparisons.append({"u_piston": u, "time": t_common, "runs": runs})
        summary_runs.append({"u_piston": u, "compare_time": t_common,
                             "models": {n: {"analysis": analyses[n],
                                            "directory": str(runs[n].directory),
                                            "wall_time": runs[n].wall_time,
                                            "steps": runs[n].steps}
                                        for n in models}})
    files = [plot_profiles(outdir / "compare_profiles.png", comparisons, setup,
                           units=cfg.units),
             plot_spacetime(outdir / "compare_spacetime.png", comparisons, units=cfg.units)]
    summary = {"title": cfg.title, "input": str(input_path), "directory": str(outdir),
               "setup": setup.to_dict(), "cg_model": cg.to_dict(), "models": models,
               "runs": summary_runs, "warnings": warnings, "notes": list(NOTES),
               "wall_time": _time.perf_counter() - t_start}
    (outdir / "comparison.md").write_text(comparison_markdown(summary), encoding="utf-8")
    files += [outdir / "comparison.md", outdir / "comparison.json"]
    summary["files"] = [str(f) for f in files]
    (outdir / "comparison.json").write_text(json.dumps(summary, indent=2, default=float),
                                            encoding="utf-8")
    log(f"wrote {outdir / 'comparison.md'}, comparison.json and the figures "
        f"({summary['wall_time']:.0f} s in all)")
    return summary


__all__ = ["CGModel", "ShockSetup", "analyse", "compare_shock", "equilibrated_reference",
           "law_from_dict", "load_cg_model", "make_setup", "obtain_parametrization"]
