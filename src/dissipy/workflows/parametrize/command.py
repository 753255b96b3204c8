"""``dissipy parametrize CONFIG.toml``: run the chain, write the DPDE input, check it, report.

Output directory (default ``out/<input name>``)::

    cg_potential.table   fitted pair potential (LAMMPS pair_style table format)
    dpde_input.toml      DPDE input (two-temperature relaxation at the fitted parameters)
    dpde_run/            ``dissipy run dpde_input.toml`` output (the check)
    results.json         fitted parameters with uncertainties
    report.md, *.png     summary and figures (:mod:`dissipy.workflows.parametrize.report`)

A directory that already holds ``report.md`` or ``dpde_input.toml`` is refused unless
``overwrite`` is set.

Under ``mpiexec -n P`` (``comm``) every rank calls :func:`parametrize`; the chain shares its
runs among the ranks (:mod:`.distributed`), rank 0 writes every file, once, and the files are
those of one process, bit for bit (the check runs' ``checkpoint.h5`` records the number of
processes).
"""

import json
from pathlib import Path

import numpy as np

from ...config.errors import ConfigError, Problem
from ...errors import SimulationError
from ...config.toml_writer import dumps
from . import chain
from . import distributed as dist
from ...parametrize.relaxation import RelaxationCurve, fit_relaxation
from .report import write_report
from .schema import load_parametrize
from ... import runner
from ...config import load_file

OUTPUTS = ("report.md", "dpde_input.toml", "results.json", chain.TABLE_FILE)


def prepare_output(path: Path, overwrite: bool, source: str, outputs=OUTPUTS,
                   what: str = "parametrization") -> Path:
    """Create the output directory of a command; refuse one holding ``outputs`` of a
    previous ``what`` unless ``overwrite``."""
    if path.exists() and not path.is_dir():
        raise ConfigError([Problem("--output", "exists and is not a directory", str(path))],
                          source)
    found = [name for name in outputs if (path / name).exists()]
    if found and not overwrite:
        raise ConfigError([Problem("--output", f"holds a previous {what} "
                                   f"({', '.join(found)}); choose another --output or pass "
                                   "--overwrite", str(path))], source)
    path.mkdir(parents=True, exist_ok=True)
    return path


def check_written_input(input_path: Path, outdir: Path, law, n_particles, replicas: int,
                        comm=None, distributed: bool = False):
    """Run the written input as ``dissipy run`` does, ``replicas`` times, and fit its
    relaxation time.

    The first run uses the input as written (output ``dpde_run/``); the others change only
    the seeds (``system.fill.seed``, ``dynamics.seed``; outputs ``dpde_run_<k>/``), so the
    error comes from the spread between independent runs (jackknife), as for the reference.
    Returns the time grid, the mean curve and the fit.

    ``comm``: every rank calls this function; with ``distributed`` each run is a
    distributed ``dissipy run`` (:func:`dissipy.runner_mpi.start`, rank 0 writing), else
    rank 0 runs them alone (a box too small to cut). The thermo and the fit are read on
    rank 0 and broadcast.
    """

    curves = []
    seed = load_file(input_path).dynamics.seed  # written by rank 0, read on every rank
    for k in range(replicas):
        sets = [] if k == 0 else [f"system.fill.seed={seed + 1000 * k}",
                                  f"dynamics.seed={seed + 1000 * k}"]
        run_dir = outdir / ("dpde_run" if k == 0 else f"dpde_run_{k}")
        cfg = load_file(input_path, sets)
        if comm is not None and distributed:
            from ...runner_mpi import start  # lazy: MPI runs only

            res = start(cfg, comm, run_dir, overwrite=True, progress=None)
        else:
            res = dist.root(comm, lambda: runner.start(cfg, run_dir, overwrite=True,
                                                       progress=None))
        if res.exit_code != 0:
            raise SimulationError(f"the written DPDE input failed to run: {res.message}")
        time, diff = dist.root(comm, lambda: chain.relaxation_from_thermo(
            run_dir / "thermo.csv", law, n_particles))
        curves.append(RelaxationCurve(time, diff, label=str(run_dir.name)))
    fit = dist.root(comm, lambda: fit_relaxation(curves))
    return curves[0].time, np.mean([c.difference for c in curves], axis=0), fit


def parametrize(path, output=None, overwrite: bool = False, overrides=(), log=print,
                check: bool = True, comm=None) -> dict:
    """The Python side of ``dissipy parametrize``; returns the summary (``results.json``).

    ``comm``: the communicator of ``mpiexec -n P`` (every rank calls this function; module
    docstring). The input is read and checked on every rank (the same errors everywhere,
    before any file); rank 0 creates the directory and writes the files.
    """
    cfg = load_parametrize(path, overrides)
    chain.check_sizes(cfg)
    chain.template_from_config(cfg)  # molecule errors before the directory is touched
    outdir = Path(output) if output is not None else Path("out") / Path(path).stem
    outdir = dist.root(comm, lambda: prepare_output(outdir, overwrite, cfg.source))
    result = chain.run_chain(cfg, outdir, log, comm)
    table_path = outdir / chain.TABLE_FILE
    data = chain.dpde_input(cfg, result, table_path)
    header = (f"DPDE input written by dissipy parametrize from {cfg.source}.\n"
              "Two-temperature relaxation with the fitted potential, state law, sigma and "
              "kappa;\nsee report.md for the uncertainties. Run: dissipy run dpde_input.toml")
    input_path = outdir / "dpde_input.toml"
    dist.root(comm, lambda: input_path.write_text(dumps(data, header), encoding="utf-8"))
    log(f"[6/6] wrote {input_path}")
    summary = chain.summary(result)
    check_data = None
    if check:
        n = cfg.dpde.n_particles or cfg.reference.n_molecules
        time, diff, fit = check_written_input(input_path, outdir, result.law, n,
                                              cfg.dpde.check_replicas, comm,
                                              result.distributed.get("sigma", False))
        summary["check"] = chain._compare(fit, result.sigma_reference_fit)
        check_data = (time, diff, fit)
        c = summary["check"]
        log(f"      check: dissipy run gives tau = {c['tau_dpde']:.4g} +- "
            f"{c['tau_dpde_error']:.2g}, reference {c['tau_reference']:.4g} +- "
            f"{c['tau_reference_error']:.2g} ({c['difference_in_sigma']:+.2f} sigma)")

    def write():
        (outdir / "results.json").write_text(json.dumps(summary, indent=2), encoding="utf-8")
        return write_report(cfg, result, summary, outdir, check_data)

    files = dist.root(comm, write)
    log(f"wrote {outdir / 'report.md'} and {len(files)} files in {outdir}")
    return summary
