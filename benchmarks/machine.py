"""What machine a benchmark ran on: CPU model, the vector extensions numba can use, cores.

Numba compiles for the host CPU (``llvmlite.binding.get_host_cpu_name()``: ``znver4``,
``skylake-avx512``, ``haswell``, ...) while the LAMMPS wheel is built for a generic x86-64,
so dissipy's lead over LAMMPS depends on the CPU: a table of speeds is meaningful with the
machine it was measured on. Every benchmark prints :func:`banner` first and stores
:func:`describe` with its results.

    python benchmarks/machine.py      # prints the banner
"""

import os
import platform

#: the extensions that matter for the compiled loops, in the order printed
VECTOR_FLAGS = ("sse4_2", "avx", "avx2", "fma", "avx512f", "avx512dq", "avx512vl", "neon",
                "asimd", "sve")


def _cpuinfo() -> tuple[str, set]:
    """``(model name, flags)`` from /proc/cpuinfo (Linux); empty where it is not there."""
    model, flags = "", set()
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                key, _, value = line.partition(":")
                key = key.strip().lower()
                if key in ("model name", "cpu model") and not model:
                    model = value.strip()
                elif key in ("flags", "features") and not flags:
                    flags = set(value.split())
    except OSError:
        pass
    return model, flags


def describe() -> dict:
    """The machine as plain data (for the results' JSON)."""
    model, flags = _cpuinfo()
    try:
        import llvmlite.binding as llvm
        target = llvm.get_host_cpu_name()
    except Exception:  # noqa: BLE001 - llvmlite missing or unusable: not fatal for a report
        target = ""
    try:
        import numba
        numba_version = numba.__version__
    except ImportError:
        numba_version = ""
    return {"cpu_model": model or platform.processor() or platform.machine(),
            "vector_extensions": [f for f in VECTOR_FLAGS if f in flags],
            "llvm_target": target, "cores": os.cpu_count(),
            "python": platform.python_version(), "numba": numba_version}


def banner() -> str:
    """One line: ``machine: <model>, <cores> cores, numba target <cpu> (<extensions>)``."""
    d = describe()
    ext = " ".join(d["vector_extensions"]) or "no vector extensions found"
    return (f"machine: {d['cpu_model']}, {d['cores']} cores, numba target "
            f"{d['llvm_target'] or '?'} ({ext}); Python {d['python']}, numba {d['numba']}")


if __name__ == "__main__":
    print(banner())
