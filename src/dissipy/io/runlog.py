"""``run.log``: a copy of everything a command printed, kept in its output folder.

A run on a cluster node is read afterwards from its files, so the command's standard output
and error (notes, warnings, compilation notices, progress, stage timings, the closing
message) are copied to ``<output folder>/run.log``. The folder is known only once the input
is validated and the simulation built, so the lines printed before are held in memory and
written when :meth:`RunLog.attach` is called; after that every line goes to the file as it
is printed (flushed), so the log of a run that is killed stops at its last line. Progress
bars redraw their line with carriage returns: the log keeps the last state of each line.
"""

import sys
import time
from contextlib import contextmanager
from pathlib import Path


class RunLog:
    """Collects printed text; :meth:`attach` starts writing it to a file."""

    def __init__(self):
        self._pending = []
        self._line = ""
        self._file = None

    # ------------------------------------------------------------------------ the file
    def attach(self, directory, resumed: bool = False, name: str = "run.log"):
        """Write what was printed so far to ``directory/name``, then follow the output.

        A resumed run appends to the log of the run it continues.
        """
        if self._file is not None:
            return
        try:
            self._file = open(Path(directory) / name, "a" if resumed else "w",
                              encoding="utf-8")
        except OSError:
            return  # the run reports unwritable folders itself; the log is a copy
        stamp = time.strftime("%Y-%m-%d %H:%M:%S")
        head = "resumed" if resumed else "started"
        self._emit(f"# dissipy {' '.join(sys.argv[1:]) or 'run'}: {head} {stamp}\n")
        for line in self._pending:
            self._emit(line)
        self._pending = []

    def close(self):
        """Write the unfinished line and close the file."""
        if self._line:
            self._store(self._line + "\n")
            self._line = ""
        if self._file is not None:
            try:
                self._file.close()
            except OSError:
                pass
            self._file = None

    # --------------------------------------------------------------------------- text
    def feed(self, text: str):
        """Take printed text (complete lines are stored; ``\\r`` restarts the line)."""
        for piece in text.splitlines(keepends=True):
            if piece.endswith("\n"):
                self._store(self._visible(self._line + piece[:-1]) + "\n")
                self._line = ""
            else:
                self._line = self._visible(self._line + piece)

    def write(self, text: str):
        """File interface: the log as a stream of its own (``--quiet`` notices)."""
        self.feed(text)
        return len(text)

    def flush(self):
        """File interface."""

    @staticmethod
    def _visible(text: str) -> str:
        return text.rsplit("\r", 1)[-1]

    def _store(self, line: str):
        if self._file is None:
            self._pending.append(line)
        else:
            self._emit(line)

    def _emit(self, line: str):
        try:
            self._file.write(line)
            self._file.flush()
        except (OSError, ValueError):  # a full disk must not stop the run for its log
            pass


class _Tee:
    """A text stream that writes to ``stream`` and feeds ``log``."""

    def __init__(self, stream, log: RunLog):
        self._stream = stream
        self._log = log

    def write(self, text):
        self._log.feed(text)
        return self._stream.write(text)

    def flush(self):
        self._stream.flush()

    def __getattr__(self, name):  # isatty, encoding, fileno, ...
        return getattr(self._stream, name)


@contextmanager
def capture(log: RunLog):
    """Copy ``sys.stdout`` and ``sys.stderr`` to ``log`` inside the ``with`` block."""
    out, err = sys.stdout, sys.stderr
    sys.stdout, sys.stderr = _Tee(out, log), _Tee(err, log)
    try:
        yield log
    finally:
        sys.stdout, sys.stderr = out, err
        log.close()
