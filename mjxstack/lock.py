"""One writer per data set: an exclusive lock on ``OUT/.lock``, held while a run writes.

The lock is an advisory ``flock`` on an open file, so the kernel releases it when the holder
exits, however it exits (``kill -9`` included): a lock left by a dead process is never stale.
The file itself stays and records the last holder (process id, host, start time) so that a
second writer is told who holds the data set.  The worker processes of a run write under their
parent's lock and do not take it themselves.
"""

from __future__ import annotations

import json
import os
import socket
import time
from pathlib import Path

from mjxstack.errors import DatasetBusyError, DatasetError

try:  # POSIX; elsewhere a data set has no lock (and says so in its docstring only)
    import fcntl
except ImportError:  # pragma: no cover - Windows
    fcntl = None

__all__ = ["LOCK_NAME", "DatasetLock"]

LOCK_NAME = ".lock"


class DatasetLock:
    """The exclusive write lock of the data set directory ``out`` (which must exist)."""

    def __init__(self, out: Path) -> None:
        self.path = Path(out) / LOCK_NAME
        self._fh = None

    @property
    def held(self) -> bool:
        return self._fh is not None

    def acquire(self) -> None:
        """Take the lock or raise :class:`DatasetBusyError` naming the run that holds it."""
        if self._fh is not None:
            return
        if self.path.is_symlink():
            msg = f"{str(self.path)!r} is a symbolic link; refusing to follow it"
            raise DatasetError(msg)
        try:
            fh = open(self.path, "a+", encoding="utf-8")  # noqa: SIM115 - held until release
        except OSError as exc:
            msg = f"cannot lock {str(self.path.parent)!r}: {exc.strerror or exc}"
            raise DatasetError(msg) from None
        if fcntl is not None:
            try:
                fcntl.flock(fh.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError:
                fh.seek(0)
                holder = _describe(fh.read())
                fh.close()
                advice = "wait for it to finish, or use another --out"
                raise DatasetBusyError(str(self.path.parent), holder, advice) from None
        stamp = time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())
        try:  # who holds the lock is a courtesy to the next writer: a full disk costs only that
            fh.seek(0)
            fh.truncate()
            fh.write(json.dumps({"pid": os.getpid(), "host": socket.gethostname(), "since": stamp}))
            fh.flush()
        except OSError:
            pass
        self._fh = fh

    def release(self) -> None:
        if self._fh is not None:
            fh, self._fh = self._fh, None
            fh.close()  # closing the file releases the flock

    def __enter__(self) -> DatasetLock:
        self.acquire()
        return self

    def __exit__(self, *exc: object) -> None:
        self.release()


def _describe(text: str) -> str:
    try:
        rec = json.loads(text)
        return f"process {rec['pid']} on {rec['host']}, since {rec['since']}"
    except (ValueError, KeyError, TypeError):
        return "a process that is still running"
