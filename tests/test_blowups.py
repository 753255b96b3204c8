"""Numerical blow-ups end in a SimulationError (with a kind and a step), never a raw exception.

The pair kernels never raise: they flag particles whose force (sweeps: velocity) or position
is NaN or infinite (two particles at r = 0 give 0 * inf = NaN), and :class:`dissipy.Simulation` turns
the flags into :class:`dissipy.SimulationError`; the sweeps and the state checks already
report theirs. One blow-up per integrator family, the flags of the public
:func:`dissipy.forces.driver.pair_forces` on hand-made pairs, and the command line.
"""

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import dissipy as dp
from dissipy.config import build_simulation, load_file
from dissipy.errors import SIMULATION_ERROR_KINDS
from dissipy.forces.driver import (
    BAD_COINCIDENT,
    BAD_POSITION,
    FL_BAD_ROWS,
    FL_PARTNER,
    FL_TAG,
    FL_WHAT,
    NFLAGS,
    blowup_error,
    pair_forces,
    pair_forces_parallel,
    row_order,
)
from dissipy.forces.sweep import SHARDLOW_S1, fd_sweep, fd_sweep_parallel
from dissipy.neighbor.verlet import NeighborList

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples"


def _pair_call(positions, a=25.0, rc=1.0, L=5.0):
    """Soft-repulsion forces of particles at ``positions`` (one row per particle, each
    listing the later ones), through the public wrapper; returns forces, energy, flags."""
    pos = np.asarray(positions, dtype=np.float64)
    n = pos.shape[0]
    soft = dp.forces.SoftRepulsion()
    soft.params[("A", "A")] = {"a": a, "r_cut": rc}
    prm = soft.compile(["A"])[None]
    nbr = np.full((n, max(n - 1, 1)), -1, np.int64)
    count = np.zeros(n, np.int64)
    for i in range(n):
        later = np.arange(i + 1, n)
        nbr[i, :later.size] = later
        count[i] = later.size
    forces = np.zeros((n, 3))
    virial = np.zeros((2, 6))
    flags = np.full(NFLAGS, 99, np.int64)   # overwritten by the call
    energy, _ = pair_forces(pos, np.zeros((n, 3)), np.zeros(n, np.int64),
                            np.arange(10, 10 + n, dtype=np.int64), np.full(3, L),
                            np.ones(3, np.bool_), nbr, count, np.full((1, 1), rc * rc),
                            np.array([soft.style_id], np.int64), prm, soft.tables(), False,
                            np.zeros((1, 1, 8)), 0.01, 1, 1, True, False, forces, virial,
                            row_order(n), flags)
    return forces, energy, flags


def test_a_normal_pair_gives_the_soft_force_and_no_flag():
    r = 0.6
    forces, energy, flags = _pair_call([[1.0, 1.0, 1.0], [1.0 + r, 1.0, 1.0]])
    # F = a (1 - r/rc) e_ij on i, e_ij = (q_i - q_j)/r = -x
    assert forces[0] == pytest.approx([-25.0 * (1 - r), 0.0, 0.0], rel=1e-14)
    assert forces[1] == pytest.approx([25.0 * (1 - r), 0.0, 0.0], rel=1e-14)
    assert energy == pytest.approx(0.5 * 25.0 * (1 - r) ** 2, rel=1e-14)
    assert flags.tolist() == [0, -1, -1, 0]
    assert blowup_error(flags, 3) is None


def test_a_pair_at_zero_distance_is_flagged_with_its_tags():
    forces, _, flags = _pair_call([[1.0, 1.0, 1.0], [1.0, 1.0, 1.0], [1.5, 1.0, 1.0]])
    assert flags[FL_BAD_ROWS] == 2          # both particles of the pair (NaN forces)
    assert flags[FL_WHAT] == BAD_COINCIDENT
    assert (flags[FL_TAG], flags[FL_PARTNER]) == (10, 11)
    assert np.isnan(forces[:2]).all() and np.isfinite(forces[2]).all()
    err = blowup_error(flags, 7)
    assert isinstance(err, dp.SimulationError)
    assert (err.kind, err.step) == ("force", 7)
    assert "force" in SIMULATION_ERROR_KINDS
    assert "tag 10 and tag 11 are at the same position" in str(err)
    assert "(1 more particle(s) affected)" in str(err)
    assert str(err).startswith("step 7: ")


def test_a_nan_position_is_flagged():
    _, _, flags = _pair_call([[1.0, 1.0, 1.0], [np.nan, 1.0, 1.0]])
    assert flags[FL_BAD_ROWS] == 1
    assert (flags[FL_WHAT], flags[FL_TAG]) == (BAD_POSITION, 11)
    err = blowup_error(flags, 2)
    assert err.kind == "nan" and "position of particle tag 11" in str(err)


def test_the_threaded_kernels_flag_the_same_pair():
    """Large runs take the threaded force loop and sweep: same flags as the serial ones."""
    box = dp.Box.cubic(8.0)
    s = dp.random_state(box, density=3.0, types=["A"], temperature=1.0, seed=1)
    s.positions[7] = s.positions[3]
    nl = NeighborList(1.0, 0.4)
    nl.build(s, box, 0)
    assert nl.colourable
    soft = dp.forces.SoftRepulsion()
    soft.params[("A", "A")] = {"a": 25.0, "r_cut": 1.0}
    th = dp.forces.DPDThermostat(kT=1.0)
    th.params[("A", "A")] = {"gamma": 4.5, "r_cut": 1.0}
    prm, rows = soft.compile(["A"])[None], th.compile(["A"])
    found = []
    for kernel in (pair_forces, pair_forces_parallel):
        flags = np.zeros(NFLAGS, np.int64)
        kernel(s.positions, s.velocities, s.typeid, s.tags, box.L, box.periodic_array, nl.nbr,
               nl.count, np.ones((1, 1)), np.array([soft.style_id], np.int64), prm,
               soft.tables(), True, rows, 0.04, 3, 5, True, False, np.zeros((s.n, 3)),
               np.zeros((2, 6)), nl.schedule, flags)
        found.append(flags.tolist())
    for sweep in (fd_sweep, fd_sweep_parallel):
        flags = np.zeros(NFLAGS, np.int64)
        sweep(s.positions, s.velocities.copy(), 1.0 / s.masses, s.typeid, s.tags, box.L,
              box.periodic_array, nl.nbr, nl.count, rows, 1.0, 0.04, 3, 5, True, SHARDLOW_S1,
              False, nl.schedule, flags)
        found.append(flags.tolist())
    assert found[0][FL_WHAT] == BAD_COINCIDENT
    assert sorted(found[0][FL_TAG:FL_PARTNER + 1]) == [3, 7]
    assert found[0][FL_BAD_ROWS] >= 1
    assert found[1] == found[0]
    assert found[3] == found[2] and found[2][FL_WHAT] == BAD_COINCIDENT
    assert sorted(found[2][FL_TAG:FL_PARTNER + 1]) == [3, 7]


def _soft_sim(integrator, state_seed=1):
    box = dp.Box.cubic(5.0)
    state = dp.lattice_state(box, 4, "sc", temperature=1.0, seed=state_seed)
    soft = dp.forces.SoftRepulsion()
    soft.params[("A", "A")] = {"a": 25.0, "r_cut": 1.0}
    return dp.Simulation(state, box, forces=[soft], integrator=integrator, seed=3)


COINCIDENT_SCHEMES = {
    "velocity_verlet": lambda th: dp.dynamics.VelocityVerlet(0.01, th),
    "groot_warren": lambda th: dp.dynamics.GrootWarren(0.01, th),
    "shardlow": lambda th: dp.dynamics.Shardlow(0.01, th),        # flagged by the sweep
    "peters": lambda th: dp.dynamics.PetersOU(0.01, th, splitting="strang"),
}


@pytest.mark.parametrize("name", list(COINCIDENT_SCHEMES))
def test_two_particles_at_one_position_stop_the_run_at_the_next_step(name):
    th = dp.forces.DPDThermostat(kT=1.0)
    th.params[("A", "A")] = {"gamma": 4.5, "r_cut": 1.0}
    sim = _soft_sim(COINCIDENT_SCHEMES[name](th))
    s = sim.state
    # same position, velocity and force: without a thermostat they would stay together
    s.positions[1] = s.positions[0]
    s.velocities[1] = s.velocities[0]
    s.forces[1] = s.forces[0]
    tags = sorted(int(t) for t in s.tags[:2])
    sim.update_neighbors(force=True)     # the pair is listed (at r = 0)
    with pytest.raises(dp.SimulationError) as info:
        sim.run(5)
    err = info.value
    assert (err.kind, err.step) == ("force", 1)
    msg = str(err)
    assert msg.startswith("step 1: ")
    assert "at the same position" in msg and "reduce the timestep" in msg
    assert f"tag {tags[0]}" in msg and f"tag {tags[1]}" in msg


def test_coincident_particles_at_the_start_are_refused_by_the_constructor():
    box = dp.Box.cubic(5.0)
    state = dp.lattice_state(box, 4, "sc", temperature=1.0, seed=1)
    state.positions[5] = state.positions[2]
    soft = dp.forces.SoftRepulsion()
    soft.params[("A", "A")] = {"a": 25.0, "r_cut": 1.0}
    with pytest.raises(dp.SimulationError) as info:
        dp.Simulation(state, box, forces=[soft], integrator=dp.dynamics.VelocityVerlet(0.01))
    assert (info.value.kind, info.value.step) == ("force", 0)
    assert "tag 2 and tag 5 are at the same position" in str(info.value)


# one blow-up per integrator family: the bundled examples with a far too large timestep (a
# soft-force Shardlow run stays finite there; it is covered by the coincident pair above)
FAMILIES = [
    ("groot_warren", "velocity_verlet", 1.0),
    ("groot_warren", "groot_warren", 1.0),
    ("langevin_lj", "langevin", 1.0),
    ("dpde_relaxation", "dpde_verlet", 10.0),
    ("sdpd_equilibrium_K1", "sdpd_ser", 1.0),
]


@pytest.mark.parametrize("example, integrator, dt", FAMILIES,
                         ids=[f[1] for f in FAMILIES])
def test_a_blow_up_is_a_simulation_error_with_kind_and_step(example, integrator, dt):
    cfg = load_file(EXAMPLES / f"{example}.toml", [f"dynamics.integrator={integrator}",
                                                   f"dynamics.timestep={dt}"])
    sim = build_simulation(cfg)
    with pytest.raises(dp.SimulationError) as info:
        sim.run(200, check_every=1000)
    err = info.value
    assert err.kind in SIMULATION_ERROR_KINDS and err.kind != "other"
    assert isinstance(err.step, int) and 0 < err.step <= 200
    assert str(err).startswith(f"step {err.step}: ")


def test_the_command_line_reports_a_velocity_verlet_blow_up_without_a_traceback(tmp_path):
    proc = subprocess.run(
        [sys.executable, "-m", "dissipy.cli.main", "run", str(EXAMPLES / "groot_warren.toml"),
         "--set", "dynamics.integrator=velocity_verlet", "--set", "dynamics.timestep=1.0",
         "--set", "run.steps=50", "-o", str(tmp_path / "out"), "--quiet"],
        capture_output=True, text=True, timeout=600, cwd=ROOT, check=False)
    assert proc.returncode == 1, proc.stderr
    assert "run failed at step" in proc.stderr
    assert "what to try:" in proc.stderr
    assert "Traceback" not in proc.stderr
