"""Benchmark SPH and SDPD (issue 8): dissipy against LAMMPS on the same fluid, side by side.

What is run
-----------
A Tait "water-like" fluid in reduced units: reference density rho0 = 1, particle mass m = 1
(simple cubic lattice of spacing 1), sound speed c0 = 10, exponent 7 (LAMMPS's Tait law:
P = B [(rho/rho0)^7 - 1], B = c0^2 rho0 / 7), Lucy kernel of support radius h = 2.5 (80
neighbours on the lattice), dt = 0.01, neighbour skin 0.3, in a periodic cube of side L
(``--sides``, default 16 and 32: N = 4 096 and 32 768). Every particle starts on the lattice
with Maxwell-Boltzmann velocities at T = 1e-3 (total momentum zero); both codes start from the
*same* state: dissipy builds it (``dissipy.sdpd.fluid_state``, seed ``--seed``) and writes it
as a LAMMPS data file (``atom_style sph``: id, type, rho, esph = 0, cv, x, y, z; Velocities).

dissipy (``dissipy.sdpd``): ``Tait(density=1, sound_speed=10, exponent=7, heat_capacity=100,
kinetic_correction=False)`` (so the particle pressure is exactly LAMMPS's Tait law; the
heat capacity only sets how much the internal temperatures move), ``SDPDModel(2.5, ...,
kernel="lucy")``. The density is always the kernel sum rho_i = sum_j m W(r_ij) (self term
included), a pair loop of its own before the force loop.

Cases (``--schemes``):

* ``sph``: conservative SPH. dissipy ``SPH(dt, model)``: velocity Verlet of the energy
  formulation at fixed entropies (isentropic update of the internal energies).
  LAMMPS: ``atom_style sph``, ``fix sph`` (velocity Verlet; it also integrates rho and esph
  with their time derivatives), ``pair_style sph/taitwater`` with ``pair_coeff 1 1 1 10 0
  2.5``: the third coefficient is Monaghan's artificial viscosity nu, set to 0 here
  (nonzero, it adds a viscous term for approaching pairs).
* ``sdpd``: SDPD with viscosity eta = 1, zeta = 0 at T = 1e-3. dissipy ``SDPDShardlow(dt,
  model)``: energy formulation (per-particle internal energy and temperature), the SPH
  Verlet step followed by the sequential Shardlow-like pair sweep of the
  fluctuation/dissipation, which conserves energy and momentum pair by pair; forces are
  re-evaluated after the sweep. LAMMPS: ``pair_style sdpd/taitwater/isothermal 0.001 1.0
  SEED`` (temperature, viscosity mu = eta: its friction (5/3) mu m_i m_j F/(rho_i rho_j)
  (v_ij + e (e . v_ij)) is Espanol-Revenga's with zeta = 0), ``pair_coeff 1 1 1 10 2.5``,
  ``fix sph``: isothermal SDPD, conservative, dissipative and random forces together in the
  pair style, integrated by the velocity Verlet of ``fix sph`` (with its extrapolated
  velocity ``vest``). No ``fix rigid``: ``fix rigid/meso`` is for rigid bodies made of SPH
  particles; a fluid needs only ``fix sph``. These are different algorithms for the same
  physical job: LAMMPS has no energy-conserving SDPD (no internal energies, no pair sweep;
  its temperature is a fixed parameter); dissipy's scheme conserves the total energy.

How LAMMPS gets its density (``--lammps-density``, both by default, each a column):

* ``continuity``: the pair style alone. Both ``sph/taitwater`` and
  ``sdpd/taitwater/isothermal`` accumulate drho_i = sum_j m v_ij . grad W and ``fix sph``
  *integrates* the density (continuity equation); the data file gives rho_i(0), the same
  Lucy-summed lattice density as dissipy's (1.000603). One pair loop per step.
* ``rhosum``: ``pair_style hybrid/overlay sph/rhosum 1 <style>`` re-sums the density every
  step before the forces, as dissipy does; but ``sph/rhosum`` loops over a *full* list and,
  in this LAMMPS (22 Jul 2025), sums with a quadric kernel 2.154/h^3 (1 - r^2/h^2)^4, not
  Lucy (the Lucy lines are commented out in its source): the lattice density is then
  1.00329 instead of 1.00060 and the pressure 0.32 instead of 0.06. The forces stay Lucy.

Stability of dt = 0.01 (c0 dt / h = 0.04; checked at N = 4 096 with ``--steps 3000`` for sph
and ``--steps 1000`` for sdpd): dissipy SPH keeps its energy to ~4e-8 per particle (bounded
Verlet error) and both SDPD schemes keep T_kin at 1e-3. LAMMPS's conservative SPH with the
continuity density (nu = 0) is not stable over long runs at this dt: its kinetic temperature
is back at 1.2e-3 by step 1000, then grows exponentially (0.09 at step 3000, the energy up by
50 %); at dt = 0.005 it still grows (2.7e-3 at t = 30), at dt = 0.0025 it stays put. The
timed runs here (a few hundred steps) end before the growth matters. With ``rhosum`` its energy
drifts linearly (about +8e-10 per particle per step: the quadric density is not the Lucy
one the forces are the gradient of).

What is timed
-------------
Both codes first run ``--equil`` (10) untimed steps (dissipy compiles or loads its kernels
before them, and builds its first list). Then ``--steps`` steps are timed (default: about
``--seconds`` (1.5) of one-core time, from a rate guess); the total energy and the thermo
quantities are sampled every steps/10 steps. dissipy: ``time.perf_counter`` around the
``sim.run(chunk)`` calls; the ``sim.thermo()`` samples are timed apart and left out.
LAMMPS: its own ``Loop time`` of the timed ``run`` (its thermo output, every steps/10
steps, is inside and costs nothing measurable). Speed = N x steps / seconds (atom-steps per
second). One core = 1 numba thread (``NUMBA_NUM_THREADS=1``) vs 1 MPI rank; two cores = 2
threads vs 2 ranks (the MPICH wheel's ``mpirun``). Each case runs dissipy and the LAMMPS
variants interleaved, ``--repeats`` (2) times; the best repeat of each is kept: the machine
is shared with other jobs and single runs differ by up to 1.7x.

Memory: peak RSS of the dissipy process (``ru_maxrss``) and of each LAMMPS rank (GNU time,
summed over ranks); B/particle = (dissipy peak RSS - RSS of a bare ``import dissipy``) / N,
meaningful at the larger N only: the loaded kernels (tens of MiB) are in it. With two or
more ``--sides``, the marginal memory per particle of both codes, the slope of peak RSS
between the smallest and the largest N (:func:`marginal_bytes`), is printed and stored as
``marginal_bytes_per_particle``: what each further particle costs, the fixed part removed.

Physics sanity (printed per case, from the one-core runs): mean density at the end, mean
kinetic temperature over the timed samples (3N - 3 degrees of freedom in both codes), the
change of the total energy per particle over the timed run, dE/N = (E_end - E_start)/N, with
E = E_kin + sum of internal energies (dissipy: sum eps_i; LAMMPS: ``ke`` + sum esph, esph(0)
= 0; the pair styles tally no potential energy). SPH conserves E (up to the Verlet error) in
both codes; LAMMPS's isothermal SDPD does not conserve E (its heat bath is implicit), dissipy's
SDPD does. For SDPD T_kin should stay near 1e-3 in both.

``--breakdown`` (dissipy only) times the pieces of dissipy's step (density loop, force loop,
pair sweep, equation-of-state passes, list rebuilds, the rest: kicks and drift) with
``perf_counter`` wrappers around the kernels; LAMMPS's own split (Pair, Neigh, Comm, Modify)
of the timed run is always printed.

Examples
--------
    python benchmarks/sdpd.py                       # default: 2-3 minutes on 2 quiet cores
    python benchmarks/sdpd.py --quick               # N = 4096 only, one repeat: ~1 minute
    python benchmarks/sdpd.py --json benchmarks/results/sdpd.json
    python benchmarks/sdpd.py --only dissipy --breakdown --threads 1
    python benchmarks/sdpd.py --schemes sdpd --sides 16 --lammps-density continuity

The exit status is 1 if any case failed (the table and JSON are written all the same).
"""

import argparse
import json
import os
import platform
import re
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import ClassVar

import lammps_peer
import shock  # machine-load helpers (ForeignLoad, wait_quiet) and output helpers

HERE = Path(__file__).resolve()
RHO0, MASS, C0, EXPONENT, H = 1.0, 1.0, 10.0, 7.0, 2.5
CV, ETA, ZETA, TEMPERATURE = 100.0, 1.0, 0.0, 1e-3
DT, SKIN = 0.01, 0.3
SCHEMES = ("sph", "sdpd")
DENSITY_MODES = ("continuity", "rhosum")
SIDES, QUICK_SIDES = (16, 32), (16,)
PRIME_SIDE = 10                   # 1 000 particles: coloured grid, threaded kernels
#: one-core atom-steps/s guesses (this machine), only to choose step counts
RATE_GUESS = {"sph": 1.5e6, "sdpd": 1.8e5}
LAMMPS_STYLE = {"sph": "sph/taitwater", "sdpd": "sdpd/taitwater/isothermal"}


def n_particles(side):
    """Particles of the simple cubic lattice of spacing 1 in a cube of side `side`."""
    return round(side) ** 3


# ---------------------------------------------------------------------------------- dissipy
def _model():
    from dissipy.sdpd import SDPDModel, Tait

    eos = Tait(density=RHO0, sound_speed=C0, exponent=EXPONENT, heat_capacity=CV,
               kinetic_correction=False)
    return SDPDModel(H, {"F": eos}, viscosity={"eta": ETA, "zeta": ZETA}, kernel="lucy")


def _state(dp, side, seed):
    from dissipy.sdpd import fluid_state

    box = dp.Box([float(side)] * 3)
    model = _model()
    return box, model, fluid_state(box, model, RHO0, MASS, TEMPERATURE, seed=seed)


def write_lammps_data(side, seed, path):
    """Write the initial state of dissipy (`fluid_state`) as a LAMMPS ``atom_style sph`` file."""
    import numpy as np

    import dissipy as dp

    _, _, s = _state(dp, side, seed)
    order = np.argsort(s.tags, kind="stable")
    lines = [f"dissipy.sdpd.fluid_state side {side} seed {seed} T {TEMPERATURE!r}", "",
             f"{s.n} atoms", "1 atom types", ""]
    lines += [f"0.0 {float(side)!r} {a}lo {a}hi" for a in "xyz"]
    lines += ["", "Masses", "", f"1 {MASS!r}", "", "Atoms # sph", ""]
    for k in order:  # id type rho esph cv x y z
        x = s.positions[k]
        lines.append(f"{s.tags[k] + 1} 1 {float(s.density[k])!r} 0.0 1.0 "
                     f"{float(x[0])!r} {float(x[1])!r} {float(x[2])!r}")
    lines += ["", "Velocities", ""]
    for k in order:
        v = s.velocities[k]
        lines.append(f"{s.tags[k] + 1} {float(v[0])!r} {float(v[1])!r} {float(v[2])!r}")
    Path(path).write_text("\n".join(lines) + "\n")
    return {"n": int(s.n), "rho_initial_mean": float(s.density.mean()),
            "T_kin_initial": float((s.masses[:, None] * s.velocities ** 2).sum()
                                   / (3 * s.n - 3))}


class _Breakdown:
    """Seconds spent in the pieces of dissipy's SDPD step (``--breakdown``)."""

    PIECES: ClassVar[dict] = {
        "sdpd_density": "density", "sdpd_density_parallel": "density",
        "sdpd_forces": "forces", "sdpd_forces_parallel": "forces",
        "sdpd_sweep": "sweep", "sdpd_sweep_parallel": "sweep",
        "particle_state": "eos", "particle_entropy": "eos", "isentropic_energy": "eos"}

    def __init__(self, sim):
        import dissipy.sdpd.integrators as integ_mod

        self.seconds = {}
        for name, label in self.PIECES.items():
            setattr(integ_mod, name, self._wrap(getattr(integ_mod, name), label))
        sim.update_neighbors = self._wrap(sim.update_neighbors, "neighbour list")

    def _wrap(self, func, label):
        def timed(*a, **k):
            t0 = time.perf_counter()
            try:
                return func(*a, **k)
            finally:
                self.seconds[label] = self.seconds.get(label, 0.0) + time.perf_counter() - t0
        return timed

    def reset(self):
        self.seconds = {}


def dissipy_worker(args):
    """Run one dissipy case in this process (``--worker``); print one JSON line."""
    for name in ("NUMBA_NUM_THREADS", "OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS",
                 "MKL_NUM_THREADS"):
        os.environ[name] = str(args.threads)

    def rss():
        return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024

    import dissipy as dp

    if args.worker == "baseline":
        print(json.dumps({"code": "dissipy-baseline", "peak_rss_bytes": rss()}))
        return
    if args.worker == "data":
        print(json.dumps(write_lammps_data(args.side, args.seed, args.data)))
        return
    from dissipy.sdpd import SPH, SDPDShardlow

    n = n_particles(args.side)
    record = {"code": "dissipy", "variant": "sum", "scheme": args.scheme, "side": args.side,
              "n": n, "threads": args.threads}
    start = time.perf_counter()
    box, model, state = _state(dp, args.side, args.seed)
    integ = SPH(DT, model) if args.scheme == "sph" else SDPDShardlow(DT, model)
    sim = dp.Simulation(state, box, integrator=integ, seed=args.seed + 2, skin=SKIN)
    breakdown = _Breakdown(sim) if args.breakdown else None
    sim.run(args.equil)
    builds0 = sim.nlist.builds
    every = max(1, args.steps // 10)
    samples, run_s, sample_s, done = [], 0.0, 0.0, 0
    t = time.perf_counter()
    samples.append((sim.step, sim.thermo()))
    sample_s += time.perf_counter() - t
    setup_s = time.perf_counter() - start - sample_s
    if breakdown:
        breakdown.reset()
    while done < args.steps:
        chunk = min(every, args.steps - done)
        t0 = time.perf_counter()
        sim.run(chunk)
        t1 = time.perf_counter()
        kept = dict(breakdown.seconds) if breakdown else None
        samples.append((sim.step, sim.thermo()))
        if breakdown:  # the samples' equation-of-state passes are not part of the steps
            breakdown.seconds = kept
        sample_s += time.perf_counter() - t1
        run_s += t1 - t0
        done += chunk
    th = [s[1] for s in samples]
    e0, e1 = th[0]["E_total"], th[-1]["E_total"]
    record.update(
        atom_steps_per_s=n * args.steps / run_s, loop_seconds=run_s, steps=args.steps,
        equil_steps=args.equil, setup_seconds=setup_s, sampling_seconds=sample_s,
        peak_rss_bytes=rss(), neighbor_builds=sim.nlist.builds - builds0,
        threaded_kernels=bool(sim.nlist.threaded()),
        rho_mean=th[-1]["rho_mean"], T_kin_mean=sum(x["T_kin"] for x in th[1:]) / (len(th) - 1),
        T_kin_end=th[-1]["T_kin"], T_int_mean=sum(x["T_int"] for x in th[1:]) / (len(th) - 1),
        P_eos_mean=sum(x["P_eos"] for x in th[1:]) / (len(th) - 1),
        E_start=e0, E_end=e1, dE_per_particle=(e1 - e0) / n,
        max_abs_dE_per_particle=max(abs(x["E_total"] - e0) for x in th) / n,
        E_samples=[[s[0], s[1]["E_total"]] for s in samples],
    )
    if args.scheme == "sdpd":
        record.update(pair_moves=th[-1].get("pair_moves"),
                      rejection_rate=th[-1].get("rejection_rate"))
    if breakdown:
        parts = {k: v / args.steps for k, v in breakdown.seconds.items()}
        parts["rest (kicks, drift, checks)"] = max(0.0, run_s / args.steps - sum(parts.values()))
        record["breakdown_seconds_per_step"] = parts
    held = sum(getattr(sim.state, f).nbytes for f in sim.state.field_names())
    held += sim.nlist.nbr.nbytes + sim.nlist.count.nbytes + sim.nlist.reference.nbytes
    record["array_bytes_per_particle"] = held / n
    print(json.dumps(record))


def _worker_cmd(worker, args, scheme="sph", side=PRIME_SIDE, steps=0, threads=1, extra=()):
    return [sys.executable, str(HERE), "--worker", worker, "--scheme", scheme,
            "--side", str(side), "--steps", str(steps), "--equil", str(args.equil),
            "--threads", str(threads), "--seed", str(args.seed), *extra]


def _run_worker(cmd, timeout):
    try:
        done = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, check=False)
    except subprocess.TimeoutExpired:
        raise RuntimeError(f"dissipy worker timed out after {timeout} s")
    records = [line for line in done.stdout.splitlines() if line.startswith("{")]
    if done.returncode != 0 or not records:
        raise RuntimeError(f"dissipy worker exited with {done.returncode}:\n"
                           + shock._tail(done.stdout + "\n" + done.stderr))
    return json.loads(records[-1])


def run_dissipy(scheme, side, steps, threads, args):
    extra = ["--breakdown"] if args.breakdown else []
    return _run_worker(_worker_cmd("case", args, scheme, side, steps, threads, extra),
                       args.timeout)


# ---------------------------------------------------------------------------------- LAMMPS
def lammps_input(scheme, density, data, steps, equil, seed):
    """The LAMMPS input of one case (module docstring)."""
    style = LAMMPS_STYLE[scheme]
    if scheme == "sph":
        # rho0 c0 nu h: nu = 0 switches Monaghan's artificial viscosity off
        settings, coeff = style, f"{RHO0!r} {C0!r} 0.0 {H!r}"
    else:
        # T mu seed; rho0 c0 h
        settings, coeff = f"{style} {TEMPERATURE!r} {ETA!r} {seed}", f"{RHO0!r} {C0!r} {H!r}"
    if density == "rhosum":
        pair = (f"pair_style hybrid/overlay sph/rhosum 1 {settings}\n"
                f"pair_coeff 1 1 sph/rhosum {H!r}\n"
                f"pair_coeff 1 1 {style} {coeff}\n")
    elif density == "continuity":
        pair = f"pair_style {settings}\npair_coeff 1 1 {coeff}\n"
    else:
        raise ValueError(f"unknown LAMMPS density mode {density!r}")
    every = max(1, steps // 10)
    return (
        "units lj\natom_style sph\ndimension 3\nboundary p p p\nnewton on\n"
        f"read_data {data}\n"
        f"{pair}"
        f"neighbor {SKIN!r} bin\nneigh_modify every 1 delay 0 check yes\n"
        f"timestep {DT!r}\n"
        "fix integrate all sph\n"
        "compute rho all sph/rho/atom\ncompute e all sph/e/atom\n"
        "compute rhom all reduce ave c_rho\ncompute esum all reduce sum c_e\n"
        "variable etot equal ke+c_esum\n"
        "thermo_style custom step temp ke c_esum v_etot c_rhom press\n"
        "thermo_modify norm no format float %.15g\n"
        f"thermo {max(equil, 1)}\n"
        f"run {equil}\n"
        f"thermo {every}\n"
        f"run {steps}\n"
    )


_SECTION_RE = re.compile(r"^(Pair|Neigh|Comm|Output|Modify|Other)\s*\|.*\|\s*([0-9.]+)\s*$",
                         re.MULTILINE)


def lammps_breakdown(log):
    """``{section: percent}`` of LAMMPS's timing breakdown of the last run."""
    last = log.rsplit("MPI task timing breakdown", 1)[-1]
    return {name: float(pct) for name, pct in _SECTION_RE.findall(last)}


def run_lammps(scheme, density, side, steps, ranks, data, args):
    """Run one LAMMPS case; return its record (LammpsUnavailable, RuntimeError on failure)."""
    n = n_particles(side)
    work = Path(tempfile.mkdtemp(prefix="lammps-sdpd-"))
    try:
        log, peak, source = lammps_peer.execute(
            lammps_input(scheme, density, data, steps, args.equil, args.seed + 3), ranks, work,
            args.timeout, "in.sdpd")
        seconds, procs, done, atoms, mbytes, _ = lammps_peer._parse_log(log)
        if procs != ranks or atoms != n or done != steps:
            raise RuntimeError(f"LAMMPS ran {done} steps on {procs} procs with {atoms} atoms, "
                               f"asked for {steps}, {ranks} and {n}")
        rows = lammps_peer._parse_thermo(log)
        builds = [int(b) for b in re.findall(r"Neighbor list builds = (\d+)", log)]
        record = {"code": "lammps", "variant": density, "scheme": scheme, "side": side,
                  "n": n, "threads": ranks, "atom_steps_per_s": n * steps / seconds,
                  "loop_seconds": seconds, "steps": steps, "equil_steps": args.equil,
                  "peak_rss_bytes": peak, "memory_source": source,
                  "lammps_reported_bytes": mbytes * ranks * 2**20 if mbytes else None,
                  "neighbor_builds": builds[-1] if builds else None,
                  "lammps_breakdown_percent": lammps_breakdown(log),
                  "pair_style": LAMMPS_STYLE[scheme]}
        if rows:
            e0, e1 = rows[0]["v_etot"], rows[-1]["v_etot"]
            later = rows[1:] or rows
            record.update(rho_mean=rows[-1]["c_rhom"],
                          T_kin_mean=sum(r["Temp"] for r in later) / len(later),
                          T_kin_end=rows[-1]["Temp"], E_start=e0, E_end=e1,
                          dE_per_particle=(e1 - e0) / n,
                          max_abs_dE_per_particle=max(abs(r["v_etot"] - e0) for r in rows) / n,
                          pressure_mean=sum(r["Press"] for r in later) / len(later),
                          E_samples=[[int(r["Step"]), r["v_etot"]] for r in rows])
        return record
    finally:
        shutil.rmtree(work, ignore_errors=True)


# --------------------------------------------------------------------------------- driver
def marginal_bytes(results):
    """Memory per particle that grows with N: for each code, variant, scheme and core count
    run at two or more sides, ``(peak RSS(N_large) - peak RSS(N_small)) / (N_large -
    N_small)`` between the smallest and the largest N, stored as
    ``marginal_bytes_per_particle`` in the largest-N record and printed. The fixed part
    (interpreter, numba and the loaded kernels for dissipy; the MPI runtime for LAMMPS)
    cancels, which ``bytes_per_particle`` (above a bare import) does not do."""
    groups = {}
    for r in results:
        if r.get("peak_rss_bytes"):
            key = (r["code"], r["variant"], r["scheme"], r["threads"])
            groups.setdefault(key, []).append(r)
    for (code, variant, scheme, threads), rows in groups.items():
        if len({r["n"] for r in rows}) < 2:
            continue
        small, large = min(rows, key=lambda r: r["n"]), max(rows, key=lambda r: r["n"])
        slope = (large["peak_rss_bytes"] - small["peak_rss_bytes"]) / (large["n"] - small["n"])
        fixed = small["peak_rss_bytes"] - slope * small["n"]
        large["marginal_bytes_per_particle"] = slope
        large["fixed_rss_bytes"] = fixed
        print(f"memory {scheme:<5}{code + ('' if code == 'dissipy' else '/' + variant):<18} "
              f"{threads} core(s): {slope:.0f} B per particle between N = {small['n']} and "
              f"{large['n']} (fixed part {fixed / 2**20:.0f} MiB)", file=sys.stderr)


def default_steps(scheme, n, seconds):
    """About `seconds` of one-core time (RATE_GUESS), a multiple of 10, 20 to 5000 steps."""
    steps = seconds * RATE_GUESS[scheme] / n
    return int(min(5000, max(20, round(steps / 10) * 10)))


def failed(code, variant, scheme, side, threads, steps, error):
    status = "unavailable" if isinstance(error, lammps_peer.LammpsUnavailable) else "failed"
    return {"code": code, "variant": variant, "scheme": scheme, "side": side,
            "n": n_particles(side), "threads": threads, "steps": steps,
            "atom_steps_per_s": None, "peak_rss_bytes": None, "status": status,
            "error": shock._tail(str(error))}


def run_case(code, variant, scheme, side, steps, threads, data, args):
    before = shock.wait_quiet(args.quiet_wait) if args.quiet_wait > 0 else None
    start = time.perf_counter()
    load = shock.ForeignLoad()
    try:
        if code == "dissipy":
            record = run_dissipy(scheme, side, steps, threads, args)
        else:
            if data is None:
                raise RuntimeError("no LAMMPS data file (writing it with dissipy failed)")
            record = run_lammps(scheme, variant, side, steps, threads, data, args)
    except Exception as error:  # noqa: BLE001 - a failed case is reported, never fatal
        record = failed(code, variant, scheme, side, threads, steps, error)
    record["foreign_cores"] = load.cores()
    record["foreign_cores_before"] = before
    rate = record.get("atom_steps_per_s")
    label = f"{code}{'' if code == 'dissipy' else '/' + variant}"
    print(f"[{time.perf_counter() - start:6.1f} s] {scheme:<5}{label:<18} N={record['n']:<7}"
          f"{threads} {'thr' if code == 'dissipy' else 'rk '} {steps:>5} steps: "
          f"{f'{rate:.3e} atom-steps/s' if rate else record.get('status')}"
          f"  (other processes: {_fmt(record['foreign_cores'], 'f2')} cores)",
          file=sys.stderr, flush=True)
    return record


def best(records):
    rates = [x.get("atom_steps_per_s") for x in records]
    good = [r for r in records if r.get("atom_steps_per_s")]
    chosen = max(good, key=lambda r: r["atom_steps_per_s"]) if good else records[-1]
    return dict(chosen, repeat_rates=rates)


def _fmt(value, kind):
    if value is None:
        return "-"
    if kind == "rate":
        return f"{value:.2e}".replace("e+0", "e")
    if kind == "mib":
        return f"{value / 2**20:.0f}"
    if kind == "f2":
        return f"{value:.2f}"
    if kind == "ratio":
        return f"{value:.2f}"
    if kind == "sci":
        return f"{value:+.1e}".replace("e-0", "e-").replace("e+0", "e")
    return f"{value:.0f}"


def _rows(results):
    rows = {}
    for r in results:
        rows.setdefault((r["scheme"], r["n"], r["threads"]), {})[(r["code"], r["variant"])] = r
    return rows


def print_table(results, baseline, modes):
    head = (f"{'case':<6}{'N':>7}{'cores':>6}{'dissipy/s':>11}"
            + "".join(f"{'L-' + m[:4] + '/s':>11}{'d/L':>6}" for m in modes)
            + f"{'d MiB':>7}{'d B/p':>7}" + "".join(f"{'L-' + m[:4] + ' MiB':>12}" for m in modes)
            + f"{'builds d/L':>12}{'other':>7}")
    print(head + "\n" + "-" * len(head))
    for (scheme, n, cores), codes in _rows(results).items():
        d = codes.get(("dissipy", "sum"), {})
        rd = d.get("atom_steps_per_s")
        line = f"{scheme:<6}{n:>7}{cores:>6}{_fmt(rd, 'rate'):>11}"
        mems, builds, other = "", [_fmt(d.get("neighbor_builds"), "int")], [d.get("foreign_cores")]
        for m in modes:
            lr = codes.get(("lammps", m), {})
            rl = lr.get("atom_steps_per_s")
            line += f"{_fmt(rl, 'rate'):>11}{(_fmt(rd / rl, 'ratio') if rd and rl else '-'):>6}"
            mems += f"{_fmt(lr.get('peak_rss_bytes'), 'mib'):>12}"
            builds.append(_fmt(lr.get("neighbor_builds"), "int"))
            other.append(lr.get("foreign_cores"))
        worst = max((x for x in other if x is not None), default=None)
        line += (f"{_fmt(d.get('peak_rss_bytes'), 'mib'):>7}"
                 f"{_fmt(d.get('bytes_per_particle'), 'int'):>7}{mems}"
                 f"{'/'.join(builds):>12}{_fmt(worst, 'f2'):>7}")
        print(line)
    steps = sorted({(r["scheme"], r["n"], r["steps"]) for r in results if r.get("steps")})
    print("\nSpeeds: atom-steps/s of the timed run (after the untimed warm-up; dissipy's numba "
          "compilation/loading\nnot timed), best of repeats (the machine is shared: single runs "
          "are noisy); d/L = dissipy / LAMMPS;\ncores = numba threads (dissipy) = MPI ranks "
          "(LAMMPS); L-cont = LAMMPS density by the continuity equation\n(fix sph integrates "
          "drho), L-rhos = LAMMPS density re-summed every step (hybrid/overlay sph/rhosum 1,\n"
          "quadric kernel); dissipy always sums its density (Lucy). MiB = peak RSS (LAMMPS: "
          "summed over ranks);\nbuilds = neighbour-list builds in the timed run (dissipy / "
          "LAMMPS variants); other = most cores used by\nother processes during any of the "
          "row's runs (a 2-core row is disturbed unless ~0).")
    print("Timed steps: " + ", ".join(f"{s} N={n}: {k}" for s, n, k in steps) + ".")
    if baseline:
        print(f"d B/p = (dissipy peak RSS - {baseline / 2**20:.0f} MiB of a bare "
              "`import dissipy`) / N (meaningful at the larger N).")


def print_notes():
    print("\nWhat runs: sph = conservative SPH (dissipy SPH: energy formulation, density sum, "
          "isentropic update;\nLAMMPS pair sph/taitwater with artificial viscosity nu = 0, "
          "fix sph). sdpd = dissipy SDPDShardlow\n(energy formulation, eta = 1, zeta = 0, "
          "T = 1e-3, sequential Shardlow-like pair sweep, conserves energy)\nagainst LAMMPS "
          "pair sdpd/taitwater/isothermal 0.001 1.0 (isothermal SDPD: random + dissipative "
          "forces in\nthe pair style, velocity Verlet of fix sph; no fix rigid needed): "
          "different algorithms for the same\nphysical job (LAMMPS has no energy-conserving "
          "SDPD). LAMMPS's sph/rhosum sums with a quadric kernel,\nnot Lucy: its lattice "
          "density is 1.00329 against the Lucy 1.00060 of dissipy and of the data file.")


def print_sanity(results, modes):
    print("\nPhysics sanity (one-core runs; rho = mean density at the end, T_kin = mean kinetic "
          "temperature over\nthe timed samples, dE/N = (E_end - E_start) / N over the timed "
          "run, |dE|max/N = largest deviation):")
    for (scheme, n, cores), codes in _rows(results).items():
        if cores != min(r["threads"] for r in results):
            continue
        for key in [("dissipy", "sum")] + [("lammps", m) for m in modes]:
            r = codes.get(key)
            if not r or r.get("status"):
                continue
            name = "dissipy" if key[0] == "dissipy" else f"LAMMPS {key[1]}"
            extra = ""
            if key[0] == "dissipy" and scheme == "sdpd":
                extra = f", T_int {r['T_int_mean']:.5f}"
            if key[0] == "lammps" and scheme == "sdpd":
                extra = " (not conserved: isothermal)"
            print(f"  {scheme:<5} N={n:<6} {name:<18} rho {r['rho_mean']:.5f}, T_kin "
                  f"{r['T_kin_mean']:.5f}, dE/N {_fmt(r['dE_per_particle'], 'sci')}, |dE|max/N "
                  f"{_fmt(r['max_abs_dE_per_particle'], 'sci')} over {r['steps']} steps{extra}")
    split = [r for r in results if r.get("lammps_breakdown_percent")]
    if split:
        print("\nLAMMPS time split of the timed run (% Pair / Neigh / Comm / Modify):")
        for r in split:
            b = r["lammps_breakdown_percent"]
            print(f"  {r['scheme']:<5} N={r['n']:<6} {r['threads']} rk {r['variant']:<11}"
                  + " / ".join(f"{b.get(k, 0.0):.1f}" for k in ("Pair", "Neigh", "Comm", "Modify")))
    parts = [r for r in results if r.get("breakdown_seconds_per_step")]
    if parts:
        print("\ndissipy time per step and particle (ns), --breakdown:")
        for r in parts:
            b = r["breakdown_seconds_per_step"]
            print(f"  {r['scheme']:<5} N={r['n']:<6} {r['threads']} thr  "
                  + ", ".join(f"{k} {v / r['n'] * 1e9:.0f}" for k, v in b.items()))
    for r in results:
        if r.get("status"):
            label = r["code"] + ("" if r["code"] == "dissipy" else f" {r['variant']}")
            print(f"\n{label} {r['scheme']} N={r['n']} cores={r['threads']}: {r['status']}\n"
                  f"{shock._indent(r.get('error', ''))}")


def markdown_table(results, modes):
    cols = " | ".join(f"LAMMPS {m} atom-steps/s | dissipy / LAMMPS {m}" for m in modes)
    lines = [f"| case | N | cores | dissipy atom-steps/s | {cols} | dissipy peak RSS MiB | "
             "dissipy B/particle | " + " | ".join(f"LAMMPS {m} peak RSS MiB" for m in modes)
             + " |", "|---" * (6 + 3 * len(modes)) + "|"]
    for (scheme, n, cores), codes in _rows(results).items():
        d = codes.get(("dissipy", "sum"), {})
        rd = d.get("atom_steps_per_s")
        cells = [scheme, str(n), str(cores), _fmt(rd, "rate")]
        for m in modes:
            rl = codes.get(("lammps", m), {}).get("atom_steps_per_s")
            cells += [_fmt(rl, "rate"), _fmt(rd / rl, "ratio") if rd and rl else "-"]
        cells += [_fmt(d.get("peak_rss_bytes"), "mib"), _fmt(d.get("bytes_per_particle"), "int")]
        cells += [_fmt(codes.get(("lammps", m), {}).get("peak_rss_bytes"), "mib") for m in modes]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def parse_args(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--schemes", nargs="+", choices=SCHEMES, default=list(SCHEMES))
    p.add_argument("--sides", type=int, nargs="+", default=None,
                   help="cube sides (N = side^3; default 16 32: N = 4096 and 32768)")
    p.add_argument("--threads", type=int, nargs="+", default=[1, 2],
                   help="numba threads = MPI ranks (default 1 2)")
    p.add_argument("--lammps-density", nargs="+", choices=DENSITY_MODES,
                   default=list(DENSITY_MODES), help="LAMMPS density variants (default both)")
    p.add_argument("--steps", type=int, default=None,
                   help="timed steps of every case (default: from --seconds)")
    p.add_argument("--seconds", type=float, default=None,
                   help="target one-core seconds of a timed run (default 1.5; --quick 1)")
    p.add_argument("--equil", type=int, default=10, help="untimed steps first (default 10)")
    p.add_argument("--repeats", type=int, default=None,
                   help="best of K interleaved repeats (default 2; --quick 1)")
    p.add_argument("--quick", action="store_true", help="N = 4096 only, one repeat, ~1 minute")
    p.add_argument("--only", choices=["dissipy", "lammps"], help="run one code only")
    p.add_argument("--breakdown", action="store_true",
                   help="time the pieces of dissipy's step (density, forces, sweep, ...)")
    p.add_argument("--json", type=Path, help="write the records (a JSON object) to this file")
    p.add_argument("--markdown", type=Path, help="write the table as Markdown to this file")
    p.add_argument("--quiet-wait", type=float, default=0.0,
                   help="before each run, wait up to this many seconds until other processes "
                        "use under 0.15 cores (default 0: no wait)")
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--timeout", type=float, default=600.0, help="seconds per run")
    # internal: one dissipy run in this process
    p.add_argument("--worker", choices=["case", "baseline", "data"], help=argparse.SUPPRESS)
    p.add_argument("--scheme", choices=SCHEMES, default="sph", help=argparse.SUPPRESS)
    p.add_argument("--side", type=int, default=PRIME_SIDE, help=argparse.SUPPRESS)
    p.add_argument("--data", type=Path, help=argparse.SUPPRESS)
    args = p.parse_args(argv)
    if args.worker:
        args.threads = args.threads[0]
        args.steps = args.steps or 0
        return args
    args.sides = args.sides or list(QUICK_SIDES if args.quick else SIDES)
    args.seconds = args.seconds or (1.0 if args.quick else 1.5)
    args.repeats = args.repeats or (1 if args.quick else 2)
    return args


def _git_revision():
    """``HEAD`` of the checkout this script runs from, with ``+dirty`` if ``src/`` has changes."""
    root = HERE.parent.parent
    try:
        head = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=root, text=True,
                              capture_output=True, timeout=30, check=False).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--", "src"], cwd=root,
                               text=True, capture_output=True, timeout=30,
                               check=False).stdout.strip()
    except (OSError, subprocess.TimeoutExpired):
        return None
    return (head + ("+dirty" if dirty else "")) or None


def main(argv=None):
    args = parse_args(argv)
    if args.worker:
        dissipy_worker(args)
        return 0
    started = time.perf_counter()
    codes = ["dissipy", "lammps"] if args.only is None else [args.only]
    if "lammps" in codes and not lammps_peer.lammps_available():
        print("LAMMPS is not available (pip install 'lammps[mpi]'): dissipy only",
              file=sys.stderr)
        codes = [c for c in codes if c != "lammps"]
    modes = list(args.lammps_density) if "lammps" in codes else []
    baseline = None
    if "dissipy" in codes:  # fill numba's cache, so that no timed run pays for compilation
        try:
            for scheme in args.schemes:
                _run_worker(_worker_cmd("case", args, scheme, PRIME_SIDE, 2, max(args.threads)),
                            args.timeout)
            baseline = _run_worker(_worker_cmd("baseline", args), args.timeout)["peak_rss_bytes"]
        except RuntimeError as error:
            print(f"dissipy: priming failed:\n{shock._indent(str(error))}", file=sys.stderr)
    work = Path(tempfile.mkdtemp(prefix="sdpd-bench-"))
    data = {}
    try:
        if "lammps" in codes:
            for side in args.sides:
                path = work / f"data.side{side}"
                try:
                    _run_worker(_worker_cmd("data", args, side=side,
                                            extra=["--data", str(path)]), args.timeout)
                    data[side] = str(path)
                except RuntimeError as error:
                    print(f"writing the LAMMPS data file (side {side}) failed:\n"
                          f"{shock._indent(str(error))}", file=sys.stderr)
                    data[side] = None
        plan = ([("dissipy", "sum")] if "dissipy" in codes else []) + \
            [("lammps", m) for m in modes]
        results = []
        for scheme in args.schemes:
            for side in args.sides:
                n = n_particles(side)
                steps = args.steps or default_steps(scheme, n, args.seconds)
                for threads in args.threads:
                    runs = {key: [] for key in plan}
                    for _ in range(args.repeats):
                        for code, variant in plan:
                            runs[(code, variant)].append(run_case(
                                code, variant, scheme, side, steps, threads, data.get(side),
                                args))
                    results += [best(runs[key]) for key in plan]
    finally:
        shutil.rmtree(work, ignore_errors=True)
    for r in results:
        if r["code"] == "dissipy" and baseline and r.get("peak_rss_bytes"):
            r["bytes_per_particle"] = (r["peak_rss_bytes"] - baseline) / r["n"]
    marginal_bytes(results)
    print()
    print_table(results, baseline, modes)
    print_notes()
    print_sanity(results, modes)
    total = time.perf_counter() - started
    print(f"\nTotal wall time {total:.0f} s.")
    meta = {"machine": shock._cpu_model(), "cores": os.cpu_count(), "git": _git_revision(),
            "python": platform.python_version(), "date": time.strftime("%Y-%m-%d"),
            "rho0": RHO0, "mass": MASS, "sound_speed": C0, "exponent": EXPONENT,
            "support_radius": H, "kernel": "lucy", "heat_capacity": CV, "eta": ETA,
            "zeta": ZETA, "temperature": TEMPERATURE, "dt": DT, "skin": SKIN,
            "equil_steps": args.equil, "repeats": args.repeats, "baseline_rss_bytes": baseline,
            "wall_seconds": total, "command": " ".join(sys.argv)}
    if args.json:
        args.json.write_text(json.dumps({"meta": meta, "records": results}, indent=1) + "\n")
    if args.markdown:
        args.markdown.write_text(markdown_table(results, modes))
    return 1 if any(r.get("status") for r in results) else 0


if __name__ == "__main__":
    sys.exit(main())
