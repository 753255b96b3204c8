"""Adaptive resolution: a shock launched in the DPDE slab crossing into SDPD.

    python examples/coupled_shock.py [--out out/coupled_shock] [--quick] [--fd]
        [--up 2.0] [--seed 1] [--cases coupled,dpde,sdpd] [--reanalyse]
        [--figure docs/figures/coupled_shock.png]

One soft-DPD material (a = 25, r_c = 1, n = 3, k_B T = 1, C = 50) in a long, narrow periodic
box, with the calibrated mean-field SDPD law of ``examples/coupled_equilibrium.py``
(``alpha = 0.09487``: the pure SDPD and pure DPDE pressures at n = 3 agree). Three runs of
the same initial set-up: **coupled** (a DPDE slab of half-width ``a_w`` centred at ``L_x/2``,
cos^2 buffers of width ``b``, SDPD elsewhere, ``K = 1``), **all-DPDE** (``w = 1``) and
**all-SDPD** (``w = 0``).

Each run: a warm-up with a DPD thermostat (gamma = 4.5, dt = 0.01), the internal energies
reset to ``T = 1`` in each representation, then a symmetric impact: ``+u_p`` is added to the
x-velocity of the particles with ``x < L_x/2`` and ``-u_p`` to the others (and the small
mean x-velocity removed). Two shocks leave the collision plane ``x = L_x/2``, inside the
DPDE slab, run through the buffers into SDPD. At ``x = 0`` (periodic image) the two halves
separate: two rarefactions move inwards; the analysis keeps only bins ahead of their heads.
The shock phase has no thermostat (``--fd``: the coupled fluctuation/dissipation, energy
conserving), so energy and momentum are conserved.

Measured, folded about the collision plane (``s = |x - L_x/2|``, flow ``u = v_x sign(x -
L_x/2)``, bins of width 1 along ``s``, both halves together): the front ``s_f(t)``
(:func:`dissipy.shock.analysis.front_position` on the density), its speed in the DPDE part
and in the SDPD part (:func:`dissipy.shock.analysis.fit_front`, line fit with the error
corrected for correlated residuals), the downstream state (density, flow, pressure
``(sum m v'^2 + sum_i virial_i)/(3 V)`` with ``v'`` about the bin flow, kinetic
temperatures along and across x, internal temperature) in the DPDE slab and in the SDPD
region behind the front, with block errors over the output times, the state just ahead of
the front, the Rankine-Hugoniot speeds from the jumps
(:func:`dissipy.shock.analysis.shock_speed_from_jumps`; upstream: the equilibrium state, and
the measured one ahead of the front), the
difference of the DPDE-slab downstream state between the coupled and the all-DPDE runs
after the front has left the slab (the wave reflected at the interface), and the time per
step of each run. Writes ``shock.json`` in ``--out``, prints a table and, with
``--figure``, draws the x-t density map and the profiles.
``--quick`` (a 48 x 4 x 4 box, shorter runs): under a minute on one core.
"""

import argparse
import json
import pathlib
import time
import types

import numpy as np

from dissipy.coupling import CoupledVerlet, ResolutionWeight, mean_field_fluid
from dissipy.forces.thermostat import DPDThermostat
from dissipy.shock.analysis import fit_front, front_position, shock_speed_from_jumps

A, RC, N_DENSITY, KT, C, H = 25.0, 1.0, 3.0, 1.0, 50.0, 1.6
#: the calibrated excess-pressure coefficient of docs/coupling.md (coupled_equilibrium.py
#: --calibrate): SDPD and DPDE pressures agree at n = 3, k_B T = 1
ALPHA = 0.09486956272553677

FULL = dict(lengths=(120.0, 4.0, 4.0), half_width=6.0, buffer=3.0, warm=600, dt=0.005,
            time=5.0, every=20, blocks=5)
QUICK = dict(lengths=(48.0, 4.0, 4.0), half_width=3.0, buffer=2.0, warm=200, dt=0.01,
             time=2.0, every=5, blocks=4)


def blocks(x, nblocks):
    """Mean and block error (std of block means / sqrt(nblocks - 1)) along axis 0."""
    x = np.asarray(x, float)
    nb = x.shape[0] // nblocks
    if nb == 0:
        return np.nanmean(x, axis=0), np.full(x.shape[1:], np.nan)
    b = np.nanmean(x[:nb * nblocks].reshape(nblocks, nb, *x.shape[1:]), axis=1)
    return np.nanmean(b, axis=0), np.nanstd(b, axis=0) / np.sqrt(nblocks - 1)


def weight_for(case, cfg):
    if case == "dpde":
        return ResolutionWeight.uniform(1)
    if case == "sdpd":
        return ResolutionWeight.uniform(0)
    return ResolutionWeight(0.5 * cfg["lengths"][0], 2.0 * cfg["half_width"], cfg["buffer"])


def build(case, cfg, seed=1):
    """Initial state, box and model of one run (the same particles for every case)."""
    return mean_field_fluid(cfg["lengths"], weight_for(case, cfg), number_density=N_DENSITY,
                            kT=KT, a=A, r_cut=RC, heat_capacity=C, h=H, alpha=ALPHA,
                            seed=seed)


def impact(state, box, u_p):
    """Symmetric impact about ``x = L_x/2``: ``+u_p`` below, ``-u_p`` above, then the mean
    x-velocity removed (equal masses), so the total momentum is zero."""
    x = np.mod(state.positions[:, 0], box.lengths[0])
    state.velocities[:, 0] += np.where(x < 0.5 * box.lengths[0], u_p, -u_p)
    state.velocities[:, 0] -= state.velocities[:, 0].mean()


def pair_virial(state, box, integ):
    """Per-particle virials ``(1/2) sum_j x_ij F_ij,x`` and ``(1/2) sum_j r_ij . F_ij`` of the
    coupled pair forces, recomputed in NumPy (``scipy.spatial.cKDTree``, periodic)::

        F_ij = w_i w_j a (1 - r/r_c) e_ij
               + (1 - w_i w_j) m_i m_j (P_i/rho_i^2 + P_j/rho_j^2) F(r) r_ij

    with Lucy's ``F(r) = 315/(4 pi h^5) (1 - r/h)^2`` (docs/coupling.md). The integrator gives
    only the trace (``pvir``); the trace recomputed here equals it (tested), and the ``xx``
    part is the one the momentum jump condition needs."""
    from scipy.spatial import cKDTree
    L = np.asarray(box.lengths, float)
    q = np.mod(state.positions, L)
    m = integ.model
    pairs = cKDTree(q, boxsize=L).query_pairs(max(m.r_cut, m.sdpd.h), output_type="ndarray")
    i, j = pairs[:, 0], pairs[:, 1]
    d = q[i] - q[j]
    d -= L * np.round(d / L)
    r = np.sqrt(np.sum(d * d, axis=1))
    wij = integ.w[i] * integ.w[j]
    f_dpde = np.where(r < m.r_cut, m.a * (1.0 - r / m.r_cut), 0.0) / r    # |f| / r
    h = m.sdpd.h
    F = np.where(r < h, 315.0 / (4.0 * np.pi * h ** 5) * (1.0 - r / h) ** 2, 0.0)
    mi, mj = state.masses[i], state.masses[j]
    rho = state.density
    g = wij * f_dpde + (1.0 - wij) * mi * mj * (integ.P[i] / rho[i] ** 2
                                                 + integ.P[j] / rho[j] ** 2) * F
    vxx, vtr = 0.5 * g * d[:, 0] ** 2, 0.5 * g * r * r
    n = state.n
    return (np.bincount(i, vxx, n) + np.bincount(j, vxx, n),
            np.bincount(i, vtr, n) + np.bincount(j, vtr, n))


def folded_sample(state, box, integ, nb):
    """Per-bin observables along ``s = |x - L_x/2|`` (bins of width 1 from 0 to ``L_x/2``)."""
    L = box.lengths
    d = np.mod(state.positions[:, 0], L[0]) - 0.5 * L[0]
    s = np.abs(d)
    sgn = np.where(d >= 0, 1.0, -1.0)
    idx = np.clip(s.astype(np.int64), 0, nb - 1)
    vol = 2.0 * L[1] * L[2]
    cnt = np.bincount(idx, minlength=nb).astype(float)
    c1 = np.maximum(cnt, 1.0)
    m = state.masses
    ux = state.velocities[:, 0] * sgn
    u = np.bincount(idx, m * ux, nb) / np.maximum(np.bincount(idx, m, nb), 1e-300)
    vyz = state.velocities[:, 1:]
    uyz = np.stack([np.bincount(idx, m * vyz[:, k], nb) for k in (0, 1)], axis=1) / c1[:, None]
    dvx = ux - u[idx]
    dvyz = vyz - uyz[idx]
    kx = np.bincount(idx, m * dvx ** 2, nb)
    kyz = np.bincount(idx, m * np.sum(dvyz ** 2, axis=1), nb)
    dof = np.maximum(cnt - 1.0, 1.0)          # the bin's own flow takes one per direction
    _, _, T_int = integ.temperatures()
    e = 0.5 * m * (dvx ** 2 + np.sum(dvyz ** 2, axis=1)) + integ.phi + state.internal_energy
    vir_xx, _ = pair_virial(state, box, integ)
    return {"n": cnt / vol,
            "P_xx": (kx + np.bincount(idx, vir_xx, nb)) / vol,
            "u": u,
            "T_x": kx / dof,
            "T_perp": kyz / (2.0 * dof),
            "P": (kx + kyz + np.bincount(idx, integ.pvir, nb)) / (3.0 * vol),
            "T_int": np.bincount(idx, T_int, nb) / c1,
            "e": np.bincount(idx, e, nb) / c1}


def run_case(case, cfg, u_p, fd=False, seed=1, log=print):
    """Warm-up, impact and shock phase of one case; returns the time series."""
    s, box, model = build(case, cfg, seed)
    th = DPDThermostat(kT=KT)
    th.params.default = {"gamma": 4.5, "r_cut": RC}
    warm = CoupledVerlet(model, 0.01, thermostat=th, seed=seed)
    warm.attach(s, box, temperature=KT)
    t0 = time.perf_counter()
    warm.step(cfg["warm"])
    t_warm = time.perf_counter() - t0
    # equilibrium pressure of the thermostated fluid (the upstream state), whole box
    P_eq = []
    for _ in range(10):
        warm.step(10)
        mv2 = np.sum(s.masses[:, None] * s.velocities ** 2)
        P_eq.append((mv2 + warm.pvir.sum()) / (3.0 * box.volume))
    kw = dict(dpde_sigma=3.0, sdpd_viscosity={"eta": 1.0}) if fd else {}
    integ = CoupledVerlet(model, cfg["dt"], seed=seed + 100, **kw)
    integ.attach(s, box, temperature=KT)   # internal energies at T = 1 in each representation
    impact(s, box, u_p)                    # velocities only: the forces stay valid
    nb = int(0.5 * cfg["lengths"][0])
    nsteps = int(round(cfg["time"] / cfg["dt"]))
    every = cfg["every"]
    rows, times, energy, momentum = [], [], [], []
    n_dpde, n_sdpd = [], []

    def record():
        rows.append(folded_sample(s, box, integ, nb))
        times.append(integ.step_count * integ.dt)
        energy.append(integ.energies()["total"])
        momentum.append((s.masses[:, None] * s.velocities).sum(axis=0).tolist())
        n_dpde.append(int(np.sum(integ.w == 1.0)))
        n_sdpd.append(int(np.sum(integ.w == 0.0)))

    record()
    t_steps = 0.0
    for _ in range(nsteps // every):
        t0 = time.perf_counter()
        integ.step(every)
        t_steps += time.perf_counter() - t0
        record()
    out = {k: np.array([r[k] for r in rows]) for k in rows[0]}
    out.update(times=np.array(times), energy=np.array(energy), momentum=np.array(momentum),
               n_dpde=np.array(n_dpde), n_sdpd=np.array(n_sdpd),
               P_eq=blocks(P_eq, 5), n_particles=s.n, steps=nsteps,
               seconds_per_step=t_steps / nsteps, seconds_warm_per_step=t_warm / cfg["warm"],
               counts=integ.counts.tolist(), min_eps=float(s.internal_energy.min()))
    log(f"{case}: N = {s.n}, {nsteps} steps of {cfg['dt']}, {t_steps:.1f} s "
        f"({1e3 * out['seconds_per_step']:.2f} ms/step), dE/N = "
        f"{(energy[-1] - energy[0]) / s.n:.3g}, max|dP| = "
        f"{np.max(np.abs(np.array(momentum) - momentum[0])):.3g}")
    return out


def rarefaction_limit(cfg, u_p, t, c0=4.5, margin=3.0):
    """Largest ``s`` not yet reached by the rarefaction heads from ``x = 0`` (speed ``c0 +
    u_p`` towards the centre, ``c0`` above the sound speed 3.9 of Groot and Warren's law)."""
    return 0.5 * cfg["lengths"][0] - (c0 + u_p) * t - margin


def fronts(run, cfg, u_p):
    """Front position ``s_f`` at every output (NaN where none), from the density."""
    nb = run["n"].shape[1]
    edges = np.arange(nb + 1, dtype=float)
    out = []
    for k, t in enumerate(run["times"]):
        smax = rarefaction_limit(cfg, u_p, t)
        keep = int(max(min(np.floor(smax), nb), 0))
        if keep < 8:
            out.append(np.nan)
            continue
        cnt = np.zeros(nb)
        cnt[:keep] = 1
        prof = types.SimpleNamespace(axis=0, edges=edges, center=0.5 * (edges[1:] + edges[:-1]),
                                     count=cnt, mass_density=np.where(cnt > 0, run["n"][k], np.nan))
        out.append(front_position(prof, field="mass_density", smooth=3, exclude=1, hold=2))
    return np.array(out)


def fit_segment(times, sf, lo, hi):
    """Line fit of the fronts with ``lo <= s_f <= hi``."""
    ok = np.isfinite(sf) & (sf >= lo) & (sf <= hi)
    if ok.sum() < 4:
        return None
    f = fit_front(times[ok], sf[ok])
    return {k: f[k] for k in ("U_s", "U_s_err", "x0", "n", "r1", "residual_rms")}


STATE_KEYS = ("n", "u", "P", "P_xx", "T_x", "T_perp", "T_int", "e")


def window_state(run, sf, window, nblocks, t_min=0.0):
    """Mean state over the bins whose centres lie in ``window(k, t) = (lo, hi)`` at output
    ``k`` (at least two bins), over the outputs after ``t_min`` with a finite front; block
    errors over the outputs. None when fewer than ``2 nblocks`` outputs qualify."""
    per_time = []
    centres = np.arange(run["n"].shape[1]) + 0.5
    for k, t in enumerate(run["times"]):
        if t < t_min or not np.isfinite(sf[k]):
            continue
        lo, hi = window(k, t)
        sel = (centres >= lo) & (centres <= hi)
        if sel.sum() < 2:
            continue
        per_time.append([float(np.mean(run[q][k][sel])) for q in STATE_KEYS])
    if len(per_time) < 2 * nblocks:
        return None
    m, e = blocks(np.array(per_time), nblocks)
    res = {q: float(m[i]) for i, q in enumerate(STATE_KEYS)}
    res.update({q + "_err": float(e[i]) for i, q in enumerate(STATE_KEYS)})
    res["outputs"] = len(per_time)
    return res


def region_state(run, sf, lo, hi_front_margin, hi, nblocks, t_min=0.0):
    """Downstream state in the bins with centres in ``[lo, min(hi, s_f - margin)]``
    (:func:`window_state`)."""
    return window_state(run, sf, lambda k, t: (lo, min(hi, sf[k] - hi_front_margin)),
                        nblocks, t_min)


def upstream_state(run, sf, cfg, u_p, margin, nblocks, t_min=0.0):
    """Upstream state in the bins with centres in ``[s_f + margin, s_max(t)]`` (ahead of the
    front, behind the analysis limit of the rarefactions; :func:`window_state`)."""
    return window_state(run, sf, lambda k, t: (sf[k] + margin,
                                               rarefaction_limit(cfg, u_p, t)),
                        nblocks, t_min)


def analyse(runs, cfg, u_p):
    aw, b = cfg["half_width"], cfg["buffer"]
    nbk = cfg["blocks"]
    res = {"config": cfg, "u_p": u_p, "cases": {}}
    sf_all = {}
    for case, run in runs.items():
        t = run["times"]
        sf = fronts(run, cfg, u_p)
        sf_all[case] = sf
        smax_end = rarefaction_limit(cfg, u_p, t[-1])
        r = {"N": run["n_particles"], "ms_per_step": 1e3 * run["seconds_per_step"],
             "ms_per_step_warm": 1e3 * run["seconds_warm_per_step"],
             "steps": run["steps"],
             "dE_per_particle": float((run["energy"][-1] - run["energy"][0]) / run["n_particles"]),
             "max_dE_per_particle": float(np.max(np.abs(run["energy"] - run["energy"][0]))
                                          / run["n_particles"]),
             "max_dP": float(np.max(np.abs(run["momentum"] - run["momentum"][0]))),
             "P_eq": [float(x) for x in run["P_eq"]],
             "n_dpde_start": int(run["n_dpde"][0]), "n_sdpd_start": int(run["n_sdpd"][0]),
             "counts": run["counts"], "min_eps": run["min_eps"],
             "times": t.tolist(), "front": sf.tolist(),
             # front windows: inside the DPDE slab, and inside the SDPD region
             "U_dpde_part": fit_segment(t, sf, 1.5, aw - 0.5),
             "U_sdpd_part": fit_segment(t, sf, aw + b + 0.5, 1e9),
             "U_all": fit_segment(t, sf, 1.5, 1e9)}
        # upstream: the material ahead of the front (first output, before the front formed)
        up = {"n": float(np.mean(run["n"][0][: int(smax_end)])), "u": -u_p}
        r["upstream_n"] = up["n"]
        # downstream state in the slab region once the front has left it, and in SDPD
        t_left = np.interp(aw + b, np.nan_to_num(sf, nan=0.0), t) if np.nanmax(sf) > aw + b else t[-1]
        r["t_front_left_slab"] = float(t_left)
        r["down_slab"] = region_state(run, sf, 1.5, 2.5, aw - 0.5, nbk, t_min=t_left)
        r["down_sdpd"] = region_state(run, sf, aw + b + 0.5, 2.5, 1e9, min(nbk, 3))
        # all the downstream bins, once the front is 5 from the collision plane (for the
        # uniform runs)
        r["down_all"] = region_state(run, np.where(sf > 5.0, sf, np.nan), 1.5, 2.5, 1e9, nbk)
        # the measured upstream state just ahead of the front, over the same outputs as
        # down_all
        up = upstream_state(run, np.where(sf > 5.0, sf, np.nan), cfg, u_p, 2.5, nbk)
        r["upstream"] = up
        # Rankine-Hugoniot speeds (folded frame: upstream flow -u_p, downstream at rest) with
        # the upstream state of the equilibrated fluid (n = 3 exactly, P_eq measured)
        for key in ("down_slab", "down_sdpd", "down_all"):
            d = r[key]
            if d is None:
                continue
            upstream = {"rho": N_DENSITY, "u_x": -u_p, "P_xx": r["P_eq"][0], "e": 0.0,
                        "errors": {"rho": 0.0, "u_x": 0.0, "P_xx": r["P_eq"][1], "e": 0.0}}
            if key == "down_all" and up is not None:
                # the same with the measured upstream state ahead of the front
                mu = {"rho": up["n"], "u_x": up["u"], "P_xx": up["P_xx"], "e": 0.0,
                      "errors": {"rho": up["n_err"], "u_x": up["u_err"],
                                 "P_xx": up["P_xx_err"], "e": 0.0}}
                dd = {"rho": d["n"], "u_x": d["u"], "P_xx": d["P_xx"], "e": 0.0,
                      "errors": {"rho": d["n_err"], "u_x": d["u_err"], "P_xx": d["P_xx_err"],
                                 "e": 0.0}}
                rh = shock_speed_from_jumps(mu, dd)
                d["U_rh_mass_measured_upstream"] = rh["U_s_mass"]
                d["U_rh_mass_measured_upstream_err"] = rh["U_s_mass_err"]
                d["U_rh_momentum_measured_upstream"] = rh["U_s_momentum"]
                d["U_rh_momentum_measured_upstream_err"] = rh["U_s_momentum_err"]
            downstream = {"rho": d["n"], "u_x": d["u"], "P_xx": d["P_xx"], "e": 0.0,
                          "errors": {"rho": d["n_err"], "u_x": d["u_err"], "P_xx": d["P_xx_err"],
                                     "e": 0.0}}
            rh = shock_speed_from_jumps(upstream, downstream)
            d["U_rh_mass"], d["U_rh_mass_err"] = rh["U_s_mass"], rh["U_s_mass_err"]
            d["U_rh_momentum"], d["U_rh_momentum_err"] = rh["U_s_momentum"], rh["U_s_momentum_err"]
        res["cases"][case] = r
    # the wave reflected at the interface: coupled minus all-DPDE in the slab, after the
    # front left it (both runs at the same times; independent noise, errors added in
    # quadrature)
    c, d = res["cases"].get("coupled"), res["cases"].get("dpde")
    if c and d and c["down_slab"] and d["down_slab"]:
        refl = {}
        for q in ("n", "u", "P", "P_xx", "T_x", "T_perp"):
            diff = c["down_slab"][q] - d["down_slab"][q]
            err = float(np.hypot(c["down_slab"][q + "_err"], d["down_slab"][q + "_err"]))
            refl[q] = {"difference": diff, "error": err}
        jump = d["down_slab"]["n"] - N_DENSITY
        refl["n"]["relative_to_jump"] = refl["n"]["difference"] / jump
        refl["n"]["relative_to_jump_err"] = refl["n"]["error"] / jump
        res["reflected"] = refl
    # impedance estimate Z = rho_0 (U_s + u_p) (speed relative to the upstream material)
    if all(res["cases"].get(k) and res["cases"][k]["U_all"] for k in ("dpde", "sdpd")):
        zd = N_DENSITY * (res["cases"]["dpde"]["U_all"]["U_s"] + u_p)
        zs = N_DENSITY * (res["cases"]["sdpd"]["U_all"]["U_s"] + u_p)
        res["impedance"] = {"dpde": zd, "sdpd": zs, "reflection_coefficient": (zs - zd) / (zs + zd)}
    return res, sf_all


def cost(res):
    """Time per step and a particle-count estimate of what ``K > 1`` would save."""
    cs = res["cases"]
    if not all(k in cs for k in ("coupled", "dpde", "sdpd")):
        return None
    N = cs["coupled"]["N"]
    nd, ns = cs["coupled"]["n_dpde_start"], cs["coupled"]["n_sdpd_start"]
    nbuf = N - nd - ns
    td, ts = cs["dpde"]["ms_per_step"] / N, cs["sdpd"]["ms_per_step"] / N   # per particle
    est = {}
    for K in (1, 2, 4, 8):
        # SDPD particles of K DPDE particles: the SDPD region holds ns/K particles; the
        # buffer keeps full resolution (both representations there); same neighbours per
        # SDPD particle if h grows as K^(1/3)
        est[K] = {"particles": nd + nbuf + ns / K,
                  "ms_per_step_estimate": (nd + nbuf) * max(td, ts) + (ns / K) * ts}
    return {"ms_per_particle_step": {"dpde": td, "sdpd": ts,
                                     "coupled": cs["coupled"]["ms_per_step"] / N},
            "n_dpde": nd, "n_sdpd": ns, "n_buffer": nbuf, "K_estimate": est}


def figure(path, runs, sf_all, cfg, u_p):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    aw, b = cfg["half_width"], cfg["buffer"]
    fig, ax = plt.subplots(1, 3, figsize=(14, 4.2))
    run = runs["coupled"]
    nb = run["n"].shape[1]
    im = ax[0].pcolormesh(np.arange(nb + 1), np.append(run["times"], run["times"][-1]
                                                       + np.diff(run["times"])[-1]),
                          run["n"], shading="flat", cmap="viridis", vmin=2.0, vmax=5.0)
    fig.colorbar(im, ax=ax[0], label="n")
    styles = {"coupled": ("w", "-"), "dpde": ("C1", "--"), "sdpd": ("C3", ":")}
    for case, sf in sf_all.items():
        colour, ls = styles[case]
        ax[0].plot(sf, runs[case]["times"], ls, color=colour, lw=1.5, label=case)
    for s0 in (aw, aw + b):
        ax[0].axvline(s0, color="k", lw=0.8)
    t = runs["coupled"]["times"]
    ax[0].plot(np.clip(rarefaction_limit(cfg, u_p, t), 0, None), t, color="0.7", lw=0.8)
    ax[0].set(xlabel="s = |x - L/2|", ylabel="t", title="coupled: density (x-t), fronts")
    ax[0].legend(fontsize=7, loc="lower right")
    k = len(t) - 1
    centres = np.arange(nb) + 0.5
    for case, r in runs.items():
        colour, ls = styles[case]
        colour = "k" if colour == "w" else colour
        ax[1].plot(centres, r["n"][k], ls, color=colour, label=case)
        ax[2].plot(centres, r["u"][k], ls, color=colour, label=case)
    for a in ax[1:]:
        a.axvspan(0, aw, color="C0", alpha=0.08)
        a.axvspan(aw, aw + b, color="C2", alpha=0.15)
        a.axvline(rarefaction_limit(cfg, u_p, t[k]), color="0.6", lw=0.8)
        a.set_xlabel("s = |x - L/2|")
        a.legend(fontsize=7)
    ax[1].set(ylabel="n", title=f"density at t = {t[k]:.2f} (DPDE slab, buffer shaded)")
    ax[2].set(ylabel="u (along +s)", title=f"flow at t = {t[k]:.2f}")
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="out/coupled_shock")
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--fd", action="store_true",
                    help="the coupled fluctuation/dissipation during the shock (DPDE sigma = 3, "
                         "SDPD eta = 1); default: conservative dynamics only")
    ap.add_argument("--up", type=float, default=2.0, help="impact velocity u_p of each half")
    ap.add_argument("--cases", default="coupled,dpde,sdpd",
                    help="comma-separated runs among coupled, dpde (w = 1), sdpd (w = 0)")
    ap.add_argument("--seed", type=int, default=1, help="seed of the initial state and noise")
    ap.add_argument("--figure", default=None, help="write the figure (PNG) here")
    ap.add_argument("--reanalyse", action="store_true",
                    help="analyse the time series saved in --out (runs.npz) instead of running")
    args = ap.parse_args(argv)
    cfg = dict(QUICK if args.quick else FULL)
    out = pathlib.Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    if args.reanalyse:
        with np.load(out / "runs.npz", allow_pickle=True) as z:
            runs = z["runs"].item()
    else:
        runs = {c: run_case(c, cfg, args.up, fd=args.fd, seed=args.seed)
                for c in args.cases.split(",")}
        np.savez(out / "runs.npz", runs=np.array(runs, dtype=object))
    res, sf_all = analyse(runs, cfg, args.up)
    res["fd"] = bool(args.fd)
    res["cost"] = cost(res)
    (out / "shock.json").write_text(json.dumps(res, indent=1, default=float))
    if args.figure and "coupled" in runs:
        figure(args.figure, runs, sf_all, cfg, args.up)
    report(res)
    return res


def _pm(d, k, f="{:.3f}"):
    if d is None:
        return "-"
    return (f + " ± " + f).format(d[k], d[k + "_err"])


def report(res):
    print(f"u_p = {res['u_p']}, box {res['config']['lengths']}, DPDE half-width "
          f"{res['config']['half_width']}, buffer {res['config']['buffer']}, fd = {res['fd']}")
    print("case     U(DPDE part)   U(SDPD part)   U(all)   [lab speed of the front along s]")
    for case, r in res["cases"].items():
        print(f"{case:8s} {_pm(r['U_dpde_part'], 'U_s')}  {_pm(r['U_sdpd_part'], 'U_s')}  "
              f"{_pm(r['U_all'], 'U_s')}")
    for where in ("down_slab", "down_sdpd", "down_all"):
        print(f"downstream, {where}: n, u, P, P_xx, T_x, T_perp, T_int, U_RH(mass), "
              "U_RH(momentum)")
        for case, r in res["cases"].items():
            d = r[where]
            if d is None:
                print(f"  {case:8s} -")
                continue
            print(f"  {case:8s} " + "  ".join(_pm(d, k) for k in ("n", "u", "P", "P_xx", "T_x", "T_perp",
                                                                     "T_int", "U_rh_mass",
                                                                     "U_rh_momentum")))
    print("upstream (measured ahead of the front): n, u, P, P_xx, T_x, T_perp; RH with it "
          "(down_all): U(mass), U(momentum)")
    for case, r in res["cases"].items():
        d, a = r.get("upstream"), r.get("down_all")
        if d is None or a is None or "U_rh_mass_measured_upstream" not in a:
            print(f"  {case:8s} -")
            continue
        print(f"  {case:8s} " + "  ".join(_pm(d, k) for k in ("n", "u", "P", "P_xx", "T_x",
                                                             "T_perp"))
              + "  " + _pm(a, "U_rh_mass_measured_upstream") + "  "
              + _pm(a, "U_rh_momentum_measured_upstream"))
    if "reflected" in res:
        print("reflected (coupled - all-DPDE, slab, after the front left):",
              {k: (round(v["difference"], 4), round(v["error"], 4))
               for k, v in res["reflected"].items()})
    if "impedance" in res:
        print("impedance:", res["impedance"])
    for case, r in res["cases"].items():
        print(f"{case:8s} N = {r['N']}, {r['ms_per_step']:.2f} ms/step (shock), "
              f"{r['ms_per_step_warm']:.2f} ms/step (warm-up, thermostat), dE/N = "
              f"{r['dE_per_particle']:.3g}, max|dE|/N = {r['max_dE_per_particle']:.3g}, "
              f"max|dP| = {r['max_dP']:.3g}, P_eq = {r['P_eq'][0]:.3f} ± {r['P_eq'][1]:.3f}")
    if res.get("cost"):
        print("cost:", json.dumps(res["cost"], default=float))


if __name__ == "__main__":
    main()
