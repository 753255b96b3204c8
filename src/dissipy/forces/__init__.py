"""Pair forces (conservative styles), the DPD and DPDE thermostats and the generic pair loops."""

from .pair import PairForce, pair_style, pair_styles
from .dpde_thermostat import DPDEThermostat
from .parameters import TypePairParameters
from .styles.exp6 import Exp6
from .styles.lj import LennardJones
from .styles.soft import SoftRepulsion
from .styles.table import TabulatedPair, read_lammps_table
from .thermostat import DPDThermostat

__all__ = ["PairForce", "TypePairParameters", "SoftRepulsion", "LennardJones", "Exp6",
           "TabulatedPair", "read_lammps_table", "DPDThermostat", "DPDEThermostat", "pair_style",
           "pair_styles"]
