"""Shock and detonation waves: walls and pistons (:mod:`.walls`), profiles along the shock
axis (:mod:`.profiles`), shock analysis (front, shock speed, Rankine-Hugoniot jump
conditions: :mod:`.analysis`), Hugoniot predictions from an equation of state
(:mod:`.eos_hugoniot`), the Hugoniostat for steady Hugoniot states in a periodic cell
(:mod:`.hugoniostat`) and piston series (:mod:`.series`, ``dissipy hugoniot``)."""

from .hugoniostat import (HugoniotPoint, HugoniotReference, Hugoniostat, compress,
                          hugoniot_point)
from ..analysis.profiles import Profile, bin_profile
from ..dynamics.walls import Piston, Wall

__all__ = ["Piston", "Wall", "Profile", "bin_profile", "Hugoniostat", "HugoniotReference",
           "HugoniotPoint", "compress", "hugoniot_point"]
