"""A whole run through ``dissipy run --device gpu`` (the user's entry point), under the
simulator, against the same input run with ``--device cpu``.

Both compare the unwrapped positions and the velocities of the final checkpoint (by tag)
and every thermo column. The fast test makes 4 steps (N = 102; measured: max difference
8.9e-16 in positions and velocities, thermo columns within 3e-15 relative; bound 1e-10).
The validation-tier one makes 30 steps at N = 160 (measured: 7.1e-15 in positions, 3.9e-14
in velocities, thermo columns within 1.2e-12 relative, the largest on an off-diagonal
pressure that nearly cancels; bound 1e-9, for the growth of round-off differences with the
chaos of the dynamics on another machine or seed). The total-momentum columns are ~1e-13
(zero to round-off) and compared with the absolute bound only.
"""

import numpy as np
import pytest

from dissipy.cli.main import main
from dissipy.io.checkpoint import read_checkpoint
from dissipy.io.thermo_csv import read_thermo

INPUT = """
title = "GPU vs CPU: velocity Verlet with the DPD thermostat"
units = "reduced"

[system]
box = 4.0
types = ["A", "B"]
masses = {{ A = 1.0, B = 1.5 }}

[system.fill]
method = "random"
density = {density}
fractions = {{ A = 0.5, B = 0.5 }}

[[pair.soft]]
types = [["A", "B"], ["A", "B"]]
a = 25.0
r_cut = 1.0

[dynamics]
integrator = "velocity_verlet"
timestep = 0.03
temperature = 1.0
seed = 7

[[dynamics.thermostat]]
types = [["A", "B"], ["A", "B"]]
gamma = 4.5
gamma_perp = 0.5
r_cut = 1.0

[run]
steps = {steps}
check_every = {every}

[output.thermo]
every = {every}

[output.checkpoint]
every = 0
"""


def _run(tmp_path, device, density, steps, every):
    src = tmp_path / "gpu_vs_cpu.toml"
    src.write_text(INPUT.format(density=density, steps=steps, every=every))
    out = tmp_path / device
    assert main(["run", str(src), "--device", device, "-o", str(out), "-q"]) == 0
    columns, _, rows = read_thermo(out / "thermo.csv")
    ck = read_checkpoint(out / "checkpoint.h5")
    st = ck.state()
    order = np.argsort(st.tags)
    # unwrapped: the GPU wraps at every step, the CPU at list rebuilds
    return (columns, np.array(rows), st.unwrapped_positions(ck.box)[order],
            st.velocities[order], st.n)


def _compare(tmp_path, density, steps, every, tol):
    c_cols, c_rows, c_q, c_v, n = _run(tmp_path, "cpu", density, steps, every)
    g_cols, g_rows, g_q, g_v, n_gpu = _run(tmp_path, "gpu", density, steps, every)
    assert c_cols == g_cols and c_rows.shape == g_rows.shape and n == n_gpu
    dq = float(np.abs(c_q - g_q).max())
    dv = float(np.abs(c_v - g_v).max())
    print(f"\nN = {n}, {steps} steps: max |dq| = {dq:.2e}, max |dv| = {dv:.2e}")
    for k, name in enumerate(c_cols):
        rel = np.abs(c_rows[:, k] - g_rows[:, k]) / np.maximum(np.abs(c_rows[:, k]), 1e-12)
        print(f"  {name}: max relative difference {rel.max():.2e}")
    assert dq < tol and dv < tol, (dq, dv)
    np.testing.assert_allclose(g_rows, c_rows, rtol=tol, atol=tol)
    return n


def test_cli_gpu_run_matches_cpu(tmp_path):
    n = _compare(tmp_path, density=1.6, steps=4, every=2, tol=1e-10)
    assert n == 102


@pytest.mark.validate
def test_cli_gpu_run_matches_cpu_30_steps(tmp_path):
    n = _compare(tmp_path, density=2.5, steps=30, every=5, tol=1e-9)
    assert n == 160


def test_gpu_run_resumes_bit_for_bit(tmp_path):
    """2 steps, then --resume to 3 (on the GPU: run.device is in the saved input) gives the
    bits of 3 steps in one go (the GPU trajectory does not depend on where stretches end,
    and the checkpoint carries the forces between steps)."""
    src = tmp_path / "in.toml"
    src.write_text(INPUT.format(density=1.6, steps=3, every=1))
    assert main(["run", str(src), "--device", "gpu", "-o", str(tmp_path / "ref"), "-q"]) == 0
    assert main(["run", str(src), "--device", "gpu", "-o", str(tmp_path / "cut"), "-q",
                 "--set", "run.steps=2"]) == 0
    assert main(["run", "--resume", str(tmp_path / "cut"), "-q", "--set", "run.steps=3"]) == 0
    a = read_checkpoint(tmp_path / "ref" / "checkpoint.h5")
    b = read_checkpoint(tmp_path / "cut" / "checkpoint.h5")
    assert a.step == b.step == 3
    sa, sb = a.state(), b.state()
    oa, ob = np.argsort(sa.tags), np.argsort(sb.tags)
    for name in ("positions", "velocities", "forces", "image"):
        np.testing.assert_array_equal(getattr(sa, name)[oa], getattr(sb, name)[ob])
