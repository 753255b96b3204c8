"""examples/reactive_sdpd_vs_dpde.py: one reactive ideal gas, a supported detonation in
reactive DPDE and in reactive SDPD (issue 23, item 3).

The material and the set-up are the example's (its functions are imported from the script):
an ideal gas with ``gamma = 13/11``, ``q = 100`` per unit mass, Arrhenius ``Z = 5e4``,
``E_a = 60`` (``T_0 = 1``), driven at ``u_p = 1.3 u_CJ`` by a symmetric impact whose central
slab starts in the burnt state; the example's ``--quick`` boxes, fixed seeds
(``validate``: about five minutes on one shared core, with compilation).

- Control: without the impact the bulk hardly reacts. DPDE: the canonical law of the
  internal energies is ``Gamma(C + 1, T_0)``, so independent particles react at the mean
  rate ``<Z exp(-E_a C / eps)>`` (computed here by quadrature, independently of the code):
  the mean progress after ``t`` is at least about ``<k> t`` (asserted >= half of it; a
  reacted particle heats its neighbours, so the measured progress is larger: about 9 times
  in the full box of docs/sdpd.md) and it must stay below 5 %. SDPD: the particle
  temperatures hardly fluctuate (``K = 24`` molecules), ``k(T_0) t ~ 1e-21``: below 1e-6.
- The detonation, what holds: energy conserved (``|E_drift| < 1e-4``, the reaction heat
  counted) and the front driven by the heat of reaction (``D`` above the inert shock speed
  ``D(u_p, q = 0) = 5.99`` by more than 5 fit errors). The quick boxes are too short for a
  burnt region behind the front away from the initial slab; the burnt state of the full
  runs (kinetic temperature 21.4-22.4 against ``T_1 = 21.85``) is in docs/sdpd.md.
- The issue's criterion, not met (``xfail``, strict): ``|D_SDPD - D_DPDE| <= 3`` combined
  fit errors and each ``D`` within 3 fit errors of ``D(u_p) = 9.342``. In these short boxes
  the fronts are still accelerating (the speeds over the two halves of the window differ by
  several errors), the SDPD front more slowly than the DPDE one. In a box of length 240
  over ``t = 6-9`` (docs/sdpd.md, too long for a test) the two agree (9.068 +- 0.024 SDPD,
  9.138 +- 0.028 DPDE) but both stay 2-3 % below ``D(u_p)``.
  Errors: line fits of the front positions with the variance corrected for correlated
  residuals (``dissipy.shock.analysis.fit_front``), one seed.
"""

import importlib.util
import math
from pathlib import Path

import numpy as np
import pytest

SCRIPT = Path(__file__).resolve().parents[2] / "examples" / "reactive_sdpd_vs_dpde.py"


def _example():
    spec = importlib.util.spec_from_file_location("reactive_sdpd_vs_dpde_example", SCRIPT)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _mean_dpde_rate(ex, T):
    """``<Z exp(-E_a C / eps)>`` over ``eps ~ Gamma(C + 1, T)`` (trapezoid, fine grid)."""
    c = ex.C_INT
    eps = np.linspace(1e-6, T * (c + 1 + 80.0 * math.sqrt(c + 1)), 400001)
    log_pdf = c * np.log(eps) - eps / T - math.lgamma(c + 1) - (c + 1) * math.log(T)
    y = np.exp(log_pdf - ex.EA * c / eps) * ex.Z
    return float(np.sum(0.5 * (y[1:] + y[:-1]) * np.diff(eps)))


@pytest.fixture(scope="module")
def detonations():
    ex = _example()
    cfg = dict(ex.QUICK)
    out = {}
    for which in ("dpde", "sdpd"):
        r = ex.run(which, cfg, seed=1, log=lambda *a: None)
        out[which] = (r, ex.analyse(r, cfg))
    return ex, out


@pytest.mark.validate
def test_the_bulk_hardly_reacts_without_the_impact():
    ex = _example()
    cfg = dict(ex.QUICK, L={"dpde": 40.0, "sdpd": 40.0})
    r = ex.run("dpde", cfg, seed=11, control=True, log=lambda *a: None)
    lam, t = r["lambda_mean"][-1], r["times"][-1]
    expected = _mean_dpde_rate(ex, ex.T0) * t
    assert 0.5 * expected <= lam < 0.05, (lam, expected)
    r = ex.run("sdpd", cfg, seed=11, control=True, log=lambda *a: None)
    assert r["lambda_mean"][-1] < 1e-6, r["lambda_mean"][-1]


@pytest.mark.validate
def test_the_detonation_conserves_energy_and_is_driven_by_the_reaction(detonations):
    ex, out = detonations
    D_inert = ex.d_of_u(ex.OVERDRIVE * ex.cj()[1], 0.0)
    for which, (r, a) in out.items():
        assert abs(r["E_drift"]) < 1e-4, (which, r["E_drift"])
        assert a["D"] - D_inert > 5.0 * a["D_err"], (which, a["D"], a["D_err"], D_inert)


@pytest.mark.validate
@pytest.mark.xfail(strict=True, reason="issue 23 item 3 not met: in the quick boxes the fronts "
                   "are not yet steady and the SDPD one is slower; in a long box they agree "
                   "but stay 2-3 % below D(u_p) (docs/sdpd.md)")
def test_the_detonation_speeds_agree_with_each_other_and_with_the_analytic(detonations):
    ex, out = detonations
    D_an = ex.downstream(ex.OVERDRIVE * ex.cj()[1])[0]
    d, s = out["dpde"][1], out["sdpd"][1]
    comb = math.hypot(d["D_err"], s["D_err"])
    assert abs(s["D"] - d["D"]) <= 3.0 * comb, (s["D"], d["D"], comb)
    for which, (_, a) in out.items():
        assert abs(a["D"] - D_an) <= 3.0 * a["D_err"], (which, a["D"], a["D_err"], D_an)
