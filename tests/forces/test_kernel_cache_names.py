"""Kernels compiled in different processes and loaded together from numba's cache.

Each specialisation of a loop factory (pair style, thermostat, scheme) is its own compiled
function. When two specialisations are compiled by two processes into one cache (``dissipy
warmup`` workers, two runs at once, a ``hugoniot`` series) and a third process loads both, their
machine-code symbols must differ: numba names a function after its qualified name and a
per-process counter, so two closures of one factory compiled in two fresh processes get the
same symbol, and the second one loaded silently runs the first one's code (an LJ run computing
soft forces). This test compiles a soft-only and an LJ-only pair loop in two processes sharing
an empty cache (the second process loads the soft loop, then compiles the LJ one: its counter
then stands where the first process's stood), loads both in a third and compares each energy
with its NumPy reference.
"""

import json
import os
import subprocess
import sys
import textwrap

import pytest

SCRIPT = textwrap.dedent("""
    import itertools, json, sys
    import numpy as np
    from numba.core import bytecode
    # every function numba compiles here gets the same per-process counter value: what two
    # fresh processes compiling in step with each other give (made certain, not left to luck)
    bytecode.FunctionIdentity._unique_ids = itertools.repeat(7)
    from dissipy import Box, Simulation, dynamics, forces, random_state

    def energy(style):
        box = Box.cubic(4.0)
        state = random_state(box, n=60, types=["A"], temperature=1.0, seed=3)
        if style == "soft":
            f = forces.SoftRepulsion(); f.params[("A", "A")] = dict(a=25.0, r_cut=1.0)
        else:
            f = forces.LennardJones(); f.params[("A", "A")] = dict(epsilon=1.0, sigma=0.5,
                                                                   r_cut=1.2)
        sim = Simulation(state, box, forces=[f], seed=1,
                         integrator=dynamics.VelocityVerlet(timestep=0.001))
        return sim.potential_energy, state.positions.tolist()

    print(json.dumps({s: energy(s) for s in sys.argv[1:]}))
""")


def _reference(style, positions):
    import numpy as np

    x = np.asarray(positions)
    d = x[:, None, :] - x[None, :, :]
    d -= 4.0 * np.round(d / 4.0)
    r = np.sqrt((d ** 2).sum(-1))[np.triu_indices(len(x), 1)]
    if style == "soft":
        r = r[r < 1.0]
        return float((25.0 / 2.0 * (1.0 - r) ** 2).sum())
    r = r[r < 1.2]

    def lj(s):
        return 4.0 * ((0.5 / s) ** 12 - (0.5 / s) ** 6)
    return float((lj(r) - lj(1.2)).sum())


def _run(cache, *styles):
    env = dict(os.environ, NUMBA_CACHE_DIR=str(cache), NUMBA_NUM_THREADS="1")
    out = subprocess.run([sys.executable, "-c", SCRIPT, *styles], env=env, text=True,
                         capture_output=True, timeout=600)
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout.splitlines()[-1])


def test_specialisations_compiled_in_two_processes_load_together(tmp_path):
    cache = tmp_path / "cache"
    first = _run(cache, "soft")                # compiles the soft loop
    second = _run(cache, "soft", "lj")         # loads it, compiles the LJ loop
    together = _run(cache, "soft", "lj")       # loads both
    for style, alone in (("soft", first), ("lj", second)):
        ref = _reference(style, alone[style][1])
        assert alone[style][0] == pytest.approx(ref, rel=1e-10)
        assert together[style][0] == pytest.approx(ref, rel=1e-10), (
            f"{style}: loaded from the cache beside the other loop it gives "
            f"{together[style][0]} instead of {ref}")
