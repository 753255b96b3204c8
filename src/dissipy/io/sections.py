"""The ``[output.<name>]`` sections of the built-in writers (pydantic models).

Each writer names its section (``Writer.section``); the input schema's ``[output]`` table is
assembled from them (:func:`dissipy.config.schema.output_model`).
"""

from typing import Literal

from ..input_types import NonNegInt, PosInt, PosReal, Strict, TypePair


class EverySection(Strict):
    """A writer that fires every ``every`` steps (0: off)."""

    every: NonNegInt = 0


class ThermoOutput(EverySection):
    """``thermo.csv``."""

    every: NonNegInt = 100


class TrajectoryOutput(EverySection):
    """``trajectory.gsd``."""

    every: NonNegInt = 1000


class CheckpointOutput(EverySection):
    """``checkpoint.h5`` (always also at the end and on interruption)."""


class RDFOutput(EverySection):
    """g(r) sampling into ``rdf.csv``."""

    r_max: PosReal | None = None         # [length]; default min(3 r_cut, half the box)
    bins: PosInt = 100
    types: TypePair | None = None        # a type pair; default all particles


class ProfilesOutput(EverySection):
    """Profiles binned along an axis, one ``profiles/profile_<step>.csv`` per output time."""

    axis: Literal["x", "y", "z"] = "x"
    bin_width: PosReal | None = None     # [length]; or:
    bins: PosInt | None = None           # number of bins over the box; default bin_width 1 r_c
