"""Conservative pair forces: the Python layer (parameters, registry, packing for kernels).

Conventions shared by every pair style (stated once here):

* ``r_ij = q_i - q_j``, ``r = |r_ij|``, ``e_ij = r_ij / r``; the force on ``i`` is
  ``F(r) e_ij`` with ``F(r) = -dU/dr``; ``j`` receives the opposite force.
* Each pair style has a cut-off ``r_cut`` per type pair; ``U = 0`` and ``F = 0`` beyond it.
  Whether ``U`` is shifted to vanish at ``r_cut`` is a per-style choice stated in its docstring.
* The potential energy of a pair is counted once (not split between the partners in sums).
* Kernels get a row of ``NPARAM`` floats per type pair, laid out as the style's ``COLUMNS``
  (``COLUMNS[0] = "r_cut"``); the style id selects the evaluator in :mod:`.dispatch`.

Adding a style: ``docs/recipes/pair_style.md`` (one file under :mod:`.styles`, one line in
its registry, one branch in :mod:`.dispatch`).
"""

import numpy as np

from ..errors import InputError
from . import declare
from .parameters import TypePairParameters

NPARAM = 8


def _registry() -> dict:
    # lazy: deferred: the style modules import this one (their classes derive from PairForce)
    from .styles import STYLES

    return STYLES


def pair_style(name: str) -> type:
    """The pair-force class registered under ``name`` (:data:`dissipy.forces.styles.STYLES`)."""
    try:
        return _registry()[name]
    except KeyError:
        raise InputError(f"unknown pair style {name!r}; known: {sorted(_registry())}") from None


def pair_styles() -> list[str]:
    """Names of the registered pair styles."""
    return sorted(_registry())


class PairForce:
    """Base class of conservative pair forces.

    Parameters
    ----------
    types : sequence of str, optional
        Informative only; the types are checked against the state when the simulation starts.
    """

    #: input name of the style
    name = ""
    #: set by the registry (:mod:`.styles`): the position of the style's module there
    style_id = -1
    #: one line for the docs table
    summary = ""
    #: the per-pair parameters (:class:`~dissipy.forces.declare.Param`), declared once
    PARAMS: tuple = ()
    #: the kernel row: column names, ``"r_cut"`` first; a column named as a parameter takes
    #: its value, the others come from :meth:`derive`
    COLUMNS: tuple = ("r_cut",)
    #: ``name -> (check, default)``, derived from ``PARAMS``
    param_spec: dict = {}

    def __init_subclass__(cls, **kwargs):
        super().__init_subclass__(**kwargs)
        if "PARAMS" in cls.__dict__:
            cls.param_spec = declare.spec(cls.PARAMS)
        assert cls.COLUMNS[0] == "r_cut" and len(cls.COLUMNS) <= NPARAM, cls

    def __init__(self, types=None):
        self.types = None if types is None else list(types)
        self.params = TypePairParameters(self.PARAMS, type(self).__name__)

    def derive(self, values: dict, where: str) -> dict:
        """Values of the columns that are not parameters (or that replace one, e.g. a
        default ``r_cut``) for one type pair."""
        return {}

    def pack(self, values: dict, where: str) -> np.ndarray:
        """Kernel parameter row for one type pair, laid out as ``COLUMNS``."""
        return declare.pack_row(self.COLUMNS, NPARAM, values, self.derive(values, where))

    def tables(self) -> np.ndarray:
        """Shared tables for tabulated styles, shape (ntables, npoints, 2)."""
        return np.zeros((1, 2, 2))

    def compile(self, type_names):
        """Dense ``(nt, nt, NPARAM)`` parameter array for ``type_names``."""
        return self.params.dense(type_names, NPARAM, self.pack)

    def to_dict(self) -> dict:
        """Plain-data description."""
        return {"style": self.name, "params": self.params.to_dict()}
