"""End to end: ``examples/parametrize_small.toml`` gives a DPDE model that relaxes as the
fine-grained reference does.

The example is run as ``dissipy parametrize`` runs it (fixed seeds). Assertions, each with the
error estimate it uses:

* the written input, run by ``dissipy run`` (as written and with three other seeds), has a
  relaxation time of ``T_ext - T_int`` within 2 combined standard errors of the reference's
  (both errors from the spread of independent runs by the jackknife,
  :func:`dissipy.parametrize.relaxation.fit_relaxation`);
* sigma is determined to better than 20 % (its propagated standard error);
* the temperature where ``T_ext`` and ``T_int`` meet agrees between DPDE and the reference
  within 3 combined standard errors (replica spread of the tail means) plus 2 % for the
  potential's state-point dependence: it is set by the heat capacities, so this checks the
  state law (``C = C_int - 1``) and the configurational energy of the fitted potential;
* the normal modes are those of the molecule (three, positive) and ``C_int = 4.5``.
"""

import json
from pathlib import Path

import pytest

from dissipy.workflows.parametrize.command import parametrize

pytestmark = pytest.mark.validate

EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "parametrize_small.toml"


@pytest.fixture(scope="module")
def summary(tmp_path_factory):
    out = tmp_path_factory.mktemp("parametrize_small")
    result = parametrize(EXAMPLE, out, log=lambda text: None)
    assert json.loads((out / "results.json").read_text()) == result
    return result


def test_written_input_relaxes_like_the_reference(summary):
    check = summary["check"]
    assert check["within_2_sigma"], check


def test_sigma_is_determined(summary):
    sigma, err = summary["sigma"]
    assert sigma > 0 and err < 0.2 * sigma


def test_meeting_temperature_matches(summary):
    t_ref, e_ref = summary["final_temperature_reference"]
    t_dpde, e_dpde = summary["final_temperature_dpde"]
    assert abs(t_ref - t_dpde) < 3 * (e_ref ** 2 + e_dpde ** 2) ** 0.5 + 0.02 * t_ref


def test_modes_and_heat_capacity(summary):
    assert len(summary["frequencies"]) == 3 and min(summary["frequencies"]) > 0
    assert summary["heat_capacity_reference"] == pytest.approx(4.5)
