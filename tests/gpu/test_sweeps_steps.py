"""Whole GPU steps of the sweep integrators (dissipy.gpu.sweeps.make_fd_step and
make_dpde_step) under the simulator, on a small soft fluid (N = 60).

The GPU visits the pairs in another order than the CPU (cell tasks instead of x-row tasks
and Verlet lists), so trajectories differ after a step (another realisation of the same
law); what must hold exactly are the conservation laws of the schemes: total momentum
(every step) and, for the DPDE sweeps, the total energy up to the Verlet error of the
conservative forces (here without conservative forces: to round-off, 1e-11 relative over
3 steps). On isolated pairs (farther apart than the cut-off, where the order cannot
matter) the GPU run equals the CPU run step by step to round-off (1e-12): the step order,
the streams and the noise level are the CPU's. Skipped where ``Simulation(device="gpu")``
is not wired yet.
"""

import os
import sys

import numba
import numpy as np
import pytest

if "numba.cuda" not in sys.modules:
    os.environ["NUMBA_ENABLE_CUDASIM"] = "1"
    numba.config.reload_config()
from dissipy.gpu import runtime  # noqa: E402

if not runtime.simulating():  # the mode of the loaded numba.cuda (conftest.py)
    pytest.skip("numba.cuda was imported without the simulator; run tests/gpu on their own",
                allow_module_level=True)

import dissipy as dp  # noqa: E402


def _state(n=60, L=4.0, seed=3, with_eps=False):
    rng = np.random.default_rng(seed)
    pos = rng.uniform(0.0, L, (n, 3))
    vel = rng.normal(size=(n, 3))
    vel -= vel.mean(0)
    kw = {}
    if with_eps:
        kw["internal_energy"] = rng.uniform(5.0, 7.0, n)
    state = dp.State(pos, vel, np.ones(n), np.zeros(n, np.int64), ["A"], **kw)
    return dp.Box.cubic(L), state


def _pairs_state(seed=4):
    """8 pairs (r = 0.3 .. 0.9) at least 2 apart in a periodic box of 6, half of them
    across the x boundary, with internal energies."""
    rng = np.random.default_rng(seed)
    pos = []
    for a in range(2):
        for b in range(2):
            for c in range(2):
                centre = np.array([0.02 + 3.0 * a, 1.4 + 3.0 * b, 1.6 + 3.0 * c])
                d = rng.normal(size=3)
                d *= rng.uniform(0.15, 0.45) / np.linalg.norm(d)
                pos += [centre + d, centre - d]
    n = len(pos)
    state = dp.State(np.mod(np.array(pos), 6.0), 0.5 * rng.normal(size=(n, 3)), np.ones(n),
                     np.zeros(n, np.int64), ["A"], tags=rng.permutation(n) * 3 + 1,
                     internal_energy=rng.uniform(5.0, 7.0, n))
    return dp.Box.cubic(6.0), state


def _sim(integrator, with_eps=False, state=None, device="gpu"):
    box, state = _state(with_eps=with_eps) if state is None else state
    try:
        return dp.Simulation(state.copy(), box, forces=[], integrator=integrator, seed=5,
                             device=device)
    except TypeError as exc:  # the device key is not wired on this branch
        pytest.skip(f"Simulation(device=...) not available: {exc}")


def _energy(sim):
    s = sim.state
    return 0.5 * float((s.masses[:, None] * s.velocities ** 2).sum()) + \
        float(s.internal_energy.sum())


@pytest.mark.parametrize("name, strang", [("shardlow", False), ("shardlow", True),
                                          ("peters", False)])
def test_fd_steps_conserve_momentum(name, strang):
    th = dp.forces.DPDThermostat(kT=1.0)
    th.params[("A", "A")] = dict(gamma=4.5, r_cut=1.0)
    cls = dp.dynamics.Shardlow if name == "shardlow" else dp.dynamics.PetersOU
    kw = {"splitting": "strang"} if strang else {}
    sim = _sim(cls(timestep=0.04, thermostat=th, **kw))
    p0 = (sim.state.masses[:, None] * sim.state.velocities).sum(0)
    v0 = sim.state.velocities.copy()
    sim.run(3)
    assert sim.step == 3
    p1 = (sim.state.masses[:, None] * sim.state.velocities).sum(0)
    np.testing.assert_allclose(p1, p0, atol=1e-12)
    assert not np.allclose(np.sort(sim.state.velocities.ravel()), np.sort(v0.ravel()))


@pytest.mark.parametrize("cls", ["DPDEShardlow", "DPDEMetropolis", "DPDESER"])
def test_dpde_steps_conserve_energy_and_momentum(cls):
    th = dp.forces.DPDEThermostat()
    th.params[("A", "A")] = dict(sigma=3.0, kappa=1.0, r_cut=1.0)
    laws = dp.statelaws.StateLaws({"A": dp.statelaws.IdealLaw(10.0)})
    integ = getattr(dp.dynamics, cls)(timestep=0.04, thermostat=th, laws=laws)
    sim = _sim(integ, with_eps=True)
    e0 = _energy(sim)
    p0 = (sim.state.masses[:, None] * sim.state.velocities).sum(0)
    sim.run(3)
    assert _energy(sim) == pytest.approx(e0, rel=1e-11)
    p1 = (sim.state.masses[:, None] * sim.state.velocities).sum(0)
    np.testing.assert_allclose(p1, p0, atol=1e-12)
    assert integ.counters[0] > 0  # pair moves were made (and counted)


def _fd(name, strang=False):
    th = dp.forces.DPDThermostat(kT=1.0)
    th.params[("A", "A")] = dict(gamma=4.5, gamma_perp=1.0, r_cut=1.0)
    cls = dp.dynamics.Shardlow if name == "shardlow" else dp.dynamics.PetersOU
    return cls(timestep=0.04, thermostat=th, **({"splitting": "strang"} if strang else {}))


def _dpde(cls):
    th = dp.forces.DPDEThermostat()
    th.params[("A", "A")] = dict(sigma=3.0, kappa=1.0, sigma_perp=0.5, r_cut=1.0)
    laws = dp.statelaws.StateLaws({"A": dp.statelaws.IdealLaw(3.0)})
    return getattr(dp.dynamics, cls)(timestep=0.2 if cls == "DPDEMetropolis" else 0.04,
                                      thermostat=th, laws=laws)


@pytest.mark.parametrize("make", [lambda: _fd("shardlow"), lambda: _fd("shardlow", True),
                                  lambda: _fd("peters"), lambda: _dpde("DPDEShardlow"),
                                  lambda: _dpde("DPDEMetropolis"), lambda: _dpde("DPDESER")],
                         ids=["shardlow", "shardlow-strang", "peters", "dpde_shardlow",
                              "dpde_metropolis", "dpde_ser"])
def test_isolated_pairs_steps_equal_cpu(make):
    state = _pairs_state()
    cpu = _sim(make(), state=state, device="cpu")
    gpu = _sim(make(), state=state)
    for _ in range(2):
        cpu.run(1)
        gpu.run(1)
        oc, og = np.argsort(cpu.state.tags), np.argsort(gpu.state.tags)
        np.testing.assert_allclose(gpu.state.velocities[og], cpu.state.velocities[oc],
                                   rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(gpu.state.unwrapped_positions(gpu.box)[og],
                                   cpu.state.unwrapped_positions(cpu.box)[oc], rtol=1e-12,
                                   atol=1e-12)
        np.testing.assert_allclose(gpu.state.internal_energy[og],
                                   cpu.state.internal_energy[oc], rtol=1e-12)
    if hasattr(cpu.integrator, "counters"):
        np.testing.assert_array_equal(gpu.integrator.counters, cpu.integrator.counters)
