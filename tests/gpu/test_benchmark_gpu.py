"""benchmarks/gpu.py: refuses without a GPU; its measurement path runs under the simulator.

The figures under the simulator mean nothing; this only keeps the benchmark's code alive
(building the systems from the example inputs, the device and run timings, the CPU rows,
the JSON file) until a GPU runs it.
"""

import json
import pathlib
import subprocess
import sys

import pytest

from gpu_env import clean_env

SCRIPT = pathlib.Path(__file__).resolve().parents[2] / "benchmarks" / "gpu.py"


@pytest.mark.no_simulator
def test_refuses_without_gpu():
    proc = subprocess.run([sys.executable, str(SCRIPT), "--sizes", "1e5"], capture_output=True,
                          text=True, env=clean_env(), timeout=300)
    assert proc.returncode == 2, (proc.stdout, proc.stderr)
    assert "no usable GPU" in proc.stderr and "--simulator" in proc.stderr
    assert "Traceback" not in proc.stderr


def test_measures_under_the_simulator(tmp_path):
    out = tmp_path / "rows.json"
    env = clean_env()
    proc = subprocess.run([sys.executable, str(SCRIPT), "--simulator", "--sizes", "81",
                           "--schemes", "velocity_verlet", "--steps", "1", "--warmup", "0",
                           "--cpu-steps", "1", "--json", str(out)], capture_output=True,
                          text=True, env=env, timeout=600)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert "device: the numba-cuda CPU simulator" in proc.stdout
    rows = json.loads(out.read_text())["rows"]
    assert [r["kind"] for r in rows] == ["device", "run", "cpu"]
    assert all(r["n"] == 81 and r["atom_steps_per_s"] > 0 for r in rows)
