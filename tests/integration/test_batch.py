"""Trials, batches and results end to end (small piles, seconds of simulated time)."""

from __future__ import annotations

import csv
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import yaml

from harness.experiment.batch import plan_trials, run_batch
from harness.commands.cli import main
from harness.config.load import load_experiment
from harness.experiment.plan import RECORD_VERSION
from harness.experiment.tables import TRIAL_COLUMNS

pytestmark = pytest.mark.sim
ROOT = Path(__file__).resolve().parents[2]
SMALL = [
    "world.rocks=15",
    "world.region_m=[1.5, 1.5]",
    "world.radius_m=[0.05, 0.1]",
    "world.layers=1.0",
    "trial.duration_s=2.0",
    "trial.settle_s=0.3",
    "trial.poses=1",
    "trial.repeats=2",
    "controllers=[NC, DS]",
    "controller.calibration.duration_s=4.0",
    "controller.calibration.transient_s=1.0",
]


def small_config(tmp_path: Path, extra=()):
    return load_experiment(ROOT / "configs" / "rock_pile.yaml", SMALL + list(extra))


@pytest.fixture(scope="module")
def first_batch(tmp_path_factory, cache_dir):
    out = tmp_path_factory.mktemp("batch") / "run"
    cfg = load_experiment(ROOT / "configs" / "rock_pile.yaml", SMALL)
    code = run_batch(cfg, out, workers=2, video=False, cache_dir=cache_dir, plots=True)
    return cfg, out, code


def _timeseries(path: Path) -> dict:
    with np.load(path) as data:
        return {k: data[k] for k in data.files}


def test_end_to_end_outputs(first_batch):
    cfg, out, code = first_batch
    assert code == 0
    for name in ("config.resolved.yaml", "manifest.json", "trials.csv", "summary.csv", "summary.md", "fig5_velocity.png"):
        assert (out / name).is_file(), name
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["record_version"] == RECORD_VERSION
    for key in ("git_commit", "versions", "host", "started", "finished", "trials", "friction_offsets"):
        assert key in manifest
    assert manifest["trials"]["planned"] == 4 and manifest["trials"]["ok"] == 4
    assert load_experiment(out / "config.resolved.yaml") == cfg
    with open(out / "trials.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 4 and list(rows[0]) == TRIAL_COLUMNS
    assert {r["controller"] for r in rows} == {"NC", "DS"}
    for row in rows:
        assert row["status"] == "ok"
        assert float(row["duration_s"]) == pytest.approx(2.0)
        assert np.isfinite(float(row["velocity_bl_per_min"]))
        trial = out / "trials" / row["trial_id"]
        record = json.loads((trial / "trial.json").read_text())
        for key in ("config_hash", "seeds", "pose_record", "metrics", "status", "error", "friction_offset_rad"):
            assert key in record
        ts = _timeseries(trial / "timeseries.npz")
        steps = len(ts["t"])
        assert steps == int(round(2.0 * cfg.trial.control_rate_hz)) + 1
        assert ts["centroid"].shape == (steps, 3)
        assert ts["q"].shape == ts["tau_ext"].shape == (steps, cfg.snake.modules)
        for plane in ("lateral", "dorsal"):
            for field in ("amp", "absition", "mode", "window_id"):
                assert ts[f"{plane}_{field}"].shape[0] == steps
        assert (trial / "absition.png").is_file()
    summary = list(csv.reader(open(out / "summary.csv")))
    assert summary[0][:3] == ["controller", "pose_0", "mean"]
    assert [r[0] for r in summary[1:]] == ["NC", "DS"]
    assert "| NC |" in (out / "summary.md").read_text()


def test_same_config_same_results_whatever_the_workers(first_batch, tmp_path, cache_dir):
    cfg, out, _ = first_batch
    again = tmp_path / "again"
    assert run_batch(cfg, again, workers=1, video=False, cache_dir=cache_dir, plots=False) == 0
    for spec in plan_trials(cfg, video=False):
        a = json.loads((out / "trials" / spec.trial_id / "trial.json").read_text())
        b = json.loads((again / "trials" / spec.trial_id / "trial.json").read_text())
        for key in ("displacement_m", "velocity_bl_per_min", "path_length_m", "lateral_switches"):
            assert a["metrics"][key] == b["metrics"][key]
        ts_a = _timeseries(out / "trials" / spec.trial_id / "timeseries.npz")
        ts_b = _timeseries(again / "trials" / spec.trial_id / "timeseries.npz")
        for key in ts_a:
            np.testing.assert_array_equal(ts_a[key], ts_b[key], err_msg=key)


def test_repeats_of_one_pose_differ(first_batch):
    _, out, _ = first_batch
    a = _timeseries(out / "trials" / "NC_p00_r00" / "timeseries.npz")
    b = _timeseries(out / "trials" / "NC_p00_r01" / "timeseries.npz")
    assert not np.array_equal(a["centroid"], b["centroid"])
    ra = json.loads((out / "trials" / "NC_p00_r00" / "trial.json").read_text())
    rb = json.loads((out / "trials" / "NC_p00_r01" / "trial.json").read_text())
    assert ra["world_seed"] == rb["world_seed"]
    assert abs(ra["pose_record"]["base_heading"] - rb["pose_record"]["base_heading"]) < 1e-12


def test_resume_skips_finished_trials(first_batch, cache_dir):
    cfg, out, _ = first_batch
    before = {p: p.stat().st_mtime_ns for p in out.glob("trials/*/trial.json")}
    assert run_batch(cfg, out, workers=2, video=False, cache_dir=cache_dir, plots=False) == 0
    after = {p: p.stat().st_mtime_ns for p in out.glob("trials/*/trial.json")}
    assert before == after


def test_failed_trials_are_recorded_and_the_batch_goes_on(tmp_path, cache_dir, monkeypatch):
    cfg = small_config(tmp_path, ["trial.max_link_speed_m_s=0.001", "trial.launch_window_s=0.05"])
    import harness.experiment.batch as batch_module

    original = batch_module.run_trial

    def explode_one(cfg, controller, pose, seeds, *args, **kwargs):
        if controller == "DS" and seeds.repeat_key[2] == 1:
            raise RuntimeError("injected")
        return original(cfg, controller, pose, seeds, *args, **kwargs)

    monkeypatch.setattr(batch_module, "run_trial", explode_one)
    out = tmp_path / "failing"
    code = run_batch(cfg, out, workers=1, video=False, cache_dir=cache_dir, plots=False)
    assert code == 1
    records = {p.parent.name: json.loads(p.read_text()) for p in out.glob("trials/*/trial.json")}
    assert len(records) == 4
    assert records["DS_p00_r01"]["status"] == "failed"
    assert "exception: RuntimeError: injected" in records["DS_p00_r01"]["reason"]
    assert "Traceback" in records["DS_p00_r01"]["error"]
    unstable = [r for k, r in records.items() if k != "DS_p00_r01"]
    assert all(r["status"] == "failed" and "link launched" in r["reason"] for r in unstable)
    assert all((out / "trials" / k / "timeseries.npz").exists() for k in records if k != "DS_p00_r01")
    rows = list(csv.DictReader(open(out / "trials.csv")))
    assert sorted(r["status"] for r in rows) == ["failed"] * 4


def test_killed_batch_resumes_without_duplicates(tmp_path, cache_dir):
    cfg_path = tmp_path / "exp.yaml"
    data = yaml.safe_load((ROOT / "configs" / "rock_pile.yaml").read_text())
    data["world"]["file"] = str(ROOT / "worlds" / "rock_pile.yaml")
    cfg_path.write_text(yaml.safe_dump(data))
    overrides = [a for s in SMALL if not s.startswith("trial.repeats") for a in ("--set", s)]
    overrides += ["--set", "trial.repeats=4", "--set", "trial.duration_s=3.0"]
    out = tmp_path / "killed"
    cmd = [sys.executable, "-m", "harness", "--cache-dir", str(cache_dir), "run", str(cfg_path), "--out", str(out), "--workers", "2", "--no-video", "--no-trial-plots", *overrides]
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, env=env, start_new_session=True)
    deadline = time.time() + 240
    while time.time() < deadline and len(list(out.glob("trials/*/trial.json"))) < 2:
        time.sleep(0.2)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    finished = {p.parent.name: p.stat().st_mtime_ns for p in out.glob("trials/*/trial.json")}
    assert 2 <= len(finished) < 8, "the kill must land mid-batch"
    for path in out.glob("trials/*/trial.json"):
        json.loads(path.read_text())  # complete, parseable records only
    done = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=600)
    assert done.returncode == 0, done.stderr[-2000:]
    records = list(out.glob("trials/*/trial.json"))
    assert len(records) == 8
    for name, mtime in finished.items():
        assert (out / "trials" / name / "trial.json").stat().st_mtime_ns == mtime, f"{name} was redone"
    assert not list(out.rglob("*.tmp")), "temporary files left behind"
    rows = list(csv.DictReader(open(out / "trials.csv")))
    assert len(rows) == 8 and len({r["trial_id"] for r in rows}) == 8


def test_table_regenerates_from_trials_csv_alone(first_batch, tmp_path, capsys):
    import shutil

    _, out, _ = first_batch
    copy = tmp_path / "copy"
    copy.mkdir()
    for name in ("trials.csv", "config.resolved.yaml"):
        shutil.copy(out / name, copy / name)
    assert main(["table", str(copy), "--no-plot"]) == 0
    printed = capsys.readouterr().out
    assert (copy / "summary.csv").read_text() == (out / "summary.csv").read_text()
    assert "| DS |" in printed


def test_run_cli_bad_input_is_one_line(tmp_path, capsys):
    assert main(["run", str(ROOT / "configs" / "flat.yaml"), "--set", "trial.poses=0", "--out", str(tmp_path / "x")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.endswith("trial.poses: must be >= 1 (got 0)") and "\n" not in err
    assert not (tmp_path / "x").exists()


def test_a_different_config_does_not_overwrite_finished_trials(first_batch, cache_dir, capsys):
    _, out, _ = first_batch
    before = {p: p.stat().st_mtime_ns for p in out.glob("trials/*/trial.json")}
    code = main(["--cache-dir", str(cache_dir), "run", str(ROOT / "configs" / "rock_pile.yaml"), "--out", str(out), "--no-video",
                 *[a for s in SMALL for a in ("--set", s)], "--set", "snake.skin.friction=0.5"])  # fmt: skip
    err = capsys.readouterr().err.strip()
    assert code == 2 and "holds trials of a different config (snake.skin.friction changed)" in err
    assert before == {p: p.stat().st_mtime_ns for p in out.glob("trials/*/trial.json")}


def test_impossible_world_writes_nothing(tmp_path, capsys):
    out = tmp_path / "never"
    code = main(["--cache-dir", str(tmp_path / "cache"), "run", str(ROOT / "configs" / "peg_array.yaml"), "--out", str(out),
                 "--set", "world.density_per_m2=500"])  # fmt: skip
    err = capsys.readouterr().err.strip()
    assert code == 2 and "world.density_per_m2:" in err and "\n" not in err
    assert not out.exists()
