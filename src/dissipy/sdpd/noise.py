"""The noise of one SDPD pair: ``xi`` along ``e_ij`` and a perpendicular vector.

* ``xi`` is :func:`dissipy.random.ziggurat.pair_noise_fast` on ``STREAM_SDPD_MECH`` (symmetric
  in the tags), as for DPD and DPDE;
* the perpendicular vector ``(x1, x2, x3)`` is three exact Ziggurat normals, one per stream
  ``STREAM_SDPD_PERP_X/Y/Z`` (each symmetric in the tags), taken as acting on the particle
  with the lower tag (the sign flips for the other orientation), so the transverse impulse
  is antisymmetric and independent of which row owns the pair.

Drawn by blocks of one row (:func:`dissipy.random.batch.pair_blocks`: SIMD Philox) they cost
about a quarter of the Box–Muller vector of :func:`dissipy.random.dpd_noise.dpd_pair_noise`
that DPD uses; :func:`sdpd_pair_noise` draws the same bits pair by pair (tests, references).
"""

import numba as nb
import numpy as np

from ..random.batch import block_noise, pair_blocks
from ..random.philox import (STREAM_SDPD_MECH, STREAM_SDPD_PERP_X, STREAM_SDPD_PERP_Y,
                             STREAM_SDPD_PERP_Z)
from ..random.ziggurat import pair_noise_fast


@nb.njit(cache=True, inline="always")
def row_blocks(seed, step, tag_i, tags, rows, n, words, perp, with_perp):
    """Block 0 of the along-``e`` draws into ``words`` and, ``with_perp``, of the three
    perpendicular streams into ``perp`` (3, 4, >= n) for the ``n`` partners ``rows``."""
    pair_blocks(seed, STREAM_SDPD_MECH, step, tag_i, tags, rows, n, words)
    if with_perp:
        pair_blocks(seed, STREAM_SDPD_PERP_X, step, tag_i, tags, rows, n, perp[0])
        pair_blocks(seed, STREAM_SDPD_PERP_Y, step, tag_i, tags, rows, n, perp[1])
        pair_blocks(seed, STREAM_SDPD_PERP_Z, step, tag_i, tags, rows, n, perp[2])


@nb.njit(cache=True, inline="always")
def block_pair_noise(words, perp, c, seed, step, tag_i, tag_j, with_perp):
    """``(xi, x1, x2, x3)`` of partner ``c`` from :func:`row_blocks` (the bits of
    :func:`sdpd_pair_noise`); the perpendicular part is zero unless ``with_perp``."""
    xi = block_noise(words, c, seed, STREAM_SDPD_MECH, step, tag_i, tag_j, True)
    if not with_perp:
        return xi, 0.0, 0.0, 0.0
    x1 = block_noise(perp[0], c, seed, STREAM_SDPD_PERP_X, step, tag_i, tag_j, True)
    x2 = block_noise(perp[1], c, seed, STREAM_SDPD_PERP_Y, step, tag_i, tag_j, True)
    x3 = block_noise(perp[2], c, seed, STREAM_SDPD_PERP_Z, step, tag_i, tag_j, True)
    if tag_i > tag_j:
        return xi, -x1, -x2, -x3
    return xi, x1, x2, x3


@nb.njit(cache=True)
def sdpd_pair_noise(seed, step, tag_i, tag_j, with_perp):
    """``(xi, x1, x2, x3)`` of the pair ``(i, j)`` seen from ``i``, drawn pair by pair."""
    # the streams as typed integers (np.int64), not literals: one compiled pair_noise_fast
    # for the four streams (a literal argument is a signature of its own)
    xi = pair_noise_fast(seed, np.int64(STREAM_SDPD_MECH), step, tag_i, tag_j, True)
    if not with_perp:
        return xi, 0.0, 0.0, 0.0
    x1 = pair_noise_fast(seed, np.int64(STREAM_SDPD_PERP_X), step, tag_i, tag_j, True)
    x2 = pair_noise_fast(seed, np.int64(STREAM_SDPD_PERP_Y), step, tag_i, tag_j, True)
    x3 = pair_noise_fast(seed, np.int64(STREAM_SDPD_PERP_Z), step, tag_i, tag_j, True)
    if tag_i > tag_j:
        return xi, -x1, -x2, -x3
    return xi, x1, x2, x3
