"""Executors: where the jobs of a run or sweep execute (this process, local workers, Ray).

Every executor has one method that matters, `imap_unordered(fn, jobs)`, which yields one result
per job in the order they finish, and `close()`. `fn` must be a module-level function (it is
sent to other processes by reference). Whatever happens to a job, the executor yields something
for it and goes on with the others:

- `fn(job)` returned: its return value;
- `fn(job)` raised: a `JobFailed(job, reason, error)` with the exception and its traceback;
- the worker process died under the job (a segfault in PyBullet, the OOM killer, os._exit): a
  `JobFailed` saying so, and the worker is replaced.

Log records at WARNING and above that a job emits in a worker process (local or Ray) travel back
with its result (`logged`), and the executor shows each distinct one once per run in this
process (`LogRelay`): a worker's own console is not the user's (Ray's is not shown at all), and
a warning that every trial repeats is said once.

Workers are recycled every `recycle_every` jobs (a fresh process), against memory PyBullet keeps
for every mesh shape made from vertices. Executors change where a job runs, never its result:
every trial owns its seeds and its physics client.

- `SerialExecutor`: in this process, one job after the other (one worker).
- `LocalExecutor(workers, recycle_every, preload)`: worker processes of this machine, each fed
  one job at a time through a pipe; a worker that dies is noticed through its process sentinel.
  With `preload` (modules to import once) workers are forks of a fork server that imported them
  (`worker_context`), else spawned interpreters; either way a worker runs with the parent's
  environment as it was when the worker started.
- `RayExecutor(workers, address, recycle_every)`: Ray tasks (`max_calls=recycle_every` recycles
  the worker process, `max_retries=0` turns a dead worker into a `WorkerCrashedError` for its
  task only), at most `workers` in flight. Locally `ray.init(num_cpus=workers)` in a fresh
  temporary folder, without dashboard and without worker logs on the console; with `address`,
  an existing cluster (`ray start --head` on one machine, `ray start --address=...` on the
  others): every node needs the same harness installed and must see the results folder and the
  cache at the same path (a shared filesystem), because workers write the trial folders. Ray is
  the optional extra `ray` (`pip install -e '.[ray]'`), imported only here.
"""

from __future__ import annotations

import logging
import multiprocessing as mp
import multiprocessing.connection as mp_connection
import multiprocessing.forkserver as mp_forkserver
import os
import shutil
import signal
import tempfile
import traceback
from collections import deque
from dataclasses import dataclass
from typing import Any, Callable, Iterable, Iterator, Protocol

from harness.core.errors import HarnessError

log = logging.getLogger(__name__)

RAY_EXTRA = "pip install -e '.[ray]'"
TRIAL_PRELOAD = ("harness.experiment.warm",)
"""What the fork server of a run's trial workers imports once (the trial code, numba set up)."""


@dataclass(frozen=True)
class JobFailed:
    """A job whose function raised, or whose worker process died, with the reason as text."""

    job: Any
    reason: str
    error: str | None = None
    """the traceback, when there is one"""


def guarded(fn: Callable, job: Any) -> Any:
    """fn(job), or a JobFailed when it raises an Exception."""
    try:
        return fn(job)
    except Exception as exc:  # one job's failure is reported, the others go on
        return JobFailed(job, f"exception: {exc.__class__.__name__}: {exc}", traceback.format_exc())


@dataclass(frozen=True)
class Logged:
    """A worker's result, with the log records (logger name, level, message) at WARNING and above
    that its job emitted."""

    value: Any
    records: tuple[tuple[str, int, str], ...]


class _Capture(logging.Handler):
    def __init__(self) -> None:
        super().__init__(logging.WARNING)
        self.records: list[tuple[str, int, str]] = []

    def emit(self, record: logging.LogRecord) -> None:
        try:
            self.records.append((record.name, record.levelno, record.getMessage()))
        except Exception:  # noqa: BLE001 - a malformed log call must not fail the job
            self.records.append((record.name, record.levelno, str(record.msg)))


def logged(fn: Callable, job: Any) -> Logged:
    """guarded(fn, job) in a worker process, its warnings captured instead of printed to the
    worker's console; the parent's `LogRelay` shows them."""
    handler = _Capture()
    root = logging.getLogger()
    root.addHandler(handler)
    try:
        value = guarded(fn, job)
    finally:
        root.removeHandler(handler)
    return Logged(value, tuple(handler.records))


_RAY_NODE: str | None = None


def current_node() -> str | None:
    """The id of the Ray node running this process's job (None outside Ray): trial records carry
    it, so a cluster run says where each trial ran."""
    return _RAY_NODE


def ray_job(fn: Callable, job: Any) -> Logged:
    """A Ray task: `logged(fn, job)`, with `current_node()` set to this worker's node."""
    global _RAY_NODE
    import ray

    _RAY_NODE = ray.get_runtime_context().get_node_id()
    return logged(fn, job)


class LogRelay:
    """Shows the records that come back from workers in this process, each distinct (logger,
    level, message) once."""

    def __init__(self) -> None:
        self._seen: set[tuple[str, int, str]] = set()

    def unwrap(self, result: Any) -> Any:
        """The job's result; its records shown first, those not shown before."""
        if not isinstance(result, Logged):
            return result
        for record in result.records:
            if record not in self._seen:
                self._seen.add(record)
                name, level, message = record
                logging.getLogger(name).log(level, "%s", message)
        return result.value


class Executor(Protocol):
    def imap_unordered(self, fn: Callable, jobs: Iterable) -> Iterator[Any]:
        """One result (or JobFailed) per job, as the jobs finish."""

    def close(self) -> None:
        """Release the workers (idempotent)."""

    def describe(self) -> dict:
        """What the manifest records about the executor."""


class SerialExecutor:
    """Every job in this process, one after the other."""

    workers = 1

    def imap_unordered(self, fn: Callable, jobs: Iterable) -> Iterator[Any]:
        for job in jobs:
            yield guarded(fn, job)

    def close(self) -> None:
        pass

    def describe(self) -> dict:
        return {"kind": "serial", "workers": 1}

    def __enter__(self):
        return self

    def __exit__(self, *exc_info) -> None:
        self.close()


# ----------------------------------------------------------------------------- local pool ---
def _worker_main(conn, fn: Callable, limit: int, environ: dict[str, str]) -> None:
    """A worker: run up to `limit` jobs received on `conn`, send each result back. `environ` is
    the parent's environment when it started the worker (a fork server's own may be older)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the parent's to handle
    if os.environ != environ:
        os.environ.clear()
        os.environ.update(environ)
    for _ in range(limit):
        try:
            message = conn.recv()
        except EOFError:
            return
        if message is None:
            return
        index, job = message
        conn.send((index, logged(fn, job)))


_NOTHING = object()


class _Slot:
    """One worker process and the job it is running (`index` into the job list, or None)."""

    def __init__(self, ctx, fn: Callable, limit: int):
        self.conn, child = ctx.Pipe(duplex=True)
        self.process = ctx.Process(target=_worker_main, args=(child, fn, limit, dict(os.environ)), daemon=True)
        self.process.start()
        child.close()
        self.limit, self.served = limit, 0
        self.index: int | None = None

    @property
    def usable(self) -> bool:
        return self.served < self.limit and self.process.is_alive()

    def stop(self, timeout: float = 5.0) -> None:
        """Let an idle worker exit (a busy one is terminated), then reap it."""
        if self.index is not None:
            self.process.terminate()
        elif self.process.is_alive() and self.served < self.limit:
            try:
                self.conn.send(None)
            except OSError:
                pass
        self.process.join(timeout)
        if self.process.is_alive():
            self.process.terminate()
            self.process.join(timeout)
        self.conn.close()


def worker_context(preload: tuple[str, ...]):
    """(multiprocessing context, its start method) for the local workers. With modules to preload
    and where the platform has it: a fork server that imports them once, each worker a fork of it
    (starts in milliseconds with those modules loaded, after a recycle too); otherwise spawn,
    each worker a fresh interpreter that imports what it needs itself. The server lives as long
    as this process; its preload list is the one set before it first started."""
    if preload and "forkserver" in mp.get_all_start_methods():
        ctx = mp.get_context("forkserver")
        ctx.set_forkserver_preload(["__main__", *preload])
        return ctx, "forkserver"
    return mp.get_context("spawn"), "spawn"


def start_workers_early(kind: str, workers: int | None, preload: tuple[str, ...] = TRIAL_PRELOAD) -> None:
    """For a run on `workers` local workers (None: one per core): start the fork server now. It
    imports `preload` in the background, so its imports overlap what this process does before
    the first worker is needed (its own imports, the cache checks). No-op for one worker, Ray,
    or spawn; a server already running is kept."""
    count = workers or os.cpu_count() or 1
    if kind != "local" or count < 2:
        return
    _, method = worker_context(preload)
    if method == "forkserver":
        mp_forkserver.ensure_running()


class LocalExecutor:
    """Worker processes of this machine (`worker_context`), recycled every `recycle_every` jobs."""

    def __init__(self, workers: int, recycle_every: int, preload: tuple[str, ...] = ()):
        if workers < 1 or recycle_every < 1:
            raise ValueError("LocalExecutor: workers and recycle_every must be >= 1")
        self.workers, self.recycle_every = workers, recycle_every
        self._ctx, self.start_method = worker_context(preload)
        self._slots: list[_Slot] = []
        self._relay = LogRelay()

    def describe(self) -> dict:
        return {"kind": "local", "workers": self.workers, "recycle_every": self.recycle_every, "start_method": self.start_method}

    def _new_slot(self, fn: Callable) -> _Slot:
        return _Slot(self._ctx, fn, self.recycle_every)

    def imap_unordered(self, fn: Callable, jobs: Iterable) -> Iterator[Any]:
        jobs = list(jobs)
        pending = deque(range(len(jobs)))
        try:
            self._slots = [self._new_slot(fn) for _ in range(min(self.workers, len(jobs)))]
            while True:
                for i, slot in enumerate(self._slots):
                    if slot.index is not None or not pending:
                        continue
                    if not slot.usable:  # recycled after its jobs, or gone
                        slot.stop()
                        slot = self._slots[i] = self._new_slot(fn)
                    index = pending.popleft()
                    try:
                        slot.conn.send((index, jobs[index]))
                        slot.index = index
                    except OSError:  # died before taking the job: give it to a fresh worker
                        pending.appendleft(index)
                        slot.served = slot.limit
                busy = [slot for slot in self._slots if slot.index is not None]
                if not busy:
                    if pending:
                        continue
                    return
                mp_connection.wait([s.conn for s in busy] + [s.process.sentinel for s in busy])
                for slot in busy:
                    result = self._take(slot, jobs)
                    if result is not _NOTHING:
                        yield self._relay.unwrap(result)
        finally:
            self.close()

    @staticmethod
    def _take(slot: _Slot, jobs: list) -> Any:
        """The slot's result if it has one, a JobFailed if its worker died, else _NOTHING."""
        job = jobs[slot.index]
        if slot.conn.poll():
            try:
                _, result = slot.conn.recv()
            except (EOFError, OSError):
                result = None
            else:
                slot.index = None
                slot.served += 1
                return result
        elif slot.process.is_alive():
            return _NOTHING
        slot.process.join(5.0)
        code = slot.process.exitcode
        slot.index = None
        slot.served = slot.limit
        return JobFailed(job, f"worker process died (exit code {code})")

    def close(self) -> None:
        slots, self._slots = self._slots, []
        for slot in slots:
            slot.stop()

    def __enter__(self):
        return self

    def __exit__(self, *exc_info) -> None:
        self.close()

# ------------------------------------------------------------------------------------ ray ---
def import_ray():
    """The `ray` module, or a one-line HarnessError naming the extra that installs it."""
    try:
        import ray
    except ImportError:
        raise HarnessError(f"--executor ray: Ray is not installed; install the ray extra: {RAY_EXTRA}") from None
    return ray


class RayExecutor:
    """Ray tasks, at most `workers` in flight, each worker process recycled every `recycle_every`
    tasks. Starts a local Ray (or connects to `address`) when made; `close()` shuts down what it
    started."""

    def __init__(self, workers: int | None, address: str | None, recycle_every: int):
        ray = import_ray()
        self._ray = ray
        self.address, self.recycle_every = address, recycle_every
        self._temp_dir: str | None = None
        self._started = False
        if not ray.is_initialized():
            options = {"log_to_driver": False, "logging_level": logging.WARNING}
            if address:
                try:
                    ray.init(address=address, **options)
                except ConnectionError as exc:
                    raise HarnessError(f"--ray-address {address}: no Ray cluster answers there ({exc})") from None
            else:
                self._temp_dir = tempfile.mkdtemp(prefix="harness-ray-")
                ray.init(num_cpus=workers or os.cpu_count() or 1, include_dashboard=False, _temp_dir=self._temp_dir, **options)
            self._started = True
        self.workers = workers or max(1, int(ray.cluster_resources().get("CPU", 1)))
        self._task = ray.remote(num_cpus=1, max_calls=recycle_every, max_retries=0)(ray_job)
        self._relay = LogRelay()

    def describe(self) -> dict:
        return {"kind": "ray", "workers": self.workers, "recycle_every": self.recycle_every, "address": self.address}

    def imap_unordered(self, fn: Callable, jobs: Iterable) -> Iterator[Any]:
        ray = self._ray
        pending = deque(jobs)
        running: dict = {}  # ObjectRef -> job
        try:
            while pending or running:
                while pending and len(running) < self.workers:
                    job = pending.popleft()
                    running[self._task.remote(fn, job)] = job
                done, _ = ray.wait(list(running), num_returns=1)
                for ref in done:
                    job = running.pop(ref)
                    try:
                        result = ray.get(ref)
                    except ray.exceptions.RayError as exc:  # the worker died, or Ray lost the task
                        reason = str(exc).strip().splitlines()[0] if str(exc).strip() else ""
                        yield JobFailed(job, f"worker process died ({exc.__class__.__name__}: {reason})")
                    else:
                        yield self._relay.unwrap(result)
        finally:
            for ref in running:
                ray.cancel(ref, force=True)

    def close(self) -> None:
        if self._started:
            self._ray.shutdown()
            self._started = False
        if self._temp_dir is not None:
            shutil.rmtree(self._temp_dir, ignore_errors=True)
            self._temp_dir = None

    def __enter__(self):
        return self

    def __exit__(self, *exc_info) -> None:
        self.close()


EXECUTORS = ("local", "ray")


def make_executor(kind: str, workers: int, address: str | None, recycle_every: int, jobs: int, preload: tuple[str, ...] = ()) -> Executor:
    """The executor for `--executor KIND` and `jobs` jobs: local with one worker (or one job) runs in
    this process."""
    if kind == "ray":
        return RayExecutor(workers, address, recycle_every)
    if kind != "local":
        raise HarnessError(f"--executor {kind}: expected one of {', '.join(EXECUTORS)}")
    if address:
        raise HarnessError("--ray-address: only with --executor ray")
    if workers == 1 or jobs <= 1:
        return SerialExecutor()
    return LocalExecutor(min(workers, jobs), recycle_every, preload)
