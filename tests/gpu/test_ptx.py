"""Every GPU kernel compiles to PTX for sm_90 (no GPU needed), in a process without the
simulator (tests/gpu/ptx_compile.py), one test per ``dissipy.gpu`` module that defines
``ptx_cases()``. This type-checks the kernels as the GPU compiler does: the simulator runs
them as plain Python and would not see a typing error.

Cold (numba-cuda does not cache PTX compiled this way, so every run is cold) on the shared
2-core test machine: the force loop, with the Philox and Ziggurat device functions, ~9-12 s;
the cell kernels ~3 s; the steps ~2 s (each with ~1.5 s of numba-cuda import).
"""

import json
import pathlib
import subprocess
import sys

import pytest

from gpu_env import SRC, clean_env

HERE = pathlib.Path(__file__).resolve().parent
GPU_DIR = pathlib.Path(SRC) / "dissipy" / "gpu"
#: the modules with kernels (found by their ``def ptx_cases``, without importing them)
MODULES = sorted(p.stem for p in GPU_DIR.glob("*.py") if "def ptx_cases" in p.read_text())
#: kernels of the core modules that must be among the compiled cases (so that the test
#: cannot pass by compiling nothing)
REQUIRED = {
    "cells": {"cells.cells", "cells.scan_chunks", "cells.scan_totals", "cells.add_offsets",
              "cells.scatter", "cells.sort_cells", "cells.gather_core", "cells.wrap"},
    "forces": {"forces.pair_forces"},
    "steps": {"steps.kick", "steps.drift", "steps.kick_drift", "steps.predict"},
    "sweeps": {"sweeps.fd_colour", "sweeps.dpde_colour", "sweeps.ser_colour",
               "sweeps.reduce_partials", "sweeps.metropolis_cache", "sweeps.ser_begin",
               "sweeps.ser_end", "sweeps.pair_noise"},
    "sdpd": {"sdpd.density", "sdpd.forces", "sdpd.state", "sdpd.entropy", "sdpd.isentropic",
             "sdpd.linear", "sdpd.sweep", "sdpd.conduct", "sdpd.ser_start", "sdpd.ser_pass",
             "sdpd.ser_apply"},
}


def test_core_modules_have_cases():
    assert set(REQUIRED) <= set(MODULES), MODULES


@pytest.mark.no_simulator
@pytest.mark.parametrize("module", MODULES)
def test_kernels_compile_to_ptx(module):
    proc = subprocess.run([sys.executable, str(HERE / "ptx_compile.py"), "--cc", "9.0",
                           "--only", module], capture_output=True, text=True, env=clean_env(),
                          timeout=900)
    assert proc.stdout.strip(), proc.stderr[-3000:]
    report = json.loads(proc.stdout.strip().splitlines()[-1])
    failed = [f"{c['module']}:{c['name']}: {c['error']}" for c in report["cases"] if not c["ok"]]
    assert not failed, "\n\n".join(failed)
    names = {c["name"] for c in report["cases"]}
    assert names, f"{module}: ptx_cases() gave no case"
    assert REQUIRED.get(module, set()) <= names, sorted(REQUIRED[module] - names)
    assert all(c["ptx_lines"] > 10 for c in report["cases"])
    print(f"\nPTX (sm_90) of {len(names)} kernels of dissipy.gpu.{module}: "
          f"{report['seconds']:.1f} s cold; slowest "
          + ", ".join(f"{c['name']} {c['seconds']:.1f} s" for c in
                      sorted(report["cases"], key=lambda c: -c["seconds"])[:3]))
    assert proc.returncode == 0
