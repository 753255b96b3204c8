"""Run under ``mpiexec -n P`` by test_mpi_molecules.py: a bond that reaches farther than the
ghost blocks of a distributed run. 3072 beads at random in an 8 x 8 x 16 box (10 pencils of
cells 1.6 wide along z), soft repulsion and a DPD thermostat; one harmonic bond joins tag 0
at z = 7.2 (pencil 4) to tag 1 at z = 11.5 (pencil 7), 4.3 apart: on one process it is
evaluated as any bond; on 2 processes (cut along z: pencils 0-4 and 5-9; for bonds one ghost
pencil beyond the pair loops' ring) the rank that owns tag 0 holds pencils 9 to 5 only.
Rank 0 prints ``OK <E_pot>`` or ``ERROR <message>``.
"""

import numpy as np

import dissipy as dp
from dissipy.errors import SimulationError
from dissipy.molecules.topology import Topology
from dissipy.parallel import Domain, world

comm = world()
rng = np.random.default_rng(3)
n = 3072
pos = rng.uniform(0.0, 1.0, (n, 3)) * [8.0, 8.0, 16.0]
pos[0] = [4.0, 4.0, 7.2]
pos[1] = [4.0, 4.0, 11.5]
molecule = np.arange(n)
molecule[1] = 0
state = dp.State(pos, np.zeros((n, 3)), np.ones(n), np.zeros(n, np.int64), ["A"],
                 molecule=molecule)
topology = Topology(bonds=[[0, 1]], bond_types=["b"], bond_params={"b": {"k": 1.0, "r0": 4.3}},
                    exclusions="none")
soft = dp.forces.SoftRepulsion()
soft.params[("A", "A")] = dict(a=25.0, r_cut=1.0)
dpd = dp.forces.DPDThermostat(kT=1.0)
dpd.params[("A", "A")] = dict(gamma=4.5, r_cut=1.0)
try:
    sim = dp.Simulation(state, dp.Box([8.0, 8.0, 16.0]), forces=[soft],
                        integrator=dp.dynamics.Shardlow(timestep=0.04, thermostat=dpd),
                        seed=1, topology=topology,
                        domain=Domain(comm) if comm.size > 1 else None)
    sim.run(2)
    th = sim.thermo()
    if comm.rank == 0:
        print(f"OK {th['E_pot']!r}")
except SimulationError as exc:
    if comm.rank == 0:
        print(f"ERROR {exc}")
