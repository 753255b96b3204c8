"""The cost of the adaptive-resolution DPDE/SDPD step and of its two pair loops (issue 23).

Times :meth:`dissipy.coupling.CoupledVerlet.step` (the coupled sweep with DPDE ``sigma = 3``
and SDPD ``eta = 1``, ``dt = 0.005``) on the system of ``examples/coupled_equilibrium.toml``
(16 x 4 x 4, number density 3: 768 particles; DPDE slab of width 4, buffers of width 2,
Lucy ``h = 1.6``): ``--reps`` runs of ``--steps`` steps after 20 steps of warm-up, and the
minimum over ``--calls`` calls of each pair loop alone (the force loop and the increments of
a drift, :mod:`dissipy.coupling.loops`), which are what a change of the pair evaluation
touches. It prints the total energy and ``sum F^2`` (their bits must not change). Run it
under two trees (``PYTHONPATH`` at each ``src``, each with its own ``NUMBA_CACHE_DIR``) to
compare them; on a loaded machine alternate the two a few times. LAMMPS has no coupled
DPDE/SDPD, so there is no peer run here.

    NUMBA_NUM_THREADS=1 python benchmarks/coupled_step.py [label]
"""

import argparse
import time

import numpy as np


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("label", nargs="?", default="")
    p.add_argument("--steps", type=int, default=100)
    p.add_argument("--reps", type=int, default=5)
    p.add_argument("--calls", type=int, default=300)
    args = p.parse_args(argv)
    from dissipy.coupling import CoupledVerlet, ResolutionWeight, mean_field_fluid

    s, box, model = mean_field_fluid((16.0, 4.0, 4.0), ResolutionWeight(8.0, 4.0, 2.0),
                                     number_density=3.0, kT=1.0, a=25.0, r_cut=1.0,
                                     heat_capacity=50.0, h=1.6, seed=1)
    integ = CoupledVerlet(model, 0.005, seed=3, dpde_sigma=3.0, sdpd_viscosity={"eta": 1.0})
    integ.attach(s, box, temperature=1.0)
    integ.step(20)
    per_step = []
    for _ in range(args.reps):
        t0 = time.perf_counter()
        integ.step(args.steps)
        per_step.append((time.perf_counter() - t0) / args.steps)
    n = s.n
    A, B, touched = np.zeros(n), np.zeros(n), np.zeros(n, np.int8)
    q0, w0 = s.positions.copy(), np.array(integ.w)
    tf, ti = [], []
    for _ in range(args.calls):
        t0 = time.perf_counter()
        integ._forces()
        tf.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        integ._increments(q0, w0, A, B, touched)
        ti.append(time.perf_counter() - t0)
    print(f"{args.label}: step min {min(per_step) * 1e3:.2f} ms, median "
          f"{np.median(per_step) * 1e3:.2f} ms ({args.reps} x {args.steps} steps, {n} "
          f"particles); force loop min {min(tf) * 1e3:.3f} ms, increments loop min "
          f"{min(ti) * 1e3:.3f} ms ({args.calls} calls); E = {integ.energies()['total']!r}, "
          f"sum F^2 = {float(np.sum(s.forces ** 2))!r}")


if __name__ == "__main__":
    main()
