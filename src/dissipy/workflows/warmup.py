"""``dissipy warmup``: compile (or load from numba's on-disk cache) every kernel a run may use.

dissipy's kernels are ``numba.njit(cache=True)``: the first process that calls one compiles it
(seconds per kernel) and stores the machine code on disk; later processes load it (tens of
milliseconds). ``warmup`` builds and runs tiny simulations (a few dozen particles, 2-3 steps)
through the same objects a real run uses, so that every kernel is compiled for the argument
types a run passes, and the first real run starts at once. Groups (:data:`GROUPS`):

``dpd``
    velocity Verlet (NVE and with the DPD thermostat), Groot-Warren, Shardlow S1 and Peters'
    exact OU (``lie`` and ``strang`` splittings), Langevin BAOAB (one friction and one per type,
    Gaussian and uniform noise), with and without a perpendicular friction.
``pair_styles``
    soft, lj, exp6, table, alone and all together, with and without the thermostat in the
    force, and their configurational temperature (``T_conf``).
``dpde``
    DPDE Shardlow-like, Metropolized (with and without projection), SER and Verlet, each with
    the ideal, tabulated and Bose-Einstein state laws, with ``kappa = 0`` and ``kappa > 0``;
    equal and canonical internal energies; the DPDE thermo columns.
``molecules``
    the fine-grained molecular engine (harmonic bonds and angles, intramolecular exclusions)
    with velocity Verlet and Langevin, and the overlap relaxation (``relax_overlaps``).
``neighbor``
    the parallel neighbour-list build (used from 20 000 particles on) and a box with a
    non-periodic axis.
``threads``
    the threaded twins of the pair loops (``*_parallel``: force loop with and without the DPD
    thermostat, DPDE force loop, S1 and exact-OU sweeps, DPDE Shardlow-like and Metropolized
    sweeps, SER), which every run on a coloured grid uses from
    :data:`~dissipy.neighbor.verlet.PARALLEL_PAIR_MIN` particles on, on any thread count
    (the machine code serves any thread count).
``sdpd``
    SPH and SDPD (Shardlow-like, Metropolized, SER) with the ideal-gas, Tait, Mie-Gruneisen
    and free-energy-table equations of state, frozen walls and a body force, serial and
    threaded loops; the kernel density of the builders.
``run``
    the ``dissipy run`` path: an input file through the runner with every writer on (thermo,
    GSD, XYZ, g(r), checkpoint) and a ``--resume`` from its checkpoint, for DPD and DPDE.
``noise``
    the NumPy-facing noise arrays of :mod:`dissipy.random` (analysis and tests).

Nothing to compile (pure NumPy/SciPy): :class:`~dissipy.dynamics.EulerMaruyama`, the writers
and readers of :mod:`dissipy.io`, g(r), the molecule observables and normal modes, and the
force-matching and calibration code of :mod:`dissipy.parametrize` (which run the kernels of
the groups above: table pair style, Langevin, DPDE with the ideal law, the molecular engine).

The report counts the kernel signatures each group needed first (a kernel shared by several
groups is counted in the first), split into *compiled* (a cache miss: compiled now and written
to the cache; kernels called from other kernels are counted too) and *loaded* (a cache hit),
from numba's own per-dispatcher statistics. A second ``dissipy warmup`` compiles nothing.
"""

import contextlib
import os
import re
import sys
import tempfile
import textwrap
import time
from pathlib import Path

_ANSI = re.compile(r"\x1b\[[0-9;]*m")

GROUPS = ("dpd", "pair_styles", "dpde", "molecules", "neighbor", "threads", "shock", "sdpd",
          "run", "noise")

# ------------------------------------------------------------------------------ bookkeeping


def _dispatchers() -> dict:
    """``{"module.function": dispatcher}`` of every cached numba kernel of loaded dissipy modules."""
    from numba.core.caching import NullCache
    from numba.core.dispatcher import Dispatcher

    out = {}
    for modname, mod in list(sys.modules.items()):
        if mod is None or not (modname == "dissipy" or modname.startswith("dissipy.")):
            continue
        for attr, value in list(vars(mod).items()):
            if isinstance(value, Dispatcher) and not isinstance(value._cache, NullCache):
                if value.py_func.__module__ != modname:
                    continue  # an import of another module's kernel
                name = f"{modname.removeprefix('dissipy.')}.{attr}"
                out.setdefault(name, value)
    from ..kernels import BUILT

    for kernel in BUILT:  # the specialised kernels (dissipy.kernels), one name each
        func = kernel.py_func
        consts = ", ".join(f"{n.lower()}={c.cell_contents}" for n, c in
                           zip(func.__code__.co_freevars, func.__closure__ or ()))
        out.setdefault(f"{func.__module__.removeprefix('dissipy.')}.{func.__name__}({consts})",
                       kernel)
    return out


def _snapshot() -> dict:
    """``{kernel name: (signatures loaded from cache, signatures compiled)}``."""
    snap = {}
    for name, d in _dispatchers().items():
        try:
            st = d.stats
        except AttributeError:  # pragma: no cover - an uncached dispatcher
            continue
        snap[name] = (sum(st.cache_hits.values()), sum(st.cache_misses.values()))
    return snap


def _diff(before: dict, after: dict):
    loaded, compiled = {}, {}
    for name, (hits, misses) in after.items():
        h0, m0 = before.get(name, (0, 0))
        if hits > h0:
            loaded[name] = hits - h0
        if misses > m0:
            compiled[name] = misses - m0
    return loaded, compiled


def cache_location() -> dict:
    """Where numba keeps dissipy's compiled kernels.

    ``cache_dir``: ``numba.config.CACHE_DIR`` or the ``NUMBA_CACHE_DIR`` environment variable
    ("" when neither is set: numba then writes ``__pycache__`` next to each source file, or a
    user-wide folder if the package is read-only). ``paths``: the cache folders the kernels
    actually use (from numba's dispatchers).
    """
    import numba

    import dissipy
    from dissipy.dynamics import steps

    configured = numba.config.CACHE_DIR or os.environ.get("NUMBA_CACHE_DIR", "")
    paths = sorted({d.stats.cache_path for d in _dispatchers().values()}
                   or {steps.kick.stats.cache_path})
    try:
        common = os.path.commonpath(paths) if paths else ""
    except ValueError:  # different drives
        common = paths[0]
    package_dir = os.path.dirname(os.path.abspath(dissipy.__file__))
    return {"cache_dir": configured, "paths": paths, "common": common,
            "next_to_sources": bool(common) and os.path.abspath(common).startswith(package_dir)}


# ----------------------------------------------------------------------------- tiny systems
SEED = 12345
SOFT_A = 25.0


def _soft(types=("A",), r_cut=1.0):
    import dissipy as dp

    f = dp.forces.SoftRepulsion(types=list(types))
    f.params[(list(types), list(types))] = {"a": SOFT_A, "r_cut": r_cut}
    return f


def _dpd_thermostat(types=("A",), gamma_perp=0.0, noise="gaussian"):
    import dissipy as dp

    th = dp.forces.DPDThermostat(types=list(types), kT=1.0, noise=noise)
    th.params[(list(types), list(types))] = {"gamma": 4.5, "gamma_perp": gamma_perp, "r_cut": 1.0}
    return th


def _random_system(types=("A",), edge=3.0, density=3.0, temperature=1.0, periodic=(True,) * 3):
    import dissipy as dp

    box = dp.Box((edge, edge, edge), periodic=periodic)
    state = dp.random_state(box, density=density, types=list(types), temperature=temperature,
                            seed=SEED)
    return state, box


def _lattice_system(types=("A",), edge=3.0, cells=4, temperature=0.2, periodic=(True,) * 3):
    import dissipy as dp

    box = dp.Box((edge, edge, edge), periodic=periodic)
    state = dp.lattice_state(box, cells, "sc", types=list(types), temperature=temperature,
                             seed=SEED)
    return state, box


def _run(sim, steps=2, thermo=True):
    sim.run(steps)
    if thermo:
        sim.thermo()
    return sim


# ------------------------------------------------------------------------------------ groups


def _group_dpd(cases):
    import dissipy as dp

    D = dp.dynamics
    two = ("A", "B")

    def sim(integrator, types=("A",), forces=None):
        state, box = _random_system(types)
        return dp.Simulation(state, box, forces=[_soft(types)] if forces is None else forces,
                             integrator=integrator, seed=SEED)

    _run(sim(D.VelocityVerlet(0.01)))
    cases.append("velocity_verlet (NVE)")
    _run(sim(D.VelocityVerlet(0.01, thermostat=_dpd_thermostat())))
    cases.append("velocity_verlet + DPD thermostat")
    _run(sim(D.GrootWarren(0.04, thermostat=_dpd_thermostat())))
    _run(sim(D.GrootWarren(0.04, thermostat=_dpd_thermostat(gamma_perp=1.0, noise="uniform"))))
    cases.append("groot_warren (gamma_perp, uniform noise)")
    for cls in (D.Shardlow, D.PetersOU):
        for splitting in ("lie", "strang"):
            _run(sim(cls(0.04, _dpd_thermostat(), splitting=splitting)))
            _run(sim(cls(0.04, _dpd_thermostat(types=two, gamma_perp=1.0), splitting=splitting),
                     types=two))
            cases.append(f"{cls.name} {splitting}")
    # a pure thermostat (no conservative force)
    _run(sim(D.Shardlow(0.04, _dpd_thermostat()), forces=[]))
    _run(sim(D.LangevinBAOAB(0.01, kT=1.0, gamma=1.0)))
    _run(sim(D.LangevinBAOAB(0.01, kT=1.0, gamma={"A": 1.0, "B": 2.0}, noise="uniform"),
             types=two))
    cases.append("langevin (per-type gamma, uniform noise)")
    cases.append("euler_maruyama: pure NumPy, nothing to compile")


def _table_force(types=("A",)):
    import numpy as np

    import dissipy as dp

    r = np.linspace(0.05, 1.0, 40)
    u = 0.5 * SOFT_A * (1.0 - r) ** 2
    f = dp.forces.TabulatedPair(types=list(types))
    f.params[(list(types), list(types))] = {"r": r, "U": u, "F": SOFT_A * (1.0 - r)}
    return f


def _lj_force(types=("A",), r_cut=1.0):
    import dissipy as dp

    f = dp.forces.LennardJones(types=list(types))
    f.params[(list(types), list(types))] = {"epsilon": 1.0, "sigma": 0.45, "r_cut": r_cut}
    return f


def _exp6_force(types=("A",)):
    import dissipy as dp

    f = dp.forces.Exp6(types=list(types))
    f.params[(list(types), list(types))] = {"epsilon": 1.0, "alpha": 12.0, "r_m": 0.55, "r_cut": 1.0}
    return f


def _group_pair_styles(cases):
    import dissipy as dp

    D = dp.dynamics
    styles = {"soft": lambda: [_soft()], "lj": lambda: [_lj_force()],
              "exp6": lambda: [_exp6_force()], "table": lambda: [_table_force()],
              "soft+lj+exp6+table": lambda: [_soft(), _lj_force(), _exp6_force(),
                                             _table_force()]}
    for name, make in styles.items():
        for integrator in (D.VelocityVerlet(0.002),
                           D.GrootWarren(0.002, thermostat=_dpd_thermostat()),
                           D.Shardlow(0.002, _dpd_thermostat())):
            state, box = _lattice_system()
            _run(dp.Simulation(state, box, forces=make(), integrator=integrator, seed=SEED))
        cases.append(name)
    cases.append("T_conf, pressure (thermo)")


def _laws():
    import numpy as np

    import dissipy as dp

    L = dp.statelaws
    t = np.array([0.05, 0.2, 0.5, 1.0, 2.0, 4.0, 10.0, 30.0])
    return {"ideal": L.IdealLaw(heat_capacity=10.0),
            "tabulated": L.TabulatedLaw(t, 10.0 * t + 0.5 * t ** 2),
            "bose_einstein": L.BoseEinsteinLaw([0.5, 1.0, 2.0, 4.0], rotational_dof=3.0)}


def _dpde_sim(integrator_cls, law, kappa, projection=False, canonical=True, n_steps=2,
              edge=3.0):
    import dissipy as dp

    state, box = _random_system(edge=edge)
    laws = dp.statelaws.StateLaws({"A": law})
    dp.set_internal_temperature(state, laws, 1.0, seed=SEED if canonical else None)
    th = dp.forces.DPDEThermostat(types=["A"])
    th.params[("A", "A")] = {"sigma": 3.0, "kappa": kappa, "r_cut": 1.0}
    sim = dp.Simulation(state, box, forces=[_soft()], seed=SEED,
                        integrator=integrator_cls(0.01, th, laws, projection=projection))
    return _run(sim, n_steps)


def _group_dpde(cases):
    import dissipy as dp

    D = dp.dynamics
    laws = _laws()
    for cls in (D.DPDEShardlow, D.DPDEMetropolis, D.DPDESER, D.DPDEVerlet):
        for law_name, law in laws.items():
            for kappa in (0.0, 1.0):
                _dpde_sim(cls, law, kappa, canonical=law_name != "tabulated")
        _dpde_sim(cls, laws["ideal"], 1.0, projection=True)
        cases.append(f"{cls.name} ({', '.join(laws)}; kappa 0 and > 0; projection)")
    _dpde_sim(D.DPDEMetropolis, laws["ideal"], 1.0, canonical=False)
    cases.append("internal energies: canonical and equal; DPDE thermo columns")


def _group_molecules(cases):
    import math as m

    import dissipy as dp
    from dissipy.dynamics.minimize import relax_overlaps
    from dissipy.molecules import observables
    from dissipy.molecules.builders import molecular_liquid
    from dissipy.molecules.template import MoleculeTemplate

    r0, theta0 = 0.6, 109.0
    a = m.radians(theta0 / 2)
    tmpl = MoleculeTemplate(
        ["B", "A", "B"], [1.0, 2.0, 1.0],
        [[-r0 * m.sin(a), r0 * m.cos(a), 0.0], [0.0, 0.0, 0.0],
         [r0 * m.sin(a), r0 * m.cos(a), 0.0]],
        bonds=[(0, 1, "b"), (1, 2, "b")], angles=[(0, 1, 2, "a")],
        bond_params={"b": {"k": 200.0, "r0": r0}},
        angle_params={"a": {"k": 50.0, "theta0": theta0}})
    for integrator in (dp.dynamics.VelocityVerlet(0.002),
                       dp.dynamics.LangevinBAOAB(0.002, kT=1.5, gamma=1.0)):
        state, box, topo = molecular_liquid(tmpl, 27, 0.2, 1.5, SEED)
        lj = dp.forces.LennardJones()
        for pair in (("A", "A"), ("A", "B"), ("B", "B")):
            lj.params[pair] = {"epsilon": 1.0, "sigma": 0.9, "r_cut": 1.5}
        sim = dp.Simulation(state, box, forces=[lj], integrator=integrator, seed=SEED,
                            skin=0.3, topology=topo)
        relax_overlaps(sim, max_iterations=3)
        _run(sim)
        observables.molecule_observables(sim)  # pure NumPy
    cases.append("harmonic bonds + angles, exclusions (velocity_verlet, langevin)")
    cases.append("relax_overlaps")


@contextlib.contextmanager
def _parallel_list_build():
    from dissipy.neighbor import verlet

    old = verlet.PARALLEL_BUILD_MIN
    verlet.PARALLEL_BUILD_MIN = 0
    try:
        yield
    finally:
        verlet.PARALLEL_BUILD_MIN = old


def _group_neighbor(cases):
    import dissipy as dp

    with _parallel_list_build():
        state, box = _random_system()
        _run(dp.Simulation(state, box, forces=[_soft()], seed=SEED,
                           integrator=dp.dynamics.Shardlow(0.04, _dpd_thermostat())))
    cases.append("parallel list build (N >= 20000)")
    state, box = _lattice_system(edge=3.0, cells=4, periodic=(True, True, False))
    state.positions[:, 2] = 0.3 + 0.6 * state.positions[:, 2]  # away from the walls
    _run(dp.Simulation(state, box, forces=[_soft()], seed=SEED,
                       integrator=dp.dynamics.VelocityVerlet(0.002)))
    cases.append("non-periodic axis")


@contextlib.contextmanager
def _threaded_loops():
    """Make every coloured list use the threaded pair loops, whatever N and thread count."""
    from dissipy.neighbor import verlet

    old = verlet.NeighborList.threaded
    verlet.NeighborList.threaded = lambda self: self.colourable
    try:
        yield
    finally:
        verlet.NeighborList.threaded = old


def _group_threads(cases):
    import dissipy as dp
    from dissipy.statelaws import IdealLaw, StateLaws

    D = dp.dynamics
    with _threaded_loops():
        def sim(integrator):
            # edge 5: 3 cells of r_cut + skin per axis, the smallest colourable grid
            state, box = _random_system(edge=5.0)
            if getattr(integrator, "laws", None) is not None:
                dp.set_internal_temperature(state, integrator.laws, 1.0, seed=SEED)
            made = dp.Simulation(state, box, forces=[_soft()], integrator=integrator,
                                 seed=SEED)
            assert made.nlist.threaded()
            return made

        _run(sim(D.VelocityVerlet(0.01, thermostat=_dpd_thermostat())))
        for cls in (D.Shardlow, D.PetersOU):
            _run(sim(cls(0.04, _dpd_thermostat())))
        cases.append("threaded force loop and DPD sweeps (velocity_verlet, shardlow, peters)")
        laws = StateLaws({"A": IdealLaw(10.0)})
        for name in ("DPDEShardlow", "DPDEMetropolis", "DPDESER", "DPDEVerlet"):
            th = dp.forces.DPDEThermostat()
            th.params[("A", "A")] = {"sigma": 3.0, "kappa": 1.0, "r_cut": 1.0}
            _run(sim(getattr(D, name)(0.01, thermostat=th, laws=laws)))
        cases.append("threaded DPDE loops (shardlow-like, metropolis, ser, verlet)")


_RUN_INPUT = """
title = "dissipy warmup"
units = "reduced"
[system]
box = 3.0
types = ["A"]
[system.fill]
method = "random"
density = 3.0
{extra_fill}
[[pair.soft]]
types = ["A", "A"]
a = 25.0
r_cut = 1.0
[dynamics]
integrator = "{integrator}"
timestep = 0.01
temperature = 1.0
seed = 42
{dynamics}
[run]
steps = 2
check_every = 1
[output]
thermo = {{ every = 1 }}
trajectory = {{ every = 1 }}
xyz = {{ every = 1 }}
checkpoint = {{ every = 1 }}
rdf = {{ every = 1, r_max = 1.4, bins = 10 }}
"""

_RUN_CASES = {  # integrator: (more [system.fill] keys and tables, more [dynamics] keys)
    "shardlow": ("equilibrate_steps = 2", """
[[dynamics.thermostat]]
types = ["A", "A"]
gamma = 4.5
r_cut = 1.0"""),
    "dpde_metropolis": ("""internal_temperature = 1.5
[system.state_law.A]
law = "ideal"
heat_capacity = 10.0""", """projection = true
[[dynamics.thermostat]]
types = ["A", "A"]
sigma = 3.0
kappa = 1.0
r_cut = 1.0"""),
}


def _group_run(cases):
    from dissipy import runner
    from dissipy.config import load_text
    from dissipy.errors import SimulationError

    with tempfile.TemporaryDirectory(prefix="dissipy-warmup-") as tmp:
        for integrator, (extra_fill, dynamics) in _RUN_CASES.items():
            text = _RUN_INPUT.format(integrator=integrator, extra_fill=extra_fill,
                                     dynamics=dynamics)
            cfg = load_text(text, f"<warmup {integrator}>")
            out = Path(tmp) / integrator
            result = runner.start(cfg, out, overwrite=True)
            if result.exit_code != 0:
                raise SimulationError(f"warm-up run ({integrator}) failed: {result.message}")
            result = runner.resume(out, ["run.steps=3"])
            if result.exit_code != 0:
                raise SimulationError(f"warm-up resume ({integrator}) failed: {result.message}")
            cases.append(f"dissipy run + --resume ({integrator}; thermo, GSD, XYZ, g(r), "
                         f"checkpoint)")


def _group_noise(cases):
    import numpy as np

    from dissipy import random as rnd
    from dissipy.random.dpd_noise import dpd_pair_noise_array

    tags = np.arange(8)
    for gaussian in (True, False):
        rnd.pair_noise_array(1, rnd.STREAM_DPD_FORCE, 3, tags, tags[::-1] + 8, gaussian)
        rnd.particle_noise_array(1, rnd.STREAM_LANGEVIN, 3, tags, gaussian)
        dpd_pair_noise_array(1, rnd.STREAM_DPD_FORCE, 3, tags, tags + 8, gaussian)
    cases.append("pair/particle noise arrays (Philox, Ziggurat)")


def _group_shock(cases):
    import dissipy as dp
    from dissipy.reaction import Arrhenius, Reaction, ReactivePotential
    from dissipy.shock import Piston, Wall
    from dissipy.analysis.profiles import bin_profile
    from dissipy.statelaws import IdealLaw, StateLaws

    def sim(edge, modifiers, potential=True):
        state, box = _random_system(edge=edge, periodic=(False, True, True))
        laws = StateLaws({"A": IdealLaw(10.0)})
        dp.set_internal_temperature(state, laws, 1.0, seed=SEED)
        th = dp.forces.DPDEThermostat(types=["A"])
        th.params[("A", "A")] = {"sigma": 3.0, "kappa": 1.0, "r_cut": 1.0}
        return dp.Simulation(state, box, forces=[_soft()] if potential else [], seed=SEED,
                             integrator=dp.dynamics.DPDESER(0.01, th, laws),
                             modifiers=modifiers(state))

    def reactive(state):
        product = _soft()
        product.params[("A", "A")] = {"a": 15.0, "r_cut": 1.0}
        return [Wall("lo"), Wall("hi"), ReactivePotential(_soft(), product),
                Reaction(Arrhenius(1.0, 2.0, 1.0))]

    for edge in (3.0, 5.0):  # serial and (edge 5) colourable lists
        for threaded in (False, True):
            with (_threaded_loops() if threaded else contextlib.nullcontext()):
                s = _run(sim(edge, lambda st: [Piston(0.5), Wall("hi")]), 2)
                bin_profile(s, "x", bin_width=1.0)
                bin_profile(_run(sim(edge, reactive, potential=False), 2), "x", bin_width=1.0)
    cases.append("piston and walls, profiles (per-particle virial), reactive DPDE "
                 "(lambda-blended potential, Arrhenius), serial and threaded loops")


def _group_sdpd(cases):
    import numpy as np

    import dissipy as dp
    from dissipy import sdpd

    eos = {"ideal": sdpd.IdealGas(20.0, 1.0),
           "tait": sdpd.Tait(density=1.0, sound_speed=5.0, heat_capacity=20.0),
           "mie_gruneisen": sdpd.MieGruneisen(1.0, 25.0, 4.0, 0.5, 20.0),
           "table": sdpd.FreeEnergy(lambda rho, T: 20.0 * T * (1 - np.log(T)) + T * np.log(rho),
                                    rho_range=(0.5, 2.0), T_range=(0.2, 5.0),
                                    resolution=(16, 16))}
    def run(edge, law, cls):
        model = sdpd.SDPDModel(2.0, {"F": law, "W": law}, viscosity={"eta": 1.0, "zeta": 0.2},
                               frozen_types=["W"])
        box = dp.Box((edge,) * 3)
        state = sdpd.channel_state(box, model, 1.0, 1.0, 1.0, 1.5, seed=SEED)
        _run(dp.Simulation(state, box, integrator=cls(0.005, model), seed=SEED,
                           modifiers=[sdpd.BodyForce([0.1, 0, 0])]), 2)

    integrators = (sdpd.SPH, sdpd.SDPDShardlow, sdpd.SDPDMetropolis, sdpd.SDPDSER)
    for edge, threaded in ((6.0, False), (9.0, True)):  # serial; colourable, threaded
        with (_threaded_loops() if threaded else contextlib.nullcontext()):
            for law in eos.values():
                run(edge, law, sdpd.SDPDShardlow)
            for cls in integrators:
                run(edge, eos["tait"], cls)
                run(edge, eos["table"], cls)
    cases.append("SPH, SDPD Shardlow-like, Metropolized and SER; ideal, Tait, Mie-Gruneisen "
                 "and table equations of state; walls and body force; serial and threaded")


_RUNNERS = {"dpd": _group_dpd, "pair_styles": _group_pair_styles, "dpde": _group_dpde,
            "molecules": _group_molecules, "neighbor": _group_neighbor,
            "threads": _group_threads, "shock": _group_shock, "sdpd": _group_sdpd,
            "run": _group_run,
            "noise": _group_noise}
assert set(_RUNNERS) == set(GROUPS)


# ---------------------------------------------------------------------------------- driver


def _say(verbose, text):
    if verbose:
        print(text, flush=True)


def _group_in_process(name):
    """One group in a worker process: its report entry (printing nothing)."""
    report = warmup(verbose=False, groups=[name], quiet_errors=True)
    return report["groups"][name]


def warmup(verbose: bool = True, groups=None, jobs: int = 1, quiet_errors: bool = False) -> dict:
    """Compile, or load from numba's on-disk cache, every kernel a dissipy run may use.

    Parameters
    ----------
    verbose : bool
        Print one line per group (kernels compiled/loaded, seconds) and the cache folder.
    groups : sequence of str, optional
        A subset of :data:`GROUPS` (default: all, in that order).
    jobs : int
        Worker processes (``> 1``: the groups are compiled in parallel, each in its own
        process, and reported as they finish; the cache they fill is the same).
    quiet_errors : bool
        Do not print a failed group (its report entry has the error).

    Returns
    -------
    dict
        ``cache_dir`` (``NUMBA_CACHE_DIR``/``numba.config.CACHE_DIR``, "" if unset),
        ``cache_paths`` (the folders the kernels use), ``groups`` (per group: ``seconds``,
        ``compiled`` and ``loaded`` kernel signatures, ``kernels`` ``{name: count}`` of each,
        ``cases``, and ``error`` if it failed), ``compiled``, ``loaded``, ``seconds``,
        ``failed`` (names of the groups that raised) and ``ok``.
    """
    t_start = time.perf_counter()
    selected = list(GROUPS) if groups is None else [str(g) for g in groups]
    unknown = [g for g in selected if g not in _RUNNERS]
    if unknown:
        from ..errors import InputError

        raise InputError(f"warmup: unknown group(s) {unknown}; known: {list(GROUPS)}")
    import numpy as np

    where = cache_location()
    if where["cache_dir"]:
        _say(verbose, f"dissipy warmup: numba cache NUMBA_CACHE_DIR = {where['cache_dir']}")
    elif where["next_to_sources"]:
        _say(verbose, f"dissipy warmup: NUMBA_CACHE_DIR not set: numba caches the kernels "
                      f"next to the package sources, in __pycache__ folders under "
                      f"{where['common']}")
    else:
        _say(verbose, f"dissipy warmup: NUMBA_CACHE_DIR not set: numba caches the kernels "
                      f"in {where['common']}")
    report = {"cache_dir": where["cache_dir"], "cache_paths": where["paths"],
              "cache_common": where["common"], "groups": {}, "failed": []}
    total_c = total_l = 0
    for name, entry in _run_groups(selected, jobs, np):
        n_c, n_l = entry["compiled"], entry["loaded"]
        seconds, cases, error = entry["seconds"], entry["cases"], entry.get("error")
        compiled = entry["kernels"]["compiled"]
        if error:
            report["failed"].append(name)
        total_c += n_c
        total_l += n_l
        report["groups"][name] = entry
        _say(verbose, f"  {name:<12} {seconds:7.2f} s   {n_c:3d} compiled, {n_l:3d} loaded "
                      f"from cache")
        if verbose:
            for c in cases:
                print(f"      {c}")
            if compiled:
                print(textwrap.fill(", ".join(sorted(compiled)), width=96,
                                    initial_indent="      compiled: ",
                                    subsequent_indent=" " * 16))
        if error and not quiet_errors:
            if verbose:
                print(f"      FAILED: {error}", file=sys.stderr, flush=True)
            else:
                lines = [x.strip() for x in error.splitlines() if x.strip()]
                print(f"dissipy warmup: group {name} failed: {' / '.join(lines[:2])}",
                      file=sys.stderr, flush=True)
    where = cache_location()  # modules imported by the groups add their folders
    report.update(cache_paths=where["paths"], cache_common=where["common"], compiled=total_c,
                  loaded=total_l, seconds=time.perf_counter() - t_start,
                  ok=not report["failed"])
    _say(verbose, f"  {'total':<12} {report['seconds']:7.2f} s   {total_c:3d} compiled, "
                  f"{total_l:3d} loaded from cache")
    if total_c:
        _say(verbose, f"  the {total_c} compiled kernel signatures were written to the cache "
                      f"({where['common']}); the next process loads them")
    if report["failed"] and not quiet_errors:
        print(f"dissipy warmup: group(s) failed: {', '.join(report['failed'])}", file=sys.stderr)
    return report


def _run_one_group(name, np):
    cases = []
    before = _snapshot()
    t0 = time.perf_counter()
    error = None
    try:
        with np.errstate(all="ignore"):
            _RUNNERS[name](cases)
    except Exception as exc:  # noqa: BLE001 - report the group, go on with the others
        error = _ANSI.sub("", f"{type(exc).__name__}: {exc}")  # numba colours its errors
    loaded, compiled = _diff(before, _snapshot())
    entry = {"seconds": time.perf_counter() - t0, "compiled": sum(compiled.values()),
             "loaded": sum(loaded.values()),
             "kernels": {"compiled": compiled, "loaded": loaded}, "cases": cases}
    if error:
        entry["error"] = error
    return entry


def _run_groups(selected, jobs, np):
    """``(name, report entry)`` of each group: in this process, or in ``jobs`` workers
    (spawned: a fresh interpreter each, as a new run would be) as they finish."""
    if jobs <= 1 or len(selected) <= 1:
        for name in selected:
            yield name, _run_one_group(name, np)
        return
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor, as_completed

    # the costliest groups first, so that the workers finish together
    order = sorted(selected, key=lambda g: -_COST.get(g, 0))
    with ProcessPoolExecutor(max_workers=jobs,
                             mp_context=multiprocessing.get_context("spawn")) as pool:
        futures = {pool.submit(_group_in_process, name): name for name in order}
        for future in as_completed(futures):
            yield futures[future], future.result()


#: rough relative compile cost of each group (estimates, not measurements): only the order
#: in which the workers take the groups depends on it, the costliest first
_COST = {"sdpd": 90, "dpde": 80, "threads": 60, "pair_styles": 40, "shock": 40, "dpd": 30,
         "run": 20, "molecules": 20, "neighbor": 10, "noise": 5}


def main(quiet: bool = False, groups=None, jobs=None) -> int:
    """The ``dissipy warmup`` command: 0 when every group ran, 1 otherwise.

    ``jobs``: worker processes (default: one per core, at most 4).
    """
    if jobs is None:
        jobs = max(1, min(4, os.cpu_count() or 1))
    report = warmup(verbose=not quiet, groups=groups, jobs=jobs)
    return 0 if report["ok"] else 1


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main("--quiet" in sys.argv[1:]))

