"""The per-shard lock of a results folder: live holders refuse, stale ones are taken over,
other hosts are reported, and the lock goes away with its run (simulator-free)."""

from __future__ import annotations

import json
import logging
import os
import platform
import subprocess
import sys

import psutil
import pytest

from harness.core.errors import HarnessError
from harness.experiment.lock import GUARD_NAME, FolderLock, folder_exclusive, lock_path
from harness.experiment.plan import Shard


def _write_lock(path, **fields):
    path.parent.mkdir(parents=True, exist_ok=True)
    record = {"pid": 1, "host": platform.node(), "started": "2026-01-01T00:00:00+00:00", "argv": ["harness", "run", "x.yaml"], "pid_started": 0.0}
    record.update(fields)
    path.write_text(json.dumps(record))


def test_a_live_holder_refuses_a_second_run_naming_pid_and_host(tmp_path):
    with FolderLock(tmp_path / "run") as held:
        assert held.path == tmp_path / "run" / ".lock" and held.path.is_file()
        holder = json.loads(held.path.read_text())
        assert holder["pid"] == os.getpid() and holder["host"] == platform.node()
        assert set(holder) >= {"pid", "host", "started", "argv"}
        with pytest.raises(HarnessError) as info:
            FolderLock(tmp_path / "run").acquire()
    text = str(info.value)
    assert "\n" not in text and f"pid {os.getpid()} on host {platform.node()}" in text and "in use" in text
    assert not (tmp_path / "run" / ".lock").exists(), "released at the end of the with block"


def test_shards_lock_separately(tmp_path):
    with FolderLock(tmp_path, Shard(0, 2)) as first, FolderLock(tmp_path, Shard(1, 2)) as second:
        assert first.path.name == ".lock.shard-0-of-2" and second.path.name == ".lock.shard-1-of-2"
        with pytest.raises(HarnessError):
            FolderLock(tmp_path, Shard(1, 2)).acquire()


def test_the_stale_lock_of_a_dead_process_is_taken_over(tmp_path, caplog):
    gone = subprocess.Popen([sys.executable, "-c", "pass"])
    gone.wait()
    assert not psutil.pid_exists(gone.pid) or psutil.Process(gone.pid).status() == psutil.STATUS_ZOMBIE
    _write_lock(lock_path(tmp_path, None), pid=gone.pid)
    with caplog.at_level(logging.WARNING, logger="harness.experiment.lock"):
        with FolderLock(tmp_path) as lock:
            assert json.loads(lock.path.read_text())["pid"] == os.getpid()
    assert any("stale lock" in r.getMessage() and f"pid {gone.pid}" in r.getMessage() for r in caplog.records)


def test_a_reused_pid_is_not_taken_for_the_holder(tmp_path, caplog):
    # our own pid, but the recorded process started long ago: the holder is gone, the pid reused
    _write_lock(lock_path(tmp_path, Shard(0, 3)), pid=os.getpid(), pid_started=1.0)
    with caplog.at_level(logging.WARNING, logger="harness.experiment.lock"):
        FolderLock(tmp_path, Shard(0, 3)).acquire()
    assert any("stale lock" in r.getMessage() for r in caplog.records)


def test_a_lock_of_another_host_is_refused_with_how_to_remove_it(tmp_path):
    path = lock_path(tmp_path, Shard(1, 2))
    _write_lock(path, pid=4242, host="elsewhere.example")
    with pytest.raises(HarnessError) as info:
        FolderLock(tmp_path, Shard(1, 2)).acquire()
    text = str(info.value)
    assert "\n" not in text and "pid 4242 on host elsewhere.example" in text and f"remove {path}" in text
    assert json.loads(path.read_text())["host"] == "elsewhere.example", "left in place"


def test_the_lock_is_released_on_an_exception(tmp_path):
    with pytest.raises(KeyboardInterrupt):
        with FolderLock(tmp_path):
            assert (tmp_path / ".lock").exists()
            raise KeyboardInterrupt
    assert not (tmp_path / ".lock").exists()


def test_release_keeps_a_lock_that_is_no_longer_ours(tmp_path):
    lock = FolderLock(tmp_path)
    lock.acquire()
    _write_lock(lock.path, pid=4242, host="elsewhere.example")
    lock.release()
    assert lock.path.exists()


GUARD_PROBE = """
import errno, fcntl, os, sys
fd = os.open(sys.argv[1], os.O_RDWR)
try:
    fcntl.lockf(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
except OSError as exc:
    print("held" if exc.errno in (errno.EACCES, errno.EAGAIN) else f"error {exc.errno}")
else:
    print("free")
"""


def test_the_folder_lock_is_a_posix_lock_on_a_read_write_descriptor(tmp_path):
    """The path NFS uses: a POSIX record lock (fcntl), which needs a descriptor open for writing,
    seen by another process while held and gone when released."""
    guard = tmp_path / GUARD_NAME

    def probe() -> str:
        return subprocess.run([sys.executable, "-c", GUARD_PROBE, str(guard)], capture_output=True, text=True, check=True).stdout.strip()

    with folder_exclusive(tmp_path):
        assert guard.is_file()
        assert probe() == "held"
        flags = [int(line.split()[1], 8) for line in open(f"/proc/self/fdinfo/{_guard_fd(guard)}") if line.startswith("flags:")]
        assert flags and flags[0] & os.O_ACCMODE == os.O_RDWR
    assert probe() == "free"


def _guard_fd(guard) -> int:
    """The descriptor of this process open on `guard`."""
    for name in os.listdir("/proc/self/fd"):
        try:
            if os.readlink(f"/proc/self/fd/{name}") == str(guard):
                return int(name)
        except OSError:
            continue
    raise AssertionError(f"{guard} is not open")
