"""The figures of ``dissipy shock-compare`` from synthetic profiles (no run): units on every
axis, the plotted quantities defined in the caption, robust limits (issue 20)."""

from types import SimpleNamespace

import numpy as np
import pytest

from dissipy.io import figures as fg
from dissipy.workflows.shock.compare import (RunResult, ShockSetup, plot_profiles,
                                             plot_spacetime, profiles_figure,
                                             spacetime_figure)

L_X = 40.0


def _profile(t, u_p, *, t_int=True, spike=False):
    edges = np.linspace(0.0, L_X, 201)
    x = 0.5 * (edges[1:] + edges[:-1])
    front = 1.6 * u_p * t
    behind = x < front
    T = np.where(behind, 3.0, 1.0)
    if spike:
        T = T.copy()
        T[150] = 1e6  # one wild bin: must not set the scale
    return SimpleNamespace(
        time=t, edges=edges, center=x, number_density=np.where(behind, 1.3, 0.8),
        velocity=np.column_stack([np.where(behind, u_p, 0.0), np.zeros_like(x),
                                  np.zeros_like(x)]),
        T_kin=np.column_stack([T * 1.1, T * 0.95, T * 0.95]), T_kin_mean=T,
        T_int=np.where(behind, 2.0, 1.0) if t_int else np.full_like(x, np.nan))


def _comparisons(spike=False):
    times = np.arange(0.0, 5.01, 0.5)
    runs = {}
    for name in ("reference", "dpde", "dpd"):
        profiles = [_profile(t, 2.0, t_int=name != "dpd", spike=spike and name == "dpd")
                    for t in times]
        extra = ({"T_int_kinetic": [_profile(t, 2.0) for t in times]}
                 if name == "reference" else {})
        runs[name] = RunResult(name, 2.0, profiles, None, 1.0, 10, extra=extra)
    return [{"u_piston": 2.0, "time": 4.0, "runs": runs}]


SETUP = ShockSetup(lengths=(L_X, 8.0, 8.0), n_molecules=100, temperature=1.0,
                   dt_reference=0.005, dt_cg=0.01, every_reference=100, every_cg=50,
                   n_outputs=10, bin_width=0.2, seed=1)


def _labels(fig):
    return [(ax.get_xlabel(), ax.get_ylabel()) for ax in fig.axes if ax.axison]


def test_profiles_figure_units_and_definitions():
    fig = profiles_figure(_comparisons(), SETUP)
    panels = [ax for ax in fig.axes if ax.get_title()]
    assert len(panels) == 4
    for ax in panels:
        assert ax.get_xlabel() == "position along the shock axis x [sigma]"
        assert "tau" in ax.get_title() and "sigma/tau" in ax.get_title()
    ylabels = [ax.get_ylabel() for ax in panels]
    assert ylabels == ["n [1/sigma^3]", "u_x [sigma/tau]", "T_kin [epsilon/k_B]",
                       "T_int [epsilon/k_B]"]
    assert panels[0].get_title().startswith("number density; u_p = 2 sigma/tau, t = 4 tau")
    cap = fg.caption_text(fig)
    assert "Units: reduced" in cap
    for text in ("n: molecules", "u_x: mass-weighted mean velocity",
                 "T_kin: kinetic temperature", "T_xx", "T_int: temperature of the mean "
                 "internal energy", "2 KE_int/dof", "T0 = 1", "moving average over 3 bins"):
        assert text in cap, text
    # the legend names every model
    legend = [t.get_text() for leg in fig.legends for t in leg.get_texts()]
    assert legend == ["fine-grained reference", "DPDE", "DPD (isothermal)"]


def test_profiles_figure_robust_limits(tmp_path):
    fig = profiles_figure(_comparisons(spike=True), SETUP)
    t_kin = [ax for ax in fig.axes if ax.get_ylabel().startswith("T_kin")][0]
    assert t_kin.get_ylim()[1] < 10.0  # the 1e6 bin does not set the scale
    assert "not shown: T_kin (u_p = 2)" in fg.caption_text(fig)
    assert plot_profiles(tmp_path / "p.png", _comparisons(), SETUP).is_file()


def test_spacetime_figure_units_and_definitions(tmp_path):
    fig = spacetime_figure(_comparisons(spike=True))
    panels = [ax for ax in fig.axes if ax.get_title()]
    assert len(panels) == 3
    for ax in panels:
        assert (ax.get_xlabel(), ax.get_ylabel()) == ("x [sigma]", "t [tau]")
    colorbars = [ax for ax in fig.axes if not ax.get_title()]
    assert any(ax.get_ylabel() == "T_kin [epsilon/k_B]" for ax in colorbars)
    cap = fg.caption_text(fig)
    assert "T_kin(x, t): kinetic temperature" in cap and "1/U_s" in cap
    assert "end colours" in cap and "DPD (isothermal), u_p = 2" in cap
    mesh = panels[0].collections[0]
    assert mesh.get_clim()[1] < 10.0
    assert plot_spacetime(tmp_path / "s.png", _comparisons()).is_file()


def test_figures_label_physical_units():
    fig = spacetime_figure(_comparisons(), units="real")
    ax = [a for a in fig.axes if a.get_title()][0]
    assert (ax.get_xlabel(), ax.get_ylabel()) == ("x [angstrom]", "t [fs]")
    assert "Units: real" in fg.caption_text(fig)


@pytest.mark.parametrize("name", ["compare_profiles.png", "compare_spacetime.png"])
def test_write_for_inspection(name):
    """Writes the figures to /tmp/figs when it exists (to look at them)."""
    from pathlib import Path

    out = Path("/tmp/figs")
    if not out.is_dir():
        pytest.skip("no /tmp/figs")
    if name == "compare_profiles.png":
        plot_profiles(out / name, _comparisons(), SETUP)
    else:
        plot_spacetime(out / name, _comparisons())
