r"""Multiscale coarse-graining (MS-CG) force matching of a pair force.

Given ``F`` frames of coarse-grained (CG) site positions ``q_I`` (e.g. molecule centres of mass)
and the total force ``F_I`` on every site (e.g. the sum of the atomistic forces on the atoms of
molecule ``I``), :func:`force_match` finds the central, pair-additive force

.. math::

    \mathbf F_I^{\rm fit} = \sum_{J \ne I,\ r_{IJ} < r_{\max}} f(r_{IJ})\, \mathbf e_{IJ},
    \qquad \mathbf r_{IJ} = \mathbf q_I - \mathbf q_J \ (\text{minimum image}),\quad
    \mathbf e_{IJ} = \mathbf r_{IJ} / r_{IJ},

that minimises the force residual over all frames and sites

.. math::

    \chi^2[f] = \sum_{\rm frames} \sum_I \left| \mathbf F_I - \mathbf F_I^{\rm fit} \right|^2 .

``f > 0`` is repulsive (the force on ``I`` points away from ``J``), as in every dissipy pair
style. When the reference forces are many-body, the minimiser is the projection of the
many-body mean force onto the space of pair-additive forces (Noid et al. 2008); when they are
exactly pair-additive with a force in the basis space, it is that force.

Basis
-----
``f(r) = sum_k c_k phi_k(r)`` on ``[r_lo, r_max]``: with ``basis="bspline"`` (default) the
``phi_k`` are cubic B-splines on uniform knots (``n_basis - 2`` intervals, the end knots
repeated four times, so ``f`` is twice continuously differentiable); with ``basis="linear"``
hat functions on ``n_basis + 1`` uniform nodes (``f`` piecewise linear, ``c_k`` = the force at
the nodes). ``r_lo`` is ``r_min`` if given, else the smallest sampled pair distance minus 1 % of
``r_max - r_smin`` (not below 0). Since the fit is linear in ``c``, the problem is the linear
least-squares problem ``min |A c - b|^2`` with one row of ``A`` per force component
``(frame, I, x/y/z)``: ``A_{(I,a),k} = sum_J phi_k(r_IJ) e_IJ,a``, ``b_{(I,a)} = F_I,a``.

Constraint at the cut-off
-------------------------
At ``r_max`` only the last basis function is non-zero (it equals 1 there, for both bases). It
is left out, so ``f(r_max) = 0`` exactly and the force is continuous at the cut-off; the
potential is fixed by ``U(r_max) = 0``. ``n_basis`` counts the free functions.

Accumulation and solution
-------------------------
The normal equations ``A^T A c = A^T b`` are accumulated frame by frame (pairs from
:class:`scipy.spatial.cKDTree`, periodic axes through ``boxsize``), so the memory is
``O(n_basis^2)`` per block, not ``O(F M)``. They are solved, after a symmetric Jacobi scaling
by ``diag(A^T A)^{-1/2}``, with :func:`numpy.linalg.lstsq` (a basis function that no pair
samples gets a zero coefficient). ``regularization = lambda > 0`` adds Tikhonov (ridge) damping:
``(A^T A + lambda <diag A^T A> I) c = A^T b``, with ``<.>`` the mean of the diagonal.
The residual ``chi^2 = b^T b - 2 c^T A^T b + c^T A^T A c`` is evaluated from the accumulated
sums (no second pass over the data).

Uncertainty
-----------
The frames are cut into ``n_blocks`` consecutive blocks (sizes differing by at most one);
each block is fitted alone, and the standard error of the fitted force at ``r`` is
``std_b(f_b(r), ddof=1) / sqrt(n_blocks)`` (and likewise for the potential). This assumes the
blocks are statistically independent, i.e. longer than the correlation time of the trajectory;
with ``n_blocks`` blocks the error estimate itself is uncertain by about
``1 / sqrt(2 (n_blocks - 1))``. It measures the statistical error only, not the basis
(truncation) error, and is large where few pairs are sampled (see ``ForceMatch.histogram``).

Extrapolation below ``r_lo``
----------------------------
Below ``r_lo`` no pair was sampled (with the default ``r_lo``), so the data say nothing about
the force there. :meth:`ForceMatch.force` continues the force *linearly with its slope at
r_lo*: ``f(r) = f(r_lo) + s (r - r_lo)`` with ``s = f'(r_lo)``; for a repulsive core
(``s < 0``) the force keeps growing as ``r`` decreases. If the fitted slope is positive (the
force would *decrease* towards smaller ``r``, which a poorly sampled edge can produce), ``s = 0``
is used instead (constant force): the extrapolated force never decreases as ``r`` decreases.
The potential is the exact integral of this continuation,
``U(r) = U(r_lo) + f(r_lo) (r_lo - r) - s (r - r_lo)^2 / 2``. Pairs sampled below ``r_lo``
(possible only when ``r_min`` is given above the smallest sampled distance) enter the fit
through the linear continuation of the basis functions with the unclamped slope. Beyond
``r_max``, ``f = U = 0``. :meth:`ForceMatch.table` extends to ``r_lo / 2`` by default so that a
simulation run with the table stays inside tabulated distances.

References
----------
S. Izvekov and G. A. Voth, J. Phys. Chem. B 109, 2469 (2005);
W. G. Noid, J.-W. Chu, G. S. Ayton, V. Krishna, S. Izvekov, G. A. Voth, A. Das and
H. C. Andersen, J. Chem. Phys. 128, 244114 (2008).
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field

import numpy as np
from scipy.interpolate import BSpline
from scipy.spatial import cKDTree

from .. import validation as v
from ..errors import InputError
from ..state.box import Box
from ..forces.styles.table import TabulatedPair

__all__ = ["ForceMatch", "force_match"]

BASES = ("bspline", "linear")
_DEGREE = {"bspline": 3, "linear": 1}
_MIN_BASIS = {"bspline": 4, "linear": 2}
_LO_MARGIN = 0.01        # default r_lo = r_smin - _LO_MARGIN (r_max - r_smin)
_BINS_PER_INTERVAL = 4   # histogram bins per knot interval
_TABLE_MIN_POINTS = 4    # as dissipy.forces.styles.table.MIN_POINTS


# --------------------------------------------------------------------------- validation
def _frames(name: str, value) -> np.ndarray:
    try:
        a = np.array(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise InputError(f"{name}: expected a numeric array of shape (frames, sites, 3), "
                         f"got {type(value).__name__}") from None
    if a.ndim != 3 or a.shape[2] != 3:
        hint = "; for a single frame use array[None]" if a.ndim == 2 and a.shape[-1] == 3 else ""
        raise InputError(f"{name}: expected shape (frames, sites, 3), got {a.shape}{hint}")
    if a.shape[0] < 1:
        raise InputError(f"{name}: shape {a.shape}: need at least 1 frame")
    if a.shape[1] < 2:
        raise InputError(f"{name}: shape {a.shape}: need at least 2 sites per frame")
    bad = np.argwhere(~np.isfinite(a))
    if bad.size:
        f, i, d = (int(x) for x in bad[0])
        raise InputError(f"{name}[{f}, {i}, {d}] = {float(a[f, i, d])!r}: expected finite real "
                         f"numbers ({len(bad)} non-finite value(s))")
    return a


def _validate(positions, forces, box, r_max, r_min, n_basis, basis, regularization, n_blocks):
    pos = _frames("positions", positions)
    frc = _frames("forces", forces)
    if frc.shape != pos.shape:
        raise InputError(f"forces: shape {frc.shape} differs from positions' {pos.shape}; "
                         "expected one force vector per site and frame")
    if not isinstance(box, Box):
        raise InputError(f"box = {box!r}: expected a dissipy Box (e.g. dissipy.Box.cubic(L))")
    r_max = v.positive_real("r_max", r_max)
    if r_max > box.max_cutoff():
        raise InputError(f"r_max = {r_max!r}: must be <= half the shortest periodic box edge "
                         f"({box.max_cutoff()!r}) for the minimum-image convention")
    if r_min is not None:
        r_min = v.nonnegative_real("r_min", r_min)
        if r_min >= r_max:
            raise InputError(f"r_min = {r_min!r}: must be < r_max = {r_max!r} (or None: the "
                             "smallest sampled pair distance)")
    if not isinstance(basis, str):
        raise InputError(f"basis = {basis!r}: must be one of {', '.join(map(repr, BASES))}")
    basis = v.one_of("basis", basis, BASES)
    n_basis = v.integer("n_basis", n_basis, minimum=1)
    if n_basis < _MIN_BASIS[basis]:
        raise InputError(f"n_basis = {n_basis!r}: must be >= {_MIN_BASIS[basis]} with "
                         f"basis = {basis!r}")
    regularization = v.nonnegative_real("regularization", regularization)
    n_blocks = v.integer("n_blocks", n_blocks, minimum=1)
    if n_blocks > pos.shape[0]:
        raise InputError(f"n_blocks = {n_blocks!r}: must be <= the number of frames "
                         f"({pos.shape[0]})")
    return pos, frc, r_max, r_min, n_basis, basis, regularization, n_blocks


# --------------------------------------------------------------------------- geometry
class _Geometry:
    """Wrapping and pair search in an orthorhombic box (periodic axes only)."""
    def __init__(self, box: Box):
        self.lo = box.lo_array
        self.L = box.L
        self.per = box.periodic_array
        self.boxsize = np.where(self.per, self.L, 0.0) if self.per.any() else None

    def wrap(self, x):
        """Positions relative to the lower corner, periodic axes wrapped into ``[0, L)``."""
        y = x - self.lo
        if self.per.any():
            p, L = self.per, self.L[self.per]
            w = np.mod(y[:, p], L)
            y[:, p] = np.where(w >= L, w - L, w)   # mod may round up to L
        return y

    def tree(self, y):
        return cKDTree(y, boxsize=self.boxsize)

    def nearest(self, y, r_max):
        """Smallest pair distance in the frame (``inf`` if none is below ``r_max``)."""
        d, _ = self.tree(y).query(y, k=2, distance_upper_bound=r_max)
        return float(d[:, 1].min())

    def pairs(self, y, r_max):
        """``(i, j, r, e)`` of all pairs with ``r < r_max``; ``e = (q_i - q_j) / r``."""
        p = self.tree(y).query_pairs(r_max, output_type="ndarray")
        i, j = p[:, 0], p[:, 1]
        d = y[i] - y[j]
        if self.per.any():
            L = self.L[self.per]
            d[:, self.per] -= L * np.rint(d[:, self.per] / L)
        r = np.sqrt(np.einsum("pa,pa->p", d, d))
        keep = r < r_max
        i, j, r, d = i[keep], j[keep], r[keep], d[keep]
        return i, j, r, d / np.where(r > 0.0, r, 1.0)[:, None]


# --------------------------------------------------------------------------- basis
def _knots(basis: str, n_basis: int, r_lo: float, r_max: float) -> np.ndarray:
    """Clamped uniform knot vector with ``n_basis + 1`` functions (the last is dropped)."""
    k = _DEGREE[basis]
    n_int = n_basis + 1 - k
    inner = np.linspace(r_lo, r_max, n_int + 1)
    return np.concatenate([np.full(k, r_lo), inner, np.full(k, r_max)])


def _solve(ata, atb, lam):
    """Jacobi-scaled ``lstsq`` solution of ``(A^T A + lam <diag> I) c = A^T b``."""
    n = atb.size
    m = ata.copy()
    if lam > 0.0:
        m[np.diag_indices(n)] += lam * np.trace(ata) / n
    dg = np.diag(m)
    s = np.where(dg > 0.0, 1.0 / np.sqrt(np.where(dg > 0.0, dg, 1.0)), 1.0)
    y = np.linalg.lstsq(m * s[:, None] * s[None, :], atb * s, rcond=None)[0]
    return y * s


# --------------------------------------------------------------------------- result
@dataclass(eq=False)
class ForceMatch:
    r"""Result of :func:`force_match`: a fitted pair force ``f(r)`` and its potential.

    Attributes
    ----------
    r_lo, r_max : float
        Basis range [length]; ``f(r_max) = 0`` exactly.
    coefficients : ndarray, shape (n_basis,)
        Coefficients of the free basis functions [force] (B-spline coefficients, or the force
        at the nodes ``r_lo + k h`` for ``basis="linear"``); the omitted last one is 0.
    knots : ndarray
        Full clamped knot vector of the :class:`scipy.interpolate.BSpline` (``degree + 1``
        repeated end knots).
    degree : int
        3 (``"bspline"``) or 1 (``"linear"``).
    basis : str
    block_coefficients : ndarray, shape (n_blocks, n_basis)
        Coefficients fitted to each block of consecutive frames.
    residual : float
        Relative residual ``sum |F_I - F_I^fit|^2 / sum |F_I|^2`` over all frames and sites
        (0: the data are reproduced exactly; NaN if all forces are zero).
    residual_per_site : float
        RMS force residual ``sqrt(sum |F_I - F_I^fit|^2 / (n_frames n_sites))`` [force].
    n_frames, n_sites, n_pairs : int
        Frames, sites per frame, and pairs with ``r < r_max`` summed over frames.
    n_pairs_below : int
        Of those, pairs with ``r < r_lo`` (only possible when ``r_min`` was given).
    r_sampled_min : float
        Smallest sampled pair distance [length].
    histogram : ndarray of int
        Pair-distance counts (all frames) on ``histogram_edges`` (uniform bins on
        ``[r_lo, r_max]``, four per knot interval): where the fit is determined by data.
    histogram_edges : ndarray
        Bin edges [length].
    regularization : float
        Tikhonov factor ``lambda`` used.
    extrapolation_slope : float
        Slope ``s`` [force/length] of the linear continuation below ``r_lo``:
        ``min(f'(r_lo), 0)``.

    Notes
    -----
    ``force``, ``potential``, ``force_error`` and ``potential_error`` take any array of
    distances and return an array of the same shape. Below ``r_lo`` the force is continued
    linearly with ``extrapolation_slope`` (see the module docstring), beyond ``r_max`` it is 0.
    """

    r_lo: float
    r_max: float
    coefficients: np.ndarray = field(repr=False)
    knots: np.ndarray = field(repr=False)
    degree: int
    basis: str
    block_coefficients: np.ndarray = field(repr=False)
    residual: float
    residual_per_site: float
    n_frames: int
    n_sites: int
    n_pairs: int
    n_pairs_below: int
    r_sampled_min: float
    histogram: np.ndarray = field(repr=False)
    histogram_edges: np.ndarray = field(repr=False)
    regularization: float = 0.0
    extrapolation_slope: float = field(init=False)
    _main: tuple = field(init=False, repr=False, compare=False)
    _blocks: tuple = field(init=False, repr=False, compare=False)

    def __post_init__(self):
        self.coefficients = np.asarray(self.coefficients, dtype=np.float64)
        self.block_coefficients = np.asarray(self.block_coefficients, dtype=np.float64)
        self._main = self._prepare(self.coefficients[:, None])
        self._blocks = self._prepare(self.block_coefficients.T)
        self.extrapolation_slope = float(self._main[3][0])

    # -------------------------------------------------------------- evaluation machinery
    def _prepare(self, c):
        """Spline, antiderivative and continuation data for coefficient columns ``c``."""
        full = np.vstack([c, np.zeros((1, c.shape[1]))])      # f(r_max) = 0
        spl = BSpline(self.knots, full, self.degree, extrapolate=False)
        anti = spl.antiderivative()
        f0 = spl(self.r_lo)
        s0 = np.minimum(spl.derivative()(self.r_lo), 0.0)
        top = anti(self.r_max)
        u0 = top - anti(self.r_lo)
        return spl, anti, f0, s0, top, u0

    def _evaluate(self, prepared, r):
        spl, anti, f0, s0, top, u0 = prepared
        try:
            r = np.asarray(r, dtype=np.float64)
        except (TypeError, ValueError):
            raise InputError(f"r = {r!r}: expected real distances") from None
        x = r.ravel()
        m = f0.size
        f = np.zeros((x.size, m))
        u = np.zeros((x.size, m))
        inside = (x >= self.r_lo) & (x < self.r_max)
        if inside.any():
            f[inside] = spl(x[inside])
            u[inside] = top - anti(x[inside])
        below = x < self.r_lo
        if below.any():
            dx = (x[below] - self.r_lo)[:, None]
            f[below] = f0 + s0 * dx
            u[below] = u0 - f0 * dx - 0.5 * s0 * dx * dx
        nan = np.isnan(x)
        f[nan] = np.nan
        u[nan] = np.nan
        return f.reshape(r.shape + (m,)), u.reshape(r.shape + (m,))

    def _block_error(self, which, r):
        values = self._evaluate(self._blocks, r)[which]
        n = values.shape[-1]
        if n < 2:
            return np.full(values.shape[:-1], np.nan)[()]
        return (values.std(axis=-1, ddof=1) / math.sqrt(n))[()]

    # -------------------------------------------------------------------- public methods
    @property
    def n_basis(self) -> int:
        """Number of free basis functions."""
        return int(self.coefficients.size)

    @property
    def n_blocks(self) -> int:
        """Number of blocks of the error estimate."""
        return int(self.block_coefficients.shape[0])

    def force(self, r):
        """Fitted pair force ``f(r)`` [force] (``> 0`` repulsive); vectorised.

        ``r_lo <= r < r_max``: the spline; ``r < r_lo``: ``f(r_lo) + s (r - r_lo)`` with
        ``s = extrapolation_slope = min(f'(r_lo), 0)``; ``r >= r_max``: 0.
        """
        return self._evaluate(self._main, r)[0][..., 0][()]

    def potential(self, r):
        """Pair potential ``U(r) = integral_r^r_max f(s) ds`` [energy]; ``U(r_max) = 0``.

        Exact integral of the spline (``BSpline.antiderivative``), and of the linear
        continuation below ``r_lo``: ``U(r) = U(r_lo) + f(r_lo)(r_lo - r) - s (r - r_lo)^2/2``;
        0 beyond ``r_max``. So ``f = -dU/dr`` everywhere.
        """
        return self._evaluate(self._main, r)[1][..., 0][()]

    def force_error(self, r):
        """Block standard error of ``f(r)`` [force]: ``std(f_b(r), ddof=1) / sqrt(n_blocks)``.

        ``f_b`` is the force fitted to block ``b`` of consecutive frames; NaN with one block.
        Statistical error only (not the basis error); see the module docstring.
        """
        return self._block_error(0, r)

    def potential_error(self, r):
        """Block standard error of ``U(r)`` [energy], as :meth:`force_error`."""
        return self._block_error(1, r)

    def table(self, npoints: int = 500, r_start=None):
        """``(r, U, F)`` on ``npoints`` uniform distances from ``r_start`` to ``r_max``.

        Parameters
        ----------
        npoints : int
            Number of rows (>= 4).
        r_start : float, optional
            First distance [length], ``0 < r_start < r_max``; default
            ``max(r_lo / 2, 1e-3 r_max)``, below the sampled distances so that a simulation
            using the table stays on tabulated (extrapolated) values.

        Returns
        -------
        r, U, F : ndarray
            Distances [length], potential [energy] (0 at ``r_max``), force ``F = -dU/dr``
            [force] (0 at ``r_max``).
        """
        npoints = v.integer("npoints", npoints, minimum=_TABLE_MIN_POINTS)
        if r_start is None:
            r_start = max(0.5 * self.r_lo, 1e-3 * self.r_max)
        r_start = v.positive_real("r_start", r_start)
        if r_start >= self.r_max:
            raise InputError(f"r_start = {r_start!r}: must be < r_max = {self.r_max!r}")
        r = np.linspace(r_start, self.r_max, npoints)
        f, u = self._evaluate(self._main, r)
        return r, u[:, 0], f[:, 0]

    def write_lammps_table(self, path, keyword: str = "CG", npoints: int = 500, r_start=None):
        """Write :meth:`table` as a LAMMPS ``pair_style table`` file section.

        The file holds comment lines, the ``keyword`` line, ``N npoints R r_start r_max`` and
        ``npoints`` rows ``index r U F`` (uniform in ``r``). Use it in LAMMPS with e.g.
        ``pair_style table linear 500`` and ``pair_coeff 1 1 path keyword r_max``, or in
        dissipy with ``TabulatedPair`` (``file=path, keyword=keyword``); it is read back by
        :func:`dissipy.forces.styles.table.read_lammps_table`.

        Parameters
        ----------
        path : str or path-like
            File to (over)write.
        keyword : str
            Section name: one word, no ``#``.
        npoints, r_start
            As in :meth:`table`.

        Returns
        -------
        str
            The path written.
        """
        path_s = os.fspath(path) if isinstance(path, (str, os.PathLike)) else None
        if path_s is None or not path_s:
            raise InputError(f"path = {path!r}: expected a file name")
        if (not isinstance(keyword, str) or not keyword or len(keyword.split()) != 1
                or keyword != keyword.strip() or "#" in keyword or keyword == "N"):
            raise InputError(f"keyword = {keyword!r}: expected one word without '#' or spaces "
                             "(and not 'N')")
        r, u, f = self.table(npoints, r_start)
        lines = [
            "# dissipy MS-CG force-matching pair table (Izvekov & Voth 2005; Noid et al. 2008)",
            (f"# basis {self.basis} n_basis {self.n_basis}, fit range r_lo {self.r_lo!r} "
             f"r_max {self.r_max!r}"),
            (f"# frames {self.n_frames}, sites {self.n_sites}, pairs {self.n_pairs}, "
             f"relative residual {self.residual!r}"),
            f"# below r_lo the force is continued linearly with slope {self.extrapolation_slope!r}",
            "# columns: index r U F (F = -dU/dr; U(r_max) = 0)",
            "",
            keyword,
            f"N {r.size} R {float(r[0])!r} {float(r[-1])!r}",
            "",
        ]
        lines += [f"{k + 1} {r[k]:.16e} {u[k]:.16e} {f[k]:.16e}" for k in range(r.size)]
        try:
            with open(path_s, "w", encoding="utf-8") as fh:
                fh.write("\n".join(lines) + "\n")
        except OSError as exc:
            raise InputError(f"path = {path_s!r}: cannot be written ({exc.strerror or exc})") from None
        return path_s

    def pair_force(self, types=("M", "M"), npoints: int = 500, r_start=None):
        """A :class:`dissipy.forces.TabulatedPair` with ``r, U, F`` from :meth:`table`.

        Parameters
        ----------
        types : pair of str
            The type pair to set (other pairs of a multi-type system must be set by the caller).
        npoints, r_start
            As in :meth:`table`; the cut-off is ``r_max``.
        """

        if (not isinstance(types, (tuple, list)) or len(types) != 2
                or not all(isinstance(t, str) and t for t in types)):
            raise InputError(f"types = {types!r}: expected a pair of type names, e.g. ('M', 'M')")
        r, u, f = self.table(npoints, r_start)
        tp = TabulatedPair(types=sorted(set(types)))
        tp.params[(types[0], types[1])] = dict(r=r, U=u, F=f)
        return tp


# --------------------------------------------------------------------------- fitting
def force_match(positions, forces, box, r_max, r_min=None, n_basis: int = 40,
                basis: str = "bspline", regularization: float = 0.0,
                n_blocks: int = 5) -> ForceMatch:
    r"""Fit a pair force ``f(r)`` to site forces by MS-CG force matching.

    Minimises ``sum_frames sum_I |F_I - sum_J f(r_IJ) e_IJ|^2`` over ``f`` in the span of the
    basis (see the module docstring for the basis, the constraint ``f(r_max) = 0``, the error
    estimate and the extrapolation below ``r_lo``).

    Parameters
    ----------
    positions : array_like, shape (F, M, 3)
        Site positions [length] of ``F`` frames of ``M`` sites (the row order may differ
        between frames, as long as ``forces`` follows it). Periodic axes are wrapped.
    forces : array_like, shape (F, M, 3)
        Total force on each site [force] (energy/length).
    box : dissipy.Box
        Periodic axes (minimum image) from ``box.periodic``, edges ``box.lengths``.
    r_max : float
        Cut-off [length], ``<=`` half the shortest periodic edge; ``f(r_max) = 0``.
    r_min : float, optional
        Lower end ``r_lo`` of the basis [length], ``0 <= r_min < r_max``; default: the
        smallest sampled pair distance minus 1 % of ``r_max - r_smin``.
    n_basis : int
        Number of free basis functions (>= 4 for ``"bspline"``, >= 2 for ``"linear"``).
    basis : {"bspline", "linear"}
        Cubic B-splines (``n_basis - 2`` uniform intervals) or hat functions
        (``n_basis`` uniform intervals).
    regularization : float
        Tikhonov factor ``lambda >= 0``: solves ``(A^T A + lambda <diag A^T A> I) c = A^T b``.
    n_blocks : int
        Blocks of consecutive frames for the standard error, ``1 <= n_blocks <= F``
        (1: no error estimate, ``force_error`` is NaN).

    Returns
    -------
    ForceMatch

    Raises
    ------
    dissipy.errors.InputError
        Invalid arguments (message names the argument, the value and what is valid), two
        sites at the same position, or no pair closer than ``r_max``.

    References
    ----------
    S. Izvekov and G. A. Voth, J. Phys. Chem. B 109, 2469 (2005); W. G. Noid et al.,
    J. Chem. Phys. 128, 244114 (2008).

    Examples
    --------
    >>> fm = force_match(pos, frc, dp.Box.cubic(8.0), r_max=1.2)      # doctest: +SKIP
    >>> r, U, F = fm.table()                                           # doctest: +SKIP
    >>> fm.write_lammps_table("cg.table", keyword="CG")                # doctest: +SKIP
    """
    pos, frc, r_max, r_min, n_basis, basis, lam, n_blocks = _validate(
        positions, forces, box, r_max, r_min, n_basis, basis, regularization, n_blocks)
    n_frames, n_sites, _ = pos.shape
    geo = _Geometry(box)

    # ---- basis range (a first, cheap pass over nearest neighbours if r_min is not given)
    if r_min is None:
        r_smin = min(geo.nearest(geo.wrap(pos[f]), r_max) for f in range(n_frames))
        if not math.isfinite(r_smin):
            raise InputError(f"positions: no pair of sites is closer than r_max = {r_max!r} in "
                             "any frame; nothing to fit (increase r_max or check the units)")
        r_lo = max(r_smin - _LO_MARGIN * (r_max - r_smin), 0.0)
    else:
        r_lo = r_min
    degree = _DEGREE[basis]
    knots = _knots(basis, n_basis, r_lo, r_max)
    n_full = n_basis + 1
    # linear continuation of the basis below r_lo: phi(r) = phi(r_lo) + phi'(r_lo) (r - r_lo)
    ident = BSpline(knots, np.eye(n_full), degree, extrapolate=False)
    phi_lo = ident(r_lo)[:n_basis]
    dphi_lo = ident.derivative()(r_lo)[:n_basis]
    n_bins = _BINS_PER_INTERVAL * (n_full - degree)
    edges = np.linspace(r_lo, r_max, n_bins + 1)

    # ---- accumulate the normal equations per block
    blocks = np.array_split(np.arange(n_frames), n_blocks)
    ata = np.zeros((n_blocks, n_basis, n_basis))
    atb = np.zeros((n_blocks, n_basis))
    btb = np.zeros(n_blocks)
    hist = np.zeros(n_bins, dtype=np.int64)
    n_pairs = 0
    n_below = 0
    r_sampled_min = math.inf
    size = 3 * n_sites * n_basis
    for b, frames in enumerate(blocks):
        for f in frames:
            y = geo.wrap(pos[f])
            i, j, r, e = geo.pairs(y, r_max)
            if r.size and r.min() <= 1e-12 * r_max:
                k = int(np.argmin(r))
                raise InputError(f"positions[{f}]: sites {int(i[k])} and {int(j[k])} are at the "
                                 f"same position (distance {float(r[k])!r}); the pair direction "
                                 "is undefined")
            b_vec = frc[f].reshape(-1)
            btb[b] += b_vec @ b_vec
            if not r.size:
                continue
            n_pairs += r.size
            r_sampled_min = min(r_sampled_min, float(r.min()))
            hist += np.histogram(r, edges)[0]
            inside = np.flatnonzero(r >= r_lo)
            below = np.flatnonzero(r < r_lo)
            n_below += below.size
            # sparse entries (pair, column, value) of the basis at each pair distance
            dm = BSpline.design_matrix(r[inside], knots, degree, extrapolate=False).tocsr()
            rows = np.repeat(inside, np.diff(dm.indptr))
            cols = dm.indices.astype(np.int64)
            vals = dm.data
            keep = cols < n_basis                              # drop the last function
            rows, cols, vals = rows[keep], cols[keep], vals[keep]
            if below.size:
                dense = phi_lo[None, :] + dphi_lo[None, :] * (r[below] - r_lo)[:, None]
                pb, cb = np.nonzero(dense)
                rows = np.concatenate([rows, below[pb]])
                cols = np.concatenate([cols, cb])
                vals = np.concatenate([vals, dense[pb, cb]])
            # A[(I, a), k] = sum_J phi_k(r_IJ) e_IJ,a (flattened row-major, rows I*3 + a)
            w = (vals[:, None] * e[rows]).ravel()
            axis = np.arange(3)
            idx_i = (((3 * i[rows])[:, None] + axis) * n_basis + cols[:, None]).ravel()
            idx_j = (((3 * j[rows])[:, None] + axis) * n_basis + cols[:, None]).ravel()
            a_mat = (np.bincount(idx_i, w, minlength=size)
                     - np.bincount(idx_j, w, minlength=size)).reshape(3 * n_sites, n_basis)
            ata[b] += a_mat.T @ a_mat
            atb[b] += a_mat.T @ b_vec
    if n_pairs == 0:
        raise InputError(f"positions: no pair of sites is closer than r_max = {r_max!r} in any "
                         "frame; nothing to fit (increase r_max or check the units)")

    # ---- solve: all data, and each block
    ata_all, atb_all, btb_all = ata.sum(axis=0), atb.sum(axis=0), float(btb.sum())
    coef = _solve(ata_all, atb_all, lam)
    block_coef = np.array([_solve(ata[b], atb[b], lam) for b in range(n_blocks)])
    chi2 = max(btb_all - 2.0 * coef @ atb_all + coef @ ata_all @ coef, 0.0)
    residual = chi2 / btb_all if btb_all > 0.0 else math.nan
    return ForceMatch(
        r_lo=float(r_lo), r_max=float(r_max), coefficients=coef, knots=knots, degree=degree,
        basis=basis, block_coefficients=block_coef, residual=float(residual),
        residual_per_site=math.sqrt(chi2 / (n_frames * n_sites)), n_frames=int(n_frames),
        n_sites=int(n_sites), n_pairs=int(n_pairs), n_pairs_below=int(n_below),
        r_sampled_min=float(r_sampled_min), histogram=hist, histogram_edges=edges,
        regularization=float(lam))
