"""Compile every ``ptx_cases()`` of every ``dissipy.gpu.*`` module to PTX for sm_90.

Run as a script in a process *without* numba-cuda's simulator (tests/gpu/test_ptx.py starts
it): ``python tests/gpu/ptx_compile.py [--cc 9.0]``. No GPU or driver is needed: numba-cuda
is told the compute capability instead of asking the driver (its ``get_current_device`` is
replaced by a stand-in with ``compute_capability``), and NVVM comes from the ``gpu`` extra's
wheels. This type-checks and compiles the kernels as the GPU would (the simulator runs them
as plain Python and catches no typing error).

Prints one JSON object: ``{"cases": [{"module", "name", "ok", "seconds", "error", "ptx_lines"}],
"modules": [...], "seconds": total}``; exit status 0 when every case compiled, 1 otherwise.
"""

import argparse
import importlib
import json
import os
import pkgutil
import sys
import time
import traceback


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--cc", default="9.0", help="compute capability (default 9.0: H100)")
    p.add_argument("--only", default="", help="comma-separated module names (default: all)")
    args = p.parse_args(argv)
    if os.environ.get("NUMBA_ENABLE_CUDASIM", "0") not in ("", "0"):
        print("ptx_compile: NUMBA_ENABLE_CUDASIM is set; run without the simulator",
              file=sys.stderr)
        return 2
    cc = tuple(int(x) for x in args.cc.split("."))
    from numba import cuda
    import numba.cuda.dispatcher as disp

    class _Device:  # what device-function compilation asks the (absent) driver
        compute_capability = cc

    disp.get_current_device = lambda: _Device()
    import dissipy.gpu as pkg

    only = {x for x in args.only.split(",") if x}
    out = {"cases": [], "modules": [], "cc": list(cc)}
    t_all = time.perf_counter()
    for info in sorted(pkgutil.iter_modules(pkg.__path__), key=lambda m: m.name):
        if only and info.name not in only:
            continue
        try:
            mod = importlib.import_module(f"dissipy.gpu.{info.name}")
        except Exception as exc:  # noqa: BLE001 - reported as a failed case
            out["cases"].append({"module": info.name, "name": "(import)", "ok": False,
                                 "seconds": 0.0, "error": f"{type(exc).__name__}: {exc}"})
            continue
        cases = getattr(mod, "ptx_cases", None)
        if cases is None:
            continue
        out["modules"].append(info.name)
        for name, fn, types in cases():
            t0 = time.perf_counter()
            try:
                ptx, _ = cuda.compile_ptx(fn, types, cc=cc)
                row = {"ok": True, "error": "", "ptx_lines": ptx.count("\n")}
            except Exception as exc:  # noqa: BLE001 - reported as a failed case
                tb = traceback.format_exc().splitlines()
                row = {"ok": False, "error": f"{type(exc).__name__}: {exc}"[:4000]
                       + "\n" + "\n".join(tb[-6:]), "ptx_lines": 0}
            row.update(module=info.name, name=name,
                       seconds=round(time.perf_counter() - t0, 3))
            out["cases"].append(row)
    out["seconds"] = round(time.perf_counter() - t_all, 3)
    print(json.dumps(out))
    return 0 if all(c["ok"] for c in out["cases"]) else 1


if __name__ == "__main__":
    sys.exit(main())
