"""Lazy access to numba-cuda, GPU detection, and the error when no GPU is usable.

:func:`cuda` imports :mod:`numba.cuda` on first use only, so that ``import dissipy`` and every
CPU run stay free of it (its import costs about half a second and needs the ``gpu`` extra).
:func:`require_gpu` is what a run with ``device = "gpu"`` calls before anything is built or
written: it raises :class:`~dissipy.errors.InputError` naming the key, the value, what was
found and what is valid when numba-cuda is missing, no driver or no GPU is found.

The numba-cuda CPU simulator (``NUMBA_ENABLE_CUDASIM=1`` in the environment *before*
:mod:`numba.cuda` is first imported) counts as a device: the kernels then run as Python on
the CPU (slowly: the tests use it on small systems).
"""

import os
import sys as _sys

from ..errors import InputError

#: the values of the ``device`` option
DEVICES = ("cpu", "gpu")

_state = {"cuda": None}


def simulator_requested() -> bool:
    """Whether ``NUMBA_ENABLE_CUDASIM`` asks for numba-cuda's CPU simulator."""
    return os.environ.get("NUMBA_ENABLE_CUDASIM", "0").strip() not in ("", "0")


def cuda():
    """The :mod:`numba.cuda` module (imported on the first call). Raises ImportError."""
    if _state["cuda"] is None:
        from numba import cuda as _cuda  # lazy: only a GPU run (or a GPU test) loads numba-cuda

        _state["cuda"] = _cuda
    return _state["cuda"]


def simulating() -> bool:
    """Whether numba-cuda runs kernels in its CPU simulator: read from the loaded module
    (its API comes from ``numba.cuda.simulator`` then), which keeps the mode it was imported
    in; before it is loaded, whether ``NUMBA_ENABLE_CUDASIM`` asks for it."""
    if _state["cuda"] is None and "numba.cuda" not in _sys.modules:
        return simulator_requested()
    try:
        cu = cuda()
    except ImportError:
        return False
    return str(getattr(cu.jit, "__module__", "")).startswith("numba.cuda.simulator")


def probe() -> tuple:
    """``(usable, what)``: whether a GPU (or the simulator) can run kernels, and in words
    what was found (the device's name, or why none is usable)."""
    try:
        cu = cuda()
    except ImportError as exc:
        return False, f"numba-cuda is not installed ({exc})"
    if simulating():
        return True, "the numba-cuda CPU simulator (NUMBA_ENABLE_CUDASIM=1)"
    try:
        if not cu.is_available():
            reason = "no CUDA driver or no GPU was found"
            try:
                cu.get_current_device()
            except Exception as exc:  # noqa: BLE001 - the driver's own words, for the message
                text = " ".join(str(exc).split()).rstrip(" :.")
                reason = text or reason
            return False, reason
        dev = cu.get_current_device()
        name = dev.name.decode() if isinstance(dev.name, bytes) else str(dev.name)
        cc = ".".join(str(x) for x in dev.compute_capability)
        return True, f"{name} (compute capability {cc})"
    except Exception as exc:  # noqa: BLE001 - any driver failure means: no usable GPU
        return False, " ".join(str(exc).split()) or type(exc).__name__


def device_name() -> str:
    """The name of the GPU in use (or of the simulator)."""
    return probe()[1]


def check_device(value, key: str = "device") -> str:
    """``value`` if it is one of :data:`DEVICES`, else :class:`InputError` naming ``key``."""
    if value not in DEVICES:
        raise InputError(f"{key} = {value!r}: must be one of {list(DEVICES)} (\"cpu\" is the "
                         "default)", param=key)
    return value


def require_gpu(key: str = "device", value: str = "gpu") -> str:
    """Check that a GPU run can start; return the device's description.

    Raises
    ------
    InputError
        When numba-cuda is not installed, or no driver or GPU is present; the message names
        ``key = value``, what was found and what is valid.
    """
    ok, what = probe()
    if ok:
        return what
    raise InputError(
        f"{key} = {value!r}: no usable GPU: {what}. Valid: a machine with an NVIDIA GPU and "
        "its CUDA driver, and the gpu extra installed (pip install 'dissipy[gpu]'); or "
        f"{key} = \"cpu\" (the default) to run on the CPU", param=key)


def _same(a):
    return a


def _simulator_array(a):
    item = getattr(a, "_item", None)  # FakeWithinKernelCUDAArray -> FakeCUDAArray -> ndarray
    return item._ary if item is not None else a


def array_view():
    """The function kernels wrap an array argument in before passing it to a CPU
    ``@numba.njit`` function (called as a device function).

    On a GPU (and when compiling to PTX) it is the identity, compiled as a device function
    (inlined away). In numba-cuda's simulator a kernel's arrays are Python wrappers that a
    CPU njit function cannot take; there it returns the NumPy array inside. Kernel modules
    call this once, at import (the simulator is chosen before numba.cuda is imported)::

        as_array = runtime.array_view()
        ...
        _wrap_axis(as_array(pos), as_array(image), i, d, lo[d], L[d])   # in a kernel
    """
    if simulating():
        return _simulator_array
    import numba  # lazy: the runtime module itself stays free of numba at import

    return numba.njit(inline="always")(_same)
