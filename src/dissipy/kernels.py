"""Specialised kernels: compiled on first use, one cache entry each.

A pair loop specialised on compile-time constants (the scheme, the one pair style, whether
the thermostat acts) is fastest, but compiling every specialisation of a loop into one
function made numba compile them all whenever any was used (about 20 s each on 2 cores).
Instead each specialisation is its own kernel, built by a factory decorated with
:func:`functools.cache` and compiled the first time a run calls it, so a run compiles only
the loops it uses.

The factory's constants are closure variables of the kernel's Python function; numba folds
them (dead-branch pruning runs before the inlining of the loops), and they are part of the
cache key. Each specialisation also gets a cache *file* of its own (its constants are added
to the function's qualified name, from which numba names the file): numba's index of a file
is read, extended and rewritten without a lock, so two processes that compile two entries of
one file at once (``dissipy warmup`` workers, a ``hugoniot`` series, parallel tests) can each
store their machine code under the same data-file name, and a later run would then load one
specialisation's code for the other. The loops a
kernel calls must be module globals: a closure cell holding a jitted function would change
the cache key in every process. The serial and the threaded (``parallel=True``) kernel of
one specialisation share their source, so the factory must also close over ``threaded``
(it reads it in the body), or both would get the same cache key.

A function a factory compiles as a call of its own (not inlined) must also be named after
the factory's constants (:func:`named_after`): numba names its machine code after the
qualified name and a per-process counter, so two specialisations compiled by two processes
can get the same symbol; a third process that loads both from the cache then links the
second kernel to the first one's function (an LJ run computing soft forces;
``tests/forces/test_kernel_cache_names.py``).
"""

import numba as nb

#: every kernel built in this process (for ``dissipy warmup``'s report)
BUILT = []


def named_after(**constants):
    """Decorator: add ``constants`` to a factory closure's qualified name (module docstring),
    before it is given to ``numba.njit``: ``@nb.njit(...)`` above ``@named_after(style=STYLE)``.
    """
    suffix = "__" + "_".join(f"{k}{v}" for k, v in constants.items())

    def rename(py_func):
        py_func.__qualname__ += suffix.replace("-", "m")
        return py_func

    return rename


def specialised(py_func, threaded: bool, error_model: str = "numpy"):
    """Compile ``py_func`` (a closure of its factory's constants) as a cached kernel.

    Parameters
    ----------
    py_func : function
        The kernel body; it must read a closure constant that equals ``threaded``.
    threaded : bool
        ``parallel=True`` (its ``prange`` loops run on numba threads).
    error_model : str
        numba's error model; ``"numpy"`` (division by zero gives inf/NaN, no exception: a
        kernel never raises, the caller turns non-finite results into a clear error).
    """
    names = py_func.__code__.co_freevars
    values = [c.cell_contents for c in (py_func.__closure__ or ())]
    if threaded not in [v for n, v in zip(names, values) if n == "THREADED"]:
        raise TypeError(f"{py_func.__qualname__}: must read a closure constant THREADED "
                        f"= {threaded} (see dissipy.kernels)")
    consts = "_".join(f"{n.lower()}{v}" for n, v in zip(names, values))
    py_func.__qualname__ = f"{py_func.__qualname__}__{consts}"  # its own cache file
    kernel = nb.njit(cache=True, parallel=threaded, error_model=error_model)(py_func)
    BUILT.append(kernel)
    return kernel
