"""Distributed runs over MPI: domain decomposition with the trajectory of one process.

:func:`world` is the communicator of the process (MPI under ``mpiexec``, else a single
process); :class:`Domain` splits a :class:`~dissipy.Simulation` over its ranks
(``Simulation(..., domain=Domain(world()))``). See :mod:`dissipy.parallel.domain` for why
the results are bit for bit those of one process on any number of ranks.
"""

from .comm import Comm, MPIComm, SerialComm, launched_by_mpi, world
from .decomposition import Decomposition, choose_rank_grid
from .domain import Domain, GlobalView

__all__ = ["Comm", "Decomposition", "Domain", "GlobalView", "MPIComm", "SerialComm",
           "choose_rank_grid", "launched_by_mpi", "world"]
