"""``dissipy parametrize CONFIG.toml``: run the chain, write the DPDE input, check it, report.

Output directory (default ``out/<input name>``)::

    cg_potential.table   fitted pair potential (LAMMPS pair_style table format)
    dpde_input.toml      DPDE input (two-temperature relaxation at the fitted parameters)
    dpde_run/            ``dissipy run dpde_input.toml`` output (the check)
    results.json         fitted parameters with uncertainties
    report.md, *.png     summary and figures (:mod:`dissipy.workflows.parametrize.report`)

A directory that already holds ``report.md`` or ``dpde_input.toml`` is refused unless
``overwrite`` is set.
"""

import json
from pathlib import Path

import numpy as np

from ...config.errors import ConfigError, Problem
from ...config.toml_writer import dumps
from . import chain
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


def check_written_input(input_path: Path, outdir: Path, law, n_particles, replicas: int):
    """Run the written input as ``dissipy run`` does, ``replicas`` times, and fit its
    relaxation time.

    The first run uses the input as written (output ``dpde_run/``); the others change only
    the seeds (``system.fill.seed``, ``dynamics.seed``; outputs ``dpde_run_<k>/``), so the
    error comes from the spread between independent runs (jackknife), as for the reference.
    Returns the time grid, the mean curve and the fit.
    """

    curves = []
    seed = load_file(input_path).dynamics.seed
    for k in range(replicas):
        sets = [] if k == 0 else [f"system.fill.seed={seed + 1000 * k}",
                                  f"dynamics.seed={seed + 1000 * k}"]
        run_dir = outdir / ("dpde_run" if k == 0 else f"dpde_run_{k}")
        res = runner.start(load_file(input_path, sets), run_dir, overwrite=True, progress=None)
        if res.exit_code != 0:
            raise RuntimeError(f"the written DPDE input failed to run: {res.message}")
        time, diff = chain.relaxation_from_thermo(run_dir / "thermo.csv", law, n_particles)
        curves.append(RelaxationCurve(time, diff, label=str(run_dir.name)))
    fit = fit_relaxation(curves)
    return curves[0].time, np.mean([c.difference for c in curves], axis=0), fit


def parametrize(path, output=None, overwrite: bool = False, overrides=(), log=print,
                check: bool = True) -> dict:
    """The Python side of ``dissipy parametrize``; returns the summary (``results.json``)."""
    cfg = load_parametrize(path, overrides)
    chain.check_sizes(cfg)
    chain.template_from_config(cfg)  # molecule errors before the directory is touched
    outdir = Path(output) if output is not None else Path("out") / Path(path).stem
    outdir = prepare_output(outdir, overwrite, cfg.source)
    result = chain.run_chain(cfg, outdir, log)
    table_path = outdir / chain.TABLE_FILE
    data = chain.dpde_input(cfg, result, table_path)
    header = (f"DPDE input written by dissipy parametrize from {cfg.source}.\n"
              "Two-temperature relaxation with the fitted potential, state law, sigma and "
              "kappa;\nsee report.md for the uncertainties. Run: dissipy run dpde_input.toml")
    input_path = outdir / "dpde_input.toml"
    input_path.write_text(dumps(data, header), encoding="utf-8")
    log(f"[6/6] wrote {input_path}")
    summary = chain.summary(result)
    check_data = None
    if check:
        n = cfg.dpde.n_particles or cfg.reference.n_molecules
        time, diff, fit = check_written_input(input_path, outdir, result.law, n,
                                              cfg.dpde.check_replicas)
        summary["check"] = chain._compare(fit, result.sigma_reference_fit)
        check_data = (time, diff, fit)
        c = summary["check"]
        log(f"      check: dissipy run gives tau = {c['tau_dpde']:.4g} +- "
            f"{c['tau_dpde_error']:.2g}, reference {c['tau_reference']:.4g} +- "
            f"{c['tau_reference_error']:.2g} ({c['difference_in_sigma']:+.2f} sigma)")
    (outdir / "results.json").write_text(json.dumps(summary, indent=2), encoding="utf-8")
    files = write_report(cfg, result, summary, outdir, check_data)
    log(f"wrote {outdir / 'report.md'} and {len(files)} files in {outdir}")
    return summary
