"""PNG plots of the shock-axis profiles of a run (``profiles/profile_*.csv``).

* ``spacetime.png``: space-time maps (position along the axis horizontal, time vertical,
  colour the value) of the mass density, the flow velocity along the axis ``u_a`` (or the
  transverse component when that one is more than twice larger: channel flows), the normal
  pressure ``P_aa``, the kinetic temperature ``T_kin`` and, for DPDE, the internal temperature
  ``T_int``; a shock is a straight edge whose slope is ``1/U_s``;
* ``profiles.png``: the same quantities against position at about five output times, and the
  kinetic temperatures parallel (``T_aa``, solid) and perpendicular (``(T_bb + T_cc)/2``,
  dashed) to the axis, which differ in the non-equilibrium zone behind a front.

Uses matplotlib's Agg canvas directly (no pyplot, no display needed), as
:mod:`dissipy.cli.plot`.
"""

from pathlib import Path

import numpy as np

from ..config.errors import ConfigError, Problem
from ..units import UnitSystem
from ..io.profile_writer import read_profiles
from ..analysis.profiles import AXIS_NAMES
from .figures import figure as _figure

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
    fig, axes = _figure(len(quantities), ncols=3)
    for ax, (title, dim, values, cmap) in zip(axes, quantities):
        mesh = ax.pcolormesh(p0.edges, t_edges, np.ma.masked_invalid(values), cmap=cmap,
                             shading="flat")
        fig.colorbar(mesh, ax=ax, label=f"{title} [{units.label(dim)}]")
        ax.set_xlabel(f"{p0.axis_name} [{units.label('length')}]")
        ax.set_ylabel(f"time [{units.label('time')}]")
        ax.set_title(title)
    fig.savefig(out, dpi=100)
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
    fig, axes = _figure(len(quantities) + 1, ncols=3)
    # lazy: matplotlib takes ~0.5 s to import; only plotting needs it
    from matplotlib import colormaps
    cmap = colormaps["viridis"]
    colours = [cmap(x) for x in np.linspace(0.0, 0.9, len(picks))]
    t_unit = units.label("time")
    for ax, (title, dim, values, _) in zip(axes, quantities):
        for colour, k in zip(colours, picks):
            ax.plot(p0.center, values[k], lw=1.2, color=colour,
                    label=f"t = {profiles[k].time:.4g} {t_unit}")
        ax.set_xlabel(f"{n} [{units.label('length')}]")
        ax.set_ylabel(f"{title} [{units.label(dim)}]")
    axes[0].legend(frameon=False, fontsize="small")
    ax = axes[len(quantities)]
    for colour, k in zip(colours, picks):
        t = profiles[k].T_kin
        ax.plot(p0.center, t[:, a], lw=1.2, color=colour)
        ax.plot(p0.center, t[:, perp].mean(axis=1), lw=1.2, ls="--", color=colour)
    b, c = AXIS_NAMES[perp[0]], AXIS_NAMES[perp[1]]
    ax.set_xlabel(f"{n} [{units.label('length')}]")
    ax.set_ylabel(f"temperature [{units.label('temperature')}]")
    ax.set_title(f"T_{n}{n} (solid), (T_{b}{b} + T_{c}{c})/2 (dashed)", fontsize="medium")
    fig.savefig(out, dpi=100)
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
