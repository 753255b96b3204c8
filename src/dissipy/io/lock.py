"""One run at a time in an output folder: an advisory lock that a crashed run cannot leave stuck.

A run (new or resumed) holds an exclusive :func:`fcntl.flock` lock on ``<folder>/.dissipy.lock``
from before it removes or writes anything until it ends. The operating system drops the lock
when the process ends in any way (exit, crash, ``SIGKILL``, a node reboot), so there is no stale
lock to clean up; the file stays and is harmless. The lock file holds who holds it (process id,
host, start time, command line), which a refused run prints.

``flock`` locks are honoured across processes on one machine and, on Linux, on NFS (where they
are emulated with byte-range locks); two hosts writing one folder on a file system without lock
support are not detected.
"""

import fcntl
import json
import os
import socket
import sys
import time
from pathlib import Path

from ..errors import ConfigError, Problem

LOCK = ".dissipy.lock"


def _describe(path: Path) -> str:
    try:
        info = json.loads(path.read_text(encoding="utf-8") or "{}")
    except (OSError, ValueError):
        return "another dissipy process"
    who = f"process {info.get('pid', '?')} on {info.get('host', '?')}"
    since = f", started {info['started']}" if "started" in info else ""
    command = f": {info['command']}" if info.get("command") else ""
    return who + since + command


def held_by(directory) -> str | None:
    """Who holds the lock of ``directory`` now (``None``: nobody, or no lock file)."""
    path = Path(directory) / LOCK
    try:
        fd = os.open(path, os.O_RDONLY)
    except OSError:
        return None
    try:
        fcntl.flock(fd, fcntl.LOCK_SH | fcntl.LOCK_NB)
    except BlockingIOError:
        return _describe(path)
    except OSError:
        return None  # a file system without locks: nothing to say
    finally:
        os.close(fd)
    return None


class RunLock:
    """The lock of one output folder, held from :meth:`acquire` to :meth:`release`.

    Parameters
    ----------
    directory : path-like
        The output folder (created by the caller).
    source : str
        Where the folder came from, for the error message (input file or ``--resume``).
    key : str
        The input key or option naming the folder (``output.directory`` or ``--resume``).
    """

    def __init__(self, directory, source: str = "output", key: str = "output.directory"):
        self.directory = Path(directory)
        self.source = source
        self.key = key
        self._fd = None

    @property
    def path(self) -> Path:
        return self.directory / LOCK

    def refusal(self, holder: str) -> ConfigError:
        """The error of a folder held by ``holder``."""
        return ConfigError([Problem(
            self.key, f"is in use by a run that is still going ({holder}); an output folder "
            "belongs to one run at a time: wait for it to end, stop it (it then leaves a "
            "checkpoint), or choose another --output", str(self.directory))], self.source)

    def acquire(self) -> "RunLock":
        """Take the lock, or raise :class:`ConfigError` naming the run that holds it."""
        try:
            fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
        except OSError as exc:
            raise ConfigError([Problem(self.key, f"cannot create the lock file {LOCK} "
                                       f"({exc.strerror or exc})", str(self.directory))],
                              self.source) from None
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            os.close(fd)
            raise self.refusal(_describe(self.path)) from None
        except OSError:
            pass  # no lock support on this file system: run unprotected, as before
        info = {"pid": os.getpid(), "host": socket.gethostname(),
                "started": time.strftime("%Y-%m-%d %H:%M:%S"),
                "command": " ".join(["dissipy", *sys.argv[1:]])}
        try:
            os.ftruncate(fd, 0)
            os.pwrite(fd, (json.dumps(info) + "\n").encode(), 0)
        except OSError:
            pass  # a full disk: the lock holds all the same, only its description is lost
        self._fd = fd
        return self

    def release(self) -> None:
        """Drop the lock (the file stays)."""
        if self._fd is not None:
            try:
                fcntl.flock(self._fd, fcntl.LOCK_UN)
            finally:
                os.close(self._fd)
                self._fd = None

    def __enter__(self):
        return self.acquire()

    def __exit__(self, *exc):
        self.release()
