"""Executors: every job yields one result, a raising job and a dying worker are reported as
JobFailed while the others go on, and workers are recycled. (The spawned workers import this
module, so it imports little.)"""

from __future__ import annotations

import logging
import multiprocessing as mp
import os
import subprocess
import sys

import pytest

from harness.experiment.executors import JobFailed, LocalExecutor, SerialExecutor, make_executor

START_METHODS = [((), "spawn")]
if "forkserver" in mp.get_all_start_methods():
    START_METHODS.append((("json",), "forkserver"))


def square_or_fail(x: int) -> int:
    """A job: x squared; 2 raises, 5 kills its worker process."""
    if x == 2:
        raise ValueError("two is not welcome")
    if x == 5:
        os._exit(3)
    return x * x


def worker_pid(x: int) -> tuple[int, int]:
    return x, os.getpid()


def worker_env(name: str) -> str | None:
    return os.environ.get(name)


def warns(x: int) -> int:
    """A job that logs the same warning every time, one of its own, and an info line."""
    log = logging.getLogger("harness.test_worker")
    log.warning("the renderer fell back")
    log.warning("job %d saw something", x)
    log.info("job %d is fine", x)
    return x


@pytest.mark.parametrize(("preload", "method"), START_METHODS)
def test_worker_warnings_reach_this_process_once_each(preload, method, caplog, capfd):
    caplog.set_level(logging.INFO, logger="harness.test_worker")
    results = list(LocalExecutor(workers=2, recycle_every=2, preload=preload).imap_unordered(warns, range(5)))
    assert sorted(results) == list(range(5))
    messages = [r.getMessage() for r in caplog.records if r.name == "harness.test_worker"]
    assert messages.count("the renderer fell back") == 1
    assert sorted(m for m in messages if m.startswith("job")) == [f"job {x} saw something" for x in range(5)]
    assert all(r.levelno == logging.WARNING for r in caplog.records if r.name == "harness.test_worker")
    assert "fell back" not in capfd.readouterr().err  # not printed by the workers themselves


def test_serial_executor_reports_an_exception_and_goes_on():
    results = list(SerialExecutor().imap_unordered(square_or_fail, [0, 1, 2, 3]))
    assert results[:2] == [0, 1] and results[3] == 9
    failed = results[2]
    assert isinstance(failed, JobFailed) and failed.job == 2
    assert failed.reason == "exception: ValueError: two is not welcome" and "Traceback" in failed.error


@pytest.mark.parametrize(("preload", "method"), START_METHODS)
def test_local_executor_isolates_exceptions_and_dead_workers(preload, method):
    executor = LocalExecutor(workers=2, recycle_every=3, preload=preload)
    assert executor.describe()["start_method"] == method
    results = list(executor.imap_unordered(square_or_fail, range(8)))
    assert len(results) == 8
    values = sorted(r for r in results if not isinstance(r, JobFailed))
    assert values == [0, 1, 9, 16, 36, 49]
    failures = {r.job: r for r in results if isinstance(r, JobFailed)}
    assert set(failures) == {2, 5}
    assert failures[2].reason.startswith("exception: ValueError") and "Traceback" in failures[2].error
    assert failures[5].reason == "worker process died (exit code 3)"


@pytest.mark.parametrize(("preload", "method"), START_METHODS)
def test_local_executor_recycles_its_workers(preload, method):
    results = list(LocalExecutor(workers=2, recycle_every=2, preload=preload).imap_unordered(worker_pid, range(9)))
    assert sorted(x for x, _ in results) == list(range(9))
    pids = [pid for _, pid in results]
    assert os.getpid() not in pids
    assert max(pids.count(pid) for pid in set(pids)) <= 2
    assert len(set(pids)) >= 5


def test_one_worker_or_one_job_runs_in_this_process():
    assert isinstance(make_executor("local", 1, None, 4, jobs=10), SerialExecutor)
    assert isinstance(make_executor("local", 4, None, 4, jobs=1), SerialExecutor)
    local = make_executor("local", 8, None, 4, jobs=3)
    assert isinstance(local, LocalExecutor) and local.workers == 3


@pytest.mark.parametrize(("preload", "method"), START_METHODS)
def test_workers_see_the_environment_of_their_start_not_the_fork_servers(preload, method, monkeypatch):
    """A fork server keeps the environment it started with; each worker takes the parent's."""
    list(LocalExecutor(workers=2, recycle_every=1, preload=preload).imap_unordered(worker_pid, range(2)))  # server up
    monkeypatch.setenv("HARNESS_TEST_WORKER_ENV", "after the server started")
    monkeypatch.delenv("HOME", raising=False)
    names = ["HARNESS_TEST_WORKER_ENV", "HOME", "HARNESS_TEST_WORKER_ENV"]
    seen = list(LocalExecutor(workers=2, recycle_every=1, preload=preload).imap_unordered(worker_env, names))
    assert sorted(seen, key=str) == sorted(["after the server started", "after the server started", None], key=str)


@pytest.mark.skipif("forkserver" not in mp.get_all_start_methods(), reason="no fork server on this platform")
@pytest.mark.parametrize(("kind", "workers", "servers"), [("local", 2, 1), ("local", 1, 0), ("ray", 2, 0)])
def test_start_workers_early_starts_the_fork_server_only_for_local_workers(kind, workers, servers):
    # A child forked but not yet exec'd still shows this interpreter's command line (seen on a
    # loaded machine): wait until every child shows its own, up to 10 s.
    code = (
        "import sys, time, psutil\n"
        "from harness.experiment.executors import start_workers_early\n"
        "start_workers_early(sys.argv[1], int(sys.argv[2]), preload=('json',))\n"
        "deadline = time.time() + 10\n"
        "while True:\n"
        "    kids = psutil.Process().children()\n"
        "    n = sum('forkserver' in ' '.join(c.cmdline()) for c in kids)\n"
        "    if n or not kids or time.time() > deadline:\n"
        "        break\n"
        "    time.sleep(0.05)\n"
        "print(n)\n"
    )
    out = subprocess.run([sys.executable, "-c", code, kind, str(workers)], capture_output=True, text=True, check=True)
    assert int(out.stdout) == servers
