"""Rank 0's memory and time for gathering the whole system at an output of particles.

Run under ``mpiexec -n P`` (``NUMBA_NUM_THREADS=1``): builds the bundled Groot-Warren example
at a box of ``BOX`` (default 32: 98 304 particles) on P ranks, runs 3 steps, then times one
:meth:`dissipy.parallel.Domain.gather` and records the peak of the memory Python allocates
during it on rank 0 (``tracemalloc``: NumPy arrays and pickled messages), printed beside
the size of the gathered arrays. Compare two source trees with ``PYTHONPATH=<tree>/src``.

    NUMBA_NUM_THREADS=1 mpiexec -n 2 python benchmarks/gather_memory.py [BOX]
"""

import sys
import time
import tracemalloc
from pathlib import Path

from dissipy.config.build import build_simulation
from dissipy.config.loader import load_file
from dissipy.parallel import Domain, world

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "groot_warren.toml"


def main(box: float) -> None:
    comm = world()
    cfg = load_file(str(EXAMPLE), [f"system.box={box!r}", "run.steps=10"])
    sim = build_simulation(cfg, domain=Domain(comm))
    sim.run(3)
    comm.barrier()
    tracemalloc.start()
    t = time.perf_counter()
    got = sim.domain.gather(sim)
    seconds = time.perf_counter() - t
    _, peak = tracemalloc.get_traced_memory()
    if comm.rank == 0:
        state, reference = got[0], got[1]
        whole = sum(getattr(state, f).nbytes for f in state.field_names()) + reference.nbytes
        print(f"N {state.n} on {comm.size} ranks: gathered arrays {whole / 2**20:.1f} MiB; "
              f"rank-0 peak during the gather {peak / 2**20:.1f} MiB ({peak / whole:.2f}x); "
              f"{seconds * 1e3:.0f} ms")


if __name__ == "__main__":
    main(float(sys.argv[1]) if len(sys.argv) > 1 else 32.0)
