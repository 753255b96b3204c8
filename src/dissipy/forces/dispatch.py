"""Select the conservative pair evaluator by style id.

Numba cannot cache functions that receive other jitted functions as arguments or closures, so
the generic loop drivers call this dispatcher with an integer style id; each branch is one
small evaluator ``evaluate(r, prm, tables) -> (U, F, d2U/dr2)`` (``F = -dU/dr``). The ids are
those of the registry :data:`dissipy.forces.styles.STYLE_IDS` (a style's position there).
"""

import numba as nb

from .styles import STYLE_IDS, exp6, lj, soft, table

SOFT, LJ, EXP6, TABLE = (STYLE_IDS[m.STYLE.name] for m in (soft, lj, exp6, table))


@nb.njit(cache=True, error_model="numpy")  # r = 0 gives inf/NaN (flagged), not an exception
def _other_pair(style, r, prm, tables):
    # styles with transcendental functions or table look-ups: a real call, so that their
    # register needs do not slow down the inlined soft/LJ path of the loop drivers
    if style == EXP6:
        return exp6.evaluate(r, prm, tables)
    return table.evaluate(r, prm, tables)


@nb.njit(cache=True, inline="always")
def conservative_pair(style, r, prm, tables):
    """``(U, F, d2U/dr2)`` of style ``style`` at distance ``r`` with parameter row ``prm``."""
    if style == SOFT:
        return soft.evaluate(r, prm, tables)
    if style == LJ:
        return lj.evaluate(r, prm, tables)
    return _other_pair(style, r, prm, tables)
