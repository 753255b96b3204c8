"""Particle state: a plain container of arrays, one row per local particle.

Rows are storage slots; the global identity of a particle is its tag. Kernels index by row
and use tags only for what must not depend on storage order (the noise). The neighbour list
reorders rows (spatial sort) at each rebuild; every field declared in
:mod:`dissipy.state.fields` is permuted together.
"""

import numpy as np

from ..errors import InputError
from .fields import FIELDS


def take_rows_of(a: np.ndarray, rows: np.ndarray) -> np.ndarray:
    """``a[rows]`` as a new contiguous array (rows of a per-particle field, any width).

    ``np.take(axis=0)`` for fields of several columns: numpy's fancy indexing of a 2-D
    array takes its general path, 3-4 times slower at 10^5 rows (and 1.5 times at 10^2)
    than ``take``; for one column, fancy indexing is the faster of the two. (The method, not
    ``np.take``: its Python wrapper costs as much as the copy at 10^2 rows.)
    """
    return a[rows] if a.ndim == 1 else a.take(rows, axis=0)


class State:
    """Positions, velocities, masses, type ids, global tags and optional fields.

    Parameters
    ----------
    positions : (N, 3) array_like [length]
    velocities : (N, 3) array_like [velocity]
    masses : (N,) array_like or float [mass]
    typeid : (N,) array_like of int
        Index into ``type_names``.
    type_names : sequence of str
        Particle type names, e.g. ``["A", "B"]``.
    tags : (N,) array_like of int, optional
        Global particle identifiers, unique, in ``[0, 2**32 - 1)`` (default ``0..N-1``).
    image : (N, 3) array_like of int, optional
        Periodic image counters (default zeros).
    **extra
        Optional fields declared in :data:`dissipy.state.fields.OPTIONAL_FIELDS`.
    """

    def __init__(self, positions, velocities, masses, typeid, type_names, tags=None,
                 image=None, forces=None, **extra):
        pos = np.array(positions, dtype=np.float64, order="C", copy=True)
        if pos.ndim != 2 or pos.shape[1] != 3:
            raise InputError(f"positions: shape {pos.shape}, expected (N, 3)")
        n = pos.shape[0]
        self.type_names = [str(t) for t in type_names]
        if len(set(self.type_names)) != len(self.type_names) or not self.type_names:
            raise InputError(f"type_names = {type_names!r}: expected distinct, non-empty names")
        self.positions = pos
        self.velocities = self._check("velocities", velocities, (n, 3), np.float64)
        m = np.asarray(masses, dtype=np.float64)
        if m.ndim > 1 or (m.ndim == 1 and m.shape != (n,)):
            raise InputError(f"masses: shape {m.shape}, expected a scalar or ({n},)")
        self.masses = np.array(np.broadcast_to(m, (n,)), dtype=np.float64, order="C")
        if np.any(~np.isfinite(self.masses)) or np.any(self.masses <= 0):
            bad = self.masses[(~np.isfinite(self.masses)) | (self.masses <= 0)][0]
            raise InputError(f"masses: value {bad!r} found, every mass must be > 0")
        self.typeid = self._check("typeid", typeid, (n,), np.int32)
        if n and (self.typeid.min() < 0 or self.typeid.max() >= len(self.type_names)):
            raise InputError(
                f"typeid: values must lie in [0, {len(self.type_names) - 1}] "
                f"for type_names {self.type_names}")
        self.tags = (np.arange(n, dtype=np.int64) if tags is None
                     else self._check("tags", tags, (n,), np.int64))
        if n and (len(np.unique(self.tags)) != n or self.tags.min() < 0
                  or self.tags.max() >= 2**32 - 1):
            raise InputError("tags: must be unique integers in [0, 2**32 - 1)")
        self.image = (np.zeros((n, 3), np.int32) if image is None
                      else self._check("image", image, (n, 3), np.int32))
        self.forces = (np.zeros((n, 3)) if forces is None
                       else self._check("forces", forces, (n, 3), np.float64))
        for name, value in extra.items():
            if name not in FIELDS:
                raise InputError(f"unknown particle field {name!r}; known: {sorted(FIELDS)}")
            spec = FIELDS[name]
            setattr(self, name, self._check(name, value, (n,) + spec.shape, spec.dtype))
        for name in ("positions", "velocities"):
            if not np.all(np.isfinite(getattr(self, name))):
                raise InputError(f"{name}: contains NaN or infinite values")

    @staticmethod
    def _check(name, value, shape, dtype):
        arr = np.ascontiguousarray(value, dtype=dtype)
        if arr.shape != shape:
            raise InputError(f"{name}: shape {arr.shape}, expected {shape}")
        return arr.copy()

    @property
    def n(self) -> int:
        """Number of particles."""
        return self.positions.shape[0]

    def field_names(self) -> list[str]:
        """Names of the fields this state holds, in declaration order."""
        return [name for name in FIELDS if hasattr(self, name)]

    def permute(self, perm: np.ndarray) -> None:
        """Reorder every per-particle field so that new row ``k`` is old row ``perm[k]``."""
        for name in self.field_names():
            setattr(self, name, take_rows_of(getattr(self, name), perm))

    def copy(self) -> "State":
        """Deep copy."""
        new = State.__new__(State)
        new.type_names = list(self.type_names)
        for name in self.field_names():
            setattr(new, name, getattr(self, name).copy())
        return new

    def type_index(self, name: str) -> int:
        """Index of type ``name``; clear error for an unknown type."""
        try:
            return self.type_names.index(name)
        except ValueError:
            raise InputError(f"unknown particle type {name!r}; known types: {self.type_names}") from None

    def unwrapped_positions(self, box) -> np.ndarray:
        """Positions plus image counters times box lengths."""
        return self.positions + self.image * box.L

    def total_momentum(self) -> np.ndarray:
        """Total momentum ``sum_i m_i v_i``."""
        return (self.masses[:, None] * self.velocities).sum(axis=0)

    def kinetic_energy(self) -> float:
        """Kinetic energy ``sum_i m_i v_i^2 / 2``."""
        return 0.5 * float(np.einsum("i,ij,ij->", self.masses, self.velocities, self.velocities))
