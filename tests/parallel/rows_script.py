"""Run under ``mpiexec -n P`` (or alone, P = 1) by test_rows.py: for each input given, build
it (distributed where P > 1), record how many rows of the initial state each rank was given
(``Domain.rows_built``: the whole system when a rank builds it whole), run it and print one
JSON line on rank 0 with those counts, the final whole state (hashed) and a thermo series.

Usage: python rows_script.py STEPS SPEC [SPEC ...], SPEC = INPUT.toml[+KEY=VALUE ...]
"""

import hashlib
import json
import sys

import numpy as np

from dissipy.config.build import build_simulation
from dissipy.config.loader import load_file
from dissipy.parallel import Domain, world


def main():
    steps = int(sys.argv[1])
    comm = world()
    out = {}
    for spec in sys.argv[2:]:
        path, *overrides = spec.split("+")
        cfg = load_file(path, overrides)
        domain = Domain(comm) if comm.size > 1 else None
        sim = build_simulation(cfg, domain=domain)
        if domain is not None:
            rows = comm.allgather(int(domain.rows_built))
            n = int(domain.n_global)
        else:
            rows, n = [int(sim.state.n)], int(sim.state.n)
        series = []
        for _ in range(steps // 5):
            sim.run(5)
            th = sim.thermo()
            series.append([th.get(k) for k in ("E_pot", "E_kin", "pressure", "T_int")])
        state = sim.domain.gather(sim)[0] if domain is not None and comm.rank == 0 else (
            sim.state if domain is None else None)
        if domain is not None and comm.rank != 0:
            sim.domain.gather(sim)
        if comm.rank == 0:
            h = hashlib.sha256()
            for name in state.field_names():
                h.update(np.ascontiguousarray(getattr(state, name)).tobytes())
            out[spec] = {"state": h.hexdigest(), "thermo": repr(series), "n": n,
                         "rows_built": rows}
    if comm.rank == 0:
        print("RESULT " + json.dumps(out))


if __name__ == "__main__":
    main()
