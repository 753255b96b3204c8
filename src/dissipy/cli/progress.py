"""Progress of a run: a tqdm bar on a terminal, a line every ~10 % in logs and CI, or nothing.

Rates and time-left estimates leave compilation out: ``compile_seconds`` (a callable, e.g.
:attr:`dissipy.cli.compilation.CompileNotice.seconds` read through a lambda) tells how long
numba has compiled so far, and when it grew since the last update the clock restarts at the
current step. ``label`` names the stage (``"equilibration"``, ``"production"``).
"""

import sys
import time
from ..runner import NullProgress


def _no_compilation():
    return 0.0


class LineProgress:
    """One line per tenth of the run on ``stream`` (for logs and CI, where stderr is no TTY)."""
    def __init__(self, stream=None, parts: int = 10, compile_seconds=_no_compilation):
        self.stream = stream or sys.stderr
        self.parts = parts
        self.interval = None
        self.compile_seconds = compile_seconds

    def start(self, total, done, n_particles, label=""):
        """Begin; lines at each tenth of the remaining steps."""
        self.total, self.first, self.n = total, done, n_particles
        self.prefix = f"{label}: " if label else ""
        self.t0 = time.perf_counter()
        self.compiled = self.compile_seconds()
        self.interval = max(1, (total - done) // self.parts)
        self.next = done + self.interval

    def update(self, done):
        """Print a line when a tenth is passed."""
        if done < self.next and done < self.total:
            return
        self.next = done + self.interval
        pct = 100.0 * done / self.total if self.total else 100.0
        head = f"{self.prefix}step {done}/{self.total} ({pct:.0f}%)"
        compiled = self.compile_seconds()
        if compiled != self.compiled:  # time it from here: compilation is no speed
            self.compiled, self.first, self.t0 = compiled, done, time.perf_counter()
            print(f"{head} (kernels compiled; speed from here on)", file=self.stream,
                  flush=True)
            return
        dt = time.perf_counter() - self.t0
        made = done - self.first
        rate = made / dt if dt > 0 else float("inf")
        left = (self.total - done) / rate if rate > 0 else float("inf")
        print(f"{head}, {rate:.3g} steps/s ({rate * self.n:.3g} particle-steps/s), "
              f"{left:.3g} s left", file=self.stream, flush=True)

    def close(self):
        """Nothing to release."""


class BarProgress:
    """A tqdm bar with speed and time left (for a terminal)."""
    def __init__(self, stream=None, compile_seconds=_no_compilation):
        self.stream = stream or sys.stderr
        self.bar = None
        self.interval = None
        self.compile_seconds = compile_seconds

    def start(self, total, done, n_particles, label=""):
        """Open the bar."""
        from tqdm import tqdm  # lazy: tqdm is needed only for a progress bar on a terminal

        self.interval = max(1, (total - done) // 200)
        self.bar = tqdm(total=total, initial=done, unit="step", file=self.stream,
                        dynamic_ncols=True, smoothing=0.1, desc=label or None)
        self.done = done
        self.compiled = self.compile_seconds()

    def update(self, done):
        """Advance the bar (its clock restarts after a compilation)."""
        if self.bar is None:
            return
        compiled = self.compile_seconds()
        if compiled != self.compiled:
            self.compiled = compiled
            bar = self.bar
            bar.reset(bar.total)  # new clock and rate averages
            bar.initial = bar.n = bar.last_print_n = done
            bar.refresh()
        else:
            self.bar.update(done - self.done)
        self.done = done

    def close(self):
        """Close the bar."""
        if self.bar is not None:
            self.bar.close()
            self.bar = None


def choose(quiet: bool = False, stream=None, compile_seconds=_no_compilation):
    """Nothing when ``quiet``; a bar on a TTY; otherwise lines every ~10 %."""
    stream = stream or sys.stderr
    if quiet:
        return NullProgress()
    if hasattr(stream, "isatty") and stream.isatty():
        return BarProgress(stream, compile_seconds)
    return LineProgress(stream, compile_seconds=compile_seconds)
