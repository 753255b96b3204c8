"""The branch-free minimum image (dissipy.state.geometry.min_image_select) gives the bits of
the branching one (min_image), signed zeros, infinities and NaN included."""

import numba as nb
import numpy as np

from dissipy.state.geometry import min_image, min_image_select


@nb.njit
def _both(d, length, half):
    a = np.empty_like(d)
    b = np.empty_like(d)
    for k in range(d.shape[0]):
        a[k] = min_image(d[k], length, half)
        b[k] = min_image_select(d[k], length, half)
    return a, b


def test_same_bits_as_min_image():
    rng = np.random.default_rng(4)
    length = 3.2
    d = np.concatenate([rng.uniform(-1.5 * length, 1.5 * length, 2000),
                        [0.0, -0.0, 1.6, -1.6, np.nextafter(1.6, 2), np.nextafter(-1.6, -2),
                         3.2, -3.2, np.inf, -np.inf, np.nan]])
    for half in (0.5 * length, np.inf):  # periodic, non-periodic axis
        a, b = _both(d, length, half)
        assert a.tobytes() == b.tobytes()
        assert (np.abs(a[:2000]) <= half).all() or half == np.inf  # it does shift
