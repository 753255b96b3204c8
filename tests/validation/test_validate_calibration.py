"""Validation of the sigma calibration (slow tier, ``pytest -m validate``): recover a known
sigma from a DPDE "reference" relaxation.

Run with ``pytest -m validate tests/validation/test_validate_calibration.py -s`` to see the
measured figures (also attached with ``record_property``). About 40-45 s on one core.

Protocol. The reference is DPDE itself at ``sigma* = 1.5`` (kappa = 0): the standard soft
fluid (a = 25, r_c = 1, density 3, N = 500, dt = 0.04), ideal internal law C_v = 10, started
with the positions equilibrated at T_int = 1, the velocities rescaled to T_ext = 5 and the
internal energies drawn canonically at T_int = 1
(:func:`~dissipy.workflows.parametrize.calibrate.dpde_two_temperature`). Its relaxation time
``tau_ref`` (~2.43) and error come from ``R_REF`` replicas (seeds A) fitted together
(jackknife errors), from t = 0.4 (after the fast exchange between kinetic and potential
energy that the rescaled velocities start) to where the exponential has decayed to 5 %.
Then :func:`~dissipy.workflows.parametrize.calibrate.calibrate` starts from the guess 1.2 (20 % low)
with runs of ``R_RUN`` replicas each on other seeds (seeds B), and must give back
``sigma*`` within 5 % (the requirement) and within 3 reported standard errors.

Sizes, and why this passes by design, not by luck.

* A single N = 500 curve gives tau to about 7.5 % (spread over 108 seeds). That floor is
  set by the equilibrium fluctuations of T_ext - T_int, whose slow part relaxes with tau
  itself (Onsager's regression), giving a relative error ~ 2 s / A (s ~ 0.8 T / sqrt(N) the
  size of the slow fluctuations, A ~ 2.9 the amplitude after the fast transient). The
  large start difference T_ext - T_int = 4, with the final temperature held near 1.4 by the
  large internal heat capacity, keeps A / s large; a start at (T_ext, T_int) = (3, 1) needs
  four times as many replicas.
* tau ~ sigma^b with b ~ -1.8 (measured), so one curve fixes sigma to ~4 %; the reference
  (32 replicas) contributes ~0.75 %, the calibration runs (16 replicas each, three runs
  interpolated) ~1 %: the reported errors are 0.9-1.3 %. The 5 % requirement is then about
  4 reported standard errors away, and the 3-standard-error check tests the reported error
  itself.
* Every run must cover its default fit window (3 tau; 12 time units for the guess,
  tau ~ 3.8): a curve cut short is fitted over a shorter window relative to tau, which for
  this not-quite-exponential relaxation lowers tau and biased sigma by about -1 % in trials.
* Dry runs with these sizes over six other seed pairs gave sigma - sigma* of +0.7, +2.4,
  +1.4, +0.4, +2.1 and -0.7 % (0.6, 1.9, 1.4, 0.5, 1.9 and -0.7 reported errors); with half
  the replicas, twelve pairs gave -1.6 % to +1.2 % (|z| <= 1.2). The power-law interpolation
  over the runs has a small bias of its own (~+0.3 %, from the curvature of ln tau against
  ln sigma), far below the tolerance.
"""

import numpy as np
import pytest

import dissipy as dp
from dissipy.workflows.parametrize.calibrate import MesoModel, calibrate, sigma_runner
from dissipy.statelaws import IdealLaw

pytestmark = pytest.mark.validate

SIGMA_STAR = 1.5
GUESS = 1.2
N, C_V = 500, 10.0
T_EXT, T_INT = 5.0, 1.0
STEPS, EVERY, EQUILIBRATE = 300, 5, 100        # 12 time units: > 3 tau at sigma = 1.2
T_MIN = 0.4
R_REF, R_RUN = 32, 16
SEED_REF, SEED_RUN = 1001, 2002


def report(record_property, name, value):
    """Attach a measured figure to the test report and print it (visible with ``-s``)."""
    record_property(name, value)
    print(f"[dissipy validation] {name} = {value}")


def model():
    soft = dp.forces.SoftRepulsion()
    soft.params[("M", "M")] = dict(a=25.0, r_cut=1.0)
    return MesoModel(forces=[soft], law=IdealLaw(C_V), mass=1.0, density=3.0, n_particles=N,
                     r_cut=1.0, timestep=0.04, integrator="dpde_metropolis")


def test_sigma_is_recovered_from_a_dpde_reference(record_property):
    m = model()
    kw = dict(T_ext=T_EXT, T_int=T_INT, steps=STEPS, sample_every=EVERY, t_min=T_MIN,
              equilibrate_steps=EQUILIBRATE)
    reference = sigma_runner(m, seed=SEED_REF, replicas=R_REF, **kw)
    ref_fit = reference(SIGMA_STAR)
    report(record_property, "tau_ref_and_error", (round(ref_fit.tau, 4),
                                                   round(ref_fit.tau_error, 4)))
    assert ref_fit.method == "replicas" and ref_fit.n_replicas == R_REF
    assert ref_fit.relative_error < 0.02

    run = sigma_runner(m, seed=SEED_RUN, replicas=R_RUN, **kw)
    cal = calibrate(ref_fit.tau, ref_fit.tau_error, run, guess=GUESS, kind="sigma",
                    max_runs=5)
    points = [(round(p, 4), round(t, 4), round(e, 4)) for p, t, e in cal.points]
    report(record_property, "runs_sigma_tau_error", points)
    report(record_property, "sigma_fit_and_error", (round(cal.value, 4), round(cal.error, 4)))
    report(record_property, "exponent_b", round(cal.parameters["b"], 3))
    deviation = (cal.value - SIGMA_STAR) / SIGMA_STAR
    report(record_property, "relative_deviation", round(deviation, 4))
    report(record_property, "deviation_in_reported_errors",
           round((cal.value - SIGMA_STAR) / cal.error, 2))
    assert cal.determined
    assert len(cal.points) <= 5
    assert abs(deviation) < 0.05
    assert abs(cal.value - SIGMA_STAR) < 3.0 * cal.error
    # the reported error is of the size the replica counts predict (~1 %), not inflated
    assert 0.004 < cal.error / cal.value < 0.025
    # tau ~ sigma^b with b near -2 (the friction scales like sigma^2)
    assert -2.3 < cal.parameters["b"] < -1.3
    # DPDE at the calibrated sigma reproduces the reference curve's time scale
    assert np.isclose(cal.curve(cal.value), ref_fit.tau, rtol=1e-9)
