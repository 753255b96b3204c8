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

DPDE schemes
------------
``dpde_shardlow``, ``dpde_metropolis`` and ``dpde_ser`` run DPD with energy conservation on
the same fluid as LAMMPS's ``"dpde"`` case (``lammps_peer.py``): a = 25, sigma = 3,
kappa = 1, r_c = 1, ideal state law with C_v = 10, T_kin = T_int = 1 at the start. During the
timed run the total energy ``sim.thermo()["E_total"]`` (kinetic + potential + internal) is
sampled every ``--sample-every`` steps (and at the start); the relative drift per step is
the least-squares slope of ``E / |E(0)|`` (``drift.fit_drift``). The run is done in chunks
of ``--sample-every`` steps; the time of the sampling calls (``sim.thermo()`` also
evaluates a configurational temperature, about one extra force evaluation) is measured
separately and *excluded* from ``atom_steps_per_s``; ``atom_steps_per_s_incl_sampling``
includes it. The dissipy-specific code is `build_dpde_simulation` and `total_energy`.

Examples
--------
    python benchmarks/dissipy_case.py --scheme vv --n 24000 --steps 200 --threads 1
    python benchmarks/dissipy_case.py --scheme dpde_shardlow --n 3000 --steps 1000 --warmup 250
"""

import argparse
import importlib.util
import json
import os
import resource
import sys
import time
from pathlib import Path

from drift import fit_drift, sample_every

DPDE_SCHEMES = {"dpde_shardlow": "DPDEShardlow", "dpde_metropolis": "DPDEMetropolis",
                "dpde_ser": "DPDESER", "dpde_metropolis_projected": "DPDEMetropolis"}
DPDE_DEFAULTS = {"kappa": 1.0, "cv": 10.0, "theta": 1.0}  # as lammps_peer.DPDE_DEFAULTS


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


def build_dpde_simulation(dp, scheme, n, dt, skin, seed, kappa=1.0, cv=10.0, theta=1.0,
                          domain=None):
    """Build the DPDE fluid with dissipy: the only dissipy-specific DPDE code with `total_energy`.

    Parameters
    ----------
    dp : module
        The imported ``dissipy`` package.
    scheme : {"dpde_shardlow", "dpde_metropolis", "dpde_metropolis_projected", "dpde_ser"}
        ``dp.dynamics.DPDEShardlow``, ``DPDEMetropolis`` (``_projected``: with the energy
        projection) or ``DPDESER``.
    n : int
        Number of particles (density 3).
    dt, skin : float
        Time step and neighbour-list skin.
    seed : int
        Seed for the initial state, the internal energies and the noise.
    kappa, cv, theta : float
        Heat conductivity parameter, heat capacity of the ideal state law, initial internal
        temperature (the kinetic one is 1).
    domain : dissipy.parallel.Domain, optional
        Split the run over MPI ranks (``mpi_scaling.py``).

    Returns
    -------
    dissipy.Simulation
    """
    importlib.import_module(dp.__name__ + ".statelaws")  # in case dissipy does not export it
    box = dp.Box.cubic((n / 3.0) ** (1.0 / 3.0))
    laws = dp.statelaws.StateLaws({"A": dp.statelaws.IdealLaw(cv)})
    thermostat = dp.forces.DPDEThermostat()
    thermostat.params[("A", "A")] = dict(sigma=3.0, kappa=kappa, r_cut=1.0)
    state = dp.random_state(box, n=n, types=["A"], temperature=1.0, seed=seed)
    dp.set_internal_temperature(state, laws, theta, seed=seed)
    soft = dp.forces.SoftRepulsion(types=["A"])
    soft.params[("A", "A")] = dict(a=25.0, r_cut=1.0)
    integrator = getattr(dp.dynamics, DPDE_SCHEMES[scheme])(
        timestep=dt, thermostat=thermostat, laws=laws,
        projection=scheme.endswith("_projected"))  # energy projection (the recommended set-up)
    return dp.Simulation(state, box, forces=[soft], integrator=integrator, seed=seed, skin=skin,
                         domain=domain)


def total_energy(sim):
    """Return the total energy (kinetic + potential + internal) of a DPDE simulation."""
    return float(sim.thermo()["E_total"])


def _internal_energy_check(sim):
    """Return a warning if ``E_total`` looks like ``E_pot + E_kin`` only (no internal part)."""
    th = sim.thermo()
    if "E_pot" in th and "E_kin" in th:
        rest = th["E_total"] - th["E_pot"] - th["E_kin"]
        if abs(rest) <= 1e-9 * max(abs(th["E_total"]), 1.0):
            return "E_total equals E_pot + E_kin: the internal energies seem to be left out"
    return None


def run_dpde(sim, steps, every):
    """Run `steps` timed steps in chunks of `every`, sampling the total energy after each.

    Returns
    -------
    seconds : float
        Wall time of the whole loop, sampling included.
    sampling : float
        Wall time of the sampling calls alone.
    samples : tuple of (list of int, list of float)
        Steps (from the start of the timed run) and total energies, the start included.
    """
    xs, es = [0], [total_energy(sim)]
    done, sampling = 0, 0.0
    start = time.perf_counter()
    while done < steps:
        chunk = min(every, steps - done)
        sim.run(chunk)
        done += chunk
        t0 = time.perf_counter()
        es.append(total_energy(sim))
        sampling += time.perf_counter() - t0
        xs.append(done)
    return time.perf_counter() - start, sampling, (xs, es)


def _peak_rss_bytes():
    """Return this process's peak resident set size in bytes."""
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024


def main(argv=None):
    """Parse the arguments, run the case and print its JSON record."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--scheme", choices=["vv", "shardlow", *DPDE_SCHEMES], default="vv")
    parser.add_argument("--n", type=int, default=3000)
    parser.add_argument("--steps", type=int, default=200)
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--dt", type=float, default=0.04)
    parser.add_argument("--skin", type=float, default=0.4)
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--warmup", type=int, default=20, help="untimed steps first (default 20)")
    parser.add_argument("--sample-every", type=int, default=20,
                        help="DPDE: total-energy sampling interval in steps (default 20)")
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

    dpde = args.scheme in DPDE_SCHEMES
    start = time.perf_counter()
    if dpde:
        try:
            sim = build_dpde_simulation(dp, args.scheme, args.n, args.dt, args.skin, args.seed,
                                        **DPDE_DEFAULTS)
        except Exception as error:  # the DPDE API may be missing or differ: say so clearly
            print(f"dissipy DPDE case {args.scheme} could not be built "
                  f"({type(error).__name__}: {error}); adapt build_dpde_simulation in "
                  f"benchmarks/dissipy_case.py to the dissipy DPDE API", file=sys.stderr)
            sys.exit(3)
    else:
        sim = build_simulation(dp, args.scheme, args.n, args.dt, args.skin, args.seed)
    sim.run(args.warmup)
    warmup_seconds = time.perf_counter() - start

    if dpde:
        every = sample_every(args.steps, args.sample_every)
        warning = _internal_energy_check(sim)
        total, sampling, (xs, es) = run_dpde(sim, args.steps, every)
        seconds = total - sampling
    else:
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
    if dpde:
        record.update(fit_drift(xs, es), drift_sample_every=every, sampling_seconds=sampling,
                      atom_steps_per_s_incl_sampling=args.n * args.steps / total,
                      equil_steps=args.warmup, dpde_params=dict(DPDE_DEFAULTS))
        for key in ("T_int", "T_int_harmonic", "E_internal"):
            if key in thermo:
                record[key] = float(thermo[key])
        if warning:
            record["warning"] = warning
    print(json.dumps(record))


if __name__ == "__main__":
    main()
