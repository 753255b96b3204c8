"""Statistical validation of the adaptive-resolution coupling (``-m validate``): with the
converged thermodynamic force, the density and kinetic-temperature profiles across the
DPDE/SDPD interfaces are flat, and no particles drift between the regions.

The system is that of ``examples/coupled_equilibrium.py`` in a narrower box: 1152 particles
in 24 x 4 x 4 (``n = 3``), soft DPDE (``a = 25``, ``r_c = 1``) in a slab of width 8 around
``x = 12``, cos^2 buffers of width 3, SDPD (Lucy, ``h = 1.6``, ``K = 1``) elsewhere, the
calibrated mean-field law (``alpha = 0.09487``), a DPD thermostat (``gamma = 4.5``,
``k_B T = 1``), ``dt = 0.01``. The thermodynamic-force table is loaded from
``tests/data/coupling_thermodynamic_force.json``, produced by two rounds of the iteration
(one thread, about 4 and 5 minutes on a loaded 2-core machine; the page "Adaptive
resolution" gives the densities of each iteration)::

    NUMBA_NUM_THREADS=1 python examples/coupled_equilibrium.py --out out/thf \\
        --alpha 0.09486956272553677 --cross 4 --thf-iterations 10 --thf-steps 4000 \\
        --thf-nodes 20 --thf-inner 1 --thf-outer 1 --thf-smoothing 0.3 --thf-relax 0.5
    NUMBA_NUM_THREADS=1 python examples/coupled_equilibrium.py --out out/thf2 \\
        --alpha 0.09486956272553677 --cross 4 --thf-table out/thf/thermodynamic_force.json \\
        --thf-iterations 3 --thf-steps 8000 --thf-smoothing 0.5 --thf-relax 0.5 \\
        --production 100

(``out/thf2/thermodynamic_force.json``; seed 1, stopped by the driver's criterion after 3
updates in each round). The test runs its own simulation with that table (seed 11, not
the seed of the iteration): 1000 warm-up steps, then 20000 steps sampled every 10
(131-190 s on the loaded machine).

*Tolerances.* The density and the kinetic temperature are measured in the 24 bins of width
0.5 in ``s = |x - 12|`` from 0 to 12 (both sides folded: 48 particles a bin on average):
slab, buffers and SDPD region. Each bin's error is the block error of 20 blocks of 1000
steps (:func:`helpers.block_average`), measured 0.005-0.013 for the density and
0.004-0.008 for the temperature. The reference density is exactly ``N/V = 3``; the
temperature bins are compared with their common mean. A bin fails if it is more than 4.5
of its errors away. The block error is itself uncertain (20 blocks: the ratio is a
Student t with 19 degrees of freedom), and ``P(|t_19| > 4.5) = 2.5e-4``, so the 48
comparisons fail by chance in about 1 % of seeds; seed 11 is fixed.

*Measured with the table (seed 11):* density 2.990-3.022, at most 1.7 errors from 3;
temperature 0.989-1.014 about a mean 1.001, at most 2.0 errors.

*It fails on the untreated dip.* Without the table (``run(treated=False)``: the same seed
and length), the bins ``s = 4-4.5`` and ``4.5-5`` measured 2.960 +- 0.006 and
2.942 +- 0.006: 6.6 and 10.0 errors below 3.

*Drift.* The numbers of particles with ``w = 1`` and with ``w = 0``, averaged over the
first and the second half of the run (10 blocks each), agree within 4 combined errors
(measured: 383.76 +- 0.27 and 384.10 +- 0.22; 480.03 +- 0.34 and 480.02 +- 0.36).

*Not tested here:* the pressure profile (the per-particle virial is not a local
pressure), the internal temperatures (the DPD thermostat acts on velocities only), the
24 x 6 x 6 box of the example, and the coupled fluctuation/dissipation (``--fd``).
"""

import functools
import pathlib
import sys

import numpy as np
import pytest

from dissipy.coupling import (CoupledVerlet, ResolutionWeight, ThermodynamicForce,
                              mean_field_fluid, mean_field_model)
from dissipy.forces.thermostat import DPDThermostat

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[1]))
from helpers import block_average

pytestmark = pytest.mark.validate

TABLE = pathlib.Path(__file__).resolve().parents[1] / "data" / "coupling_thermodynamic_force.json"
A, RC, C, H, KT, N_DENSITY = 25.0, 1.0, 50.0, 1.6, 1.0, 3.0
ALPHA = 0.09486956272553677
L = (24.0, 4.0, 4.0)
CENTRE = 12.0
WARM, STEPS, EVERY, BLOCKS = 1000, 20000, 10, 20
EDGES = np.arange(0.0, 12.0001, 0.5)    # the whole half box: slab, buffer, SDPD
TESTED = slice(None)
NSIGMA = 4.5


def _integrator(thf):
    model = mean_field_model(ResolutionWeight(CENTRE, 8.0, 3.0), A, RC, C, H, alpha=ALPHA)
    th = DPDThermostat(kT=KT)
    th.params.default = {"gamma": 4.5, "r_cut": RC}
    return CoupledVerlet(model, 0.01, thermostat=th, seed=11, thermodynamic_force=thf)


@functools.lru_cache(maxsize=None)
def run(treated=True):
    """Time series of the folded density and temperature per bin and of the region counts."""
    weight = ResolutionWeight(CENTRE, 8.0, 3.0)
    thf = ThermodynamicForce.load(TABLE, weight) if treated else None
    s, box, _ = mean_field_fluid(L, weight, number_density=N_DENSITY, kT=KT, a=A, r_cut=RC,
                                 heat_capacity=C, h=H, alpha=ALPHA, seed=11)
    integ = _integrator(thf)
    integ.attach(s, box, temperature=KT)
    integ.step(WARM)
    integ.attach(s, box, temperature=KT)        # internal energies back at T = 1
    vbin = 2.0 * (EDGES[1] - EDGES[0]) * L[1] * L[2]
    dens, temp, n_d, n_s = [], [], [], []
    for _ in range(STEPS // EVERY):
        integ.step(EVERY)
        d = s.positions[:, 0] - CENTRE
        sd = np.abs(d - L[0] * np.floor(d / L[0] + 0.5))
        cnt = np.histogram(sd, EDGES)[0].astype(float)
        mv2 = np.sum(s.masses[:, None] * s.velocities ** 2, axis=1)
        dens.append(cnt / vbin)
        temp.append(np.histogram(sd, EDGES, weights=mv2)[0] / (3.0 * np.maximum(cnt, 1.0)))
        n_d.append(np.sum(integ.w == 1.0))
        n_s.append(np.sum(integ.w == 0.0))
    return np.array(dens), np.array(temp), np.array(n_d, float), np.array(n_s, float)


def test_density_profile_is_flat():
    dens = run()[0][:, TESTED]
    mean, err = block_average(dens, BLOCKS)
    z = (mean - N_DENSITY) / err
    table = ", ".join(f"{a:.1f}-{b:.1f}: {m:.4f}+-{e:.4f}"
                      for a, b, m, e in zip(EDGES[TESTED], EDGES[1:][TESTED], mean, err))
    assert np.all(np.abs(z) <= NSIGMA), table


def test_temperature_profile_is_flat():
    temp = run()[1][:, TESTED]
    mean, err = block_average(temp, BLOCKS)
    ref = np.mean(mean)
    z = (mean - ref) / err
    assert np.all(np.abs(z) <= NSIGMA), (mean, err)


def test_no_drift_between_regions():
    _, _, n_d, n_s = run()
    half = n_d.shape[0] // 2
    for series in (n_d, n_s):
        m1, e1 = block_average(series[:half], 10)
        m2, e2 = block_average(series[half:], 10)
        assert abs(m1 - m2) <= 4.0 * np.hypot(e1, e2), (m1, e1, m2, e2)
