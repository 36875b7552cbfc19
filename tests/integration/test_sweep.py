"""A 2 x 2 sweep on flat ground end to end (2 s trials): local workers and a two-node Ray cluster
(`--ray-address`, both nodes on this machine) give the same numbers and time series, a killed shard resumes without redoing a trial, a second run of a
shard that is running is refused, and two shards into one folder equal the unsharded sweep.

The runs are shared between the tests (module fixtures): one local sweep, one Ray sweep, and
one sharded sweep (shard 0 killed and resumed, then shard 1)."""

from __future__ import annotations

import csv
import io
import json
import logging
import math
import os
import platform
import signal
import subprocess
import sys
import time
from collections import Counter
from pathlib import Path

import numpy as np
import pytest

from harness.commands.cli import main
from harness.experiment.batch import RECYCLE_EVERY
from harness.experiment.executors import JobFailed
from harness.experiment.sweep_spec import load_sweep

pytestmark = pytest.mark.sim
ROOT = Path(__file__).resolve().parents[2]
SWEEP = f"""
name: tiny
base: {ROOT / "configs" / "flat.yaml"}
set:
  controllers: [NC, DS]
  trial.duration_s: 2
  trial.settle_s: 0.3
  trial.poses: 2
  trial.repeats: 1
  video.enabled: false
  controller.calibration.duration_s: 4.0
  controller.calibration.transient_s: 1.0
grid:
  controller.lateral.temporal_frequency_rad_s: [1.5, 2.5]
  controller.lateral.stiffness: [4.0, 8.0]
"""
WALL_CLOCK = {"wall_s", "real_time_factor"}
"""trials.csv columns that measure the machine, not the trial."""


@pytest.fixture(scope="module")
def sweep_path(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("sweep") / "tiny.yaml"
    path.write_text(SWEEP)
    return path


def sweep_argv(cache_dir: Path, path: Path, out: Path, *extra: str) -> list[str]:
    return ["--cache-dir", str(cache_dir), "sweep", str(path), "--out", str(out), "--workers", "2", "--no-video", "--no-trial-plots", *extra]


@pytest.fixture(scope="module")
def local_run(sweep_path, cache_dir, tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("local") / "tiny"
    assert main(sweep_argv(cache_dir, sweep_path, out, "--executor", "local")) == 0
    return out


LOOPBACK = {"RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER": "0"}
"""Ray's switch for machines without cluster support: every Ray process (driver, nodes, workers)
then takes 127.0.0.1 as its node address (`ray._private.services.get_node_ip_address`). Without
it Ray uses the machine's interface address, and giving the nodes `node_ip_address` alone still
left the driver looking for the head there."""


@pytest.fixture(scope="module")
def ray_cluster():
    """A two-node Ray cluster on this machine, one CPU per node, all traffic on loopback."""
    pytest.importorskip("ray")
    from ray._private import ray_constants
    from ray.cluster_utils import Cluster

    saved = {k: os.environ.get(k) for k in LOOPBACK}
    os.environ.update(LOOPBACK)  # for the node and worker processes
    saved_constant = ray_constants.ENABLE_RAY_CLUSTER
    ray_constants.ENABLE_RAY_CLUSTER = False  # this process read the variable when it imported Ray
    cluster = Cluster(initialize_head=True, head_node_args={"num_cpus": 1, "include_dashboard": False, "node_ip_address": "127.0.0.1"})
    try:
        cluster.add_node(num_cpus=1, node_ip_address="127.0.0.1")
        cluster.wait_for_nodes()
        assert cluster.address.startswith("127.0.0.1:")
        yield cluster
    finally:
        cluster.shutdown()
        ray_constants.ENABLE_RAY_CLUSTER = saved_constant
        for key, value in saved.items():
            if value is None:
                os.environ.pop(key, None)
            else:
                os.environ[key] = value


@pytest.fixture(scope="module")
def ray_run(sweep_path, cache_dir, ray_cluster, tmp_path_factory) -> Path:
    """The sweep through the command line on the two-node cluster (`--ray-address`)."""
    out = tmp_path_factory.mktemp("ray") / "tiny"
    assert main(sweep_argv(cache_dir, sweep_path, out, "--executor", "ray", "--ray-address", ray_cluster.address)) == 0
    return out


@pytest.fixture(scope="module")
def ray_executor(ray_cluster, ray_run):
    """An executor on the same cluster (after the sweep, which connects and disconnects itself)."""
    from harness.experiment.executors import RayExecutor

    executor = RayExecutor(workers=None, address=ray_cluster.address, recycle_every=RECYCLE_EVERY)
    yield executor
    executor.close()


def _trial_files(out: Path) -> dict[str, int]:
    return {str(p.relative_to(out)): p.stat().st_mtime_ns for p in out.glob("points/*/trials/*/trial.json")}


@pytest.fixture(scope="module")
def shard_run(sweep_path, cache_dir, tmp_path_factory):
    """Shard 0/2 in a subprocess; a second shard 0/2 while it holds the lock; SIGKILL after two
    trials; shard 0/2 again (stale lock, resume); then shard 1/2. Returns what each step saw."""
    out = tmp_path_factory.mktemp("shards") / "tiny"
    argv = sweep_argv(cache_dir, sweep_path, out, "--shard", "0/2")
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    proc = subprocess.Popen([sys.executable, "-m", "harness", *argv], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                            env=env, start_new_session=True)  # fmt: skip
    lock = out / ".lock.shard-0-of-2"
    seen = {"pid": proc.pid}
    try:
        deadline = time.time() + 300
        while time.time() < deadline and not lock.exists() and proc.poll() is None:
            time.sleep(0.1)
        assert lock.exists(), "the first run never took its lock"
        seen["second"] = _run_captured(argv)
        while time.time() < deadline and len(_trial_files(out)) < 2 and proc.poll() is None:
            time.sleep(0.1)
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
    seen["killed_with"] = _trial_files(out)
    seen["lock_left"] = lock.exists()
    seen["resumed"] = _run_captured(argv)
    seen["after_resume"] = _trial_files(out)
    seen["other_shard"] = _run_captured(sweep_argv(cache_dir, sweep_path, out, "--shard", "1/2"))
    return out, seen


def _run_captured(argv: list[str]) -> dict:
    """main(argv) with its stderr and its log records as text."""
    stream = io.StringIO()
    handler = logging.StreamHandler(stream)
    root = logging.getLogger()
    root.addHandler(handler)
    old_err, sys.stderr = sys.stderr, stream
    try:
        code = main(argv)
    finally:
        sys.stderr = old_err
        root.removeHandler(handler)
    return {"code": code, "err": stream.getvalue()}


def _trials_csv(out: Path) -> list[dict]:
    with open(out / "trials.csv", newline="") as f:
        return [{k: v for k, v in row.items() if k not in WALL_CLOCK} for row in csv.DictReader(f)]


def _assert_same_trials(a: Path, b: Path) -> None:
    rows_a, rows_b = _trials_csv(a), _trials_csv(b)
    assert len(rows_a) == 16 and rows_a == rows_b
    assert all(r["status"] == "ok" for r in rows_a)
    assert (a / "points.csv").read_bytes() == (b / "points.csv").read_bytes()
    for ts in sorted(a.glob("points/*/trials/*/timeseries.npz")):
        with np.load(ts) as x, np.load(b / ts.relative_to(a)) as y:
            assert x.files == y.files
            for key in x.files:
                np.testing.assert_array_equal(x[key], y[key], err_msg=f"{ts.relative_to(a)}: {key}")


def test_local_sweep_writes_the_sweep_and_point_folders(local_run, sweep_path):
    out = local_run
    for name in ("sweep.resolved.yaml", "manifest.json", "points.csv", "trials.csv", "summary.md", "sweep_diff.png"):
        assert (out / name).is_file(), name
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["executor"]["kind"] == "local" and manifest["executor"]["start_method"] == "forkserver" and manifest["trials"]["planned"] == 16 and manifest["trials"]["ok"] == 16
    sweep = load_sweep(sweep_path)
    points = {r["point_id"] for r in csv.DictReader(open(out / "points.csv"))}
    assert points == {p.point_id for p in sweep.points}
    for point in sweep.points:
        folder = out / "points" / point.point_id
        for name in ("config.resolved.yaml", "manifest.json", "trials.csv", "summary.csv", "summary.md", "fig5_velocity.png"):
            assert (folder / name).is_file(), f"{point.point_id}/{name}"
        assert len(list(folder.glob("trials/*/timeseries.npz"))) == 4
    records = [json.loads(p.read_text()) for p in out.glob("points/*/trials/*/trial.json")]
    per_worker = Counter(r["pid"] for r in records)
    assert max(per_worker.values()) <= RECYCLE_EVERY and len(per_worker) >= 16 / RECYCLE_EVERY


def test_a_point_folder_is_a_normal_results_folder(local_run, capsys):
    folder = next((local_run / "points").iterdir())
    before = (folder / "summary.csv").read_bytes()
    assert main(["table", str(folder), "--no-plot"]) == 0
    assert "| DS |" in capsys.readouterr().out
    assert (folder / "summary.csv").read_bytes() == before


def test_ray_gives_the_local_numbers_and_time_series(local_run, ray_run):
    _assert_same_trials(local_run, ray_run)
    manifest = json.loads((ray_run / "manifest.json").read_text())
    assert manifest["executor"]["kind"] == "ray"
    records = [json.loads(p.read_text()) for p in ray_run.glob("points/*/trials/*/trial.json")]
    per_worker = Counter(r["pid"] for r in records)
    assert max(per_worker.values()) <= RECYCLE_EVERY, "Ray workers are recycled"
    per_node = Counter(r["node"] for r in records)
    assert len(per_node) == 2 and None not in per_node, f"both nodes ran trials: {per_node}"
    assert {json.loads(p.read_text())["node"] for p in local_run.glob("points/*/trials/*/trial.json")} == {None}


def test_the_ray_executor_isolates_a_raising_job_and_a_dead_worker(ray_executor):
    results = list(ray_executor.imap_unordered(math.sqrt, [4.0, -1.0, 9.0]))
    assert sorted(r for r in results if not isinstance(r, JobFailed)) == [2.0, 3.0]
    failed = [r for r in results if isinstance(r, JobFailed)]
    assert len(failed) == 1 and failed[0].job == -1.0 and failed[0].reason == "exception: ValueError: math domain error"
    died = list(ray_executor.imap_unordered(os._exit, [5]))
    assert len(died) == 1 and isinstance(died[0], JobFailed) and died[0].reason.startswith("worker process died")
    assert list(ray_executor.imap_unordered(math.sqrt, [16.0])) == [4.0], "the executor goes on"


def test_a_second_run_of_a_running_shard_is_refused(shard_run):
    _, seen = shard_run
    second = seen["second"]
    lines = [line for line in second["err"].splitlines() if line.startswith("harness: ")]
    assert second["code"] == 2 and len(lines) == 1
    assert f"in use by pid {seen['pid']} on host {platform.node()}" in lines[0]


def test_a_killed_shard_resumes_without_redoing_a_finished_trial(shard_run):
    _, seen = shard_run
    killed = seen["killed_with"]
    assert 2 <= len(killed) < 8, "the kill must land mid-shard"
    assert seen["lock_left"], "SIGKILL leaves the lock behind"
    assert seen["resumed"]["code"] == 0
    assert "taking over the stale lock" in seen["resumed"]["err"]
    after = seen["after_resume"]
    assert len(after) == 8
    for name, mtime in killed.items():
        assert after[name] == mtime, f"{name} was redone"


def test_two_shards_in_one_folder_equal_the_unsharded_sweep(local_run, shard_run):
    out, seen = shard_run
    assert seen["other_shard"]["code"] == 0
    _assert_same_trials(local_run, out)
    assert (local_run / "summary.md").read_bytes() == (out / "summary.md").read_bytes()
    for shard in ("shard-0-of-2", "shard-1-of-2"):
        manifest = json.loads((out / f"manifest.{shard}.json").read_text())
        assert manifest["shard"]["count"] == 2 and manifest["trials"]["planned"] == 8
        assert not (out / f".lock.{shard}").exists()
    assert not (out / "manifest.json").exists()
