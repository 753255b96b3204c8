"""Pair forces (conservative styles), the DPD thermostat and the generic pair loops."""

from .pair import PairForce, pair_style, pair_styles
from .parameters import TypePairParameters
from .styles.exp6 import *  # noqa: F401,F403  (registers Exp6 when defined)
from .styles.lj import LennardJones
from .styles.soft import SoftRepulsion
from .styles.table import *  # noqa: F401,F403  (registers TabulatedPair when defined)
from .thermostat import DPDThermostat

__all__ = ["PairForce", "TypePairParameters", "SoftRepulsion", "LennardJones", "DPDThermostat",
           "pair_style", "pair_styles"]
