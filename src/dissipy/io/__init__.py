"""Outputs and checkpoints: thermo CSV, GSD and XYZ trajectories, g(r), HDF5 checkpoints."""

from .checkpoint import Checkpoint, read_checkpoint, write_checkpoint
from .gsd_writer import GSDWriter
from .rdf_writer import RDFSampler
from .thermo_csv import ThermoWriter, read_thermo
from .xyz import XYZWriter

__all__ = ["Checkpoint", "read_checkpoint", "write_checkpoint", "GSDWriter", "ThermoWriter",
           "read_thermo", "XYZWriter", "RDFSampler"]
