"""``dissipy plot DIR``: PNG plots of ``thermo.csv`` (and ``rdf.csv`` when g(r) was sampled,
and space-time maps and snapshots of ``profiles/`` when profiles were written).

DPDE runs (``thermo.csv`` with ``T_int``) also get ``temperatures.png``: ``T_kin``,
``T_int`` (harmonic estimator) and ``T_int_mean`` against time on one axis, so that the
relaxation of a two-temperature start shows as curves that meet.

Uses matplotlib's Agg canvas directly (no pyplot, no display needed).
"""

from pathlib import Path

import numpy as np

from ..config.errors import ConfigError, Problem
from ..io import outdir as od
from ..io.thermo_csv import read_thermo
from .figures import figure as _figure
from .plot_profiles import plot_profiles


def plot_thermo(path, out, columns=None) -> Path:
    """Each thermo column against time, one panel per column, into PNG ``out``."""
    names, units, rows = read_thermo(path)
    if not rows:
        raise ConfigError([Problem("thermo.csv", "has no rows to plot", str(path))], str(path))
    data = np.array(rows)
    x_name = "time" if "time" in names else "step"
    ix = names.index(x_name)
    if columns is None:  # every column with data (pressure_all is NaN for splitting schemes)
        wanted = [c for k, c in enumerate(names)
                  if c not in ("step", "time") and np.isfinite(data[:, k]).any()]
    else:
        wanted = list(columns)
    unknown = [c for c in wanted if c not in names]
    if unknown:
        raise ConfigError([Problem("--columns", f"unknown column(s); {path} has "
                                   f"{', '.join(names)}", ",".join(unknown))], str(path))
    fig, axes = _figure(len(wanted))
    for ax, c in zip(axes, wanted):
        k = names.index(c)
        ax.plot(data[:, ix], data[:, k], lw=1.0)
        ax.set_xlabel(f"{x_name} [{units[ix]}]")
        ax.set_ylabel(f"{c} [{units[k]}]")
    fig.savefig(out, dpi=100)
    return Path(out)


#: the curves of temperatures.png, in drawing order, with their legend labels
TEMPERATURE_CURVES = (("T_kin", "T_kin (kinetic)"),
                      ("T_int", "T_int (internal, harmonic mean of T_i)"),
                      ("T_int_mean", "T_int_mean (arithmetic mean of T_i)"))


def plot_temperatures(path, out) -> Path | None:
    """``T_kin``, ``T_int`` and ``T_int_mean`` against time on one axis into PNG ``out``.

    Returns ``None`` (nothing written) when the file has no ``T_int`` column (not DPDE).
    """
    names, units, rows = read_thermo(path)
    if "T_int" not in names or not rows:
        return None
    data = np.array(rows)
    x_name = "time" if "time" in names else "step"
    ix = names.index(x_name)
    fig, (ax,) = _figure(1)
    fig.set_size_inches(6.0, 4.0)
    for c, label in TEMPERATURE_CURVES:
        if c in names:
            ax.plot(data[:, ix], data[:, names.index(c)], lw=1.2, label=label)
    ax.set_xlabel(f"{x_name} [{units[ix]}]")
    ax.set_ylabel(f"temperature [{units[names.index('T_int')]}]")
    ax.legend(frameon=False)
    fig.savefig(out, dpi=100)
    return Path(out)


def plot_rdf(path, out) -> Path:
    """g(r) with its standard error band into PNG ``out``."""
    names, units, rows = read_thermo(path)
    data = np.array(rows)
    fig, (ax,) = _figure(1)
    ax.plot(data[:, 0], data[:, 1], lw=1.2)
    if data.shape[1] > 2 and np.isfinite(data[:, 2]).any():
        ax.fill_between(data[:, 0], data[:, 1] - data[:, 2], data[:, 1] + data[:, 2], alpha=0.3)
    ax.axhline(1.0, color="grey", lw=0.5)
    ax.set_xlabel(f"r [{units[0]}]")
    ax.set_ylabel("g(r)")
    fig.savefig(out, dpi=100)
    return Path(out)


def plot_directory(directory, columns=None) -> list:
    """Plot what the output directory holds; returns the PNG paths written."""
    d = Path(directory)
    if not (d / od.THERMO).is_file():
        raise ConfigError([Problem("DIR", f"no {od.THERMO} here; give the output directory of "
                                   "a run", str(d))], "dissipy plot")
    written = [plot_thermo(d / od.THERMO, d / "thermo.png", columns)]
    temperatures = plot_temperatures(d / od.THERMO, d / "temperatures.png")
    if temperatures is not None:
        written.append(temperatures)
    if (d / od.RDF).is_file():
        written.append(plot_rdf(d / od.RDF, d / "rdf.png"))
    if any((d / od.PROFILES).glob("profile_*.csv")):
        written.extend(plot_profiles(d, d))
    return written
