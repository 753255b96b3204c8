"""Slow NumPy references and small systems for the DPDE tests (fast and validation tiers).

The references are written from the formulas of ALGORITHMS.md section 2 and the lecture
(vector form, NumPy, the state laws' NumPy methods ``temperature``/``entropy``), never by
calling the kernels they check; only the noise is taken from the same counter-based
generators (``dpd_pair_noise_array``, ``pair_uniforms``), with the convention of
:mod:`dissipy.random.dpd_noise`. Pairs are visited in the list order of the kernels: rows
ascending, then ``nbr[i, :count[i]]``.

Import from a test module with::

    sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[1]))
    from dpde_reference import ...
"""

import functools
import math

import numpy as np

import dissipy as dp
from dissipy.forces.dpde_pair import CNT_FIRST_TAG, NCOUNTERS
from dissipy.forces.driver import row_order
from dissipy.forces.sweep import DPDE_METROPOLIS, DPDE_SSA, dpde_sweep
from dissipy.random import STREAM_DPDE_ACCEPT, STREAM_DPDE_COND, STREAM_DPDE_MECH
from dissipy.random.dpd_noise import dpd_pair_noise_array
from dissipy.random.philox import pair_uniforms
from dissipy.statelaws import IdealLaw, StateLaws

SEED = 2024


# ------------------------------------------------------------------------------ builders
def dpde_thermostat(types=("A",), sigma=3.0, kappa=1.0, sigma_perp=0.0, r_cut=1.0,
                    exponent=1.0, noise="gaussian", two_types=False):
    """DPDE parameters; with ``two_types`` the A-B and B-B pairs differ from A-A."""
    th = dp.forces.DPDEThermostat(noise=noise)
    th.params[("A", "A")] = dict(sigma=sigma, kappa=kappa, sigma_perp=sigma_perp, r_cut=r_cut,
                                 exponent=exponent)
    if two_types:
        th.params[("A", "B")] = dict(sigma=0.7 * sigma, kappa=2.0 * kappa,
                                     sigma_perp=1.5 * sigma_perp, r_cut=1.2 * r_cut,
                                     exponent=1.5 * exponent)
        th.params[("B", "B")] = dict(sigma=1.3 * sigma, kappa=0.5 * kappa,
                                     sigma_perp=0.5 * sigma_perp, r_cut=0.8 * r_cut,
                                     exponent=exponent)
    return th


def ideal_laws(c_v=10.0, two_types=False):
    """``StateLaws`` with ideal laws (``C_v = c_v``; type B has ``2 c_v``)."""
    laws = {"A": IdealLaw(c_v)}
    if two_types:
        laws["B"] = IdealLaw(2.0 * c_v)
    return StateLaws(laws)


def dpde_fluid(integrator_cls, n=300, L=5.0, dt=0.04, c_v=10.0, T_ext=1.0, T_int=1.0,
               a=25.0, with_forces=True, two_types=False, state_seed=31, int_seed=5,
               projection=False, seed=SEED, scramble_tags=True, **th_kw):
    """A DPDE simulation of ``n`` particles in a cubic box of side ``L``.

    Positions uniform random, velocities Maxwell-Boltzmann at ``T_ext``, internal energies
    drawn from the canonical law at ``T_int`` (``int_seed``; ``None``: deterministic).
    With ``scramble_tags`` the tags are random distinct integers unrelated to rows.
    """
    types = ("A", "B") if two_types else ("A",)
    box = dp.Box.cubic(L)
    state = dp.random_state(box, n=n, types=types, masses=[1.0, 2.0][:len(types)],
                            temperature=T_ext, seed=state_seed)
    if scramble_tags:
        rng = np.random.default_rng(state_seed + 77)
        tags = rng.choice(10 * n + 1000, size=n, replace=False)
        state = dp.State(state.positions, state.velocities, state.masses, state.typeid,
                         state.type_names, tags=tags)
    laws = ideal_laws(c_v, two_types)
    dp.set_internal_temperature(state, laws, T_int, seed=int_seed)
    forces = []
    if with_forces:
        soft = dp.forces.SoftRepulsion()
        soft.params[(list(types), list(types))] = dict(a=a, r_cut=1.0)
        forces = [soft]
    th = dpde_thermostat(two_types=two_types, **th_kw)
    integ = integrator_cls(dt, th, laws, projection=projection)
    return dp.Simulation(state, box, forces=forces, integrator=integ, seed=seed)


@functools.lru_cache(maxsize=8)
def _equilibrated(n, L, steps, seed, kT=1.0):
    box = dp.Box.cubic(L)
    state = dp.random_state(box, n=n, temperature=kT, seed=seed)
    soft = dp.forces.SoftRepulsion()
    soft.params[("A", "A")] = dict(a=25.0, r_cut=1.0)
    th = dp.forces.DPDThermostat(kT=kT)
    th.params[("A", "A")] = dict(gamma=4.5, r_cut=1.0)
    sim = dp.Simulation(state, box, forces=[soft], integrator=dp.dynamics.Shardlow(0.04, th),
                        seed=seed)
    sim.run(steps)
    return sim.state


def equilibrated_dpde(integrator_cls, n=375, L=5.0, T_int=1.0, int_seed=5, dt=0.04,
                      c_v=10.0, steps=250, seed=11, projection=False, T_ext=1.0, **th_kw):
    """The standard fluid (a = 25, rho = n / L^3) equilibrated at k_BT = ``T_ext`` by
    isothermal Shardlow DPD (gamma = 4.5, ``steps`` steps of 0.04), then given internal
    energies at ``T_int`` (canonical draws with ``int_seed``, deterministic with ``None``)
    and the DPDE integrator (sigma = 3, kappa = 1 unless given)."""
    state = _equilibrated(n, L, steps, seed, T_ext).copy()
    laws = ideal_laws(c_v)
    dp.set_internal_temperature(state, laws, T_int, seed=int_seed)
    box = dp.Box.cubic(L)
    soft = dp.forces.SoftRepulsion()
    soft.params[("A", "A")] = dict(a=25.0, r_cut=1.0)
    th = dpde_thermostat(**th_kw)
    return dp.Simulation(state, box, forces=[soft],
                         integrator=integrator_cls(dt, th, laws, projection=projection),
                         seed=seed + 1)


def snapshot(sim):
    """Copies of everything a reference needs (rows as in the simulation)."""
    s = sim.state
    return dict(pos=s.positions.copy(), vel=s.velocities.copy(), eps=s.internal_energy.copy(),
                masses=s.masses.copy(), typeid=s.typeid.copy(), tags=s.tags.copy(),
                names=list(s.type_names), nbr=sim.nlist.nbr.copy(),
                count=sim.nlist.count.copy())


def list_pairs(snap):
    """Row pairs in kernel order: rows ascending, then ``nbr[i, :count[i]]``."""
    rows_i, rows_j = [], []
    for i in range(len(snap["pos"])):
        for j in snap["nbr"][i, :snap["count"][i]]:
            rows_i.append(i)
            rows_j.append(int(j))
    return np.array(rows_i, dtype=np.int64), np.array(rows_j, dtype=np.int64)


def new_counters():
    c = np.zeros(NCOUNTERS, np.int64)
    c[CNT_FIRST_TAG] = -1
    return c


def run_kernel_sweep(snap, box, th, laws, dt, scheme, step, seed=SEED):
    """The compiled sweep on a copy of ``snap``: ``(vel, eps, counters)``."""
    vel, eps = snap["vel"].copy(), snap["eps"].copy()
    names = snap["names"]
    kind, row, table = laws.compile(names)
    counters = new_counters()
    dpde_sweep(snap["pos"], vel, 1.0 / snap["masses"], snap["typeid"], snap["tags"], box.L,
               box.periodic_array, snap["nbr"], snap["count"], th.compile(names), eps, kind,
               row, table, dt, seed, step, th.gaussian, scheme, counters,
               row_order(len(eps)))
    return vel, eps, counters


# ---------------------------------------------------------------------- pair geometry
class _Pair:
    """Geometry and parameters of one listed pair (NumPy)."""

    def __init__(self, snap, box, th, laws, i, j):
        names, typeid = snap["names"], snap["typeid"]
        self.p = th.params[(names[typeid[i]], names[typeid[j]])]
        d = box.minimum_image(snap["pos"][i] - snap["pos"][j])
        self.r = float(np.sqrt(d @ d))
        self.inside = self.r < self.p["r_cut"]
        self.chi = (1.0 - self.r / self.p["r_cut"]) ** self.p["exponent"] if self.inside else 0.0
        self.e = d / self.r
        self.mu_inv = 1.0 / snap["masses"][i] + 1.0 / snap["masses"][j]
        self.law_i = laws.laws[names[typeid[i]]]
        self.law_j = laws.laws[names[typeid[j]]]


def _b(law, eps):
    return 1.0 / float(law.temperature(eps))


def _s(law, eps):
    return float(law.entropy(eps))


def s1_vector(v, mu_inv, gamma, sigma, chi, dt, noise):
    """Shardlow S1 (ALGORITHMS.md section 1) for a velocity vector and a noise vector."""
    s = 0.5 * sigma * chi * math.sqrt(dt) * noise
    g = 0.5 * gamma * chi ** 2 * dt
    a = s - g * v
    v1 = v + a * mu_inv
    b = (s - g * v1) / (1.0 + g * mu_inv)
    return a + b


def noise_tables(snap, rows_i, rows_j, step, seed=SEED, gaussian=True):
    """Per listed pair: mechanical ``(xi, x1, x2, x3)``, conduction ``zeta`` (oriented from
    row i), Metropolis uniforms ``(u_mech, u_cond)``."""
    tags = snap["tags"]
    ti, tj = tags[rows_i], tags[rows_j]
    mech = dpd_pair_noise_array(seed, STREAM_DPDE_MECH, step, ti, tj, gaussian, True)
    cond = dpd_pair_noise_array(seed, STREAM_DPDE_COND, step, ti, tj, gaussian, False)[:, 0]
    cond = np.where(ti < tj, cond, -cond)
    unif = np.array([pair_uniforms(seed, STREAM_DPDE_ACCEPT, step, a, b)[:2]
                     for a, b in zip(ti.tolist(), tj.tolist())]).reshape(-1, 2)
    return mech, cond, unif


# --------------------------------------------------------------------- sequential sweep
def reference_sweep(snap, box, th, laws, dt, scheme, step, seed=SEED):
    """NumPy sequential DPDE sweep: ``(vel, eps, counts)`` with counts a dict.

    Per pair (ALGORITHMS.md "Shardlow-like SSA" and "Metropolized DPDE"), with the current
    internal energies: conduction first, then the mechanical move.
    """
    vel, eps = snap["vel"].copy(), snap["eps"].copy()
    rows_i, rows_j = list_pairs(snap)
    mech, cond, unif = noise_tables(snap, rows_i, rows_j, step, seed, th.gaussian)
    counts = dict(mech=0, mech_rej=0, mech_neg=0, cond=0, cond_rej=0, cond_neg=0)
    metro = scheme == DPDE_METROPOLIS
    for k, (i, j) in enumerate(zip(rows_i, rows_j)):
        pr = _Pair(snap, box, th, laws, i, j)
        if not pr.inside:
            continue
        p, chi, e, mu_inv, li, lj = pr.p, pr.chi, pr.e, pr.mu_inv, pr.law_i, pr.law_j
        mu = 1.0 / mu_inv
        # ---- conduction
        if p["kappa"] > 0:
            counts["cond"] += 1
            kap = p["kappa"]
            b1, b2 = _b(li, eps[i]), _b(lj, eps[j])
            delta = kap * chi ** 2 * (b1 - b2) * dt + math.sqrt(2 * kap * dt) * chi * cond[k]
            e1, e2 = eps[i] + delta, eps[j] - delta
            if not (e1 > 0 and e2 > 0):
                counts["cond_neg"] += 1
                counts["cond_rej"] += metro
            elif not metro:
                eps[i], eps[j] = e1, e2
            else:
                c1, c2 = _b(li, e1), _b(lj, e2)
                g_r = ((eps[i] - e1 - kap * chi ** 2 * (c1 - c2) * dt)
                       / (chi * math.sqrt(2 * kap * dt)))
                log_a = (_s(li, e1) + _s(lj, e2) - _s(li, eps[i]) - _s(lj, eps[j])
                         + 0.5 * cond[k] ** 2 - 0.5 * g_r ** 2)
                if math.log(unif[k, 1]) < log_a:
                    eps[i], eps[j] = e1, e2
                else:
                    counts["cond_rej"] += 1
        # ---- mechanics
        sigma, sperp = p["sigma"], p["sigma_perp"]
        if sigma == 0 and sperp == 0:
            continue
        counts["mech"] += 1
        b1, b2 = _b(li, eps[i]), _b(lj, eps[j])
        v = vel[i] - vel[j]
        u = e @ v
        w = v - u * e
        x = mech[k, 1:] if sperp > 0 else np.zeros(3)
        n_plane = x - (x @ e) * e
        if not metro:
            gamma = sigma ** 2 * 0.5 * (b1 + b2) / 2          # gamma = sigma^2 beta_ij / 2
            gperp = sperp ** 2 * 0.5 * (b1 + b2) / 2
            imp = s1_vector(u, mu_inv, gamma, sigma, chi, dt, mech[k, 0]) * e
            if sperp > 0:
                imp = imp + s1_vector(w, mu_inv, gperp, sperp, chi, dt, n_plane)
            v_new = v + mu_inv * imp
            dke = 0.5 * mu * (v_new @ v_new - v @ v)
            e1, e2 = eps[i] - 0.5 * dke, eps[j] - 0.5 * dke
            if not (e1 > 0 and e2 > 0):
                counts["mech_neg"] += 1
                continue
        else:
            # Stoltz 2017 in the sigma parametrisation: gamma_n = sigma^2 (b1 + b2) / 4
            def coeff(sig, c1, c2, chi=chi, mu=mu):
                gam = sig ** 2 * (c1 + c2) / 4
                alpha = math.exp(-gam * chi ** 2 * dt / mu)
                # 1 - alpha^2 as -expm1(-2 x): the argument is tiny near the cut-off
                sd = math.sqrt(-math.expm1(-2 * gam * chi ** 2 * dt / mu) * sig ** 2
                               / (2 * gam * mu))
                return alpha, sd

            a_n, sd_n = coeff(sigma, b1, b2)
            u1 = a_n * u + sd_n * mech[k, 0]
            w1 = w.copy()
            if sperp > 0:
                ap_n, sdp_n = coeff(sperp, b1, b2)
                w1 = ap_n * w + sdp_n * n_plane
            v_new = u1 * e + w1
            delta = mu * (v_new @ v_new - v @ v) / 4
            if delta >= min(eps[i], eps[j]):
                counts["mech_neg"] += 1
                counts["mech_rej"] += 1
                continue
            e1, e2 = eps[i] - delta, eps[j] - delta
            c1, c2 = _b(li, e1), _b(lj, e2)
            a_r, sd_r = coeff(sigma, c1, c2)
            g_r = (a_r * u1 - u) / sd_r
            log_a = (_s(li, e1) + _s(lj, e2) - _s(li, eps[i]) - _s(lj, eps[j])
                     + 0.5 * mech[k, 0] ** 2 + math.log(sd_n) - 0.5 * g_r ** 2 - math.log(sd_r))
            if sperp > 0:
                ap_r, sdp_r = coeff(sperp, c1, c2)
                gp_r = (ap_r * w1 - w) / sdp_r
                # two in-plane dimensions: the amplitude ratio enters squared
                log_a += (0.5 * n_plane @ n_plane + 2 * math.log(sdp_n)
                          - 0.5 * gp_r @ gp_r - 2 * math.log(sdp_r))
            if not math.log(unif[k, 0]) < log_a:
                counts["mech_rej"] += 1
                continue
        imp = mu * (v_new - v)
        vel[i] += imp / snap["masses"][i]
        vel[j] -= imp / snap["masses"][j]
        eps[i], eps[j] = e1, e2
    return vel, eps, counts


# --------------------------------------------------------------------------------- SER
def reference_ser(snap, box, th, laws, dt, step, seed=SEED):
    """NumPy SER step (ALGORITHMS.md "SER"): ``(vel, eps)``, all pairs from the same state."""
    vel0, eps0 = snap["vel"], snap["eps"]
    m = snap["masses"]
    rows_i, rows_j = list_pairs(snap)
    mech, cond, _ = noise_tables(snap, rows_i, rows_j, step, seed, th.gaussian)
    n = len(m)
    dp_ = np.zeros((n, 3))
    f_all, pairs = [], []
    for k, (i, j) in enumerate(zip(rows_i, rows_j)):
        pr = _Pair(snap, box, th, laws, i, j)
        if not pr.inside:
            continue
        p, chi, e = pr.p, pr.chi, pr.e
        b1, b2 = _b(pr.law_i, eps0[i]), _b(pr.law_j, eps0[j])
        v = vel0[i] - vel0[j]
        u = e @ v
        gamma = p["sigma"] ** 2 * (b1 + b2) / 4
        f = (-gamma * chi ** 2 * u * dt + p["sigma"] * chi * math.sqrt(dt) * mech[k, 0]) * e
        if p["sigma_perp"] > 0:
            gp = p["sigma_perp"] ** 2 * (b1 + b2) / 4
            x = mech[k, 1:]
            f = f + (-gp * chi ** 2 * dt * (v - u * e)
                     + p["sigma_perp"] * chi * math.sqrt(dt) * (x - (x @ e) * e))
        dp_[i] += f
        dp_[j] -= f
        cond_d = 0.0
        if p["kappa"] > 0:
            cond_d = (p["kappa"] * chi ** 2 * (b1 - b2) * dt
                      + math.sqrt(2 * p["kappa"] * dt) * chi * cond[k])
        f_all.append((f, cond_d))
        pairs.append((i, j))
    eps = eps0.copy()
    for (f, cond_d), (i, j) in zip(f_all, pairs):
        v = vel0[i] - vel0[j]
        h = -0.5 * f @ (v + dp_[i] / (2 * m[i]) - dp_[j] / (2 * m[j]))
        eps[i] += h + cond_d
        eps[j] += h - cond_d
    return vel0 + dp_ / m[:, None], eps


# ------------------------------------------------------------------ DPDE force loop
def reference_dpde_forces(snap, box, th, laws, dt, step, soft_a=None, seed=SEED):
    """NumPy F (conservative soft ``a`` if given + DPDE F^D + F^R) and ``d eps/dt``."""
    vel, eps, m = snap["vel"], snap["eps"], snap["masses"]
    rows_i, rows_j = list_pairs(snap)
    mech, cond, _ = noise_tables(snap, rows_i, rows_j, step, seed, th.gaussian)
    n = len(m)
    forces = np.zeros((n, 3))
    rate = np.zeros(n)
    for k, (i, j) in enumerate(zip(rows_i, rows_j)):
        pr = _Pair(snap, box, th, laws, i, j)
        f = np.zeros(3)
        if soft_a is not None and pr.r < 1.0:
            f += soft_a * (1 - pr.r) * pr.e
        if pr.inside:
            p, chi, e = pr.p, pr.chi, pr.e
            b1, b2 = _b(pr.law_i, eps[i]), _b(pr.law_j, eps[j])
            v = vel[i] - vel[j]
            u = e @ v
            gamma = p["sigma"] ** 2 * (b1 + b2) / 4
            xi = mech[k, 0] / math.sqrt(dt)
            f += (-gamma * chi ** 2 * u + p["sigma"] * chi * xi) * e
            r_m = 0.5 * (gamma * chi ** 2 * u ** 2 - 0.5 * p["sigma"] ** 2 * pr.mu_inv * chi ** 2
                         - p["sigma"] * chi * u * xi)
            if p["sigma_perp"] > 0:
                gp = p["sigma_perp"] ** 2 * (b1 + b2) / 4
                w = v - u * e
                x = mech[k, 1:]
                nvec = (x - (x @ e) * e) / math.sqrt(dt)
                f += -gp * chi ** 2 * w + p["sigma_perp"] * chi * nvec
                # two perpendicular directions, each as the parallel one
                r_m += 0.5 * (gp * chi ** 2 * w @ w - p["sigma_perp"] ** 2 * pr.mu_inv * chi ** 2
                              - p["sigma_perp"] * chi * w @ nvec)
            q = 0.0
            if p["kappa"] > 0:
                q = (p["kappa"] * chi ** 2 * (b1 - b2)
                     + math.sqrt(2 * p["kappa"]) * chi * cond[k] / math.sqrt(dt))
            rate[i] += r_m + q
            rate[j] += r_m - q
        forces[i] += f
        forces[j] -= f
    return forces, rate


# ----------------------------------------------------------------------- isolated pairs
def isolated_pairs(scheme, dt, n_pairs, n_steps, c_v=10.0, eps0=10.0, sigma=3.0,
                   sigma_perp=0.0, kappa=0.0, r=0.25, masses=(1.0, 3.0), seed=3,
                   observe_every=1, init=None, law=None):
    """Run ``dpde_sweep`` alone (positions frozen) on ``n_pairs`` disjoint pairs.

    Pair ``k`` is rows ``2k`` (mass ``masses[0]``) and ``2k+1`` at distance ``r`` along a
    random direction, starting at rest relative to each other (``v = 0``) with
    ``eps = eps0`` for both (ideal law ``C_v = c_v``, or the state law ``law``); only these
    pairs are listed. With
    ``init(e, mu, rng) -> (v_rel (n_pairs, 3), eps_1, eps_2)`` the pairs start from the
    relative velocities and energies it returns instead (zero pair momentum).
    Returns ``dict(v2=mu |v_ij|^2, u2=mu u^2, eps=(steps, 2 n_pairs), counters)``, sampled
    every ``observe_every`` steps, with ``mu = m_1 m_2 / (m_1 + m_2)``.
    """
    th = dp.forces.DPDEThermostat()
    th.params[("A", "A")] = dict(sigma=sigma, sigma_perp=sigma_perp, kappa=kappa, r_cut=1.0)
    de = th.compile(["A"])
    kind, row, table = StateLaws({"A": law or IdealLaw(c_v)}).compile(["A"])
    rng = np.random.default_rng(seed)
    n = 2 * n_pairs
    e = rng.standard_normal((n_pairs, 3))
    e /= np.linalg.norm(e, axis=1)[:, None]
    pos = np.ones((n, 3))
    pos[1::2] = pos[0::2] - r * e
    e = pos[0::2] - pos[1::2]
    e /= np.linalg.norm(e, axis=1)[:, None]
    mass = np.empty(n)
    mass[0::2], mass[1::2] = masses
    vel = np.zeros((n, 3))
    eps = np.full(n, float(eps0))
    mu = masses[0] * masses[1] / (masses[0] + masses[1])
    if init is not None:
        v_rel, eps[0::2], eps[1::2] = init(e, mu, np.random.default_rng(seed + 1))
        vel[0::2] = mu / masses[0] * v_rel          # v_i - v_j = v_rel, m_i v_i + m_j v_j = 0
        vel[1::2] = -mu / masses[1] * v_rel
    nbr = np.zeros((n, 1), np.int32)
    nbr[0::2, 0] = np.arange(1, n, 2)
    count = np.zeros(n, np.int32)
    count[0::2] = 1
    counters = new_counters()
    v2, u2, eps_out = [], [], []
    for step in range(n_steps):
        dpde_sweep(pos, vel, 1.0 / mass, np.zeros(n, np.int32), np.arange(n, dtype=np.int64),
                   np.full(3, 10.0), np.zeros(3, np.bool_), nbr, count, de, eps, kind, row,
                   table, dt, seed, step, True, scheme, counters, row_order(n))
        if step % observe_every == 0:
            vij = vel[0::2] - vel[1::2]
            u = (vij * e).sum(axis=1)
            v2.append(mu * (vij * vij).sum(axis=1))
            u2.append(mu * u * u)
            eps_out.append(eps.copy())
    return dict(v2=np.array(v2), u2=np.array(u2), eps=np.array(eps_out), counters=counters,
                mu=mu, vel=vel)


__all__ = ["SEED", "DPDE_SSA", "DPDE_METROPOLIS", "dpde_thermostat", "ideal_laws", "dpde_fluid",
           "equilibrated_dpde",
           "snapshot", "list_pairs", "run_kernel_sweep", "reference_sweep", "reference_ser",
           "reference_dpde_forces", "isolated_pairs", "s1_vector", "noise_tables"]
