"""Whole GPU runs (dissipy.gpu.engine) under the simulator, against the CPU's.

After one step the positions and velocities of the GPU run differ from the CPU's by round-off
(~1e-15: the order of the sums over partners, and the wrap of the positions at every step
instead of at list rebuilds); the difference grows with the chaos of the dynamics (the
validation-tier run of test_run_cli.py measures 4e-14 after 30 steps). These fast tests make
1 to 3 steps (the simulator makes about one step per second at N = 100) and bound the
difference by 1e-12 after one step, 1e-11 after three.
"""

import pathlib
import sys

import numpy as np
import pytest

import dissipy as dp
from dissipy import InputError
from dissipy.dynamics.walls import Wall

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[1]))
from helpers import by_tag_result, dpd_thermostat, soft_fluid  # noqa: E402


def _pair(integ_factory, L=4.0, density=1.6):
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
    assert cpu.state.n == 102
    cpu.run(1)
    gpu.run(1)
    assert gpu.step == 1 and gpu.noise_step == 1
    dq, dv = _diff(cpu, gpu)
    assert dq < 1e-12 and dv < 1e-12, (dq, dv)
    cpu.run(2)
    gpu.run(2)
    dq, dv = _diff(cpu, gpu)
    assert dq < 1e-11 and dv < 1e-11, (dq, dv)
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
    cpu.run(2)
    gpu.run(2)
    dq, dv = _diff(cpu, gpu)
    assert dq < 1e-11 and dv < 1e-11, (dq, dv)


def test_stretches_do_not_change_the_trajectory():
    """The state goes to the host and back between two run() calls: same bits."""
    _, a = _pair(lambda th: dp.dynamics.VelocityVerlet(timestep=0.03, thermostat=th))
    _, b = _pair(lambda th: dp.dynamics.VelocityVerlet(timestep=0.03, thermostat=th))
    a.run(3)
    b.run(1)
    b.run(2)
    ra, rb = by_tag_result(a), by_tag_result(b)
    np.testing.assert_array_equal(ra["positions"], rb["positions"])
    np.testing.assert_array_equal(ra["velocities"], rb["velocities"])


def test_nve_conserves_energy():
    box, state, soft = soft_fluid(L=4.0, density=1.6, state_seed=4)
    sim = dp.Simulation(state, box, forces=[soft],
                        integrator=dp.dynamics.VelocityVerlet(timestep=0.005), device="gpu")
    e0 = sim.potential_energy + sim.state.kinetic_energy()
    sim.run(3)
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
    box = dp.Box([4.0, 4.0, 4.0], periodic=[True, True, False])
    walls = [Wall(side="lo", axis="z", name="floor"), Wall(side="hi", axis="z", name="top")]
    text = _refusal(box=box, modifiers=walls)
    assert "'floor'" in text and "'top'" in text


def test_device_value_checked():
    box, state, soft = soft_fluid(L=4.0, density=2.0)
    with pytest.raises(InputError, match="device = 'tpu'"):
        dp.Simulation(state, box, forces=[soft],
                      integrator=dp.dynamics.VelocityVerlet(timestep=0.02), device="tpu")


def test_blow_up_is_reported_with_the_tag_and_step():
    box, state, soft = soft_fluid(L=4.0, density=1.6, state_seed=4)
    sim = dp.Simulation(state, box, forces=[soft],
                        integrator=dp.dynamics.VelocityVerlet(timestep=0.01), device="gpu")
    sim.run(1)
    row = 5
    tag = int(sim.state.tags[row])
    sim.state.positions[row, 1] = np.nan
    with pytest.raises(dp.SimulationError) as err:
        sim.run(3)
    assert err.value.kind == "nan" and err.value.step == 2
    assert f"particle tag {tag}" in str(err.value)
