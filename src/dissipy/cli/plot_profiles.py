"""PNG plots of the shock-axis profiles of a run (``profiles/profile_*.csv``).

* ``spacetime.png``: space-time maps (position along the axis horizontal, time vertical,
  colour the value) of the mass density, the flow velocity along the axis ``u_a`` (or the
  transverse component when that one is more than twice larger: channel flows), the normal
  pressure ``P_aa``, the kinetic temperature ``T_kin`` and, for DPDE, the internal temperature
  ``T_int``; a shock is a straight edge whose slope is ``1/U_s``;
* ``profiles.png``: the same quantities against position at about five output times, and the
  kinetic temperatures parallel (``T_aa``, solid) and perpendicular (``(T_bb + T_cc)/2``,
  dashed) to the axis, which differ in the non-equilibrium zone behind a front; these two are
  running means over neighbouring bins (:func:`running_average`, a window of about
  :data:`WINDOW_PARTICLES` particles: a single bin's temperature is too noisy to show the
  difference) at the last three of those times, as the panel says.

Colour scales and axis limits follow :mod:`dissipy.io.figures` (robust limits, every
quantity defined in the caption).

Uses matplotlib's Agg canvas directly (no pyplot, no display needed), as
:mod:`dissipy.cli.plot`.
"""

from pathlib import Path

import numpy as np

from ..config.errors import ConfigError, Problem
from ..units import UnitSystem
from ..io.profile_writer import read_profiles
from ..analysis.profiles import AXIS_NAMES
from ..io import figures as fg

SPACETIME = "spacetime.png"
SNAPSHOTS = "profiles.png"


def _units(profile):
    name = getattr(profile, "units", None)
    return UnitSystem(name if name else "reduced")


def _quantities(profiles):
    """``[(title, dimension, values (ntimes, nb), colour map)]`` to draw."""
    p0 = profiles[0]
    a = p0.axis
    n = AXIS_NAMES[a]
    # the flow component to show: along the axis (shocks) unless a transverse one carries
    # more (plane Poiseuille and Couette flows: u_x(z))
    vel = np.stack([p.velocity for p in profiles])
    rms = np.sqrt(np.nanmean(vel ** 2, axis=(0, 1))) if np.isfinite(vel).any() else np.zeros(3)
    c = a if not rms.max() > 2.0 * rms[a] else int(np.argmax(rms))
    out = [("mass_density", "mass/length^3",
            np.stack([p.mass_density for p in profiles]), "viridis"),
           (f"u_{AXIS_NAMES[c]}", "velocity", vel[:, :, c], "coolwarm"),
           (f"P_{n}{n}", "pressure", np.stack([p.pressure[:, a] for p in profiles]), "magma"),
           ("T_kin", "temperature", np.stack([p.T_kin_mean for p in profiles]), "inferno")]
    t_int = np.stack([p.T_int for p in profiles])
    if np.isfinite(t_int).any():
        out.append(("T_int", "temperature", t_int, "inferno"))
    progress = np.stack([p.progress for p in profiles])
    if np.isfinite(progress).any():  # reactive DPDE: the reaction zone
        out.append(("progress", "1", progress, "cividis"))
    return out


def define(title: str) -> str:
    """What a profile quantity of :func:`_quantities` is (for the captions)."""
    if title.startswith("u_"):
        return f"mean flow velocity along {title[2:]} (mass-weighted, per bin)"
    if title.startswith("P_"):
        return (f"normal pressure {title[2:]} (kinetic in the bin's flow frame + conservative "
                "virial)")
    if title == "T_kin":
        return "kinetic temperature in the bin's flow frame, (T_xx + T_yy + T_zz)/3"
    if title == "T_int":
        return "internal temperature, harmonic mean of the particles' T_i in the bin"
    return fg.define(title)


def _definitions(quantities) -> str:
    return "; ".join(f"{title}: {define(title)}" for title, *_ in quantities) + "."


#: particles that the window of :func:`running_average` holds at least, on average
WINDOW_PARTICLES = 600


def window_size(counts, target=WINDOW_PARTICLES, max_fraction=0.1) -> int:
    """Odd number of bins in a window holding about ``target`` particles (mean over the
    non-empty bins of ``counts``), at most ``max_fraction`` of the bins, at least 1."""
    c = np.asarray(counts, float)
    nb = c.shape[-1]
    c = c[c > 0]
    if c.size == 0:
        return 1
    k = min(int(np.ceil(target / c.mean())), int(max_fraction * nb))
    return max(1, k if k % 2 else k - 1)


def running_average(values, counts, k: int):
    """Centred running mean of ``values`` (``(nb,)`` or ``(nb, m)``) over ``k`` neighbouring
    bins, weighted by ``counts - 1`` (the degrees of freedom of a bin's temperature); NaN at
    empty bins."""
    v = np.asarray(values, float)
    flat = v.reshape(len(v), -1)
    w = np.clip(np.asarray(counts, float) - 1.0, 0.0, None)
    w = np.where(np.isfinite(flat).all(axis=1), w, 0.0)
    kernel = np.ones(k)
    den = np.convolve(w, kernel, mode="same")
    out = np.full(flat.shape, np.nan)
    ok = (den > 0) & (np.asarray(counts) > 0)
    for j in range(flat.shape[1]):
        num = np.convolve(w * np.where(np.isfinite(flat[:, j]), flat[:, j], 0.0), kernel,
                          mode="same")
        out[ok, j] = num[ok] / den[ok]
    return out.reshape(v.shape)


def _time_edges(times):
    t = np.asarray(times, dtype=float)
    if t.size == 1:
        return np.array([t[0] - 0.5, t[0] + 0.5])
    mid = 0.5 * (t[1:] + t[:-1])
    return np.concatenate([[t[0] - (mid[0] - t[0])], mid, [t[-1] + (t[-1] - mid[-1])]])


def _check(profiles, source):
    if not profiles:
        raise ConfigError([Problem("DIR", "holds no profiles (profiles/profile_*.csv); run "
                                   "with profile output on", str(source))], "dissipy plot")
    p0 = profiles[0]
    same = [p.axis == p0.axis and p.edges.shape == p0.edges.shape
            and np.allclose(p.edges, p0.edges) for p in profiles]
    if not all(same):
        bad = profiles[same.index(False)]
        raise ConfigError([Problem("DIR", f"the profile of step {bad.step} has other bins "
                                   f"than that of step {p0.step}; plot one binning at a time",
                                   str(source))], "dissipy plot")


def plot_spacetime(profiles, out) -> Path:
    """Space-time maps of the profiles (module docstring) into PNG ``out``."""
    _check(profiles, out)
    units = _units(profiles[0])
    p0 = profiles[0]
    times = [p.time for p in profiles]
    t_edges = _time_edges(times)
    quantities = _quantities(profiles)
    fig, axes = fg.figure(len(quantities), ncols=3)
    clipped = {}
    for ax, (title, dim, values, cmap) in zip(axes, quantities):
        limits = fg.robust_limits(values)  # rows in time order: the first frames are skipped
        vmin, vmax, clipped[title] = limits if limits is not None else (None, None, 0)
        mesh = ax.pcolormesh(p0.edges, t_edges, np.ma.masked_invalid(values), cmap=cmap,
                             shading="flat", vmin=vmin, vmax=vmax)
        fig.colorbar(mesh, ax=ax, label=fg.axis_label(title, units.label(dim)))
        ax.set_xlabel(fg.axis_label(p0.axis_name, units.label("length")))
        ax.set_ylabel(fg.axis_label("time", units.label("time")))
        ax.set_title(title)
    fg.add_caption(fig, [_definitions(quantities) + " Empty bins are white (densities 0).",
                         fg.clipped_note(clipped, "the values after the first 5 % of the "
                                         "output times", "drawn in the end colours")])
    fg.save(fig, out)
    return Path(out)


def snapshot_indices(n: int, k: int = 5) -> list:
    """About ``k`` indices spread evenly over ``n`` output times, first and last included."""
    if n <= k:
        return list(range(n))
    return sorted(set(np.linspace(0, n - 1, k).round().astype(int).tolist()))


def plot_snapshots(profiles, out, n_times: int = 5) -> Path:
    """Profiles at about ``n_times`` output times, and ``T_parallel`` vs ``T_perp``."""
    _check(profiles, out)
    units = _units(profiles[0])
    p0 = profiles[0]
    a = p0.axis
    n = AXIS_NAMES[a]
    perp = [d for d in range(3) if d != a]
    picks = snapshot_indices(len(profiles), n_times)
    quantities = _quantities(profiles)
    fig, axes = fg.figure(len(quantities) + 1, ncols=3)
    # lazy: matplotlib takes ~0.5 s to import; only plotting needs it
    from matplotlib import colormaps
    cmap = colormaps["viridis"]
    colours = [cmap(x) for x in np.linspace(0.0, 0.9, len(picks))]
    t_unit = units.label("time")
    length = fg.axis_label(n, units.label("length"))
    clipped = {}
    for ax, (title, dim, values, _) in zip(axes, quantities):
        for colour, k in zip(colours, picks):
            ax.plot(p0.center, values[k], lw=1.2, color=colour,
                    label=f"t = {profiles[k].time:.4g} {t_unit}")
        ax.set_xlabel(length)
        ax.set_ylabel(fg.axis_label(title, units.label(dim)))
        clipped[title] = fg.set_robust_ylim(ax, values[picks], skip=0.0)
    axes[0].legend(frameon=False, fontsize="small")
    ax = axes[len(quantities)]
    k_win = window_size(np.stack([p.count for p in profiles]))
    late = list(zip(colours, picks))[-3:]  # the last three times: readable, front developed
    drawn = []
    for colour, k in late:
        t = profiles[k].T_kin
        pair = running_average(np.column_stack([t[:, a], t[:, perp].mean(axis=1)]),
                               profiles[k].count, k_win)
        ax.plot(p0.center, pair[:, 0], lw=1.2, color=colour)
        ax.plot(p0.center, pair[:, 1], lw=1.2, ls="--", color=colour)
        drawn.append(pair)
    b, c = AXIS_NAMES[perp[0]], AXIS_NAMES[perp[1]]
    ax.set_xlabel(length)
    ax.set_ylabel(fg.axis_label("temperature", units.label("temperature")))
    width = k_win * float(np.mean(np.diff(p0.edges)))
    ax.set_title(f"T_{n}{n} (solid), (T_{b}{b} + T_{c}{c})/2 (dashed)\n"
                 f"running mean over {k_win} bins ({width:.3g} {units.label('length')}), "
                 f"last {len(late)} times", fontsize="small")
    clipped[f"T_{n}{n}, T_perp"] = fg.set_robust_ylim(ax, *drawn, skip=0.0)
    fg.add_caption(fig, [
        _definitions(quantities),
        f"T_{n}{n}: kinetic temperature along the axis, sum m (v_{n} - u_{n})^2 / (n_b - 1) in "
        f"the bin's flow frame; (T_{b}{b} + T_{c}{c})/2 across it; the two differ in the "
        f"non-equilibrium zone behind a front. Last panel: centred running means over "
        f"{k_win} neighbouring bins (about {WINDOW_PARTICLES} particles), weighted by "
        f"n_b - 1, at the last {len(late)} output times; one output time per colour (legend "
        f"of the first panel).",
        fg.clipped_note(clipped, "the drawn curves")])
    fg.save(fig, out)
    return Path(out)


def plot_profiles(directory, out_dir=None) -> list:
    """Plot the profiles of a run; returns the PNG paths written.

    Parameters
    ----------
    directory : path-like
        The run directory (holding ``profiles/``) or its ``profiles/`` folder.
    out_dir : path-like, optional
        Where to write ``spacetime.png`` and ``profiles.png`` (default ``directory``).
    """
    profiles = read_profiles(directory)
    _check(profiles, directory)
    out = Path(out_dir if out_dir is not None else directory)
    out.mkdir(parents=True, exist_ok=True)
    return [plot_spacetime(profiles, out / SPACETIME),
            plot_snapshots(profiles, out / SNAPSHOTS)]
