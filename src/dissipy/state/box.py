"""Orthorhombic simulation box with a periodic flag per axis.

Conventions (shared by every kernel): positions on a periodic axis are wrapped into
``[lo, lo + L)`` when the neighbour list is rebuilt and the number of box crossings is kept in
``State.image``; between rebuilds they may drift slightly outside, which the minimum-image
convention of the kernels tolerates (one shift by ``L`` suffices for ``|dx| < 1.5 L``).
On a non-periodic axis a particle must stay inside ``[lo, lo + L]``; one that leaves it is
reported as lost.
"""

from dataclasses import dataclass, field

import numpy as np

from .. import validation as v
from ..errors import InputError


@dataclass(frozen=True)
class Box:
    """An orthorhombic box.

    Parameters
    ----------
    lengths : sequence of 3 float
        Edge lengths ``(Lx, Ly, Lz)`` [length].
    periodic : sequence of 3 bool, optional
        Whether each axis is periodic (default: all periodic).
    lo : sequence of 3 float, optional
        Lower corner [length] (default: the origin).
    """

    lengths: tuple
    periodic: tuple = (True, True, True)
    lo: tuple = (0.0, 0.0, 0.0)
    _arrays: dict = field(default_factory=dict, repr=False, compare=False)

    def __post_init__(self):
        if len(tuple(self.lengths)) != 3:
            raise InputError(f"box.lengths = {self.lengths!r}: expected three edge lengths")
        lengths = tuple(v.positive_real(f"box.lengths[{d}]", x) for d, x in enumerate(self.lengths))
        if len(tuple(self.periodic)) != 3 or not all(isinstance(p, (bool, np.bool_)) for p in self.periodic):
            raise InputError(f"box.periodic = {self.periodic!r}: expected three booleans")
        lo = tuple(v.real(f"box.lo[{d}]", x) for d, x in enumerate(self.lo))
        object.__setattr__(self, "lengths", lengths)
        object.__setattr__(self, "periodic", tuple(bool(p) for p in self.periodic))
        object.__setattr__(self, "lo", lo)

    @classmethod
    def cubic(cls, length: float, periodic=(True, True, True)) -> "Box":
        """A cubic box of edge ``length`` [length] with its lower corner at the origin."""
        return cls((length, length, length), periodic=tuple(periodic))

    @property
    def volume(self) -> float:
        """Volume [length^3]."""
        return float(np.prod(self.lengths))

    @property
    def hi(self) -> tuple:
        """Upper corner [length]."""
        return tuple(a + b for a, b in zip(self.lo, self.lengths))

    @property
    def L(self) -> np.ndarray:
        """Edge lengths as a float64 array (for kernels)."""
        return np.asarray(self.lengths, dtype=np.float64)

    @property
    def lo_array(self) -> np.ndarray:
        """Lower corner as a float64 array (for kernels)."""
        return np.asarray(self.lo, dtype=np.float64)

    @property
    def periodic_array(self) -> np.ndarray:
        """Periodic flags as a boolean array (for kernels)."""
        return np.asarray(self.periodic, dtype=np.bool_)

    def max_cutoff(self) -> float:
        """Largest interaction cut-off allowed: half the shortest periodic edge."""
        periodic_lengths = [L for L, p in zip(self.lengths, self.periodic) if p]
        return 0.5 * min(periodic_lengths) if periodic_lengths else float("inf")

    def minimum_image(self, dr: np.ndarray) -> np.ndarray:
        """Minimum-image separation vectors (NumPy; for analysis and tests)."""
        dr = np.array(dr, dtype=np.float64, copy=True)
        for d in range(3):
            if self.periodic[d]:
                dr[..., d] -= self.lengths[d] * np.rint(dr[..., d] / self.lengths[d])
        return dr

    def to_dict(self) -> dict:
        """Plain-data description (for input echo and checkpoints)."""
        return {"lengths": list(self.lengths), "periodic": list(self.periodic), "lo": list(self.lo)}
