"""The figure of ``examples/sdpd_measurements.py`` from synthetic measurements (no run): every
axis with its reduced unit, the plotted quantities defined in the caption (issue 20)."""

import importlib.util
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from dissipy.io import figures as fg

EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "sdpd_measurements.py"


@pytest.fixture(scope="module")
def example():
    spec = importlib.util.spec_from_file_location("sdpd_measurements_example", EXAMPLE)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _inputs(spike=False):
    t = np.linspace(0.0, 10.0, 200)
    wave = (t, np.exp(-0.05 * t) * np.cos(2.0 * t))
    z = (np.arange(24) + 0.5)
    half = 12.0
    prof = np.where(z < half, z * (half - z), -(z - half) * (24 - z)) * 0.028 / 10.0
    eq = []
    for K in (100.0, 337.5):
        tt = np.linspace(0.0, 30.0, 150)
        T = 1.0 + 0.01 * np.sin(tt + K)
        if spike:
            T = T.copy()
            T[100] = 50.0  # one wild sample: must not set the scale
        eq.append(({"K": K}, np.column_stack([tt, T, 1.0 + 0.001 * np.cos(tt), T, T])))
    return ({"ratio": 1.001}, wave, {"eta_input": 5.0, "ratio": 0.99},
            (z, prof, SimpleNamespace(slip=0.0)), eq)


def test_axes_carry_reduced_units_and_caption_defines(example, tmp_path):
    fig = example.measurements_figure(*_inputs())
    labels = [(ax.get_xlabel(), ax.get_ylabel()) for ax in fig.axes]
    assert labels == [("time t [tau]", "wave amplitude A(t) [sigma*m/tau]"),
                      ("height z [sigma]", "flow velocity v_x [sigma/tau]"),
                      ("time t [tau]", "temperature [epsilon/k_B]")]
    cap = fg.caption_text(fig)
    for text in ("Reduced units, k_B = 1", "A(t) = sum_i m_i v_x,i sin(k x_i)",
                 "c_EOS = sqrt((dP/drho)_S)", "v_x(z), the mean flow velocity",
                 "g = 0.028 sigma/tau^2", "T_kin, kinetic temperature",
                 "T_int, internal temperature"):
        assert text in cap, text
    fg.save(fig, tmp_path / "m.png")
    assert (tmp_path / "m.png").stat().st_size > 1000
    if Path("/tmp/figs").is_dir():
        fg.save(fig, Path("/tmp/figs") / "sdpd_measurements.png")


def test_temperature_limits_are_robust(example):
    fig = example.measurements_figure(*_inputs(spike=True))
    assert fig.axes[2].get_ylim()[1] < 2.0
    assert "not shown: temperature (2)" in fg.caption_text(fig)
