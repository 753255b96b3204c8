"""dissipy.gpu.runtime: numba-cuda stays unloaded on CPU runs; the error without a GPU.

These run subprocesses without the simulator: this machine has no CUDA driver, so asking for
the GPU must fail cleanly (the CLI: exit status 2, the key, the value, what was found and
what is valid, no traceback, no file written).
"""

import subprocess
import sys
import textwrap

import pytest

from gpu_env import clean_env

pytestmark = pytest.mark.no_simulator


def _python(code, cwd=None):
    return subprocess.run([sys.executable, "-c", textwrap.dedent(code)], capture_output=True,
                          text=True, env=clean_env(), cwd=cwd, timeout=600)


def test_cpu_run_does_not_import_numba_cuda():
    proc = _python("""
        import sys
        import numpy as np
        import dissipy as dp
        box = dp.Box.cubic(3.0)
        st = dp.random_state(box, density=1.0, types=["A"], temperature=1.0, seed=1)
        soft = dp.forces.SoftRepulsion()
        soft.params[("A", "A")] = dict(a=25.0, r_cut=1.0)
        sim = dp.Simulation(st, box, forces=[soft],
                            integrator=dp.dynamics.VelocityVerlet(timestep=0.01))
        sim.run(2)
        import dissipy.gpu, dissipy.gpu.runtime  # the package and its runtime stay light
        print(sorted(m for m in sys.modules if m.startswith("numba.cuda")))
    """)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert proc.stdout.strip() == "[]"


def test_simulation_without_gpu_raises_input_error():
    proc = _python("""
        import dissipy as dp
        box = dp.Box.cubic(4.0)
        st = dp.random_state(box, density=1.0, types=["A"], temperature=1.0, seed=1)
        soft = dp.forces.SoftRepulsion()
        soft.params[("A", "A")] = dict(a=25.0, r_cut=1.0)
        try:
            dp.Simulation(st, box, forces=[soft],
                          integrator=dp.dynamics.VelocityVerlet(timestep=0.01), device="gpu")
        except dp.InputError as exc:
            print("PARAM", exc.param)
            print(exc)
    """)
    assert proc.returncode == 0, proc.stderr[-2000:]
    out = proc.stdout
    assert "PARAM device" in out
    assert "device = 'gpu': no usable GPU" in out
    assert "driver" in out and "dissipy[gpu]" in out and 'device = "cpu"' in out


def test_cli_without_gpu_exits_2_before_writing(tmp_path):
    out = tmp_path / "run"
    proc = subprocess.run([sys.executable, "-m", "dissipy.cli.main", "run", "--device", "gpu",
                           "-o", str(out), "--set", "run.steps=5"], capture_output=True,
                          text=True, env=clean_env(), cwd=tmp_path, timeout=600)
    assert proc.returncode == 2, (proc.stdout, proc.stderr)
    err = proc.stderr
    assert "Traceback" not in err
    assert "run.device" in err and "no usable GPU" in err
    assert "CUDA driver" in err and 'run.device = "cpu"' in err
    assert not out.exists()
