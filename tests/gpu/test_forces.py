"""The GPU force loop (dissipy.gpu.forces) against the CPU's pair_forces, under the simulator.

Same positions, velocities and noise (seed, STREAM_DPD_FORCE, step): every pair force is
the CPU's to the bit and only the order of the sums over a particle's partners differs, so
forces, energy and virial agree to round-off: ``rtol = 1e-12`` (the sums have ~40 terms of
similar size, each rounding error ~1e-16 relative) with an absolute floor of 1e-11 times the
largest force for components that nearly cancel.
"""

import pathlib
import sys

import numpy as np
import pytest

import dissipy as dp

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[1]))
from helpers import dpd_thermostat, soft_fluid  # noqa: E402


def _system(noise="gaussian", lj=False, step=0):
    types = ("A", "B")
    box, state, soft = soft_fluid(L=4.0, types=types, masses={"A": 1.0, "B": 2.0}, state_seed=3)
    forces = [soft]
    if lj:
        f = dp.forces.LennardJones()
        f.params[(list(types), list(types))] = dict(epsilon=0.01, sigma=0.4, r_cut=0.9)
        forces.append(f)
    th = dpd_thermostat(types, noise=noise, gamma_perp=1.0)
    integ = dp.dynamics.VelocityVerlet(timestep=0.03, thermostat=th)
    cpu = dp.Simulation(state.copy(), box, forces=forces, integrator=integ, seed=11)
    gpu = dp.Simulation(state.copy(), box, forces=forces, integrator=integ, seed=11,
                        device="gpu")
    return cpu, gpu


def _by_tag(tags, a):
    return a[np.argsort(tags)]


@pytest.mark.parametrize("noise,lj", [("gaussian", False), ("uniform", True)])
def test_forces_energy_virial_match_cpu(noise, lj):
    cpu, gpu = _system(noise, lj)
    step = 7
    cpu._noise_step = step
    cpu.compute_forces(cpu.state.velocities, with_thermostat=True)
    dev = gpu.engine
    dev.upload(gpu)
    dev.rebuild()
    dev.noise_step = step
    dev.compute_forces(dev.vel, True, thermo=True)
    f_gpu = _by_tag(dev.tags.copy_to_host(), dev.forces.copy_to_host())
    f_cpu = _by_tag(cpu.state.tags, cpu.state.forces)
    scale = np.abs(f_cpu).max()
    np.testing.assert_allclose(f_gpu, f_cpu, rtol=1e-12, atol=1e-11 * scale)
    part = dev.part.copy_to_host()
    assert np.sum(part[:, 0]) == pytest.approx(cpu.potential_energy, rel=1e-12)
    tot = part[:, 2:14].sum(axis=0)
    vir = np.concatenate([tot[:6], tot[:6] + tot[6:]])
    np.testing.assert_allclose(vir, cpu.virial.ravel(), rtol=1e-12,
                               atol=1e-11 * np.abs(cpu.virial).max())
    # the thermostat acts (the comparison is not of the conservative part alone)
    cpu.compute_forces(cpu.state.velocities, with_thermostat=False)
    assert np.abs(_by_tag(cpu.state.tags, cpu.state.forces) - f_cpu).max() > 1.0


def test_momentum_conserved_and_noise_changes_with_step():
    _, gpu = _system()
    dev = gpu.engine
    dev.rebuild()
    out = []
    for step in (1, 2):
        dev.noise_step = step
        dev.compute_forces(dev.vel, True)
        f = dev.forces.copy_to_host()
        out.append(_by_tag(dev.tags.copy_to_host(), f))
        # each pair force is exactly antisymmetric; the total is zero to round-off
        assert np.abs(f.sum(axis=0)).max() < 1e-12 * np.abs(f).sum()
    assert np.abs(out[0] - out[1]).max() > 1e-3  # another step, other random numbers
