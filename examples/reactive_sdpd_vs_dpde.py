"""A supported (overdriven) detonation of one reactive ideal gas in DPDE and in SDPD.

    python examples/reactive_sdpd_vs_dpde.py [--quick] [--seeds 1,2] [--models dpde,sdpd]
        [--control] [--length 160] [--t-end 5.5] [--t-fit 1.5]
        [--figure docs/figures/reactive_sdpd_vs_dpde.png] [--json out.json]

    python examples/reactive_sdpd_vs_dpde.py --seeds 3 --length 240 --t-end 9 --t-fit 6

The material (``k_B = 1``, molecular mass 1, ``T`` is ``k_B T`` per molecule): an ideal gas of
molecules with an internal heat capacity ``C = 3``, number density ``n_0 = 3``, ``T_0 = 1``,
heat of reaction ``q = 100`` per unit mass, one-step Arrhenius kinetics
``d lambda / dt = Z exp(-E_a / T) (1 - lambda)`` with ``E_a = 60``, ``Z = 5e4``.

* DPDE (``dpde``): one particle per molecule, no conservative force (``P = n k_B T`` exactly:
  the dissipative and random forces have zero mean), ``IdealLaw(C)``. The canonical law of
  ``eps_i`` is ``Gamma(C + 1, T)``, so the mean internal energy is ``(C + 1) T`` and the
  heat capacity per molecule is ``c_v = 1.5 + C + 1 = 5.5``: ``gamma = 6.5/5.5 = 13/11``.
  ``DPDEMetropolis`` (``sigma = 6``, ``kappa = 3``, ``r_c = 1``), ``dt = 0.004``, heat
  ``Q = q = 100`` per particle, rate on ``T_i = eps_i / C``.
* SDPD (``sdpd``): particles of ``K = 24`` molecules (mass 24, lattice spacing 2 at mass
  density 3), ``IdealGas(c_v = 5.5, R = 1)`` per unit mass as reactant and product law (the
  lambda-dependence is the heat only), ``Q = K q = 2400`` per particle, the same ``Z, E_a``
  (the rate on the particle temperature from ``eps_i = (K c_v - 1.5) T_i``),
  ``SDPDShardlow``, ``h = 5`` (2.5 spacings), ``eta = 100``, no heat conduction (not implemented with ``product_eos``),
  ``dt = 0.01``.

Set-up (both models, periodic box ``[L_x, A, A]``): a symmetric impact, ``+u_p`` added to the
x-velocity of the half ``x < L_x/2`` and ``-u_p`` to the other, ``u_p = 1.3 u_CJ``. The slab
``|x - L_x/2| < S0 = 10`` starts in the burnt state of the analytic solution (lambda = 1,
``rho_1`` by squeezing the x coordinates of a filling at ``n_0``, ``T_1``, at rest); the outer
band ``s > L_x/2 - 8`` starts with lambda = 1 (inert: where the halves separate, at
``x = 0``, viscous heating would ignite a second front). Two detonation fronts leave the
slab; the burnt gas behind them is at rest, so each is driven by a piston at ``u_p``
relative to the gas ahead. Folded about the plane (``s = |x - L_x/2|``, bins of width 2),
the front ``s_f(t)`` is where the bin-mean lambda crosses 1/2 going out from the slab; its
lab speed plus ``u_p`` is ``D``. The speed is fitted over ``t > t_fit`` (before the inert
band, which moves in with the gas at ``u_p``, reaches the front) with
:func:`dissipy.shock.analysis.fit_front` (errors corrected for correlated residuals) and
:func:`dissipy.shock.chapman_jouguet.front_speed_halves`; seeds are independent runs, the
error of their mean ``sqrt(sum err^2) / n_seeds``, printed with the seeds' scatter.

The analytic speed (docs/sdpd.md; Fickett & Davis, *Detonation* (1979), ch. 2): polytropic
gas, complete burn, piston speed ``u``::

    D(u) = b + sqrt(b^2 + c_0^2),   b = (gamma + 1) u / 4 + (gamma - 1) q / (2 u)

with ``rho_1 = rho_0 D/(D - u)``, ``P_1 = P_0 + rho_0 D u``, ``T_1 = P_1 / rho_1``;
``D_CJ = sqrt(c_0^2 + (gamma^2 - 1) q/2) + sqrt((gamma^2 - 1) q/2)`` is its minimum.
Here ``D(u_p) = 9.342``, ``rho_1 = 6.946``, ``P_1 = 151.7``, ``T_1 = 21.85``.

Measured (docs/sdpd.md, seeds 1 and 2, full boxes ``[160, 4, 4]`` DPDE and ``[160, 10, 10]``
SDPD, window ``t = 1.5-5.5``, ~4 min per run on 2 shared cores): DPDE 8.734 +- 0.029, SDPD
8.021 +- 0.064, both still accelerating; the issue's agreement is not met. ``--control``
(no impact): DPDE lambda_mean = 0.018 at t = 5.5 (independent particles: 0.002).
``--quick``: ``L_x = 100``, ``t <= 3``, one seed (the test's boxes; ~3 min for both).
"""

import argparse
import json
import math
import time

import numpy as np

import dissipy as dp
from dissipy.reaction import Arrhenius, Reaction
from dissipy.shock.analysis import fit_front
from dissipy.shock.chapman_jouguet import front_speed_halves

C_INT, T0, N0, Q, EA, Z, K = 3.0, 1.0, 3.0, 100.0, 60.0, 5.0e4, 24.0
CV = 2.5 + C_INT                      # per molecule (= per unit mass): DPDE <eps_i> = (C+1) T
GAMMA = (CV + 1.0) / CV
OVERDRIVE = 1.3
ETA_SDPD = 100.0                      # SDPD shear viscosity (docs/sdpd.md: why so large)
S0 = 10.0                             # the slab |x - L_x/2| < S0 starts in the burnt state
INERT = 8.0                           # the outer band s > L_x/2 - 8 starts burnt (lambda = 1)
BIN = 2.0                             # profile bin width along s (the SDPD lattice spacing)

FULL = dict(L={"dpde": 160.0, "sdpd": 160.0}, A={"dpde": 4.0, "sdpd": 10.0},
            t_end=5.5, t_fit=1.5, every=0.1)
QUICK = dict(L={"dpde": 100.0, "sdpd": 100.0}, A={"dpde": 3.0, "sdpd": 10.0},
             t_end=3.0, t_fit=1.2, every=0.1)


# ------------------------------------------------------------------ analytic
def c0():
    """Upstream sound speed ``sqrt(gamma P_0 / rho_0) = sqrt(gamma T_0)`` (R = 1)."""
    return math.sqrt(GAMMA * T0)


def d_of_u(u, q=Q):
    """Overdriven detonation speed driven by a piston at ``u`` (complete burn)."""
    b = (GAMMA + 1.0) * u / 4.0 + (GAMMA - 1.0) * q / (2.0 * u)
    return b + math.sqrt(b * b + c0() ** 2)


def cj(q=Q):
    """``D_CJ, u_CJ`` (``u_CJ = (D^2 - c_0^2) / ((gamma + 1) D)``, the CJ particle speed)."""
    a = (GAMMA ** 2 - 1.0) * q / 2.0
    d = math.sqrt(c0() ** 2 + a) + math.sqrt(a)
    return d, (d * d - c0() ** 2) / ((GAMMA + 1.0) * d)


def downstream(u, q=Q):
    """``D, rho_1, P_1, T_1`` behind a supported detonation (flow ``u`` relative to the gas
    ahead, i.e. at rest in the impact frame)."""
    D = d_of_u(u, q)
    rho0 = N0
    rho1 = rho0 * D / (D - u)
    P1 = rho0 * T0 + rho0 * D * u
    return D, rho1, P1, P1 / rho1


def von_neumann(D):
    """Unreacted shock at speed ``D``: ``rho, T``."""
    u = 2.0 * (D * D - c0() ** 2) / ((GAMMA + 1.0) * D)
    rho = N0 * D / (D - u)
    return rho, (N0 * T0 + N0 * D * u) / rho


# ------------------------------------------------------------------ simulations
def _squeeze(lengths):
    """The box to fill at density ``n_0`` so that, squeezed by :func:`_map`, the slab
    ``|x - L_x/2| < S0`` holds the burnt density ``rho_1`` and the rest ``n_0``."""
    L, A = lengths
    rho1 = downstream(OVERDRIVE * cj()[1])[1]
    return dp.Box([L + 2.0 * S0 * (rho1 / N0 - 1.0), A, A]), rho1 / N0


def _map(st, big, box, ratio):
    """Squeeze the x coordinates of ``st`` (filling ``big``) into ``box`` (module docstring)."""
    x = np.mod(st.positions[:, 0] - big.lo_array[0], big.lengths[0]) - 0.5 * big.lengths[0]
    a = np.abs(x)
    s = np.where(a < S0 * ratio, a / ratio, a - S0 * (ratio - 1.0))
    st.positions[:, 0] = box.lo_array[0] + 0.5 * box.lengths[0] + np.sign(x) * s
    return st


def dpde_sim(L, A, seed, prepare):
    from dissipy.statelaws import IdealLaw, StateLaws
    box = dp.Box([L, A, A])
    big, ratio = _squeeze((L, A)) if prepare else (box, 1.0)
    n = int(round(N0 * big.volume))
    st = dp.random_state(big, n=n, types=("A",), temperature=T0, seed=seed)
    st = dp.State(st.positions, st.velocities, st.masses, st.typeid, st.type_names,
                  progress=np.zeros(n))
    if prepare:
        _map(st, big, box, ratio)
    laws = StateLaws({"A": IdealLaw(C_INT)})
    dp.set_internal_temperature(st, laws, T0, seed=seed + 100)
    if prepare:
        prepare(st, box, C_INT + 1.0)
    th = dp.forces.DPDEThermostat()
    th.params[(["A"], ["A"])] = dict(sigma=6.0, kappa=3.0, r_cut=1.0)
    sim = dp.Simulation(st, box, forces=[], integrator=dp.dynamics.DPDEMetropolis(0.004, th, laws),
                        seed=seed + 200, modifiers=[Reaction(Arrhenius(Z, EA, heat=Q))])
    return sim, box


def sdpd_sim(L, A, seed, prepare):
    from dissipy.sdpd import IdealGas, SDPDModel, SDPDShardlow, fluid_state
    h = 2.5 * (K / N0) ** (1.0 / 3.0)
    model = SDPDModel(h, {"F": IdealGas(CV, 1.0)}, viscosity={"eta": ETA_SDPD},
                      product_eos={"F": IdealGas(CV, 1.0)})
    box = dp.Box([L, A, A])
    big, ratio = _squeeze((L, A)) if prepare else (box, 1.0)
    s = fluid_state(big, model, N0, K, T0, seed=seed)
    s.progress = np.zeros(s.n)
    if prepare:
        _map(s, big, box, ratio)
        prepare(s, box, K * CV - 1.5)
    sim = dp.Simulation(s, box, integrator=SDPDShardlow(0.01, model), seed=seed + 200,
                        modifiers=[Reaction(Arrhenius(Z, EA, heat=K * Q))])
    return sim, box


def particle_temperature(which, st):
    if which == "dpde":
        return st.internal_energy / C_INT
    return st.internal_energy / (K * CV - 1.5)


def impact(st, box, u_p):
    x = np.mod(st.positions[:, 0] - box.lo_array[0], box.lengths[0])
    st.velocities[:, 0] += np.where(x < 0.5 * box.lengths[0], u_p, -u_p)
    st.velocities[:, 0] -= np.average(st.velocities[:, 0], weights=st.masses)


def folded(st, box):
    """Folded coordinate ``s``, bin index, outward flow ``u``."""
    L = box.lengths[0]
    x = np.mod(st.positions[:, 0] - box.lo_array[0], L) - 0.5 * L
    return np.abs(x), np.sign(x) * st.velocities[:, 0]


def profile(which, st, box, nb):
    s, u = folded(st, box)
    b = np.minimum(np.floor(s / BIN).astype(int), nb - 1)
    m = st.masses
    mass = np.bincount(b, m, nb)
    cnt = np.bincount(b, None, nb)
    vol = 2.0 * BIN * box.lengths[1] * box.lengths[2]
    with np.errstate(invalid="ignore", divide="ignore"):
        lam = np.bincount(b, st.progress, nb) / cnt
        ub = np.bincount(b, m * u, nb) / mass
        du = u - ub[b]
        vy, vz = st.velocities[:, 1], st.velocities[:, 2]
        tk = np.bincount(b, m * (du * du + vy * vy + vz * vz), nb) / (3.0 * cnt)
        ti = np.bincount(b, particle_temperature(which, st), nb) / cnt
        inv_ti = cnt / np.bincount(b, 1.0 / particle_temperature(which, st), nb)
    return dict(lam=lam, rho=mass / vol, u=ub, T_kin=tk, T_int=ti, T_int_harm=inv_ti)


def front_of(lam):
    """First crossing of ``lambda = 1/2`` going out from the collision plane [length]
    (linear interpolation); NaN if the first bin is not burnt or nothing is unburnt."""
    lam = np.nan_to_num(lam, nan=0.0)
    if lam[0] <= 0.5:
        return float("nan")
    below = np.flatnonzero(lam <= 0.5)
    if below.size == 0:
        return float("nan")
    i = below[0] - 1
    a, b = lam[i], lam[i + 1]
    return BIN * (i + 0.5 + (a - 0.5) / (a - b))


def run(which, cfg, seed, control=False, log=print):
    L, A = cfg["L"][which], cfg["A"][which]
    _, u_cj = cj()
    u_p = OVERDRIVE * u_cj

    t1 = downstream(u_p)[3]

    def prepare(st, box, c_particle):
        s, _ = folded(st, box)
        hot = s < S0
        v_hot = st.velocities[hot] * math.sqrt(t1 / T0)
        impact(st, box, u_p)
        st.velocities[hot] = v_hot
        st.velocities[:, 0] -= np.average(st.velocities[:, 0], weights=st.masses)
        st.internal_energy[hot] = c_particle * t1
        st.progress[hot] = 1.0
        st.progress[s > 0.5 * box.lengths[0] - INERT] = 1.0

    sim, box = (dpde_sim if which == "dpde" else sdpd_sim)(L, A, seed,
                                                           None if control else prepare)
    dt = sim.integrator.timestep
    every = int(round(cfg["every"] / dt))
    nb = int(L / 2 / BIN)
    times, fronts, profs, th = [], [], [], []
    t_wall = time.time()
    for _ in range(int(round(cfg["t_end"] / cfg["every"]))):
        sim.run(every)
        p = profile(which, sim.state, box, nb)
        times.append(sim.step * dt)
        fronts.append(front_of(p["lam"]))
        profs.append(p)
        th.append(sim.thermo())
    wall = time.time() - t_wall
    log(f"{which} seed {seed}: N = {sim.state.n}, {wall:.0f} s, lambda_mean = "
        f"{th[-1]['lambda_mean']:.4g}, E_drift = {th[-1]['E_drift']:.2e}")
    return dict(which=which, seed=seed, n=int(sim.state.n), times=np.array(times),
                fronts=np.array(fronts), profiles=profs, wall=wall, u_p=u_p,
                steps=int(sim.step), E_drift=float(th[-1]["E_drift"]),
                lambda_mean=np.array([t["lambda_mean"] for t in th]))


def analyse(r, cfg):
    """Front speed ``D = ds_f/dt + u_p`` and the burnt state (bins 3 .. s_f - 6 with
    lambda > 0.97, averaged over the fit window)."""
    t, sf = r["times"], r["fronts"]
    w = t >= cfg["t_fit"] - 1e-9
    fit = fit_front(t[w], sf[w])
    halves = front_speed_halves(t[w], sf[w])
    D = fit["U_s"] + r["u_p"]
    rows = []
    for k in np.flatnonzero(w):
        p = r["profiles"][k]
        lo, hi = int(np.ceil((S0 + 2.0) / BIN)), int(np.floor((sf[k] - 6.0) / BIN))
        sel = np.zeros_like(p["lam"], bool)
        sel[lo:max(hi, lo)] = True
        sel &= p["lam"] > 0.97
        if sel.any():
            rows.append([np.nanmean(p[f][sel]) for f in ("rho", "u", "T_kin", "T_int_harm")])
    rows = np.array(rows)
    st = dict(zip(("rho", "u", "T_kin", "T_int"), np.nanmean(rows, axis=0))) if len(rows) else {}
    if st:
        st["P"] = st["rho"] * st["T_kin"]      # ideal gas, R = 1
    return dict(D=D, D_err=fit["U_s_err"], halves=halves, state=st, r1=fit["r1"])


def combine(res):
    Ds = np.array([a["D"] for a in res])
    errs = np.array([a["D_err"] for a in res])
    D = float(Ds.mean())
    err = float(np.sqrt(np.sum(errs ** 2)) / len(Ds))
    scatter = float(Ds.std(ddof=1) / math.sqrt(len(Ds))) if len(Ds) > 1 else float("nan")
    st = {k: float(np.mean([a["state"][k] for a in res])) for k in res[0]["state"]}
    return dict(D=D, D_err=err, scatter=scatter, per_seed=Ds.tolist(),
                per_seed_err=errs.tolist(), state=st,
                halves_sigmas=[a["halves"]["sigmas"] for a in res])


def figure(path, runs, cfg):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(1, 3, figsize=(11, 3.2))
    D_an = downstream(runs[0]["u_p"])[0]
    for r, c in zip(runs, ("C0", "C1", "C2", "C3")):
        lab = f"{r['which']} seed {r['seed']}"
        ax[0].plot(r["times"], r["fronts"], ".", color=c, ms=3, label=lab)
        k = len(r["times"]) - 1
        p = r["profiles"][k]
        xi = BIN * (np.arange(p["lam"].size) + 0.5) - r["fronts"][k]
        ax[1].plot(xi, p["lam"], color=c, label=lab)
        ax[2].plot(xi, p["rho"], color=c, label=lab)
    t = np.linspace(0, runs[0]["times"][-1], 10)
    ax[0].plot(t, S0 + (D_an - runs[0]["u_p"]) * t, "k--", lw=0.8,
               label="S0 + (D(u_p) - u_p) t")
    ax[0].set_xlabel("t")
    ax[0].set_ylabel("front s_f")
    ax[1].set_xlabel("s - s_f (last output)")
    ax[1].set_ylabel("lambda")
    ax[2].set_xlabel("s - s_f (last output)")
    ax[2].set_ylabel("mass density")
    rho1 = downstream(runs[0]["u_p"])[1]
    ax[2].axhline(rho1, color="k", ls="--", lw=0.8)
    ax[2].axhline(von_neumann(D_an)[0], color="k", ls=":", lw=0.8)
    for a in ax[1:]:
        a.set_xlim(-25, 8)
    ax[0].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=80)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--seeds", default="1")
    ap.add_argument("--models", default="dpde,sdpd")
    ap.add_argument("--control", action="store_true")
    ap.add_argument("--figure")
    ap.add_argument("--json")
    ap.add_argument("--length", type=float, help="L_x of both boxes (default 160; quick 100)")
    ap.add_argument("--t-end", type=float, help="run length (default 5.5; quick 3)")
    ap.add_argument("--t-fit", type=float, help="start of the fit window (default 1.5)")
    a = ap.parse_args(argv)
    cfg = dict(QUICK if a.quick else FULL)
    if a.length:
        cfg["L"] = {"dpde": a.length, "sdpd": a.length}
    if a.t_end:
        cfg["t_end"] = a.t_end
    if a.t_fit:
        cfg["t_fit"] = a.t_fit
    seeds = [int(s) for s in a.seeds.split(",")]
    models = a.models.split(",")
    D_cj, u_cj = cj()
    u_p = OVERDRIVE * u_cj
    D_an, rho1, P1, T1 = downstream(u_p)
    print(f"gamma = {GAMMA:.4f}, c0 = {c0():.4f}, D_CJ = {D_cj:.4f}, u_CJ = {u_cj:.4f}, "
          f"u_p = {u_p:.4f}; D(u_p) = {D_an:.4f}, D(u_p, q = 0) = {d_of_u(u_p, 0.0):.4f}; "
          f"von Neumann (rho, T) = ({von_neumann(D_an)[0]:.3f}, {von_neumann(D_an)[1]:.3f})",
          flush=True)
    out = dict(analytic=dict(D=D_an, rho=rho1, u=0.0, P=P1, T=T1, D_CJ=D_cj, u_CJ=u_cj,
                             u_p=u_p), models={})
    runs = []
    for m in models:
        rs = [run(m, cfg, s, control=a.control) for s in seeds]
        runs += rs
        if a.control:
            out["models"][m] = dict(lambda_mean=[float(r["lambda_mean"][-1]) for r in rs],
                                    t=float(rs[0]["times"][-1]), wall=sum(r["wall"] for r in rs))
            continue
        res = [analyse(r, cfg) for r in rs]
        comb = combine(res)
        comb.update(E_drift=max(abs(r["E_drift"]) for r in rs), wall=sum(r["wall"] for r in rs),
                    n=rs[0]["n"], steps=rs[0]["steps"])
        out["models"][m] = comb
    if not a.control:
        report(out)
    else:
        for m, d in out["models"].items():
            print(f"control {m}: lambda_mean at t = {d['t']:.1f}: {d['lambda_mean']}")
    if a.figure and not a.control:
        figure(a.figure, runs, cfg)
    if a.json:
        with open(a.json, "w") as f:
            json.dump(out, f, indent=1)
    return out


def report(out):
    an = out["analytic"]
    print(f"{'':6s} {'D':>16s} {'(D-D_an)/err':>12s} {'rho':>7s} {'u':>7s} {'P':>8s} "
          f"{'T_kin':>7s} {'T_int':>7s} {'E_drift':>9s} {'halves':>8s} {'wall s':>7s}")
    print(f"{'exact':6s} {an['D']:16.3f} {'':>12s} {an['rho']:7.3f} {0:7.3f} {an['P']:8.2f} "
          f"{an['T']:7.2f} {an['T']:7.2f}")
    for m, d in out["models"].items():
        s = d["state"]
        print(f"{m:6s} {d['D']:9.3f} +- {d['D_err']:.3f} {(d['D'] - an['D']) / d['D_err']:12.2f} "
              f"{s.get('rho', np.nan):7.3f} {s.get('u', np.nan):7.3f} {s.get('P', np.nan):8.2f} "
              f"{s.get('T_kin', np.nan):7.2f} {s.get('T_int', np.nan):7.2f} "
              f"{d['E_drift']:9.1e} {max(abs(x) for x in d['halves_sigmas']):8.2f} "
              f"{d['wall']:7.0f}")
    if {"dpde", "sdpd"} <= set(out["models"]):
        a, b = out["models"]["dpde"], out["models"]["sdpd"]
        err = math.hypot(a["D_err"], b["D_err"])
        print(f"D_SDPD - D_DPDE = {b['D'] - a['D']:.3f} +- {err:.3f} "
              f"({(b['D'] - a['D']) / err:.2f} combined sigma)")


if __name__ == "__main__":
    main()
