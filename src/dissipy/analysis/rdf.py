r"""Radial distribution function :math:`g(r)` in an orthorhombic box.

For particles of type :math:`A` around particles of type :math:`B` (or all particles
around all particles) the histogram estimator is

.. math::

    g_{AB}(r_k) = \frac{H_k}{N_A\,\rho_B\,V_k},
    \qquad V_k = \tfrac{4}{3}\pi\,(r_{k+1}^3 - r_k^3),

where :math:`H_k` is the number of *ordered* pairs :math:`(a, b)`, :math:`a \in A`,
:math:`b \in B`, :math:`a \ne b`, with minimum-image distance in
:math:`[r_k, r_{k+1})` (the last bin also contains :math:`r = r_{\max}`), :math:`N_A` the
number of :math:`A` particles and :math:`\rho_B` the density of partners:

* :math:`A \ne B`: :math:`\rho_B = N_B / V`;
* :math:`A = B` (or no types): :math:`\rho_B = (N_A - 1)/V`, since a particle is not its
  own partner.  With this self-pair handling an ideal gas of any :math:`N` has
  :math:`\mathbb{E}[g] = 1` exactly in a periodic box (with :math:`N_A/V` it would be
  :math:`1 - 1/N_A`).  Each unordered pair is found once and counted twice.

:math:`V = L_x L_y L_z` is the box volume.  Units: ``r`` has the unit of the positions,
``g`` is dimensionless.

Periodicity is per axis.  Along periodic axes the minimum-image convention is used,
which requires :math:`r_{\max} < \min_{\text{periodic } i} L_i / 2` (checked).  Along
non-periodic axes distances are plain differences, **and no edge correction is
applied**: :math:`V_k` is the full ideal-gas shell volume even where part of the shell
lies outside the box, so :math:`g` is biased low near walls.  For an ideal gas between
two walls a distance :math:`L_z` apart (other axes periodic),
:math:`\mathbb{E}[g(r)] = 1 - r/(2L_z)` for :math:`r \le L_z`; with several non-periodic
axes the deficit is :math:`\sum_i r/(2L_i)` to first order in :math:`r/L_i`.

Implementation: positions are wrapped into the box along periodic axes and pairs within
:math:`r_{\max}` are found with :class:`scipy.spatial.cKDTree` ``query_pairs``.  The
tree's documented ``boxsize`` (toroidal) option is used on every axis: the true box
length on periodic axes, and on non-periodic axes a padded length
:math:`B = 2(\text{extent} + r_{\max})` that exceeds the data extent by more than
:math:`r_{\max}`, so no spurious image pair can come within :math:`r_{\max}`.
Distances are then recomputed with the explicit minimum image, which is the value
histogrammed.

References
----------
.. [AT17] M. P. Allen and D. J. Tildesley, *Computer Simulation of Liquids*, 2nd ed.,
   Oxford University Press (2017), Section 8.2.
.. [FS02] D. Frenkel and B. Smit, *Understanding Molecular Simulation*, 2nd ed.,
   Academic Press (2002), Section 4.4.3.
"""

from __future__ import annotations

import numbers

import numpy as np

from ..errors import InputError

__all__ = ["radial_distribution", "RDFAccumulator", "rdf_bin_edges"]


# --------------------------------------------------------------------------- validation
def _check_r_max_n_bins(r_max, n_bins) -> tuple[float, int]:
    if isinstance(r_max, bool) or not isinstance(r_max, numbers.Real) \
            or not np.isfinite(r_max) or r_max <= 0:
        raise InputError(f"r_max must be a positive finite real number, got {r_max!r}")
    if isinstance(n_bins, bool) or not isinstance(n_bins, numbers.Integral) or n_bins < 1:
        raise InputError(f"n_bins must be an integer >= 1, got {n_bins!r}")
    return float(r_max), int(n_bins)


def _check_type_pair(type_pair):
    if type_pair is None:
        return None
    if isinstance(type_pair, (str, bytes)) or not hasattr(type_pair, "__len__") \
            or len(type_pair) != 2:
        raise InputError(f"type_pair must be a pair (A, B) of type labels, got {type_pair!r}")
    return (type_pair[0], type_pair[1])


def _check_geometry(positions, box_lengths, periodic, box_lo):
    pos = np.asarray(positions, dtype=float)
    if pos.ndim != 2 or pos.shape[1] != 3:
        raise InputError(f"positions must have shape (N, 3), got shape {pos.shape}")
    if not np.all(np.isfinite(pos)):
        raise InputError("positions must contain only finite values")
    lengths = np.asarray(box_lengths, dtype=float)
    if lengths.shape != (3,) or not np.all(np.isfinite(lengths)) or np.any(lengths <= 0):
        raise InputError(
            f"box_lengths must be 3 positive finite numbers (Lx, Ly, Lz), got {box_lengths!r}"
        )
    if isinstance(periodic, (str, bytes)) or not hasattr(periodic, "__len__") \
            or len(periodic) != 3 \
            or not all(isinstance(p, (bool, np.bool_)) for p in periodic):
        raise InputError(
            f"periodic must be a tuple of 3 bools, e.g. (True, True, False), got {periodic!r}"
        )
    per = np.array([bool(p) for p in periodic])
    if box_lo is None:
        lo = np.zeros(3)
    else:
        lo = np.asarray(box_lo, dtype=float)
        if lo.shape != (3,) or not np.all(np.isfinite(lo)):
            raise InputError(f"box_lo must be 3 finite numbers (lower box corner), got {box_lo!r}")
    return pos, lengths, per, lo


def _check_r_max_vs_box(r_max, lengths, per):
    if per.any():
        half = float(0.5 * lengths[per].min())
        if not r_max < half:
            raise InputError(
                f"r_max={r_max!r} must be smaller than half the smallest periodic box "
                f"length ({half!r}) for the minimum-image convention; "
                f"use r_max < {half!r}"
            )


def rdf_bin_edges(r_max: float, n_bins: int) -> np.ndarray:
    """Bin edges ``linspace(0, r_max, n_bins + 1)`` used by :func:`radial_distribution`."""
    r_max, n_bins = _check_r_max_n_bins(r_max, n_bins)
    return np.linspace(0.0, r_max, n_bins + 1)


# --------------------------------------------------------------------------- core
def _rdf_frame(positions, box_lengths, periodic, r_max, n_bins, types, type_pair, box_lo):
    """Validated single-frame computation; returns (edges, g)."""
    r_max, n_bins = _check_r_max_n_bins(r_max, n_bins)
    pos, lengths, per, lo = _check_geometry(positions, box_lengths, periodic, box_lo)
    _check_r_max_vs_box(r_max, lengths, per)
    type_pair = _check_type_pair(type_pair)
    n = pos.shape[0]

    if types is None:
        if type_pair is not None:
            raise InputError(f"type_pair={type_pair!r} was given but types is None; "
                             f"pass one type label per particle")
        same = True
        sel = np.arange(n)
        n_a = n_b = n
        is_a = None
    else:
        types = np.asarray(types)
        if types.shape != (n,):
            raise InputError(f"types must have shape ({n},) (one label per particle), "
                             f"got shape {types.shape}")
        if type_pair is None:
            raise InputError("types was given but type_pair is None; pass type_pair=(A, B) "
                             "or omit types to use all particles")
        a, b = type_pair
        mask_a = types == a
        mask_b = types == b
        n_a, n_b = int(mask_a.sum()), int(mask_b.sum())
        same = bool(a == b)
        present = np.unique(types).tolist()
        if n_a == 0:
            raise InputError(f"type_pair[0]={a!r} matches no particle; types present: {present}")
        if n_b == 0:
            raise InputError(f"type_pair[1]={b!r} matches no particle; types present: {present}")
        sel = np.flatnonzero(mask_a | mask_b)
        is_a = mask_a[sel]
    if same and n_a < 2:
        raise InputError(f"need at least 2 particles for a same-set g(r), got {n_a}")

    x = pos[sel] - lo
    # wrap periodic axes into [0, L); a value rounding up to L is mapped to 0.
    x[:, per] = np.mod(x[:, per], lengths[per])
    x[:, per] = np.where(x[:, per] >= lengths[per], 0.0, x[:, per])
    # tree coordinates and toroidal sizes; padded size on non-periodic axes (see module doc)
    r_search = r_max * (1.0 + 1e-9)
    tree_x = x.copy()
    boxsize = lengths.copy()
    for ax in np.flatnonzero(~per):
        shifted = tree_x[:, ax] - tree_x[:, ax].min()
        tree_x[:, ax] = shifted
        boxsize[ax] = 2.0 * (shifted.max() + r_search)
    from scipy.spatial import cKDTree  # here: scipy.spatial costs 0.5 s of import time

    tree = cKDTree(tree_x, boxsize=boxsize)
    pairs = tree.query_pairs(r_search, output_type="ndarray")
    if is_a is not None and not same:
        keep = is_a[pairs[:, 0]] != is_a[pairs[:, 1]]
        pairs = pairs[keep]

    d = x[pairs[:, 0]] - x[pairs[:, 1]]
    d[:, per] -= lengths[per] * np.round(d[:, per] / lengths[per])
    r = np.sqrt(np.einsum("ij,ij->i", d, d))
    r = r[r <= r_max]

    edges = np.linspace(0.0, r_max, n_bins + 1)
    hist, _ = np.histogram(r, bins=edges)
    shell = 4.0 / 3.0 * np.pi * (edges[1:] ** 3 - edges[:-1] ** 3)
    volume = float(np.prod(lengths))
    if same:
        counts = 2.0 * hist                    # ordered pairs
        rho_b = (n_a - 1) / volume             # self-pair excluded
    else:
        counts = hist.astype(float)            # each (a, b) found once
        rho_b = n_b / volume
    g = counts / (n_a * rho_b * shell)
    return edges, g


def radial_distribution(positions, box_lengths, periodic, r_max, n_bins, types=None,
                        type_pair=None, box_lo=None):
    r"""Radial distribution function of one configuration.

    .. math::

        g_{AB}(r_k) = \frac{H_k}{N_A\,\rho_B\,\tfrac43\pi(r_{k+1}^3 - r_k^3)},
        \quad \rho_B = \begin{cases} (N_A - 1)/V & A = B \\ N_B/V & A \ne B \end{cases}

    with :math:`H_k` the number of ordered pairs in bin :math:`k` (see the module
    documentation for details, including the absence of edge correction along
    non-periodic axes).

    Parameters
    ----------
    positions : array_like, shape (N, 3)
        Particle positions.  Along periodic axes they may lie outside the box (they are
        wrapped); along non-periodic axes they are used as given.
    box_lengths : array_like, shape (3,)
        Box edge lengths :math:`L_x, L_y, L_z > 0` (same unit as positions); their product
        is the volume :math:`V` in the densities.
    periodic : tuple of 3 bool
        Periodicity of the x, y, z axes.
    r_max : float
        Largest distance, :math:`0 < r_{\max} < \min_{\text{periodic}} L_i/2`.
    n_bins : int
        Number of equal-width bins on :math:`[0, r_{\max}]`.
    types : array_like, shape (N,), optional
        One type label per particle (ints or strings); requires ``type_pair``.
    type_pair : tuple (A, B), optional
        Compute :math:`g_{AB}` (B particles around A particles).  Requires ``types``.
        Without types and type_pair, all particles are used (same-set :math:`g`).
    box_lo : array_like, shape (3,), optional
        Lower corner of the box (default the origin); the box is
        :math:`[lo_i, lo_i + L_i)`.

    Returns
    -------
    r_centers : numpy.ndarray, shape (n_bins,)
        Bin centres :math:`(r_k + r_{k+1})/2`; edges are :func:`rdf_bin_edges`.
    g : numpy.ndarray, shape (n_bins,)
        :math:`g(r)` in each bin.

    Raises
    ------
    dissipy.errors.InputError
        (a :class:`ValueError`) For malformed inputs, ``r_max`` not below half the smallest
        periodic box length, a type of ``type_pair`` that matches no particle, or fewer
        than 2 particles for a same-set :math:`g`.

    Notes
    -----
    The coordination number up to :math:`R` is
    :math:`n(R) = \int_0^R 4\pi r^2 \rho_B g(r)\,\mathrm{d}r
    \approx \sum_{r_{k+1} \le R} \rho_B g_k V_k` with the same :math:`\rho_B` as above.
    """
    edges, g = _rdf_frame(positions, box_lengths, periodic, r_max, n_bins, types,
                          type_pair, box_lo)
    return 0.5 * (edges[1:] + edges[:-1]), g


class RDFAccumulator:
    r"""Average :math:`g(r)` over frames, with a standard error from the frame-to-frame scatter.

    Each frame's :math:`g_f(r_k)` is computed by :func:`radial_distribution`; the result is

    .. math::

        \bar g_k = \frac1F \sum_{f=1}^F g_f(r_k), \qquad
        \delta g_k = \frac{s_k}{\sqrt F}, \quad
        s_k^2 = \frac{1}{F-1}\sum_f (g_f(r_k) - \bar g_k)^2 .

    :math:`\delta g_k` assumes uncorrelated frames; for correlated trajectories sample
    frames further apart than the correlation time (or block-average).  With constant
    :math:`N` and :math:`V` the frame average equals the ratio of summed pair counts to
    summed normalisations.

    Parameters
    ----------
    r_max : float
        Largest distance (checked against each frame's periodic box lengths).
    n_bins : int
        Number of bins on :math:`[0, r_{\max}]`.
    type_pair : tuple (A, B), optional
        Pair of type labels; then every :meth:`add` needs ``types``.

    Attributes
    ----------
    edges : numpy.ndarray, shape (n_bins + 1,)
    r_centers : numpy.ndarray, shape (n_bins,)
    n_frames : int
    """

    def __init__(self, r_max: float, n_bins: int, type_pair=None):
        self.r_max, self.n_bins = _check_r_max_n_bins(r_max, n_bins)
        self.type_pair = _check_type_pair(type_pair)
        self.edges = np.linspace(0.0, self.r_max, self.n_bins + 1)
        self.r_centers = 0.5 * (self.edges[1:] + self.edges[:-1])
        self._mean = np.zeros(self.n_bins)     # running mean (Welford)
        self._m2 = np.zeros(self.n_bins)       # running sum of squared deviations
        self.n_frames = 0

    def add(self, positions, box_lengths, periodic, types=None, box_lo=None) -> None:
        """Add one frame (arguments as in :func:`radial_distribution`)."""
        _, g = _rdf_frame(positions, box_lengths, periodic, self.r_max, self.n_bins, types,
                          self.type_pair, box_lo)
        self.n_frames += 1
        delta = g - self._mean
        self._mean += delta / self.n_frames
        self._m2 += delta * (g - self._mean)

    def result(self):
        """Return ``(r_centers, g_mean, g_stderr)``; ``g_stderr`` is ``nan`` for one frame.

        Raises
        ------
        dissipy.errors.InputError
            (a :class:`ValueError`) If no frame was added.
        """
        if self.n_frames == 0:
            raise InputError("RDFAccumulator.result() called with n_frames=0; add() at "
                             "least one frame first")
        f = self.n_frames
        mean = self._mean.copy()
        if f < 2:
            return self.r_centers.copy(), mean, np.full(self.n_bins, np.nan)
        return self.r_centers.copy(), mean, np.sqrt(self._m2 / (f - 1) / f)
