"""Shared helpers of the DPD physics tests (fast tier and ``-m validate`` tier).

* statistics: :func:`block_average`, :func:`drift_rate`, :func:`fluctuation_rms`;
* builders: :func:`soft_fluid`, :func:`dpd_thermostat`, :data:`DPD_SCHEMES`;
* isolated DPD pairs with frozen positions (the pair sweep alone) and the Euler--Maruyama
  negative control: :func:`sweep_isolated_pairs`, :func:`euler_maruyama_pair_variance`;
* reproducibility runs compared by tag: :func:`reproducibility_run` (also run in
  subprocesses with different ``NUMBA_NUM_THREADS``).

Import from a test module with::

    sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[1]))
    from helpers import block_average
"""

import numpy as np

import dissipy as dp
from dissipy.forces.driver import row_order
from dissipy.forces.sweep import fd_sweep


def block_average(samples, n_blocks: int = 10):
    """Mean of a (possibly correlated) time series and its standard error from block means.

    The series is cut into ``n_blocks`` consecutive blocks of equal length (the last
    ``len(samples) % n_blocks`` samples are dropped); if the blocks are longer than the
    correlation time their means are nearly independent, and the standard error of the mean
    is ``std(block means, ddof=1) / sqrt(n_blocks)`` (Flyvbjerg & Petersen, J. Chem. Phys. 91,
    461 (1989)). With ``n_blocks`` blocks the error itself is uncertain by about
    ``1/sqrt(2 (n_blocks - 1))`` (24 % for 10 blocks), which tolerances must allow for.

    Parameters
    ----------
    samples : array_like, shape (n,) or (n, k)
        Time series along axis 0 (``k`` series are treated independently).
    n_blocks : int
        Number of blocks (>= 2).

    Returns
    -------
    mean, stderr : float or ndarray of shape (k,)
    """
    x = np.asarray(samples, dtype=float)
    if n_blocks < 2:
        raise ValueError(f"n_blocks = {n_blocks}: need at least 2 blocks")
    length = x.shape[0] // n_blocks
    if length < 1:
        raise ValueError(f"{x.shape[0]} samples cannot fill {n_blocks} blocks")
    blocks = x[: length * n_blocks].reshape((n_blocks, length) + x.shape[1:]).mean(axis=1)
    return blocks.mean(axis=0), blocks.std(axis=0, ddof=1) / np.sqrt(n_blocks)


def drift_rate(t, y, n_blocks: int = 10):
    """Systematic drift rate of a time series ``y(t)`` and its standard error.

    The series is averaged in ``n_blocks`` consecutive blocks and the drift is estimated from
    the increments of the block means, ``d_b = ybar_{b+1} - ybar_b``: rate
    ``mean(d) / block duration``, standard error ``std(d, ddof=1) / sqrt(n_blocks - 1) / block
    duration``. This is the generalised-least-squares slope of the block means for an error
    model "random walk plus bounded noise" (for a pure random walk it is the best linear
    unbiased estimator of the drift), so its standard error stays honest when ``y`` wanders
    like a random walk with no systematic trend; an ordinary least-squares fit would treat the
    wander as independent scatter about a line and report a far too small error. For a
    bounded stationary ``y`` the increments are anti-correlated and the error is conservative.

    Returns
    -------
    rate, stderr : float
        In units of ``y`` per unit of ``t``.
    """
    t = np.asarray(t, dtype=float)
    y = np.asarray(y, dtype=float)
    length = t.size // n_blocks
    if n_blocks < 3 or length < 1:
        raise ValueError(f"need at least 3 non-empty blocks (got {t.size} samples, "
                         f"{n_blocks} blocks)")
    tb = t[: length * n_blocks].reshape(n_blocks, length).mean(axis=1)
    yb = y[: length * n_blocks].reshape(n_blocks, length).mean(axis=1)
    d = np.diff(yb)
    duration = float(np.mean(np.diff(tb)))
    return (float(d.mean() / duration),
            float(d.std(ddof=1) / np.sqrt(n_blocks - 1) / duration))


def fluctuation_rms(y, block_length: int):
    """RMS of ``y`` about its block means (blocks of ``block_length`` consecutive samples).

    Removing the block means takes out slow wander (for velocity Verlet with a potential whose
    second derivative jumps at the cut-off, the energy performs a slow O(dt^2) random walk)
    and keeps the fast O(dt^2) oscillation of the Verlet energy about its shadow value.
    """
    y = np.asarray(y, dtype=float)
    n = (y.size // block_length) * block_length
    blocks = y[:n].reshape(-1, block_length)
    return float(np.sqrt(np.mean((blocks - blocks.mean(axis=1, keepdims=True)) ** 2)))


# ------------------------------------------------------------------------------- builders
def soft_fluid(L=5.0, density=3.0, types=("A",), masses=None, a=25.0, state_seed=1):
    """Box, random state at ``density`` and a soft repulsion between every type pair."""
    types = list(types)
    box = dp.Box.cubic(L)
    state = dp.random_state(box, density=density, types=types, masses=masses,
                            temperature=1.0, seed=state_seed)
    soft = dp.forces.SoftRepulsion()
    soft.params[(types, types)] = dict(a=a, r_cut=1.0)
    return box, state, soft


def dpd_thermostat(types=("A",), kT=1.0, noise="gaussian", **pair):
    """DPD thermostat with the same pair parameters for every type pair."""
    types = list(types)
    th = dp.forces.DPDThermostat(kT=kT, noise=noise)
    th.params[(types, types)] = dict({"gamma": 4.5, "r_cut": 1.0}, **pair)
    return th


DPD_SCHEMES = {
    "VelocityVerlet": lambda dt, th: dp.dynamics.VelocityVerlet(timestep=dt, thermostat=th),
    "GrootWarren": lambda dt, th: dp.dynamics.GrootWarren(timestep=dt, thermostat=th, lam=0.65),
    "Shardlow": lambda dt, th: dp.dynamics.Shardlow(timestep=dt, thermostat=th),
    "PetersOU": lambda dt, th: dp.dynamics.PetersOU(timestep=dt, thermostat=th),
}


# ------------------------------------------------------------------- isolated DPD pairs
def sweep_isolated_pairs(scheme, gamma, dt, n_pairs, n_steps, r=0.25, masses=(1.0, 3.0),
                         kT=1.3, gamma_perp=0.0, noise="gaussian", exponent=1.0, seed=3):
    """Run ``fd_sweep`` alone (positions frozen) on ``n_pairs`` disjoint pairs.

    Pair ``k`` is rows ``2k`` (mass ``masses[0]``) and ``2k+1`` (``masses[1]``) at distance
    ``r`` along a random direction; the neighbour list holds only these pairs, so each pair
    evolves as an isolated pair. Velocities start from Maxwell--Boltzmann at ``kT``, so
    ``u = e.v_ij`` starts from its stationary law N(0, kT/mu).

    Returns ``(u2, w2, w_changed)``: ``mu u^2 / kT`` and ``mu |w|^2 / kT`` (``w`` the relative
    velocity perpendicular to ``e``), arrays of shape ``(n_steps, n_pairs)``, and the largest
    change of ``w`` over the run.
    """
    th = dp.forces.DPDThermostat(kT=kT, noise=noise)
    th.params[("A", "A")] = dict(gamma=gamma, gamma_perp=gamma_perp, r_cut=1.0,
                                 exponent=exponent)
    th_params = th.compile(["A"])
    rng = np.random.default_rng(seed)
    n = 2 * n_pairs
    e = rng.standard_normal((n_pairs, 3))
    e /= np.linalg.norm(e, axis=1)[:, None]
    # only the listed pairs interact, so all pairs may sit at the same place: small
    # coordinates keep e (recomputed below from the positions, as the kernel does) exact
    pos = np.ones((n, 3))
    pos[1::2] = pos[0::2] - r * e                       # r_ij = q_i - q_j = r e
    e = pos[0::2] - pos[1::2]
    e /= np.linalg.norm(e, axis=1)[:, None]
    mass = np.empty(n)
    mass[0::2], mass[1::2] = masses
    inv_mass = 1.0 / mass
    vel = rng.standard_normal((n, 3)) * np.sqrt(kT * inv_mass)[:, None]
    nbr = np.zeros((n, 1), np.int32)
    nbr[0::2, 0] = np.arange(1, n, 2)
    count = np.zeros(n, np.int32)
    count[0::2] = 1
    L = np.full(3, 10.0)
    periodic = np.zeros(3, np.bool_)
    typeid = np.zeros(n, np.int32)
    tags = np.arange(n, dtype=np.int64)
    mu = masses[0] * masses[1] / (masses[0] + masses[1])
    vij = vel[0::2] - vel[1::2]
    w0 = vij - (vij * e).sum(axis=1)[:, None] * e
    u2 = np.empty((n_steps, n_pairs))
    w2 = np.empty((n_steps, n_pairs))
    for step in range(n_steps):
        fd_sweep(pos, vel, inv_mass, typeid, tags, L, periodic, nbr, count, th_params, kT, dt,
                 seed, step, noise == "gaussian", scheme, False, row_order(len(tags)))
        vij = vel[0::2] - vel[1::2]
        u = (vij * e).sum(axis=1)
        w = vij - u[:, None] * e
        u2[step] = mu * u * u / kT
        w2[step] = mu * (w * w).sum(axis=1) / kT
    return u2, w2, float(np.abs(w - w0).max())


def pair_rate_dt(gamma, dt, r=0.25, masses=(1.0, 3.0)):
    """``a dt = gamma chi^2 (1/m_i + 1/m_j) dt`` of the pair OU process."""
    chi = 1.0 - r
    return gamma * chi * chi * (1.0 / masses[0] + 1.0 / masses[1]) * dt


def pair_mean(samples, n_blocks=20):
    """Mean over steps and pairs, SE from ``n_blocks`` groups of independent pairs."""
    return block_average(samples.mean(axis=0), n_blocks)


def euler_maruyama_pair_variance(a_dt, n_real, n_steps, kT=1.3, mu=0.75, seed=5, dt=0.04):
    """Stationary ``<mu u^2>/kT`` of Euler--Maruyama on du = -a u dt + sqrt(2 a kT/mu) dW."""
    a = a_dt / dt
    em = dp.dynamics.EulerMaruyama(lambda x: -a * x,
                                   lambda x: np.full_like(x, np.sqrt(2.0 * a * kT / mu)), dt)
    x0 = np.random.default_rng(seed).standard_normal((n_real, 1)) * np.sqrt(kT / mu)
    res = em.run(x0, n_steps, seed=seed, observe=lambda x: mu * x[:, 0] ** 2 / kT)
    burn = 20  # the EM variance relaxes by (1 - a dt)^2 per step
    return pair_mean(res.observed[burn:])


# ----------------------------------------------------------------------- reproducibility
def reproducibility_system(scheme, seed=7, permutation_seed=None):
    """Two species, all forces (gamma_perp too), N = 375; rows optionally permuted first."""
    types = ("A", "B")
    box, state, soft = soft_fluid(types=types, masses={"A": 1.0, "B": 2.0}, state_seed=1)
    if permutation_seed is not None:
        state.permute(np.random.default_rng(permutation_seed).permutation(state.n))
    if scheme == "LangevinBAOAB":
        integ = dp.dynamics.LangevinBAOAB(timestep=0.04, kT=1.0, gamma=2.0)
    else:
        integ = DPD_SCHEMES[scheme](0.04, dpd_thermostat(types, gamma_perp=1.0))
    return dp.Simulation(state, box, forces=[soft], integrator=integ, seed=seed)


def by_tag_result(sim):
    """Tags, unwrapped positions and velocities of ``sim``, rows sorted by tag."""
    s = sim.state
    order = np.argsort(s.tags)
    return {"tags": s.tags[order], "positions": s.unwrapped_positions(sim.box)[order],
            "velocities": s.velocities[order]}


def reproducibility_run(scheme, steps=50, **kw):
    """Run :func:`reproducibility_system` for ``steps`` steps; :func:`by_tag_result`."""
    sim = reproducibility_system(scheme, **kw)
    sim.run(steps)
    return by_tag_result(sim)
