"""GPU rows of the benchmark suite (issue 24): every scheme with a GPU step, against the CPU.

    python benchmarks/gpu.py                          # N = 1e5, 1e6, 1e7; every GPU scheme
    python benchmarks/gpu.py --sizes 1e6 --schemes velocity_verlet dpde_shardlow
    python benchmarks/gpu.py --simulator --sizes 81 --steps 1   # check the code, no GPU

What is measured. For each scheme registered in :mod:`dissipy.gpu.integrators` and each
size N, the same system is built twice from the bundled example inputs (DPD: the
Groot–Warren fluid, density 3, a = 25, gamma = 4.5, dt = 0.04; DPDE: examples/
dpde_relaxation.toml, no equilibration; SDPD: examples/sdpd_equilibrium_K1.toml) with the box
scaled to N particles: once with ``run.device = "gpu"``, once on the CPU (up to
``--cpu-max`` particles: the CPU is slow at 1e7). Both make ``--warmup`` steps first
(kernel compilation), then the timed steps:

* GPU, ``device``: the GPU step function called ``--steps`` times on the device, between two
  ``cuda.synchronize()`` (no transfer to the host): the device's speed;
* GPU, ``run``: ``Simulation.run(--steps)``, which adds one upload, the copy back and the
  host's neighbour-list rebuild (what a run pays per output);
* CPU: ``Simulation.run(--steps)`` on all numba threads.

The figure is atom-steps per second (N x steps / seconds). The device's name and the CPU's
banner are printed first; ``--json`` stores the rows. Sizes that do not fit in the device's
free memory (estimated from :data:`BYTES_PER_PARTICLE`) are skipped, with the reason.

Without a usable GPU the script stops at once with the reason (exit status 2), after parsing
its arguments. ``--simulator`` runs numba-cuda's CPU simulator instead (tiny N only: a few
seconds per step at N ~ 100): it exercises the whole measurement path without a GPU
(tests/gpu/test_benchmark_gpu.py), and its figures mean nothing.
"""

import argparse
import json
import os
import pathlib
import sys
import time

HERE = pathlib.Path(__file__).resolve().parent
EXAMPLES = HERE.parent / "examples"
#: rough device memory per particle: the fields, their spare buffers of the reordering, the
#: cell build's scratch and the thermo partials (~70 float64 / int64 values), with margin
BYTES_PER_PARTICLE = 800

#: example input and size overrides of each integrator group (N -> --set lines)
TEMPLATES = {
    "dpd": "groot_warren.toml",
    "dpde": "dpde_relaxation.toml",
    "sdpd": "sdpd_equilibrium_K1.toml",
}


def parse_args(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--sizes", nargs="+", type=float, default=[1e5, 1e6, 1e7],
                   help="numbers of particles (default 1e5 1e6 1e7)")
    p.add_argument("--schemes", nargs="+", default=None,
                   help="integrators (default: every one with a GPU step)")
    p.add_argument("--steps", type=int, default=None,
                   help="timed steps (default: 200 on the GPU, fewer for N >= 1e7)")
    p.add_argument("--warmup", type=int, default=5, help="untimed steps first (compilation)")
    p.add_argument("--cpu-max", type=float, default=1e6,
                   help="largest N also run on the CPU (default 1e6)")
    p.add_argument("--cpu-steps", type=int, default=None,
                   help="timed CPU steps (default: about 10 s worth, at least 5)")
    p.add_argument("--json", help="write the rows to this file")
    p.add_argument("--simulator", action="store_true",
                   help="run in numba-cuda's CPU simulator (checks the code; tiny N only)")
    return p.parse_args(argv)


def overrides(group: str, scheme: str, n: int) -> list:
    """``--set`` lines that make the group's example input a system of about ``n``
    particles run by ``scheme``, with no output but the end."""
    out = [f'dynamics.integrator="{scheme}"', "run.steps=0", "output.thermo.every=0",
           "output.trajectory.every=0", "output.checkpoint.every=0"]
    if group == "sdpd":  # simple cubic lattice of spacing 1: n = L^3
        side = max(3, round(n ** (1.0 / 3.0)))
        return out + [f"system.box={float(side)}"]
    density = 3.0
    side = (n / density) ** (1.0 / 3.0)
    out += [f"system.box={side:.6f}", f"system.fill.density={density}"]
    if group == "dpde":
        out += ["system.fill.equilibrate_steps=0"]
    if group == "dpd" and scheme in ("velocity_verlet", "groot_warren"):
        out += ["dynamics.timestep=0.02"]  # the force-thermostat schemes want a smaller dt
    return out


def build(scheme: str, n: int, device: str):
    """The Simulation of ``scheme`` at about ``n`` particles on ``device``."""
    from dissipy.config import build_simulation, load_file
    from dissipy.dynamics.registry import group_of

    group = group_of(scheme)
    if group not in TEMPLATES:
        raise SystemExit(f"benchmarks/gpu.py: no benchmark input for the {group!r} scheme "
                         f"{scheme!r}")
    cfg = load_file(EXAMPLES / TEMPLATES[group],
                    overrides(group, scheme, n) + [f'run.device="{device}"'])
    return build_simulation(cfg)


def time_device(sim, steps: int, cuda) -> float:
    """Seconds of ``steps`` GPU steps on the device (no transfer)."""
    dev = sim.engine
    dev.upload(sim)
    cuda.synchronize()
    t0 = time.perf_counter()
    for k in range(steps):
        dev.noise_step = dev.step + 1
        dev._step(dev, k == steps - 1)
        dev.step += 1
    cuda.synchronize()
    seconds = time.perf_counter() - t0
    dev.download(sim)
    return seconds


def time_run(sim, steps: int) -> float:
    t0 = time.perf_counter()
    sim.run(steps)
    return time.perf_counter() - t0


def measure(scheme, n, args, cuda, free_bytes):
    """The rows of one (scheme, N): ``device``, ``run`` and (N <= cpu-max) ``cpu``."""
    rows = []
    base = {"scheme": scheme, "n_requested": n}
    if free_bytes is not None and n * BYTES_PER_PARTICLE > free_bytes:
        print(f"  {scheme} N={n:.3g}: skipped (needs ~{n * BYTES_PER_PARTICLE / 2**30:.1f} GiB "
              f"of device memory, {free_bytes / 2**30:.1f} GiB free)", flush=True)
        return [dict(base, kind="skipped", reason="device memory")]
    steps = args.steps or (200 if n < 5e6 else 50)
    sim = build(scheme, n, "gpu")
    n_real = sim.state.n
    sim.run(args.warmup)
    t_dev = time_device(sim, steps, cuda)
    t_run = time_run(sim, steps)
    for kind, t in (("device", t_dev), ("run", t_run)):
        rows.append(dict(base, kind=kind, n=n_real, steps=steps, seconds=t,
                         atom_steps_per_s=n_real * steps / t))
    del sim
    if n <= args.cpu_max:
        cpu = build(scheme, n, "cpu")
        cpu.run(min(args.warmup, 3))
        t1 = time_run(cpu, 2)
        c_steps = args.cpu_steps or max(5, int(10.0 / max(t1 / 2, 1e-6)))
        if args.simulator:
            c_steps = args.cpu_steps or 2
        t = time_run(cpu, c_steps)
        rows.append(dict(base, kind="cpu", n=cpu.state.n, steps=c_steps, seconds=t,
                         atom_steps_per_s=cpu.state.n * c_steps / t))
    for r in rows:
        print(f"  {scheme:18s} N={r['n']:>9d} {r['kind']:6s} {r['steps']:5d} steps "
              f"{r['seconds']:9.3f} s  {r['atom_steps_per_s']:.3g} atom-steps/s", flush=True)
    return rows


def main(argv=None) -> int:
    args = parse_args(argv)
    if args.simulator:
        os.environ["NUMBA_ENABLE_CUDASIM"] = "1"
        import numba

        numba.config.reload_config()  # (numba may be imported already)
    from dissipy.gpu import integrators, runtime

    ok, what = runtime.probe()
    if not ok:
        print(f"benchmarks/gpu.py: no usable GPU: {what}. Run it on a machine with an NVIDIA "
              "GPU and the gpu extra (pip install 'dissipy[gpu]'), or with --simulator to "
              "check the measurement code on the CPU", file=sys.stderr)
        return 2
    cuda = runtime.cuda()
    sys.path.insert(0, str(HERE))
    import machine  # benchmarks/machine.py

    print(f"device: {what}")
    print(machine.banner())
    free = None
    if not runtime.simulating():
        free, total = cuda.current_context().get_memory_info()
        print(f"device memory: {free / 2**30:.1f} GiB free of {total / 2**30:.1f} GiB")
    schemes = args.schemes or list(integrators.names())
    unknown = [s for s in schemes if s not in integrators.names()]
    if unknown:
        print(f"benchmarks/gpu.py: no GPU step for {unknown}; the GPU runs "
              f"{list(integrators.names())}", file=sys.stderr)
        return 2
    rows = []
    for scheme in schemes:
        for n in (int(x) for x in args.sizes):
            rows.extend(measure(scheme, n, args, cuda, free))
    if args.json:
        pathlib.Path(args.json).write_text(json.dumps(
            {"device": what, "machine": machine.describe(), "rows": rows}, indent=1))
        print(f"wrote {args.json}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
