"""Make sure numba's on-disk cache has a writable home before any kernel is compiled.

Kernels are compiled with ``cache=True``; numba writes the cache next to the source file,
which fails in a read-only install (site-packages owned by another user, a container image).
If ``NUMBA_CACHE_DIR`` is unset and the package folder is not writable, the cache goes to
``$XDG_CACHE_HOME/dissipy/numba`` (or ``~/.cache/dissipy/numba``, or a temporary folder).
"""

import os


def ensure_numba_cache_dir() -> None:
    """Set ``NUMBA_CACHE_DIR`` to a writable folder when the package folder is read-only."""
    if os.environ.get("NUMBA_CACHE_DIR"):
        return
    package_dir = os.path.dirname(os.path.abspath(__file__))
    if os.access(package_dir, os.W_OK):
        return
    import tempfile  # noqa: PLC0415 (lazy: 40 ms of imports that `import dissipy` need not pay)

    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    for candidate in (os.path.join(base, "dissipy", "numba"),
                      os.path.join(tempfile.gettempdir(), "dissipy-numba-cache")):
        try:
            os.makedirs(candidate, exist_ok=True)
        except OSError:
            continue
        if os.access(candidate, os.W_OK):
            os.environ["NUMBA_CACHE_DIR"] = candidate
            return
