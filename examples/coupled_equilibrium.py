"""Adaptive resolution, DPDE slab inside SDPD: equilibrium profiles across the interfaces.

    python examples/coupled_equilibrium.py [--out out/coupled_equilibrium] [--quick]
        [--alpha A | --calibrate] [--fd] [--thf-iterations K] [--thf-table FILE]
        [--thf-smoothing SIGMA --thf-inner D --thf-outer D] [--cross LY] [--production N]

One soft-DPD material (a = 25, r_c = 1, number density 3, k_B T = 1, internal heat capacity
C = 50) in a periodic box 24 x 6 x 6: a DPDE slab (w = 1) of width 8 in the middle, cos^2
buffers of width 3, SDPD (w = 0, Lucy kernel, h = 1.6, K = 1) elsewhere, with the mean-field
equation of state of :func:`dissipy.coupling.mean_field_eos`
(:class:`dissipy.coupling.CoupledVerlet`). The velocities are thermostated by a plain DPD
thermostat (gamma = 4.5, all pairs), so the run tests whether the conservative coupling
keeps the density and pressure flat at a common kinetic temperature. With ``--fd`` the
production run uses the coupled fluctuation/dissipation instead
(:mod:`dissipy.coupling.sweep`: DPDE sigma = 3, SDPD eta = 1, energy conserving), so
kinetic and internal temperatures can be compared.

Measured in bins of width 1 along x, block-averaged (10 blocks): number density, kinetic
temperature ``sum m v^2 / (3 N_bin)``, pressure ``(sum m v^2 + sum_i (1/2) sum_j r_ij.F_ij)
/ (3 V_bin)`` (per-particle virial: a local estimate, exact only for the bin average over
the box), the internal temperatures ``eps/C`` (DPDE) and ``T(eps + phi, rho)`` (SDPD law);
the blended ``1/T = w/T^D + (1 - w)/T^S`` (bin means of T and of 1/T); the number of particles with w = 1 and w = 0
over time (drift between regions) and the crossings of w = 1/2. Then an NVE segment (no thermostat) for the energy drift.
``--calibrate`` first measures the pressures of the pure DPDE and pure SDPD fluids at n = 3
and rescales alpha so that the SDPD excess pressure matches (:func:`calibrate`).
``--thf-iterations K`` iterates the thermodynamic force of the buffers after the warm-up
(:func:`dissipy.coupling.iterate_thermodynamic_force`, DPD thermostat, ``--thf-steps`` steps
per iteration, ``--thf-nodes`` segments per buffer, relaxation ``--thf-relax``, compressibility
of Groot and Warren's law) and keeps it for the production run; the table is saved as
``thermodynamic_force.json``, and ``--thf-table`` starts from a saved one (and iterates it
further with ``--thf-iterations``). ``--thf-inner``/``--thf-outer`` extend the table's
support into the slab and the SDPD region, ``--thf-smoothing`` iterates with the smoothed
density gradient (:func:`dissipy.coupling.smoothed_force_update`). ``--cross`` sets the
box's y and z lengths (the validate test's table is for ``--cross 4``), ``--production``
the production steps.
Writes ``profiles.json`` in ``--out`` and prints a table. About 5 minutes on one core
(``NUMBA_NUM_THREADS=1`` on a loaded machine: the per-particle kernels are threaded).
"""

import argparse
import json
import pathlib
import time

import numpy as np

from dissipy.coupling import (GROOT_WARREN_ALPHA, CoupledVerlet, ResolutionWeight,
                              ThermodynamicForce, iterate_thermodynamic_force, mean_field_fluid)
from dissipy.forces.thermostat import DPDThermostat

A, RC, N_DENSITY, KT, C, H = 25.0, 1.0, 3.0, 1.0, 50.0, 1.6
L = (24.0, 6.0, 6.0)
CENTRE, DPDE_WIDTH, BUFFER = 12.0, 8.0, 3.0


def blocks(x, nblocks=10):
    """Mean and block error (std of block means / sqrt(nblocks - 1)) along axis 0."""
    x = np.asarray(x, float)
    nb = x.shape[0] // nblocks
    b = x[:nb * nblocks].reshape(nblocks, nb, *x.shape[1:]).mean(axis=1)
    return b.mean(axis=0), b.std(axis=0, ddof=0) / np.sqrt(nblocks - 1)


def compressibility(alpha):
    """``kappa_T`` of Groot and Warren's law ``P = n k_B T + alpha a n^2`` at n = 3 (m = 1):
    ``1/kappa_T = n dP/dn``, the compressibility the thermodynamic-force update uses."""
    return 1.0 / (N_DENSITY * (KT + 2.0 * alpha * A * N_DENSITY))


def build(seed=1, alpha=GROOT_WARREN_ALPHA, lengths=L, weight=None, fd=False, thf=None):
    s, box, model = mean_field_fluid(lengths, weight or ResolutionWeight(CENTRE, DPDE_WIDTH,
                                                                          BUFFER),
                                     number_density=N_DENSITY, kT=KT, a=A, r_cut=RC,
                                     heat_capacity=C, h=H, alpha=alpha, seed=seed)
    th = DPDThermostat(kT=KT)
    th.params.default = {"gamma": 4.5, "r_cut": RC}
    if fd:   # the coupled fluctuation/dissipation: energy-conserving, no thermostat
        return s, box, CoupledVerlet(model, 0.01, seed=seed, dpde_sigma=3.0,
                                     sdpd_viscosity={"eta": 1.0}, thermodynamic_force=thf)
    return s, box, CoupledVerlet(model, 0.01, thermostat=th, seed=seed,
                                 thermodynamic_force=thf)


def calibrate(alpha, steps=1500, warm=300, every=10):
    """Pressure of the pure DPDE (w = 1) and pure SDPD (w = 0) fluids at n = 3, thermostated,
    in a 6^3 box; returns both (mean, block error) and the ``alpha`` that scales the SDPD
    excess pressure ``P - n k_B T`` onto the DPDE one (the excess is proportional to alpha
    in :func:`dissipy.coupling.mean_field_eos`)."""
    out = {}
    for label, value in (("dpde", 1), ("sdpd", 0)):
        s, box, integ = build(seed=2, alpha=alpha, lengths=(6.0, 6.0, 6.0),
                              weight=ResolutionWeight.uniform(value))
        integ.attach(s, box, temperature=KT)
        integ.step(warm)
        P = []
        for k in range(steps // every):
            integ.step(every)
            mv2 = np.sum(s.masses[:, None] * s.velocities ** 2)
            P.append((mv2 + integ.pvir.sum()) / (3.0 * box.volume))
        out[label] = [float(x) for x in blocks(P)]
    n_kt = N_DENSITY * KT
    out["alpha_in"] = alpha
    out["alpha_fit"] = alpha * (out["dpde"][0] - n_kt) / (out["sdpd"][0] - n_kt)
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="out/coupled_equilibrium")
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--alpha", type=float, default=GROOT_WARREN_ALPHA,
                    help="excess-pressure coefficient of the SDPD law (default Groot-Warren)")
    ap.add_argument("--fd", action="store_true",
                    help="the coupled fluctuation/dissipation (energy conserving) instead of "
                         "the DPD thermostat (the warm-up keeps the thermostat)")
    ap.add_argument("--calibrate", action="store_true",
                    help="first fit alpha to the pure DPDE pressure (two 6^3 boxes)")
    ap.add_argument("--thf-iterations", type=int, default=0,
                    help="iterate the thermodynamic force of the buffers (at most this many "
                         "updates, DPD thermostat) after the warm-up, before the production")
    ap.add_argument("--thf-steps", type=int, default=1500,
                    help="steps per iteration of the thermodynamic force")
    ap.add_argument("--thf-nodes", type=int, default=12,
                    help="segments of the thermodynamic-force table across one buffer")
    ap.add_argument("--thf-relax", type=float, default=0.1,
                    help="relaxation lambda of the thermodynamic-force update")
    ap.add_argument("--thf-smoothing", type=float, default=None,
                    help="iterate with the gradient of the density smoothed over this width "
                         "(smoothed_force_update) instead of the segment differences")
    ap.add_argument("--thf-inner", type=float, default=0.0,
                    help="extend the thermodynamic force this far into the DPDE slab")
    ap.add_argument("--thf-outer", type=float, default=0.0,
                    help="extend the thermodynamic force this far into the SDPD region")
    ap.add_argument("--cross", type=float, default=L[1],
                    help="the box's y and z lengths (default 6)")
    ap.add_argument("--production", type=int, default=None,
                    help="production steps (default 4000, 1000 with --quick)")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--thf-table", default=None,
                    help="start from this thermodynamic-force table (JSON of "
                         "ThermodynamicForce.save)")
    args = ap.parse_args(argv)
    out = pathlib.Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    warm, prod, every, nve = (300, 1000, 10, 200) if args.quick else (1000, 4000, 10, 1000)
    prod = prod if args.production is None else args.production
    lengths = (L[0], args.cross, args.cross)
    alpha, calib = args.alpha, None
    if args.calibrate:
        calib = calibrate(alpha)
        alpha = calib["alpha_fit"]
        print("calibration:", calib)
    weight = ResolutionWeight(CENTRE, DPDE_WIDTH, BUFFER)
    thf, thf_history = None, None
    if args.thf_table:
        thf = ThermodynamicForce.load(args.thf_table, weight)
    elif args.thf_iterations:
        thf = ThermodynamicForce(weight, nodes=args.thf_nodes, inner=args.thf_inner,
                                 outer=args.thf_outer)
    s, box, integ = build(seed=args.seed, alpha=alpha, lengths=lengths, thf=thf)
    integ.attach(s, box, temperature=KT)
    t0 = time.time()
    integ.step(warm)
    if args.thf_iterations:
        thf_history = iterate_thermodynamic_force(
            integ, compressibility(alpha), args.thf_steps, relax=args.thf_relax,
            max_iterations=args.thf_iterations, path=out / "thermodynamic_force.json",
            smoothing=args.thf_smoothing,
            log=lambda r: print(f"thermodynamic force, iteration {r['iteration']}: "
                                f"z_max = {r['z_max']:.2f}, flat = {r['flat']}, "
                                f"rho = {np.round(r['density'], 3).tolist()}, DPDE "
                                f"{r['dpde']:.4f}, SDPD {r['sdpd']:.4f}, "
                                f"f = {np.round(r['values'], 3).tolist()}",
                                flush=True))
    if args.fd:
        _, _, integ = build(seed=args.seed, alpha=alpha, lengths=lengths, fd=True, thf=thf)
    # re-set the internal energies at T = 1 in each representation after the warm-up
    integ.attach(s, box, temperature=KT)
    e_start = integ.energies()["total"]
    nb = int(L[0])
    edges = np.linspace(0.0, L[0], nb + 1)
    vbin = lengths[1] * lengths[2] * (edges[1] - edges[0])
    rows = {k: [] for k in ("n", "Tkin", "P", "Tint_dpde", "Tint_sdpd", "Tint", "invT")}
    n_dpde, n_sdpd, crossings = [], [], 0
    side = integ.w > 0.5
    tags_side = dict(zip(s.tags.tolist(), side.tolist()))
    for k in range(prod):
        integ.step(1)
        tag_now = dict(zip(s.tags.tolist(), (integ.w > 0.5).tolist()))
        crossings += sum(1 for t, v in tag_now.items() if tags_side[t] != v)
        tags_side = tag_now
        if (k + 1) % every:
            continue
        x = np.mod(s.positions[:, 0], L[0])
        idx = np.clip(np.searchsorted(edges, x, side="right") - 1, 0, nb - 1)
        mv2 = np.sum(s.masses[:, None] * s.velocities ** 2, axis=1)
        cnt = np.bincount(idx, minlength=nb).astype(float)
        rows["n"].append(cnt / vbin)
        rows["Tkin"].append(np.bincount(idx, mv2, nb) / (3.0 * np.maximum(cnt, 1)))
        rows["P"].append((np.bincount(idx, mv2, nb) + np.bincount(idx, integ.pvir, nb))
                         / (3.0 * vbin))
        td, ts, tb = integ.temperatures()
        rows["Tint"].append(np.bincount(idx, tb, nb) / np.maximum(cnt, 1))
        rows["invT"].append(np.bincount(idx, 1.0 / tb, nb) / np.maximum(cnt, 1))
        dpde, sdpd = integ.w == 1.0, integ.w < 1.0
        rows["Tint_dpde"].append(np.bincount(idx[dpde], td[dpde], nb)
                                 / np.maximum(np.bincount(idx[dpde], minlength=nb), 1))
        rows["Tint_sdpd"].append(np.bincount(idx[sdpd], ts[sdpd], nb)
                                 / np.maximum(np.bincount(idx[sdpd], minlength=nb), 1))
        n_dpde.append(int(np.sum(integ.w == 1.0)))
        n_sdpd.append(int(np.sum(integ.w == 0.0)))
    t_prod = time.time() - t0
    e_prod_end = integ.energies()["total"]
    res = {"x": (0.5 * (edges[1:] + edges[:-1])).tolist(),
           "w": ResolutionWeight(CENTRE, DPDE_WIDTH, BUFFER)(
               0.5 * (edges[1:] + edges[:-1]), box).tolist()}
    for key, val in rows.items():
        m, e = blocks(np.array(val))
        res[key], res[key + "_err"] = m.tolist(), e.tolist()
    # 1/<1/T>: the internal-temperature estimator that equals T under the DPDE law exp(S)
    # (<T_i> = (1 + 1/C) T there); under the SDPD law exp(S)/T it is <T_i> that equals T
    res["Tharm"] = (1.0 / np.array(res["invT"])).tolist()
    res["Tharm_err"] = (np.array(res["invT_err"]) / np.array(res["invT"]) ** 2).tolist()
    half = len(n_dpde) // 2
    res["n_dpde"] = blocks(n_dpde)
    res["n_sdpd"] = blocks(n_sdpd)
    res["n_dpde_halves"] = [float(np.mean(n_dpde[:half])), float(np.mean(n_dpde[half:]))]
    res["n_sdpd_halves"] = [float(np.mean(n_sdpd[:half])), float(np.mean(n_sdpd[half:]))]
    res["crossings_per_time"] = crossings / (prod * integ.dt)
    res["n_dpde"] = [float(x) for x in res["n_dpde"]]
    res["n_sdpd"] = [float(x) for x in res["n_sdpd"]]
    # NVE segment: energy and momentum (the fluctuation/dissipation, if any, kept)
    integ.thermostat = None
    integ.dt = 0.005
    e0 = integ.energies()["total"]
    p0 = (s.masses[:, None] * s.velocities).sum(axis=0)
    integ.step(nve)
    e1 = integ.energies()["total"]
    p1 = (s.masses[:, None] * s.velocities).sum(axis=0)
    res["nve"] = {"steps": nve, "dt": 0.005, "dE_per_particle": (e1 - e0) / s.n,
                  "dP_max": float(np.max(np.abs(p1 - p0))),
                  "min_eps": float(s.internal_energy.min())}
    res["seconds"] = t_prod
    res["alpha"] = alpha
    res["fd"] = bool(args.fd)
    res["production_dE_per_particle"] = (e_prod_end - e_start) / s.n
    res["counts"] = integ.counts.tolist()
    res["calibration"] = calib
    res["thermodynamic_force"] = None if thf is None else thf.to_dict()
    res["thermodynamic_force_iterations"] = thf_history
    (out / "profiles.json").write_text(json.dumps(res, indent=1))
    print(f"N = {s.n}, alpha = {alpha:.5f}, {prod} steps (dt = 0.01), "
          f"{'coupled fluctuation/dissipation' if args.fd else 'DPD thermostat'}, "
          f"{t_prod:.0f} s; production dE/N = {res['production_dE_per_particle']:.3g}")
    print(" x     w     n            T_kin          P              T_int(DPDE)    T_int(SDPD)"
          "    T_int(blended) 1/<1/T_int>")
    for b in range(nb):
        def f(k):
            return f"{res[k][b]:6.3f}+-{res[k + '_err'][b]:.3f}"
        print(f"{res['x'][b]:5.1f} {res['w'][b]:5.2f} {f('n')} {f('Tkin')} {f('P')} "
              f"{f('Tint_dpde')} {f('Tint_sdpd')} {f('Tint')} {f('Tharm')}")
    print("particles with w = 1:", res["n_dpde"], "halves", res["n_dpde_halves"])
    print("particles with w = 0:", res["n_sdpd"], "halves", res["n_sdpd_halves"])
    print("crossings of w = 1/2 per unit time:", res["crossings_per_time"])
    print("NVE:", res["nve"])


if __name__ == "__main__":
    main()
