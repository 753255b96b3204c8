"""Microscopic state laws of DPDE mesoparticles: entropy s(eps), temperature T(eps) = 1/s'(eps).

One law per particle type (:class:`StateLaws`), compiled into dense arrays that the kernels
evaluate through :mod:`.dispatch`: :class:`IdealLaw` (``T = eps / C_v``),
:class:`TabulatedLaw` (monotone cubic interpolation of a table ``eps(T)``) and
:class:`BoseEinsteinLaw` (quantum harmonic modes plus classical rotations), and
:class:`GriddedLaw`, either of the last two tabulated in ``ln eps`` at set-up to a stated
accuracy (evaluated at about the cost of the ideal law).
"""

from .base import StateLaw, StateLaws
from .bose_einstein import BoseEinsteinLaw, wavenumber_to_energy
from .gridded import GriddedLaw
from .ideal import IdealLaw
from .tabulated import TabulatedLaw

__all__ = ["BoseEinsteinLaw", "GriddedLaw", "IdealLaw", "StateLaw", "StateLaws", "TabulatedLaw",
           "wavenumber_to_energy"]
