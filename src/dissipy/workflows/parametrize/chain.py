"""The whole parametrization chain, from a fine-grained molecular model to a DPDE input.

Order (lecture by G. Stoltz, "Parametrization of DPDE": masses, microscopic state law,
effective potential, fluctuation magnitude, thermal conductivity, cut-offs)::

    1. mass        M = sum of the site masses of one molecule
    2. state law   normal modes of one molecule (mass-weighted Hessian) -> classical law
                   eps = C_int T (what the reference samples) and Bose-Einstein law (hbar)
    3. potential   Langevin reference at T, centre-of-mass frames -> force matching -> table
    4. sigma       reference two-temperature relaxation (replicas) -> tau_ref;
                   DPDE runs at a few sigma -> tau(sigma) = a sigma^b -> sigma
    5. kappa       reference two-halves relaxation -> slow time tau_ref; DPDE with sigma at a
                   few kappa -> 1/tau = 1/tau_0 + c kappa -> kappa (or "not determined")
    6. input       dpde_input.toml (+ cg_potential.table) for ``dissipy run``, which is run
                   once as a check of the two-temperature relaxation time

DPDE internal energy and the classical law: with ``s(eps) = C ln eps`` the equilibrium law
of a mesoparticle's ``eps`` is ``Gamma(C + 1, T)`` (mean ``(C + 1) T``), so the mesoscale law
takes ``C = C_int - 1`` for the internal energy to have the reference's mean ``C_int T`` and
heat capacity ``C_int`` (see :mod:`dissipy.statelaws.ideal`).
"""

import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ...errors import InputError
from ...molecules import modes as modes_mod
from ...molecules.template import MoleculeTemplate
from ...statelaws.ideal import IdealLaw
from . import calibrate as cal
from . import distributed as dist
from . import reference as ref
from ...parametrize.force_matching import force_match
from ...parametrize.relaxation import fit_relaxation
from ...io.thermo_csv import read_thermo

TABLE_FILE = "cg_potential.table"
TABLE_KEYWORD = "CG"
TYPE_NAME = "M"


@dataclass
class ChainResult:
    """Everything the chain measured and fitted (see :func:`run_chain`)."""
    mass: float
    modes: object
    heat_capacity: float                 # C_int [k_B], classical, of the reference
    law: object                          # mesoscale law of the DPDE input
    quantum_law: object | None
    equilibrium: object                  # reference.EquilibriumData
    force_match: object
    sigma_reference: list                # RelaxationCurve replicas
    sigma_reference_fit: object
    sigma: object                        # calibrate.Calibration
    sigma_dpde: list                     # DPDE curves at the fitted sigma
    kappa_reference: list = field(default_factory=list)
    kappa_reference_fit: object | None = None
    kappa: object | None = None
    kappa_dpde: list = field(default_factory=list)
    check: dict = field(default_factory=dict)
    files: dict = field(default_factory=dict)
    #: whether the DPDE runs of each stage ran distributed (``{"sigma": bool, "kappa":
    #: bool}``; all False on one process); not part of the results, which do not depend on it
    distributed: dict = field(default_factory=dict)


def template_from_config(cfg) -> MoleculeTemplate:
    """The molecule of the ``[molecule]`` table."""
    return MoleculeTemplate.from_dict(cfg.molecule.model_dump())


def mesoscale_law(cfg, modes, heat_capacity):
    """The DPDE state law (module docstring) and the Bose-Einstein law (or None)."""
    quantum = None
    if cfg.state_law.hbar is not None:
        quantum = modes_mod.bose_einstein_law(modes, cfg.state_law.hbar)
    if cfg.state_law.mesoscale == "bose_einstein":
        return quantum, quantum
    if heat_capacity <= 1.0:
        raise InputError(f"molecule: classical internal heat capacity C_int = {heat_capacity} "
                         "k_B; DPDE's ideal law needs C_int > 1 (C = C_int - 1 > 0); a molecule "
                         "with internal degrees of freedom has at least two sites")
    return IdealLaw(heat_capacity - 1.0), quantum


def _modes(cfg, template):
    b, bt, bp, a, at, ap = template.bonded_arrays()
    modes = modes_mod.modes_of_molecule(template.positions, template.masses, b, bt, bp,
                                        a, at, ap)
    if cfg.state_law.frequencies is not None:
        given = np.sort(np.asarray(cfg.state_law.frequencies, dtype=float))
        if given.size != modes.n_vibrational:
            raise InputError(f"state_law.frequencies: {given.size} values, but the molecule "
                             f"has {modes.n_vibrational} vibrational modes")
        modes.frequencies = given
    return modes


#: default lower end of the fitted range: this quantile of the nearest-neighbour distances
NEAREST_QUANTILE = 1e-3


def default_r_min(eq, quantile: float = NEAREST_QUANTILE) -> float:
    """Lower end of the force-matching basis when ``force_matching.r_min`` is not set.

    The ``quantile`` of the centre-of-mass nearest-neighbour distances over all frames: the
    basis starts where pairs are sampled often enough to fix the force (at the very smallest
    distance a B-spline coefficient rests on a handful of pairs); the rarer closer pairs
    enter the fit through the force's linear continuation below it
    (:func:`dissipy.parametrize.force_matching.force_match`).
    """
    # lazy: scipy takes ~0.3 s to import; only this function needs it
    from scipy.spatial import cKDTree

    L = np.asarray(eq.box.lengths)
    nearest = []
    for q in eq.positions:
        tree = cKDTree(np.mod(q, L), boxsize=L)
        d, _ = tree.query(np.mod(q, L), k=2)
        nearest.append(d[:, 1])
    return float(np.quantile(np.concatenate(nearest), quantile))


def _stage(what, func, *args, **kw):
    """``func(*args, **kw)``; an InputError (e.g. a curve that does not relax) names the stage."""
    try:
        return func(*args, **kw)
    except InputError as exc:
        raise InputError(f"{what}: {exc}; more molecules, replicas or steps in that section "
                         "would give a resolvable relaxation") from None


def _replicas(make, count, seed0, comm=None, distributed=False):
    """``count`` replicas ``make(seed, comm_or_None)``, seeds ``seed0 + 1000 r``
    (:func:`dissipy.workflows.parametrize.distributed.replicas`)."""
    return dist.replicas(comm, make, count, seed0, distributed)


def _where(comm, model, stage, log) -> bool:
    """Whether the DPDE runs of ``stage`` run distributed over ``comm`` (logged)."""
    if comm is None:
        return False
    ok, why = cal.decomposes(model, comm)
    if ok:
        log(f"      {stage}: every DPDE run on all {comm.size} processes, one run at a time")
    else:
        log(f"      {stage}: the DPDE box is too small to cut over {comm.size} processes "
            f"({why}); each DPDE replica runs on one process")
    return ok


def _half_edges(n, density, aspect):
    volume = n / density
    scale = (volume / float(np.prod(aspect))) ** (1.0 / 3.0)
    return 0.5 * scale * min(aspect)


def check_sizes(cfg) -> None:
    """Refuse, before any run, cut-offs longer than half a box edge of any of the runs."""
    r, d, k = cfg.reference, cfg.dpde, cfg.kappa
    aspect = tuple(k.aspect) if k.enabled else (1.0, 1.0, 1.0)
    problems = []
    boxes = [("reference", r.n_molecules, "reference.n_molecules", (1.0, 1.0, 1.0)),
             ("reference", r.n_molecules, "reference.n_molecules", aspect)]
    n_meso = d.n_particles or r.n_molecules
    for what, cut in ([(f"reference.lj[{i}].r_cut", e.r_cut) for i, e in enumerate(r.lj)]):
        for _, n, key, asp in boxes:
            half = _half_edges(n, r.density, asp)
            if cut > half:
                problems.append(f"{what} = {cut} is longer than half the shortest edge "
                                f"({half:.4g}) of the reference box with {key} = {n} at "
                                f"density {r.density}, aspect {list(asp)}")
    cuts = [("force_matching.r_max", cfg.force_matching.r_max)]
    if d.r_cut is not None:
        cuts.append(("dpde.r_cut", d.r_cut))
    for what, cut in cuts:
        for asp in {(1.0, 1.0, 1.0), aspect}:
            for n, key in {(r.n_molecules, "reference.n_molecules"),
                           (n_meso, "dpde.n_particles")}:
                half = _half_edges(n, r.density, asp)
                if cut > half:
                    problems.append(f"{what} = {cut} is longer than half the shortest edge "
                                    f"({half:.4g}) of the box with {key} = {n} at density "
                                    f"{r.density}, aspect {list(asp)}; use more molecules "
                                    "or a shorter cut-off")
    if problems:
        raise InputError("; ".join(dict.fromkeys(problems)))


def run_chain(cfg, outdir, log=print, comm=None) -> ChainResult:
    """Run steps 1-6 of the module docstring; write the files into ``outdir``.

    ``comm``: the communicator of ``mpiexec -n P`` (every rank calls this function, rank 0
    writes the files): the work is shared as :mod:`.distributed` says, and the result is
    that of one process, bit for bit, on every rank. The molecule, its normal modes and the
    state law are computed on every rank (small, the same arithmetic); the calibrations
    run on every rank with the values rank 0 fitted.
    """
    check_sizes(cfg)
    outdir = Path(outdir)
    template = template_from_config(cfg)
    r = cfg.reference
    log(f"[1/6] molecule: {template.n_sites} sites, mass {template.mass:g}")
    modes = _modes(cfg, template)
    c_int = float(modes_mod.classical_heat_capacity(modes))
    law, quantum = mesoscale_law(cfg, modes, c_int)
    log(f"[2/6] normal modes: omega = {np.round(modes.frequencies, 4).tolist()}; classical "
        f"C_int = {c_int:g} k_B")
    lj = {tuple(e.types): dict(epsilon=e.epsilon, sigma=e.sigma, r_cut=e.r_cut) for e in r.lj}
    model = ref.ReferenceModel(template, lj, r.n_molecules, r.density, r.timestep, c_int,
                               friction=r.friction, skin=r.skin,
                               aspect=tuple(cfg.kappa.aspect))
    fm_cfg = cfg.force_matching
    log(f"[3/6] force matching: reference at T = {r.temperature:g}, {fm_cfg.steps} steps")
    table_path = outdir / TABLE_FILE

    def matched():  # rank 0: one fine-grained run (a molecular topology) and the fit
        eq = ref.equilibrium_frames(model, r.temperature, fm_cfg.steps, fm_cfg.sample_every,
                                    r.seed, fm_cfg.equilibrate_steps)
        r_min = fm_cfg.r_min if fm_cfg.r_min is not None else default_r_min(eq)
        fm = force_match(eq.positions, eq.forces, eq.box, fm_cfg.r_max, r_min=r_min,
                         n_basis=fm_cfg.n_basis, n_blocks=fm_cfg.n_blocks)
        fm.write_lammps_table(table_path, keyword=TABLE_KEYWORD)
        return eq, fm

    eq, fm = dist.root(comm, matched)
    log(f"      residual {fm.residual:.3f} (relative), {fm.n_pairs} pairs, table {table_path}")

    d = cfg.dpde
    meso = cal.MesoModel(forces=[fm.pair_force((TYPE_NAME, TYPE_NAME))], law=law,
                         mass=template.mass, density=r.density,
                         n_particles=d.n_particles or r.n_molecules,
                         r_cut=d.r_cut or fm_cfg.r_max, timestep=d.timestep,
                         integrator=d.integrator, type_name=TYPE_NAME)
    # ----------------------------------------------------------------------------- sigma
    s = cfg.sigma
    log(f"[4/6] sigma: reference T_ext = {s.T_ext:g}, T_int = {s.T_int:g}, {s.replicas} "
        "replicas")
    sig_ref = _replicas(lambda seed, _: ref.two_temperature(
        model, s.T_ext, s.T_int, s.steps, s.sample_every, seed, s.equilibrate_steps),
        s.replicas, r.seed + 11, comm)
    sig_ref_fit = dist.root(comm, lambda: _stage("sigma: the reference T_ext - T_int",
                                                 fit_relaxation, sig_ref))
    log(f"      tau_ref = {sig_ref_fit.tau:.4g} +- {sig_ref_fit.tau_error:.2g}")
    span = s.steps * r.timestep
    dpde_steps = s.dpde_steps or max(10, int(round(span / d.timestep)))
    every = max(1, int(round(s.sample_every * r.timestep / d.timestep)))
    sigma_dist = _where(comm, meso, "sigma", log)

    def sigma_curves(sigma, seed0=d.seed):
        return _replicas(lambda seed, c: cal.dpde_two_temperature(
            meso, sigma, 0.0, s.T_ext, s.T_int, dpde_steps, every, seed,
            equilibrate_steps=s.equilibrate_steps, comm=c), s.dpde_replicas, seed0, comm,
            sigma_dist)

    def sigma_run(sigma):
        sigma = _agreed(comm, sigma)
        curves = sigma_curves(sigma)
        fit = dist.root(comm, lambda: fit_relaxation(curves))
        log(f"      DPDE sigma = {sigma:.4g}: tau = {fit.tau:.4g} +- {fit.tau_error:.2g}")
        return fit

    sigma = _stage("sigma: the DPDE runs", cal.calibrate, sig_ref_fit.tau,
                   sig_ref_fit.tau_error, sigma_run, s.guess, kind="sigma",
                   max_runs=s.max_runs)
    sigma = _agreed(comm, sigma)
    if not sigma.determined:
        raise InputError(f"sigma: not determined: {sigma.reason}; change sigma.guess or run "
                         "more sigma.dpde_replicas")
    log(f"      sigma = {sigma.value:.4g} +- {sigma.error:.2g}")
    sig_dpde = sigma_curves(sigma.value, d.seed + 500)
    result = ChainResult(template.mass, modes, c_int, law, quantum, eq, fm, sig_ref,
                         sig_ref_fit, sigma, sig_dpde)
    result.distributed["sigma"] = sigma_dist
    # ----------------------------------------------------------------------------- kappa
    k = cfg.kappa
    if k.enabled:
        log(f"[5/6] kappa: reference two halves, dT = {k.dT:g}, {k.replicas} replicas")
        t_from = k.fit_from * sig_ref_fit.tau
        kap_ref = _replicas(lambda seed, _: ref.two_halves(
            model, r.temperature, k.dT, k.steps, k.sample_every, seed, k.equilibrate_steps),
            k.replicas, r.seed + 23, comm)
        try:
            kap_ref_fit = dist.root(comm, lambda: fit_relaxation(kap_ref, t_min=t_from))
        except InputError as exc:
            kap_ref_fit = None
            why = (f"the reference difference between the halves gave no relaxation time "
                   f"({exc}); more molecules, replicas or kappa.steps would resolve it")
        if kap_ref_fit is not None:
            log(f"      slow tau_ref = {kap_ref_fit.tau:.4g} +- {kap_ref_fit.tau_error:.2g}")
        kmeso = cal.MesoModel(**{**meso.__dict__, "box_aspect": tuple(k.aspect)})
        k_steps = max(10, int(round(k.steps * r.timestep / d.timestep)))
        k_every = max(1, int(round(k.sample_every * r.timestep / d.timestep)))
        kappa_dist = _where(comm, kmeso, "kappa", log)
        result.distributed["kappa"] = kappa_dist

        def kappa_curves(kappa, seed0=d.seed + 7):
            return _replicas(lambda seed, c: cal.dpde_two_halves(
                kmeso, sigma.value, kappa, r.temperature, k.dT, k_steps, k_every, seed,
                equilibrate_steps=k.equilibrate_steps, comm=c), k.dpde_replicas, seed0,
                comm, kappa_dist)

        def kappa_run(kappa):
            kappa = _agreed(comm, kappa)
            curves = kappa_curves(kappa)
            fit = dist.root(comm, lambda: fit_relaxation(curves, t_min=t_from))
            log(f"      DPDE kappa = {kappa:.4g}: tau = {fit.tau:.4g} +- {fit.tau_error:.2g}")
            return fit

        if kap_ref_fit is not None:
            try:
                kappa = _agreed(comm, cal.calibrate(
                    kap_ref_fit.tau, kap_ref_fit.tau_error, kappa_run, k.guess, kind="kappa",
                    max_runs=k.max_runs))
            except InputError as exc:
                kap_ref_fit, why = None, (
                    f"a DPDE two-halves run gave no relaxation time ({exc}); more "
                    "dpde.n_particles, kappa.dpde_replicas or kappa.steps would resolve it")
        if kap_ref_fit is None:
            kappa = cal.Calibration(kind="kappa", value=0.0, error=float("nan"),
                                    determined=False, reason=why, points=[], parameters={},
                                    target_tau=float("nan"), target_error=float("nan"))
        log(f"      kappa = {kappa.value:.4g} +- {kappa.error:.2g}"
            + ("" if kappa.determined else f" (not determined: {kappa.reason})"))
        result.kappa_reference, result.kappa_reference_fit, result.kappa = (
            kap_ref, kap_ref_fit, kappa)
        result.kappa_dpde = kappa_curves(kappa.value, d.seed + 900)
    else:
        log("[5/6] kappa: skipped (kappa.enabled = false); the input uses kappa = 0")
    return result


def _agreed(comm, value):
    """Rank 0's ``value`` on every rank (the calibrations run on every rank from the same
    broadcast fits; this keeps rank 0's numbers authoritative)."""
    return value if comm is None else comm.bcast(value)


def kappa_value(result) -> float:
    """The conductivity written to the input (0 when not determined or skipped)."""
    return float(result.kappa.value) if result.kappa is not None else 0.0


def law_table(law) -> dict:
    """``[system.state_law.M]`` of the written input."""
    d = law.to_dict()
    return {k: (list(v) if isinstance(v, tuple) else v) for k, v in d.items()
            if v is not None}


def _digits(x: float, n: int = 6) -> float:
    """``x`` rounded to ``n`` significant digits (far below its uncertainty)."""
    return float(f"{float(x):.{n}g}")


def dpde_input(cfg, result: ChainResult, table_path: Path) -> dict:
    """The DPDE input (plain data) reproducing the two-temperature protocol."""
    r, s, d = cfg.reference, cfg.sigma, cfg.dpde
    n = d.n_particles or r.n_molecules
    edge = (n / r.density) ** (1.0 / 3.0)
    span = s.steps * r.timestep
    steps = d.verify_steps or max(10, int(round(span / d.timestep)))
    every = max(1, int(round(s.sample_every * r.timestep / d.timestep)))
    r_cut = d.r_cut or cfg.force_matching.r_max
    return {
        "title": f"DPDE model parametrized by dissipy parametrize ({cfg.title})",
        "units": "reduced",
        "system": {
            "box": _digits(edge, 12),
            "types": [TYPE_NAME],
            "masses": {TYPE_NAME: result.mass},
            "fill": {"method": "random", "density": r.density, "temperature": s.T_ext,
                     "equilibrate_steps": s.equilibrate_steps,
                     "equilibrate_temperature": s.T_int,
                     "internal_temperature": s.T_int, "internal_distribution": "canonical",
                     "seed": d.seed},
            "state_law": {TYPE_NAME: law_table(result.law)},
        },
        "pair": {"table": [{"types": [TYPE_NAME, TYPE_NAME], "file": str(table_path.name),
                            "keyword": TABLE_KEYWORD, "r_cut": cfg.force_matching.r_max}]},
        "dynamics": {"integrator": d.integrator, "timestep": d.timestep, "seed": d.seed,
                     "thermostat": [{"types": [TYPE_NAME, TYPE_NAME],
                                     "sigma": _digits(result.sigma.value),
                                     "kappa": _digits(kappa_value(result)),
                                     "r_cut": r_cut}]},
        "neighbor": {"skin": 0.3},
        "run": {"steps": steps},
        "output": {"thermo": {"every": every}, "checkpoint": {"every": steps}},
    }


def final_temperature(curves, tail: float = 0.3) -> tuple:
    """``(T, error)`` where the two temperatures meet: the mean of ``(T_ext + T_int)/2`` over
    the last ``tail`` of each replica, error from the spread of the replica means.

    Energy conservation fixes it through the heat capacities, so it checks the state law and
    the configurational energy of the potential independently of sigma.
    """
    means = []
    for c in curves:
        k0 = int((1.0 - tail) * len(c.time))
        means.append(0.5 * (c.series["T_ext"][k0:] + c.series["T_int"][k0:]).mean())
    means = np.array(means)
    err = means.std(ddof=1) / math.sqrt(len(means)) if len(means) > 1 else float("nan")
    return float(means.mean()), float(err)


def summary(result: ChainResult) -> dict:
    """Fitted parameters with uncertainties, as plain data (results.json)."""
    out = {
        "mass": result.mass,
        "frequencies": [float(x) for x in result.modes.frequencies],
        "heat_capacity_reference": result.heat_capacity,
        "state_law": law_table(result.law),
        "force_matching": {"r_max": float(result.force_match.r_max),
                           "residual": float(result.force_match.residual),
                           "n_frames": int(result.force_match.n_frames),
                           "n_pairs": int(result.force_match.n_pairs)},
        "tau_sigma_reference": [result.sigma_reference_fit.tau,
                                result.sigma_reference_fit.tau_error],
        "sigma": [float(result.sigma.value), float(result.sigma.error)],
        "final_temperature_reference": list(final_temperature(result.sigma_reference)),
        "final_temperature_dpde": list(final_temperature(result.sigma_dpde)),
        "sigma_points": [list(map(float, p)) for p in result.sigma.points],
    }
    if result.kappa is not None:
        ref_fit = result.kappa_reference_fit
        out["tau_kappa_reference"] = ([ref_fit.tau, ref_fit.tau_error] if ref_fit is not None
                                      else None)
        out["kappa"] = [float(result.kappa.value), float(result.kappa.error)]
        out["kappa_determined"] = bool(result.kappa.determined)
        out["kappa_reason"] = result.kappa.reason
        out["kappa_points"] = [list(map(float, p)) for p in result.kappa.points]
    out["warnings"] = [f"sigma: {w}" for w in result.sigma.warnings] + (
        [f"kappa: {w}" for w in result.kappa.warnings] if result.kappa is not None else [])
    if result.check:
        out["check"] = result.check
    return json.loads(json.dumps(out, default=float))


def relaxation_from_thermo(path, law, n_particles) -> tuple:
    """``(time, T_kin - T_int)`` of a ``dissipy run`` thermo.csv; ``T_int`` is the
    equilibrium temperature of the mean internal energy ``E_int / N``."""

    columns, _, rows = read_thermo(path)
    data = np.array(rows)
    col = {name: data[:, k] for k, name in enumerate(columns)}
    t_int = np.array([cal.equilibrium_temperature(law, e / n_particles) for e in col["E_int"]])
    return col["time"], col["T_kin"] - t_int


def _compare(fit_a, fit_b) -> dict:
    diff = fit_a.tau - fit_b.tau
    err = math.hypot(fit_a.tau_error, fit_b.tau_error)
    return {"tau_dpde": fit_a.tau, "tau_dpde_error": fit_a.tau_error,
            "tau_reference": fit_b.tau, "tau_reference_error": fit_b.tau_error,
            "difference_in_sigma": diff / err if err > 0 else float("nan"),
            "within_2_sigma": bool(abs(diff) <= 2 * err)}
