"""What a checkpoint costs: write and read (with verification) time and file size, by N.

usage: python benchmarks/checkpoint_cost.py [--sizes 3000 24000 192000] [--repeat 5]
                                            [--baseline WORKTREE]

Builds the bundled Groot–Warren fluid at each size, writes ``checkpoint.h5`` ``--repeat``
times and reads it back (``read_checkpoint``: checksum verification included), and prints the
best times and the size. With ``--baseline`` the same is measured, in a subprocess, with the
sources of another checkout (e.g. a worktree of the commit before a change), so both figures
come from one invocation on the same machine. LAMMPS' ``write_restart`` is not compared: its
file holds other things (no noise state, no writer state), and the cost that matters here is
the fraction of a run's time spent checkpointing, printed as ms per checkpoint.
"""

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def measure(sizes, repeat):
    from dissipy.config import build_simulation, load_file
    from dissipy.io.checkpoint import read_checkpoint, write_checkpoint

    out = []
    for n in sizes:
        edge = (n / 3.0) ** (1.0 / 3.0)
        cfg = load_file(ROOT / "examples" / "groot_warren.toml", [f"system.box={edge}"])
        sim = build_simulation(cfg)
        with tempfile.TemporaryDirectory() as d:
            path = Path(d) / "checkpoint.h5"
            writes, reads = [], []
            for _ in range(repeat):
                t0 = time.perf_counter()
                write_checkpoint(path, sim, "input", "reduced")
                writes.append(time.perf_counter() - t0)
                t0 = time.perf_counter()
                read_checkpoint(path)
                reads.append(time.perf_counter() - t0)
            out.append({"n": sim.state.n, "write_ms": 1e3 * min(writes),
                        "read_ms": 1e3 * min(reads), "bytes": path.stat().st_size})
    return out


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--sizes", type=int, nargs="+", default=[3000, 24000, 192000])
    p.add_argument("--repeat", type=int, default=5)
    p.add_argument("--baseline", help="a checkout whose src/ is measured the same way")
    p.add_argument("--json", action="store_true", help=argparse.SUPPRESS)
    a = p.parse_args()
    rows = measure(a.sizes, a.repeat)
    if a.json:
        print(json.dumps(rows))
        return
    base = None
    if a.baseline:
        env = dict(os.environ, PYTHONPATH=str(Path(a.baseline) / "src"))
        proc = subprocess.run([sys.executable, __file__, "--json", "--repeat", str(a.repeat),
                               "--sizes", *map(str, a.sizes)], env=env, capture_output=True,
                              text=True, check=True)
        base = json.loads(proc.stdout.splitlines()[-1])
    print(f"{'N':>8} {'write ms':>9} {'read ms':>8} {'MB':>7}"
          + (f" {'base write':>11} {'base read':>10} {'base MB':>8}" if base else ""))
    for k, r in enumerate(rows):
        line = f"{r['n']:>8} {r['write_ms']:>9.1f} {r['read_ms']:>8.1f} {r['bytes'] / 1e6:>7.2f}"
        if base:
            b = base[k]
            line += f" {b['write_ms']:>11.1f} {b['read_ms']:>10.1f} {b['bytes'] / 1e6:>8.2f}"
        print(line)


if __name__ == "__main__":
    main()
