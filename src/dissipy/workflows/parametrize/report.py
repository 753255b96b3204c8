"""Figures (PNG) and the Markdown summary of a parametrization (``dissipy parametrize``).

Files written into the output directory:

``state_law.png``
    Internal energy per molecule ``eps(T)``: the classical law the reference samples
    (``C_int T``) and, given ``hbar``, the Bose-Einstein law of the molecule's modes.
``potential.png``
    Fitted centre-of-mass pair force with its block standard error, the potential, and the
    histogram of sampled pair distances.
``sigma_relaxation.png``
    ``T_ext - T_int`` of the reference (replicas and mean) and of DPDE at the fitted sigma,
    with the fitted exponentials; beside it ``tau(sigma)`` of the DPDE runs and the target.
``kappa_relaxation.png``
    The same for the internal-temperature difference between two halves and ``kappa``.
``check.png``
    The relaxation of the written input run by ``dissipy run``, against the reference.
``report.md``
    Every fitted parameter with its uncertainty, and how it was obtained.
"""

from pathlib import Path

import numpy as np

from ...io import figures as fg
from ...molecules import modes as modes_mod
from ...units import UnitSystem


def _units(units) -> UnitSystem:
    return units if isinstance(units, UnitSystem) else UnitSystem(units or "reduced")


def _units_line(units) -> str:
    return (f"Units: {units.name} units of the fine-grained model (k_B = 1; temperatures "
            "are energies).")


def _mean_curve(curves):
    return curves[0].time, np.mean([c.difference for c in curves], axis=0)


def state_law_figure(result, cfg):
    """The figure of :func:`plot_state_law` (not written)."""
    units = _units(cfg.units)
    t = np.linspace(0.02, 2.5, 200) * max(cfg.reference.temperature, cfg.sigma.T_ext)
    fig, (ax,) = fg.figure(1, width=5.5, height=4.0)
    ax.plot(t, modes_mod.classical_energy(result.modes, t), label="classical (reference engine)")
    if cfg.state_law.hbar is not None:
        ax.plot(t, modes_mod.quantum_energy(result.modes, cfg.state_law.hbar, t),
                label=f"Bose-Einstein, hbar = {cfg.state_law.hbar:g}")
    ax.axvspan(min(cfg.sigma.T_int, cfg.reference.temperature),
               max(cfg.sigma.T_ext, cfg.reference.temperature), color="0.9",
               label="temperatures of the runs")
    ax.set_xlabel(fg.axis_label("temperature k_B T", units.label("temperature")))
    ax.set_ylabel(fg.axis_label("internal energy per molecule eps", units.label("energy")))
    ax.legend(fontsize=8)
    ax.set_title("State law of the internal degrees of freedom", fontsize=10)
    fg.add_caption(fig, [
        _units_line(units) + " eps(T): mean internal energy of one molecule (internal "
        "kinetic + intramolecular potential energy, centre-of-mass translation excluded, "
        "measured from the minimum) at temperature T. Classical: C_int T, what the "
        "reference's classical engine samples (C_int = n_vibrational + rotational_dof/2 = "
        f"{modes_mod.classical_heat_capacity(result.modes):g}); Bose-Einstein: quantum "
        "modes hbar omega_k without the zero-point energy, plus classical rotations. Grey: "
        "the temperatures of the reference and relaxation runs."])
    return fig


def plot_state_law(result, cfg, path):
    """``state_law.png``: :func:`state_law_figure`."""
    return fg.save(state_law_figure(result, cfg), path, dpi=120)


def potential_figure(result, units="reduced"):
    """The figure of :func:`plot_potential` (not written)."""
    units = _units(units)
    fm = result.force_match
    r = np.linspace(fm.r_lo, fm.r_max, 300)
    fig, axes = fg.figure(3, ncols=1, width=5.5, height=2.6)
    f, e = fm.force(r), fm.force_error(r)
    axes[0].plot(r, f, label="fitted F(r)")
    axes[0].fill_between(r, f - 2 * e, f + 2 * e, alpha=0.3, label="2 block std. errors")
    axes[0].axhline(0, color="0.5", lw=0.5)
    axes[0].set_ylabel(fg.axis_label("pair force F", units.label("force")))
    axes[0].legend(fontsize=8)
    clipped = {}
    n_out = fg.set_robust_ylim(axes[0], f - 2 * e, f + 2 * e, skip=0.0)
    if n_out:
        clipped["F(r)"] = n_out
    u = fm.potential(r)
    axes[1].plot(r, u)
    axes[1].axhline(0, color="0.5", lw=0.5)
    axes[1].set_ylabel(fg.axis_label("pair potential U", units.label("energy")))
    lo, hi = np.percentile(u, [2, 100])
    axes[1].set_ylim(min(lo, -0.1), hi)
    n_low = int(np.count_nonzero(u < min(lo, -0.1)))
    counts, edges = fm.histogram, fm.histogram_edges
    axes[2].bar(0.5 * (edges[1:] + edges[:-1]), counts, width=np.diff(edges), color="0.6")
    axes[2].set_ylabel(fg.axis_label("pairs sampled", "1"))
    length = units.label("length")
    for ax in axes:
        ax.set_xlabel(fg.axis_label("centre-of-mass distance r", length))
        ax.set_xlim(fm.r_lo, fm.r_max)
    axes[0].set_title(f"Force matching: residual {fm.residual:.3f}, {fm.n_frames} frames",
                      fontsize=10)
    fg.add_caption(fig, [
        _units_line(units) + " F(r): the centre-of-mass pair force fitted to the reference's "
        "forces between molecules (positive: repulsive), with two block standard errors "
        "(blocks of frames); U(r): its potential, the integral of F from r to the cut-off "
        f"r_max = {fm.r_max:g} {length} (U(r_max) = 0); pairs sampled: the centre-of-mass distances "
        "of the reference's pairs of molecules, all frames, per bin of r. Residual: the "
        "relative residual of the fit, sum |F_I - F_I^fit|^2 / sum |F_I|^2 over all frames "
        "and sites.",
        fg.clipped_note(clipped, samples="the fitted force and its error band"),
        (f"The axis of U(r) starts at its 2nd percentile (or -0.1): {n_low} of the {u.size} "
         "points drawn are below it." if n_low else "")])
    return fig


def plot_potential(result, path, units="reduced"):
    """``potential.png``: :func:`potential_figure`."""
    return fg.save(potential_figure(result, units), path, dpi=120)


def _relaxation_panel(ax, ref_curves, ref_fit, dpde_curves, ylabel, units, t_min=0.0):
    time = units.label("time")
    for c in ref_curves:
        ax.plot(c.time, c.difference, color="C0", alpha=0.25, lw=0.7)
    t, d = _mean_curve(ref_curves)
    ax.plot(t, d, color="C0", label="reference (mean of replicas)")
    series = [d]
    if ref_fit is not None:
        ax.plot(t, ref_fit.model(t), "C0--", label=f"fit tau = {ref_fit.tau:.3g} +- "
                f"{ref_fit.tau_error:.2g} {time}")
    if dpde_curves:
        t2, d2 = _mean_curve(dpde_curves)
        ax.plot(t2, d2, color="C1", label="DPDE at the fitted parameters")
        series.append(d2)
    if t_min > 0:
        ax.axvline(t_min, color="0.5", ls=":", label="fit starts")
    ax.axhline(0, color="0.5", lw=0.5)
    ax.set_xlabel(fg.axis_label("time t", time))
    ax.set_ylabel(fg.axis_label(ylabel, units.label("temperature")))
    ax.legend(fontsize=8)
    # the decay starts at the largest difference: no transient to skip
    return fg.set_robust_ylim(ax, *series, np.zeros(1), skip=0.0)


def _calibration_panel(ax, calib, target, target_error, xlabel, unit, units):
    time = units.label("time")
    ax.set_xlabel(fg.axis_label(xlabel, unit))
    ax.set_ylabel(fg.axis_label("relaxation time tau", time))
    if not calib.points:
        ax.text(0.5, 0.5, f"{xlabel} not determined", ha="center", transform=ax.transAxes)
        return
    pts = np.array(calib.points, dtype=float)
    ax.errorbar(pts[:, 0], pts[:, 1], yerr=pts[:, 2], fmt="o", label="DPDE runs")
    x = np.linspace(max(pts[:, 0].min() * 0.8, 0.0), pts[:, 0].max() * 1.2 + 1e-12, 100)
    ax.plot(x, calib.curve(x), label="model")
    ax.axhspan(target - target_error, target + target_error, color="C0", alpha=0.2,
               label="reference tau")
    if calib.determined:
        ax.axvspan(calib.value - calib.error, calib.value + calib.error, color="C1",
                   alpha=0.2, label=f"{xlabel} = {calib.value:.3g} +- {calib.error:.2g}")
    ax.legend(fontsize=8)


#: what the relaxation figures draw, shared by their captions
_RELAXATION_TEXT = ("Left: faint lines, the reference's replicas; solid, their mean and the "
                    "mean of the DPDE runs at the fitted parameters; dashed, the exponential "
                    "fitted to the reference, A exp(-t/tau). Right: the relaxation time tau "
                    "of DPDE runs (points, one standard error) against the parameter, the "
                    "model fitted to them (line), the reference's tau (band, one standard "
                    "error) and the calibrated value (vertical band).")


def sigma_figure(result, units="reduced"):
    """The figure of :func:`plot_sigma` (not written)."""
    units = _units(units)
    fig, axes = fg.figure(2, ncols=2, width=5.0, height=4.0)
    n_out = _relaxation_panel(axes[0], result.sigma_reference, result.sigma_reference_fit,
                              result.sigma_dpde, "T_ext - T_int", units)
    _calibration_panel(axes[1], result.sigma, result.sigma_reference_fit.tau,
                       result.sigma_reference_fit.tau_error, "sigma",
                       f"({units.label('mass*energy/time')})^1/2", units)
    axes[0].set_title("External/internal relaxation", fontsize=10)
    fg.add_caption(fig, [
        _units_line(units) + " T_ext: kinetic temperature of the centre-of-mass motion; "
        "T_int: internal temperature (of the internal energies, with the state law); their "
        "difference relaxes through the DPDE friction-fluctuation pair, amplitude sigma "
        "(gamma = sigma^2 / (2 T_i)). " + _RELAXATION_TEXT,
        fg.clipped_note({"T_ext - T_int": n_out}, samples="the mean curves")])
    return fig


def plot_sigma(result, path, units="reduced"):
    """``sigma_relaxation.png``: :func:`sigma_figure`."""
    return fg.save(sigma_figure(result, units), path, dpi=120)


def kappa_figure(result, units="reduced"):
    """The figure of :func:`plot_kappa` (not written)."""
    units = _units(units)
    fig, axes = fg.figure(2, ncols=2, width=5.0, height=4.0)
    fit = result.kappa_reference_fit
    n_out = _relaxation_panel(axes[0], result.kappa_reference, fit, result.kappa_dpde,
                              "T_int(left) - T_int(right)", units,
                              fit.t_min if fit is not None else 0.0)
    _calibration_panel(axes[1], result.kappa, result.kappa.target_tau,
                       result.kappa.target_error, "kappa",
                       units.label("energy^2/time"), units)
    axes[0].set_title("Internal-temperature difference between halves", fontsize=10)
    fg.add_caption(fig, [
        _units_line(units) + " T_int(left) - T_int(right): difference of the internal "
        "temperatures of the two halves of the box, relaxing through the heat conduction "
        "between the internal energies of neighbouring mesoparticles (DPDE conductivity "
        "kappa). " + _RELAXATION_TEXT + " Dotted: where the fit starts.",
        fg.clipped_note({"T_int(left) - T_int(right)": n_out}, samples="the mean curves")])
    return fig


def plot_kappa(result, path, units="reduced"):
    """``kappa_relaxation.png``: :func:`kappa_figure`."""
    return fg.save(kappa_figure(result, units), path, dpi=120)


def check_figure(result, time, diff, fit, units="reduced"):
    """The figure of :func:`plot_check` (not written)."""
    units = _units(units)
    fig, (ax,) = fg.figure(1, width=5.5, height=4.0)
    t, d = _mean_curve(result.sigma_reference)
    ax.plot(t, d, label="reference (mean)")
    ax.plot(time, diff, label=f"dissipy run dpde_input.toml (mean of {fit.n_replicas} seeds)")
    ax.plot(time, fit.model(time), "--", label=f"fit tau = {fit.tau:.3g} +- "
            f"{fit.tau_error:.2g} {units.label('time')}")
    ax.axhline(0, color="0.5", lw=0.5)
    ax.set_xlabel(fg.axis_label("time t", units.label("time")))
    ax.set_ylabel(fg.axis_label("T_ext - T_int", units.label("temperature")))
    n_out = fg.set_robust_ylim(ax, d, diff, np.zeros(1), skip=0.0)
    ax.legend(fontsize=8)
    fg.add_caption(fig, [
        _units_line(units) + " T_ext - T_int: kinetic temperature of the centre-of-mass "
        "motion minus the internal temperature, in the reference (mean of its replicas) and "
        "in the runs of the written DPDE input by dissipy run (mean over seeds); dashed: the "
        "exponential fitted to those runs, A exp(-t/tau).",
        fg.clipped_note({"T_ext - T_int": n_out}, samples="the mean curves")])
    return fig


def plot_check(result, time, diff, fit, path, units="reduced"):
    """``check.png``: :func:`check_figure`."""
    return fg.save(check_figure(result, time, diff, fit, units), path, dpi=120)


def _pm(value, error, digits=4):
    return f"{value:.{digits}g} ± {error:.2g}"


def markdown(cfg, result, summary: dict, files: dict, table: str = "cg_potential.table") -> str:
    """The text of ``report.md``."""
    fm = result.force_match
    lines = [f"# {cfg.title}", "",
             f"Input: `{cfg.source}`. Reduced units of the fine-grained model (k_B = 1).", "",
             "| parameter | value | how |", "|---|---|---|",
             f"| mass M | {result.mass:g} | sum of the {cfg.molecule.sites.__len__()} site "
             "masses |",
             f"| vibrational angular frequencies | "
             f"{', '.join(f'{w:.4g}' for w in result.modes.frequencies)} | normal modes of the "
             "mass-weighted Hessian (rigid motions projected out) |",
             f"| C_int (classical) | {result.heat_capacity:g} k_B | "
             f"{result.modes.n_vibrational} modes + {result.modes.rotational_dof} rotations / 2 |",
             f"| DPDE state law | "
             f"{', '.join(f'{k} = {v}' for k, v in summary['state_law'].items())} | "
             + ("ideal, C = C_int - 1 so that <eps> = C_int T in equilibrium |"
                if cfg.state_law.mesoscale == "classical" else "Bose-Einstein of the modes |"),
             f"| pair potential | table `{table}`, r_cut = {fm.r_max:g} | "
             f"force matching, {fm.n_frames} frames, relative residual {fm.residual:.3f} |",
             f"| tau of T_ext - T_int (reference) | "
             f"{_pm(result.sigma_reference_fit.tau, result.sigma_reference_fit.tau_error)} | "
             f"{len(result.sigma_reference)} replicas, exponential fit, jackknife error |",
             f"| sigma | {_pm(result.sigma.value, result.sigma.error)} | tau(sigma) = a "
             f"sigma^b from {len(result.sigma.points)} DPDE runs |",
             f"| temperature where T_ext and T_int meet | reference "
             f"{_pm(*summary['final_temperature_reference'])}, DPDE "
             f"{_pm(*summary['final_temperature_dpde'])} | mean of the last 30 % of the "
             "runs; set by the heat capacities (state law and potential), not by sigma |"]
    if result.kappa is not None:
        k = result.kappa
        how = (f"1/tau = 1/tau_0 + c kappa from {len(k.points)} DPDE runs"
               if k.determined else f"**not determined**: {k.reason}")
        fit = result.kappa_reference_fit
        if fit is not None:
            lines.append(f"| slow tau of the halves' difference (reference) | "
                         f"{_pm(fit.tau, fit.tau_error)} | fit from t = {fit.t_min:.3g} |")
        lines.append(f"| kappa | {_pm(k.value, k.error)} | {how} |")
    else:
        lines.append("| kappa | 0 | not fitted (kappa.enabled = false) |")
    lines += ["", "## Check: the written input run by `dissipy run`", ""]
    chk = summary.get("check", {})
    if chk:
        lines.append(f"tau(DPDE run) = {_pm(chk['tau_dpde'], chk['tau_dpde_error'])}, "
                     f"tau(reference) = {_pm(chk['tau_reference'], chk['tau_reference_error'])}: "
                     f"difference {chk['difference_in_sigma']:.2f} combined standard errors "
                     f"({'agrees' if chk['within_2_sigma'] else 'DOES NOT agree'} within 2).")
    else:
        lines.append("(not run)")
    warnings = summary.get("warnings", [])
    if warnings:
        lines += ["", "## Warnings", ""] + [f"* {w}" for w in warnings]
    lines += ["", "## Files", ""]
    lines += [f"* `{name}`: {what}" for what, name in files.items()]
    lines += ["", "## Caveats", "",
              "* The DPDE model has one internal energy per molecule and one relaxation time; "
              "a reference whose internal modes relax on several time scales (rotations fast, "
              "stiff vibrations slow) is matched in its single-exponential fit only.",
              "* The potential is the many-body mean force projected on pairs at the "
              "reference state point (density, temperature); it is not transferable without "
              "checking.",
              "* Uncertainties are one standard error from replicas (relaxation times) and "
              "blocks of frames (force matching), propagated through the fits."]
    return "\n".join(lines) + "\n"


def write_report(cfg, result, summary, outdir, check=None) -> dict:
    """Write the figures and ``report.md``; returns ``{description: file name}``."""
    outdir = Path(outdir)
    files = {"tabulated CG pair potential (LAMMPS pair_style table format)":
             "cg_potential.table",
             "DPDE input for dissipy run": "dpde_input.toml",
             "fitted parameters (JSON)": "results.json"}
    plot_state_law(result, cfg, outdir / "state_law.png")
    files["internal energy laws"] = "state_law.png"
    plot_potential(result, outdir / "potential.png", cfg.units)
    files["fitted force, potential, pair histogram"] = "potential.png"
    plot_sigma(result, outdir / "sigma_relaxation.png", cfg.units)
    files["sigma calibration"] = "sigma_relaxation.png"
    if result.kappa is not None:
        plot_kappa(result, outdir / "kappa_relaxation.png", cfg.units)
        files["kappa calibration"] = "kappa_relaxation.png"
    if check is not None:
        plot_check(result, *check, outdir / "check.png", cfg.units)
        files["relaxation of the written input"] = "check.png"
        files["outputs of those runs (as written, then other seeds)"] = "dpde_run/, dpde_run_<k>/"
    files["this summary"] = "report.md"
    (outdir / "report.md").write_text(markdown(cfg, result, summary, files), encoding="utf-8")
    return files
