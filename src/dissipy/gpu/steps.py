"""Elementary device steps (kick, drift, the predicted velocity) and the GPU step of the
velocity-Verlet family (:class:`dissipy.dynamics.VelocityVerlet`,
:class:`dissipy.dynamics.GrootWarren`), the same order as the CPU's
:meth:`dissipy.dynamics.integrators.GrootWarren.step`::

    v += dt/2 F/m ; q += dt v ; wrap + (cell, tag) sort (every step)
    v_pred = v + (lam - 1/2) dt F/m          # only when lam != 1/2 and a thermostat acts
    F = F^C(q) + F^D(q, v_pred) + F^R(q)     # noise of level step + 1
    v += dt/2 F/m
"""

from numba import cuda, float64, int64

from .cells import THREADS


def _k_kick(vel, forces, inv_mass, h, n):
    """``v_i += h F_i / m_i`` (the CPU's :func:`dissipy.dynamics.steps.kick`)."""
    i = cuda.grid(1)
    if i < n:
        c = h * inv_mass[i]
        vel[i, 0] += c * forces[i, 0]
        vel[i, 1] += c * forces[i, 1]
        vel[i, 2] += c * forces[i, 2]


def _k_drift(pos, vel, h, n):
    """``q_i += h v_i``."""
    i = cuda.grid(1)
    if i < n:
        pos[i, 0] += h * vel[i, 0]
        pos[i, 1] += h * vel[i, 1]
        pos[i, 2] += h * vel[i, 2]


def _k_kick_drift(vel, forces, inv_mass, hk, pos, hd, n):
    """``v_i += hk F_i / m_i`` then ``q_i += hd v_i`` (the two CPU kernels, one launch)."""
    i = cuda.grid(1)
    if i < n:
        c = hk * inv_mass[i]
        vel[i, 0] += c * forces[i, 0]
        vel[i, 1] += c * forces[i, 1]
        vel[i, 2] += c * forces[i, 2]
        pos[i, 0] += hd * vel[i, 0]
        pos[i, 1] += hd * vel[i, 1]
        pos[i, 2] += hd * vel[i, 2]


def _k_predict(vel, forces, inv_mass, h, n, out):
    """``out_i = v_i + h F_i / m_i`` (Groot–Warren's predicted velocity)."""
    i = cuda.grid(1)
    if i < n:
        c = h * inv_mass[i]
        for d in range(3):
            out[i, d] = vel[i, d] + c * forces[i, d]


k_kick = cuda.jit(_k_kick)
k_drift = cuda.jit(_k_drift)
k_predict = cuda.jit(_k_predict)
k_kick_drift = cuda.jit(_k_kick_drift)


def ptx_cases():
    """``(name, python function, argument types)`` of this module's kernels."""
    f2, f1 = float64[:, :], float64[:]
    return [("steps.kick", _k_kick, (f2, f2, f1, float64, int64)),
            ("steps.drift", _k_drift, (f2, f2, float64, int64)),
            ("steps.predict", _k_predict, (f2, f2, f1, float64, int64, f2)),
            ("steps.kick_drift", _k_kick_drift, (f2, f2, f1, float64, f2, float64, int64))]


def kick(dev, h: float) -> None:
    """``dev.vel += h dev.forces / m``."""
    k_kick[dev.blocks(), THREADS](dev.vel, dev.forces, dev.inv_mass, float(h), dev.n)


def drift(dev, h: float) -> None:
    """``dev.pos += h dev.vel``."""
    k_drift[dev.blocks(), THREADS](dev.pos, dev.vel, float(h), dev.n)


def kick_drift(dev, hk: float, hd: float) -> None:
    """``dev.vel += hk dev.forces / m`` then ``dev.pos += hd dev.vel`` (one launch)."""
    k_kick_drift[dev.blocks(), THREADS](dev.vel, dev.forces, dev.inv_mass, float(hk), dev.pos,
                                        float(hd), dev.n)


def predict(dev, h: float, out) -> None:
    """``out = dev.vel + h dev.forces / m``."""
    k_predict[dev.blocks(), THREADS](dev.vel, dev.forces, dev.inv_mass, float(h), dev.n, out)


def make_verlet_step(dev, sim):
    """The GPU step of ``velocity_verlet`` and ``groot_warren`` (module docstring)."""
    integ = sim.integrator
    dt = float(integ.timestep)
    with_th = integ.thermostat is not None
    lam = float(getattr(integ, "lam", 0.5))
    predicted = with_th and lam != 0.5
    buf = {}

    def step(dev, thermo):
        kick_drift(dev, 0.5 * dt, dt)
        dev.rebuild()
        v_force = dev.vel
        if predicted:
            if "v" not in buf:
                buf["v"] = dev.cuda.device_array((max(dev.n, 1), 3), dev.vel.dtype)
            predict(dev, (lam - 0.5) * dt, buf["v"])
            v_force = buf["v"]
        dev.compute_forces(v_force, with_th, thermo)
        kick(dev, 0.5 * dt)

    return step
