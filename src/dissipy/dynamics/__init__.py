"""Integrators: velocity Verlet, Groot–Warren, Shardlow S1, Peters, Langevin BAOAB, Euler–Maruyama."""

from .euler_maruyama import EulerMaruyama
from .integrators import (INTEGRATORS, GrootWarren, Integrator, LangevinBAOAB, PetersOU,
                          Shardlow, VelocityVerlet)

__all__ = ["Integrator", "VelocityVerlet", "GrootWarren", "Shardlow", "PetersOU",
           "LangevinBAOAB", "EulerMaruyama", "INTEGRATORS"]
