"""Progress of a run: a tqdm bar on a terminal, a line every ~10 % in logs and CI, or nothing."""

import sys
import time


class LineProgress:
    """One line per tenth of the run on ``stream`` (for logs and CI, where stderr is no TTY)."""

    def __init__(self, stream=None, parts: int = 10):
        self.stream = stream or sys.stderr
        self.parts = parts
        self.interval = None

    def start(self, total, done, n_particles):
        """Begin; lines at each tenth of the remaining steps."""
        self.total, self.first, self.n = total, done, n_particles
        self.t0 = time.perf_counter()
        self.interval = max(1, (total - done) // self.parts)
        self.next = done + self.interval

    def update(self, done):
        """Print a line when a tenth is passed."""
        if done < self.next and done < self.total:
            return
        self.next = done + self.interval
        dt = time.perf_counter() - self.t0
        made = done - self.first
        rate = made / dt if dt > 0 else float("inf")
        left = (self.total - done) / rate if rate > 0 else float("inf")
        pct = 100.0 * done / self.total if self.total else 100.0
        print(f"step {done}/{self.total} ({pct:.0f}%), {rate:.3g} steps/s "
              f"({rate * self.n:.3g} particle-steps/s), {left:.3g} s left",
              file=self.stream, flush=True)

    def close(self):
        """Nothing to release."""


class BarProgress:
    """A tqdm bar with speed and time left (for a terminal)."""

    def __init__(self, stream=None):
        self.stream = stream or sys.stderr
        self.bar = None
        self.interval = None

    def start(self, total, done, n_particles):
        """Open the bar."""
        from tqdm import tqdm

        self.interval = max(1, (total - done) // 200)
        self.bar = tqdm(total=total, initial=done, unit="step", file=self.stream,
                        dynamic_ncols=True, smoothing=0.1)
        self.done = done

    def update(self, done):
        """Advance the bar."""
        if self.bar is not None:
            self.bar.update(done - self.done)
            self.done = done

    def close(self):
        """Close the bar."""
        if self.bar is not None:
            self.bar.close()
            self.bar = None


def choose(quiet: bool = False, stream=None):
    """Nothing when ``quiet``; a bar on a TTY; otherwise lines every ~10 %."""
    from ..runner import NullProgress

    stream = stream or sys.stderr
    if quiet:
        return NullProgress()
    if hasattr(stream, "isatty") and stream.isatty():
        return BarProgress(stream)
    return LineProgress(stream)
