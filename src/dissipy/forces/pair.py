"""Conservative pair forces: the Python layer (parameters, registry, packing for kernels).

Conventions shared by every pair style (stated once here):

* ``r_ij = q_i - q_j``, ``r = |r_ij|``, ``e_ij = r_ij / r``; the force on ``i`` is
  ``F(r) e_ij`` with ``F(r) = -dU/dr``; ``j`` receives the opposite force.
* Each pair style has a cut-off ``r_cut`` per type pair; ``U = 0`` and ``F = 0`` beyond it.
  Whether ``U`` is shifted to vanish at ``r_cut`` is a per-style choice stated in its docstring.
* The potential energy of a pair is counted once (not split between the partners in sums).
* Kernels get a row of ``NPARAM`` floats per type pair: ``row[0] = r_cut``, the rest as each
  style's ``pack`` documents; style id selects the evaluator in :mod:`.dispatch`.

Adding a style: subclass :class:`PairForce` with ``name``, ``style_id``, ``param_spec`` and
``pack``, write its ``evaluate(r, prm, tables) -> (U, F, d2U/dr2)`` kernel, and add one branch
to :func:`dissipy.forces.dispatch.conservative_pair`.
"""

import numpy as np

from ..errors import InputError
from .parameters import TypePairParameters

NPARAM = 8

_REGISTRY: dict[str, type] = {}


def pair_style(name: str) -> type:
    """The pair-force class registered under ``name``."""
    try:
        return _REGISTRY[name]
    except KeyError:
        raise InputError(f"unknown pair style {name!r}; known: {sorted(_REGISTRY)}") from None


def pair_styles() -> list[str]:
    """Names of the registered pair styles."""
    return sorted(_REGISTRY)


class PairForce:
    """Base class of conservative pair forces.

    Parameters
    ----------
    types : sequence of str, optional
        Informative only; the types are checked against the state when the simulation starts.
    """

    name = ""
    style_id = -1
    param_spec: dict = {}

    def __init_subclass__(cls, **kwargs):
        super().__init_subclass__(**kwargs)
        if cls.name:
            _REGISTRY[cls.name] = cls

    def __init__(self, types=None):
        self.types = None if types is None else list(types)
        self.params = TypePairParameters(self.param_spec, type(self).__name__)

    def pack(self, values: dict, where: str) -> np.ndarray:
        """Kernel parameter row for one type pair (``row[0]`` is the cut-off)."""
        raise NotImplementedError

    def tables(self) -> np.ndarray:
        """Shared tables for tabulated styles, shape (ntables, npoints, 2)."""
        return np.zeros((1, 2, 2))

    def compile(self, type_names):
        """Dense ``(nt, nt, NPARAM)`` parameter array for ``type_names``."""
        return self.params.dense(type_names, NPARAM, self.pack)

    def to_dict(self) -> dict:
        """Plain-data description."""
        return {"style": self.name, "params": self.params.to_dict()}
