"""Elementary steps that integrators are composed of (kernels over state arrays).

``kick``: ``v += h F / m``; ``drift``: ``q += h v``; ``ou_velocities``: the exact
Ornstein–Uhlenbeck step of Langevin dynamics ``dv = -(gamma/m) v dt + sqrt(2 gamma kT)/m dW``;
``advance``: ``x += h rate`` (DPDE internal energies); ``inverse_temperatures``: ``1/T_i`` of
every particle through the state laws.
"""

import math

import numba as nb

from ..random.philox import STREAM_LANGEVIN, particle_noise
from ..statelaws.dispatch import inverse_temperature


@nb.njit(cache=True, parallel=True)
def kick(vel, forces, inv_mass, h):
    """``v_i += h F_i / m_i`` (on numba threads: each row on its own, same bits)."""
    for i in nb.prange(vel.shape[0]):
        c = h * inv_mass[i]
        vel[i, 0] += c * forces[i, 0]
        vel[i, 1] += c * forces[i, 1]
        vel[i, 2] += c * forces[i, 2]


@nb.njit(cache=True, parallel=True)
def drift(pos, vel, h):
    """``q_i += h v_i`` (on numba threads: each row on its own, same bits)."""
    for i in nb.prange(pos.shape[0]):
        pos[i, 0] += h * vel[i, 0]
        pos[i, 1] += h * vel[i, 1]
        pos[i, 2] += h * vel[i, 2]


@nb.njit(cache=True)
def kick_serial(vel, forces, inv_mass, h):
    """:func:`kick` in one thread (small systems; the same bits)."""
    for i in range(vel.shape[0]):
        c = h * inv_mass[i]
        vel[i, 0] += c * forces[i, 0]
        vel[i, 1] += c * forces[i, 1]
        vel[i, 2] += c * forces[i, 2]


@nb.njit(cache=True)
def drift_serial(pos, vel, h):
    """:func:`drift` in one thread (small systems; the same bits)."""
    for i in range(pos.shape[0]):
        pos[i, 0] += h * vel[i, 0]
        pos[i, 1] += h * vel[i, 1]
        pos[i, 2] += h * vel[i, 2]


#: below this many rows :func:`kick_rows` and :func:`drift_rows` run the serial kernels: a
#: parallel loop costs about 1.5 us to start on one numba thread (N = 100: 1.9 us a kick
#: against 0.44 us serially, on the 2-core test machine), and with several threads waking
#: them can cost far more on a busy machine
PARALLEL_STEP_MIN = 20000


def kick_rows(vel, forces, inv_mass, h):
    """:func:`kick`, or :func:`kick_serial` below :data:`PARALLEL_STEP_MIN` rows."""
    if vel.shape[0] >= PARALLEL_STEP_MIN:
        kick(vel, forces, inv_mass, h)
    else:
        kick_serial(vel, forces, inv_mass, h)


def drift_rows(pos, vel, h):
    """:func:`drift`, or :func:`drift_serial` below :data:`PARALLEL_STEP_MIN` rows."""
    if pos.shape[0] >= PARALLEL_STEP_MIN:
        drift(pos, vel, h)
    else:
        drift_serial(pos, vel, h)


@nb.njit(cache=True)
def predicted_velocities(vel, forces, inv_mass, h, out):
    """``out_i = v_i + h F_i / m_i`` (Groot–Warren's predicted velocity)."""
    for i in range(vel.shape[0]):
        c = h * inv_mass[i]
        for d in range(3):
            out[i, d] = vel[i, d] + c * forces[i, d]


@nb.njit(cache=True)
def ou_velocities(vel, inv_mass, tags, gamma, kT, h, seed, step, gaussian):
    """Exact OU step over ``h``: ``v <- a v + sqrt((1 - a^2) kT / m) G``, ``a = exp(-gamma h/m)``.

    ``gamma`` is a per-particle friction [mass/time]; noise from Philox keyed on
    (seed, STREAM_LANGEVIN, step) and counted by the particle's tag.
    """
    for i in range(vel.shape[0]):
        a = math.exp(-gamma[i] * h * inv_mass[i])
        s = math.sqrt((1.0 - a * a) * kT * inv_mass[i])
        g0, g1, g2, _ = particle_noise(seed, STREAM_LANGEVIN, step, tags[i], gaussian)
        vel[i, 0] = a * vel[i, 0] + s * g0
        vel[i, 1] = a * vel[i, 1] + s * g1
        vel[i, 2] = a * vel[i, 2] + s * g2


@nb.njit(cache=True)
def advance(x, rate, h):
    """``x_i += h rate_i`` (explicit update of a scalar per-particle field)."""
    for i in range(x.shape[0]):
        x[i] += h * rate[i]


@nb.njit(cache=True, error_model="numpy")
def inverse_temperatures(eps, typeid, law_kind, law_row, law_table, out):
    """``out_i = 1/T_i = s_i'(eps_i)`` through the state-law dispatch (NaN where invalid).

    Returns the number of particles whose ``1/T`` is not finite and positive, and the row of
    the first one (-1 if none).
    """
    bad = 0
    first = -1
    for i in range(eps.shape[0]):
        t = typeid[i]
        b = inverse_temperature(law_kind[t], law_row[t], law_table[t], eps[i])
        out[i] = b
        if not (b > 0.0 and b < math.inf):
            bad += 1
            if first < 0:
                first = i
    return bad, first
