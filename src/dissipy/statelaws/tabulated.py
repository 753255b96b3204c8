"""Tabulated law: ``eps(T)`` given at nodes, interpolated by a monotone cubic Hermite spline.

The table gives ``n >= 2`` nodes ``(T_i, eps_i)`` with ``0 < T_0 < T_1 < ...`` and
``eps_0 < eps_1 < ...`` (a positive heat capacity), optionally with ``C_v`` at the nodes.
Between two nodes, with ``h = T_{i+1} - T_i`` and ``u = (T - T_i) / h`` in ``[0, 1]``::

    eps(T) = eps_i + c1 u + c2 u^2 + c3 u^3,        C_v(T) = (c1 + 2 c2 u + 3 c3 u^2) / h
    c1 = h m_i,   c2 = 3 D - h (2 m_i + m_{i+1}),   c3 = h (m_i + m_{i+1}) - 2 D,
    D = eps_{i+1} - eps_i

(the cubic Hermite interpolant of the values ``eps_i`` and slopes ``m_i``). The slopes are
the given ``C_v`` at the nodes, or else the PCHIP slopes of Fritsch & Butland (the weighted
harmonic mean of the neighbouring secants, as ``scipy.interpolate.PchipInterpolator``), which
make the interpolant monotone with no overshoot (Fritsch & Carlson, SIAM J. Numer. Anal. 17,
238, 1980); where the three-point end formula gives a slope <= 0 (a strongly curved end), a
tenth of the end secant is used instead, so that ``C_v > 0`` at every node. ``eps(T)`` is
therefore increasing and its inverse ``T(eps)`` is well defined: the kernel locates ``eps``
among the nodes by bisection and solves the cubic for ``u`` by Newton's method, safeguarded by
bisection inside the bracket (``rtsafe``), down to steps of ``1e-15`` in ``u``; the result is
as accurate as the conditioning ``ulp(eps) / C_v`` allows.

The entropy is the exact integral of the interpolant, so ``ds/deps = 1/T`` holds exactly for
the interpolated law (no second interpolation)::

    s(T) = s_i + int_{T_i}^{T} C_v(theta) / theta  d theta,        s_0 = 0

evaluated in closed form (polynomial division of ``C_v`` by ``theta``, plus a logarithm)
when ``h / T_i > 1`` and by 12-point Gauss-Legendre quadrature otherwise (the integrand's
pole at ``theta = 0`` is then far enough from the interval for machine precision).

Outside ``[T_0, T_{n-1}]`` (or ``[eps_0, eps_{n-1}]``) there is no extrapolation: the kernels
return NaN and the Python methods raise :class:`~dissipy.errors.InputError`.

Kernel layout (kind ``TABULATED = 1``)
    ``row = [n, T_0, T_{n-1}, eps_0, eps_{n-1}, 0, 0, 0]``;
    ``table[i] = (T_i, eps_i, s_i, m_i)`` for ``i < n`` (``m_i``: the slope ``C_v`` at node i).
"""

import math
import os

import numba as nb
import numpy as np

from .. import validation as v
from ..errors import InputError
from .base import NLAW, NTABLE_COLUMNS, StateLaw

TABULATED = 1

#: Gauss-Legendre rule on [-1, 1] for the entropy integral over short intervals (h / T_i <= 1)
_GL_X, _GL_W = np.polynomial.legendre.leggauss(12)
#: above this h / T_i the entropy integral is done in closed form
_EXACT_RATIO = 1.0
#: PCHIP end slopes that come out <= 0 are replaced by this fraction of the end secant
_END_SLOPE_FRACTION = 0.1
#: the inversion stops when a step in u (the position inside an interval) is below this
_U_TOL = 1e-15


# ---------------------------------------------------------------------------------- kernels
@nb.njit(cache=True)
def _cubic_coefficients(h, d_eps, m0, m1):
    """``(c1, c2, c3)`` of ``eps - eps_i = c1 u + c2 u^2 + c3 u^3`` on one interval."""
    c1 = h * m0
    c2 = 3.0 * d_eps - h * (2.0 * m0 + m1)
    c3 = h * (m0 + m1) - 2.0 * d_eps
    return c1, c2, c3


@nb.njit(cache=True)
def _interval_entropy(t0, h, c1, c2, c3, w):
    """``int_{T_i}^{T_i + w h} C_v(theta) / theta d theta`` for the cubic ``(c1, c2, c3)``.

    In ``u``: ``int_0^w q(u) r / (1 + r u) du`` with ``q = (c1 + 2 c2 u + 3 c3 u^2) / h`` the
    heat capacity and ``r = h / T_i``.
    """
    if w <= 0.0:
        return 0.0
    a0 = c1 / h
    a1 = 2.0 * c2 / h
    a2 = 3.0 * c3 / h
    r = h / t0
    if r > _EXACT_RATIO:
        # q(u) = (1 + r u)(alpha + beta u) + rem  ->  r (alpha w + beta w^2 / 2) + rem ln(1 + r w)
        beta = a2 / r
        alpha = (a1 - beta) / r
        rem = a0 - alpha
        return r * w * (alpha + 0.5 * beta * w) + rem * math.log1p(r * w)
    total = 0.0
    for k in range(_GL_X.shape[0]):
        u = 0.5 * w * (1.0 + _GL_X[k])
        total += _GL_W[k] * (a0 + u * (a1 + u * a2)) / (1.0 + r * u)
    return 0.5 * w * r * total


@nb.njit(cache=True)
def _solve_cubic_u(c1, c2, c3, target):
    """``u`` in ``[0, 1]`` with ``c1 u + c2 u^2 + c3 u^3 = target`` (increasing cubic).

    Newton's method kept inside the bracket ``[a, b]`` (``g(a) < 0 < g(b)``) by falling back
    to bisection when a step would leave it or would not halve the previous one ("rtsafe").
    """
    d_eps = c1 + c2 + c3
    if target <= 0.0:
        return 0.0
    if target >= d_eps:
        return 1.0
    a = 0.0
    b = 1.0
    u = target / d_eps
    g = u * (c1 + u * (c2 + u * c3)) - target
    dg = c1 + u * (2.0 * c2 + 3.0 * u * c3)
    dx_old = 1.0
    dx = 1.0
    for _ in range(100):
        if g == 0.0:
            return u
        if g > 0.0:
            b = u
        else:
            a = u
        if ((u - b) * dg - g) * ((u - a) * dg - g) > 0.0 or abs(2.0 * g) > abs(dx_old * dg):
            dx_old = dx
            dx = 0.5 * (b - a)
            u = a + dx
        else:
            dx_old = dx
            dx = g / dg
            u = u - dx
        if abs(dx) <= _U_TOL:
            return u
        g = u * (c1 + u * (c2 + u * c3)) - target
        dg = c1 + u * (2.0 * c2 + 3.0 * u * c3)
    return u


@nb.njit(cache=True)
def _locate(row, table, eps):
    """``(i, u)``: interval and position of ``eps``, or ``(-1, nan)`` outside the table."""
    n = int(row[0])
    if not (eps >= row[3] and eps <= row[4]):  # also rejects NaN
        return -1, math.nan
    lo = 0
    hi = n - 1
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if table[mid, 1] <= eps:
            lo = mid
        else:
            hi = mid
    h = table[lo + 1, 0] - table[lo, 0]
    c1, c2, c3 = _cubic_coefficients(h, table[lo + 1, 1] - table[lo, 1], table[lo, 3],
                                     table[lo + 1, 3])
    return lo, _solve_cubic_u(c1, c2, c3, eps - table[lo, 1])


@nb.njit(cache=True)
def tabulated_temperature(row, table, eps):
    """``T(eps)`` [energy] of a tabulated law; NaN outside ``[eps_0, eps_{n-1}]``."""
    i, u = _locate(row, table, eps)
    if i < 0:
        return math.nan
    return table[i, 0] + u * (table[i + 1, 0] - table[i, 0])


@nb.njit(cache=True)
def tabulated_entropy(row, table, eps):
    """``s(eps)`` [k_B] of a tabulated law (``s(eps_0) = 0``); NaN outside the table."""
    i, u = _locate(row, table, eps)
    if i < 0:
        return math.nan
    h = table[i + 1, 0] - table[i, 0]
    c1, c2, c3 = _cubic_coefficients(h, table[i + 1, 1] - table[i, 1], table[i, 3],
                                     table[i + 1, 3])
    return table[i, 2] + _interval_entropy(table[i, 0], h, c1, c2, c3, u)


# ---------------------------------------------------------------------------- Python layer
def _pchip_slopes(t, e):
    """Monotone (Fritsch-Butland) slopes of strictly increasing data, all > 0."""
    h = np.diff(t)
    delta = np.diff(e) / h
    if len(t) == 2:
        return np.array([delta[0], delta[0]])
    m = np.empty(len(t))
    w1 = 2.0 * h[1:] + h[:-1]
    w2 = h[1:] + 2.0 * h[:-1]
    m[1:-1] = (w1 + w2) / (w1 / delta[:-1] + w2 / delta[1:])
    for end, (h0, h1, d0, d1) in ((0, (h[0], h[1], delta[0], delta[1])),
                                  (-1, (h[-1], h[-2], delta[-1], delta[-2]))):
        d = ((2.0 * h0 + h1) * d0 - h0 * d1) / (h0 + h1)  # three-point end formula
        if d <= 0.0:
            d = _END_SLOPE_FRACTION * d0
        elif d > 3.0 * d0:
            d = 3.0 * d0
        m[end] = d
    return m


def _as_column(name, values):
    return v.real_vector(name, values)


class TabulatedLaw(StateLaw):
    """``eps(T)`` from a table, monotone cubic Hermite interpolation, no extrapolation.

    Parameters
    ----------
    temperature : array_like
        Node temperatures ``T_i`` [energy, k_B = 1], ``> 0`` and strictly increasing.
    energy : array_like
        Internal energies ``eps_i = eps(T_i)`` [energy], strictly increasing (``C_v > 0``).
    heat_capacity : array_like, optional
        ``C_v(T_i)`` [k_B], ``> 0``. Without it the monotone PCHIP slopes are used. With it
        the interpolant is exact for cubic ``eps(T)`` (error ``O(h^4)`` instead of
        ``O(h^3)``), but it must keep ``eps(T)`` increasing on every interval, or an
        :class:`~dissipy.errors.InputError` names the interval.

    source : str, optional
        Where the table came from (a file name), for messages and :meth:`to_dict`.

    Notes
    -----
    The additive constant of the entropy is fixed by ``s(eps_0) = 0``. See the module
    docstring for the formulas, the inversion and the kernel layout.
    """

    kind = TABULATED
    name = "tabulated"

    def __init__(self, temperature, energy, heat_capacity=None, *, source=None):
        label = "TabulatedLaw" if source is None else f"TabulatedLaw({source})"
        t = _as_column(f"{label}.temperature", temperature)
        e = _as_column(f"{label}.energy", energy)
        if t.shape != e.shape:
            raise InputError(f"{label}: temperature has {t.size} values but energy has {e.size}")
        if t.size < 2:
            raise InputError(f"{label}: a table needs at least 2 rows, got {t.size}")
        if t[0] <= 0.0:
            raise InputError(f"{label}.temperature[0] = {float(t[0])!r}: temperatures must be > 0 "
                             "(the entropy integral of C_v / T diverges at T = 0)")
        for name, col in (("temperature", t), ("energy", e)):
            bad = np.flatnonzero(np.diff(col) <= 0.0)
            if bad.size:
                k = int(bad[0]) + 1
                what = ("strictly increasing" if name == "temperature" else
                        "strictly increasing with temperature (eps(T) must have C_v > 0)")
                raise InputError(f"{label}.{name}[{k}] = {float(col[k])!r} <= {name}[{k - 1}] = "
                                 f"{float(col[k - 1])!r} (row {k}): must be {what}")
        if heat_capacity is None:
            m = _pchip_slopes(t, e)
            self._given_cv = False
        else:
            m = _as_column(f"{label}.heat_capacity", heat_capacity)
            if m.shape != t.shape:
                raise InputError(f"{label}: heat_capacity has {m.size} values, temperature "
                                 f"{t.size}")
            bad = np.flatnonzero(m <= 0.0)
            if bad.size:
                k = int(bad[0])
                raise InputError(f"{label}.heat_capacity[{k}] = {float(m[k])!r}: must be > 0")
            self._given_cv = True
            self._check_monotone(label, t, e, m)
        self.source = None if source is None else str(source)
        self._t = t
        self._e = e
        self._m = m
        h = np.diff(t)
        self._c1, self._c2, self._c3 = _cubic_coefficients_np(h, np.diff(e), m[:-1], m[1:])
        s = np.zeros(t.size)
        for i in range(t.size - 1):
            s[i + 1] = s[i] + _interval_entropy(t[i], h[i], self._c1[i], self._c2[i],
                                                self._c3[i], 1.0)
        self._s = s

    @staticmethod
    def _check_monotone(label, t, e, m):
        h = np.diff(t)
        c1, c2, c3 = _cubic_coefficients_np(h, np.diff(e), m[:-1], m[1:])
        # C_v h = c1 + 2 c2 u + 3 c3 u^2 must stay > 0 on [0, 1]: check its interior minimum
        with np.errstate(divide="ignore", invalid="ignore"):
            u_star = np.where(c3 > 0.0, -c2 / (3.0 * c3), -1.0)
        inside = (u_star > 0.0) & (u_star < 1.0)
        q_min = np.where(inside, c1 + u_star * (2.0 * c2 + 3.0 * c3 * u_star), np.inf)
        bad = np.flatnonzero(q_min <= 0.0)
        if bad.size:
            k = int(bad[0])
            raise InputError(
                f"{label}.heat_capacity[{k}] = {float(m[k])!r}, [{k + 1}] = "
                f"{float(m[k + 1])!r} (rows {k} and {k + 1}) are inconsistent with the secant "
                f"(eps[{k + 1}] - eps[{k}]) / (T[{k + 1}] - T[{k}]) = "
                f"{float((e[k + 1] - e[k]) / h[k])!r}: the Hermite interpolant would decrease "
                "there; refine the table or omit heat_capacity")

    # ------------------------------------------------------------------ constructors
    @classmethod
    def from_file(cls, path):
        """Read a text table: columns ``T eps`` or ``T eps C_v``, ``#`` comments.

        Values are in the simulation's internal units (temperatures as energies, k_B = 1).
        Blank lines and lines starting with ``#`` are skipped; every other line must hold
        the same number (2 or 3) of real numbers, or an :class:`InputError` names the file
        and the line.
        """
        path = os.fspath(path)
        try:
            with open(path, encoding="utf-8") as f:
                lines = f.readlines()
        except OSError as exc:
            raise InputError(f"TabulatedLaw.from_file: cannot read {path!r}: "
                             f"{exc.strerror or exc}") from None
        rows = []
        ncol = None
        for lineno, line in enumerate(lines, start=1):
            text = line.split("#", 1)[0].strip()
            if not text:
                continue
            fields = text.replace(",", " ").split()
            try:
                values = [float(x) for x in fields]
            except ValueError:
                raise InputError(f"{path}, line {lineno}: {line.strip()!r}: expected real "
                                 "numbers 'T eps' or 'T eps C_v'") from None
            if len(values) not in (2, 3):
                raise InputError(f"{path}, line {lineno}: {len(values)} columns; expected 2 "
                                 "('T eps') or 3 ('T eps C_v')")
            if ncol is None:
                ncol = len(values)
            elif len(values) != ncol:
                raise InputError(f"{path}, line {lineno}: {len(values)} columns, but the "
                                 f"first data line has {ncol}")
            if not all(math.isfinite(x) for x in values):
                raise InputError(f"{path}, line {lineno}: {line.strip()!r}: values must be "
                                 "finite")
            rows.append(values)
        if not rows:
            raise InputError(f"{path}: no data lines (expected columns 'T eps' [C_v])")
        data = np.array(rows)
        cv = data[:, 2] if ncol == 3 else None
        return cls(data[:, 0], data[:, 1], cv, source=path)

    # ------------------------------------------------------------------ evaluation
    @property
    def temperature_range(self):
        """``(T_0, T_{n-1})``."""
        return float(self._t[0]), float(self._t[-1])

    @property
    def energy_range(self):
        """``(eps_0, eps_{n-1})``."""
        return float(self._e[0]), float(self._e[-1])

    def log_energy_range(self):
        """``(ln eps_0, ln eps_{n-1})`` (``-inf`` for ``eps_0 <= 0``: not tabulable in
        ``ln eps``)."""
        lo, hi = self.energy_range
        return (math.log(lo) if lo > 0.0 else -math.inf), (math.log(hi) if hi > 0.0 else -math.inf)

    def _check(self, method, symbol, x, lo, hi):
        x = np.asarray(x, dtype=float)
        bad = ~((x >= lo) & (x <= hi))
        if bad.any():
            first = x[bad].flat[0]
            raise InputError(
                f"TabulatedLaw.{method}: {symbol} = {float(first)!r} lies outside the table "
                f"[{float(lo)!r}, {float(hi)!r}] ({int(bad.sum())} value(s)); the law does not "
                "extrapolate: extend the table")
        return x

    def _interval_t(self, t):
        i = np.clip(np.searchsorted(self._t, t, side="right") - 1, 0, self._t.size - 2)
        u = (t - self._t[i]) / (self._t[i + 1] - self._t[i])
        return i, u

    def _interval_e(self, e):
        """``(i, u)`` of energies ``e`` (inside the table): vectorised :func:`_solve_cubic_u`."""
        i = np.clip(np.searchsorted(self._e, e, side="right") - 1, 0, self._e.size - 2)
        c1, c2, c3 = self._c1[i], self._c2[i], self._c3[i]
        target = e - self._e[i]
        d_eps = c1 + c2 + c3
        active = (target > 0.0) & (target < d_eps)
        u = np.where(target >= d_eps, 1.0, np.where(active, target / d_eps, 0.0))
        a = np.zeros_like(u)
        b = np.ones_like(u)
        dx_old = np.ones_like(u)
        dx = np.ones_like(u)
        for _ in range(100):
            g = u * (c1 + u * (c2 + u * c3)) - target
            dg = c1 + u * (2.0 * c2 + 3.0 * u * c3)
            active &= g != 0.0
            if not active.any():
                break
            b = np.where(active & (g > 0.0), u, b)
            a = np.where(active & (g < 0.0), u, a)
            bisect = ((((u - b) * dg - g) * ((u - a) * dg - g) > 0.0)
                      | (np.abs(2.0 * g) > np.abs(dx_old * dg)))
            with np.errstate(divide="ignore", invalid="ignore"):
                step = np.where(bisect, 0.5 * (b - a), g / dg)
            un = np.where(bisect, a + step, u - step)
            dx_old = np.where(active, dx, dx_old)
            dx = np.where(active, step, dx)
            u = np.where(active, un, u)
            active &= np.abs(step) > _U_TOL
        return i, u

    def energy(self, temperature):
        """``eps(T)`` [energy]; :class:`InputError` outside ``[T_0, T_{n-1}]``."""
        t = self._check("energy", "T", temperature, self._t[0], self._t[-1])
        i, u = self._interval_t(t)
        e = self._e[i] + u * (self._c1[i] + u * (self._c2[i] + u * self._c3[i]))
        # the interpolant is monotone: keep rounding from stepping over the next node
        return np.clip(e, self._e[i], self._e[i + 1])

    def heat_capacity(self, temperature):
        """``C_v(T) = d eps / dT`` [k_B]; :class:`InputError` outside the table."""
        t = self._check("heat_capacity", "T", temperature, self._t[0], self._t[-1])
        i, u = self._interval_t(t)
        h = self._t[i + 1] - self._t[i]
        return (self._c1[i] + u * (2.0 * self._c2[i] + 3.0 * u * self._c3[i])) / h

    def temperature(self, eps):
        """``T(eps)`` [energy]; :class:`InputError` outside ``[eps_0, eps_{n-1}]``."""
        e = self._check("temperature", "eps", eps, self._e[0], self._e[-1])
        i, u = self._interval_e(e)
        return self._t[i] + u * (self._t[i + 1] - self._t[i])

    def entropy(self, eps):
        """``s(eps)`` [k_B], ``s(eps_0) = 0``; :class:`InputError` outside the table."""
        e = self._check("entropy", "eps", eps, self._e[0], self._e[-1])
        i, u = self._interval_e(e)
        return self._s[i] + _interval_entropy_np(self._t[i], self._t[i + 1] - self._t[i],
                                                 self._c1[i], self._c2[i], self._c3[i], u)

    def entropy_at_temperature(self, temperature):
        """``s(T)`` [k_B] (same constant as :meth:`entropy`)."""
        t = self._check("entropy_at_temperature", "T", temperature, self._t[0], self._t[-1])
        i, u = self._interval_t(t)
        return self._s[i] + _interval_entropy_np(self._t[i], self._t[i + 1] - self._t[i],
                                                 self._c1[i], self._c2[i], self._c3[i], u)

    def pack(self):
        """``row = [n, T_0, T_{n-1}, eps_0, eps_{n-1}]``, ``table[i] = (T_i, eps_i, s_i, m_i)``."""
        row = np.zeros(NLAW)
        row[:5] = (self._t.size, self._t[0], self._t[-1], self._e[0], self._e[-1])
        table = np.zeros((self._t.size, NTABLE_COLUMNS))
        table[:, 0] = self._t
        table[:, 1] = self._e
        table[:, 2] = self._s
        table[:, 3] = self._m
        return row, table

    def to_dict(self):
        """Plain-data description."""
        return {"law": self.name,
                "temperature": self._t.tolist(),
                "energy": self._e.tolist(),
                "heat_capacity": self._m.tolist() if self._given_cv else None,
                "slopes": "given" if self._given_cv else "pchip",
                "source": self.source}


def _cubic_coefficients_np(h, d_eps, m0, m1):
    return h * m0, 3.0 * d_eps - h * (2.0 * m0 + m1), h * (m0 + m1) - 2.0 * d_eps


def _interval_entropy_np(t0, h, c1, c2, c3, w):
    """Vectorised :func:`_interval_entropy`."""
    t0, h, c1, c2, c3, w = np.broadcast_arrays(*(np.asarray(x, dtype=float)
                                                for x in (t0, h, c1, c2, c3, w)))
    a0 = c1 / h
    a1 = 2.0 * c2 / h
    a2 = 3.0 * c3 / h
    r = h / t0
    beta = a2 / r
    alpha = (a1 - beta) / r
    rem = a0 - alpha
    exact = r * w * (alpha + 0.5 * beta * w) + rem * np.log1p(r * w)
    total = np.zeros_like(w)
    for x, wt in zip(_GL_X, _GL_W, strict=True):
        u = 0.5 * w * (1.0 + x)
        total += wt * (a0 + u * (a1 + u * a2)) / (1.0 + r * u)
    quad = 0.5 * w * r * total
    return np.where(w <= 0.0, 0.0, np.where(r > _EXACT_RATIO, exact, quad))
