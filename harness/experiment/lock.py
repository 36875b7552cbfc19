"""A lock on a results folder, one per shard, so that two runs never do the same trials at once.

`harness run` and `harness sweep` hold `DIR/.lock` (or `DIR/.lock.shard-I-of-N` for one shard)
while they run. The lock file is created with O_CREAT | O_EXCL and holds JSON
`{pid, host, started, argv, pid_started}`; it is removed when the run ends, on Ctrl-C and on
an exception too. A run that finds the lock:

- held by a live process on this host: refuses, naming that pid and host;
- left by a process of this host that is gone (killed, crashed): takes it over, with a log line;
- held by another host: refuses (this host cannot tell whether it is alive) and says which
  file to remove if it is stale.

A process counts as the holder when its pid is alive and started when the lock says
(`pid_started`, from psutil), so a reused pid is not mistaken for the holder. Checking and
creating happen under `flock` of the folder, so two runs starting together cannot both take a
stale lock. `folder_exclusive` is that same lock, also held while tables are written, so that
the last shard to finish writes tables that hold every trial.

The folder lock is a POSIX record lock (`fcntl.lockf`) on `DIR/.lock.guard`, a file opened
read-write, because that is the lock NFS carries between hosts: Linux's NFS client passes POSIX
locks to the server (NLM for NFSv3, the protocol's own locks for v4), while `flock` on NFS is
emulated with a POSIX lock over the whole file, and an exclusive POSIX lock needs a descriptor
open for writing (an `O_RDONLY` directory descriptor, as an earlier version used, fails there
with EBADF). POSIX locks belong to the process, not the descriptor: the harness never nests
`folder_exclusive` within one process (a second open and close of the guard would drop the
first's lock).
"""

from __future__ import annotations

import contextlib
import datetime as dt
import errno
import fcntl
import json
import logging
import os
import platform
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Iterator

import psutil

from harness.core.atomic import read_json
from harness.core.errors import HarnessError
from harness.experiment.plan import Shard

log = logging.getLogger(__name__)

PID_START_TOLERANCE_S = 1.0
"""A live pid is the lock's holder when it started within this of the recorded time [s]."""


def lock_path(folder: Path, shard: Shard | None) -> Path:
    return Path(folder) / (".lock" if shard is None else f".lock.{shard.label}")


GUARD_NAME = ".lock.guard"
"""The file of the folder's POSIX lock (never removed: removing it while another process waits
on it would hand the two of them different files)."""


@contextlib.contextmanager
def folder_exclusive(folder: Path) -> Iterator[None]:
    """An exclusive POSIX lock of the folder's guard file (blocking), for short critical sections."""
    fd = os.open(Path(folder) / GUARD_NAME, os.O_RDWR | os.O_CREAT, 0o644)
    try:
        fcntl.lockf(fd, fcntl.LOCK_EX)
        yield
    finally:
        os.close(fd)  # closing the descriptor releases the lock


def _process_started(pid: int) -> float | None:
    """Start time of a live, non-zombie process [s since the epoch], None when there is none."""
    try:
        process = psutil.Process(pid)
        if process.status() == psutil.STATUS_ZOMBIE:
            return None
        return process.create_time()
    except (psutil.NoSuchProcess, psutil.AccessDenied, ValueError):
        return None


@dataclass(frozen=True)
class Holder:
    """Who holds a lock, as its file says."""

    pid: int | None
    host: str | None
    started: str | None
    argv: list | None
    pid_started: float | None

    @classmethod
    def read(cls, path: Path) -> "Holder | None":
        data = read_json(path)
        if data is None:
            return None
        pid = data.get("pid")
        return cls(
            pid if isinstance(pid, int) else None, data.get("host"), data.get("started"), data.get("argv"), data.get("pid_started")
        )

    def alive_here(self) -> bool:
        """True when the holder is a running process of this host."""
        if self.pid is None:
            return False
        started = _process_started(self.pid)
        if started is None:
            return False
        return self.pid_started is None or abs(started - self.pid_started) <= PID_START_TOLERANCE_S

    def describe(self) -> str:
        command = " ".join(str(a) for a in self.argv) if self.argv else "?"
        return f"pid {self.pid} on host {self.host} (since {self.started}: {command})"


class FolderLock:
    """The lock of one shard (or of the whole run) on a results folder; use as a context manager."""

    def __init__(self, folder: Path, shard: Shard | None = None):
        self.folder = Path(folder)
        self.path = lock_path(self.folder, shard)
        self.held = False
        self._mine: dict | None = None

    def acquire(self) -> None:
        self.folder.mkdir(parents=True, exist_ok=True)
        host = platform.node()
        with folder_exclusive(self.folder):
            if self.path.exists():
                holder = Holder.read(self.path)
                if holder is not None and holder.host != host:
                    raise HarnessError(
                        f"{self.folder}: locked by {holder.describe()}; another host, so it cannot be checked "
                        f"here: if that run is over, remove {self.path}"
                    )
                if holder is not None and holder.alive_here():
                    raise HarnessError(f"{self.folder}: in use by {holder.describe()}; wait for it or stop it")
                what = holder.describe() if holder is not None else "an unreadable lock"
                log.warning("%s: taking over the stale lock of %s, which is no longer running", self.folder, what)
                self.path.unlink()
            me = psutil.Process(os.getpid())
            self._mine = {
                "pid": os.getpid(),
                "host": host,
                "started": dt.datetime.now(dt.timezone.utc).isoformat(timespec="seconds"),
                "argv": list(sys.argv),
                "pid_started": me.create_time(),
            }
            fd = os.open(self.path, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
            try:
                os.write(fd, (json.dumps(self._mine) + "\n").encode("utf-8"))
                os.fsync(fd)
            finally:
                os.close(fd)
        self.held = True

    def release(self) -> None:
        """Remove the lock file if it is still this process's."""
        if not self.held:
            return
        self.held = False
        try:
            with folder_exclusive(self.folder):
                if read_json(self.path) == self._mine:
                    self.path.unlink()
        except OSError as exc:
            if exc.errno != errno.ENOENT:
                log.warning("%s: could not remove the lock (%s)", self.path, exc)

    def __enter__(self) -> "FolderLock":
        self.acquire()
        return self

    def __exit__(self, *exc_info) -> None:
        self.release()
