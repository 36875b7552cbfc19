"""A user's controller, defined in this file, run in a batch beside NC with no edit to harness/:
reached by its dotted path through PYTHONPATH, in worker processes, paired with NC."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pytest

from harness.config.load import load_experiment
from harness.experiment.batch import run_batch

pytestmark = pytest.mark.sim
ROOT = Path(__file__).resolve().parents[2]
HERE = Path(__file__).resolve().parent


class Stiff:
    """The lateral serpenoid at a fixed amplitude, deaf to the torque readings."""

    version = "1"

    def __init__(self, config, robot):
        lateral = config.controller.lateral
        self.amp, self.eta, self.omega = lateral.nominal_amplitude_rad, lateral.spatial_frequency, lateral.temporal_frequency_rad_s
        self.joints = np.array(robot.lateral_joints)
        self.s = np.linspace(0.0, 1.0, robot.n_joints)[self.joints]
        self.theta, self.dt = np.zeros(robot.n_joints), robot.dt

    def step(self, sensed):
        assert sensed.q.shape == sensed.tau.shape == self.theta.shape
        self.theta[self.joints] = self.amp * np.sin(self.eta * self.s - self.omega * (sensed.t + self.dt))
        return self.theta.copy()


class Broken:
    version = "1"

    def __init__(self, config, robot):
        self.n = robot.n_joints

    def step(self, sensed):
        return np.full(self.n - 1, 0.1)


NAME = f"{Path(__file__).stem}:Stiff"


def test_a_user_controller_runs_beside_nc_and_pairs_with_it(tmp_path, cache_dir, monkeypatch):
    monkeypatch.setenv("PYTHONPATH", str(HERE))
    monkeypatch.chdir(tmp_path)
    cfg = load_experiment(ROOT / "configs" / "flat.yaml", [
        f"controllers=[NC, '{NAME}']", "trial.duration_s=3.0", "trial.settle_s=0.3", "trial.poses=2", "trial.repeats=1",
        "controller.calibration.duration_s=4.0", "controller.calibration.transient_s=1.0",
    ])  # fmt: skip
    out = tmp_path / "run"
    assert run_batch(cfg, out, workers=2, video=False, cache_dir=cache_dir, plots=True) == 0
    rows = list(csv.DictReader(open(out / "trials.csv", newline="")))
    mine = [r for r in rows if r["controller"] == NAME]
    assert len(mine) == 2 and all(r["status"] == "ok" for r in rows)
    assert {r["trial_id"] for r in mine} == {"test_user_controller_Stiff_p00_r00", "test_user_controller_Stiff_p01_r00"}
    assert all(float(r["velocity_bl_per_min"]) > 0.5 for r in mine)  # it crawls
    assert f"| {NAME} |" in (out / "summary.md").read_text()
    paired = {r["controller"]: r for r in csv.DictReader(open(out / "summary.csv", newline=""))}
    assert paired[NAME]["reference"] == "NC" and paired[NAME]["paired_n"] == "2"
    record = json.loads((out / "trials" / "test_user_controller_Stiff_p00_r00" / "trial.json").read_text())
    nc = json.loads((out / "trials" / "NC_p00_r00" / "trial.json").read_text())
    assert record["seeds"] == nc["seeds"] and record["pose_record"] == nc["pose_record"]  # the same pose and jitter
    assert not (out / "trials" / "test_user_controller_Stiff_p00_r00" / "absition.png").exists()
    # a stiff serpenoid at A0 is NC on flat ground up to the law's own arithmetic
    assert abs(float(mine[0]["velocity_bl_per_min"]) - float(next(r for r in rows if r["trial_id"] == "NC_p00_r00")["velocity_bl_per_min"])) < 0.05


def test_a_controller_that_returns_the_wrong_shape_fails_its_trial(tmp_path, cache_dir, monkeypatch):
    monkeypatch.setenv("PYTHONPATH", str(HERE))
    monkeypatch.chdir(tmp_path)
    name = f"{Path(__file__).stem}:Broken"
    cfg = load_experiment(ROOT / "configs" / "flat.yaml", [
        f"controllers=[NC, '{name}']", "trial.duration_s=1.0", "trial.settle_s=0.3",
        "controller.calibration.duration_s=4.0", "controller.calibration.transient_s=1.0",
    ])  # fmt: skip
    out = tmp_path / "run"
    assert run_batch(cfg, out, workers=2, video=False, cache_dir=cache_dir, plots=False) == 1
    record = json.loads((out / "trials" / "test_user_controller_Broken_p00_r00" / "trial.json").read_text())
    assert record["status"] == "failed" and "step returned (15,) set-points, need 16 finite numbers" in record["reason"]


def test_the_readme_controller_runs_against_nc_from_a_folder_outside_the_repository(tmp_path, cache_dir):
    import re
    import subprocess
    import sys

    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    section = readme[readme.index("## Your own controller") :]
    code = re.search(r"```python\n(.*?)```", section, re.S).group(1)
    command = re.search(r'\n    (harness run configs/flat.yaml --set "controllers=\[NC, (\w+):(\w+)\]")\n', section)
    module, cls = command.group(2), command.group(3)
    (tmp_path / f"{module}.py").write_text(code)
    argv = [sys.executable, "-m", "harness", "--cache-dir", str(cache_dir), "run", str(ROOT / "configs" / "flat.yaml"),
            "--set", f"controllers=[NC, {module}:{cls}]", "--set", "trial.duration_s=3", "--set", "trial.poses=2",
            "--out", str(tmp_path / "run"), "--no-report", "--no-video", "--workers", "2"]  # fmt: skip
    proc = subprocess.run(argv, cwd=tmp_path, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-2000:]
    paired = {r["controller"]: r for r in csv.DictReader(open(tmp_path / "run" / "summary.csv", newline=""))}
    assert paired[f"{module}:{cls}"]["reference"] == "NC" and int(paired[f"{module}:{cls}"]["paired_n"]) == 2
    # the folder's tables rebuild where the module is not: they need no plug-in
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    table = subprocess.run([sys.executable, "-m", "harness", "table", str(tmp_path / "run"), "--no-plot"], cwd=elsewhere,
                           capture_output=True, text=True, timeout=300)  # fmt: skip
    assert table.returncode == 0, table.stderr[-2000:]
