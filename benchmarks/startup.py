"""Start-up cost of dissipy: cold and warm numba cache, per example command.

What is measured
----------------
Each figure comes from a fresh Python subprocess that runs the ``dissipy`` command line
in-process (``dissipy.cli.main.main``, what the console script calls), as a user would type
it (progress output on, so its cost is included):

* ``first_step``: seconds from just before the process is launched (interpreter start,
  imports, input checks, system set-up, equilibration, step-0 outputs, compilation or cache
  loading included) to the end of the first step of the first simulation the command runs.
  The child wraps :meth:`dissipy.Simulation.run` so that its first call makes one step,
  notes the clock, then the rest (the same trajectory: the noise is keyed on the step).
  For an input with ``system.fill.equilibrate_steps`` that is the first equilibration step.
* ``total``: wall seconds of the whole command.
* ``peak_MiB``: the largest resident set of any process of the command (the process itself
  or, for ``hugoniot``, its worker processes): ``ru_maxrss`` of self and of children.
* ``compile_s``: seconds numba spent compiling (outermost compilations, from numba's
  compile events) and ``kernels``: how many it compiled.

Cache states: ``cold`` gives each command a new, empty ``NUMBA_CACHE_DIR`` (what a user pays
once per installation, and what every CI run pays); ``warm`` runs the same command again on
the cache the cold run filled. ``--warmup`` also times ``dissipy warmup`` on an empty cache.

Commands (``--cases``; default: all but the long ones, see ``LONG``): ``first-run`` is the
README's first command (``dissipy run`` on the bundled example); each ``examples/*.toml``
runs with the command its header names (``run``, ``parametrize``, ``shock-compare``);
``hugoniot`` is ``dissipy hugoniot examples/shock_dpde.toml -u 1 2 --hugoniostat``. With
``--first-step-only`` each command is stopped right after its first step (for the long
ones: time to the first step without their minutes of run time; no totals).

This machine is shared and noisy: compare figures within one invocation.

Examples
--------
    python benchmarks/startup.py                              # every case, cold and warm
    python benchmarks/startup.py --cases first-run groot_warren --json startup.json
    python benchmarks/startup.py --warmup --cases first-run
    python benchmarks/startup.py --markdown table.md          # the docs/performance.md table
"""

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
EXAMPLES = ROOT / "examples"

#: cases left out unless named: minutes of run time each, not start-up
LONG = ("nitromethane_detonation", "parametrize_small", "shock_reduced")

#: targets of the start-up work (seconds, MiB)
TARGETS = {"first_run_total": 60.0, "first_run_peak_MiB": 800.0, "first_step_cold": 90.0,
           "first_step_warm": 1.0, "warmup": 240.0}

CHILD = r"""
import json, os, resource, sys, time
marks = {"t_child": time.time()}
STOP = os.environ.get("STARTUP_STOP_AFTER_FIRST_STEP") == "1"
from numba.core import event
compiled = []
class _Listen(event.Listener):
    depth = 0
    def on_start(self, ev):
        if self.depth == 0:
            self.t0 = time.perf_counter()
        self.depth += 1
    def on_end(self, ev):
        self.depth -= 1
        if self.depth == 0:
            compiled.append(time.perf_counter() - self.t0)
event.register("numba:compile", _Listen())
import dissipy
marks["t_import"] = time.time()
_run = dissipy.Simulation.run
def finish(code):
    marks["exit_code"] = code
    marks["compile_s"] = sum(compiled)
    marks["kernels"] = len(compiled)
    mine = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    kids = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
    marks["peak_kB"] = max(mine, kids)
    with open(sys.argv[2], "w") as fh:
        json.dump(marks, fh)
def run(self, steps, *args, **kw):
    if "t_first_step" not in marks and steps > 0:
        _run(self, 1, *args, **kw)
        marks["t_first_step"] = time.time()
        if STOP:
            finish(0)
            os._exit(0)
        steps -= 1
    return _run(self, steps, *args, **kw)
dissipy.Simulation.run = run
from dissipy.cli.main import main
code = main(json.loads(sys.argv[1]))
finish(code)
sys.exit(code)
"""


def cases():
    """``{name: argv}`` of every command measured (``OUT`` stands for the output folder)."""
    out = {"first-run": ["run", "--output", "OUT"]}
    for path in sorted(EXAMPLES.glob("*.toml")):
        name = path.stem
        if name.startswith("parametrize"):
            argv = ["parametrize", str(path), "--output", "OUT"]
        elif name == "shock_reduced":
            argv = ["shock-compare", str(path), "--output", "OUT"]
        else:
            argv = ["run", str(path), "--output", "OUT"]
        out[name] = argv
    out["hugoniot"] = ["hugoniot", str(EXAMPLES / "shock_dpde.toml"), "-u", "1", "2",
                       "--hugoniostat", "--output", "OUT"]
    return out


def measure(argv, cache_dir, timeout, stop_after_first_step=False):
    """Run one command in a child process; return its figures (``error`` if it failed)."""
    env = dict(os.environ, NUMBA_CACHE_DIR=str(cache_dir), PYTHONUNBUFFERED="1",
               STARTUP_STOP_AFTER_FIRST_STEP="1" if stop_after_first_step else "0")
    with tempfile.TemporaryDirectory(prefix="dissipy-startup-") as tmp:
        out = os.path.join(tmp, "out")
        argv = [out if a == "OUT" else a for a in argv]
        marks_path = os.path.join(tmp, "marks.json")
        t0 = time.time()
        try:
            proc = subprocess.run([sys.executable, "-c", CHILD, json.dumps(argv), marks_path],
                                  env=env, capture_output=True, text=True, timeout=timeout,
                                  cwd=tmp)
        except subprocess.TimeoutExpired:
            return {"error": f"timed out after {timeout:.0f} s"}
        total = time.time() - t0
        if proc.returncode != 0 or not os.path.exists(marks_path):
            tail = "\n".join((proc.stdout + proc.stderr).strip().splitlines()[-4:])
            return {"error": f"exit code {proc.returncode}: {tail}"}
        with open(marks_path) as fh:
            m = json.load(fh)
    return {"first_step": m["t_first_step"] - t0 if "t_first_step" in m else None,
            "import": m["t_import"] - t0, "total": None if stop_after_first_step else total,
            "peak_MiB": m["peak_kB"] / 1024.0, "compile_s": m["compile_s"],
            "kernels": m["kernels"]}


def measure_warmup(timeout):
    """Wall seconds and peak MiB of ``dissipy warmup --quiet`` on an empty cache."""
    with tempfile.TemporaryDirectory(prefix="dissipy-numba-cold-") as cache:
        return measure(["warmup", "--quiet"], cache, timeout)


def _fmt(x, digits=3):
    if x is None:
        return "-"
    return f"{x:.{digits}g}"


def table(results):
    """Markdown table of the measured cases."""
    head = ("| command | cold: first step s | cold: total s | cold: compile s (kernels) | "
            "cold: peak MiB | warm: first step s | warm: total s | warm: peak MiB |")
    lines = [head, "|" + "---|" * 8]
    for name, r in results["cases"].items():
        c, w = r.get("cold", {}), r.get("warm", {})
        if "error" in c or "error" in w:
            lines.append(f"| {name} | failed: {c.get('error') or w.get('error')} |")
            continue
        lines.append(f"| {name} | {_fmt(c.get('first_step'))} | {_fmt(c.get('total'))} | "
                     f"{_fmt(c.get('compile_s'))} ({c.get('kernels', '-')}) | "
                     f"{_fmt(c.get('peak_MiB'), 4)} | {_fmt(w.get('first_step'))} | "
                     f"{_fmt(w.get('total'))} | {_fmt(w.get('peak_MiB'), 4)} |")
    if "warmup" in results:
        r = results["warmup"]
        lines.append("")
        lines.append(f"`dissipy warmup` on an empty cache: {_fmt(r.get('total'))} s wall, "
                     f"peak {_fmt(r.get('peak_MiB'), 4)} MiB per process"
                     if "error" not in r else f"`dissipy warmup` failed: {r['error']}")
    return "\n".join(lines)


def verdicts(results):
    """Lines saying which targets are met."""
    out = []
    first = results["cases"].get("first-run", {})
    if first.get("cold", {}).get("total") is not None:
        c = first["cold"]
        out.append(f"first command, cold: {c['total']:.1f} s (target <= "
                   f"{TARGETS['first_run_total']:g}), peak {c['peak_MiB']:.0f} MiB (target <= "
                   f"{TARGETS['first_run_peak_MiB']:g})")
    slow = [n for n, r in results["cases"].items()
            if (r.get("cold", {}).get("first_step") or 0) > TARGETS["first_step_cold"]]
    out.append("cold first step <= 90 s: " + ("met" if not slow else f"NOT met by {slow}"))
    measured = [n for n, r in results["cases"].items() if r.get("warm", {}).get("first_step")]
    warm = [n for n in measured
            if results["cases"][n]["warm"]["first_step"] > TARGETS["first_step_warm"]]
    if measured:
        out.append("warm first step < 1 s: " + ("met" if not warm else f"NOT met by {warm}"))
    if "total" in results.get("warmup", {}):
        out.append(f"dissipy warmup, cold: {results['warmup']['total']:.0f} s (target <= "
                   f"{TARGETS['warmup']:g})")
    return out


def main(argv=None) -> int:
    all_cases = cases()
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--cases", nargs="+", choices=list(all_cases),
                   help=f"commands to measure (default: all but {', '.join(LONG)})")
    p.add_argument("--first-step-only", action="store_true",
                   help="stop each command right after its first step (no totals)")
    p.add_argument("--no-warm", action="store_true", help="cold cache only")
    p.add_argument("--warmup", action="store_true",
                   help="also time dissipy warmup on an empty cache")
    p.add_argument("--timeout", type=float, default=1800.0, help="seconds per command")
    p.add_argument("--json", type=Path, help="write the results to this JSON file")
    p.add_argument("--markdown", type=Path, help="write the table to this file")
    args = p.parse_args(argv)

    import numba

    chosen = args.cases or [n for n in all_cases if n not in LONG]
    commands = cases()
    results = {"machine": {"python": platform.python_version(), "numba": numba.__version__,
                           "platform": platform.platform(), "cpus": os.cpu_count(),
                           "date": time.strftime("%Y-%m-%d")},
               "first_step_only": args.first_step_only, "cases": {}}
    log = sys.stderr
    for name in chosen:
        record = {"argv": commands[name]}
        with tempfile.TemporaryDirectory(prefix="dissipy-numba-cold-") as cache:
            record["cold"] = measure(commands[name], cache, args.timeout, args.first_step_only)
            print(f"{name:>26} cold: {record['cold']}", file=log, flush=True)
            if not args.no_warm:
                record["warm"] = measure(commands[name], cache, args.timeout,
                                         args.first_step_only)
                print(f"{name:>26} warm: {record['warm']}", file=log, flush=True)
        results["cases"][name] = record
    if args.warmup:
        results["warmup"] = measure_warmup(args.timeout)
        print(f"{'dissipy warmup':>26} cold: {results['warmup']}", file=log, flush=True)
    text = table(results)
    print(f"\ndissipy start-up ({os.cpu_count()} CPUs, Python {platform.python_version()}, "
          f"numba {numba.__version__})\n")
    print(text)
    print()
    for line in verdicts(results):
        print(line)
    if args.json:
        args.json.write_text(json.dumps(results, indent=2) + "\n")
    if args.markdown:
        args.markdown.write_text(text + "\n")
    failed = [n for n, r in results["cases"].items()
              if any("error" in r.get(k, {}) for k in ("cold", "warm"))]
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
