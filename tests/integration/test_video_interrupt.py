"""A trial interrupted mid-video (Ctrl-C, a crash, SIGKILL) leaves no half-written video under
the video's final name: what exists there is complete and decodes to the recorded frame count."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import cv2
import pytest

from harness.config.load import load_experiment
from harness.experiment import batch
from harness.experiment.plan import plan_trials
from harness.experiment.video import VideoObserver, partial_path
from harness.sim.calibration import friction_offsets

pytestmark = pytest.mark.sim
ROOT = Path(__file__).resolve().parents[2]
FLAT = [
    "trial.settle_s=0.3",
    "trial.poses=1",
    "trial.repeats=1",
    "controllers=[NC, DS]",
    "controller.calibration.duration_s=4.0",
    "controller.calibration.transient_s=1.0",
    "video.enabled=true",
]


def _frames(path: Path) -> int:
    capture = cv2.VideoCapture(str(path))
    count = 0
    while capture.read()[0]:
        count += 1
    capture.release()
    return count


def _check_videos(out: Path) -> None:
    """No temporary video anywhere; a `video.webm` only with its complete trial record."""
    assert not list(out.rglob(".video.partial*")), "temporary video left behind"
    for video in out.glob("trials/*/video.webm"):
        record = json.loads((video.parent / "trial.json").read_text())
        assert record["video"]["file"] == "video.webm"
        assert _frames(video) == record["video"]["frames"] > 0


def test_keyboard_interrupt_in_the_trial_leaves_no_video(tmp_path, cache_dir, monkeypatch):
    cfg = load_experiment(ROOT / "configs" / "flat.yaml", FLAT + ["trial.duration_s=2.0"])
    spec = plan_trials(cfg, video=True)[0]
    assert spec.video
    offsets = friction_offsets(cfg, cache_dir)
    original = VideoObserver.capture
    seen = {"frames": 0}

    def interrupt_after_five(self, view):
        if seen["frames"] == 5:
            assert partial_path(self.trial_dir / "video.webm").exists()  # mid-video
            raise KeyboardInterrupt
        seen["frames"] += 1
        original(self, view)

    monkeypatch.setattr(VideoObserver, "capture", interrupt_after_five)
    trial_dir = tmp_path / "trial"
    with pytest.raises(KeyboardInterrupt):
        batch.execute_trial(cfg, spec, trial_dir, offsets, cache_dir, plots=False)
    assert seen["frames"] == 5
    assert sorted(p.name for p in trial_dir.iterdir()) == []


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGKILL], ids=["SIGINT", "SIGKILL"])
def test_signalled_run_leaves_no_half_video(tmp_path, cache_dir, sig, default_sigint):
    out = tmp_path / "run"
    overrides = [a for s in FLAT + ["trial.duration_s=30.0"] for a in ("--set", s)]
    cmd = [
        sys.executable, "-m", "harness", "--cache-dir", str(cache_dir), "run", str(ROOT / "configs" / "flat.yaml"),
        "--out", str(out), "--workers", "1", "--no-trial-plots", "--no-report", *overrides,
    ]  # fmt: skip
    proc = subprocess.Popen(
        cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, env=dict(os.environ, PYTHONUNBUFFERED="1"), start_new_session=True,
        preexec_fn=default_sigint,
    )  # fmt: skip
    partial = out / "trials" / "NC_p00_r00" / ".video.partial.webm"
    deadline = time.monotonic() + 300
    while time.monotonic() < deadline and not (partial.exists() and partial.stat().st_size > 2000):
        assert proc.poll() is None, proc.stdout.read().decode()[-2000:]
        time.sleep(0.1)
    assert partial.exists(), "the signal must land mid-video"
    os.killpg(proc.pid, sig)
    output = proc.communicate(timeout=120)[0].decode()
    assert not (out / "trials" / "NC_p00_r00" / "video.webm").exists()
    if sig == signal.SIGINT:
        assert proc.returncode == 130, output[-2000:]
        _check_videos(out)
    else:  # no process is left to clean up: the temporary file stays hidden, the final name is free
        assert proc.returncode == -signal.SIGKILL
        assert not list(out.rglob("video.webm"))
