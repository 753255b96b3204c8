"""Distributed (MPI) scaling of dissipy beside LAMMPS on the standard DPD fluid, 1 and 2 ranks.

What is measured
----------------
The fluid of ``lammps_peer.py`` / ``run.py``: density 3, a = 25, gamma = 4.5 (sigma = 3),
kT = 1, r_c = 1, m = 1, dt = 0.04, skin 0.4, cubic periodic box; velocity Verlet and
Shardlow, at N = 98 304 (box 32) and N = 24 000 (box 20). For every case this one invocation
runs, interleaved for ``--repeats`` rounds (these machines are noisy; the best repeat of each
is kept):

* dissipy on 1 and on 2 ranks: ``mpiexec -n P <python> mpi_scaling.py --worker ...`` with
  ``NUMBA_NUM_THREADS = 1`` (one numba thread per rank). The worker builds the simulation
  from ``examples/groot_warren.toml`` with ``system.box`` and ``dynamics.integrator``
  overridden (every rank builds the whole state; with P > 1 a ``dissipy.parallel.Domain``
  keeps each rank's pencils), runs ``--warmup`` untimed steps (kernels compiled or loaded
  from numba's cache, first neighbour list, particles distributed), then times
  ``sim.run(steps)`` between two barriers. The loop time is the largest over the ranks.
  Rank 0 prints one JSON line with the per-rank figures.
* LAMMPS on 1 and 2 MPI ranks (``lammps_peer.run_lammps``): time from its own ``Loop time``
  line of the timed run.

Speeds are particle-steps per second, N x steps / seconds.

Halo traffic and time share (2 ranks)
-------------------------------------
``Domain.bytes_sent`` / ``messages_sent`` over the timed steps, divided by the steps, per
rank. The worker wraps three methods of its own ``Domain`` instance with timers (nothing
in dissipy is changed): ``exchange`` (the halo exchange after every colour: packing,
``Isend``/``Irecv``/``Waitall``, unpacking; it includes the time spent waiting for the
slower neighbour, i.e. load imbalance), ``reduce_parts`` (the allgather of the per-task
partial sums and their sum in task order, once per force evaluation) and
``needs_rebuild`` + ``rebuild`` (the rebuild test, an allreduce every step, and the
migration plus list rebuild). Their shares of the timed loop are reported.

Scaling model (``--model`` only, or at the end of every run)
------------------------------------------------------------
For 64 to 4096 ranks with 10^6 particles each in a cubic global box, the exact pencil
traffic of one rank is counted with ``dissipy.parallel.Decomposition`` and the colouring
of ``dissipy.neighbor.cells`` on a representative periodic 6 x 6 block of ranks with the per-rank
block of pencils (the same rules as ``Domain.attach``); the time per step is the measured
one-rank compute time per particle (N = 98 304) plus messages x latency plus bytes /
bandwidth plus the allgather of per-task partial sums, whose cost is measured here for the
total task count (it grows with the number of ranks). See ``docs/performance.md``.

Examples
--------
    python benchmarks/mpi_scaling.py             # full: 2 schemes x 2 sizes, 2 repeats (~10 min)
    python benchmarks/mpi_scaling.py --quick     # N = 24 000 only, few steps, 1 repeat
    python benchmarks/mpi_scaling.py --model     # only the scaling model (needs the JSON)
    python benchmarks/mpi_scaling.py --n 98304 --schemes dpde_shardlow dpde_metropolis dpde_ser

DPDE schemes (``--schemes dpde_...``): the DPDE fluid of ``run.py --dpde``
(``dissipy_case.build_dpde_simulation``: sigma = 3, kappa = 1, ideal law C_v = 10,
T_kin = T_int = 1 at the start) against LAMMPS's Shardlow-like DPDE (``lammps_peer`` scheme
``"dpde"``: ``dpd/fdt/energy`` + ``fix shardlow`` + ``fix eos/cv``), the scheme a LAMMPS user
would run instead; the peer runs once per DPDE scheme (not shared between them). They are
left out of the scaling model.
"""

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
RESULTS = HERE / "results" / "mpi_scaling.json"
CONFIG = ROOT / "examples" / "groot_warren.toml"
INTEGRATOR = {"vv": "velocity_verlet", "shardlow": "shardlow", "dpde_shardlow": "dpde_shardlow",
              "dpde_metropolis": "dpde_metropolis", "dpde_ser": "dpde_ser"}
#: the schemes of the weak-scaling model (the DPDE ones are measured, not modelled)
MODELLED = ("vv", "shardlow")
BOXES = {98304: 32, 24000: 20}  # N = 3 box^3


def _tail(text, lines=15):
    """Return the last `lines` non-empty lines of `text` (import-free copy of run._tail)."""
    return "\n".join([x for x in text.strip().splitlines() if x.strip()][-lines:])


# ----------------------------------------------------------------------------- worker
def worker(args):
    """One dissipy case under ``mpiexec``: build, warm up, time; rank 0 prints JSON."""
    import importlib.util
    if importlib.util.find_spec("dissipy") is None:
        sys.path.insert(0, str(ROOT / "src"))
    from dissipy.config.build import build_simulation
    from dissipy.config.loader import load_file
    from dissipy.parallel import Domain, world

    comm = world()
    overrides = [f"system.box={args.box}", f"run.steps={args.steps}",
                 f"dynamics.integrator={INTEGRATOR[args.scheme]}", f"neighbor.skin={args.skin}",
                 f"dynamics.timestep={args.dt}"]
    t0 = time.perf_counter()
    domain = Domain(comm) if comm.size > 1 else None
    if args.scheme.startswith("dpde"):  # the DPDE fluid of run.py and its LAMMPS peer
        import dissipy
        sys.path.insert(0, str(HERE))
        from dissipy_case import build_dpde_simulation
        sim = build_dpde_simulation(dissipy, args.scheme, 3 * args.box ** 3, args.dt,
                                    args.skin, 1, domain=domain)
    else:
        sim = build_simulation(load_file(str(CONFIG), overrides), domain=domain)
    sim.run(args.warmup)
    warmup_seconds = time.perf_counter() - t0
    dom = sim.domain
    timers = {"exchange": 0.0, "reduce_parts": 0.0, "rebuild": 0.0}
    calls = {"exchange": 0, "reduce_parts": 0, "rebuild": 0}
    allgather_bytes = [0]
    if dom is not None:
        def timed(name, fn, count_parts=False):
            def wrapper(*a, **k):
                if count_parts:  # this rank's contribution to the allgather
                    allgather_bytes[0] += sum(p[0].nbytes + p[1].nbytes + p[2].nbytes
                                              for p in a[0])
                start = time.perf_counter()
                try:
                    return fn(*a, **k)
                finally:
                    timers[name] += time.perf_counter() - start
                    calls[name] += 1
            return wrapper
        dom.exchange = timed("exchange", dom.exchange)
        dom.reduce_parts = timed("reduce_parts", dom.reduce_parts, count_parts=True)
        dom.needs_rebuild = timed("rebuild", dom.needs_rebuild)
        dom.rebuild = timed("rebuild", dom.rebuild)
        bytes0, msgs0 = dom.bytes_sent, dom.messages_sent
    builds0 = getattr(sim.nlist, "builds", None)
    if dom is not None:
        comm.barrier()
    start = time.perf_counter()
    sim.run(args.steps)
    if dom is not None:
        comm.barrier()
    seconds = time.perf_counter() - start
    n = dom.n_global if dom is not None else sim.state.n
    mine = {"rank": comm.rank, "seconds": seconds, "warmup_seconds": warmup_seconds,
            "local_rows": int(sim.state.n),
            "owned": int(dom.owned.sum()) if dom is not None else int(sim.state.n)}
    if dom is not None:
        steps = args.steps
        mine.update(
            halo_bytes_per_step=(dom.bytes_sent - bytes0) / steps,
            halo_messages_per_step=(dom.messages_sent - msgs0) / steps,
            exchange_calls_per_step=calls["exchange"] / steps,
            force_evaluations_per_step=calls["reduce_parts"] / steps,
            allgather_bytes_contributed_per_step=allgather_bytes[0] / steps,
            exchange_seconds=timers["exchange"], reduce_parts_seconds=timers["reduce_parts"],
            rebuild_seconds=timers["rebuild"])
    ranks = comm.gather(mine, root=0) if dom is not None else [mine]
    if comm.rank != 0:
        return
    loop = max(r["seconds"] for r in ranks)
    record = {"code": "dissipy", "scheme": args.scheme, "n": int(n), "box": args.box,
              "ranks": comm.size, "steps": args.steps, "loop_seconds": loop,
              "atom_steps_per_s": n * args.steps / loop, "per_rank": ranks}
    if builds0 is not None:
        record["list_builds"] = int(sim.nlist.builds - builds0)
    if dom is not None:
        d = dom.decomp
        record.update(grid=list(d.grid), ncell=[d.nx, d.ny, d.nz],
                      ntasks=int(dom.task_cells.shape[0]), ncolours=int(dom.ncolours))
        for key in ("exchange", "reduce_parts", "rebuild"):
            record[f"{key}_share"] = max(r[f"{key}_seconds"] / r["seconds"] for r in ranks)
    print(json.dumps(record), flush=True)


# ----------------------------------------------------------------------------- driver
def mpiexec():
    """The ``mpiexec`` next to this Python (the MPICH wheel's), else the one on PATH."""
    beside = Path(sys.executable).parent / "mpiexec"
    return str(beside) if beside.exists() else "mpiexec"


def run_dissipy(scheme, n, steps, ranks, args, warmup=None):
    """Launch one dissipy case on `ranks` ranks; return rank 0's record (or a failure)."""
    load = os.getloadavg()[0]
    cmd = [mpiexec(), "-n", str(ranks), sys.executable, str(Path(__file__).resolve()),
           "--worker", "--scheme", scheme, "--box", str(BOXES.get(n, round((n / 3) ** (1 / 3)))),
           "--steps", str(steps), "--warmup", str(args.warmup if warmup is None else warmup),
           "--dt", str(args.dt), "--skin", str(args.skin)]
    env = dict(os.environ, NUMBA_NUM_THREADS="1", OMP_NUM_THREADS="1",
               OPENBLAS_NUM_THREADS="1", MKL_NUM_THREADS="1")
    try:
        done = subprocess.run(cmd, capture_output=True, text=True, timeout=args.timeout,
                              env=env, cwd=ROOT)
        lines = [x for x in done.stdout.splitlines() if x.startswith("{")]
        if done.returncode != 0 or not lines:
            raise RuntimeError(f"exit {done.returncode}:\n{_tail(done.stdout + done.stderr)}")
        return dict(json.loads(lines[-1]), load_before=load, load_after=os.getloadavg()[0])
    except (RuntimeError, subprocess.TimeoutExpired) as error:
        return {"code": "dissipy", "scheme": scheme, "n": n, "ranks": ranks,
                "atom_steps_per_s": None, "status": "failed", "error": str(error)}


def run_lammps(scheme, n, steps, ranks, args):
    """One LAMMPS case through ``lammps_peer.run_lammps``; a failure is recorded, not raised."""
    sys.path.insert(0, str(HERE))
    import lammps_peer
    load = os.getloadavg()[0]
    try:
        peer = "dpde" if scheme.startswith("dpde") else scheme  # LAMMPS's Shardlow-like DPDE
        rec = lammps_peer.run_lammps(peer, n, steps, dt=args.dt, skin=args.skin, ranks=ranks,
                                     equil_steps=args.lammps_equil, timeout=args.timeout)
        return dict(rec, ranks=ranks, load_before=load, load_after=os.getloadavg()[0])
    except Exception as error:  # noqa: BLE001 (reported in the table and JSON)
        return {"code": "lammps", "scheme": scheme, "n": n, "ranks": ranks,
                "atom_steps_per_s": None, "status": "failed", "error": str(error)[-1500:]}


def best(records):
    good = [r for r in records if r.get("atom_steps_per_s")]
    return max(good, key=lambda r: r["atom_steps_per_s"]) if good else records[-1]


def _rate(x):
    return "-" if not x else f"{x:.2e}".replace("e+0", "e")


def _ratio(a, b):
    return f"{a / b:.2f}" if a and b else "-"


def print_table(cases):
    head = (f"{'case':<10}{'N':>8}{'dsp 1r':>10}{'dsp 2r':>10}{'speed-up':>9}"
            f"{'LMP 1r':>10}{'LMP 2r':>10}{'dsp2/LMP2':>10}")
    print("\n" + head + "\n" + "-" * len(head))
    for c in cases:
        d1, d2 = c["dissipy"]["1"]["atom_steps_per_s"], c["dissipy"]["2"]["atom_steps_per_s"]
        l1, l2 = c["lammps"]["1"]["atom_steps_per_s"], c["lammps"]["2"]["atom_steps_per_s"]
        print(f"{c['scheme']:<10}{c['n']:>8}{_rate(d1):>10}{_rate(d2):>10}{_ratio(d2, d1):>9}"
              f"{_rate(l1):>10}{_rate(l2):>10}{_ratio(d2, l2):>10}")
    print("particle-steps/s, best of repeats; dsp = dissipy (1 numba thread per rank), "
          "LMP = LAMMPS; r = MPI ranks")
    head = (f"{'case':<10}{'N':>8}{'grid':>7}{'KB/step':>9}{'msgs/step':>10}{'exch.':>7}"
            f"{'reduce':>7}{'rebuild':>8}{'ghost rows':>11}")
    print("\n2 ranks, per rank per step (largest rank):\n" + head + "\n" + "-" * len(head))
    for c in cases:
        r = c["dissipy"]["2"]
        if not r.get("per_rank"):
            continue
        pr = r["per_rank"]
        kb = max(x["halo_bytes_per_step"] for x in pr) / 1e3
        msgs = max(x["halo_messages_per_step"] for x in pr)
        ghost = max((x["local_rows"] - x["owned"]) / x["owned"] for x in pr)
        print(f"{c['scheme']:<10}{c['n']:>8}{'x'.join(map(str, r['grid'])):>7}{kb:>9.0f}"
              f"{msgs:>10.1f}{r['exchange_share']:>7.1%}{r['reduce_parts_share']:>7.1%}"
              f"{r['rebuild_share']:>8.1%}{ghost:>11.1%}")
    print("exch./reduce/rebuild: share of the timed loop spent in Domain.exchange (incl. "
          "waiting for\nthe neighbour), reduce_parts (allgather of task sums) and the "
          "rebuild test + rebuilds;\nghost rows: ghost / owned rows.")
    for c in cases:
        for code in ("dissipy", "lammps"):
            for p, r in c[code].items():
                if r.get("status") == "failed":
                    print(f"FAILED {code} {c['scheme']} N={c['n']} ranks={p}:\n{r['error']}")


# ----------------------------------------------------------------------------- model
def pencil_traffic(ny_block, nz_block, ranks_side=6):
    """Pencil sends of one rank per force loop (6 colours), by the rules of Domain.attach.

    A periodic ``ranks_side x ranks_side`` grid of ranks, each with a block of
    ``ny_block x nz_block`` pencils, stands for any large grid (every rank alike); 6 keeps
    the pencil counts multiples of the colouring periods (3 along y, 2 along z).

    Returns
    -------
    dict
        ``pencils_sent`` (pencil copies sent per loop), ``messages`` (per loop),
        ``max_partners`` (most ranks sent to after one colour), ``ghost_pencils`` and
        ``owned_pencils`` of the rank.
    """
    import numpy as np
    if str(ROOT / "src") not in sys.path:
        sys.path.insert(0, str(ROOT / "src"))
    from dissipy.neighbor.cells import cell_colouring
    from dissipy.parallel import Decomposition

    ny, nz = ny_block * ranks_side, nz_block * ranks_side
    ncell = (3, ny, nz)
    size = ranks_side * ranks_side
    d = Decomposition(ncell, (True, True, True), size, (1.0, 1.0, 1.0),
                      (ranks_side, ranks_side))
    task_cells, colour_start = cell_colouring(ncell, (3, 2))
    task_pencil = task_cells[:, 0] // ncell[0]
    rank = ranks_side + 1  # an interior-looking rank (all are alike: periodic)
    sent = messages = partners = 0
    for c in range(colour_start.shape[0] - 1):
        pens = task_pencil[colour_start[c]:colour_start[c + 1]]
        touched = d.touched(rank, pens)
        here = 0
        for q in range(size):
            if q != rank:
                s = touched[d.held[q, touched]]
                if s.size:
                    sent += s.size
                    here += 1
        messages += here
        partners = max(partners, here)
    owned = int((d.owner == rank).sum())
    return {"pencils_sent": int(sent), "messages": int(messages), "max_partners": partners,
            "owned_pencils": owned, "ghost_pencils": int(d.held[rank].sum()) - owned}


def allgather_cost(ntasks, repeats=3):
    """Seconds of the O(total tasks) part of one ``Domain.reduce_parts`` on one rank, measured
    here for ``ntasks`` tasks: concatenating the gathered parts, scattering them into task
    order and summing in task order (``reduce_task_parts``). The transfer is modelled apart."""
    import numpy as np
    if str(ROOT / "src") not in sys.path:
        sys.path.insert(0, str(ROOT / "src"))
    from dissipy.forces.driver import NFLAGS, NIPART, NPART, reduce_task_parts
    chunks = 64  # as if gathered from 64 ranks (fewer Python objects than real; optimistic)
    ids = np.array_split(np.random.permutation(ntasks), chunks)
    parts = [(i, np.random.rand(i.size, NPART), np.zeros((i.size, NIPART), np.int64))
             for i in ids]
    flags, virial = np.zeros(NFLAGS, np.int64), np.zeros((2, 6))
    reduce_task_parts(np.zeros((2, NPART)), np.zeros((2, NIPART), np.int64), -1, flags, virial)
    best_t = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        i = np.concatenate([p[0] for p in parts])
        part = np.concatenate([p[1] for p in parts])
        ipart = np.concatenate([p[2] for p in parts])
        full = np.zeros((ntasks, NPART))
        ifull = np.zeros((ntasks, NIPART), np.int64)
        full[i] = part
        ifull[i] = ipart
        reduce_task_parts(full, ifull, -1, flags, virial)
        best_t = min(best_t, time.perf_counter() - t0)
    return best_t, 8 * (1 + NPART + NIPART)


def scaling_model(rates, per_step, latency=(1e-6, 2e-6), bandwidth=(10e9, 25e9),
                  per_rank=1_000_000, ranks=(64, 256, 1024, 4096)):
    """Predicted parallel efficiency with `per_rank` particles per rank (weak scaling).

    Parameters
    ----------
    rates : dict
        scheme -> measured one-rank dissipy particle-steps/s (the compute rate).
    per_step : dict
        scheme -> (force evaluations, velocity sweeps) per step.
    """
    import math
    rho, r_list = 3.0, 1.4
    rows = []
    for p in ranks:
        side = (per_rank * p / rho) ** (1 / 3)
        ncell = math.floor(side / r_list)
        py = pz = int(round(math.sqrt(p)))
        ny_block = max(1, round(ncell / py))  # pencils per rank along y and z
        nz_block = max(1, round(ncell / pz))
        rows_per_pencil = per_rank / (ny_block * nz_block)
        tr = pencil_traffic(ny_block, nz_block)
        ntasks = ny_block * nz_block * p
        t_gather_local, bytes_per_task = allgather_cost(ntasks)
        for scheme, rate in rates.items():
            fe, sw = per_step[scheme]
            exchanges = 6 * (fe + sw)
            msgs = tr["messages"] * (fe + sw)
            nbytes = tr["pencils_sent"] * rows_per_pencil * 24 * (fe + sw)  # 3 doubles a row
            gather_bytes = ntasks * bytes_per_task * fe  # received by every rank
            t_comp = per_rank / rate
            for lat, bw in ((latency[1], bandwidth[0]), (latency[0], bandwidth[1])):
                t_halo = msgs * lat + nbytes / bw
                t_gather = fe * (math.log2(p) * lat + t_gather_local) + gather_bytes / bw
                rows.append({
                    "ranks": p, "scheme": scheme, "grid": [py, pz],
                    "pencils_per_rank": [ny_block, nz_block],
                    "ghost_fraction": tr["ghost_pencils"] / tr["owned_pencils"],
                    "halo_messages_per_step": msgs, "halo_bytes_per_step": nbytes,
                    "max_partners_per_colour": tr["max_partners"],
                    "exchanges_per_step": exchanges, "total_tasks": ntasks,
                    "allgather_bytes_per_step": gather_bytes,
                    "latency_s": lat, "bandwidth_Bps": bw, "t_compute": t_comp,
                    "t_halo": t_halo, "t_allgather": t_gather,
                    "efficiency": t_comp / (t_comp + t_halo + t_gather)})
    return rows


def print_model(rows):
    rates = {r["scheme"]: (r.get("compute_rate"), r.get("compute_rate_source")) for r in rows}
    print("\ncompute rates (particle-steps/s per rank): " + ", ".join(
        f"{k} {v[0]:.3g} ({v[1]})" for k, v in rates.items() if v[0]))
    print("Weak-scaling model, 1e6 particles per rank (pessimistic: 2 us, 10 GB/s | "
          "optimistic: 1 us, 25 GB/s):")
    head = (f"{'ranks':>6}{'scheme':>10}{'pencils':>9}{'ghost':>7}{'msgs':>6}{'MB halo':>9}"
            f"{'MB gather':>10}{'t_comp ms':>10}{'halo ms':>14}{'gather ms':>14}"
            f"{'efficiency':>14}")
    print(head + "\n" + "-" * len(head))
    for a, b in zip(rows[::2], rows[1::2]):
        print(f"{a['ranks']:>6}{a['scheme']:>10}{'x'.join(map(str, a['pencils_per_rank'])):>9}"
              f"{a['ghost_fraction']:>7.0%}{a['halo_messages_per_step']:>6.0f}"
              f"{a['halo_bytes_per_step'] / 1e6:>9.1f}{a['allgather_bytes_per_step'] / 1e6:>10.1f}"
              f"{a['t_compute'] * 1e3:>10.0f}"
              f"{a['t_halo'] * 1e3:>7.1f}|{b['t_halo'] * 1e3:<6.1f}"
              f"{a['t_allgather'] * 1e3:>7.1f}|{b['t_allgather'] * 1e3:<6.1f}"
              f"{a['efficiency']:>7.1%}|{b['efficiency']:<6.1%}")


def model_from(cases):
    """Run the scaling model from the 1-rank rates (largest N) and the measured steps' counts."""
    rates, per_step = {}, {}
    for c in sorted(cases, key=lambda c: c["n"]):
        r1, r2 = c["dissipy"]["1"], c["dissipy"]["2"]
        if r1.get("atom_steps_per_s"):
            rates[c["scheme"]] = r1["atom_steps_per_s"]
        if r2.get("per_rank"):
            x = r2["per_rank"][0]
            fe = round(x["force_evaluations_per_step"])
            per_step[c["scheme"]] = (fe, round(x["exchange_calls_per_step"] / 6) - fe)
    rates = {k: v for k, v in rates.items() if k in per_step and k in MODELLED}
    # A loaded machine makes compute look slow and so communication look cheap: take the
    # faster of the rate measured here and the one-thread rate of run.py's speed table.
    source = {k: "measured here" for k in rates}
    table = HERE / "results" / "speed_table.json"
    if table.exists():
        for r in json.loads(table.read_text()):
            k = r.get("scheme")
            if (r.get("code") == "dissipy" and r.get("threads") == 1 and k in rates
                    and r.get("n", 0) >= 98304 and (r.get("atom_steps_per_s") or 0) > rates[k]):
                rates[k], source[k] = r["atom_steps_per_s"], f"{table.name} N={r['n']}"
    rows = scaling_model(rates, per_step) if rates else []
    for row in rows:
        row["compute_rate"] = rates[row["scheme"]]
        row["compute_rate_source"] = source[row["scheme"]]
    return rows


# ----------------------------------------------------------------------------- main
def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    parser.add_argument("--box", type=int, default=20, help=argparse.SUPPRESS)
    parser.add_argument("--scheme", choices=list(INTEGRATOR), default="vv")
    parser.add_argument("--schemes", nargs="+", choices=list(INTEGRATOR),
                        default=list(MODELLED),
                        help="default vv shardlow; the DPDE schemes are measured on request")
    parser.add_argument("--n", type=int, nargs="+", choices=sorted(BOXES),
                        help="particle counts (default 98304 24000; --quick: 24000)")
    parser.add_argument("--steps", type=int, default=None,
                        help="timed steps (default 100 at N=98304, 200 at N=24000; quick 100)")
    parser.add_argument("--warmup", type=int, default=20)
    parser.add_argument("--lammps-equil", type=int, default=20)
    parser.add_argument("--repeats", type=int, default=None, help="default 2 (quick: 1)")
    parser.add_argument("--dt", type=float, default=0.04)
    parser.add_argument("--skin", type=float, default=0.4)
    parser.add_argument("--timeout", type=float, default=900)
    parser.add_argument("--quick", action="store_true", help="N = 24000, 100 steps, 1 repeat")
    parser.add_argument("--model", action="store_true",
                        help="only recompute the scaling model from the JSON")
    parser.add_argument("--json", type=Path, default=RESULTS)
    args = parser.parse_args(argv)
    if args.worker:
        worker(args)
        return 0
    if args.model:
        data = json.loads(args.json.read_text())
        data["model"] = model_from(data["cases"])
        print_table(data["cases"])
        print_model(data["model"])
        args.json.write_text(json.dumps(data, indent=1))
        return 0

    sys.path.insert(0, str(HERE))
    import machine  # noqa: PLC0415 (benchmarks/ on the path)
    print(machine.banner(), flush=True)
    sizes = args.n or ([24000] if args.quick else [98304, 24000])
    repeats = args.repeats or (1 if args.quick else 2)
    default_steps = {98304: 100, 24000: 200} if not args.quick else {98304: 50, 24000: 100}
    started = time.time()
    for scheme in args.schemes:  # fill numba's cache (1 and 2 ranks), so no case compiles
        for p in (1, 2):
            r = run_dissipy(scheme, 3000, 2, p, args, warmup=1)
            if r.get("status") == "failed":
                print(f"priming {scheme} on {p} ranks failed:\n{r['error']}", file=sys.stderr)
    cases = []
    for n in sizes:
        for scheme in args.schemes:
            steps = args.steps or default_steps[n]
            got = {"dissipy": {1: [], 2: []}, "lammps": {1: [], 2: []}}
            for rep in range(repeats):
                for p in (1, 2):
                    got["dissipy"][p].append(run_dissipy(scheme, n, steps, p, args))
                    got["lammps"][p].append(run_lammps(scheme, n, steps, p, args))
                    print(f"{scheme} N={n} ranks={p} repeat {rep + 1}: dissipy "
                          f"{_rate(got['dissipy'][p][-1]['atom_steps_per_s'])}, LAMMPS "
                          f"{_rate(got['lammps'][p][-1]['atom_steps_per_s'])}", flush=True)
            cases.append({"scheme": scheme, "n": n, "steps": steps,
                          "dissipy": {str(p): best(v) for p, v in got["dissipy"].items()},
                          "lammps": {str(p): best(v) for p, v in got["lammps"].items()},
                          "all": {code: {str(p): [r.get("atom_steps_per_s") for r in v]
                                         for p, v in d.items()} for code, d in got.items()},
                          "all_records": got})
    model = model_from(cases)
    print_table(cases)
    if model:
        print_model(model)
    loads = [r.get(k) for c in cases for code in ("dissipy", "lammps")
             for v in c["all_records"][code].values() for r in v
             for k in ("load_before", "load_after") if r.get(k) is not None]
    for c in cases:
        del c["all_records"]
    if loads:
        print(f"1-minute load average during the runs: {min(loads):.1f} to {max(loads):.1f} "
              f"on {os.cpu_count()} cores (above the cores: other work shared the machine)")
    data = {"date": time.strftime("%Y-%m-%d"), "machine": machine.describe(),
            "load_average_range": [min(loads), max(loads)] if loads else None,
            "quick": args.quick, "repeats": repeats, "wall_seconds": time.time() - started,
            "cases": cases, "model": model}
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps(data, indent=1))
    print(f"\nwritten {args.json} ({time.time() - started:.0f} s)")
    failed = any(r.get("status") == "failed" for c in cases for code in ("dissipy", "lammps")
                 for r in c[code].values())
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
