"""`harness run` interrupted: Ctrl-C stops it with one line and no worker noise; SIGKILL leaves
no half-written file under a final name. Small flat runs in a subprocess, friction offsets
pinned so nothing is calibrated."""

from __future__ import annotations

import json
import logging
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import cv2
import numpy as np
import psutil
import pytest
import yaml

from harness.commands.cli import main
from harness.experiment import progress as progress_mod

pytestmark = pytest.mark.sim
ROOT = Path(__file__).resolve().parents[2]
FLAT = [
    "trial.settle_s=0.2",
    "controllers=[NC, DS]",
    "controller.lateral.friction_offset_rad=0.0",
    "controller.dorsal.friction_offset_rad=0.0",
]


def _command(out: Path, cache_dir: Path, workers: int, duration_s: float, repeats: int) -> list[str]:
    sets = FLAT + [f"trial.duration_s={duration_s}", "trial.poses=1", f"trial.repeats={repeats}"]
    return [
        sys.executable, "-m", "harness", "--cache-dir", str(cache_dir), "run", str(ROOT / "configs" / "flat.yaml"),
        "--out", str(out), "--workers", str(workers), "--no-video", *[a for s in sets for a in ("--set", s)],
    ]  # fmt: skip


def _start(cmd: list[str], default_sigint=None) -> subprocess.Popen:
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    # A session of its own: the signal goes to the whole process group, as a terminal's Ctrl-C does.
    return subprocess.Popen(
        cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env, start_new_session=True, preexec_fn=default_sigint,
    )  # fmt: skip


def _wait_for(predicate, timeout_s: float = 300.0) -> bool:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if predicate():
            return True
        time.sleep(0.2)
    return False


def test_ctrl_c_stops_the_pool_with_one_line(tmp_path, cache_dir, default_sigint):
    out = tmp_path / "run"
    proc = _start(_command(out, cache_dir, workers=2, duration_s=30.0, repeats=2), default_sigint)
    # Both workers are inside a trial once both trial folders exist (made after the initializer).
    started = _wait_for(lambda: len(list(out.glob("trials/*"))) >= 2 or proc.poll() is not None)
    assert started and proc.poll() is None, "the run ended before it could be interrupted"
    workers = _workers(proc.pid)
    assert len(workers) == 2
    descendants = psutil.Process(proc.pid).children(recursive=True)  # workers and the fork server
    # A terminal's Ctrl-C reaches every process of the group, the workers possibly first: they
    # must ignore it (else each prints "Process SpawnPoolWorker-N:" and a traceback) ...
    for worker in workers:
        os.kill(worker.pid, signal.SIGINT)
    time.sleep(1.0)
    assert all(w.is_running() and w.status() != psutil.STATUS_ZOMBIE for w in workers)
    # ... and the parent stops the pool.
    os.killpg(proc.pid, signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err
    assert "Traceback" not in err and "SpawnPoolWorker" not in err and "KeyboardInterrupt" not in err, err
    assert err.strip().splitlines()[-1] == "harness: interrupted; finished trials are kept, rerun to resume"
    assert not list(out.rglob(".*.tmp"))
    assert _wait_for(lambda: not any(p.is_running() and p.status() != psutil.STATUS_ZOMBIE for p in descendants), 30.0)


def _workers(pid: int) -> list[psutil.Process]:
    """The run's worker processes: spawned interpreters, or forks of its fork server (whose
    parent is the run itself, theirs the server)."""
    workers = []
    for child in psutil.Process(pid).children(recursive=True):
        cmdline = " ".join(child.cmdline())
        if "spawn_main" in cmdline or ("forkserver" in cmdline and child.ppid() != pid):
            workers.append(child)
    return workers


def test_sigkill_leaves_no_partial_file(tmp_path, cache_dir):
    out = tmp_path / "run"
    proc = _start(_command(out, cache_dir, workers=1, duration_s=1.0, repeats=6))
    landed = _wait_for(lambda: len(list(out.glob("trials/*/trial.json"))) >= 2 or proc.poll() is not None)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.communicate(timeout=60)
    assert landed and 2 <= len(list(out.glob("trials/*/trial.json"))) < 12, "the kill must land mid-batch"
    checked = 0
    for path in sorted(p for p in out.rglob("*") if p.is_file()):
        if path.name.startswith("."):  # a temporary of core.atomic: never under a final name
            continue
        if path.suffix == ".json":
            assert isinstance(json.loads(path.read_text()), dict), path
        elif path.suffix == ".npz":
            with np.load(path) as data:
                assert all(data[k].size >= 0 for k in data.files) and data.files, path
        elif path.suffix == ".png":
            assert cv2.imread(str(path)) is not None, path
        elif path.suffix == ".yaml":
            assert isinstance(yaml.safe_load(path.read_text()), dict), path
        else:
            pytest.fail(f"unexpected file {path}")
        checked += 1
    assert checked >= 2 * 3  # trial.json, timeseries.npz and absition.png of two trials at least


def test_run_reports_trial_progress_and_where_results_are(tmp_path, cache_dir, capsys, caplog, monkeypatch):
    caplog.set_level(logging.INFO)
    monkeypatch.setattr(progress_mod, "LOG_EVERY_S", 0.0)
    out = tmp_path / "run"
    sets = FLAT + ["trial.duration_s=2.0", "trial.poses=1", "trial.repeats=1", "controllers=[NC]"]
    argv = ["--cache-dir", str(cache_dir), "run", str(ROOT / "configs" / "flat.yaml"), "--out", str(out), "--workers", "1",
            "--no-video", "--no-trial-plots", *[a for s in sets for a in ("--set", s)]]  # fmt: skip
    assert main(argv) == 0
    assert capsys.readouterr().out.strip().splitlines()[-2:] == [f"results: {out}", f"report: {out / 'report' / 'index.html'}"]
    assert any(m.startswith("NC_p00_r00: ") and "/2 s simulated" in m for m in caplog.messages)
