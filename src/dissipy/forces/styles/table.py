"""Tabulated pair potential (arrays, or a LAMMPS ``pair_style table`` file).

Each type pair gives either arrays ``r``, ``U`` (and optionally ``F = -dU/dr``), or ``file`` and
``keyword`` naming a section of a LAMMPS table file (see :func:`read_lammps_table`). The data are
resampled on a uniform grid ``r_k = r_min + k dr`` (``k = 0 .. n-1``) and stored as ``(U_k, F_k)``
in a tables array shared by all pairs of the force, shape ``(ntables, npoints, 2)``.

Resampling: if ``F`` is given, the input is interpolated with the cubic Hermite spline through
``(r, U, -F)``; if not, with :class:`scipy.interpolate.CubicSpline` of ``U`` (not-a-knot ends),
whose derivative gives ``F``. When the input grid is already uniform (and ``npoints`` is not set)
it is used as it is, so given ``(U, F)`` are stored unchanged.

Evaluation (the kernel): on the cell ``[r_k, r_k+1]``, ``U`` is the cubic Hermite interpolant of
the node values ``U_k`` with node slopes ``dU/dr = -F_k``; the kernel returns this ``U``, the exact
``F = -dU/dr`` of the interpolant (continuous, equal to ``F_k`` at the nodes) and its exact
second derivative (piecewise linear, discontinuous at nodes). So ``F = -dU/dr`` holds exactly for
what is integrated, and the energy is conserved to integrator accuracy.

Below ``r_min`` (the first tabulated distance) ``U`` is extrapolated linearly with the force at
``r_min``: ``U(r) = U(r_min) + F(r_min) (r_min - r)``, ``F(r) = F(r_min)``, ``d2U/dr2 = 0``. This
is finite and continuous but only as repulsive as the force at ``r_min``: tabulate down to
distances that pairs do not reach.

Cut-off: ``r_cut`` defaults to the last tabulated distance and may be set smaller, never larger.
The tabulated energy is used as given (no shift): tabulate ``U`` vanishing at ``r_cut`` if the
energy should be continuous there.

Parameter row (``NPARAM = 8``): ``[r_cut, table index, r_min, dr, npoints, 0, 0, 0]``.
"""

import math
import os
import warnings

import numba as nb
import numpy as np

from ... import validation as v
from ...errors import InputError
from ..declare import Param, indices
from ..pair import PairForce
from ..parameters import TypePairParameters

MIN_POINTS = 4
MAX_AUTO_POINTS = 20000

#: the kernel row (all derived from the parameters, ``r_cut`` included when not given)
COLUMNS = ("r_cut", "table", "r_min", "dr", "n_grid")
TAB, RMIN, DR, NPTS = indices(COLUMNS, "table", "r_min", "dr", "n_grid")


@nb.njit(cache=True, inline="always")
def evaluate(r, prm, tables):
    """``(U, F, d2U/dr2)`` at ``r < r_c``; ``prm = [r_c, table, r_min, dr, npoints]``."""
    it = int(prm[TAB])
    rmin = prm[RMIN]
    dr = prm[DR]
    n = int(prm[NPTS])
    if r < rmin:
        u0 = tables[it, 0, 0]
        f0 = tables[it, 0, 1]
        return u0 + f0 * (rmin - r), f0, 0.0
    s = (r - rmin) / dr
    i = int(s)
    if i > n - 2:
        i = n - 2
    t = s - i
    u0 = tables[it, i, 0]
    u1 = tables[it, i + 1, 0]
    m0 = -tables[it, i, 1] * dr          # dU/dt at the nodes, t = (r - r_i)/dr
    m1 = -tables[it, i + 1, 1] * dr
    t2 = t * t
    t3 = t2 * t
    u = ((2.0 * t3 - 3.0 * t2 + 1.0) * u0 + (t3 - 2.0 * t2 + t) * m0
         + (3.0 * t2 - 2.0 * t3) * u1 + (t3 - t2) * m1)
    du = (6.0 * (t2 - t) * (u0 - u1) + (3.0 * t2 - 4.0 * t + 1.0) * m0 + (3.0 * t2 - 2.0 * t) * m1)
    d2u = (6.0 * (2.0 * t - 1.0) * (u0 - u1) + (6.0 * t - 4.0) * m0 + (6.0 * t - 2.0) * m1)
    return u, -du / dr, d2u / (dr * dr)


# --------------------------------------------------------------------------- LAMMPS file reader
def _strip(line: str) -> str:
    return line.split("#", 1)[0].strip()


def read_lammps_table(path, keyword: str):
    """Read section ``keyword`` of a LAMMPS ``pair_style table`` file; return ``(r, U, F)``.

    Format: ``#`` starts a comment; a section is a line with the keyword (first word), a
    parameter line ``N n [R rlo rhi | RSQ rlo rhi] [FPRIME fplo fphi]``, then ``n`` rows
    ``index r U F`` (blank lines ignored). As in LAMMPS, with ``R`` (``RSQ``) the distances are
    recomputed uniformly in ``r`` (``r^2``) from ``rlo`` to ``rhi`` and those in the file are
    ignored (a warning is issued if they differ). ``BITMAP`` tables are not supported.
    Errors raise :class:`~dissipy.errors.InputError` naming the file, the line and the problem.
    """
    path = os.fspath(path)
    try:
        with open(path, encoding="utf-8") as fh:
            lines = fh.read().splitlines()
    except OSError as exc:
        raise InputError(f"table file {path!r}: cannot be read ({exc.strerror or exc})") from None
    keyword = str(keyword)

    content = [(i + 1, _strip(s)) for i, s in enumerate(lines)]
    content = [(no, s) for no, s in content if s]
    start = None
    sections = []
    for j, (no, s) in enumerate(content):
        nxt = content[j + 1][1].split() if j + 1 < len(content) else []
        if nxt and nxt[0] == "N" and len(s.split()) >= 1 and s.split()[0] != "N":
            sections.append(s.split()[0])
            if s.split()[0] == keyword and start is None:
                start = j
    if start is None:
        raise InputError(f"table file {path!r}: keyword {keyword!r} not found; "
                         f"sections in the file: {sections}")

    pno, pline = content[start + 1]
    tok = pline.split()
    where = f"table file {path!r}, line {pno}"
    n = None
    grid = None
    i = 0

    def number(kind, k):
        try:
            return kind(tok[k])
        except (IndexError, ValueError):
            raise InputError(f"{where}: expected a number after {tok[k - 1]!r} in {pline!r}") from None

    while i < len(tok):
        key = tok[i]
        if key == "N":
            n = number(int, i + 1)
            i += 2
        elif key in ("R", "RSQ"):
            grid = (key, number(float, i + 1), number(float, i + 2))
            i += 3
        elif key == "FPRIME":
            number(float, i + 1), number(float, i + 2)
            i += 3
        elif key == "BITMAP":
            raise InputError(f"{where}: BITMAP tables are not supported")
        else:
            raise InputError(f"{where}: unknown keyword {key!r} in parameter line {pline!r}; "
                             "expected N n [R rlo rhi | RSQ rlo rhi] [FPRIME fplo fphi]")
    if n is None or n < 2:
        raise InputError(f"{where}: parameter line {pline!r} must give N n with n >= 2")

    rows = content[start + 2:start + 2 + n]
    data = np.empty((n, 3))
    for k in range(n):
        if k >= len(rows):
            last = rows[-1][0] if rows else pno
            raise InputError(f"table file {path!r}, section {keyword!r}: N = {n} but only {len(rows)} "
                             f"rows follow (file ends at line {last})")
        no, s = rows[k]
        f = s.split()
        if len(f) != 4:
            raise InputError(f"table file {path!r}, line {no}: expected 4 columns 'index r U F', "
                             f"got {len(f)} in {s!r} (section {keyword!r} has N = {n} rows)")
        try:
            idx = int(f[0])
            data[k] = [float(x) for x in f[1:]]
        except ValueError:
            raise InputError(f"table file {path!r}, line {no}: non-numeric entry in {s!r}") from None
        if idx != k + 1:
            raise InputError(f"table file {path!r}, line {no}: row index {idx}, expected {k + 1}")
    r, u, force = data[:, 0].copy(), data[:, 1].copy(), data[:, 2].copy()
    if grid is not None:
        kind, lo, hi = grid
        x = np.linspace(0.0, 1.0, n)
        rg = lo + (hi - lo) * x if kind == "R" else np.sqrt(lo * lo + (hi * hi - lo * lo) * x)
        if not np.allclose(rg, r, rtol=1e-6, atol=0.0):
            warnings.warn(f"table file {path!r}, section {keyword!r}: r values in the file differ from "
                          f"those implied by {kind} {lo} {hi}; using the latter (as LAMMPS does)",
                          stacklevel=2)
        r = rg
    return r, u, force


# --------------------------------------------------------------------------- validation
def _array(name, value):
    """A 1-D finite float array (stored as a tuple of floats, plain data), or ``None``."""
    if value is None:
        return None
    try:
        a = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise InputError(f"{name} = {value!r}: expected a 1-D array of real numbers") from None
    if a.ndim != 1:
        raise InputError(f"{name}: expected a 1-D array, got shape {a.shape}")
    if a.size < MIN_POINTS:
        raise InputError(f"{name}: {a.size} point(s), too few; need at least {MIN_POINTS}")
    bad = np.flatnonzero(~np.isfinite(a))
    if bad.size:
        raise InputError(f"{name}[{bad[0]}] = {float(a[bad[0]])!r}: expected finite real numbers "
                         f"({bad.size} non-finite value(s))")
    return tuple(float(x) for x in a)


def _text(name, value):
    if value is None:
        return ""
    if isinstance(value, os.PathLike):
        value = os.fspath(value)
    if not isinstance(value, str):
        raise InputError(f"{name} = {value!r}: expected a string")
    return value


def _auto_positive(name, value):
    if value is None:
        return -1.0
    return v.positive_real(name, value)


def _npoints(name, value):
    if value is None:
        return 0
    n = v.integer(name, value, minimum=0)
    if 0 < n < MIN_POINTS:
        raise InputError(f"{name} = {value!r}: must be >= {MIN_POINTS} (or 0 for automatic)")
    return n


PARAMS = (
    Param("r", _array, "length[]", (), type_doc="list of numbers, increasing", default_doc="—",
          doc="Distances"),
    Param("U", _array, "energy[]", (), type_doc="list of numbers", default_doc="—",
          doc="Energies"),
    Param("F", _array, "force[]", (), type_doc="list of numbers",
          default_doc="`-dU/dr` of a spline of `U`", doc="Forces"),
    Param("file", _text, "path", "", type_doc="string (path)", default_doc="—",
          doc="LAMMPS `pair_style table` file (numbers in the input's units)"),
    Param("keyword", _text, "str", "", type_doc="string", default_doc="—", doc="Section of `file`"),
    Param("r_cut", _auto_positive, "length", -1.0, type_doc="number > 0",
          default_doc="last tabulated `r`", doc="Cut-off"),
    Param("npoints", _npoints, "int", 0, type_doc="integer ≥ 0", default_doc="0 (automatic)",
          doc="Points of the uniform grid"),
)


def _unset_to_none(values: dict) -> dict:
    """Omitted arrays come as the default ``()``; map them to ``None``."""
    return {k: (None if isinstance(x, tuple) and not x else x) for k, x in values.items()}


def load_table(values: dict, where: str):
    """Validated ``(r, U, F or None)`` of one pair's parameters (arrays or file)."""
    values = _unset_to_none(values)
    has_arrays = values["r"] is not None or values["U"] is not None or values["F"] is not None
    has_file = bool(values["file"]) or bool(values["keyword"])
    if has_arrays and has_file:
        raise InputError(f"{where}: give either arrays r, U [, F] or file and keyword, not both")
    if has_file:
        if not values["file"] or not values["keyword"]:
            missing = "file" if not values["file"] else "keyword"
            raise InputError(f"{where}: {missing!r} is required with a table file")
        try:
            r, u, f = read_lammps_table(values["file"], values["keyword"])
        except InputError as exc:
            raise InputError(f"{where}: {exc}") from None
        src = f"{where} (from {values['file']!r}, section {values['keyword']!r})"
        for nm, a in (("r", r), ("U", u), ("F", f)):
            bad = np.flatnonzero(~np.isfinite(a))
            if bad.size:
                raise InputError(f"{src}: {nm}[{bad[0]}] = {float(a[bad[0]])!r}: expected finite values")
    else:
        if values["r"] is None or values["U"] is None:
            missing = "r" if values["r"] is None else "U"
            raise InputError(f"{where}: missing {missing!r}: give arrays r and U (and optionally F), "
                             "or file and keyword")
        src = where
        r = np.array(values["r"])
        u = np.array(values["U"])
        f = None if values["F"] is None else np.array(values["F"])
        for nm, a in (("U", u), ("F", f)):
            if a is not None and a.shape != r.shape:
                raise InputError(f"{where}.{nm}: has {a.size} values but r has {r.size}")
    if r.size < MIN_POINTS:
        raise InputError(f"{src}.r: {r.size} point(s), too few; need at least {MIN_POINTS}")
    dr = np.diff(r)
    bad = np.flatnonzero(dr <= 0.0)
    if bad.size:
        k = bad[0]
        raise InputError(f"{src}.r: must be strictly increasing, but r[{k}] = {float(r[k])!r} and "
                         f"r[{k + 1}] = {float(r[k + 1])!r}")
    if r[0] < 0.0:
        raise InputError(f"{src}.r[0] = {float(r[0])!r}: distances must be >= 0")
    rc = values["r_cut"]
    if rc > 0.0:
        if rc > r[-1] * (1.0 + 1e-12):
            raise InputError(f"{where}.r_cut = {rc!r}: beyond the table, whose last r is {float(r[-1])!r}",
                             param="r_cut")
        if rc <= r[0]:
            raise InputError(f"{where}.r_cut = {rc!r}: must be > the first tabulated r = {float(r[0])!r}",
                             param="r_cut")
    return r, u, f


def resample(r, u, f, npoints: int = 0):
    """``(r_min, dr, table)`` with ``table[:, 0] = U``, ``table[:, 1] = F`` on a uniform grid."""
    # lazy: scipy takes ~0.3 s to import; only this function needs it
    from scipy.interpolate import CubicHermiteSpline, CubicSpline

    span = r[-1] - r[0]
    d = np.diff(r)
    uniform = np.all(np.abs(d - span / (r.size - 1)) <= 1e-9 * span / (r.size - 1))
    if npoints == 0:
        if uniform:
            npoints = r.size
        else:
            npoints = int(min(max(math.ceil(span / d.min()) + 1, r.size), MAX_AUTO_POINTS))
    dr = span / (npoints - 1)
    out = np.empty((npoints, 2))
    if uniform and npoints == r.size and f is not None:
        out[:, 0], out[:, 1] = u, f
        return float(r[0]), dr, out
    spline = CubicSpline(r, u) if f is None else CubicHermiteSpline(r, u, -f)
    grid = r[0] + dr * np.arange(npoints)
    grid[-1] = r[-1]
    out[:, 0] = spline(grid)
    out[:, 1] = -spline(grid, 1)
    return float(r[0]), dr, out


class _TableParameters(TypePairParameters):
    """Per-field checks, then the cross-field ones (source, lengths, monotonic r, file contents)."""

    def _validate(self, where, values, pair=None):
        out = super()._validate(where, values, pair)
        try:
            load_table(out, where)
        except InputError as exc:
            exc.pair = getattr(exc, "pair", None) or pair
            raise
        return out


class TabulatedPair(PairForce):
    """Tabulated pair potential, cubic Hermite interpolation (``F = -dU/dr`` exactly).

    Per-pair parameters: either ``r`` [length], ``U`` [energy] and optionally ``F``
    [energy/length] (1-D arrays, ``r`` strictly increasing, at least 4 points; without ``F`` the
    force is ``-dU/dr`` of a cubic spline of ``U``), or ``file`` and ``keyword`` (a LAMMPS
    ``pair_style table`` file and section); ``r_cut`` [length] (default: the last tabulated
    ``r``; may not exceed it); ``npoints`` (size of the uniform grid; default 0: the input grid
    if uniform, else a spacing equal to the smallest input spacing, at most 20000 points).
    Below the first tabulated ``r`` the energy is extrapolated linearly with the force there;
    see the module docstring. :meth:`tables` is valid after :meth:`compile`.
    """

    name = "table"
    summary = "tabulated"
    PARAMS = PARAMS
    COLUMNS = COLUMNS

    def __init__(self, types=None):
        super().__init__(types)
        self.params = _TableParameters(self.PARAMS, type(self).__name__)
        self._tables = None
        self._pending = None

    def derive(self, values, where):
        r, u, f = load_table(values, where)
        values = _unset_to_none(values)
        key = (values["r"], values["U"], values["F"], values["file"], values["keyword"],
               values["npoints"])
        if self._pending is None:
            self._pending = {}
        if key not in self._pending:
            self._pending[key] = (len(self._pending),) + resample(r, u, f, values["npoints"])
        index, rmin, dr, table = self._pending[key]
        return {"r_cut": values["r_cut"] if values["r_cut"] > 0.0 else r[-1], "table": index,
                "r_min": rmin, "dr": dr, "n_grid": table.shape[0]}

    def compile(self, type_names):
        """Dense parameter array; also builds the shared tables returned by :meth:`tables`."""
        self._pending = {}
        try:
            prm = super().compile(type_names)
            entries = sorted(self._pending.values(), key=lambda e: e[0])
        finally:
            self._pending = None
        npts = max(e[3].shape[0] for e in entries)
        tabs = np.zeros((len(entries), npts, 2))
        for index, _, _, table in entries:
            tabs[index, :table.shape[0]] = table
        self._tables = tabs
        return prm

    def tables(self):
        """Shared ``(ntables, npoints, 2)`` array of ``(U, F)``; shorter tables are zero-padded."""
        if self._tables is None:
            raise RuntimeError("TabulatedPair.tables() called before compile(type_names)")
        return self._tables


STYLE = TabulatedPair
