"""The noise of one DPD pair: a number along ``e_ij`` and, optionally, a perpendicular vector.

Convention used by every pair kernel (force loop and sweeps):

* ``xi_ij`` (along ``e_ij``) is :func:`dissipy.random.ziggurat.pair_noise_fast` on the
  kernel's stream: symmetric in the two tags, as the antisymmetric random force
  ``sigma chi xi_ij e_ij`` requires (``e_ji = -e_ij``);
* the perpendicular vector ``(x1, x2, x3)`` is the first three components of
  :func:`dissipy.random.philox.pair_noise` on the stream ``stream | PERP_STREAM_FLAG``,
  taken as acting on the particle with the lower tag (its sign flips for the other
  orientation), so the transverse random force is antisymmetric too and does not depend on
  which row of the neighbour list owns the pair.
"""

import numba as nb
import numpy as np

from .batch import block_noise
from .philox import pair_noise
from .ziggurat import pair_noise_fast

PERP_STREAM_FLAG = 0x10000


@nb.njit(cache=True)
def dpd_pair_noise(seed, stream, step, tag_i, tag_j, gaussian, with_perp):
    """``(xi, x1, x2, x3)`` for the pair (i, j) seen from ``i`` (perp part zero unless asked)."""
    xi = pair_noise_fast(seed, stream, step, tag_i, tag_j, gaussian)
    if not with_perp:
        return xi, 0.0, 0.0, 0.0
    x1, x2, x3 = perp_pair_noise(seed, stream, step, tag_i, tag_j, gaussian)
    return xi, x1, x2, x3


@nb.njit(cache=True, inline="always")
def dpd_block_noise(words, c, seed, stream, step, tag_i, tag_j, gaussian, with_perp):
    """:func:`dpd_pair_noise` with ``xi`` from block ``words[:, c]`` of
    :func:`dissipy.random.batch.pair_blocks` (same bits)."""
    xi = block_noise(words, c, seed, stream, step, tag_i, tag_j, gaussian)
    if not with_perp:
        return xi, 0.0, 0.0, 0.0
    x1, x2, x3 = perp_pair_noise(seed, stream, step, tag_i, tag_j, gaussian)
    return xi, x1, x2, x3


@nb.njit(cache=True)
def perp_pair_noise(seed, stream, step, tag_i, tag_j, gaussian):
    """The perpendicular vector ``(x1, x2, x3)`` of :func:`dpd_pair_noise` alone."""
    x1, x2, x3, _ = pair_noise(seed, stream | PERP_STREAM_FLAG, step, tag_i, tag_j, gaussian)
    if tag_i > tag_j:
        return -x1, -x2, -x3
    return x1, x2, x3


@nb.njit(cache=True)
def _fill(seed, stream, step, tags_i, tags_j, gaussian, with_perp, out):
    for k in range(tags_i.shape[0]):
        a, b, c, d = dpd_pair_noise(seed, stream, step, tags_i[k], tags_j[k], gaussian, with_perp)
        out[k, 0] = a
        out[k, 1] = b
        out[k, 2] = c
        out[k, 3] = d


def dpd_pair_noise_array(seed, stream, step, tags_i, tags_j, gaussian=True, with_perp=True):
    """NumPy-facing :func:`dpd_pair_noise` for many pairs: an ``(n, 4)`` array."""
    ti = np.ascontiguousarray(tags_i, dtype=np.int64)
    tj = np.ascontiguousarray(tags_j, dtype=np.int64)
    out = np.empty((ti.shape[0], 4))
    _fill(int(seed) & 0xFFFFFFFF, int(stream) & 0xFFFFFFFF, int(step), ti, tj, bool(gaussian),
          bool(with_perp), out)
    return out
