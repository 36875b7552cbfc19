"""A pooled video run on a machine where no EGL context can be made: one warning, in the user's
terminal, names the Debian packages and what the fallback costs, however many trials fall back."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from harness.core.bullet import RENDERER_TINY

pytestmark = pytest.mark.sim
ROOT = Path(__file__).resolve().parents[2]
RUN = [
    "trial.duration_s=1",
    "controllers=[NC, DS]",
    "video.enabled=true",
    "trial.poses=2",
    "trial.repeats=1",
    "trial.settle_s=0.2",
    "controller.calibration.duration_s=3.0",
    "controller.calibration.transient_s=1.0",
]


def test_a_forced_egl_failure_warns_once_naming_the_packages(tmp_path: Path, cache_dir: Path) -> None:
    env = dict(os.environ, __EGL_VENDOR_LIBRARY_FILENAMES=str(tmp_path / "no-vendor.json"))
    argv = [sys.executable, "-m", "harness", "--cache-dir", str(cache_dir), "run", str(ROOT / "configs" / "flat.yaml"),
            "--out", str(tmp_path / "run"), "--workers", "2", "--no-report"]  # fmt: skip
    done = subprocess.run(argv + [a for s in RUN for a in ("--set", s)], env=env, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr
    lines = [line for line in done.stderr.splitlines() if "libegl1 libgl1-mesa-dri" in line]
    assert len(lines) == 1, done.stderr
    assert "TinyRenderer" in lines[0] and "10x" in lines[0]
    records = sorted((tmp_path / "run" / "trials").glob("*/trial.json"))
    assert len(records) == 4
    assert {json.loads(r.read_text())["video"]["renderer"] for r in records} == {RENDERER_TINY}
