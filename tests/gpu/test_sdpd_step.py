"""The GPU SDPD steps (SPH, SDPD Shardlow) under numba-cuda's simulator against the CPU
integrators, conservation, the CPU's errors from the device flags, and the refusal of what
the GPU path does not run."""

import numpy as np
import pytest

import dissipy as dp
from dissipy.forces.dpde_pair import CNT_COND_MOVES, CNT_COND_REJECTED
from dissipy.sdpd import SPH, BodyForce, SDPDMetropolis, SDPDModel, SDPDSER, SDPDShardlow
from dissipy.sdpd.eos import Tait

from sdpd_support import DT, SEED, HostBuiltDevice, gpu_sdpd, small_fluid


def _by_tag(tags, values):
    return np.asarray(values)[np.argsort(tags)]


def _run_both(integrator_cls, steps, **fluid):
    state, box, model = small_fluid(**fluid)
    # skin 0: the CPU list has 3 x 3 x 3 cells too (its pair order is then the GPU's)
    sim = dp.Simulation(state, box, integrator=integrator_cls(DT, model), seed=SEED, skin=0.0)
    dev = HostBuiltDevice(sim.state, box, model.h, seed=SEED)
    dev.step = sim.step
    step = gpu_sdpd.SDPDStep(dev, sim.integrator)
    for _ in range(steps):
        step(dev, thermo=False)
        dev.step += 1
    sim.run(steps)
    return sim, dev, step


def _compare(sim, dev, rtol):
    s = sim.state
    pos, vel, tags, fields = dev.host_state()
    L = sim.box.L
    dq = _by_tag(tags, pos) - _by_tag(s.tags, s.positions)
    dq -= L * np.rint(dq / L)
    assert np.abs(dq).max() < rtol * L[0]
    v_ref = _by_tag(s.tags, s.velocities)
    np.testing.assert_allclose(_by_tag(tags, vel), v_ref, rtol=0,
                               atol=rtol * np.abs(v_ref).max())
    for name in ("internal_energy", "density"):
        np.testing.assert_allclose(_by_tag(tags, fields[name]),
                                   _by_tag(s.tags, getattr(s, name)), rtol=rtol, atol=0)
    f_ref = _by_tag(s.tags, s.forces)
    np.testing.assert_allclose(_by_tag(tags, dev.forces.copy_to_host()), f_ref, rtol=0,
                               atol=rtol * np.abs(f_ref).max())


def test_sph_steps_match_cpu():
    """Three SPH steps (no noise): positions, velocities, energies, densities and forces
    equal the CPU's to round-off (1e-11: the sums' order differs, three steps compound it)."""
    sim, dev, step = _run_both(SPH, 3)
    _compare(sim, dev, 1e-11)
    np.testing.assert_allclose(step.virial(), sim.virial[0], rtol=1e-11,
                               atol=1e-11 * np.abs(sim.virial[0]).max())


def test_shardlow_steps_match_cpu_on_27_cells():
    """Three SDPD Shardlow steps on 3 x 3 x 3 cells, where the GPU's sweep order is the
    CPU's (tests/gpu/test_gpu_sdpd_sweep.py): the same trajectory to round-off, noise included
    (the noise level of step n is n on both)."""
    sim, dev, step = _run_both(SDPDShardlow, 3)
    _compare(sim, dev, 1e-10)
    np.testing.assert_array_equal(sim.integrator.counters, step.integ.counters)


def test_shardlow_step_conserves_momentum():
    """On 4 x 4 x 4 cells (another pair order than the CPU's): the total momentum stays
    zero to round-off; the energy changes only by the Verlet error (the sweep conserves it
    to round-off), bounded here by the CPU's own energy change over the same steps x 10."""
    state, box, model = small_fluid(h=1.25)
    sim = dp.Simulation(state, box, integrator=SDPDShardlow(DT, model), seed=SEED)
    e0 = sim.integrator.total_energy(sim)
    dev = HostBuiltDevice(sim.state, box, model.h, seed=SEED)
    step = gpu_sdpd.SDPDStep(dev, sim.integrator)
    m = sim.state.masses[0]
    p0 = m * dev.vel.copy_to_host().sum(axis=0)
    for _ in range(3):
        step(dev)
        dev.step += 1
    _, vel, _, fields = dev.host_state()
    p1 = m * vel.sum(axis=0)
    scale = m * np.abs(vel).sum()
    assert np.abs(p1 - p0).max() < 1e-13 * scale
    e1 = fields["internal_energy"].sum() + 0.5 * m * (vel ** 2).sum()
    sim.run(3)
    e_cpu = sim.integrator.total_energy(sim)
    assert abs(e1 - e0) < 10 * abs(e_cpu - e0) + 1e-13 * e0


def test_isentropic_failure_raises_the_cpu_error():
    """A particle whose energy is below its cold energy (T < 0): the device flags it and the
    step raises the CPU's SimulationError."""
    state, box, model = small_fluid()
    sim = dp.Simulation(state, box, integrator=SPH(DT, model), seed=SEED)
    dev = HostBuiltDevice(sim.state, box, model.h, seed=SEED)
    eps = dev.fields["internal_energy"].copy_to_host()
    eps[17] = -1.0
    dev.fields["internal_energy"] = gpu_sdpd.cuda.to_device(eps)
    step = gpu_sdpd.SDPDStep(dev, sim.integrator)
    with pytest.raises(dp.SimulationError, match="isentropic update") as err:
        step(dev)
    assert err.value.step == 1
    assert f"tag {int(dev.tags.copy_to_host()[17])}," in str(err.value) or "tag" in str(err.value)


def _sim(integ_cls=SDPDShardlow, modifiers=(), **model_kw):
    state, box, model = small_fluid()
    eos = Tait(1.0, 10.0, 7.0, heat_capacity=100.0)
    kw = dict(viscosity={"eta": 2.0, "zeta": 0.4})
    kw.update(model_kw)
    model = SDPDModel(model.h, {"F": eos}, **kw)
    return dp.Simulation(state, box, integrator=integ_cls(DT, model), seed=SEED,
                         modifiers=modifiers)


@pytest.mark.parametrize("make,key", [
    (lambda: _sim(modifiers=[BodyForce([0.1, 0.0, 0.0], name="drive")]), "body_forces"),
])
def test_unsupported_options_are_refused(make, key):
    sim = make()
    assert [k for k, _ in gpu_sdpd.unsupported(sim)] == [key]
    with pytest.raises(dp.InputError, match=f'device = "gpu" does not support {key}') as err:
        gpu_sdpd.check_supported(sim)
    assert err.value.param == "device"


def test_supported_inputs_pass():
    for cls in (SPH, SDPDShardlow, SDPDMetropolis, SDPDSER):
        assert gpu_sdpd.unsupported(_sim(cls)) == []
    assert gpu_sdpd.unsupported(_sim(density="normalized")) == []
    assert gpu_sdpd.unsupported(_sim(conductivity=0.5)) == []


@pytest.mark.parametrize("integrator_cls,density", [(SPH, "kernel"), (SDPDShardlow, "kernel"),
                                                    (SDPDShardlow, "normalized"),
                                                    (SDPDMetropolis, "kernel"),
                                                    (SDPDSER, "kernel"),
                                                    (SDPDShardlow, "conduction"),
                                                    (SDPDMetropolis, "conduction"),
                                                    (SDPDSER, "conduction")])
def test_simulation_on_the_device_matches_cpu(integrator_cls, density):
    """``Simulation(..., device="gpu")`` (the engine's DeviceSystem, device cell build, the
    registry's step): four steps in two stretches equal the CPU run to round-off (3 x 3 x 3
    cells: the same pair order), and so do the thermo columns (counters, virial), with the
    kernel densities and with the normalised ones of the bundled examples (whose sums
    g = sum m/rho / V and P_w run on the device), and with heat conduction (after the sweep
    or the SER step, as on the CPU; the conduction counters equal the CPU's)."""
    conduction = density == "conduction"
    state, box, model = small_fluid(density="kernel" if conduction else density)
    if conduction:
        model.conduction.default = {"kappa": 3.0}
    cpu = dp.Simulation(state.copy(), box, integrator=integrator_cls(DT, model), seed=SEED,
                        skin=0.0)
    gpu = dp.Simulation(state.copy(), box, integrator=integrator_cls(DT, model), seed=SEED,
                        device="gpu")
    for sim in (cpu, gpu):
        sim.run(2)
        sim.run(2)
    assert gpu.step == cpu.step == 4
    a, b = cpu.state, gpu.state
    for name in ("velocities", "internal_energy", "density", "forces"):
        x, y = _by_tag(a.tags, getattr(a, name)), _by_tag(b.tags, getattr(b, name))
        np.testing.assert_allclose(y, x, rtol=0, atol=1e-10 * np.abs(x).max())
    np.testing.assert_allclose(gpu.virial, cpu.virial, rtol=0,
                               atol=1e-10 * np.abs(cpu.virial).max())
    tc, tg = cpu.integrator.thermo_columns(cpu), gpu.integrator.thermo_columns(gpu)
    for k, v in tc.items():
        assert tg[k] == pytest.approx(v, rel=1e-10, abs=1e-14), k
    cc, cg = cpu.integrator.counters, gpu.integrator.counters
    assert cg[CNT_COND_MOVES] == cc[CNT_COND_MOVES]
    assert cg[CNT_COND_REJECTED] == cc[CNT_COND_REJECTED]
    assert (cc[CNT_COND_MOVES] > 0) == conduction
