"""Speed of two dissipy source trees side by side: a change against the code before it.

What is measured
----------------
For each scheme, ``dissipy_case.py`` (the case of ``run.py``: the standard DPD fluid, warm-up
steps untimed, then ``sim.run(steps)`` timed) runs alternately with the baseline tree and
the current one (``PYTHONPATH`` pointing at each tree's ``src``), ``--repeats`` times each,
in separate processes with separate numba caches (each tree compiles its own kernels during
its first warm-up, which is not timed). The best repeat of each is kept and the ratio
``current / baseline`` of atom-steps per second printed. Interleaving matters on these
shared machines, where single runs differ by tens of percent.

Make the baseline tree with ``git worktree add /tmp/dissipy-base <commit>``.

Examples
--------
    python benchmarks/ab_speed.py --baseline /tmp/dissipy-base
    python benchmarks/ab_speed.py --baseline /tmp/dissipy-base --n 24000 --threads 2 \\
        --schemes vv shardlow --repeats 5 --json ab.json
"""

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
SCHEMES = ("vv", "shardlow", "dpde_shardlow", "dpde_metropolis", "dpde_ser")
#: timed steps at N = 24 000 (scaled as 1/N): about 5 s of dissipy time per run
STEPS_24K = {"vv": 200, "shardlow": 150, "dpde_shardlow": 100, "dpde_metropolis": 60,
             "dpde_ser": 100}


def run_case(tree, cache, scheme, n, threads, warmup):
    """atom-steps/s of one ``dissipy_case.py`` run with ``tree``'s sources (NaN if it failed)."""
    env = dict(os.environ, PYTHONPATH=str(Path(tree) / "src"), NUMBA_CACHE_DIR=str(cache))
    steps = max(10, STEPS_24K[scheme] * 24000 // n)
    proc = subprocess.run([sys.executable, str(HERE / "dissipy_case.py"), "--scheme", scheme,
                           "--n", str(n), "--steps", str(steps), "--threads", str(threads),
                           "--warmup", str(warmup)],
                          env=env, capture_output=True, text=True, check=False)
    try:
        return json.loads(proc.stdout.strip().splitlines()[-1])["atom_steps_per_s"]
    except (IndexError, KeyError, ValueError):
        print(f"ab_speed.py: {scheme} with {tree} failed:\n{proc.stderr[-1500:]}",
              file=sys.stderr)
        return float("nan")


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--baseline", type=Path, required=True,
                   help="the other source tree (e.g. a git worktree of the previous commit)")
    p.add_argument("--current", type=Path, default=ROOT, help="default: this tree")
    p.add_argument("--schemes", nargs="+", choices=SCHEMES, default=list(SCHEMES))
    p.add_argument("--n", type=int, default=24000)
    p.add_argument("--threads", type=int, default=1)
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--warmup", type=int, default=10)
    p.add_argument("--baseline-cache", type=Path,
                   help="numba cache folder of the baseline tree (default: a new, empty one; "
                        "reuse one to skip compiling the baseline's kernels again)")
    p.add_argument("--current-cache", type=Path, help="the same for the current tree")
    p.add_argument("--json", type=Path)
    args = p.parse_args(argv)
    records = []
    with tempfile.TemporaryDirectory() as tmp_base, tempfile.TemporaryDirectory() as tmp_cur:
        base_cache = args.baseline_cache or tmp_base
        cur_cache = args.current_cache or tmp_cur
        for scheme in args.schemes:
            base, cur = [], []
            for _ in range(args.repeats):
                base.append(run_case(args.baseline, base_cache, scheme, args.n, args.threads,
                                     args.warmup))
                cur.append(run_case(args.current, cur_cache, scheme, args.n, args.threads,
                                    args.warmup))
            b, c = max(base), max(cur)
            rec = {"scheme": scheme, "n": args.n, "threads": args.threads, "baseline": b,
                   "current": c, "ratio": c / b, "baseline_runs": base, "current_runs": cur}
            records.append(rec)
            print(f"{scheme:16s} N={args.n} threads={args.threads}: baseline {b:.3e}, "
                  f"current {c:.3e} atom-steps/s, ratio {c / b:.3f}", flush=True)
    if args.json:
        args.json.write_text(json.dumps(records, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
