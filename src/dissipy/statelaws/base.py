"""State laws: the Python layer (validation, NumPy evaluation, packing for kernels).

A state law gives, for one mesoparticle, its internal entropy ``s(eps)`` [k_B], the internal
temperature ``T(eps) = 1/s'(eps)`` [energy, k_B = 1], its inverse ``eps(T)`` and the heat
capacity ``C_v(T) = d eps/dT`` [k_B]. Kernels receive, per type, a kind id, a row of
``NLAW`` floats and a table ``(npoints, NTABLE_COLUMNS)`` (zeros for the ideal law; the
layout of each kind is in its module docstring); see :mod:`dissipy.statelaws.dispatch` for
the kernel side. An internal energy outside the law's
domain (``eps <= 0``, or outside a table) makes the kernels return NaN, which the Python layer
turns into a clear error (or, for the Metropolized scheme, a rejected move).
"""

import numpy as np

from ..errors import InputError

NLAW = 8
NTABLE_COLUMNS = 4


class StateLaw:
    """Base class of state laws (one mesoparticle type)."""

    kind = -1
    name = ""

    def temperature(self, eps):
        """``T(eps)`` [energy] (NumPy, vectorised)."""
        raise NotImplementedError

    def energy(self, temperature):
        """``eps(T)`` [energy]."""
        raise NotImplementedError

    def entropy(self, eps):
        """``s(eps)`` [k_B], up to an additive constant."""
        raise NotImplementedError

    def heat_capacity(self, temperature):
        """``C_v(T) = d eps / dT`` [k_B]."""
        raise NotImplementedError

    def log_energy_range(self):
        """``(ln eps_min, ln eps_max)``: the energies the law is defined at (a table of it,
        :class:`~dissipy.statelaws.gridded.GriddedLaw`, spans them)."""
        raise NotImplementedError

    def pack(self):
        """``(row, table)``: ``row`` of ``NLAW`` floats, ``table`` (npts, NTABLE_COLUMNS)."""
        raise NotImplementedError

    def to_dict(self) -> dict:
        """Plain-data description."""
        raise NotImplementedError


class StateLaws:
    """A state law per particle type.

    Parameters
    ----------
    laws : dict
        ``type name -> StateLaw``; every type of the state must have one.
    """

    def __init__(self, laws: dict):
        if not isinstance(laws, dict) or not laws:
            raise InputError("state laws: give a dict {type name: StateLaw}, e.g. "
                             "{'A': IdealLaw(heat_capacity=10)}")
        for name, law in laws.items():
            if not isinstance(law, StateLaw):
                raise InputError(f"state law for type {name!r}: expected a StateLaw, got "
                                 f"{type(law).__name__}")
        self.laws = {str(k): v for k, v in laws.items()}

    def compile(self, type_names):
        """``(kind (nt,), row (nt, NLAW), table (nt, npts, NTABLE_COLUMNS))`` per type name."""
        unknown = set(self.laws) - set(type_names)
        if unknown:
            raise InputError(f"state laws: unknown particle types {sorted(unknown)}; "
                             f"known: {list(type_names)}")
        missing = [t for t in type_names if t not in self.laws]
        if missing:
            raise InputError(f"state laws: no law for particle types {missing}")
        packed = [self.laws[t].pack() for t in type_names]
        npts = max(2, max(tab.shape[0] for _, tab in packed))
        kind = np.array([self.laws[t].kind for t in type_names], dtype=np.int64)
        rows = np.zeros((len(type_names), NLAW))
        tables = np.zeros((len(type_names), npts, NTABLE_COLUMNS))
        for k, (row, tab) in enumerate(packed):
            rows[k] = row
            tables[k, :tab.shape[0]] = tab
        return kind, rows, tables

    def per_particle(self, state, method: str, values) -> np.ndarray:
        """Apply a law method (``"temperature"``, ``"energy"``, ...) particle by particle."""
        out = np.empty(state.n)
        values = np.broadcast_to(np.asarray(values, dtype=float), (state.n,))
        for k, name in enumerate(state.type_names):
            sel = state.typeid == k
            if sel.any():
                out[sel] = getattr(self.laws[name], method)(values[sel])
        return out

    def to_dict(self) -> dict:
        """Plain-data description."""
        return {t: law.to_dict() for t, law in self.laws.items()}
