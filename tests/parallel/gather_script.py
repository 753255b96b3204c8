"""Run under ``mpiexec -n P`` by test_mpi.py: one ``dissipy run`` of an input (through
:func:`dissipy.runner_mpi.start`) with every gather of the whole system on rank 0 counted
(:meth:`dissipy.parallel.Domain.gather`) and every domain attached (one per distributed
simulation: the run's, and the fill's equilibration when it is split too); rank 0 prints
``GATHERS <count>`` and ``ATTACHES <count>``.

Usage: python gather_script.py INPUT OUTPUT_DIR [KEY=VALUE ...]
"""

import sys

from dissipy import runner_mpi
from dissipy.config.loader import load_file
from dissipy.parallel import Domain, world

count = 0
attaches = 0
gather = Domain.gather
attach = Domain.attach


def counted(self, sim, extra=None):
    global count
    count += 1
    return gather(self, sim, extra)


def counted_attach(self, sim):
    global attaches
    attaches += 1
    return attach(self, sim)


Domain.gather = counted
Domain.attach = counted_attach
comm = world()
result = runner_mpi.start(load_file(sys.argv[1], sys.argv[3:]), comm, sys.argv[2])
if comm.rank == 0:
    print(result.message)
    print(f"GATHERS {count}")
    print(f"ATTACHES {attaches}")
sys.exit(result.exit_code)
