"""Start-up time of dissipy: ``import dissipy`` and process start to the first completed step.

What is measured (each figure in a fresh Python subprocess, best of ``--repeats``)
-------------------------------------------------------------------------------
* ``import``: wall time of a process that only runs ``import dissipy`` (interpreter start
  included), and, inside it, the time of the import statement alone (``import_in_process``).
* ``first_step``: from just before the process is launched to the end of the first step of
  ``dissipy run`` on the bundled example (``groot_warren.toml``, 375 particles, Shardlow S1,
  ``--set run.steps=1``, every writer on as in the example). The child runs
  ``dissipy.cli.main.main(["run", ...])`` (what the console script calls) with a simulation
  callback that records the wall clock when step 1 ends; the parent took the clock before
  ``subprocess.Popen``, so the figure includes interpreter start, imports, reading and
  validating the input, building the system, the step-0 outputs and checkpoint, and the
  kernels being loaded from the cache (or compiled). ``first_step_import`` is the part of it
  spent before ``import dissipy`` returned. ``command`` is the wall time of the whole
  ``dissipy run --set run.steps=1`` console command (final outputs and exit included).
  ``kernels_compiled`` / ``kernels_loaded``: kernel signatures that run compiled / loaded
  from the cache (numba's statistics); a warm run compiles none.

Cache states
------------
* warm (always): ``dissipy warmup --quiet`` is run first, in the same environment, so every
  kernel is in numba's on-disk cache (``NUMBA_CACHE_DIR``, or next to the package sources).
* cold (``--cold``): each repeat gets a new, empty temporary ``NUMBA_CACHE_DIR``, so every
  kernel the example needs is compiled (``first_step``), and ``dissipy warmup`` itself is
  timed from an empty cache (``warmup``). Slow (tens of seconds to minutes per repeat);
  ``--cold-repeats`` (default 1).

The target of the start-up issue: with a warm cache, less than 3 s from process start to the
first completed step. The result says whether it is met. This machine is shared and noisy:
compare figures only within one invocation.

Examples
--------
    python benchmarks/startup.py
    python benchmarks/startup.py --repeats 5 --json startup.json
    python benchmarks/startup.py --cold --json -        # JSON to stdout after the table
"""

import argparse
import json
import math
import os
import platform
import shutil
import subprocess
import sys
import tempfile
import time

TARGET_S = 3.0

IMPORT_CHILD = r"""
import json, sys, time
t0 = time.time()
import dissipy
t1 = time.time()
print(json.dumps({"t_import_start": t0, "t_import_done": t1}))
"""

RUN_CHILD = r"""
import json, sys, time
marks = {"t_child_start": time.time()}
import dissipy
marks["t_import_done"] = time.time()
from dissipy import runner
from dissipy.cli.main import main

_orig_run = runner.Runner.run


def _run(self):
    marks["t_runner_start"] = time.time()
    def first_step(sim):
        if "t_first_step" not in marks:
            marks["t_first_step"] = time.time()
    self.sim.callbacks.append(first_step)
    return _orig_run(self)


runner.Runner.run = _run
code = main(["run", "--set", "run.steps=1", "--output", sys.argv[1], "--overwrite", "--quiet"])
marks["exit_code"] = code
try:  # kernel signatures this process compiled / loaded from the cache (numba's statistics)
    from dissipy.cli.warmup import _snapshot
    snap = _snapshot().values()
    marks["loaded"] = sum(h for h, _ in snap)
    marks["compiled"] = sum(m for _, m in snap)
except Exception:  # noqa: BLE001 - an older dissipy: no counts
    pass
with open(sys.argv[2], "w") as fh:
    json.dump(marks, fh)
sys.exit(code)
"""


def _env(cache_dir=None):
    env = dict(os.environ)
    if cache_dir is not None:
        env["NUMBA_CACHE_DIR"] = cache_dir
    return env


class Failed(RuntimeError):
    """A measured subprocess exited with an error."""


def _check(proc, what):
    if proc.returncode != 0:
        tail = "\n".join((proc.stdout + proc.stderr).strip().splitlines()[-5:])
        raise Failed(f"{what} failed with exit code {proc.returncode}:\n{tail}")


def measure_import(env):
    """``(process wall, import statement)`` seconds of one ``import dissipy`` process."""
    t0 = time.time()
    proc = subprocess.run([sys.executable, "-c", IMPORT_CHILD], env=env, capture_output=True,
                          text=True, check=False)
    wall = time.time() - t0
    _check(proc, "import dissipy")
    marks = json.loads(proc.stdout.strip().splitlines()[-1])
    return wall, marks["t_import_done"] - marks["t_import_start"]


def measure_first_step(env):
    """Seconds from launch to the end of step 1 (and to the end of ``import dissipy``)."""
    with tempfile.TemporaryDirectory(prefix="dissipy-startup-") as tmp:
        marks_path = os.path.join(tmp, "marks.json")
        t0 = time.time()
        proc = subprocess.run([sys.executable, "-c", RUN_CHILD, os.path.join(tmp, "out"),
                               marks_path], env=env, capture_output=True, text=True,
                              check=False)
        wall = time.time() - t0
        _check(proc, "dissipy run (first step)")
        with open(marks_path) as fh:
            marks = json.load(fh)
    if "t_first_step" not in marks:
        raise SystemExit("startup.py: the run ended without completing a step")
    return {"first_step": marks["t_first_step"] - t0,
            "first_step_import": marks["t_import_done"] - t0,
            "first_step_process": wall,
            "kernels_compiled": float(marks.get("compiled", math.nan)),
            "kernels_loaded": float(marks.get("loaded", math.nan))}


def measure_command(env):
    """Wall seconds of the console command ``dissipy run --set run.steps=1``."""
    exe = shutil.which("dissipy")
    cmd = [exe] if exe else [sys.executable, "-m", "dissipy.cli.main"]
    with tempfile.TemporaryDirectory(prefix="dissipy-startup-") as tmp:
        t0 = time.time()
        proc = subprocess.run(cmd + ["run", "--set", "run.steps=1", "--output",
                                     os.path.join(tmp, "out"), "--quiet"],
                              env=env, capture_output=True, text=True, check=False)
        wall = time.time() - t0
    _check(proc, "dissipy run")
    return wall


def run_warmup(env):
    """Wall seconds of ``dissipy warmup --quiet`` (in-process call of the command)."""
    t0 = time.time()
    code = "import sys; from dissipy.cli.main import main; sys.exit(main(['warmup', '--quiet']))"
    proc = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                          check=False)
    wall = time.time() - t0
    _check(proc, "dissipy warmup")
    return wall


def _best(samples):
    keys = [k for k, x in samples[0].items() if isinstance(x, float)]
    return {k: min((s[k] for s in samples if not math.isnan(s[k])), default=math.nan)
            for k in keys}


def _no_nan(x):
    """NaN (a figure that could not be measured) -> None, for strict JSON."""
    if isinstance(x, float) and math.isnan(x):
        return None
    if isinstance(x, dict):
        return {k: _no_nan(v) for k, v in x.items()}
    if isinstance(x, list):
        return [_no_nan(v) for v in x]
    return x


def _measure_warm(args, env, warm, log):
    """Warm repeats: import, first step, whole command (appended to ``warm``)."""
    for k in range(args.repeats):
        wall, inproc = measure_import(env)
        sample = {"import": wall, "import_in_process": inproc}
        sample.update(measure_first_step(env))
        sample["command"] = measure_command(env)
        warm.append(sample)
        print(f"  warm repeat {k + 1}: first step {sample['first_step']:.2f} s "
              f"({sample['kernels_compiled']:.0f} kernels compiled, "
              f"{sample['kernels_loaded']:.0f} loaded), import {wall:.2f} s",
              file=log, flush=True)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--repeats", type=int, default=3, help="warm repeats (best kept)")
    p.add_argument("--cold", action="store_true",
                   help="also measure with an empty temporary NUMBA_CACHE_DIR")
    p.add_argument("--cold-repeats", type=int, default=1, help="cold repeats (best kept)")
    p.add_argument("--json", nargs="?", const="-", metavar="PATH",
                   help="write the results as JSON to PATH ('-' or no PATH: stdout)")
    args = p.parse_args(argv)
    if args.repeats < 1 or args.cold_repeats < 1:
        p.error("--repeats and --cold-repeats must be >= 1")

    import numba

    env = _env()
    log = sys.stderr
    print("startup.py: warm-up (dissipy warmup --quiet) ...", file=log, flush=True)
    warmup_error = None
    try:
        warmup_warm = run_warmup(env)
    except Failed as exc:  # the example may still be warm: measure, and say so
        warmup_warm, warmup_error = float("nan"), str(exc)
        print(f"startup.py: WARNING: {exc}\n  (the warm figures may include compilation)",
              file=log, flush=True)
    warm = []
    try:
        _measure_warm(args, env, warm, log)
    except Failed as exc:
        print(f"startup.py: {exc}", file=sys.stderr)
        return 1
    results = {
        "machine": {"python": platform.python_version(), "numba": numba.__version__,
                    "platform": platform.platform(), "cpus": os.cpu_count(),
                    "NUMBA_CACHE_DIR": os.environ.get("NUMBA_CACHE_DIR", "")},
        "example": "groot_warren.toml --set run.steps=1 (375 particles, shardlow)",
        "repeats": args.repeats, "target_s": TARGET_S,
        "warm": {"best": _best(warm), "samples": warm, "warmup_s": warmup_warm,
                 "warmup_error": warmup_error},
    }
    if args.cold:
        cold = []
        for k in range(args.cold_repeats):
            sample = {"first_step": math.nan, "first_step_import": math.nan,
                      "first_step_process": math.nan, "kernels_compiled": math.nan,
                      "kernels_loaded": math.nan, "warmup": math.nan,
                      "first_step_after_warmup": math.nan,
                      "kernels_compiled_after_warmup": math.nan}
            errors = []
            try:
                with tempfile.TemporaryDirectory(prefix="dissipy-numba-cold-") as cache:
                    sample.update(measure_first_step(_env(cache)))
                with tempfile.TemporaryDirectory(prefix="dissipy-numba-cold-") as cache:
                    try:
                        sample["warmup"] = run_warmup(_env(cache))
                    except Failed as exc:
                        errors.append(str(exc))
                    after = measure_first_step(_env(cache))
                    sample["first_step_after_warmup"] = after["first_step"]
                    sample["kernels_compiled_after_warmup"] = after["kernels_compiled"]
            except Failed as exc:
                errors.append(str(exc))
            if errors:
                sample["errors"] = errors
                print("startup.py: WARNING (cold): " + "\n".join(errors), file=log, flush=True)
            cold.append(sample)
            print(f"  cold repeat {k + 1}: first step {sample['first_step']:.2f} s, warmup "
                  f"{sample['warmup']:.2f} s", file=log, flush=True)
        results["cold"] = {"best": _best(cold), "samples": cold, "repeats": args.cold_repeats}
    best = results["warm"]["best"]
    met = bool(best["first_step"] < TARGET_S)
    results["target_met"] = met

    print(f"\ndissipy start-up (best of {args.repeats}; {os.cpu_count()} CPUs, Python "
          f"{platform.python_version()}, numba {numba.__version__})")
    rows = [("import dissipy (process wall)", best["import"]),
            ("import dissipy (import statement)", best["import_in_process"]),
            ("warm: launch -> import dissipy done", best["first_step_import"]),
            ("warm: launch -> first step done", best["first_step"]),
            ("warm: kernel signatures compiled during that run (best)",
             best["kernels_compiled"]),
            ("warm: dissipy run --set run.steps=1 (whole command)", best["command"]),
            ("dissipy warmup, warm cache", warmup_warm)]
    if args.cold:
        c = results["cold"]["best"]
        rows += [("cold: launch -> first step done", c["first_step"]),
                 ("cold: kernel signatures compiled during that run", c["kernels_compiled"]),
                 ("cold: dissipy warmup (empty cache)", c["warmup"]),
                 ("cold cache after warmup: launch -> first step done",
                  c["first_step_after_warmup"]),
                 ("cold cache after warmup: kernel signatures compiled",
                  c["kernels_compiled_after_warmup"])]
    width = max(len(r[0]) for r in rows)
    for name, value in rows:
        unit = "" if "kernel" in name else " s"
        print(f"  {name:<{width}}  {value:7.0f}" if not unit else
              f"  {name:<{width}}  {value:7.2f}{unit}")
    print(f"target: warm start-up to the first step < {TARGET_S:g} s: "
          f"{'met' if met else 'NOT met'} ({best['first_step']:.2f} s"
          f"{'; note: dissipy warmup failed, see above' if warmup_error else ''})")
    if args.json:
        text = json.dumps(_no_nan(results), indent=2)
        if args.json == "-":
            print(text)
        else:
            with open(args.json, "w") as fh:
                fh.write(text + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
