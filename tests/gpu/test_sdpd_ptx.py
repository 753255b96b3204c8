"""Every SDPD kernel (:func:`dissipy.gpu.sdpd.ptx_cases`) compiles to PTX for sm_90, through
the package's harness (tests/gpu/ptx_compile.py, a process without the simulator).

The simulator runs kernels as Python; compiling them catches what only the CUDA target
rejects (types, unsupported calls). About 15 s on a 2-core machine (the sweep kernel, with
the pair noise and the equations of state inlined, takes half of it)."""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

SCRIPT = Path(__file__).with_name("ptx_compile.py")


@pytest.mark.no_simulator
def test_sdpd_kernels_compile_to_ptx():
    env = dict(os.environ)
    env.pop("NUMBA_ENABLE_CUDASIM", None)
    src = str(Path(__file__).resolve().parents[2] / "src")
    env["PYTHONPATH"] = src + os.pathsep + env.get("PYTHONPATH", "")
    out = subprocess.run([sys.executable, str(SCRIPT), "--only", "sdpd"], env=env,
                         capture_output=True, text=True, timeout=600)
    report = json.loads(out.stdout)
    failed = [c for c in report["cases"] if not c["ok"]]
    assert out.returncode == 0 and not failed, failed or out.stderr
    names = {c["name"] for c in report["cases"]}
    assert {"sdpd_density", "sdpd_forces", "sdpd_sweep", "sdpd_state", "sdpd_isentropic"} <= names
