"""Whole GPU runs (dissipy.gpu.engine) under the simulator, against the CPU's.

Measured (this file's systems, N = 160): after 1 step positions and velocities of the GPU run
differ from the CPU's by ~1e-15 (the order of the sums over partners, and the wrap of the
positions at every step instead of at list rebuilds); the difference grows with the chaos
of the dynamics, by a factor ~10 every few steps, to ~1e-10 after 20 steps. The tests bound
it by 1e-12 after one step and 1e-7 after 20.
"""

import pathlib
import sys

import numpy as np
import pytest

import dissipy as dp
from dissipy import InputError

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[1]))
from helpers import by_tag_result, dpd_thermostat, soft_fluid  # noqa: E402


def _pair(integ_factory, L=4.0, density=2.5, device_kw=None):
    types = ("A", "B")
    box, state, soft = soft_fluid(L=L, density=density, types=types,
                                  masses={"A": 1.0, "B": 1.5}, state_seed=2)
    out = []
    for device in ("cpu", "gpu"):
        integ = integ_factory(dpd_thermostat(types, gamma_perp=0.5))
        out.append(dp.Simulation(state.copy(), box, forces=[soft], integrator=integ, seed=5,
                                 device=device))
    return out


def _diff(a, b):
    ra, rb = by_tag_result(a), by_tag_result(b)
    np.testing.assert_array_equal(ra["tags"], rb["tags"])
    return (float(np.abs(ra["positions"] - rb["positions"]).max()),
            float(np.abs(ra["velocities"] - rb["velocities"]).max()))


def test_velocity_verlet_thermostat_matches_cpu():
    cpu, gpu = _pair(lambda th: dp.dynamics.VelocityVerlet(timestep=0.03, thermostat=th))
    assert cpu.state.n == 160
    cpu.run(1)
    gpu.run(1)
    assert gpu.step == 1 and gpu.noise_step == 1
    dq, dv = _diff(cpu, gpu)
    assert dq < 1e-12 and dv < 1e-12, (dq, dv)
    cpu.run(19)
    gpu.run(19)
    dq, dv = _diff(cpu, gpu)
    assert dq < 1e-7 and dv < 1e-7, (dq, dv)
    # the observables of the last force evaluation came back with the state
    assert gpu.potential_energy == pytest.approx(cpu.potential_energy, rel=1e-7)
    np.testing.assert_allclose(gpu.virial, cpu.virial, rtol=1e-6, atol=1e-6)
    assert gpu.virial_has_thermostat
    # and the momentum is conserved (pair forces exactly antisymmetric)
    p = (gpu.state.masses[:, None] * gpu.state.velocities).sum(axis=0)
    p0 = (cpu.state.masses[:, None] * cpu.state.velocities).sum(axis=0)
    np.testing.assert_allclose(p, p0, atol=1e-10)


def test_groot_warren_matches_cpu():
    cpu, gpu = _pair(lambda th: dp.dynamics.GrootWarren(timestep=0.03, thermostat=th, lam=0.65))
    cpu.run(3)
    gpu.run(3)
    dq, dv = _diff(cpu, gpu)
    assert dq < 1e-11 and dv < 1e-11, (dq, dv)


def test_stretches_do_not_change_the_trajectory():
    """The state goes to the host and back between two run() calls: same bits."""
    _, a = _pair(lambda th: dp.dynamics.VelocityVerlet(timestep=0.03, thermostat=th))
    _, b = _pair(lambda th: dp.dynamics.VelocityVerlet(timestep=0.03, thermostat=th))
    a.run(8)
    for _ in range(4):
        b.run(2)
    ra, rb = by_tag_result(a), by_tag_result(b)
    np.testing.assert_array_equal(ra["positions"], rb["positions"])
    np.testing.assert_array_equal(ra["velocities"], rb["velocities"])


def test_nve_conserves_energy():
    box, state, soft = soft_fluid(L=4.0, density=2.5, state_seed=4)
    sim = dp.Simulation(state, box, forces=[soft],
                        integrator=dp.dynamics.VelocityVerlet(timestep=0.005), device="gpu")
    e0 = sim.potential_energy + sim.state.kinetic_energy()
    sim.run(10)
    e1 = sim.potential_energy + sim.state.kinetic_energy()
    # velocity Verlet: the energy error is O(dt^2) and bounded, ~1e-4 of |E| here
    assert abs(e1 - e0) < 1e-3 * abs(e0), (e0, e1)
    assert not sim.virial_has_thermostat


def _refusal(**kw):
    box, state, soft = soft_fluid(L=kw.pop("L", 4.0), density=2.0, state_seed=1)
    integ = kw.pop("integrator", None) or dp.dynamics.VelocityVerlet(
        timestep=0.02, thermostat=dpd_thermostat())
    with pytest.raises(InputError) as err:
        dp.Simulation(state, kw.pop("box", box), forces=[soft], integrator=integ, seed=1,
                      device="gpu", **kw)
    assert err.value.param == "device"
    return str(err.value)


def test_refuses_what_it_does_not_run():
    text = _refusal(integrator=dp.dynamics.LangevinBAOAB(timestep=0.02))
    assert "'langevin'" in text and 'device = "cpu"' in text
    text = _refusal(L=2.5)
    assert "system.box" in text and "at least 3" in text
    text = _refusal(box=dp.Box([4.0, 4.0, 4.0], periodic=[True, True, False]))
    assert "system.periodic" in text
    wall = dp.dynamics.Wall(axis=2, side="lo", name="floor") if hasattr(dp.dynamics, "Wall") \
        else None
    if wall is not None:
        box = dp.Box([4.0, 4.0, 4.0], periodic=[True, True, False])
        text = _refusal(box=box, modifiers=[wall])
        assert "floor" in text


def test_device_value_checked():
    box, state, soft = soft_fluid(L=4.0, density=2.0)
    with pytest.raises(InputError, match="device = 'tpu'"):
        dp.Simulation(state, box, forces=[soft],
                      integrator=dp.dynamics.VelocityVerlet(timestep=0.02), device="tpu")
