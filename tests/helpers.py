"""Shared helpers for the physics tests: block averages and small system builders.

Import from a test module with::

    sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[1]))
    from helpers import block_average
"""

import numpy as np


def block_average(samples, n_blocks: int = 10):
    """Mean of a (possibly correlated) time series and its standard error from block means.

    The series is cut into ``n_blocks`` consecutive blocks of equal length (the last
    ``len(samples) % n_blocks`` samples are dropped); if the blocks are longer than the
    correlation time their means are nearly independent, and the standard error of the mean
    is ``std(block means, ddof=1) / sqrt(n_blocks)`` (Flyvbjerg & Petersen, J. Chem. Phys. 91,
    461 (1989)). With ``n_blocks`` blocks the error itself is uncertain by about
    ``1/sqrt(2 (n_blocks - 1))`` (24 % for 10 blocks), which tolerances must allow for.

    Parameters
    ----------
    samples : array_like, shape (n,) or (n, k)
        Time series along axis 0 (``k`` series are treated independently).
    n_blocks : int
        Number of blocks (>= 2).

    Returns
    -------
    mean, stderr : float or ndarray of shape (k,)
    """
    x = np.asarray(samples, dtype=float)
    if n_blocks < 2:
        raise ValueError(f"n_blocks = {n_blocks}: need at least 2 blocks")
    length = x.shape[0] // n_blocks
    if length < 1:
        raise ValueError(f"{x.shape[0]} samples cannot fill {n_blocks} blocks")
    blocks = x[: length * n_blocks].reshape((n_blocks, length) + x.shape[1:]).mean(axis=1)
    return blocks.mean(axis=0), blocks.std(axis=0, ddof=1) / np.sqrt(n_blocks)


def slope_with_error(t, y, n_blocks: int = 10):
    """Least-squares slope of ``y(t)`` and its standard error, from block means.

    The series is averaged in ``n_blocks`` consecutive blocks (which removes most of the
    serial correlation), a straight line is fitted to the block means against the block
    mean times, and the standard error of the slope is the usual OLS one computed from the
    residual scatter of the block means (``n_blocks - 2`` degrees of freedom).
    """
    t = np.asarray(t, dtype=float)
    y = np.asarray(y, dtype=float)
    length = t.size // n_blocks
    tb = t[: length * n_blocks].reshape(n_blocks, length).mean(axis=1)
    yb = y[: length * n_blocks].reshape(n_blocks, length).mean(axis=1)
    tc = tb - tb.mean()
    slope = float((tc * (yb - yb.mean())).sum() / (tc * tc).sum())
    resid = yb - yb.mean() - slope * tc
    stderr = float(np.sqrt((resid * resid).sum() / (n_blocks - 2) / (tc * tc).sum()))
    return slope, stderr
