"""Pass 1 of the pair loops (dissipy.forces.partners) against a NumPy reference."""

import numba as nb
import numpy as np
import pytest

from dissipy.forces.partners import gather_partners, gather_partners_plain, squared_cutoffs


def _gather_rows_with(gather):
    @nb.njit
    def rows(pos, typeid, nbr, count, cut_sq, L, periodic):
        n, cap = nbr.shape
        hits = np.full((n, cap), -1, np.int64)
        seps = np.zeros((n, cap, 4))
        hit_j = np.empty(cap, np.int64)
        hit_d = np.empty((4, cap))
        for i in range(n):
            nh = gather(i, pos, typeid, nbr, count, cut_sq, L, periodic, hit_j, hit_d)
            for h in range(nh):
                hits[i, h] = hit_j[h]
                for k in range(4):
                    seps[i, h, k] = hit_d[k, h]
        return hits, seps
    return rows


_GATHERS = {"gather_partners": _gather_rows_with(gather_partners),
            "gather_partners_plain": _gather_rows_with(gather_partners_plain)}


@pytest.mark.parametrize("gather", sorted(_GATHERS))
def test_gather_partners_matches_numpy_in_list_order(gather):
    """The inlined dispatcher and the plain call the pair loops make (same bits)."""
    rng = np.random.default_rng(3)
    n, cap = 60, 12
    L = np.array([3.0, 4.0, 5.0])
    periodic = np.array([True, True, False])
    pos = rng.uniform(0, 1, (n, 3)) * L
    typeid = rng.integers(0, 2, n).astype(np.int32)
    nbr = rng.integers(0, n, (n, cap)).astype(np.int32)
    count = rng.integers(0, cap + 1, n).astype(np.int32)
    cut_sq = np.array([[1.0, 1.44], [1.44, 2.25]])
    hits, seps = _GATHERS[gather](pos, typeid, nbr, count, cut_sq, L, periodic)
    for i in range(n):
        want = []
        for j in nbr[i, :count[i]]:
            d = pos[i] - pos[j]
            d[:2] -= L[:2] * np.round(d[:2] / L[:2])   # minimum image on x and y only
            r2 = d @ d
            if r2 < cut_sq[typeid[i], typeid[j]]:
                want.append((j, *d, r2))
        got = [(hits[i, h], *seps[i, h]) for h in range(cap) if hits[i, h] >= 0]
        assert len(got) == len(want)
        for g, w in zip(got, want):
            assert g[0] == w[0]
            np.testing.assert_allclose(g[1:], w[1:], rtol=0, atol=1e-12)


def test_squared_cutoffs():
    rows = np.zeros((2, 2, 3))
    rows[..., 1] = [[1.0, 1.5], [1.5, 2.0]]
    np.testing.assert_array_equal(nb.njit(lambda r: squared_cutoffs(r, 1))(rows),
                                  [[1.0, 2.25], [2.25, 4.0]])
