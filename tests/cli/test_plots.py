"""The rules every plot follows (``dissipy.io.figures``, issue 20): units on every axis, constant
columns named in the caption instead of drawn, robust axis limits against start-up spikes,
every quantity defined; and what ``temperatures.png`` and the profile plots say about the
mean flow and their averaging. Figures are built on small synthetic files (no run)."""

import numpy as np
import pytest

from dissipy.analysis.profiles import Profile
from dissipy.cli import plot, plot_profiles as pp
from dissipy.io import figures as fg
from dissipy.io.profile_writer import read_profiles, write_profile
from dissipy.units import UnitSystem

HEADER = ("# dissipy 0.1.0 thermo; units = reduced\n"
          "step [1],time [tau],T_kin [epsilon/k_B],T_conf [epsilon/k_B],T_int [epsilon/k_B],"
          "pressure_all [epsilon/sigma^3],p_y [sigma*m/tau],rejected [1],"
          "piston_work [epsilon]\n")


def _thermo(path, n=40, spike=112.0):
    rng = np.random.default_rng(1)
    lines = [HEADER]
    for k in range(n):
        t_conf = spike if k == 0 else 1.1 + 0.02 * rng.standard_normal()
        lines.append(f"{50 * k},{0.5 * k},{1.0 + 0.03 * k},{t_conf},{1.0 + 0.001 * k},nan,"
                     f"{1e-13 * rng.standard_normal()},0,{10.0 * k}\n")
    path.write_text("".join(lines))
    return path


def _axis(fig, ylabel_start):
    return next(ax for ax in fig.axes if ax.get_ylabel().startswith(ylabel_start))


def test_robust_limits_ignore_a_start_up_spike_and_keep_a_ramp():
    series = np.r_[112.0, 1.1 + 0.01 * np.sin(np.arange(99))]
    lo, hi, out = fg.robust_limits(series)
    assert 1.0 < lo < 1.09 and 1.11 < hi < 1.2 and out == 1
    ramp = np.linspace(1.0, 2.1, 17)  # T_kin of the shock run: nothing is cut
    lo, hi, out = fg.robust_limits(ramp)
    assert lo < 1.0 and hi > 2.1 and out == 0


def test_constant_columns_are_named_not_drawn():
    data = np.column_stack([np.zeros(5), np.full(5, 60.0), 1e-13 * np.arange(5),
                            np.full(5, np.nan), np.arange(5.0)])
    varying, constant = fg.split_constant(["a", "b", "c", "d", "e"], data)
    assert varying == ["e"]
    assert constant == ["a = 0", "b = 60", "c ~ 0", "d: NaN"]


def test_thermo_png_rules(tmp_path):
    fig = plot.thermo_figure(_thermo(tmp_path / "thermo.csv"))
    ylabels = [ax.get_ylabel() for ax in fig.axes]
    # one panel per varying column, each axis with its unit
    assert ylabels == ["T_kin [epsilon/k_B]", "T_conf [epsilon/k_B]", "T_int [epsilon/k_B]",
                       "piston_work [epsilon]"]
    assert all(ax.get_xlabel() == "time [tau]" for ax in fig.axes)
    caption = fg.caption_text(fig)
    assert "Constant, not drawn: pressure_all: NaN; p_y ~ 0; rejected = 0." in caption
    # the step-0 spike of T_conf does not set the scale, and the caption says it is cut
    lo, hi = _axis(fig, "T_conf").get_ylim()
    assert hi < 2.0 and lo > 0.9
    assert "samples outside them not shown: T_conf (1)" in caption
    # every panel says what it draws
    titles = " ".join(" ".join(ax.get_title().split()) for ax in fig.axes)
    assert "configurational temperature" in titles and "includes any mean flow" in titles
    assert "work done by the wall" in titles


def test_thermo_png_columns_given_are_drawn(tmp_path):
    fig = plot.thermo_figure(_thermo(tmp_path / "thermo.csv"), columns=["rejected", "T_kin"])
    assert [ax.get_ylabel() for ax in fig.axes] == ["rejected [1]", "T_kin [epsilon/k_B]"]


def _profile(step, time, front, nb=60, count=100, rng=None):
    edges = np.linspace(0.0, 60.0, nb + 1)
    x = 0.5 * (edges[1:] + edges[:-1])
    behind = x < front
    t = np.ones((nb, 3)) + 0.15 * rng.standard_normal((nb, 3))
    t[behind] += 0.1
    vel = np.zeros((nb, 3))
    vel[behind, 0] = 2.0
    cols = {"x": x, "count": np.full(nb, float(count)), "number_density": np.full(nb, 3.0),
            "mass_density": np.where(behind, 4.5, 3.0), "u_x": vel[:, 0], "u_y": vel[:, 1],
            "u_z": vel[:, 2], "T_xx": t[:, 0], "T_yy": t[:, 1], "T_zz": t[:, 2],
            "T_kin": t.mean(axis=1), "P_xx": np.where(behind, 60.0, 23.0),
            "P_yy": np.full(nb, 23.0), "P_zz": np.full(nb, 23.0), "T_int": np.ones(nb)}
    return Profile.from_columns(step, time, "x", edges, cols, units="reduced")


@pytest.fixture
def shock_dir(tmp_path):
    rng = np.random.default_rng(3)
    (tmp_path / "profiles").mkdir()
    for k in range(5):
        p = _profile(100 * k, 2.0 * k, 6.0 * 2.0 * k, rng=rng)
        write_profile(tmp_path / "profiles" / f"profile_{100 * k:09d}.csv", p,
                      UnitSystem("reduced"))
    _thermo(tmp_path / "thermo.csv", n=17, spike=1.02)
    return tmp_path


def test_temperatures_png_says_t_kin_includes_the_flow(shock_dir):
    profiles = read_profiles(shock_dir)
    fig = plot.temperatures_figure(shock_dir / "thermo.csv", profiles)
    (ax,) = fig.axes
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert any("includes the mean flow" in s for s in labels)
    assert plot.FLOW_FRAME_LABEL in labels
    assert "counts in it" in fg.caption_text(fig)
    assert ax.get_ylabel() == "temperature [epsilon/k_B]"
    # the flow-frame temperature is the (n_b - 1)-weighted mean of the bins' T_kin
    t, flow = plot.flow_frame_temperature(profiles)
    assert flow[0] == pytest.approx(np.mean(profiles[0].T_kin_mean))


def test_temperature_anisotropy_panel_is_smoothed_and_says_so(shock_dir, tmp_path):
    counts = np.full(60, 100.0)
    k = pp.window_size(counts)
    assert k % 2 == 1 and k * 100 >= pp.WINDOW_PARTICLES - 100
    rng = np.random.default_rng(0)
    noisy = 1.0 + 0.2 * rng.standard_normal(60)
    smooth = pp.running_average(noisy, counts, k)
    h = k // 2
    assert smooth[20] == pytest.approx(noisy[20 - h:21 + h].mean())  # equal counts: plain mean
    assert np.std(smooth[k:-k]) < 0.7 * np.std(noisy)
    counts[:5] = 0  # behind the piston: no particles, no value
    assert np.isnan(pp.running_average(noisy, counts, k)[:5]).all()
    assert pp.plot_snapshots(read_profiles(shock_dir), tmp_path / "profiles.png").is_file()


def test_profile_figures_define_every_quantity_and_label_units(shock_dir, tmp_path,
                                                               monkeypatch):
    from matplotlib.figure import Figure
    saved = []
    save = fg.save
    monkeypatch.setattr(fg, "save", lambda fig, out, dpi=100: saved.append(fig) or
                        save(fig, out, dpi))
    pp.plot_profiles(shock_dir, tmp_path)
    spacetime, snapshots = saved
    assert isinstance(spacetime, Figure)
    for fig in saved:
        caption = fg.caption_text(fig)
        for q in ("mass_density:", "u_x: mean flow velocity", "P_xx: normal pressure",
                  "T_kin: kinetic temperature", "T_int: internal temperature"):
            assert q in caption, q
        for ax in fig.axes:
            if ax.get_xlabel():
                assert "[" in ax.get_xlabel() and "[" in ax.get_ylabel(), ax.get_ylabel()
    title = " ".join(snapshots.axes[5].get_title().split())
    assert "running mean over" in title and "bins" in title
    assert "running means over" in fg.caption_text(snapshots)


def test_rdf_png_labels_and_caption(tmp_path):
    path = tmp_path / "rdf.csv"
    r = np.linspace(0.05, 2.0, 40)
    path.write_text("# dissipy rdf\nr [sigma],g [1],g_err [1]\n" + "".join(
        f"{x},{1 + np.exp(-(x - 1) ** 2 / 0.02)},0.01\n" for x in r))
    fig = plot.rdf_figure(path)
    (ax,) = fig.axes
    assert ax.get_xlabel() == "r [sigma]" and ax.get_ylabel() == "g(r) [1]"
    assert "radial distribution function" in fg.caption_text(fig)
    assert ax.get_ylim()[1] > 2.0  # the peak is drawn
