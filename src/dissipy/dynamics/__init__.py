"""Integrators: velocity Verlet, Groot–Warren, Shardlow S1, Peters, Langevin BAOAB,
Euler–Maruyama, and the DPDE schemes (Shardlow-like, Metropolized, SER, velocity Verlet)."""

from .dpde import DPDE_INTEGRATORS, DPDEMetropolis, DPDESER, DPDEShardlow, DPDEVerlet
from .euler_maruyama import EulerMaruyama
from .integrators import (INTEGRATORS, GrootWarren, Integrator, LangevinBAOAB, PetersOU,
                          Shardlow, VelocityVerlet)

INTEGRATORS.update({cls.name: cls for cls in DPDE_INTEGRATORS})

__all__ = ["Integrator", "VelocityVerlet", "GrootWarren", "Shardlow", "PetersOU",
           "LangevinBAOAB", "EulerMaruyama", "DPDEShardlow", "DPDEMetropolis", "DPDESER",
           "DPDEVerlet", "INTEGRATORS"]
