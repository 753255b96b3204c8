"""Smoothing kernels of SPH/SDPD in three dimensions (compact support ``r <= h``).

Each kernel ``W(r; h)`` is normalised, ``int_{R^3} W(|x|) dx = 1``, and enters through
``rho_i = sum_j m_j W(r_ij)`` (self term ``j = i`` included) and through

    grad_{q_i} W(r_ij) = W'(r_ij) e_ij = -F(r_ij) r_ij,   F(r) = -W'(r)/r >= 0,

with ``r_ij = q_i - q_j`` (the convention of :mod:`dissipy.sdpd`). With ``q = r/h``:

* Lucy (Lucy, Astron. J. 82, 1013 (1977)):
  ``W = 105/(16 pi h^3) (1 + 3q)(1 - q)^3``, ``F = 315/(4 pi h^5) (1 - q)^2``;
* Wendland C2 (Wendland, Adv. Comput. Math. 4, 389 (1995); Dehnen & Aly, MNRAS 425, 1068
  (2012)): ``W = 21/(2 pi h^3) (1 - q)^4 (1 + 4q)``, ``F = 210/(pi h^5) (1 - q)^3``;
* Wendland C4: ``W = 495/(32 pi h^3) (1 - q)^6 (1 + 6q + 35 q^2/3)``,
  ``F = 1155/(4 pi h^5) (1 - q)^5 (1 + 5q)``.

The smoothing length is usually chosen from the particle size: ``h = ratio * (m/rho_0)^(1/3)``
(:func:`smoothing_length`), so that a particle has about ``4 pi ratio^3 / 3`` neighbours
whatever its mass ``m = K m*`` (size consistency, Faure et al., Phys. Rev. E 94, 043305
(2016)).
"""

import math

import numba as nb
import numpy as np

from ..errors import InputError

LUCY, WENDLAND_C2, WENDLAND_C4 = 0, 1, 2
KERNELS = {"lucy": LUCY, "wendland_c2": WENDLAND_C2, "wendland_c4": WENDLAND_C4}


@nb.njit(cache=True, inline="always")
def kernel_w(kind, r, h):
    """``W(r; h)`` [1/length^3] (zero for ``r >= h``)."""
    if r >= h:
        return 0.0
    q = r / h
    a = 1.0 - q
    h3 = h * h * h
    if kind == LUCY:
        return 105.0 / (16.0 * math.pi * h3) * (1.0 + 3.0 * q) * a * a * a
    if kind == WENDLAND_C2:
        return 21.0 / (2.0 * math.pi * h3) * a * a * a * a * (1.0 + 4.0 * q)
    a3 = a * a * a
    return 495.0 / (32.0 * math.pi * h3) * a3 * a3 * (1.0 + 6.0 * q + 35.0 / 3.0 * q * q)


@nb.njit(cache=True, inline="always")
def kernel_f(kind, r, h):
    """``F(r; h) = -W'(r)/r`` [1/length^5] (zero for ``r >= h``)."""
    if r >= h:
        return 0.0
    q = r / h
    a = 1.0 - q
    h5 = h * h * h * h * h
    if kind == LUCY:
        return 315.0 / (4.0 * math.pi * h5) * a * a
    if kind == WENDLAND_C2:
        return 210.0 / (math.pi * h5) * a * a * a
    a5 = a * a * a * a * a
    return 1155.0 / (4.0 * math.pi * h5) * a5 * (1.0 + 5.0 * q)


def kernel_id(name: str, field: str = "kernel") -> int:
    """The kernel id of ``name`` (``'lucy'``, ``'wendland_c2'``, ``'wendland_c4'``)."""
    if name not in KERNELS:
        raise InputError(f"{field} = {name!r}: unknown smoothing kernel; valid: "
                         f"{sorted(KERNELS)}")
    return KERNELS[name]


def smoothing_length(mass: float, density: float, ratio: float = 2.5) -> float:
    """``h = ratio (m / rho_0)^(1/3)`` [length]: the support radius for particles of mass
    ``m`` [mass] in a fluid of density ``rho_0`` [mass/length^3].

    ``ratio`` is the support radius in units of the mean interparticle distance
    (2.5: about 65 neighbours).
    """
    for name, x in (("mass", mass), ("density", density), ("ratio", ratio)):
        if not (isinstance(x, (int, float)) and math.isfinite(x) and x > 0):
            raise InputError(f"smoothing_length: {name} = {x!r}; expected a finite number > 0")
    return float(ratio * (mass / density) ** (1.0 / 3.0))


# ------------------------------------------------------------------ NumPy references (tests)
def reference_w(name: str, r, h):
    """NumPy ``W(r; h)`` from the formulas of the module docstring."""
    r = np.asarray(r, dtype=float)
    q = np.clip(r / h, 0.0, 1.0)
    if name == "lucy":
        w = 105 / (16 * np.pi * h ** 3) * (1 + 3 * q) * (1 - q) ** 3
    elif name == "wendland_c2":
        w = 21 / (2 * np.pi * h ** 3) * (1 - q) ** 4 * (1 + 4 * q)
    else:
        w = 495 / (32 * np.pi * h ** 3) * (1 - q) ** 6 * (1 + 6 * q + 35 / 3 * q ** 2)
    return np.where(r < h, w, 0.0)
