"""Make the examples gallery: run every example at the size below, plot it, write the page.

    python docs/gallery/make_gallery.py [--only NAME ...] [--keep DIR] [--page-only]

For each example it runs ``dissipy run EXAMPLE --set ...`` once with a single step (so that
the numba kernels are compiled and cached), then times the real run (warm cache), runs
``dissipy plot`` on the output, shrinks each PNG (at most 900 px wide, a 256-colour palette,
under 150 kB) into ``docs/gallery/<example>_<plot>.png`` and writes ``docs/gallery.md`` with the
command, the size used, the time measured and the pictures. Examples too long for a gallery
run (hours of CPU in all) get their command and the run time measured when they were
written, without pictures. Needs the package installed (``pip install -e .``); about
5 minutes on 2 cores with a warm numba cache, plus the compilation on a cold one.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
HERE = Path(__file__).resolve().parent
PAGE = ROOT / "docs" / "gallery.md"
RESULTS = HERE / "gallery.json"
MAX_BYTES = 150_000
MAX_WIDTH = 900
#: the most telling picture first
PLOT_ORDER = {"spacetime": 0, "profiles": 1, "temperatures": 2, "rdf": 3, "thermo": 4}

#: every file of examples/, in page order: what it shows, how the gallery runs it
EXAMPLES = [
    dict(file="groot_warren.toml", title="The standard DPD fluid (Groot–Warren, Shardlow S1)",
         shows="375 soft-repulsion particles at density 3 with the DPD thermostat (γ = 4.5, "
               "k_B T = 1), Shardlow's S1 splitting at Δt = 0.04: temperatures, pressure and "
               "energies settle within a few time units; g(r) of the soft fluid. The bundled "
               "example of `dissipy run` without an input file.",
         set=[], size="as shipped (200 steps)",
         full="idle: 16 s cold, 3 s warm; shared (load ~5): 68 s cold, 16 s warm "
              "(19.6 s cold, 2.7 s warm at load ~1 for [Getting started](index.md))"),
    dict(file="langevin_lj.toml", title="A Lennard-Jones liquid with Langevin BAOAB",
         shows="256 LJ particles from an fcc lattice at density 0.8, T = 1: the lattice melts "
               "and the BAOAB thermostat holds the temperature; g(r) of the liquid.",
         set=[], size="as shipped (200 steps)", full="idle: 15 s cold, 3 s warm; shared (load ~5.5): 41 s cold, 25 s warm"),
    dict(file="dpde_relaxation.toml", title="Two-temperature relaxation in DPDE",
         shows="The standard fluid of DPDE particles (C_v = 10) started at T_kin = 1 and "
               "T_int = 2: the pair moves exchange energy until both settle near 1.9 (T_kin a "
               "few per cent above T_int at Δt = 0.04), the total energy conserved to a few "
               "parts in 1000 (`temperatures.png`, `E_drift`).",
         set=[], size="as shipped (500 steps)", full="idle: 27 s cold, 2.3 s warm; shared (load ~6): 118 s cold, 10 s warm"),
    dict(file="shock_dpde.toml", title="A piston-driven shock in reduced DPDE",
         shows="A piston at u_p = 2 drives a shock into the soft DPDE fluid; the space–time "
               "diagram of the density shows the front at U_s ≈ 6, the profiles the jump of "
               "T_xx before T_yy, T_zz and T_int catching up with T_kin behind the front.",
         set=[], size="as shipped (800 steps)", full="idle: 47 s cold, 6.5 s warm; shared (load ~4): 91 s cold, 38 s warm"),
    dict(file="nitromethane_detonation.toml", title="Detonation of liquid nitromethane "
                                                    "(reactive DPDE, real units)",
         shows="981 mesoparticles (one per molecule, Exp-6, Bose–Einstein internal law, "
               "Arrhenius kinetics) hit by a 2 km/s piston: the reaction starts behind the "
               "shock and rides on it; the progress variable λ goes from 0 to 1 within "
               "~20 Å of the front.",
         set=["run.steps=1600"], size="1 600 of the 3 200 steps (1.6 ps; the front has run "
                                      "about half the box)",
         full="shared (load ~3-4): 182 s cold, 43 s warm"),
    dict(file="sdpd_equilibrium_K1.toml", title="An SDPD liquid at rest, particles of mass 1",
         shows="A Tait liquid (density 1, sound speed 10, c_v = 100) started on a lattice "
               "thermalises; T_kin and T_int stay at 0.05 and the energy drift below 1e-4.",
         set=["run.steps=500"], size="500 of the 2 000 steps (25 time units)",
         full="idle: 65 s cold, 20 s warm; shared (load ~5-6): 212 s cold, 157 s warm"),
    dict(file="sdpd_equilibrium_K8.toml", title="The same SDPD liquid, particles of mass 8",
         shows="The fluid of the previous example with particles eight times larger: the "
               "same temperatures, with fluctuations 2–3 times larger (fewer particles).",
         set=["run.steps=500"], size="500 of the 2 000 steps (25 time units)",
         full="idle: 47 s cold, 6 s warm; shared (load ~5): 146 s cold, 48 s warm"),
    dict(file="sdpd_poiseuille.toml", title="Poiseuille flow of an SDPD fluid between walls",
         shows="A body force drives the Tait fluid through a channel bounded by frozen wall "
               "particles; the velocity profile grows to the parabola "
               "u_max = g ρ W² / (8 η) ≈ 0.18 and the viscous heat raises T_int.",
         set=[], size="as shipped (1 000 steps, ~14 viscous times)", full="idle: 45 s cold, 6 s warm; shared (load ~5): 118 s cold, 47 s warm"),
    dict(file="sdpd_measurements.py", title="SDPD measurements: sound speed, viscosity, "
                                            "size consistency",
         shows="A Python script (not an input file): the sound speed of a standing wave "
               "against the equation of state, the shear viscosity from a periodic "
               "Poiseuille flow against the input η, and the temperatures and pressure of the "
               "same liquid at two particle sizes; it writes `measurements.json` and "
               "`sdpd_measurements.png` and prints a table.",
         script=True, size="`--quick` (shorter runs, larger error bars)",
         full="2–4 minutes on 2 cores (from the script's docstring)"),
    dict(file="parametrize_small.toml", title="Parametrizing DPDE from a molecular model",
         shows="`dissipy parametrize`: from a fine-grained liquid of bent triatomic LJ "
               "molecules to a DPDE input file (mass, state law from the normal modes, pair "
               "potential by force matching, σ and κ from relaxation times), with "
               "`report.md` and its figures. See [Parametrizing DPDE](parametrize.md).",
         command="dissipy parametrize examples/parametrize_small.toml\n"
                 "dissipy run out/parametrize_small/dpde_input.toml",
         skip="a few minutes on 2 cores for the whole chain; not run for the gallery",
         full="a few minutes on 2 cores"),
    dict(file="shock_reduced.toml", title="Molecules vs their DPDE model vs DPD under a shock",
         shows="`dissipy shock-compare`: the same piston shock in the molecular liquid, in the "
               "DPDE model parametrized from it, in isothermal DPD and in the bare potential, "
               "compared side by side (`comparison.md`, `compare_profiles.png`). See "
               "[Shock and detonation](shock.md#dpd-vs-dpde-vs-the-finer-model).",
         command="dissipy shock-compare examples/shock_reduced.toml",
         skip="about 25 minutes on 2 cores (the parametrization chain, once) plus 1–3 minutes "
              "for the shocks; not run for the gallery",
         full="~25 min once, then 1–3 min"),
]


def _children_cpu() -> float:
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def run(cmd, log):
    """Run ``cmd`` (a list), append its output to ``log``; ``(wall, CPU)`` seconds."""
    start, cpu = time.perf_counter(), _children_cpu()
    proc = subprocess.run(cmd, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                          text=True)
    elapsed, cpu = time.perf_counter() - start, _children_cpu() - cpu
    log.write(f"$ {' '.join(cmd)}\n{proc.stdout}\n[{elapsed:.1f} s wall, {cpu:.1f} s CPU, "
              f"exit {proc.returncode}]\n")
    log.flush()
    if proc.returncode != 0:
        sys.exit(f"failed: {' '.join(cmd)}\n{proc.stdout[-3000:]}")
    return elapsed, cpu


def shrink(src: Path, dst: Path) -> None:
    """Copy a PNG as at most MAX_WIDTH px wide, 256-colour palette, under MAX_BYTES."""
    from PIL import Image

    image = Image.open(src).convert("RGB")
    width = min(MAX_WIDTH, image.width)
    while True:
        height = round(image.height * width / image.width)
        small = image.resize((width, height), Image.LANCZOS) if width != image.width else image
        small.quantize(colors=256, method=Image.Quantize.MEDIANCUT).save(dst, optimize=True)
        if dst.stat().st_size <= MAX_BYTES or width < 300:
            return
        width = int(width * 0.85)


def make(example, work: Path, log) -> dict:
    name = Path(example["file"]).stem
    result = {"file": example["file"], "pngs": []}
    if example.get("skip"):
        return result
    out = work / name
    if example.get("script"):
        cmd = [sys.executable, f"examples/{example['file']}", "--out", str(out), "--quick"]
        result["seconds"], result["cpu_seconds"] = run(cmd, log)
        pngs = sorted(out.glob("*.png"))
    else:
        base = ["dissipy", "run", f"examples/{example['file']}", "--output", str(out),
                "--overwrite", "--quiet"]
        sets = [a for s in example["set"] for a in ("--set", s)]
        run(base + ["--set", "run.steps=1"], log)          # compile and cache the kernels
        result["seconds"], result["cpu_seconds"] = run(base + sets, log)
        run(["dissipy", "plot", str(out)], log)
        pngs = sorted(out.glob("*.png"), key=lambda p: (PLOT_ORDER.get(p.stem, 9), p.name))
    for png in pngs:
        dst = HERE / f"{name}_{png.name}"
        shrink(png, dst)
        result["pngs"].append(dst.name)
    return result


def command_of(example) -> str:
    if example.get("command"):
        return example["command"]
    if example.get("script"):
        return f"python examples/{example['file']}"
    stem = Path(example["file"]).stem
    return f"dissipy run examples/{example['file']}\ndissipy plot out/{stem}"


def gallery_command(example) -> str:
    if example.get("script"):
        return f"python examples/{example['file']} --out <dir> --quick"
    sets = "".join(f" --set {s}" for s in example.get("set", []))
    return f"dissipy run examples/{example['file']} --output <dir>{sets}; dissipy plot <dir>"


def _timing(res) -> str:
    if "seconds" not in res:
        return "not run"
    cpu = f" ({res['cpu_seconds']:.1f} s CPU)" if "cpu_seconds" in res else ""
    return f"{res['seconds']:.1f} s{cpu}"


def write_page(results: dict, machine: str) -> None:
    lines = [
        "# Examples gallery", "",
        "Every file in `examples/`: what it shows, the command that runs it, how long it takes "
        "and its plots. The pictures were made by `python docs/gallery/make_gallery.py`, which "
        "runs each example at the size given in its entry (the longest are shortened with "
        "`--set run.steps=...`; the system and the physics are those of the file), with the "
        "numba kernels already compiled, then `dissipy plot` on the output.", "",
        "Times. *Full run*: the example as shipped, as stated in its file: on an idle 2-core "
        "virtual machine (*idle*) and on 2 cores shared with other jobs at the load average "
        "given (*shared*); *cold* with an empty numba cache (`NUMBA_CACHE_DIR=$(mktemp -d)`, "
        "compilation included), *warm* with the kernels cached. *Gallery run*: the wall time "
        f"of the script's run and the CPU time it used, warm, measured on {machine}.", "",
        "| Example | Shows | Full run | Gallery run |", "| --- | --- | --- | --- |",
    ]
    for example in EXAMPLES:
        stem = Path(example["file"]).stem
        res = results.get(example["file"], {})
        short = "".join(f", `{o}`" for o in example.get("set", []))
        if example.get("script"):
            short = ", `--quick`"
        lines.append(f"| [`{example['file']}`](#{_slug(stem)}) | {example['title']} | "
                     f"{example['full']} | {_timing(res)}{short if 'seconds' in res else ''} |")
    lines.append("")
    for example in EXAMPLES:
        stem = Path(example["file"]).stem
        res = results.get(example["file"], {})
        lines += [f"## `{example['file']}` {{#{_slug(stem)}}}", "",
                  f"**{example['title']}.** {example['shows']}", "",
                  "```bash", command_of(example), "```", "",
                  f"* Full run: {example['full']}."]
        if example.get("skip"):
            lines += [f"* Gallery: {example['skip']}.", ""]
        else:
            lines += [f"* Gallery run: {example['size']}, {_timing(res)}, warm cache: "
                      f"`{gallery_command(example)}`.", ""]
        for png in res.get("pngs", []):
            plot = png[len(stem) + 1:]
            lines += [f"`{plot}`", "", f"![{example['file']}: {plot}](gallery/{png})", ""]
    PAGE.write_text("\n".join(lines).rstrip() + "\n", encoding="utf-8")


def _slug(stem: str) -> str:
    return stem.lower().replace("_", "-")


def cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--only", nargs="*", help="example files to (re)run; the others keep the "
                    "results recorded in gallery.json")
    ap.add_argument("--keep", help="keep the run folders here (default: a temporary folder)")
    ap.add_argument("--page-only", action="store_true",
                    help="rewrite docs/gallery.md from gallery.json, running nothing")
    args = ap.parse_args(argv)
    if args.page_only:
        results = json.loads(RESULTS.read_text())
        write_page(results, results.pop("_machine"))
        return
    names = {e["file"] for e in EXAMPLES}
    on_disk = {p.name for p in (ROOT / "examples").iterdir() if p.is_file()}
    if on_disk != names:
        sys.exit(f"examples/ and the gallery differ: missing {sorted(on_disk - names)}, "
                 f"gone {sorted(names - on_disk)}")
    results = json.loads(RESULTS.read_text()) if RESULTS.exists() and args.only else {}
    work = Path(args.keep) if args.keep else Path(tempfile.mkdtemp(prefix="dissipy-gallery-"))
    work.mkdir(parents=True, exist_ok=True)
    load_start = os.getloadavg()[0]
    with open(work / "gallery.log", "w") as log:
        for example in EXAMPLES:
            if args.only and example["file"] not in args.only:
                continue
            print(f"{example['file']} ...", flush=True)
            for old in HERE.glob(f"{Path(example['file']).stem}_*.png"):
                old.unlink()
            results[example["file"]] = make(example, work, log)
    load_end = os.getloadavg()[0]
    results["_machine"] = (f"{os.cpu_count()} CPU cores ({cpu_model()}) shared with other "
                           f"jobs (load average {load_start:.1f} at the start of the script, "
                           f"{load_end:.1f} at its end: on idle cores expect shorter times)")
    RESULTS.write_text(json.dumps(results, indent=1) + "\n")
    write_page(results, results.pop("_machine"))
    if not args.keep:
        shutil.rmtree(work, ignore_errors=True)
    print(f"wrote {PAGE.relative_to(ROOT)} and {len(list(HERE.glob('*.png')))} pictures")


if __name__ == "__main__":
    main()
