"""Time one dissipy case of the standard DPD fluid; print one JSON line. Run as a subprocess.

What is measured
----------------
The system is the one of ``lammps_peer.py``: density 3, a = 25, gamma = 4.5, kT = 1, r_c = 1,
m = 1, cubic periodic box of side ``(N / 3) ** (1 / 3)``, uniform random positions and
Maxwell-Boltzmann velocities. The simulation is first built and run for ``--warmup`` steps,
which compiles (or loads from numba's cache) every kernel and builds the first neighbour
list; then ``--steps`` steps are timed with ``time.perf_counter`` around ``sim.run``. Speed is
``atom_steps_per_s = N * steps / seconds``. Memory is this process's peak RSS,
``resource.getrusage(RUSAGE_SELF).ru_maxrss * 1024`` (Linux reports kB), taken at the end, so
it includes the interpreter, numba/LLVM and any compilation.

``NUMBA_NUM_THREADS`` (and the BLAS/OpenMP thread counts) are set from ``--threads`` before
numba or dissipy is imported. ``--baseline`` only imports dissipy and reports the peak RSS of
that bare process, which ``run.py`` subtracts to get bytes per particle.

Examples
--------
    python benchmarks/dissipy_case.py --scheme vv --n 24000 --steps 200 --threads 1
"""

import argparse
import importlib.util
import json
import os
import resource
import sys
import time
from pathlib import Path


def build_simulation(dp, scheme, n, dt, skin, seed):
    """Build the standard DPD fluid with dissipy: the only dissipy-specific code here.

    Parameters
    ----------
    dp : module
        The imported ``dissipy`` package.
    scheme : {"vv", "shardlow"}
        ``dp.dynamics.VelocityVerlet`` or ``dp.dynamics.Shardlow``.
    n : int
        Number of particles (density 3).
    dt, skin : float
        Time step and neighbour-list skin.
    seed : int
        Seed for the initial state and the thermostat noise.

    Returns
    -------
    dissipy.Simulation
    """
    box = dp.Box.cubic((n / 3.0) ** (1.0 / 3.0))
    state = dp.random_state(box, n=n, types=["A"], temperature=1.0, seed=seed)
    soft = dp.forces.SoftRepulsion(types=["A"])
    soft.params[("A", "A")] = dict(a=25.0, r_cut=1.0)
    thermostat = dp.forces.DPDThermostat(types=["A"], kT=1.0)
    thermostat.params[("A", "A")] = dict(gamma=4.5, r_cut=1.0)
    integrators = {"vv": dp.dynamics.VelocityVerlet, "shardlow": dp.dynamics.Shardlow}
    integrator = integrators[scheme](timestep=dt, thermostat=thermostat)
    return dp.Simulation(state, box, forces=[soft], integrator=integrator, seed=seed, skin=skin)


def _peak_rss_bytes():
    """Return this process's peak resident set size in bytes."""
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024


def main(argv=None):
    """Parse the arguments, run the case and print its JSON record."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--scheme", choices=["vv", "shardlow"], default="vv")
    parser.add_argument("--n", type=int, default=3000)
    parser.add_argument("--steps", type=int, default=200)
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--dt", type=float, default=0.04)
    parser.add_argument("--skin", type=float, default=0.4)
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--warmup", type=int, default=20, help="untimed steps first (default 20)")
    parser.add_argument("--baseline", action="store_true",
                        help="only import dissipy and report the peak RSS")
    args = parser.parse_args(argv)

    # Thread counts must be fixed before numba (imported by dissipy) starts.
    os.environ["NUMBA_NUM_THREADS"] = str(args.threads)
    for name in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ[name] = str(args.threads)
    if importlib.util.find_spec("dissipy") is None:  # not installed: use the checkout's src/
        sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "src"))
    import dissipy as dp

    record = {"code": "dissipy", "scheme": args.scheme, "n": args.n, "threads": args.threads}
    if args.baseline:
        record.update(code="dissipy-baseline", peak_rss_bytes=_peak_rss_bytes())
        print(json.dumps(record))
        return

    start = time.perf_counter()
    sim = build_simulation(dp, args.scheme, args.n, args.dt, args.skin, args.seed)
    sim.run(args.warmup)
    warmup_seconds = time.perf_counter() - start

    start = time.perf_counter()
    sim.run(args.steps)
    seconds = time.perf_counter() - start

    thermo = sim.thermo()
    held = sum(getattr(sim.state, f).nbytes for f in sim.state.field_names())
    held += sim.nlist.nbr.nbytes + sim.nlist.count.nbytes + sim.nlist.reference.nbytes
    held += sim.inv_mass.nbytes
    record.update(
        array_bytes_per_particle=held / args.n,
        atom_steps_per_s=args.n * args.steps / seconds,
        peak_rss_bytes=_peak_rss_bytes(),
        steps=args.steps,
        loop_seconds=seconds,
        warmup_seconds=warmup_seconds,
        T_kin=float(thermo["T_kin"]) if "T_kin" in thermo else None,
    )
    print(json.dumps(record))


if __name__ == "__main__":
    main()
