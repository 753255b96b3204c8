"""``dissipy hugoniot``: a series of piston runs, one per piston speed, and their Hugoniot.

Order of the command::

    validate the input once per piston speed               # nothing written yet
    run the series, in parallel processes where cores allow
        each: dissipy run <input> --set walls[k].velocity=u_p  -> <out>/up_<u_p>/
        (under mpiexec: one run at a time, each on every process, as dissipy run)
    analyse each run's profiles (dissipy.shock.analysis.analyze_shock)
    with --hugoniostat: at each run's downstream specific volume, a Hugoniostat point in a
        periodic cell of the same material at the run's upstream density
        (dissipy.shock.hugoniostat.hugoniot_point)
    write hugoniot.csv, hugoniot.json and hugoniot.png     # U_s(u_p) and P(V)

The input must have a piston: a ``[[walls]]`` entry on the lower side of the shock axis
(``output.profiles.axis``) with a nonzero ``velocity``; its speed is replaced by each value
of the series. ``output.profiles.every`` must be set (the analysis reads the profiles).
Choose ``run.steps`` so that the strongest shock does not reach the far wall; the analysis
uses only the output times before the front comes near it.

Under ``mpiexec -n P`` (``comm``), every piston run is a distributed run
(:mod:`dissipy.runner_mpi`: the files of one process, bit for bit); the checks, the analysis,
the Hugoniostat points (small periodic cells) and the series files are rank 0's, and every
rank returns its summary.
"""

import contextlib
import json
import os
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import get_context
from pathlib import Path

import numpy as np

from ...config import build_simulation, load_file
from ...config.errors import ConfigError, Problem
from ...errors import InputError
from ... import runner
from ...io import figures as fg
from ...io.runlog import RunLog, capture
from ...units import UnitSystem
from ...io.profile_writer import read_profiles
from ...shock.analysis import analyze_shock
from ...shock.hugoniostat import hugoniot_point

COLUMNS = ("u_piston", "u_p", "u_p_err", "U_s", "U_s_err", "rho0", "rho1", "rho1_err", "P0",
           "P1", "P1_err", "V0", "V1", "e0", "e1", "T_kin1", "T_int1", "mass_residual",
           "momentum_residual", "energy_residual", "mass_sigmas", "momentum_sigmas",
           "energy_sigmas", "P_hugoniostat", "P_hugoniostat_err", "T_kin_hugoniostat",
           "T_int_hugoniostat", "hugoniostat_sigmas")

#: the periodic cell of a Hugoniostat point: particles, and the run lengths [steps]
HUGONIOSTAT_PARTICLES = 1500
HUGONIOSTAT_STEPS = {"equilibration_steps": 200, "reference_steps": 1000,
                     "relaxation_steps": 1000, "sampling_steps": 3000}


def piston_index(cfg) -> int:
    """Index in ``cfg.walls`` of the piston (lower wall on the profile axis, nonzero speed)."""
    axis = cfg.output.profiles.axis
    for k, w in enumerate(cfg.walls):
        if w.side == "lo" and w.axis == axis and w.velocity != 0.0:
            return k
    raise ConfigError([Problem("walls", f"dissipy hugoniot needs a piston: a [[walls]] entry "
                               f"with side = \"lo\", axis = {axis!r} (output.profiles.axis) and "
                               "a nonzero velocity")], cfg.source)


def _run_one(args):
    path, overrides, directory, overwrite, threads = args
    if threads:
        import numba  # lazy: numba takes ~0.5 s to import; keeps this module light
        # at most what NUMBA_NUM_THREADS allows (numba refuses more)
        numba.set_num_threads(min(threads, numba.config.NUMBA_NUM_THREADS))

    with capture(RunLog()) as log:  # the run's own run.log in its folder
        try:
            result = runner.start(load_file(path, overrides), directory, overwrite,
                                  on_directory=log.attach)
        except InputError as exc:
            return 2, str(exc)
        if result.timings:  # to the log only: the series prints its own summary
            log.feed(f"dissipy: {result.timing_line()}\n")
        log.feed(result.message + "\n")
    return result.exit_code, result.message


def _run_distributed(args, comm):
    """:func:`_run_one` on every rank of ``comm`` (collective); rank 0 keeps the run.log."""
    from ...runner_mpi import start  # lazy: MPI runs only

    path, overrides, directory, overwrite, _ = args
    with (capture(RunLog()) if comm.rank == 0 else contextlib.nullcontext()) as log:
        try:
            result = start(load_file(path, overrides), comm, directory, overwrite,
                           on_directory=log.attach if log is not None else None)
        except InputError as exc:  # raised on every rank (runner_mpi.on_root)
            return 2, str(exc)
        if log is not None:
            if result.timings:
                log.feed(f"dissipy: {result.timing_line()}\n")
            log.feed(result.message + "\n")
    return result.exit_code, result.message


def run_series(path, velocities, output=None, overwrite=False, jobs=None, overrides=(),
               log=print, hugoniostat=False, comm=None) -> dict:
    """Run ``path`` once per piston speed in ``velocities`` and build the Hugoniot.

    Parameters
    ----------
    path : path-like
        TOML input with a piston (module docstring).
    velocities : sequence of float
        Piston speeds [velocity, the input's units], each > 0.
    output : path-like, optional
        Directory of the series (default ``out/<input name>_hugoniot``).
    jobs : int, optional
        Runs at a time (default: as many as cores, at most one per speed); each run gets
        ``cores // jobs`` numba threads.
    overrides : sequence of str
        ``--set`` overrides applied to every run.
    hugoniostat : bool
        Also compute a Hugoniostat point at each run's downstream specific volume
        (:func:`hugoniostat_point`), for the comparison of the two methods.
    comm : dissipy.parallel.comm.Comm, optional
        The MPI communicator of a job on several processes (every rank calls this
        function): each run is distributed over all of them, one run at a time (``jobs``
        is then ignored); rank 0 alone logs and writes the series files.

    Returns
    -------
    dict
        ``{"points": [...], "directory": ..., "units": ...}`` (the input's unit system, in
        which every value is); also written as ``hugoniot.json``.
    """
    velocities = [float(u) for u in velocities]
    if not velocities:
        raise InputError("--velocities: give at least one piston speed")
    for u in velocities:
        if not (np.isfinite(u) and u > 0):
            raise InputError(f"--velocities: {u!r} is not a positive piston speed")
    base = load_file(path, overrides)
    k = piston_index(base)
    if not base.output.profiles.every:
        raise ConfigError([Problem("output.profiles.every", "dissipy hugoniot analyses the "
                                   "profiles: set output.profiles.every > 0", 0)], base.source)
    out = Path(output) if output else Path("out") / (Path(path).stem + "_hugoniot")
    runs = []
    for u in velocities:
        ov = list(overrides) + [f"walls[{k}].velocity={u!r}"]
        cfg = load_file(path, ov)
        # every run's input is valid before any runs (rank 0 builds it; the others raise
        # the same error)
        _on_root(comm, lambda cfg=cfg: _check_builds(cfg))
        runs.append((u, ov, out / f"up_{u:g}"))
    if comm is not None:
        _on_root(comm, lambda: out.mkdir(parents=True, exist_ok=True))
        log(f"dissipy hugoniot: {len(runs)} runs, one at a time, each on the {comm.size} "
            f"processes, in {out}")
        tasks = [(str(path), ov, str(d), overwrite, None) for _, ov, d in runs]
        results = [_run_distributed(t, comm) for t in tasks]
        return _on_root(comm, lambda: _finish(path, overrides, base, runs, results, out,
                                              log, hugoniostat))
    cores = os.cpu_count() or 1
    jobs = min(len(runs), cores) if jobs is None else max(1, min(int(jobs), len(runs)))
    threads = max(1, cores // jobs)
    out.mkdir(parents=True, exist_ok=True)
    log(f"dissipy hugoniot: {len(runs)} runs, {jobs} at a time, {threads} thread(s) each, "
        f"in {out}")
    tasks = [(str(path), ov, str(d), overwrite, threads) for _, ov, d in runs]
    if jobs == 1:
        results = [_run_one(t) for t in tasks]
    else:
        with ProcessPoolExecutor(jobs, mp_context=get_context("spawn")) as pool:
            results = list(pool.map(_run_one, tasks))
    return _finish(path, overrides, base, runs, results, out, log, hugoniostat)


def _check_builds(cfg) -> None:
    """Build the simulation of ``cfg`` and drop it: its input errors, before any run."""
    build_simulation(cfg)


def _on_root(comm, fn):
    """``fn()`` on rank 0 of ``comm``, its value or exception on every rank; plain ``fn()``
    without a communicator."""
    if comm is None:
        return fn()
    from ...runner_mpi import on_root  # lazy: MPI runs only

    return on_root(comm, fn)


def _finish(path, overrides, base, runs, results, out, log, hugoniostat) -> dict:
    """Analyse the runs of the series, add the Hugoniostat points, write the series files."""
    points = []
    for (u, _, d), (code, message) in zip(runs, results):
        log(f"  u_piston = {u:g}: {message.splitlines()[0] if message else code}")
        if code != 0:
            points.append({"u_piston": u, "failed": message})
            continue
        row = analyse_run(d, u)
        if hugoniostat and "failed" not in row:
            log(f"  u_piston = {u:g}: Hugoniostat at V = {row['V1']:.5g}")
            row.update(hugoniostat_point(path, overrides, row))
        points.append(row)
    summary = {"input": str(path), "directory": str(out), "units": base.units,
               "points": points}
    write_series(out, summary)
    return summary


def analyse_run(directory, u_piston) -> dict:
    """Shock analysis of one piston run's profiles (a row of ``hugoniot.csv``)."""
    profiles = read_profiles(directory)
    try:
        result = analyze_shock(profiles, piston_velocity=u_piston)
    except InputError as exc:
        return {"u_piston": u_piston, "failed": str(exc)}
    row = result.to_dict()
    row["u_piston"] = u_piston
    row["directory"] = str(directory)
    return row


def hugoniostat_point(path, overrides, row, seed=None) -> dict:
    """A Hugoniostat point of the input's material at a piston run's downstream volume.

    The periodic cell holds :data:`HUGONIOSTAT_PARTICLES` particles at the run's upstream
    density (walls make it differ slightly from the fill's), built from the same input
    (fill, equilibration, forces, integrator; DPDE with the energy projection, which removes
    the integrator's drift from the control), compressed to ``V1`` and held on the Hugoniot
    of its own measured reference state (:func:`dissipy.shock.hugoniot_point`).
    """

    base = load_file(path, overrides)
    rho0 = float(row["rho0"])
    mean_mass = float(np.mean([base.system.masses.get(t, 1.0) for t in base.system.types]))
    edge = (HUGONIOSTAT_PARTICLES * mean_mass / rho0) ** (1.0 / 3.0)
    over = list(overrides) + ["walls=[]", "system.periodic=[true, true, true]",
                              f"system.box={edge!r}", "system.fill.method=\"random\"",
                              f"system.fill.density={rho0 / mean_mass!r}",
                              "output.profiles.every=0"]
    if base.dynamics.integrator.startswith("dpde"):
        over.append("dynamics.projection=true")
    try:
        cfg = load_file(path, over)
        sim = build_simulation(cfg)
    except InputError as exc:
        return {"hugoniostat_failed": str(exc)}
    integrator = sim.integrator
    strain = 1.0 - float(row["V1"]) / float(row["V0"])
    point = hugoniot_point(sim.state, sim.box, sim.forces, integrator, strain,
                           seed=cfg.dynamics.seed if seed is None else seed,
                           **HUGONIOSTAT_STEPS)
    err = float(np.hypot(row.get("P1_err", np.nan), point.pressure_error))
    return {"P_hugoniostat": point.pressure, "P_hugoniostat_err": point.pressure_error,
            "T_kin_hugoniostat": point.temperature,
            "T_int_hugoniostat": point.internal_temperature,
            "hugoniostat_sigmas": (point.pressure - float(row["P1"])) / err if err else np.nan}


def write_series(out, summary) -> list:
    """``hugoniot.json``, ``hugoniot.csv`` and ``hugoniot.png`` in ``out``."""
    out = Path(out)
    (out / "hugoniot.json").write_text(json.dumps(summary, indent=2, default=float))
    lines = [",".join(COLUMNS)]
    for p in summary["points"]:
        lines.append(",".join(repr(float(p[c])) if isinstance(p.get(c), (int, float))
                              else "nan" for c in COLUMNS))
    (out / "hugoniot.csv").write_text("\n".join(lines) + "\n")
    return [out / "hugoniot.json", out / "hugoniot.csv", plot_hugoniot(out, summary)]


#: the Rankine–Hugoniot residuals of a point, in standard errors, as the summary names them
RESIDUALS = (("mass", "mass_sigmas"), ("momentum", "momentum_sigmas"),
             ("energy", "energy_sigmas"))


def point_summary(p) -> str:
    """One console line for a point of the series: ``u_p``, ``U_s``, ``P`` and the residuals.

    The Rankine–Hugoniot residuals (columns ``<cond>_sigmas`` of ``hugoniot.csv``) are in
    units of their propagated standard error: a few of them flag a jump that the measured
    states do not satisfy (a state that is not uniform, a run too short).
    """
    line = (f"u_piston = {p['u_piston']:g}: u_p = {p['u_p']:.4g} +- {p['u_p_err']:.2g}, "
            f"U_s = {p['U_s']:.4g} +- {p['U_s_err']:.2g}, P = {p['P1']:.4g} +- "
            f"{p['P1_err']:.2g}")
    if "P_hugoniostat" in p:
        line += (f"; Hugoniostat P = {p['P_hugoniostat']:.4g} +- "
                 f"{p['P_hugoniostat_err']:.2g}")
    found = [(name, p[key]) for name, key in RESIDUALS if isinstance(p.get(key), (int, float))]
    if found:
        line += ("; Rankine-Hugoniot residuals: "
                 + ", ".join(f"{name} {value:+.2g}" for name, value in found)
                 + " standard errors")
    return line


def hugoniot_figure(summary):
    """The figure of :func:`plot_hugoniot` (not written): ``U_s(u_p)`` and ``P_xx(V)``."""
    units = UnitSystem(summary.get("units") or "reduced")
    velocity = units.label("velocity")
    volume = (units.label("length^3/mass") if units.reduced
              else f"1/({units.label('mass/length^3')})")
    pts = [p for p in summary["points"] if "failed" not in p]
    fig, (a, b) = fg.figure(2, ncols=2, width=5.0, height=4.0)
    if pts:
        get = lambda key: np.array([p.get(key, np.nan) for p in pts], float)  # noqa: E731
        a.errorbar(get("u_p"), get("U_s"), xerr=get("u_p_err"), yerr=get("U_s_err"), fmt="o",
                   label="piston runs")
        a.legend(frameon=False, fontsize="small", loc="lower right")
        b.errorbar(get("V1"), get("P1"), yerr=get("P1_err"), fmt="o",
                   label="piston runs (behind the front)")
        if np.isfinite(get("P_hugoniostat")).any():
            b.errorbar(get("V1"), get("P_hugoniostat"), yerr=get("P_hugoniostat_err"),
                       fmt="x", label="Hugoniostat")
        b.plot(get("V0")[:1], get("P0")[:1], "ks", label="initial (ahead of the front)")
        b.legend(frameon=False, fontsize="small")
    a.set_xlabel(fg.axis_label("particle velocity u_p", velocity))
    a.set_ylabel(fg.axis_label("shock velocity U_s", velocity))
    b.set_xlabel(fg.axis_label("specific volume V = 1/rho", volume))
    b.set_ylabel(fg.axis_label("P_xx", units.label("pressure")))
    fig.suptitle("Hugoniot from the piston series")
    fg.add_caption(fig, [
        f"Units: {units.name}. u_p: flow velocity behind the front; U_s: speed of the front "
        "(least-squares fit of its positions against time); V: specific volume (1/mass "
        "density); P_xx: normal pressure along the shock axis (kinetic + conservative "
        "virial). Error bars: one standard error. The Rankine-Hugoniot residuals of each "
        "point are in hugoniot.csv (<cond>_sigmas) and in the command's summary."])
    return fig


def plot_hugoniot(out, summary) -> Path:
    """``U_s(u_p)`` and ``P(V)`` with error bars, in the series' unit system."""
    path = Path(out) / "hugoniot.png"
    hugoniot_figure(summary).savefig(path, dpi=120)
    return path
