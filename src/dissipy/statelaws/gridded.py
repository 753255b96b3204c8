"""A state law tabulated at set-up on a uniform grid of ``ln eps``: O(1) evaluation.

The closed forms of :mod:`.bose_einstein` and the spline of :mod:`.tabulated` give
``eps(T)`` directly, but the kernels need ``s(eps)`` and ``T(eps)``, hence an inversion by
Newton's method at every call (tens of exponentials for a Bose-Einstein law). A
:class:`GriddedLaw` evaluates instead, with ``y = ln eps`` and nodes ``y_i = y_0 + i h``,
the quintic Hermite interpolant of ``S(y) = s(e^y)`` built from the exact values at the
nodes of

    S_i = s(eps_i),    S'_i = dS/dy = eps_i / T_i,    S''_i = S'_i (1 - S'_i / C_v(T_i))

(``dT/dy = eps / C_v``). Its derivative gives the temperature, so that ``ds/deps = 1/T``
holds exactly for the interpolated law (the entropy and the temperature the kernels use
belong to one law)::

    1 / T(eps) = S'(y) / eps.

Per evaluation: one logarithm, two table rows, a degree-5 polynomial; about as cheap as the
ideal law ``s = C ln eps``.

Accuracy (the ``accuracy`` parameter, default ``1e-10``): the node spacing is halved from
``h = 0.05`` until, at three points inside every interval, the relative error of ``T`` and
the error of ``s`` (relative to ``max(1, |s|)``) against the exact law are both at most
``accuracy``; the largest errors found are kept (:attr:`GriddedLaw.errors`). The interpolant
is accurate to ``O(h^6)`` in ``s`` and ``O(h^5)`` in ``T`` for a smooth law (Bose-Einstein),
``O(h^2)`` in ``T`` next to the nodes of a spline (:mod:`.tabulated`, whose ``dC_v/dT`` jumps
there: such a table needs more nodes); the arithmetic of the polynomial limits ``T`` to a
relative ``~1e-13 / h``.

Domain: the wrapped law's ``[eps_min, eps_max]`` (:meth:`~.base.StateLaw.log_energy_range`),
with ``eps_min >= e^-700`` (a Bose-Einstein law without rotations reaches far smaller
energies at its lowest temperatures; below ``1e-304`` they are not normal doubles); an
energy outside it gives NaN in the kernels (the run stops, or the Metropolized move is
rejected) and :class:`~dissipy.errors.InputError` in Python, as for the wrapped law.

Kernel layout (kind ``GRIDDED = 3``)
    ``row = [n, y_0, 1/h, h, 0, 0, 0, 0]``;
    ``table[i] = (S_i, h S'_i, h^2 S''_i, 0)`` for the ``n`` nodes.
"""

import math

import numba as nb
import numpy as np

from .. import validation as v
from ..errors import InputError
from .base import NLAW, NTABLE_COLUMNS, StateLaw

GRIDDED = 3

#: the first node spacing in ln eps; halved until the accuracy is met
FIRST_SPACING = 0.05
#: the most nodes a table may have (per particle type: 4 doubles a node)
MAX_NODES = 1 << 18
#: the grid starts at ``ln eps >= -700`` (``eps ~ 1e-304``: the doubles below are subnormal)
LOWEST_LOG_ENERGY = -700.0
#: the accuracies a table may be asked for (the finest: rounding in the polynomial leaves
#: ~1e-13 / h on T)
MIN_ACCURACY, MAX_ACCURACY = 1e-11, 1e-3
#: an energy this close (relative, in ln eps) outside the grid is taken at its end (rounding)
_END_SLACK = 1e-12


# ---------------------------------------------------------------------------------- kernels
@nb.njit(cache=True, inline="always")
def _locate(row, eps):
    """``(i, t)``: interval and position in it of ``ln eps``; ``i = -1`` outside the grid."""
    if not eps > 0.0:
        return -1, 0.0
    u = (math.log(eps) - row[1]) * row[2]
    last = row[0] - 1.0
    if u < 0.0:
        if u < -_END_SLACK * max(1.0, abs(row[1])) * row[2]:
            return -1, 0.0
        u = 0.0
    elif u > last:
        if u > last + _END_SLACK * max(1.0, abs(row[1] + last * row[3])) * row[2]:
            return -1, 0.0
        u = last
    i = min(int(u), int(last) - 1)
    return i, u - i


@nb.njit(cache=True, inline="always")
def _coefficients(table, i):
    """``(p0, m0, a0, c3, c4, c5)`` of ``S = p0 + m0 t + a0 t^2 / 2 + c3 t^3 + c4 t^4 +
    c5 t^5`` on interval ``i`` (``t`` in [0, 1]; derivatives scaled by ``h``)."""
    p0 = table[i, 0]
    m0 = table[i, 1]
    a0 = table[i, 2]
    d = table[i + 1, 0] - p0
    m1 = table[i + 1, 1]
    a1 = table[i + 1, 2]
    c3 = 10.0 * d - 6.0 * m0 - 4.0 * m1 - 0.5 * (3.0 * a0 - a1)
    c4 = -15.0 * d + 8.0 * m0 + 7.0 * m1 + 0.5 * (3.0 * a0 - 2.0 * a1)
    c5 = 6.0 * d - 3.0 * (m0 + m1) - 0.5 * (a0 - a1)
    return p0, m0, a0, c3, c4, c5


@nb.njit(cache=True, inline="always")
def _values(t, coefficients):
    """``(S, dS/dt)`` of the interval's polynomial at ``t`` (scalars or arrays)."""
    p0, m0, a0, c3, c4, c5 = coefficients
    s = p0 + t * (m0 + t * (0.5 * a0 + t * (c3 + t * (c4 + t * c5))))
    ds_dt = m0 + t * (a0 + t * (3.0 * c3 + t * (4.0 * c4 + t * 5.0 * c5)))
    return s, ds_dt


@nb.njit(cache=True, inline="always")
def _evaluate(row, table, eps):
    """``(s(eps), 1 / T(eps) = S'(ln eps) / eps)``; NaN outside the grid."""
    i, t = _locate(row, eps)
    if i < 0:
        return math.nan, math.nan
    s, ds_dt = _values(t, _coefficients(table, i))
    return s, ds_dt * row[2] / eps


@nb.njit(cache=True)
def gridded_entropy(row, table, eps):
    """``s(eps)`` [k_B]; NaN outside the grid."""
    return _evaluate(row, table, eps)[0]


@nb.njit(cache=True)
def gridded_inverse_temperature(row, table, eps):
    """``1 / T(eps) = S'(ln eps) / eps`` [1/energy]; NaN outside the grid."""
    return _evaluate(row, table, eps)[1]


@nb.njit(cache=True)
def gridded_entropy_and_inverse_temperature(row, table, eps):
    """``(s(eps), 1 / T(eps))`` with one logarithm (the same bits as the two functions)."""
    return _evaluate(row, table, eps)


# ---------------------------------------------------------------------------- NumPy maths
def _numpy_values(table, i, t):
    """``(S, dS/dt)`` for arrays of intervals ``i`` and positions ``t``: the kernels'
    formulas (:func:`_coefficients`, :func:`_values`) run by NumPy."""
    return _values.py_func(t, _coefficients.py_func(table, i))


def _nodes(law, y):
    """``(S, S', S'')`` of ``law`` at ``y = ln eps`` (exact law, NumPy)."""
    eps = np.exp(y)
    t = law.temperature(eps)
    s = law.entropy(eps)
    s1 = eps / t
    s2 = s1 * (1.0 - s1 / law.heat_capacity(t))
    return s, s1, s2


class GriddedLaw(StateLaw):
    """``law`` tabulated on a grid of ``ln eps`` to a stated accuracy (module docstring).

    Parameters
    ----------
    law : StateLaw
        The exact law (:class:`~dissipy.statelaws.BoseEinsteinLaw`,
        :class:`~dissipy.statelaws.TabulatedLaw`); it must give ``log_energy_range``,
        ``temperature``, ``entropy`` and ``heat_capacity``.
    accuracy : float
        Largest relative error of ``T`` (and error of ``s`` relative to ``max(1, |s|)``)
        allowed against ``law``, checked at three points inside every interval; between
        :data:`MIN_ACCURACY` and :data:`MAX_ACCURACY`.

    Raises
    ------
    InputError
        The law has no bounded domain of positive energies, or the accuracy needs more than
        :data:`MAX_NODES` nodes or cannot be reached for rounding (narrow the law's range,
        loosen the accuracy, or use the law itself).
    """

    kind = GRIDDED
    name = "gridded"

    def __init__(self, law, accuracy: float = 1e-10):
        if not isinstance(law, StateLaw) or isinstance(law, GriddedLaw):
            raise InputError(f"GriddedLaw.law: expected a StateLaw to tabulate, got "
                             f"{type(law).__name__}")
        accuracy = v.positive_real("GriddedLaw.accuracy", accuracy)
        if not MIN_ACCURACY <= accuracy <= MAX_ACCURACY:
            raise InputError(f"GriddedLaw.accuracy = {accuracy!r}: must lie in "
                             f"[{MIN_ACCURACY:g}, {MAX_ACCURACY:g}]", param="table_accuracy")
        self.law, self.accuracy = law, float(accuracy)
        y_lo, y_hi = law.log_energy_range()
        if not (math.isfinite(y_lo) and math.isfinite(y_hi) and y_hi > y_lo):
            raise InputError(f"GriddedLaw: the {law.name} law's energies [{math.exp(y_lo)!r}, "
                             f"{math.exp(y_hi)!r}] are not a bounded range of positive values; "
                             "it cannot be tabulated in ln eps (use the law itself: "
                             "evaluation = \"exact\")", param="evaluation")
        y_lo = max(y_lo, LOWEST_LOG_ENERGY)
        span = y_hi - y_lo
        n = max(2, math.ceil(span / FIRST_SPACING) + 1)
        previous, stalled = None, 0
        while True:
            y = np.linspace(y_lo, y_hi, n)
            h = (y_hi - y_lo) / (n - 1)
            s, s1, s2 = _nodes(law, y)
            table = np.zeros((n, NTABLE_COLUMNS))
            table[:, 0], table[:, 1], table[:, 2] = s, h * s1, h * h * s2
            row = np.zeros(NLAW)
            row[:4] = (n, y_lo, 1.0 / h, h)
            errors = self._errors(row, table, y)
            if max(errors) <= accuracy:
                break
            # rounding takes over when halving h twice in a row stops paying
            stalled = stalled + 1 if previous is not None and max(errors) > 0.5 * previous else 0
            if 2 * n - 1 > MAX_NODES or stalled >= 2:
                raise InputError(
                    f"GriddedLaw: the {law.name} law cannot be tabulated to table_accuracy = "
                    f"{accuracy:g} with at most {MAX_NODES} nodes over ln eps in "
                    f"[{y_lo:.6g}, {y_hi:.6g}] "
                    f"(errors at {n} nodes: T {errors[0]:.2g}, s {errors[1]:.2g}); narrow "
                    "the law's temperature range, loosen table_accuracy, or use "
                    "evaluation = \"exact\"", param="table_accuracy")
            previous = max(errors)
            n = 2 * n - 1  # halve the spacing: the old nodes stay nodes
        self._row, self._table = row, table
        #: largest errors found at the check points: (relative T, s / max(1, |s|))
        self.errors = errors

    def _errors(self, row, table, y):
        """Largest errors of the table against the exact law inside every interval."""
        h = row[3]
        pts = (y[:-1, None] + h * np.array([0.25, 0.5, 0.75])[None, :]).ravel()
        eps = np.exp(pts)
        inside = (eps > math.exp(y[0])) & (eps < math.exp(y[-1]))
        eps = eps[inside]
        t_exact = self.law.temperature(eps)
        s_exact = self.law.entropy(eps)
        t_table = self.temperature(eps, row, table)
        s_table = self.entropy(eps, row, table)
        e_t = float(np.max(np.abs(t_table / t_exact - 1.0))) if eps.size else 0.0
        e_s = (float(np.max(np.abs(s_table - s_exact) / np.maximum(1.0, np.abs(s_exact))))
               if eps.size else 0.0)
        return e_t, e_s

    # ------------------------------------------------------------------ NumPy maths
    def _locate(self, method, eps, row, table):
        e = np.asarray(eps, dtype=float)
        n, y0, inv_h = int(row[0]), row[1], row[2]
        with np.errstate(divide="ignore", invalid="ignore"):
            u = (np.log(e) - y0) * inv_h
        # the ends' rounding tolerance of the kernel's _locate
        lo_slack = _END_SLACK * max(1.0, abs(y0)) * inv_h
        hi_slack = _END_SLACK * max(1.0, abs(y0 + (n - 1) * row[3])) * inv_h
        ok = (e > 0.0) & (u >= -lo_slack) & (u <= n - 1 + hi_slack)
        if not ok.all():
            lo, hi = math.exp(y0), math.exp(y0 + (n - 1) * row[3])
            raise InputError(f"GriddedLaw.{method}: eps = {float(e[~ok].flat[0])!r} lies "
                             f"outside the {self.law.name} law's range [{lo!r}, {hi!r}] "
                             f"({int((~ok).sum())} value(s)); the law does not extrapolate")
        u = np.clip(u, 0.0, n - 1)
        i = np.minimum(u.astype(np.int64), n - 2)
        return e, i, u - i

    def entropy(self, eps, row=None, table=None):
        """``s(eps)`` [k_B] of the table (as the kernels evaluate it)."""
        row, table = (self._row, self._table) if row is None else (row, table)
        _, i, t = self._locate("entropy", eps, row, table)
        return _numpy_values(table, i, t)[0]

    def temperature(self, eps, row=None, table=None):
        """``T(eps)`` [energy] of the table (as the kernels evaluate it)."""
        row, table = (self._row, self._table) if row is None else (row, table)
        e, i, t = self._locate("temperature", eps, row, table)
        return e / (_numpy_values(table, i, t)[1] * row[2])

    def energy(self, temperature):
        """``eps(T)`` [energy] of the exact law (initial internal energies)."""
        return self.law.energy(temperature)

    def heat_capacity(self, temperature):
        """``C_v(T)`` [k_B] of the exact law."""
        return self.law.heat_capacity(temperature)

    def log_energy_range(self):
        return self.law.log_energy_range()

    @property
    def nodes(self) -> int:
        """Number of nodes of the grid."""
        return int(self._row[0])

    def pack(self):
        """See the module docstring for the layout."""
        return self._row.copy(), self._table.copy()

    def to_dict(self):
        """Plain-data description: the exact law's, with how it is evaluated."""
        d = dict(self.law.to_dict())
        d.update(evaluation="table", table_accuracy=self.accuracy, table_nodes=self.nodes)
        return d

    def __getattr__(self, name):
        # what only the exact law has (e.g. BoseEinsteinLaw.classical_heat_capacity)
        if name.startswith("_") or name in ("law", "accuracy"):
            raise AttributeError(name)
        return getattr(self.law, name)
