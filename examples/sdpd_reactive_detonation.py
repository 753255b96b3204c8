"""A hot-slab-initiated detonation in reactive SDPD and in reactive DPDE, same material.

The material: an ideal gas with gamma = 4/3, heat of reaction q = 5 per unit mass, initial
sound speed c0 = sqrt(gamma P0/rho0) = 0.365, one-step Arrhenius kinetics k = Z exp(-E_a/T)
with the same k(state) in both models. Its Chapman-Jouguet speed (Euler equations, polytropic
gas, same gamma for reactant and product)::

    D_CJ = sqrt(c0^2 + (gamma^2 - 1) q / 2) + sqrt((gamma^2 - 1) q / 2) = 2.836

* SDPD (``sdpd``): particles of mass 1 at density 1 of an ideal gas ``c_v = 30, R = 10`` per
  unit mass (10 molecules per particle: gamma = 4/3), the same law as reactant and product
  (``product_eos``: the lambda-dependence is then the heat only), T0 = 0.01 (k_B T per
  molecule), E_a = 0.15, Z = 5, Q = 5 per particle; SDPDShardlow, eta = 0.5, dt = 0.04.
* DPDE (``dpde``): particles of mass 1 at number density 3 without conservative forces
  (kinetic pressure only) with an internal heat capacity 1.5 k_B (c_v = 3 per particle:
  gamma = 4/3), T0 = 0.1 (k_B T per particle = 10 molecules' worth), E_a = 1.5, Z = 5, Q = 5;
  DPDEMetropolis (sigma = 3, kappa = 1, r_c = 1), dt = 0.01.

Both boxes are periodic, [Lx, 5, 5]; the first 10 length units start with hot internal
energies (SDPD T = 0.5, DPDE T_int = 5, i.e. 50 T0), react, and launch two fronts; the one
moving to +x is tracked (the last 1-wide bin with mean lambda > 0.5) over half the box.

    python examples/sdpd_reactive_detonation.py sdpd 160 24    # 4000 particles, ~11 min
    python examples/sdpd_reactive_detonation.py dpde 100 15    # 7500 particles
    python examples/sdpd_reactive_detonation.py dpde 100 1.5 1 # no hot slab (T = T0 there)

Measured (2 cores shared with other jobs), speed fitted over the second half of the run
(fit errors of the 1-wide bins, not independent-sample errors):

* SDPD, Lx = 160, t = 24 (688 s): 2.57 +- 0.02 over t = 12-24, still accelerating slowly
  (Lx = 100, t = 15: 2.32 +- 0.03 over t = 7.5-15); D_CJ = 2.836; |E_drift| < 2e-5.
* DPDE: no front to measure. With the internal heat capacity 1.5 k_B the internal
  temperatures fluctuate by O(1) and the gas reacts in the bulk (lambda_mean 0 -> 0.075 in
  1.5 time units with no hot slab: ``dpde 100 1.5 1``).
  This is not the comparison with reactive DPDE of the same material: see
  examples/reactive_sdpd_vs_dpde.py (docs/sdpd.md).
"""

import sys
import time

import numpy as np

import dissipy as dp
from dissipy.reaction import Arrhenius, Reaction

GAMMA, Q, Z = 4.0 / 3.0, 5.0, 5.0


def d_cj(c0):
    a = (GAMMA ** 2 - 1) * Q / 2
    return np.sqrt(c0 ** 2 + a) + np.sqrt(a)


def sdpd_sim(Lx, hot=50.0):
    from dissipy.sdpd import IdealGas, SDPDModel, SDPDShardlow, fluid_state, smoothing_length
    cv, R, Ea, T0 = 30.0, 10.0, 0.15, 0.01
    model = SDPDModel(smoothing_length(1.0, 1.0, 2.5), {"F": IdealGas(cv, R)},
                      viscosity={"eta": 0.5}, product_eos={"F": IdealGas(cv, R)})
    box = dp.Box([Lx, 5.0, 5.0])
    s = fluid_state(box, model, 1.0, 1.0, T0, seed=1)
    slab = s.positions[:, 0] - box.lo_array[0] < 10.0
    s.internal_energy[slab] = (cv - 1.5) * hot * T0
    s.progress = np.zeros(s.n)
    sim = dp.Simulation(s, box, integrator=SDPDShardlow(0.04, model), seed=3,
                        modifiers=[Reaction(Arrhenius(Z, Ea, heat=Q))])
    return sim, box, 12, np.sqrt(GAMMA * R * T0)


def dpde_sim(Lx, hot=50.0):
    from dissipy.statelaws import IdealLaw, StateLaws
    T0, Ea = 0.1, 1.5
    box = dp.Box([Lx, 5.0, 5.0])
    n = int(round(3.0 * box.volume))
    st = dp.random_state(box, n=n, types=("A",), temperature=T0, seed=3)
    st = dp.State(st.positions, st.velocities, st.masses, st.typeid, st.type_names,
                  progress=np.zeros(n))
    laws = StateLaws({"A": IdealLaw(1.5)})
    dp.set_internal_temperature(st, laws, T0, seed=5)
    st.internal_energy[st.positions[:, 0] - box.lo_array[0] < 10.0] = 1.5 * hot * T0
    th = dp.forces.DPDEThermostat()
    th.params[(["A"], ["A"])] = dict(sigma=3.0, kappa=1.0, r_cut=1.0)
    sim = dp.Simulation(st, box, forces=[], integrator=dp.dynamics.DPDEMetropolis(0.01, th, laws),
                        seed=7, modifiers=[Reaction(Arrhenius(Z, Ea, heat=Q))])
    return sim, box, 50, np.sqrt(GAMMA * T0)


def front(sim, box, Lx):
    st = sim.state
    x = (st.positions[:, 0] - box.lo_array[0]) % Lx
    sel = (x > 10.0) & (x < 10.0 + 0.5 * (Lx - 10.0))
    bins = np.floor(x[sel]).astype(int)
    cnt = np.bincount(bins, minlength=int(Lx))
    lam = np.bincount(bins, st.progress[sel], minlength=int(Lx)) / np.maximum(cnt, 1)
    idx = np.flatnonzero((lam > 0.5) & (cnt > 0))
    return idx.max() + 1.0 if idx.size else 10.0


def main(which="sdpd", Lx=160.0, t_end=24.0, hot=50.0):
    sim, box, every, c0 = (sdpd_sim if which == "sdpd" else dpde_sim)(Lx, hot)
    dt = sim.integrator.timestep
    print(f"{which}: N = {sim.state.n}, c0 = {c0:.4f}, D_CJ = {d_cj(c0):.4f}", flush=True)
    rows, t0 = [], time.time()
    for _ in range(int(round(t_end / dt / every))):
        sim.run(every)
        rows.append((sim.step * dt, front(sim, box, Lx)))
        print(f"t = {rows[-1][0]:6.2f}  front = {rows[-1][1]:6.1f}  "
              f"lambda_mean = {sim.thermo()['lambda_mean']:.4f}  ({time.time() - t0:.0f} s)",
              flush=True)
    r = np.array(rows)
    late = r[r[:, 0] > r[-1, 0] / 2]
    if len(late) < 3:
        return
    p, cov = np.polyfit(late[:, 0], late[:, 1], 1, cov=True)
    print(f"front speed over t > {r[-1, 0] / 2:g}: {p[0]:.3f} +- {np.sqrt(cov[0, 0]):.3f} "
          f"(fit error of 1-wide bins, not an independent-sample error); D_CJ = "
          f"{d_cj(c0):.3f}")


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else "sdpd",
         *(float(a) for a in sys.argv[2:5]))
