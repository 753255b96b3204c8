"""Compiled loops that evaluate the state-law kernels over arrays (shared by the state-law tests).

``kernel_eval`` runs one law over many internal energies; ``kernel_prange`` runs per-type laws
from ``StateLaws.compile`` inside a ``prange`` loop, as the DPDE kernels do.
"""

import numba as nb
import numpy as np

from dissipy.statelaws import dispatch


@nb.njit
def kernel_eval(kind, row, table, eps):
    n = eps.shape[0]
    t = np.empty(n)
    beta = np.empty(n)
    s = np.empty(n)
    for i in range(n):
        t[i] = dispatch.temperature(kind, row, table, eps[i])
        beta[i] = dispatch.inverse_temperature(kind, row, table, eps[i])
        s[i] = dispatch.entropy(kind, row, table, eps[i])
    return t, beta, s


@nb.njit(parallel=True)
def kernel_prange(kinds, rows, tables, typeid, eps):
    n = eps.shape[0]
    t = np.empty(n)
    beta = np.empty(n)
    s = np.empty(n)
    for i in nb.prange(n):
        k = typeid[i]
        t[i] = dispatch.temperature(kinds[k], rows[k], tables[k], eps[i])
        beta[i] = dispatch.inverse_temperature(kinds[k], rows[k], tables[k], eps[i])
        s[i] = dispatch.entropy(kinds[k], rows[k], tables[k], eps[i])
    return t, beta, s
