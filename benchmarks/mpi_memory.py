"""Peak resident memory per rank of a distributed run, split into a fixed and a per-particle part.

One measurement (run under ``mpiexec -n P``, ``NUMBA_NUM_THREADS=1``)::

    NUMBA_NUM_THREADS=1 mpiexec -n P python benchmarks/mpi_memory.py BOX [STEPS]

builds the bundled Groot-Warren fluid (``examples/groot_warren.toml``: density 3, Shardlow)
at a cubic box of edge ``BOX`` on P ranks (:func:`dissipy.config.build.build_simulation` with a
:class:`dissipy.parallel.Domain`, as ``dissipy run`` does), runs ``STEPS`` steps (default 3)
and prints one JSON line: per rank, the resident set (``VmRSS`` of ``/proc/self/status``)
after the imports and after the build, the peak (``VmHWM``) after the build and at the end,
and the number of rows the rank holds (owned and ghosts).

The table (default)::

    python benchmarks/mpi_memory.py [--ranks 1 2 4] [--boxes 40 48] [--steps 3]

runs one measurement per (P, BOX) in a fresh ``mpiexec`` (the peak only grows within a
process) and fits, for each P, the largest rank's peak as ``fixed + slope * N``: ``slope`` is
what one more particle of the system costs each rank (bytes per particle of the whole
system), ``slope * P`` what it costs the ranks together, ``fixed`` the interpreter, NumPy,
numba, MPI and the compiled kernels (also seen directly as the resident set after the
imports, before any particle exists). With memory O(N/P) the slope falls as 1/P; when every
rank builds the whole system it does not fall at all.

On a source tree whose numba cache is cold for large systems, the first measurement also
holds the compiler's memory (kernels chosen only at large N are compiled then): run the
table twice and keep the second.
"""

import argparse
import json
import os
import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).resolve()
EXAMPLE = HERE.parents[1] / "examples" / "groot_warren.toml"


def _status() -> dict:
    """``VmRSS`` and ``VmHWM`` of this process [bytes] (Linux ``/proc/self/status``)."""
    out = {}
    with open("/proc/self/status") as fh:
        for line in fh:
            key, _, value = line.partition(":")
            if key in ("VmRSS", "VmHWM"):
                out[key] = int(value.split()[0]) * 1024
    return out


def measure(box: float, steps: int) -> None:
    """One measurement on the ranks of ``mpiexec`` (module docstring); rank 0 prints it."""
    from dissipy.config.build import build_simulation
    from dissipy.config.loader import load_file
    from dissipy.parallel import Domain, world

    comm = world()
    imported = _status()["VmRSS"]
    cfg = load_file(str(EXAMPLE), [f"system.box={box!r}", "run.steps=10"])
    sim = build_simulation(cfg, domain=Domain(comm))
    built = _status()
    rows = int(sim.state.n)
    built_rows = int(getattr(sim.domain, "rows_built", rows))
    sim.run(steps)
    end = _status()
    mine = {"rank": comm.rank, "rss_imports": imported, "rss_built": built["VmRSS"],
            "hwm_built": built["VmHWM"], "hwm_end": end["VmHWM"], "rows": rows,
            "rows_built": built_rows}
    every = comm.gather(mine, root=0) if comm.size > 1 else [mine]
    if comm.rank == 0:
        print(json.dumps({"P": comm.size, "box": box, "N": int(sim.domain.n_global),
                          "steps": steps, "ranks": every}))


def _fit(points):
    """Least-squares line ``y = a + b x`` through ``points`` [(x, y)]: ``(a, b)``."""
    n = len(points)
    mx = sum(p[0] for p in points) / n
    my = sum(p[1] for p in points) / n
    sxx = sum((p[0] - mx) ** 2 for p in points)
    b = sum((p[0] - mx) * (p[1] - my) for p in points) / sxx if sxx else float("nan")
    return my - b * mx, b


def table(ranks, boxes, steps) -> None:
    """One fresh ``mpiexec`` per (P, BOX); print the measurements and the fits."""
    env = dict(os.environ, NUMBA_NUM_THREADS="1")
    mpiexec = str(Path(sys.executable).with_name("mpiexec"))
    rows = []
    for p in ranks:
        for box in boxes:
            cmd = [mpiexec, "-n", str(p), sys.executable, str(HERE), "--one", str(box),
                   "--steps", str(steps)]
            out = subprocess.run(cmd, env=env, check=True, capture_output=True, text=True)
            got = json.loads(out.stdout.strip().splitlines()[-1])
            rows.append(got)
            peak = max(r["hwm_end"] for r in got["ranks"])
            print(f"P={p} N={got['N']}: peak per rank after the build (MiB) "
                  f"{[round(r['hwm_built'] / 2**20, 1) for r in got['ranks']]}, at the end "
                  f"{[round(r['hwm_end'] / 2**20, 1) for r in got['ranks']]}, after imports "
                  f"{[round(r['rss_imports'] / 2**20, 1) for r in got['ranks']]}, rows held "
                  f"{[r['rows'] for r in got['ranks']]}, largest peak {peak / 2**20:.1f} MiB",
                  flush=True)
    print()
    print("Largest rank's peak = fixed + slope * N (slope: bytes per particle of the system, "
          "per rank), at the end of the build and after the steps:")
    print()
    print("| P | resident after imports (MiB) | build: fixed (MiB) | build: slope (B) | "
          "run: fixed (MiB) | run: slope (B) | run: slope x P (B) |")
    print("| --- | --- | --- | --- | --- | --- | --- |")
    for p in ranks:
        mine = [r for r in rows if r["P"] == p]
        fb, sb = _fit([(r["N"], max(x["hwm_built"] for x in r["ranks"])) for r in mine])
        fixed, slope = _fit([(r["N"], max(x["hwm_end"] for x in r["ranks"])) for r in mine])
        imports = max(x["rss_imports"] for r in mine for x in r["ranks"])
        print(f"| {p} | {imports / 2**20:.0f} | {fb / 2**20:.0f} | {sb:.0f} | "
              f"{fixed / 2**20:.0f} | {slope:.0f} | {slope * p:.0f} |")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--one", type=float, help="one measurement at this box edge (under mpiexec)")
    ap.add_argument("--ranks", type=int, nargs="+", default=[1, 2, 4])
    ap.add_argument("--boxes", type=float, nargs="+", default=[40.0, 48.0])
    ap.add_argument("--steps", type=int, default=3)
    args, rest = ap.parse_known_args()
    if args.one is None and rest:  # the short form: BOX [STEPS]
        args.one = float(rest[0])
        args.steps = int(rest[1]) if len(rest) > 1 else args.steps
    if args.one is not None:
        measure(args.one, args.steps)
    else:
        table(args.ranks, args.boxes, args.steps)


if __name__ == "__main__":
    main()
