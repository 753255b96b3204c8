"""Planar walls along a non-periodic axis: pistons, fixed walls, momentum mirrors.

Conventions (all walls): a wall is the plane ``q_a = x_w(t)`` normal to axis ``a`` of a
non-periodic box axis, with ``x_w(t) = x_0 + u_w t`` (``u_w = 0`` for a fixed wall). A wall on
the *lower* side keeps particles at ``q_a >= x_w``, one on the *upper* side at ``q_a <= x_w``.
A particle found behind the wall after a drift (positions at time ``t = sim.position_time``)
is reflected specularly in the wall's frame::

    q_a' = 2 x_w(t) - q_a ,   v_a' = 2 u_w - v_a           (other components unchanged)

This is LAMMPS ``fix wall/reflect`` (``u_w = 0``) and ``fix wall/piston`` (constant
``u_w``). Each reflection gives the particle the momentum ``m (v_a' - v_a)`` and changes its
kinetic energy by exactly ``u_w m (v_a' - v_a)``: the work done by the wall is ``W = u_w J``
with ``J`` the total impulse it gave, so ``E_total - W`` is conserved by the dynamics (up to
the integrator's error; :meth:`Wall.energy` returns ``-W``).

Shock set-ups (:mod:`dissipy.shock`):

* *piston*: a lower wall moving at ``u_w = u_p > 0`` into material at rest drives a shock at
  ``U_s > u_p`` ahead of it;
* *reverse ballistic impact* / *momentum mirror*: the material moves at ``-u_p`` onto a fixed
  wall (``u_w = 0``): the same shock in the frame moving with ``-u_p`` (Holian's momentum
  mirror);
* the far end of the sample is closed by a fixed wall (``velocity = 0``).
"""

import numba as nb
import numpy as np

from .. import validation as v
from .modifiers import Modifier
from ..errors import InputError, SimulationError

AXES = {"x": 0, "y": 1, "z": 2}
SIDES = {"lo": 1.0, "hi": -1.0}


@nb.njit(cache=True)
def reflect(q, vel, masses, axis, x_wall, u_wall, side):
    """Reflect every particle behind the wall; return ``(count, impulse)``.

    Parameters
    ----------
    q, vel : (n, 3) float64
        Positions [length] and velocities [velocity], changed in place.
    masses : (n,) float64
        [mass]
    axis : int
        Wall normal (0, 1, 2).
    x_wall, u_wall : float
        Wall position [length] and velocity [velocity] at the positions' time level.
    side : float
        +1 for a lower wall (particles kept at ``q >= x_wall``), -1 for an upper wall.

    Returns
    -------
    count : int
        Particles reflected.
    impulse : float
        Momentum along ``axis`` given to the particles, ``sum m (v' - v)`` [mass velocity].
    """
    count = 0
    impulse = 0.0
    for i in range(q.shape[0]):
        if side * (q[i, axis] - x_wall) < 0.0:
            q[i, axis] = 2.0 * x_wall - q[i, axis]
            v_new = 2.0 * u_wall - vel[i, axis]
            impulse += masses[i] * (v_new - vel[i, axis])
            vel[i, axis] = v_new
            count += 1
    return count, impulse


class Wall(Modifier):
    """A planar specular wall, fixed or moving at constant speed (module docstring).

    Parameters
    ----------
    side : {"lo", "hi"}
        Which end of the axis the wall closes: "lo" keeps particles above it.
    axis : {"x", "y", "z"}
        Wall normal; must be a non-periodic axis of the box.
    velocity : float
        Wall speed ``u_w`` along the axis [velocity] (0: a fixed wall / momentum mirror;
        > 0 for a lower piston pushing into the sample).
    position : float, optional
        Wall position at time 0 [length]; default the box edge on that side.
    name : str, optional
        Thermo column prefix and checkpoint name (default ``"wall_<side>"``).

    Notes
    -----
    Thermo columns (``<name>_...``): ``position`` [length], ``work`` (cumulative work done on
    the particles [energy]), ``impulse`` (cumulative momentum given [mass velocity]),
    ``pressure`` (mean normal force per area on the particles since the previous thermo
    row [pressure]) and ``reflections`` (cumulative count).
    """

    distributed = True  # reflections summed in row order over the ranks (Domain.ordered_sum)
    collective_thermo = True  # work, impulse and counts are the same on every rank

    def __init__(self, side: str = "lo", axis: str = "x", velocity: float = 0.0,
                 position: float | None = None, name: str | None = None):
        cls = type(self).__name__
        if side not in SIDES:
            raise InputError(f"{cls}.side = {side!r}: expected 'lo' or 'hi'")
        if axis not in AXES:
            raise InputError(f"{cls}.axis = {axis!r}: expected 'x', 'y' or 'z'")
        self.side, self.axis = side, axis
        self.velocity = v.real(f"{cls}.velocity", velocity)
        self.position0 = None if position is None else v.real(f"{cls}.position", position)
        self.name = name if name is not None else f"wall_{side}"
        if not isinstance(self.name, str) or not self.name.isidentifier():
            raise InputError(f"{cls}.name = {self.name!r}: expected an identifier "
                             "(letters, digits, underscores)")
        self.work = 0.0
        self.impulse = 0.0
        self.reflections = 0
        self._last_impulse = 0.0
        self._last_time = 0.0
        self._area = 1.0
        self._limit = None

    # ------------------------------------------------------------------------- hooks
    def attach(self, sim) -> None:
        """Check the axis is non-periodic, the wall inside the box, particles in front."""
        cls, box = type(self).__name__, sim.box
        a = AXES[self.axis]
        if box.periodic[a]:
            raise InputError(f"{cls} {self.name!r}: axis {self.axis!r} is periodic; make it "
                             f"non-periodic (system.periodic, e.g. [false, true, true])")
        lo, hi = box.lo[a], box.hi[a]
        if self.position0 is None:
            self.position0 = lo if self.side == "lo" else hi
        if not lo <= self.position0 <= hi:
            raise InputError(f"{cls} {self.name!r}.position = {self.position0}: outside the box "
                             f"along {self.axis} ([{lo}, {hi}])")
        x0 = self.position(0.0)
        behind = np.flatnonzero(SIDES[self.side] * (sim.state.positions[:, a] - x0) < 0.0)
        if behind.size:
            raise InputError(f"{cls} {self.name!r}: {behind.size} particle(s) start behind the "
                             f"wall at {self.axis} = {x0} (first: tag "
                             f"{sim.state.tags[behind[0]]}); fill the region in front of it")
        others = [d for d in range(3) if d != a]
        self._area = float(box.lengths[others[0]] * box.lengths[others[1]])
        # the wall must stay inside the box: it reaches the far edge at t_limit
        far = hi if self.side == "lo" else lo
        towards = (far - x0) * self.velocity
        self._limit = (far - x0) / self.velocity if towards > 0 else None

    def position(self, t: float) -> float:
        """Wall position at time ``t`` [length]."""
        return self.position0 + self.velocity * t

    def after_drift(self, sim) -> None:
        """Reflect the particles behind the wall (positions at ``sim.position_time``)."""
        t = sim.position_time
        if self._limit is not None and t >= self._limit:
            raise SimulationError(f"{type(self).__name__} {self.name!r} reached the far end of "
                                  f"the box at time {self._limit:g}; use a longer box or fewer "
                                  "steps", sim.step + 1)
        s = sim.state
        a, x_wall = AXES[self.axis], self.position(t)
        counted = None
        if getattr(sim, "domain", None) is not None:
            # every rank reflects its rows (ghost copies too: the same bits); the impulse is
            # summed over the particles each rank owns, in the single-process row order
            behind = SIDES[self.side] * (s.positions[:, a] - x_wall) < 0.0
            v = s.velocities[behind, a]
            counted = sim.domain.ordered_sum(sim, behind,
                                             s.masses[behind] * ((2.0 * self.velocity - v) - v))
        n, j = reflect(s.positions, s.velocities, s.masses, a, x_wall, self.velocity,
                       SIDES[self.side])
        if counted is not None:
            n, j = counted
        self.reflections += int(n)
        self.impulse += float(j)
        self.work += self.velocity * float(j)

    def energy(self, sim) -> float:
        """``-W``: the work done on the particles leaves ``E_total - W`` conserved."""
        return -self.work

    def thermo(self, sim) -> dict:
        """Columns ``<name>_position``, ``_work``, ``_impulse``, ``_pressure``, ``_reflections``."""
        t = sim.time
        dt = t - self._last_time
        pressure = ((self.impulse - self._last_impulse) / (self._area * dt) * SIDES[self.side]
                    if dt > 0 else float("nan"))
        self._last_time, self._last_impulse = t, self.impulse
        p = self.name
        return {f"{p}_position": self.position(t), f"{p}_work": self.work,
                f"{p}_impulse": self.impulse, f"{p}_pressure": pressure,
                f"{p}_reflections": self.reflections}

    def state_dict(self) -> dict:
        """Cumulative work, impulse and count, and the pressure window's start."""
        return {"totals": np.array([self.work, self.impulse, float(self.reflections),
                                    self._last_impulse, self._last_time])}

    def load_state_dict(self, d: dict) -> None:
        """Restore :meth:`state_dict`."""
        w, j, n, lj, lt = (float(x) for x in np.asarray(d["totals"]))
        self.work, self.impulse, self.reflections = w, j, int(n)
        self._last_impulse, self._last_time = lj, lt

    def to_dict(self) -> dict:
        """Plain-data description."""
        return {"modifier": "wall", "name": self.name, "side": self.side, "axis": self.axis,
                "velocity": self.velocity, "position": self.position0}


def Piston(velocity: float, side: str = "lo", axis: str = "x", position=None, name="piston"):
    """A wall moving at constant ``velocity`` [velocity] into the sample (see :class:`Wall`)."""
    return Wall(side=side, axis=axis, velocity=velocity, position=position, name=name)
