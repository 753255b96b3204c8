"""Cost of the DPDE state laws: ideal, Bose-Einstein exact, Bose-Einstein tabulated.

What is run (one invocation, interleaved repeats, the best repeat of each case kept)
-----------------------------------------------------------------------------------
A. The standard DPDE fluid of ``run.py`` (density 3, soft a = 25, sigma = 3, kappa = 1,
   r_c = 1, dt = 0.04, skin 0.4, kT = 1, ``--n`` particles, internal temperature 1), with
   the Metropolized and the Shardlow-like sweep and three internal laws of one particle:

   * ``ideal``: ``IdealLaw(10)`` (C_v = 10 k_B), the law LAMMPS's ``fix eos/cv`` has;
   * ``be_exact``: ``BoseEinsteinLaw`` of 12 modes ``E_k = 0.25, 0.5, ..., 3`` and 8
     rotations (eps ~ 9.3, C_v ~ 14.5 k_B at T = 1), solved by Newton's method at every call;
   * ``be_table``: the same law as ``GriddedLaw(law, 1e-10)`` (what an input file gets by
     default).

   Beside them, LAMMPS (``lammps_peer.run_lammps("dpde")``: ``pair dpd/fdt/energy``, ``fix
   shardlow``, ``fix eos/cv``) on the same fluid, one rank: the peer has the ideal law only
   (its ``fix eos/table`` tabulates T(u) as well, not timed here).

B. ``examples/nitromethane_detonation.toml`` (981 particles, real units, Metropolized DPDE,
   Arrhenius reaction with a reactant/product Exp-6 blend, piston), equilibration shortened to
   ``--nm-equil`` steps, then ``--nm-steps`` timed: the law as shipped (Bose-Einstein, tabulated
   by default), ``evaluation = "exact"``, an ideal law with C_v = 15 k_B (about the
   Bose-Einstein C_v behind the front), and that ideal law without the reaction (the plain
   DPDE fluid of the same particles).

C. ``--cold``: the same nitromethane input built and stepped once in a fresh process with an
   empty ``NUMBA_CACHE_DIR``, exact and tabulated: the compile time every user pays once.

Speeds are particle-steps per second (N x steps / seconds of ``sim.run``), one numba thread.

Examples
--------
    python benchmarks/state_laws.py                 # A at N = 3000, B; 2 repeats
    python benchmarks/state_laws.py --cold          # and the cold compile (~5 min)
"""

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
NM = ROOT / "examples" / "nitromethane_detonation.toml"
BE_MODES = [0.25 * k for k in range(1, 13)]
BE_ROTATIONS = 8.0


def _dissipy():
    import importlib.util
    if importlib.util.find_spec("dissipy") is None:
        sys.path.insert(0, str(ROOT / "src"))
    import dissipy as dp
    import dissipy.statelaws  # noqa: F401
    return dp


def fluid(dp, scheme, law_name, n, seed=12345):
    """The DPDE fluid of ``dissipy_case.build_dpde_simulation`` with the law ``law_name``."""
    sys.path.insert(0, str(HERE))
    import dissipy_case
    sim = dissipy_case.build_dpde_simulation(dp, scheme, n, 0.04, 0.4, seed)
    if law_name == "ideal":
        return sim
    exact = dp.statelaws.BoseEinsteinLaw(BE_MODES, rotational_dof=BE_ROTATIONS)
    law = exact if law_name == "be_exact" else dp.statelaws.GriddedLaw(exact, 1e-10)
    laws = dp.statelaws.StateLaws({"A": law})
    s = sim.state
    dp.set_internal_temperature(s, laws, 1.0, seed=seed)
    integ = type(sim.integrator)(timestep=0.04, thermostat=sim.integrator.thermostat,
                                 laws=laws)
    return dp.Simulation(s, sim.box, forces=sim.forces, integrator=integ, seed=seed,
                         skin=0.4)


def nitromethane(variant, equil):
    from dissipy.config.build import build_simulation
    from dissipy.config.loader import load_file
    over = [f"system.fill.equilibrate_steps={equil}"]
    if variant == "exact":
        over.append("system.state_law.NM.evaluation=exact")
    elif variant.startswith("ideal"):
        over.append("system.state_law.NM={law = 'ideal', heat_capacity = 15.0}")
    sim = build_simulation(load_file(str(NM), over))
    if variant == "ideal_no_reaction":
        from dissipy.reaction import Reaction, ReactivePotential
        from dissipy import Simulation
        keep = [m for m in sim.modifiers if not isinstance(m, (Reaction, ReactivePotential))]
        # the reactant Exp-6 alone as the pair force (the blend at lambda = 0)
        react = next(m for m in sim.modifiers if isinstance(m, ReactivePotential))
        sim = Simulation(sim.state, sim.box, forces=list(sim.forces) + [react.reactant],
                         integrator=sim.integrator, seed=sim.seed, skin=sim.skin,
                         modifiers=keep)
    return sim


def timed(sim, steps, warmup=5):
    sim.run(warmup)
    t0 = time.perf_counter()
    sim.run(steps)
    return sim.state.n * steps / (time.perf_counter() - t0)


def cold(variant, equil):
    """Seconds from a fresh process to the end of its first steps, empty numba cache."""
    code = (f"import sys, time; t = time.perf_counter(); sys.path.insert(0, {str(HERE)!r}); "
            f"import state_laws as b; b._dissipy(); sim = b.nitromethane({variant!r}, {equil}); "
            "sim.run(2); print('COLD', time.perf_counter() - t)")
    with tempfile.TemporaryDirectory() as cache:
        env = dict(os.environ, NUMBA_CACHE_DIR=cache, NUMBA_NUM_THREADS="1")
        out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                             env=env, timeout=1800)
    lines = [x for x in out.stdout.splitlines() if x.startswith("COLD")]
    return float(lines[-1].split()[1]) if lines else None


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=3000)
    ap.add_argument("--steps", type=int, default=100, help="timed steps, fluid")
    ap.add_argument("--nm-steps", type=int, default=100)
    ap.add_argument("--nm-equil", type=int, default=200)
    ap.add_argument("--repeats", type=int, default=2)
    ap.add_argument("--cold", action="store_true")
    ap.add_argument("--no-lammps", action="store_true")
    ap.add_argument("--json", default=str(HERE / "results" / "state_laws.json"))
    args = ap.parse_args(argv)
    os.environ.setdefault("NUMBA_NUM_THREADS", "1")
    dp = _dissipy()
    sys.path.insert(0, str(HERE))
    import machine
    print(machine.banner(), flush=True)
    rates = {}

    def keep(key, rate):
        rates[key] = max(rates.get(key, 0.0), rate)
        print(f"  {key}: {rate:.3g} particle-steps/s", flush=True)

    for rep in range(args.repeats):
        print(f"repeat {rep + 1}/{args.repeats}", flush=True)
        for scheme in ("dpde_metropolis", "dpde_shardlow"):
            for law in ("ideal", "be_exact", "be_table"):
                steps = args.steps if law != "be_exact" else max(10, args.steps // 5)
                keep(f"fluid {scheme} {law}", timed(fluid(dp, scheme, law, args.n), steps))
        if not args.no_lammps:
            sys.path.insert(0, str(HERE))
            import lammps_peer
            try:
                rec = lammps_peer.run_lammps("dpde", args.n, args.steps)
                keep("fluid lammps dpde/fdt/energy + eos/cv", rec["atom_steps_per_s"])
            except Exception as exc:  # noqa: BLE001 - reported, the rest still runs
                print(f"  LAMMPS failed: {str(exc)[-300:]}")
        for variant in ("table", "exact", "ideal", "ideal_no_reaction"):
            steps = args.nm_steps if variant != "exact" else max(10, args.nm_steps // 5)
            keep(f"nitromethane {variant}", timed(nitromethane(variant, args.nm_equil), steps))
    if args.cold:
        for variant in ("exact", "table"):
            seconds = cold(variant, args.nm_equil)
            rates[f"cold start nitromethane {variant} [s]"] = seconds
            print(f"  cold start, nitromethane {variant}: {seconds} s", flush=True)
    print("\n| case | particle-steps/s |\n| --- | --- |")
    for k, r in rates.items():
        print(f"| {k} | {r:.3g} |" if r is not None else f"| {k} | failed |")
    Path(args.json).parent.mkdir(parents=True, exist_ok=True)
    Path(args.json).write_text(json.dumps({"machine": machine.describe(),
                                           "args": vars(args), "rates": rates}, indent=1))


if __name__ == "__main__":
    main()
