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

Examples
--------
    python benchmarks/run.py                        # N = 3000 24000 98304, vv and shardlow
    python benchmarks/run.py --quick                # N = 3000, few steps
    python benchmarks/run.py --threads 1 2 --repeats 3 --json results.json
    python benchmarks/run.py --quick --only lammps --threads 1 2

The exit status is 1 if any case failed (the table and JSON are written all the same).
"""

import argparse
import json
import subprocess
import sys
import time
from pathlib import Path

import lammps_peer

CASE_SCRIPT = Path(__file__).resolve().parent / "dissipy_case.py"
LAMMPS_RATE_GUESS = {"vv": 7e5, "shardlow": 3.5e5}  # one core, atom-steps/s, for step counts
QUICK_STEPS = 200
PRIME_N = 375  # 5^3 x 3: a box of side 5


def default_steps(scheme, n, seconds=10.0):
    """Return a step count giving about `seconds` of one-core LAMMPS time (50 to 20000)."""
    return int(min(20000, max(50, round(seconds * LAMMPS_RATE_GUESS[scheme] / n))))


def _tail(text, lines=12):
    """Return the last `lines` non-empty lines of `text`."""
    return "\n".join([line for line in text.strip().splitlines() if line.strip()][-lines:])


def run_dissipy(scheme, n, steps, threads, args, warmup=20, baseline=False):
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
    """Run one repeat of one case for `code`; return its record, marked failed on error."""
    try:
        if code == "dissipy":
            return run_dissipy(scheme, n, steps, threads, args)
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
    header = (f"{'scheme':<9}{'N':>7}{'thr':>4}{'dissipy/s':>11}{'LAMMPS/s':>11}{'ratio':>7}"
              f"{'dissipy MiB':>12}{'B/particle':>11}{'arrays B/p':>11}{'LAMMPS MiB':>11}")
    print(header + "\n" + "-" * len(header))
    for (scheme, n, threads), codes in by_key.items():
        d, lmp = codes.get("dissipy", {}), codes.get("lammps", {})
        rd, rl = d.get("atom_steps_per_s"), lmp.get("atom_steps_per_s")
        ratio = f"{rd / rl:.2f}" if rd and rl else "-"
        print(f"{scheme:<9}{n:>7}{threads:>4}{_fmt(rd, 'rate'):>11}{_fmt(rl, 'rate'):>11}"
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
    for r in results:
        if r.get("status"):
            print(f"\n{r['code']} {r['scheme']} N={r['n']} threads={r['threads']}: "
                  f"{r['status']}\n{_indent(r['error'])}")


def parse_args(argv=None):
    """Parse the command line."""
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--n", type=int, nargs="+", default=[3000, 24000, 98304])
    p.add_argument("--schemes", nargs="+", choices=["vv", "shardlow"], default=["vv", "shardlow"])
    p.add_argument("--threads", type=int, nargs="+", default=[1],
                   help="numba threads for dissipy = MPI ranks for LAMMPS (list)")
    p.add_argument("--steps", type=int, help="timed steps per case (default: ~--seconds each)")
    p.add_argument("--seconds", type=float, default=10.0,
                   help="target one-core LAMMPS time per case when --steps is not given")
    p.add_argument("--repeats", type=int, default=1, help="best of K interleaved repeats")
    p.add_argument("--quick", action="store_true", help=f"N = 3000, {QUICK_STEPS} steps")
    p.add_argument("--no-lammps", action="store_true", help="run dissipy only")
    p.add_argument("--only", choices=["dissipy", "lammps"], help="run one code only")
    p.add_argument("--json", type=Path, help="write the records (a JSON list) to this file")
    p.add_argument("--dt", type=float, default=0.04)
    p.add_argument("--skin", type=float, default=0.4)
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--timeout", type=float, default=1800.0, help="seconds per run")
    args = p.parse_args(argv)
    if args.quick:
        args.n = [3000]
        args.steps = args.steps or QUICK_STEPS
    return args


def main(argv=None):
    """Run all cases, print the table, optionally write JSON; return the exit status."""
    args = parse_args(argv)
    codes = [c for c in ("dissipy", "lammps")
             if args.only in (None, c) and not (c == "lammps" and args.no_lammps)]
    if "lammps" in codes and not lammps_peer.lammps_available():
        print("LAMMPS not available (pip install 'dissipy[bench]'): running dissipy only.")
        codes.remove("lammps")
    baseline = None
    if "dissipy" in codes:
        baseline = prepare_dissipy(args.schemes, min(args.threads), args)

    cases = [(s, n, t) for s in args.schemes for n in args.n for t in args.threads]
    results = []
    for i, (scheme, n, threads) in enumerate(cases, 1):
        steps = args.steps or default_steps(scheme, n, args.seconds)
        runs = {code: [] for code in codes}
        for rep in range(args.repeats):
            for code in codes:  # interleaved, so drifts in machine speed hit both codes
                start = time.perf_counter()
                record = run_one(code, scheme, n, steps, threads, args)
                runs[code].append(record)
                rate = record.get("atom_steps_per_s")
                outcome = f"{_fmt(rate, 'rate')} atom-steps/s" if rate else record["status"]
                print(f"[{i}/{len(cases)}] {code:<7} {scheme:<8} N={n:<6} threads={threads} "
                      f"rep {rep + 1}/{args.repeats}: {outcome} "
                      f"({time.perf_counter() - start:.1f} s)", file=sys.stderr, flush=True)
        for code in codes:
            record = dict(best(runs[code]), repeats=args.repeats)
            if code == "dissipy" and baseline and record.get("peak_rss_bytes"):
                record["baseline_rss_bytes"] = baseline
                record["bytes_per_particle"] = (record["peak_rss_bytes"] - baseline) / n
            results.append(record)

    print()
    print_table(results, baseline)
    if args.json:
        args.json.write_text(json.dumps(results, indent=1) + "\n")
        print(f"\nwrote {len(results)} records to {args.json}")
    return 1 if any(r.get("status") == "failed" for r in results) else 0


if __name__ == "__main__":
    sys.exit(main())
