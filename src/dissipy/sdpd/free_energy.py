"""Free-energy route: the thermodynamics of a fluid from its specific free energy ``f(rho, T)``.

Everything is per unit mass (``k_B = 1``, temperatures in energy units)::

    e = -T^2 d_T (f / T) = f - T f_T,   s = (e - f) / T = -f_T,   P = rho^2 f_rho,
    c = d_T e = -T f_TT,   (dP/drho)_T = 2 rho f_rho + rho^2 f_rhorho,   (dP/dT)_rho = rho^2 f_rhoT

A *source* gives the partial derivatives ``f, f_rho, f_T, f_rhorho, f_rhoT, f_TT``:

* :class:`CallableSource`: a vectorised Python callable ``f(rho, T)``, differentiated by
  Ridders' method (central differences extrapolated to zero step in a Neville tableau, Ridders,
  Adv. Eng. Software 4, 75 (1982); Press et al., Numerical Recipes, section 5.7);
* :class:`SplineSource`: a table ``f_values[i, j] = f(rho_grid[i], T_grid[j])`` through an
  interpolating ``scipy.interpolate.RectBivariateSpline`` of degree 5 (exact derivatives of it);
* :class:`HermiteSource`: the kernels' bicubic Hermite interpolant itself.

The kernels (:mod:`.eos_kernels`, kind ``KIND_TABLE``) use a bicubic Hermite interpolant of
``f`` built by :func:`hermite_table` from the node values ``f, f_rho, f_T, f_rhoT`` of a source
(it is C1 across cells; ``f_TT`` and hence the heat capacity may jump between cells). The
particle quantities (:func:`particle_from_partials`) are exact derivatives of that one function,
which makes the SDPD energy balance exact. :func:`hermite_partials` and
:func:`invert_temperature` are the NumPy references of the kernels.
"""

import numpy as np

from .. import validation as v
from ..errors import InputError
from .eos_kernels import NTABLE_COLUMNS

PARTIALS = ("f", "f_rho", "f_T", "f_rhorho", "f_rhoT", "f_TT")
#: the node values stored in the first four table columns
NODE_COLUMNS = ("f", "f_rho", "f_T", "f_rhoT")


def ridders(quotient, ntab=10, con=1.4, safe=2.0):
    """Ridders' extrapolation of difference quotients to zero step (vectorised).

    Parameters
    ----------
    quotient : callable
        ``quotient(t) -> ndarray``: a symmetric difference quotient with steps scaled by ``t``
        (``t = 1`` first, then divided by ``con``); its error must be a series in ``t^2``.

    Returns
    -------
    value, error : ndarray
        The extrapolated derivative and the tableau's error estimate, element by element (each
        element stops when its error grows by ``safe``, as in Numerical Recipes' ``dfridr``).
    """
    t = 1.0
    prev = [np.asarray(quotient(t), dtype=float)]
    ans = prev[0].copy()
    err = np.full(ans.shape, np.inf)
    active = np.ones(ans.shape, bool)
    con2 = con * con
    for i in range(1, ntab):
        t /= con
        cur = [np.asarray(quotient(t), dtype=float)]
        fac = con2
        for j in range(1, i + 1):
            cur.append((cur[j - 1] * fac - prev[j - 1]) / (fac - 1.0))
            fac *= con2
            errt = np.maximum(np.abs(cur[j] - cur[j - 1]), np.abs(cur[j] - prev[j - 1]))
            better = active & (errt <= err)
            ans[better] = cur[j][better]
            err[better] = errt[better]
        active &= ~(np.abs(cur[i] - prev[i - 1]) >= safe * err)
        prev = cur
        if not active.any():
            break
    return ans, err


class CallableSource:
    """``f(rho, T)`` given as a vectorised callable, differentiated by :func:`ridders`.

    ``step`` is the first relative step (``h = step * rho``, ``k = step * T``): ``f`` must
    accept densities and temperatures within a factor ``1 +- step`` of the points asked.
    """

    def __init__(self, f, step=0.02, label="FreeEnergy.f"):
        if not callable(f):
            raise InputError(f"{label} = {f!r}: expected a callable f(rho, T) (vectorised, per "
                             "unit mass) or a table (rho_grid, T_grid, f_values)")
        self.f, self.step, self.label = f, float(step), label

    def __call__(self, rho, T):
        try:
            out = np.asarray(self.f(rho, T), dtype=float)
        except Exception as exc:          # the user's code: report where it failed
            raise InputError(f"{self.label}(rho, T) raised {exc!r} for rho in "
                             f"[{np.min(rho):.6g}, {np.max(rho):.6g}], T in "
                             f"[{np.min(T):.6g}, {np.max(T):.6g}]") from exc
        try:
            return np.broadcast_to(out, np.broadcast(rho, T).shape)
        except ValueError:
            raise InputError(f"{self.label}(rho, T) returned shape {out.shape} for inputs of "
                             f"shape {np.shape(rho)}: f must be vectorised (NumPy)") from None

    def partials(self, rho, T, keys=PARTIALS):
        """The partial derivatives named in ``keys`` at ``(rho, T)`` (dict of arrays)."""
        rho, T = np.broadcast_arrays(np.asarray(rho, float), np.asarray(T, float))
        h, k = self.step * rho, self.step * T
        f = self(rho, T)
        quot = {
            "f_rho": lambda t: (self(rho + t * h, T) - self(rho - t * h, T)) / (2 * t * h),
            "f_T": lambda t: (self(rho, T + t * k) - self(rho, T - t * k)) / (2 * t * k),
            "f_rhorho": lambda t: (self(rho + t * h, T) - 2 * f + self(rho - t * h, T))
            / (t * h) ** 2,
            "f_TT": lambda t: (self(rho, T + t * k) - 2 * f + self(rho, T - t * k)) / (t * k) ** 2,
            "f_rhoT": lambda t: (self(rho + t * h, T + t * k) - self(rho + t * h, T - t * k)
                                 - self(rho - t * h, T + t * k) + self(rho - t * h, T - t * k))
            / (4 * t * t * h * k),
        }
        return {key: (np.array(f) if key == "f" else ridders(quot[key])[0]) for key in keys}


class SplineSource:
    """``f`` tabulated on a grid, through an interpolating degree-5 bivariate spline."""

    def __init__(self, rho_grid, T_grid, f_values, degree=5, label="FreeEnergy"):
        self.rho_grid = _grid(f"{label}.rho_grid", rho_grid, degree + 1)
        self.T_grid = _grid(f"{label}.T_grid", T_grid, degree + 1)
        f_values = np.asarray(f_values, dtype=float)
        shape = (self.rho_grid.size, self.T_grid.size)
        if f_values.shape != shape:
            raise InputError(f"{label}.f_values: shape {f_values.shape}, expected "
                             f"(len(rho_grid), len(T_grid)) = {shape}")
        bad = np.argwhere(~np.isfinite(f_values))
        if bad.size:
            i, j = bad[0]
            raise InputError(f"{label}.f_values[{i}, {j}] = {float(f_values[i, j])!r} (rho = "
                             f"{self.rho_grid[i]:.6g}, T = {self.T_grid[j]:.6g}): must be finite")
        self.f_values = f_values
        from scipy.interpolate import RectBivariateSpline  # on use: 0.7 s of import time

        self.spline = RectBivariateSpline(self.rho_grid, self.T_grid, f_values,
                                          kx=degree, ky=degree, s=0)

    def partials(self, rho, T, keys=PARTIALS):
        """Exact derivatives of the spline (dict of arrays)."""
        rho, T = np.broadcast_arrays(np.asarray(rho, float), np.asarray(T, float))
        orders = {"f": (0, 0), "f_rho": (1, 0), "f_T": (0, 1), "f_rhorho": (2, 0),
                  "f_rhoT": (1, 1), "f_TT": (0, 2)}
        return {key: self.spline.ev(rho, T, *orders[key]) for key in keys}


class HermiteSource:
    """The bicubic Hermite interpolant of a node table (see :func:`hermite_table`)."""

    def __init__(self, table):
        self.table = np.ascontiguousarray(table, dtype=float)

    def partials(self, rho, T, keys=PARTIALS):
        """Exact derivatives of the interpolant; NaN outside its domain."""
        p = hermite_partials(self.table, rho, T)
        return {key: p[key] for key in keys}


def _grid(name, values, minimum):
    a = np.asarray(values, dtype=float)
    if a.ndim != 1 or a.size < minimum:
        raise InputError(f"{name}: expected a 1-D list of at least {minimum} numbers, got shape "
                         f"{a.shape}")
    if not np.all(np.isfinite(a)) or np.any(a <= 0.0):
        k = int(np.flatnonzero(~(np.isfinite(a) & (a > 0)))[0])
        raise InputError(f"{name}[{k}] = {float(a[k])!r}: must be a finite number > 0")
    if np.any(np.diff(a) <= 0.0):
        k = int(np.flatnonzero(np.diff(a) <= 0.0)[0])
        raise InputError(f"{name}[{k + 1}] = {float(a[k + 1])!r} <= {name}[{k}] = "
                         f"{float(a[k])!r}: the grid must be strictly increasing")
    return a


def derive(source, rho, T):
    """Fluid thermodynamics per unit mass at ``(rho, T)`` from ``f`` (callable or source).

    Returns a dict of arrays: ``f, e, s, P, c`` and ``P_rho = (dP/drho)_T``,
    ``P_T = (dP/dT)_rho`` (formulas in the module docstring).
    """
    if not hasattr(source, "partials"):
        source = CallableSource(source)
    rho, T = np.broadcast_arrays(np.asarray(rho, float), np.asarray(T, float))
    p = source.partials(rho, T)
    return {"f": p["f"], "e": p["f"] - T * p["f_T"], "s": -p["f_T"], "P": rho ** 2 * p["f_rho"],
            "c": -T * p["f_TT"], "P_rho": 2 * rho * p["f_rho"] + rho ** 2 * p["f_rhorho"],
            "P_T": rho ** 2 * p["f_rhoT"]}


def _first_failure(label, what, bad, rho, T, values, need):
    idx = np.argwhere(bad)
    i, j = idx[0]
    raise InputError(f"{label}: {what} = {float(values[i, j])!r} at rho = {rho[i]:.6g}, T = "
                     f"{T[j]:.6g} (and {len(idx) - 1} more of the {bad.size} grid points): "
                     f"{need}")


def check_consistency(source, rho_nodes, T_nodes, label="FreeEnergy"):
    """Refuse a free energy that is not finite or not stable on the grid (``InputError``).

    Requires finite ``f`` and derivatives, ``c = -T f_TT > 0`` (thermal stability) and
    ``(dP/drho)_T > 0`` (mechanical stability) at every node.
    """
    R, TT = np.meshgrid(rho_nodes, T_nodes, indexing="ij")
    d = derive(source, R, TT)
    for key in ("f", "e", "s", "P", "c", "P_rho", "P_T"):
        bad = ~np.isfinite(d[key])
        if bad.any():
            _first_failure(label, key, bad, rho_nodes, T_nodes, d[key],
                           "the free energy and its derivatives must be finite on the domain")
    _check_positive(label, "heat capacity c = -T d2f/dT2", d["c"], rho_nodes, T_nodes,
                    "c must be > 0 (f concave in T)")
    _check_positive(label, "(dP/drho)_T", d["P_rho"], rho_nodes, T_nodes,
                    "the isothermal compressibility must be positive (no spinodal region)")


def _check_positive(label, what, values, rho, T, need):
    bad = ~(values > 0.0)
    if bad.any():
        _first_failure(label, what, bad, rho, T, values, need)


def maxwell_residual(source, rho, T):
    """Max relative residual of ``(de/drho)_T = (P - T (dP/dT)_rho) / rho^2`` (a diagnostic).

    ``e(rho)`` and ``P(T)`` are computed from the source and differentiated once more by
    :func:`ridders`, so the residual measures the accuracy of the derived quantities.
    """
    rho, T = np.broadcast_arrays(np.asarray(rho, float), np.asarray(T, float))
    h, k = 0.02 * rho, 0.02 * T
    e_rho = ridders(lambda t: (derive(source, rho + t * h, T)["e"]
                               - derive(source, rho - t * h, T)["e"]) / (2 * t * h))[0]
    p_t = ridders(lambda t: (derive(source, rho, T + t * k)["P"]
                             - derive(source, rho, T - t * k)["P"]) / (2 * t * k))[0]
    p = derive(source, rho, T)["P"]
    rhs = (p - T * p_t) / rho ** 2
    scale = np.maximum.reduce([np.abs(e_rho), np.abs(p / rho ** 2), np.abs(T * p_t / rho ** 2),
                               np.full(rho.shape, 1e-300)])
    return float(np.max(np.abs(e_rho - rhs) / scale))


def node_grid(axis, nodes, rng, resolution, spacing):
    """Kernel nodes of one axis: ``nodes`` as given, else ``resolution`` points over ``rng``."""
    if nodes is not None:
        return _grid(f"FreeEnergy.{axis}_nodes", nodes, 4)
    name = f"FreeEnergy.{axis}_range"
    if rng is None:
        raise InputError(f"FreeEnergy: with a callable f give {axis}_range=({axis}_min, "
                         f"{axis}_max) (or {axis}_nodes)")
    try:
        lo, hi = (float(x) for x in rng)
    except (TypeError, ValueError):
        raise InputError(f"{name} = {rng!r}: expected (min, max)") from None
    if not (0 < lo < hi < np.inf):
        raise InputError(f"{name} = {rng!r}: need 0 < min < max (finite)")
    k = 0 if axis == "rho" else 1
    try:
        n = v.integer(f"FreeEnergy.resolution[{k}]", tuple(resolution)[k], minimum=4)
    except (TypeError, IndexError):
        raise InputError(f"FreeEnergy.resolution = {resolution!r}: expected (n_rho, n_T)") from None
    v.one_of("FreeEnergy.spacing", spacing, ("linear", "log"))
    return np.geomspace(lo, hi, n) if spacing == "log" else np.linspace(lo, hi, n)


def hermite_table(source, rho_nodes, T_nodes):
    """Node table ``(n_rho, n_T, NTABLE_COLUMNS)``: ``(f, f_rho, f_T, f_rhoT, rho_i, T_j)``."""
    R, TT = np.meshgrid(rho_nodes, T_nodes, indexing="ij")
    p = source.partials(R, TT, keys=NODE_COLUMNS)
    return table_from_nodes(rho_nodes, T_nodes, p)


def table_from_nodes(rho_nodes, T_nodes, values):
    """The node table from the nodes and ``values[key]`` (n_rho, n_T) for ``NODE_COLUMNS``."""
    R, TT = np.meshgrid(np.asarray(rho_nodes, float), np.asarray(T_nodes, float), indexing="ij")
    table = np.empty(R.shape + (NTABLE_COLUMNS,))
    for c, key in enumerate(NODE_COLUMNS):
        table[..., c] = values[key]
    table[..., 4], table[..., 5] = R, TT
    return table


def _basis_np(t, h):
    """Hermite basis, order 0, 1, 2: ``[(v0, v1, d0, d1), ...]`` (derivatives in x units)."""
    return [(2 * t**3 - 3 * t**2 + 1, -2 * t**3 + 3 * t**2, h * (t**3 - 2 * t**2 + t),
             h * (t**3 - t**2)),
            ((6 * t**2 - 6 * t) / h, (6 * t - 6 * t**2) / h, 3 * t**2 - 4 * t + 1,
             3 * t**2 - 2 * t),
            ((12 * t - 6) / h**2, (6 - 12 * t) / h**2, (6 * t - 4) / h, (6 * t - 2) / h)]


def hermite_cell(table, i, j, rho, T):
    """Partials (dict) of the interpolant at points ``(rho, T)`` in given cells ``(i, j)``."""
    x0, x1 = table[i, 0, 4], table[i + 1, 0, 4]
    y0, y1 = table[0, j, 5], table[0, j + 1, 5]
    bx, by = _basis_np((rho - x0) / (x1 - x0), x1 - x0), _basis_np((T - y0) / (y1 - y0), y1 - y0)
    orders = {"f": (0, 0), "f_rho": (1, 0), "f_T": (0, 1), "f_rhorho": (2, 0),
              "f_rhoT": (1, 1), "f_TT": (0, 2)}
    out = {}
    for key, (a, b) in orders.items():
        acc = 0.0
        for p in range(2):
            for q in range(2):
                nd = table[i + p, j + q]
                vx, dx, vy, dy = bx[a][p], bx[a][2 + p], by[b][q], by[b][2 + q]
                acc = acc + (nd[..., 0] * vx * vy + nd[..., 1] * dx * vy + nd[..., 2] * vx * dy
                             + nd[..., 3] * dx * dy)
        out[key] = acc
    return out


def hermite_partials(table, rho, T):
    """Partials of the interpolant at any points (located by ``searchsorted``); NaN outside."""
    rho, T = np.broadcast_arrays(np.asarray(rho, float), np.asarray(T, float))
    rn, tn = table[:, 0, 4], table[0, :, 5]
    inside = (rho >= rn[0]) & (rho <= rn[-1]) & (T >= tn[0]) & (T <= tn[-1])
    i = np.clip(np.searchsorted(rn, rho, side="right") - 1, 0, rn.size - 2)
    j = np.clip(np.searchsorted(tn, T, side="right") - 1, 0, tn.size - 2)
    out = hermite_cell(table, i, j, rho, T)
    return {key: np.where(inside, val, np.nan) for key, val in out.items()}


def interpolant_heat_capacity(table):
    """``(c_min, rho, T)``: the smallest ``c = -T f_TT`` of the interpolant over the corners
    (one-sided, from inside each cell), edge midpoints and centres of all cells."""
    nr, nt = table.shape[:2]
    i, j = np.meshgrid(np.arange(nr - 1), np.arange(nt - 1), indexing="ij")
    best = (np.inf, np.nan, np.nan)
    for u in (0.0, 0.5, 1.0):
        for w in (0.0, 0.5, 1.0):
            rho = table[i, 0, 4] + u * (table[i + 1, 0, 4] - table[i, 0, 4])
            T = table[0, j, 5] + w * (table[0, j + 1, 5] - table[0, j, 5])
            c = -T * hermite_cell(table, i, j, rho, T)["f_TT"]
            k = np.unravel_index(np.argmin(c), c.shape)
            if c[k] < best[0] or not np.isfinite(c[k]):
                best = (float(c[k]), float(rho[k]), float(T[k]))
    return best


def particle_from_partials(p, rho, T, m, corr):
    """Particle ``F, eps, S, P, C, P_rho, P_T`` (kinetic correction ``corr`` in {0, 1})."""
    lnt, lnr = np.log(T), np.log(rho)
    return {"F": m * p["f"] - 1.5 * corr * T + corr * T * (1.5 * lnt - lnr),
            "eps": m * (p["f"] - T * p["f_T"]) - 1.5 * corr * T,
            "S": -m * p["f_T"] - corr * (1.5 * lnt - lnr),
            "P": rho ** 2 * p["f_rho"] - corr * rho * T / m,
            "C": -m * T * p["f_TT"] - 1.5 * corr,
            "P_rho": 2 * rho * p["f_rho"] + rho ** 2 * p["f_rhorho"] - corr * T / m,
            "P_T": rho ** 2 * p["f_rhoT"] - corr * rho / m}


def invert_temperature(table, rho, target, m, corr, quantity="eps", iterations=100):
    """``T`` with particle ``eps`` (or ``S``) equal to ``target`` at ``rho``: vectorised
    bisection over the table's whole T range (the NumPy reference); NaN outside."""
    rho, target, m = np.broadcast_arrays(np.asarray(rho, float), np.asarray(target, float),
                                         np.asarray(m, float))
    lo = np.full(rho.shape, table[0, 0, 5])
    hi = np.full(rho.shape, table[0, -1, 5])

    def q(T):
        return particle_from_partials(hermite_partials(table, rho, T), rho, T, m, corr)[quantity]

    ok = (q(lo) <= target) & (target <= q(hi))
    for _ in range(iterations):
        mid = 0.5 * (lo + hi)
        below = q(mid) <= target
        lo, hi = np.where(below, mid, lo), np.where(below, hi, mid)
    return np.where(ok, 0.5 * (lo + hi), np.nan)
