"""Every kernel of dissipy.gpu.sweeps compiles to PTX for sm_90 (H100), without a GPU.

In a subprocess without the simulator (the simulator runs kernels as Python and catches no
typing error): numba-cuda is told the compute capability instead of asking the absent
driver. Skipped when the core's harness (tests/gpu/ptx_compile.py, run by test_ptx.py) is
present: it compiles the ``ptx_cases()`` of every ``dissipy.gpu`` module, these included.
Measured here (2 shared cores): about 45 s in all, 30 s of it the DPDE sweep kernel.
"""

import os
import pathlib
import subprocess
import sys

import pytest

HARNESS = pathlib.Path(__file__).with_name("ptx_compile.py")

SCRIPT = r"""
import sys, time
from numba import cuda
import numba.cuda.dispatcher as disp
class _Dev:
    compute_capability = (9, 0)
disp.get_current_device = lambda: _Dev()
from dissipy.gpu import sweeps
bad = 0
for name, fn, types in sweeps.ptx_cases():
    t = time.perf_counter()
    try:
        ptx, _ = cuda.compile_ptx(fn, types, cc=(9, 0))
        ok = ".target sm_90" in ptx
        print(name, "ok" if ok else "no sm_90 target", f"{time.perf_counter() - t:.1f} s")
        bad += not ok
    except Exception as exc:
        bad += 1
        print(name, "FAILED", type(exc).__name__, str(exc)[:2000])
sys.exit(1 if bad else 0)
"""


@pytest.mark.no_simulator
@pytest.mark.skipif(HARNESS.exists(), reason="the core's PTX harness compiles these cases")
def test_sweep_kernels_compile_to_ptx():
    env = dict(os.environ)
    env.pop("NUMBA_ENABLE_CUDASIM", None)
    src = str(pathlib.Path(__file__).resolve().parents[2] / "src")
    env["PYTHONPATH"] = src + os.pathsep + env.get("PYTHONPATH", "")
    run = subprocess.run([sys.executable, "-c", SCRIPT], env=env, capture_output=True,
                         text=True, timeout=900)
    assert run.returncode == 0, run.stdout + run.stderr
