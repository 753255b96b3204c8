"""Say when numba compiles kernels, for how long, and that it happens once per installation.

A run compiles the kernels it uses the first time they are needed (numba, ``cache=True``);
later runs load them from the on-disk cache in well under a second. Without a word, the
first run looks frozen, so :class:`CompileNotice` listens to numba's compile events
(``numba.core.event``, "numba:compile") and, at the first compilation, prints one line
saying what is compiled and where it is cached, then the elapsed time every
``tick`` seconds while compilation lasts, and a closing line with the total. The progress
reporters (:mod:`.progress`) read :attr:`CompileNotice.seconds` to start their rate and
time-left estimates after compilation.
"""

import sys
import threading
import time

from numba.core import config as numba_config
from numba.core import event


def cache_location() -> str:
    """Where numba keeps the compiled kernels of this installation."""
    return numba_config.CACHE_DIR or "next to the package sources (__pycache__)"


class CompileNotice(event.Listener):
    """Report numba compilations on ``stream`` (see the module docstring).

    Parameters
    ----------
    stream : file, optional
        Where to write (default ``sys.stderr``).
    tick : float
        Seconds between the elapsed-time lines while compiling.
    """

    def __init__(self, stream=None, tick: float = 10.0):
        self.stream = stream or sys.stderr
        self.tick = float(tick)
        self.depth = 0
        self.compiled = []  # (kernel name, seconds) of each outermost compilation
        self._name = ""
        self.seconds = 0.0  # total compile time so far (outermost compilations)
        self._t_start = None
        self._announced = False
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._thread = None

    # numba's listener interface (called in the compiling thread)
    def on_start(self, ev):
        """A compilation starts (nested ones count once, in their outermost)."""
        with self._lock:
            self.depth += 1
            if self.depth > 1:
                return
            self._t_start = time.perf_counter()
            func = getattr(ev.data.get("dispatcher"), "py_func", None)
            self._name = _short(getattr(func, "__qualname__", ""))
            if not self._announced:
                self._announced = True
                self._write("dissipy: compiling the numba kernels this run uses: once per "
                            "installation; later runs load them from the cache "
                            f"({cache_location()}) in under a second")

    def on_end(self, ev):
        """A compilation ends."""
        with self._lock:
            self.depth -= 1
            if self.depth == 0 and self._t_start is not None:
                dt = time.perf_counter() - self._t_start
                self.seconds += dt
                self.compiled.append((self._name, dt))
                self._t_start = None

    # ------------------------------------------------------------------------ life cycle
    def __enter__(self):
        event.register("numba:compile", self)
        self._thread = threading.Thread(target=self._ticker, name="dissipy-compile-notice",
                                        daemon=True)
        self._thread.start()
        return self

    def __exit__(self, *exc):
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=1.0)
        event.unregister("numba:compile", self)
        return False

    def summary(self) -> str:
        """One line on what was compiled (empty when nothing was)."""
        if not self.compiled:
            return ""
        each = ", ".join(f"{name} {dt:.1f} s" for name, dt in
                         sorted(self.compiled, key=lambda c: -c[1]))
        return f"compiled {len(self.compiled)} kernel(s) in {self.seconds:.1f} s ({each})"

    # --------------------------------------------------------------------------- helpers
    def _ticker(self):
        last = None
        while not self._stop.wait(0.5):
            with self._lock:
                t0 = self._t_start
                busy = self.seconds + (time.perf_counter() - t0 if t0 is not None else 0.0)
            if t0 is None:
                continue
            if last is None:
                last = busy
            if busy - last >= self.tick:
                last = busy
                self._write(f"dissipy: still compiling, {busy:.0f} s so far")

    def _write(self, text):
        try:
            print(text, file=self.stream, flush=True)
        except (OSError, ValueError):  # a closed or full stream must not stop the run
            pass


def _short(qualname: str) -> str:
    name = qualname.replace(".<locals>", "")
    parts = [p for p in name.split(".") if p and not p.startswith("_")]
    return parts[-1] if parts else (name or "kernel")

