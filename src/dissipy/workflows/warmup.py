"""``dissipy warmup``: compile (or load from numba's on-disk cache) every kernel a run may use.

dissipy's kernels are ``numba.njit(cache=True)``: the first process that calls one compiles it
(seconds per kernel) and stores the machine code on disk; later processes load it (tens of
milliseconds). ``warmup`` builds tiny simulations (a few dozen particles, 2 steps) from input
data, through the builders of ``dissipy run`` (:func:`dissipy.config.loader.validate`,
:func:`dissipy.config.build.build_simulation`), so that every kernel is compiled for the
argument types a run passes, and the first real run starts at once. The integrators come from
the input schema's registry, grouped by what they need. Groups (:data:`GROUPS`):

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
    with velocity Verlet and Langevin, and the overlap relaxation (``relax_overlaps``); it has
    no input-file form, so this group uses the Python API.
``neighbor``
    the parallel neighbour-list build (used from 20 000 particles on) and a box with a
    non-periodic axis.
``threads``
    the threaded twins of the pair loops (``*_parallel``: force loop with and without the DPD
    thermostat, DPDE force loop, S1 and exact-OU sweeps, DPDE Shardlow-like and Metropolized
    sweeps, SER), which every run on a coloured grid uses from
    :data:`~dissipy.neighbor.verlet.PARALLEL_PAIR_MIN` particles on: a system of that size
    selects them as any run does (the machine code serves any thread count).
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

import math
import multiprocessing
import os
import re
import sys
import tempfile
import textwrap
import time
import typing
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path

import numba
import numpy as np
from numba.core.caching import NullCache
from numba.core.dispatcher import Dispatcher

from .. import random as rnd
from .. import runner
from ..analysis.profiles import bin_profile
from ..config import schema
from ..config.build import build_simulation
from ..config.loader import load_text, validate
from ..dynamics import steps
from ..dynamics import registry
from ..dynamics.integrators import LangevinBAOAB, VelocityVerlet
from ..dynamics.minimize import relax_overlaps
from ..errors import InputError, SimulationError
from ..forces.styles.lj import LennardJones
from ..kernels import BUILT
from ..molecules import observables
from ..molecules.builders import molecular_liquid
from ..molecules.template import MoleculeTemplate
from ..neighbor.verlet import PARALLEL_BUILD_MIN, PARALLEL_PAIR_MIN
from ..random.dpd_noise import dpd_pair_noise_array
from ..simulation import Simulation

_ANSI = re.compile(r"\x1b\[[0-9;]*m")

GROUPS = ("dpd", "pair_styles", "dpde", "molecules", "neighbor", "threads", "shock", "sdpd",
          "run", "noise")

# ------------------------------------------------------------------------------ bookkeeping


def _dispatchers() -> dict:
    """``{"module.function": dispatcher}`` of every cached numba kernel of loaded dissipy modules."""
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
    configured = numba.config.CACHE_DIR or os.environ.get("NUMBA_CACHE_DIR", "")
    paths = sorted({d.stats.cache_path for d in _dispatchers().values()}
                   or {steps.kick.stats.cache_path})
    try:
        common = os.path.commonpath(paths) if paths else ""
    except ValueError:  # different drives
        common = paths[0]
    package_dir = str(Path(__file__).resolve().parents[1])
    return {"cache_dir": configured, "paths": paths, "common": common,
            "next_to_sources": bool(common) and os.path.abspath(common).startswith(package_dir)}


# ----------------------------------------------------------------------------- tiny inputs
# Every group below (but ``molecules`` and ``noise``) builds its simulations from input data
# through the builders of ``dissipy run`` (``config.loader.validate``, ``build_simulation``),
# so it compiles what an input file compiles; the integrators come from the one registry of
# ``dynamics.integrator`` names (:mod:`dissipy.dynamics.registry`), by group (what an input
# with them takes: DPD thermostat pairs, a Langevin friction, DPDE thermostat pairs and state
# laws, an SDPD model), so a newly registered scheme is warmed up without a change here.
SEED = 12345
SOFT = {"types": ["A", "A"], "a": 25.0, "r_cut": 1.0}
DPD_PAIR = {"types": ["A", "A"], "gamma": 4.5, "r_cut": 1.0}
DPDE_PAIR = {"types": ["A", "A"], "sigma": 3.0, "kappa": 1.0, "r_cut": 1.0}
#: edge of a box whose grid is coloured and holds at least PARALLEL_PAIR_MIN (1000)
#: particles at density 3: the threaded pair loops, as in every run of that size
THREADED_EDGE = 7.0
#: state laws of the DPDE group (one per kind of law the kernels dispatch on)
LAWS = {"ideal": {"law": "ideal", "heat_capacity": 10.0},
        "tabulated": {"law": "tabulated", "temperature": [0.05, 0.2, 0.5, 1.0, 2.0, 4.0, 10.0],
                      "energy": [0.5 + 10.0 * t + 0.5 * t * t
                                 for t in (0.05, 0.2, 0.5, 1.0, 2.0, 4.0, 10.0)]},
        "bose_einstein": {"law": "bose_einstein", "mode_energies": [0.5, 1.0, 2.0, 4.0],
                          "rotational_dof": 3.0}}
#: equations of state of the SDPD group (one per kind the kernels dispatch on)
EOS = {"ideal_gas": {"kind": "ideal_gas", "heat_capacity": 20.0, "gas_constant": 1.0},
       "tait": {"kind": "tait", "density": 1.0, "sound_speed": 5.0, "heat_capacity": 20.0},
       "mie_gruneisen": {"kind": "mie_gruneisen", "density": 1.0, "bulk_modulus": 25.0,
                         "exponent": 4.0, "gruneisen": 0.5, "heat_capacity": 20.0}}


def integrators(group: str) -> tuple:
    """The ``dynamics.integrator`` names of one registry group (``dpd``, ``langevin``,
    ``dpde``, ``sdpd``), in the registry's order."""
    return registry.names(group)


def _choices(name: str, key: str) -> tuple:
    """The values a ``Literal`` key of an integrator's ``[dynamics]`` may take (else ())."""
    field = schema.DYNAMICS_MODELS[name].model_fields.get(key)
    return typing.get_args(field.annotation) if field is not None else ()


def _input(dynamics: dict, edge: float = 3.0, pair=None, fill=None, types=("A",), **more):
    """A tiny input (``edge``^3 box of density 3, soft pairs) as the loader's dict."""
    data = {"title": "dissipy warmup", "units": "reduced",
            "system": {"box": edge, "types": list(types),
                       "fill": {**({} if "method" in (fill or {}) else
                                   {"method": "random", "density": 3.0}),
                                "temperature": 1.0, "seed": SEED, **(fill or {})}},
            "pair": {"soft": [SOFT]} if pair is None else pair,
            "dynamics": {"seed": SEED, "timestep": 0.01, "temperature": 1.0, **dynamics},
            "run": {"steps": 2}}
    for key, value in more.items():
        section, _, sub = key.partition("__")
        if sub:
            data.setdefault(section, {})[sub] = value
        else:
            data[section] = value
    return data


def _run(data, steps: int = 2, where: str = "<warmup>"):
    """Validate, build and run ``data`` as ``dissipy run`` would (no output files)."""
    sim = build_simulation(validate(data, where, ".", check_files=False))
    sim.run(steps)
    sim.thermo()
    return sim


def _dpd_variants(name):
    """``[dynamics]`` tables covering one DPD integrator's kernel choices."""
    out = [{"integrator": name, "thermostat": [DPD_PAIR]}]
    out += [{"integrator": name, "thermostat": [DPD_PAIR], "splitting": s}
            for s in _choices(name, "splitting")[1:]]
    out.append({"integrator": name, "noise": "uniform",
                "thermostat": [{**DPD_PAIR, "gamma_perp": 1.0}]})
    return out


def _dpde_variants(name, laws=LAWS):
    out = []
    for law in laws.values():
        for kappa in (0.0, 1.0):
            out.append(({"integrator": name, "thermostat": [{**DPDE_PAIR, "kappa": kappa}]},
                        {"A": law}))
    out.append(({"integrator": name, "thermostat": [DPDE_PAIR], "projection": True},
                {"A": LAWS["ideal"]}))
    return out


def _dpde_input(dynamics, laws, edge=3.0, **more):
    return _input(dynamics, edge, fill={"internal_temperature": 1.0},
                  system__state_law=laws, **more)


# ------------------------------------------------------------------------------------ groups
def _group_dpd(cases):
    for name in integrators("dpd"):
        for dynamics in _dpd_variants(name):
            _run(_input(dynamics))
        cases += [f"{name} {s}" for s in _choices(name, "splitting")] or [name]
    cases.append("gamma_perp and uniform noise (every DPD integrator)")
    _run(_input({"integrator": "shardlow", "thermostat": [DPD_PAIR]}, pair={}))
    cases.append("a thermostat alone (no conservative pair)")
    for name in integrators("langevin"):
        _run(_input({"integrator": name}))
        _run(_input({"integrator": name, "gamma": {"A": 1.0, "B": 2.0}, "noise": "uniform"},
                    types=("A", "B"), pair={"soft": [{**SOFT, "types": [["A", "B"], ["A", "B"]]}]}))
        cases.append(f"{name} (one friction and one per type; Gaussian and uniform noise)")
    cases.append("euler_maruyama (Python API only): pure NumPy, nothing to compile")


def _group_pair_styles(cases):
    # the soft and LJ force loops are specialised kernels; every other style, and any mix of
    # styles, goes through the generic loop, which holds every style's evaluator: these
    # four cover every force loop, with and without the thermostat in the force
    lj = {"types": ["A", "A"], "epsilon": 1.0, "sigma": 0.45, "r_cut": 1.0}
    exp6 = {"types": ["A", "A"], "epsilon": 1.0, "alpha": 12.0, "r_m": 0.55, "r_cut": 1.0}
    styles = {"soft": {"soft": [SOFT]}, "lj": {"lj": [lj]}, "exp6": {"exp6": [exp6]},
              "soft+lj+exp6": {"soft": [SOFT], "lj": [lj], "exp6": [exp6]}}
    for label, pair in styles.items():
        for name in ("velocity_verlet", "groot_warren", "shardlow"):
            _run(_input({"integrator": name, "timestep": 0.002, "thermostat": [DPD_PAIR]},
                        pair=pair, fill={"method": "lattice", "cells": 4, "lattice": "sc"}))
        _run(_input({"integrator": "velocity_verlet", "timestep": 0.002}, pair=pair,
                    fill={"method": "lattice", "cells": 4, "lattice": "sc"}))
        cases.append(label)
    cases.append("T_conf, pressure (thermo)")


def _group_dpde(cases):
    for name in integrators("dpde"):
        for dynamics, laws in _dpde_variants(name):
            _run(_dpde_input(dynamics, laws))
        cases.append(f"{name} ({', '.join(LAWS)}; kappa 0 and > 0; projection)")
    _run(_input({"integrator": "dpde_metropolis", "thermostat": [DPDE_PAIR]},
                fill={"internal_temperature": 1.0, "internal_distribution": "equal"},
                system__state_law={"A": LAWS["ideal"]}))
    cases.append("internal energies: canonical and equal; DPDE thermo columns")


def _group_molecules(cases):
    # the fine-grained molecular engine has no input-file form yet: built with the Python API
    r0, theta0 = 0.6, 109.0
    a = math.radians(theta0 / 2)
    tmpl = MoleculeTemplate(
        ["B", "A", "B"], [1.0, 2.0, 1.0],
        [[-r0 * math.sin(a), r0 * math.cos(a), 0.0], [0.0, 0.0, 0.0],
         [r0 * math.sin(a), r0 * math.cos(a), 0.0]],
        bonds=[(0, 1, "b"), (1, 2, "b")], angles=[(0, 1, 2, "a")],
        bond_params={"b": {"k": 200.0, "r0": r0}},
        angle_params={"a": {"k": 50.0, "theta0": theta0}})
    for integrator in (VelocityVerlet(0.002), LangevinBAOAB(0.002, kT=1.5, gamma=1.0)):
        state, box, topo = molecular_liquid(tmpl, 27, 0.2, 1.5, SEED)
        lj = LennardJones()
        for pair in (("A", "A"), ("A", "B"), ("B", "B")):
            lj.params[pair] = {"epsilon": 1.0, "sigma": 0.9, "r_cut": 1.5}
        sim = Simulation(state, box, forces=[lj], integrator=integrator, seed=SEED, skin=0.3,
                         topology=topo)
        relax_overlaps(sim, max_iterations=3)
        sim.run(2)
        sim.thermo()
        observables.molecule_observables(sim)  # pure NumPy
    cases.append("harmonic bonds + angles, exclusions (velocity_verlet, langevin)")
    cases.append("relax_overlaps")


def _group_neighbor(cases):
    # edge 19 at density 3: 20 577 particles, above PARALLEL_BUILD_MIN (the parallel build)
    assert 3.0 * 19.0 ** 3 >= PARALLEL_BUILD_MIN
    _run(_input({"integrator": "shardlow", "thermostat": [DPD_PAIR]}, edge=19.0), steps=1)
    cases.append(f"parallel list build (N >= {PARALLEL_BUILD_MIN})")
    _run(_input({"integrator": "velocity_verlet", "timestep": 0.002},
                fill={"method": "lattice", "cells": 4, "temperature": 0.2},
                system__periodic=[True, True, False]))
    cases.append("non-periodic axis")


def _group_threads(cases):
    # a coloured grid of >= PARALLEL_PAIR_MIN particles: the threaded twins of the pair
    # loops, chosen as in every run of that size
    assert 3.0 * THREADED_EDGE ** 3 >= PARALLEL_PAIR_MIN
    edge = THREADED_EDGE
    sim = _run(_input({"integrator": "velocity_verlet", "thermostat": [DPD_PAIR]}, edge))
    if not sim.nlist.threaded():
        raise SimulationError("warmup: the threaded-loop system is not threaded")
    for name in integrators("dpd"):
        _run(_input({"integrator": name, "thermostat": [DPD_PAIR]}, edge))
    cases.append(f"threaded force loop and DPD sweeps ({', '.join(integrators('dpd'))})")
    for name in integrators("dpde"):
        _run(_dpde_input({"integrator": name, "thermostat": [DPDE_PAIR]},
                         {"A": LAWS["ideal"]}, edge))
    cases.append(f"threaded DPDE loops ({', '.join(integrators('dpde'))})")


def _group_shock(cases):
    def shock(edge, **more):
        return _dpde_input({"integrator": "dpde_ser", "thermostat": [DPDE_PAIR]},
                           {"A": LAWS["ideal"]}, edge,
                           system__periodic=[False, True, True], **more)

    reaction = {"prefactor": 1.0, "activation_energy": 2.0, "heat": 1.0,
                "reactant": {"soft": [SOFT]}, "product": {"soft": [{**SOFT, "a": 15.0}]}}
    for edge in (3.0, THREADED_EDGE):  # serial and threaded loops
        s = _run(shock(edge, walls=[{"side": "lo", "velocity": 0.5}, {"side": "hi"}]))
        bin_profile(s, "x", bin_width=1.0)
        s = _run(shock(edge, pair={}, reaction=reaction,
                       walls=[{"side": "lo"}, {"side": "hi"}]))
        bin_profile(s, "x", bin_width=1.0)
    cases.append("piston and walls, profiles (per-particle virial), reactive DPDE "
                 "(lambda-blended potential, Arrhenius), serial and threaded loops")


def _sdpd_input(name, eos, edge):
    dynamics = {"integrator": name, "timestep": 0.005, "seed": SEED}
    model = {"frozen_types": ["W"], "eos": {"F": eos, "W": eos}, "smoothing_length": 1.5,
             **({} if name == "sph" else {"viscosity": {"eta": 1.0, "zeta": 0.2}})}
    return {"title": "dissipy warmup", "units": "reduced",
            "system": {"box": edge, "types": ["F", "W"],
                       "sdpd_fluid": {"density": 1.0, "particle_mass": 1.0, "temperature": 1.0,
                                      "seed": SEED, "wall": {"thickness": 1.5, "type": "W"}}},
            "sdpd": model, "dynamics": dynamics, "run": {"steps": 2},
            "body_forces": [{"acceleration": [0.1, 0.0, 0.0], "types": ["F"]}]}


def _sdpd_table():
    t = [0.2 * 1.3 ** k for k in range(8)]
    rho = [0.5 + 0.25 * k for k in range(7)]
    f = [[20.0 * T * (1.0 - math.log(T)) + T * math.log(r) for T in t] for r in rho]
    return {"kind": "table", "rho_grid": rho, "T_grid": t, "f_values": f,
            "resolution": [16, 16]}


def _group_sdpd(cases):
    eos = {**EOS, "table": _sdpd_table()}
    for edge in (6.0, 9.0):  # serial; coloured and threaded
        for law in eos.values():
            _run(_sdpd_input("sdpd_shardlow", law, edge))
        for name in integrators("sdpd"):
            _run(_sdpd_input(name, eos["tait"], edge))
            _run(_sdpd_input(name, eos["table"], edge))
    cases.append(f"{', '.join(integrators('sdpd'))}; {', '.join(eos)} equations of state; "
                 "walls and body force; serial and threaded")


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
    tags = np.arange(8)
    for gaussian in (True, False):
        rnd.pair_noise_array(1, rnd.STREAM_DPD_FORCE, 3, tags, tags[::-1] + 8, gaussian)
        rnd.particle_noise_array(1, rnd.STREAM_LANGEVIN, 3, tags, gaussian)
        dpd_pair_noise_array(1, rnd.STREAM_DPD_FORCE, 3, tags, tags + 8, gaussian)
    cases.append("pair/particle noise arrays (Philox, Ziggurat)")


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
        raise InputError(f"warmup: unknown group(s) {unknown}; known: {list(GROUPS)}")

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

