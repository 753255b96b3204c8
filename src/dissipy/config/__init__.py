"""Input files: the TOML schema, loading with ``--set`` overrides, units, building a Simulation.

>>> from dissipy.config import load_file, build_simulation   # doctest: +SKIP
>>> cfg = load_file("examples/groot_warren.toml", overrides=["run.steps=100"])
>>> sim = build_simulation(cfg)
"""

from .build import build_simulation, build_state
from .errors import ConfigError, Problem
from .loader import dumps_resolved, load_file, load_text
from ..units import UnitSystem

__all__ = ["load_file", "load_text", "build_simulation", "build_state", "dumps_resolved",
           "ConfigError", "Problem", "UnitSystem"]
