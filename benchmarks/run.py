"""Benchmark dissipy against LAMMPS on the standard Groot-Warren DPD fluid, side by side.

What is measured
----------------
For every case (scheme x N x threads) both codes run the same system (density 3, a = 25,
gamma = 4.5, kT = 1, r_c = 1, dt = 0.04, skin = 0.4) in separate processes of this one
invocation, interleaved (dissipy, LAMMPS, dissipy, LAMMPS, ... for ``--repeats``), because
these machines are noisy: repeats differ by up to 1.7x. The best repeat of each code is kept.

* dissipy: ``dissipy_case.py`` in a subprocess with ``NUMBA_NUM_THREADS = threads``; warm-up
  steps first (kernels compiled or loaded from cache), then ``time.perf_counter`` around
  ``sim.run(steps)``. Peak RSS is the process's ``ru_maxrss``. Before the cases, one tiny run
  per scheme fills numba's on-disk cache, so no measured case pays for compilation, and a
  bare ``import dissipy`` process gives the baseline RSS: ``bytes_per_particle =
  (peak RSS - baseline RSS) / N``. The baseline lacks the memory numba and LLVM take to load
  the kernels, so at small N that figure is mostly overhead; it is meaningful at large N.
* LAMMPS (``lammps_peer.py``): ``threads`` MPI ranks; time from LAMMPS's own ``Loop time``
  line of the timed run (start-up excluded); peak RSS summed over the ranks.

Speeds are atom-steps per second (N x steps / seconds). Without ``--steps``, each case gets
about ``--seconds`` (10) of LAMMPS one-core run time, estimated from LAMMPS_BASELINE.md.

DPDE (``--dpde``, or ``--schemes dpde_shardlow dpde_metropolis dpde_ser``)
--------------------------------------------------------------------------
DPD with energy conservation on the same fluid (sigma = 3, kappa = 1, C_v = 10, T_kin =
T_int = 1 at the start; default N = 3000 and 24000). The LAMMPS peer of all three dissipy
schemes is ``lammps_peer`` scheme ``"dpde"`` (``dpd/fdt/energy`` + ``fix shardlow`` +
``fix eos/cv``): it runs once per (N, threads, repeat), interleaved with the first DPDE
scheme, and that record is reused as the peer row of the other DPDE schemes
(``peer_reused_from`` in the JSON). Both codes first run ``--dpde-equil`` (250) untimed
steps, so the relaxation of the random start is over; each DPDE case runs at least
``--dpde-min-steps`` (1000) timed steps, enough to resolve small drifts. During the timed
run the total energy (kinetic + potential + internal) is sampled every K = 20 steps
(``--sample-every``), and ``E_drift_per_step`` is the least-squares slope of E / |E(0)|
per step, with ``E_drift_per_step_stderr`` (``drift.py``). LAMMPS's thermo output is inside
its loop time; dissipy's sampling calls are timed separately and left out of its speed
(``atom_steps_per_s_incl_sampling`` has them). The dissipy record also gets
``E_drift_ratio_lammps_over_dissipy`` = |LAMMPS drift| / |dissipy drift| and
``E_drift_ratio_lower_bound`` (both drifts moved two standard errors against the ratio).

Examples
--------
    python benchmarks/run.py                        # the five schemes, N = 3000 24000 98304,
                                                    # 1 and 2 threads, then N = 1e6 (vv)
    python benchmarks/run.py --quick                # N = 3000, few steps
    python benchmarks/run.py --threads 1 2 --repeats 3 --json results.json
    python benchmarks/run.py --quick --only lammps --threads 1 2
    python benchmarks/run.py --dpde --repeats 2      # the three DPDE schemes, N = 3000 24000
    python benchmarks/run.py --schemes dpde_shardlow --n 3000 --only lammps
    python benchmarks/run.py --quick --mpi         # and the MPI rows (mpi_scaling.py)

The exit status is 1 if any case failed (the table and JSON are written all the same).
"""

import argparse
import json
import subprocess
import sys
import time
from pathlib import Path

import drift
import lammps_peer
import machine

CASE_SCRIPT = Path(__file__).resolve().parent / "dissipy_case.py"
# one core, atom-steps/s, for step counts ("dpde": this machine, about 1.7x the baseline's)
LAMMPS_RATE_GUESS = {"vv": 7e5, "shardlow": 3.5e5, "dpde": 4e5}
QUICK_STEPS = 200
PRIME_N = 1029  # 7^3 x 3: a box of side 7, colourable and >= PARALLEL_PAIR_MIN (threaded kernels)
BASE_SCHEMES = ("vv", "shardlow")
DPDE_SCHEMES = ("dpde_shardlow", "dpde_metropolis", "dpde_metropolis_projected", "dpde_ser")
DEFAULT_N = {"base": [3000, 24000, 98304], "dpde": [3000, 24000, 98304]}
#: the five schemes of the default table (the projected Metropolized one on request)
DEFAULT_SCHEMES = ("vv", "shardlow", "dpde_shardlow", "dpde_metropolis", "dpde_ser")
LARGE_N = 1_000_000
LARGE_STEPS = 20


def is_dpde(scheme):
    """Tell whether `scheme` is one of the DPDE schemes."""
    return scheme in DPDE_SCHEMES


def peer_scheme(scheme):
    """Return the ``lammps_peer`` scheme that is the peer of dissipy's `scheme`."""
    return "dpde" if is_dpde(scheme) else scheme


def default_steps(scheme, n, seconds=10.0, min_steps=50):
    """Return a step count giving about `seconds` of one-core LAMMPS time (min_steps to 20000)."""
    rate = LAMMPS_RATE_GUESS[peer_scheme(scheme)]
    return int(min(20000, max(min_steps, round(seconds * rate / n))))


def _tail(text, lines=12):
    """Return the last `lines` non-empty lines of `text`."""
    return "\n".join([line for line in text.strip().splitlines() if line.strip()][-lines:])


def run_dissipy(scheme, n, steps, threads, args, warmup=20, baseline=False, sample_every=None):
    """Run ``dissipy_case.py`` in a subprocess and return its JSON record.

    Parameters
    ----------
    scheme : str
        ``"vv"`` or ``"shardlow"``.
    n, steps, threads : int
        Particles, timed steps and numba threads.
    args : argparse.Namespace
        Supplies ``dt``, ``skin``, ``seed`` and ``timeout``.
    warmup : int
        Untimed steps before the timed ones.
    baseline : bool
        Only import dissipy (``--baseline``).
    sample_every : int, optional
        DPDE schemes: total-energy sampling interval (``--sample-every``).

    Returns
    -------
    dict

    Raises
    ------
    RuntimeError
        If the subprocess fails, with the tail of its output.
    """
    cmd = [sys.executable, str(CASE_SCRIPT), "--scheme", scheme, "--n", str(n),
           "--steps", str(steps), "--threads", str(threads), "--dt", str(args.dt),
           "--skin", str(args.skin), "--seed", str(args.seed), "--warmup", str(warmup)]
    if baseline:
        cmd.append("--baseline")
    if sample_every is not None:
        cmd += ["--sample-every", str(sample_every)]
    try:
        done = subprocess.run(cmd, capture_output=True, text=True, timeout=args.timeout)
    except subprocess.TimeoutExpired:
        raise RuntimeError(f"dissipy_case.py timed out after {args.timeout} s")
    records = [line for line in done.stdout.splitlines() if line.startswith("{")]
    if done.returncode != 0 or not records:
        raise RuntimeError(f"dissipy_case.py exited with {done.returncode}:\n"
                           + _tail(done.stdout + "\n" + done.stderr))
    return json.loads(records[-1])


def run_one(code, scheme, n, steps, threads, args):
    """Run one repeat of one case for `code`; return its record, marked failed on error.

    For a DPDE scheme LAMMPS runs its ``"dpde"`` peer; the record is labelled with the dissipy
    scheme (``lammps_scheme`` keeps ``"dpde"``).
    """
    dpde = is_dpde(scheme)
    every = drift.sample_every(steps, args.sample_every) if dpde else None
    try:
        if code == "dissipy":
            if dpde:
                return run_dissipy(scheme, n, steps, threads, args, warmup=args.dpde_equil,
                                   sample_every=every)
            return run_dissipy(scheme, n, steps, threads, args)
        if dpde:
            record = lammps_peer.run_lammps("dpde", n, steps, dt=args.dt, skin=args.skin,
                                            seed=args.seed, ranks=threads, timeout=args.timeout,
                                            equil_steps=args.dpde_equil, thermo_every=every)
            return dict(record, scheme=scheme, lammps_scheme="dpde")
        return lammps_peer.run_lammps(scheme, n, steps, dt=args.dt, skin=args.skin,
                                      seed=args.seed, ranks=threads, timeout=args.timeout)
    except Exception as error:  # a failed case is reported, never fatal
        status = "unavailable" if isinstance(error, lammps_peer.LammpsUnavailable) else "failed"
        return {"code": code, "scheme": scheme, "n": n, "threads": threads,
                "atom_steps_per_s": None, "peak_rss_bytes": None, "steps": steps,
                "status": status, "error": _tail(str(error))}


def best(records):
    """Return the fastest successful record, or the last one if all failed."""
    good = [r for r in records if r.get("atom_steps_per_s")]
    return max(good, key=lambda r: r["atom_steps_per_s"]) if good else records[-1]


def prepare_dissipy(schemes, threads, args):
    """Fill numba's cache (one tiny run per scheme) and measure a bare ``import dissipy``.

    Returns
    -------
    baseline : int or None
        Peak RSS in bytes of the bare-import process (None if it failed).
    """
    for scheme in schemes:
        try:
            run_dissipy(scheme, PRIME_N, 2, threads, args, warmup=1)
        except RuntimeError as error:
            last = str(error).strip().splitlines()[-1]
            print(f"dissipy: priming {scheme} failed ({last}); see the cases", file=sys.stderr)
    try:
        return run_dissipy("vv", PRIME_N, 0, threads, args, baseline=True)["peak_rss_bytes"]
    except RuntimeError as error:
        print(f"dissipy: bare import failed:\n{_indent(str(error))}", file=sys.stderr)
        return None


def _indent(text):
    return "\n".join("    " + line for line in text.splitlines())


def _fmt(value, kind):
    if value is None:
        return "-"
    if kind == "drift":
        return f"{value:+.2e}".replace("e-0", "e-").replace("e+0", "e")
    if kind == "rate":
        return f"{value:.2e}".replace("e+0", "e")
    if kind == "mib":
        return f"{value / 2**20:.1f}"
    return f"{value:.0f}"


def print_table(results, baseline):
    """Print one row per case and the failures below it."""
    by_key = {}
    for r in results:
        by_key.setdefault((r["scheme"], r["n"], r["threads"]), {})[r["code"]] = r
    header = (f"{'scheme':<16}{'N':>7}{'thr':>4}{'dissipy/s':>11}{'LAMMPS/s':>11}{'ratio':>7}"
              f"{'dissipy MiB':>12}{'B/particle':>11}{'arrays B/p':>11}{'LAMMPS MiB':>11}")
    print(header + "\n" + "-" * len(header))
    for (scheme, n, threads), codes in by_key.items():
        d, lmp = codes.get("dissipy", {}), codes.get("lammps", {})
        rd, rl = d.get("atom_steps_per_s"), lmp.get("atom_steps_per_s")
        ratio = f"{rd / rl:.2f}" if rd and rl else "-"
        print(f"{scheme:<16}{n:>7}{threads:>4}{_fmt(rd, 'rate'):>11}{_fmt(rl, 'rate'):>11}"
              f"{ratio:>7}{_fmt(d.get('peak_rss_bytes'), 'mib'):>12}"
              f"{_fmt(d.get('bytes_per_particle'), 'int'):>11}"
              f"{_fmt(d.get('array_bytes_per_particle'), 'int'):>11}"
              f"{_fmt(lmp.get('peak_rss_bytes'), 'mib'):>11}")
    print("\nSpeeds: atom-steps/s, best of repeats; ratio = dissipy / LAMMPS; thr = numba threads\n"
          "(dissipy) = MPI ranks (LAMMPS); MiB: peak RSS (LAMMPS: summed over ranks).")
    if baseline is not None:
        mib = baseline / 2**20
        print(f"B/particle = (dissipy peak RSS - {mib:.1f} MiB) / N; {mib:.1f} MiB "
              "is the peak RSS of a bare\n`import dissipy` process measured in this invocation. "
              "It lacks what numba/LLVM take to load\nthe kernels, which dominates at small N: "
              "read B/particle at the largest N.")
    print("arrays B/p: bytes held by the state, neighbour list and derived arrays per particle.")
    for code in ("dissipy", "lammps"):
        for scheme in sorted({r["scheme"] for r in results}):
            pts = sorted((r["n"], r["peak_rss_bytes"]) for r in results
                         if r["code"] == code and r["scheme"] == scheme and r.get("peak_rss_bytes"))
            if len(pts) >= 2 and pts[-1][0] > pts[0][0]:
                slope = (pts[-1][1] - pts[0][1]) / (pts[-1][0] - pts[0][0])
                print(f"{code} {scheme}: peak RSS grows by {slope:.0f} B per particle "
                      f"between N = {pts[0][0]} and N = {pts[-1][0]}")
    print_dpde_table(by_key)
    for r in results:
        if r.get("status"):
            print(f"\n{r['code']} {r['scheme']} N={r['n']} threads={r['threads']}: "
                  f"{r['status']}\n{_indent(r['error'])}")


def run_large(args, baseline):
    """One dissipy ``vv`` run of ``--large`` particles on the largest thread count.

    Shows what a large system costs: peak RSS per particle, and speed per particle against
    the largest N of the table (constant if nothing is O(N^2)).
    """
    n, threads = args.large, max(args.threads)
    start = time.perf_counter()
    try:
        record = run_dissipy("vv", n, args.large_steps, threads, args, warmup=3)
    except RuntimeError as error:
        record = {"code": "dissipy", "scheme": "vv", "n": n, "threads": threads,
                  "atom_steps_per_s": None, "status": "failed", "error": _tail(str(error))}
    record["large"] = True
    if baseline and record.get("peak_rss_bytes"):
        record["baseline_rss_bytes"] = baseline
        record["bytes_per_particle"] = (record["peak_rss_bytes"] - baseline) / n
    rate = record.get("atom_steps_per_s")
    print(f"[large] dissipy vv N={n} threads={threads}: "
          f"{_fmt(rate, 'rate') + ' atom-steps/s' if rate else record.get('status')} "
          f"({time.perf_counter() - start:.1f} s)", file=sys.stderr, flush=True)
    return record


def print_large(results):
    """Print the large run against the same scheme and threads at the table's largest N."""
    large = [r for r in results if r.get("large")]
    if not large:
        return
    r = large[0]
    print(f"\nLarge system: dissipy vv N = {r['n']}, {r['threads']} thread(s)")
    if not r.get("atom_steps_per_s"):
        print(f"    {r.get('status')}\n{_indent(r.get('error', ''))}")
        return
    print(f"    {_fmt(r['atom_steps_per_s'], 'rate')} atom-steps/s, peak RSS "
          f"{_fmt(r['peak_rss_bytes'], 'mib')} MiB, "
          f"{_fmt(r.get('bytes_per_particle'), 'int')} B/particle above the bare import, "
          f"{_fmt(r.get('array_bytes_per_particle'), 'int')} B/particle in arrays; "
          f"{r['steps']} steps, {r.get('warmup_seconds', 0):.1f} s set-up + warm-up")
    table = [x for x in results if x["code"] == "dissipy" and x["scheme"] == "vv"
             and x["threads"] == r["threads"] and not x.get("large") and x.get("atom_steps_per_s")]
    if table:
        ref = max(table, key=lambda x: x["n"])
        print(f"    speed per particle vs N = {ref['n']} (same scheme and threads): "
              f"{r['atom_steps_per_s'] / ref['atom_steps_per_s']:.2f} "
              f"(1 = linear cost in N; an O(N^2) part would make it ~{ref['n'] / r['n']:.2f})")


def markdown_table(results):
    """The table as Markdown: one row per case, the 2-thread/1-thread ratio of each code."""
    by_key = {}
    for r in results:
        by_key.setdefault((r["scheme"], r["n"], r["threads"]), {})[r["code"]] = r
    rate = {(k, code): rec.get("atom_steps_per_s") for k, codes in by_key.items()
            for code, rec in codes.items()}
    lines = ["| scheme | N | threads / ranks | dissipy atom-steps/s | LAMMPS atom-steps/s | ratio "
             "| dissipy 2/1 | LAMMPS 2/1 | dissipy peak RSS MiB | B/particle |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for (scheme, n, threads), codes in by_key.items():
        d, lmp = codes.get("dissipy", {}), codes.get("lammps", {})
        rd, rl = d.get("atom_steps_per_s"), lmp.get("atom_steps_per_s")
        scaling = []
        for code in ("dissipy", "lammps"):
            one = rate.get(((scheme, n, 1), code))
            here = rate.get(((scheme, n, threads), code))
            scaling.append(f"{here / one:.2f}" if threads == 2 and one and here else "")
        lines.append(f"| {scheme} | {n} | {threads} | {_fmt(rd, 'rate')} | {_fmt(rl, 'rate')} | "
                     f"{f'{rd / rl:.2f}' if rd and rl else '-'} | {scaling[0]} | {scaling[1]} | "
                     f"{_fmt(d.get('peak_rss_bytes'), 'mib')} | "
                     f"{_fmt(d.get('bytes_per_particle'), 'int')} |")
    return "\n".join(lines) + "\n"


def _drift_text(record):
    d, se = record.get("E_drift_per_step"), record.get("E_drift_per_step_stderr")
    return "-" if d is None else f"{_fmt(d, 'drift')} +- {se:.1e}".replace("e-0", "e-")


def print_dpde_table(by_key):
    """Print the speed and relative energy drift per step of the DPDE cases, if any."""
    rows = [(key, codes) for key, codes in by_key.items() if is_dpde(key[0])]
    if not rows:
        return
    header = (f"{'DPDE scheme':<16}{'N':>7}{'thr':>4}{'dissipy/s':>11}{'LAMMPS/s':>11}"
              f"{'ratio':>7}{'dissipy drift/step':>22}{'LAMMPS drift/step':>22}"
              f"{'L/d drift':>11}{'>=':>8}")
    print("\n" + header + "\n" + "-" * len(header))
    for (scheme, n, threads), codes in rows:
        d, lmp = codes.get("dissipy", {}), codes.get("lammps", {})
        rd, rl = d.get("atom_steps_per_s"), lmp.get("atom_steps_per_s")
        ratio = f"{rd / rl:.2f}" if rd and rl else "-"
        dr, lo = d.get("E_drift_ratio_lammps_over_dissipy"), d.get("E_drift_ratio_lower_bound")
        print(f"{scheme:<16}{n:>7}{threads:>4}{_fmt(rd, 'rate'):>11}{_fmt(rl, 'rate'):>11}"
              f"{ratio:>7}{_drift_text(d):>22}{_drift_text(lmp):>22}"
              f"{(f'{dr:.3g}' if dr is not None else '-'):>11}"
              f"{(f'{lo:.3g}' if lo is not None else '-'):>8}")
    print("drift/step: slope of E_total(step) / |E_total(0)| (kinetic + potential + internal), "
          "least squares\nover the timed run, +- one standard error; L/d drift = |LAMMPS| / "
          "|dissipy|, >= its lower bound\n(two standard errors each way). LAMMPS peer of every "
          "DPDE scheme: dpd/fdt/energy + fix shardlow\n+ fix eos/cv (one run per N, threads and "
          "repeat, reused across the DPDE schemes).")


def parse_args(argv=None):
    """Parse the command line."""
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--n", type=int, nargs="+",
                   help="particle numbers (default 3000 24000 98304; DPDE: 3000 24000)")
    p.add_argument("--schemes", nargs="+", choices=[*BASE_SCHEMES, *DPDE_SCHEMES],
                   help="default: vv shardlow (or the DPDE ones with --dpde)")
    p.add_argument("--dpde", action="store_true",
                   help="add dpde_shardlow dpde_metropolis dpde_ser to --schemes (default none)")
    p.add_argument("--dpde-equil", type=int, default=250,
                   help="DPDE: untimed equilibration steps of both codes (default 250)")
    p.add_argument("--dpde-min-steps", type=int, default=1000,
                   help="DPDE: fewest timed steps without --steps (default 1000)")
    p.add_argument("--sample-every", type=int, default=20,
                   help="DPDE: total-energy sampling interval in steps (default 20)")
    p.add_argument("--large", type=int, default=LARGE_N,
                   help=f"after the table, one dissipy vv run of this many particles on the "
                        f"largest thread count, for memory per particle and the scaling "
                        f"with N (default {LARGE_N}; 0: none; none with --quick)")
    p.add_argument("--large-steps", type=int, default=LARGE_STEPS,
                   help=f"timed steps of the large run (default {LARGE_STEPS})")
    p.add_argument("--threads", type=int, nargs="+", default=[1, 2],
                   help="numba threads for dissipy = MPI ranks for LAMMPS (list)")
    p.add_argument("--steps", type=int, help="timed steps per case (default: ~--seconds each)")
    p.add_argument("--seconds", type=float, default=10.0,
                   help="target one-core LAMMPS time per case when --steps is not given")
    p.add_argument("--repeats", type=int, default=1, help="best of K interleaved repeats")
    p.add_argument("--quick", action="store_true", help=f"N = 3000, {QUICK_STEPS} steps")
    p.add_argument("--no-lammps", action="store_true", help="run dissipy only")
    p.add_argument("--only", choices=["dissipy", "lammps"], help="run one code only")
    p.add_argument("--json", type=Path, help="write the records (a JSON list) to this file")
    p.add_argument("--markdown", type=Path,
                   help="write the table as Markdown to this file (docs/performance.md)")
    p.add_argument("--from-json", type=Path,
                   help="run nothing: print (and --markdown) the table of a --json file")
    p.add_argument("--mpi", action="store_true",
                   help="also the MPI rows (dissipy and LAMMPS on 1 and 2 ranks, velocity "
                        "Verlet and Shardlow, N = 24 000 and 98 304; with --quick N = 24 000) "
                        "of mpi_scaling.py, in this invocation, after the other cases")
    p.add_argument("--dt", type=float, default=0.04)
    p.add_argument("--skin", type=float, default=0.4)
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--timeout", type=float, default=1800.0, help="seconds per run")
    args = p.parse_args(argv)
    if args.schemes is None:
        args.schemes = [] if args.dpde else list(DEFAULT_SCHEMES)
    if args.dpde:
        args.schemes += [s for s in DPDE_SCHEMES if s not in args.schemes]
    if args.quick:
        args.n = [3000]
        args.steps = args.steps or QUICK_STEPS
        args.large = 0
    return args


def case_sizes(scheme, args):
    """Return the particle numbers of `scheme`: ``--n``, else its default list."""
    return args.n or DEFAULT_N["dpde" if is_dpde(scheme) else "base"]


def case_steps(scheme, n, args):
    """Return the timed steps of a case: ``--steps``, else about ``--seconds`` of LAMMPS."""
    if args.steps:
        return args.steps
    return default_steps(scheme, n, args.seconds,
                         min_steps=args.dpde_min_steps if is_dpde(scheme) else 50)


def add_drift_ratios(results):
    """Give each dissipy DPDE record the drift ratio to its LAMMPS peer (in place)."""
    peers = {(r["scheme"], r["n"], r["threads"]): r for r in results if r["code"] == "lammps"}
    for r in results:
        peer = peers.get((r["scheme"], r["n"], r["threads"]))
        if r["code"] != "dissipy" or not is_dpde(r["scheme"]) or peer is None:
            continue
        ratio, lower = drift.drift_ratio(peer, r)  # JSON has no inf: None instead
        r["E_drift_ratio_lammps_over_dissipy"] = None if ratio == float("inf") else ratio
        r["E_drift_ratio_lower_bound"] = None if lower == float("inf") else lower


def main(argv=None):
    """Run all cases, print the table, optionally write JSON; return the exit status."""
    args = parse_args(argv)
    if args.from_json:
        results = json.loads(args.from_json.read_text())
        print_table(results, next((r.get("baseline_rss_bytes") for r in results
                                   if r.get("baseline_rss_bytes")), None))
        print_large(results)
        if args.markdown:
            args.markdown.write_text(markdown_table(results))
        return 0
    print(machine.banner(), flush=True)
    host = machine.describe()
    codes = [c for c in ("dissipy", "lammps")
             if args.only in (None, c) and not (c == "lammps" and args.no_lammps)]
    if "lammps" in codes and not lammps_peer.lammps_available():
        print("LAMMPS not available (pip install 'dissipy[bench]'): running dissipy only.")
        codes.remove("lammps")
    baseline = None
    if "dissipy" in codes:
        baseline = prepare_dissipy(args.schemes, min(args.threads), args)

    cases = [(s, n, t) for s in args.schemes for n in case_sizes(s, args) for t in args.threads]
    results = []
    shared_peer = {}  # (n, threads, steps) -> [(first DPDE scheme, LAMMPS "dpde" record), ...]
    for i, (scheme, n, threads) in enumerate(cases, 1):
        steps = case_steps(scheme, n, args)
        runs = {code: [] for code in codes}
        for rep in range(args.repeats):
            for code in codes:  # interleaved, so drifts in machine speed hit both codes
                start = time.perf_counter()
                reuse = shared_peer.setdefault((n, threads, steps), []) if (
                    code == "lammps" and is_dpde(scheme)) else None
                if reuse is not None and len(reuse) > rep:
                    first, record = reuse[rep]
                    runs[code].append(dict(record, scheme=scheme, peer_reused_from=first))
                    print(f"[{i}/{len(cases)}] {code:<7} {scheme:<8} N={n:<6} threads={threads} "
                          f"rep {rep + 1}/{args.repeats}: the \"dpde\" run of {first} reused",
                          file=sys.stderr, flush=True)
                    continue
                record = run_one(code, scheme, n, steps, threads, args)
                if reuse is not None:
                    reuse.append((scheme, record))
                runs[code].append(record)
                rate = record.get("atom_steps_per_s")
                outcome = f"{_fmt(rate, 'rate')} atom-steps/s" if rate else record["status"]
                print(f"[{i}/{len(cases)}] {code:<7} {scheme:<8} N={n:<6} threads={threads} "
                      f"rep {rep + 1}/{args.repeats}: {outcome} "
                      f"({time.perf_counter() - start:.1f} s)", file=sys.stderr, flush=True)
        for code in codes:
            record = dict(best(runs[code]), repeats=args.repeats, machine=host)
            if code == "dissipy" and baseline and record.get("peak_rss_bytes"):
                record["baseline_rss_bytes"] = baseline
                record["bytes_per_particle"] = (record["peak_rss_bytes"] - baseline) / n
            results.append(record)

    add_drift_ratios(results)
    if args.large and "dissipy" in codes:
        results.append(run_large(args, baseline))
    print()
    print_table(results, baseline)
    print_large(results)
    if args.json:
        args.json.write_text(json.dumps(results, indent=1) + "\n")
        print(f"\nwrote {len(results)} records to {args.json}")
    if args.markdown:
        args.markdown.write_text(markdown_table(results))
    status = 1 if any(r.get("status") == "failed" for r in results) else 0
    if args.mpi:  # the distributed rows: the same fluid on 1 and 2 ranks
        import mpi_scaling  # noqa: PLC0415 (benchmarks/ is on sys.path: run as a script)

        print("\nMPI (dissipy and LAMMPS on 1 and 2 ranks, mpi_scaling.py):")
        mpi_args = (["--quick"] if args.quick else []) + ["--repeats", str(args.repeats)]
        status = max(status, mpi_scaling.main(mpi_args) or 0)
    return status


if __name__ == "__main__":
    sys.exit(main())
