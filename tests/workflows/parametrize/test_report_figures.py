"""The figures of ``dissipy parametrize`` from synthetic results (no run): units on every
axis, the plotted quantities defined in the caption, robust limits (issue 20)."""

from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from dissipy.io import figures as fg
from dissipy.molecules.modes import NormalModes
from dissipy.workflows.parametrize import report


def _curves(tau, n=3, amplitude=1.0, spike=False):
    t = np.linspace(0.0, 5.0, 101)
    out = []
    for k in range(n):
        d = amplitude * np.exp(-t / tau) + 0.01 * np.sin(7 * t + k)
        if spike and k == 0:
            d = d.copy()
            d[60] = 1e4  # one wild sample: must not set the scale
        out.append(SimpleNamespace(time=t, difference=d))
    return out


def _fit(tau, amplitude=1.0):
    return SimpleNamespace(tau=tau, tau_error=0.05 * tau, t_min=0.3, n_replicas=4,
                           model=lambda t: amplitude * np.exp(-np.asarray(t) / tau))


def _calibration(value, target):
    return SimpleNamespace(points=[(0.5 * value, 2 * target, 0.1), (value, target, 0.05),
                                   (2 * value, 0.5 * target, 0.03)],
                           curve=lambda p: target * value / np.asarray(p), determined=True,
                           value=value, error=0.1 * value, target_tau=target,
                           target_error=0.05 * target)


def _result(spike=False):
    r_edges = np.linspace(0.5, 2.5, 41)
    fm = SimpleNamespace(
        r_lo=0.5, r_max=2.5, residual=0.123, n_frames=40,
        force=lambda r: 10.0 * (2.5 - r) ** 3 - 1.0, force_error=lambda r: 0.05 + 0.0 * r,
        potential=lambda r: 2.5 * (2.5 - r) ** 4 - (2.5 - r),
        histogram=np.arange(40.0), histogram_edges=r_edges)
    modes = NormalModes(frequencies=np.array([1.0, 2.0, 3.0]), vectors=np.zeros((9, 3)),
                        n_rigid=6, linear=False, n_vibrational=3, rotational_dof=3,
                        eigenvalues=np.array([1.0, 4.0, 9.0]))
    return SimpleNamespace(
        modes=modes, force_match=fm,
        sigma_reference=_curves(1.0, spike=spike), sigma_reference_fit=_fit(1.0),
        sigma_dpde=_curves(1.1, n=2), sigma=_calibration(2.0, 1.0),
        kappa_reference=_curves(0.5, amplitude=0.4), kappa_reference_fit=_fit(0.5, 0.4),
        kappa_dpde=_curves(0.55, n=2, amplitude=0.4), kappa=_calibration(3.0, 0.5))


CFG = SimpleNamespace(units="reduced", reference=SimpleNamespace(temperature=1.0),
                      sigma=SimpleNamespace(T_ext=1.5, T_int=0.5),
                      state_law=SimpleNamespace(hbar=0.5))


def _check_args():
    t = np.linspace(0.0, 5.0, 51)
    return t, np.exp(-t / 1.05), _fit(1.05)


def _figures():
    res = _result()
    return {"state_law.png": report.state_law_figure(res, CFG),
            "potential.png": report.potential_figure(res),
            "sigma_relaxation.png": report.sigma_figure(res),
            "kappa_relaxation.png": report.kappa_figure(res),
            "check.png": report.check_figure(res, *_check_args())}


def _units(label):
    return label.endswith("]") and "[" in label


def test_every_axis_names_its_unit_and_every_caption_its_units():
    for name, fig in _figures().items():
        for ax in fig.axes:
            assert _units(ax.get_xlabel()), (name, ax.get_xlabel())
            assert _units(ax.get_ylabel()), (name, ax.get_ylabel())
        assert "Units: reduced units" in fg.caption_text(fig), name


def test_labels_and_definitions():
    figs = _figures()
    ax = figs["state_law.png"].axes[0]
    assert ax.get_xlabel() == "temperature k_B T [epsilon/k_B]"
    assert ax.get_ylabel() == "internal energy per molecule eps [epsilon]"
    assert "C_int = n_vibrational + rotational_dof/2 = 4.5" in fg.caption_text(
        figs["state_law.png"])
    pot = figs["potential.png"].axes
    assert [a.get_ylabel() for a in pot] == ["pair force F [epsilon/sigma]",
                                             "pair potential U [epsilon]", "pairs sampled [1]"]
    assert all(a.get_xlabel() == "centre-of-mass distance r [sigma]" for a in pot)
    cap = fg.caption_text(figs["potential.png"])
    assert "F(r): the centre-of-mass pair force" in cap and "U(r): its potential" in cap
    sig = figs["sigma_relaxation.png"].axes
    assert sig[0].get_ylabel() == "T_ext - T_int [epsilon/k_B]"
    assert sig[0].get_xlabel() == "time t [tau]"
    assert sig[1].get_xlabel() == "sigma [(m*epsilon/tau)^1/2]"
    assert sig[1].get_ylabel() == "relaxation time tau [tau]"
    cap = fg.caption_text(figs["sigma_relaxation.png"])
    assert "T_ext: kinetic temperature of the centre-of-mass motion" in cap
    assert "A exp(-t/tau)" in cap
    kap = figs["kappa_relaxation.png"].axes
    assert kap[1].get_xlabel() == "kappa [epsilon^2/tau]"
    assert "T_int(left) - T_int(right): difference" in fg.caption_text(
        figs["kappa_relaxation.png"])
    assert "dissipy run" in fg.caption_text(figs["check.png"])


def test_relaxation_limits_are_robust():
    fig = report.sigma_figure(_result(spike=True))
    assert fig.axes[0].get_ylim()[1] < 100.0
    assert "not shown: T_ext - T_int" in fg.caption_text(fig)


def test_write_report_figures(tmp_path):
    res = _result()
    report.plot_state_law(res, CFG, tmp_path / "a.png")
    report.plot_potential(res, tmp_path / "b.png", CFG.units)
    report.plot_sigma(res, tmp_path / "c.png", CFG.units)
    report.plot_kappa(res, tmp_path / "d.png", CFG.units)
    report.plot_check(res, *_check_args(), tmp_path / "e.png", CFG.units)
    assert all((tmp_path / f"{k}.png").stat().st_size > 1000 for k in "abcde")


def test_write_for_inspection():
    """Writes the figures to /tmp/figs when it exists (to look at them)."""
    out = Path("/tmp/figs")
    if not out.is_dir():
        pytest.skip("no /tmp/figs")
    for name, fig in _figures().items():
        fg.save(fig, out / name, dpi=100)
