"""Compile every kernel of dissipy.gpu.sdpd.ptx_cases() to PTX for sm_90 (no GPU needed).

Run in a process without the simulator: ``python tests/gpu/sdpd_ptx_check.py``; prints one
line per kernel with its compile time, exits 1 on any failure.
"""
import os
import sys
import time

os.environ.pop("NUMBA_ENABLE_CUDASIM", None)

import numba.cuda.dispatcher as disp  # noqa: E402
from numba import cuda  # noqa: E402


class _Dev:
    compute_capability = (9, 0)


disp.get_current_device = lambda: _Dev()

from dissipy.gpu import sdpd  # noqa: E402

failed = 0
for name, fn, sig in sdpd.ptx_cases():
    t0 = time.perf_counter()
    try:
        ptx, _ = cuda.compile_ptx(fn, sig, cc=(9, 0))
        print(f"{name}: ok, {len(ptx)} chars of PTX, {time.perf_counter() - t0:.1f} s")
    except Exception as exc:  # report every kernel, then fail
        failed += 1
        print(f"{name}: FAILED after {time.perf_counter() - t0:.1f} s: {type(exc).__name__}: "
              f"{str(exc)[:3000]}")
sys.exit(1 if failed else 0)
