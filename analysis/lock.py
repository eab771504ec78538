"""One writer per output folder: an advisory ``flock`` on ``DIR/.pistones.lock``.

``pistones sweep`` and ``pistones optimise`` hold this lock on their ``--out`` folder while
they run. A second writer on the same folder stops at once with exit status 2, naming the
holder (PID, host, command and start time recorded in the lock file). The kernel drops
an ``flock`` when its process dies, however it dies (SIGKILL included), so a lock left by
a dead process is simply taken over; the file itself stays (emptied on release), which
avoids the race of deleting a lock file another process has just opened.

Worker processes forked by a sweep inherit the open lock; they die with the sweep
(``PR_SET_PDEATHSIG``), so the lock never outlives the job.

The lock file is opened with ``O_NOFOLLOW`` and must be a regular file: a symbolic link
planted at ``DIR/.pistones.lock`` (or a FIFO, a folder) is refused with exit status 2, so
taking the lock never truncates a file outside the folder (issue 27). Every command that
writes takes the lock of its output folder before its first write
(:func:`ensure_held`, called by :mod:`pistones.analysis.outputs`).
"""
from __future__ import annotations

import fcntl
import json
import os
import socket
import stat
import sys
import time
from contextlib import contextmanager
from pathlib import Path

LOCK_NAME = ".pistones.lock"


def _holder_text(fd: int, path: Path) -> str:
    try:
        os.lseek(fd, 0, os.SEEK_SET)
        doc = json.loads(os.read(fd, 65536).decode("utf-8") or "{}")
    except (OSError, ValueError):
        doc = {}
    if not isinstance(doc, dict) or "pid" not in doc:
        return f"another process (see {path})"
    return (f"PID {doc.get('pid')} on {doc.get('host', '?')} ({doc.get('command', '?')}, "
            f"since {doc.get('started', '?')})")


class FolderLock:
    """An acquired lock; :meth:`release` (or the context manager) gives it back."""

    def __init__(self, folder: str | Path, command: str | None = None):
        self.folder = Path(folder)
        self.path = self.folder / LOCK_NAME
        self.command = command or " ".join(["pistones", *sys.argv[1:]])
        self._fd: int | None = None

    def acquire(self) -> "FolderLock":
        """Take the lock (a stale one of a dead process is taken over); a live holder gives UsageError (exit 2)."""
        from pistones.analysis.errors import UsageError

        self.folder.mkdir(parents=True, exist_ok=True)
        try:
            # O_NOFOLLOW: a symbolic link planted here is refused, never followed (and its target
            # truncated); O_NONBLOCK: a FIFO planted here does not block the open
            fd = os.open(self.path, os.O_RDWR | os.O_CREAT | os.O_NOFOLLOW | os.O_NONBLOCK | os.O_CLOEXEC, 0o666)
        except OSError as exc:
            why = "is a symbolic link" if os.path.islink(self.path) else f"cannot be opened ({exc.strerror or exc})"
            raise UsageError(f"lock file {str(self.path)!r} {why}; remove it and rerun") from None
        if not stat.S_ISREG(os.fstat(fd).st_mode):
            os.close(fd)
            raise UsageError(f"lock file {str(self.path)!r} is not a regular file; remove it and rerun")
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            holder = _holder_text(fd, self.path)
            os.close(fd)
            raise UsageError(f"output folder {str(self.folder)!r} is in use by {holder}; wait for it to finish "
                             f"or use another --out") from None
        except OSError:
            os.close(fd)
            raise
        info = {"pid": os.getpid(), "host": socket.gethostname(), "command": self.command,
                "started": time.strftime("%Y-%m-%dT%H:%M:%S%z")}
        os.ftruncate(fd, 0)
        os.lseek(fd, 0, os.SEEK_SET)
        try:
            os.write(fd, (json.dumps(info) + "\n").encode("utf-8"))
        except OSError:
            pass                     # a full disk: the lock still holds, only its label is missing
        self._fd = fd
        _ACTIVE.append(self)
        return self

    def release(self) -> None:
        """Release the lock (idempotent)."""
        if self._fd is None:
            return
        try:
            os.ftruncate(self._fd, 0)
        except OSError:
            pass
        fcntl.flock(self._fd, fcntl.LOCK_UN)
        os.close(self._fd)
        self._fd = None
        if self in _ACTIVE:
            _ACTIVE.remove(self)

    def __enter__(self):
        return self.acquire() if self._fd is None else self

    def __exit__(self, *exc):
        self.release()
        return False


#: every lock this process holds now (however taken)
_ACTIVE: list[FolderLock] = []


def is_held(folder: str | Path) -> bool:
    """Whether this process holds the lock of ``folder`` (compared by real path)."""
    real = os.path.realpath(folder)
    return any(os.path.realpath(lk.folder) == real for lk in _ACTIVE)


def ensure_held(folder: str | Path, command: str | None = None) -> None:
    """Take the lock of ``folder`` until the command ends, unless this process holds it already.

    The output tracker calls it before a command's first write into its output folder, so
    every writing command holds the lock while it writes, whichever command it is; bad input
    refused before any write creates nothing (not even the lock file).
    """
    if not is_held(folder):
        hold(folder, command)


def check_free(folder: str | Path) -> None:
    """Refuse (UsageError, exit 2) a folder whose lock another process holds, creating nothing.

    The command line calls it before a command runs, so a writer refused by a running sweep
    learns it at once instead of after its computation, and leaves not even an empty folder.
    A lock file that is missing, a link or not a regular file is left to :meth:`FolderLock.acquire`.
    """
    from pistones.analysis.errors import UsageError

    path = Path(folder) / LOCK_NAME
    if is_held(folder) or not os.path.isfile(path) or os.path.islink(path):
        return
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NOFOLLOW | os.O_NONBLOCK | os.O_CLOEXEC)
    except OSError:
        return
    try:
        if not stat.S_ISREG(os.fstat(fd).st_mode):
            return
        try:
            fcntl.flock(fd, fcntl.LOCK_SH | fcntl.LOCK_NB)
        except BlockingIOError:
            raise UsageError(f"output folder {str(folder)!r} is in use by {_holder_text(fd, path)}; wait for it "
                             f"to finish or use another --out") from None
        except OSError:
            return
        fcntl.flock(fd, fcntl.LOCK_UN)
    finally:
        os.close(fd)


#: locks taken with :func:`hold`, released by the CLI when the command ends
_HELD: list[FolderLock] = []


def hold(folder: str | Path, command: str | None = None) -> FolderLock:
    """Take the lock of ``folder`` until :func:`release_held` (the CLI calls it after each command)."""
    lock = FolderLock(folder, command).acquire()
    _HELD.append(lock)
    return lock


def held_count() -> int:
    """How many folder locks this process holds (the CLI releases those taken by a command)."""
    return len(_HELD)


def release_held(since: int = 0) -> None:
    """Release the locks taken by :func:`hold` after the first ``since`` ones."""
    while len(_HELD) > since:
        _HELD.pop().release()


@contextmanager
def folder_lock(folder: str | Path, command: str | None = None):
    """Hold the lock of ``folder`` for the ``with`` block (UsageError, exit 2, if taken)."""
    lock = FolderLock(folder, command).acquire()
    try:
        yield lock
    finally:
        lock.release()
