"""Record versions and world recipes of finished trials: a run never redoes them silently, and
`harness reproduce` says which code can check them. Everything here stops before a simulation."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from harness.config.load import dump_resolved, load_experiment
from harness.core.errors import HarnessError
from harness.experiment.plan import (
    RECORD_VERSION, check_recipe, check_record_versions, config_hash, plan_trials, record_version_of,
)  # fmt: skip
from harness.experiment.tables import provenance_line

ROOT = Path(__file__).resolve().parents[2]
FLAT = ROOT / "configs" / "flat.yaml"
SMALL = ["trial.poses=1", "trial.repeats=2", "controllers=[NC, DS]", "trial.duration_s=2"]


@pytest.fixture
def cfg():
    return load_experiment(FLAT, SMALL)


def _write_trial(folder: Path, cfg, spec, version: int | None, status="ok", recipe=None, with_field=True) -> dict:
    record = {
        "trial_id": spec.trial_id, "controller": spec.controller, "pose": spec.pose, "repeat": spec.repeat,
        "config_hash": config_hash(cfg, spec, version if version is not None else RECORD_VERSION), "status": status,
    }  # fmt: skip
    if with_field and version is not None:
        record["record_version"] = version
    if recipe is not None:
        record["recipe_sha256"] = recipe
    path = folder / "trials" / spec.trial_id / "trial.json"
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(record))
    return record


def test_record_version_from_the_field_or_dated_by_hash(cfg):
    spec = plan_trials(cfg, video=False)[0]
    assert record_version_of({"record_version": 2, "config_hash": "x"}, cfg, spec) == 2
    assert record_version_of({"config_hash": config_hash(cfg, spec, 2)}, cfg, spec) == 2
    assert record_version_of({"config_hash": config_hash(cfg, spec)}, cfg, spec) == RECORD_VERSION
    other = load_experiment(FLAT, [*SMALL, "trial.duration_s=3"])
    assert record_version_of({"config_hash": config_hash(other, spec, 1)}, cfg, spec) is None


def test_every_record_version_is_dated_by_its_hash(cfg):
    spec = plan_trials(cfg, video=False)[0]
    for version in range(1, RECORD_VERSION + 1):
        assert record_version_of({"config_hash": config_hash(cfg, spec, version)}, cfg, spec) == version


def test_failed_trials_of_older_versions_stop_a_run_too_and_each_version_is_counted(cfg, tmp_path):
    specs = plan_trials(cfg, video=False)
    _write_trial(tmp_path, cfg, specs[0], 1, status="failed")  # finished, though failed
    _write_trial(tmp_path, cfg, specs[1], 3)
    _write_trial(tmp_path, cfg, specs[2], 3, with_field=False)
    with pytest.raises(HarnessError, match=r"\(1 at record version 1, 2 at record version 3; this harness"):
        check_record_versions(cfg, tmp_path, specs)


def test_older_finished_trials_stop_a_run(cfg, tmp_path):
    specs = plan_trials(cfg, video=False)
    _write_trial(tmp_path, cfg, specs[0], 2, with_field=False)  # written before trial.json had the field
    _write_trial(tmp_path, cfg, specs[1], 2)
    _write_trial(tmp_path, cfg, specs[2], 1, status="running")  # unfinished: rerun as usual
    with pytest.raises(HarnessError) as err:
        check_record_versions(cfg, tmp_path, specs)
    assert str(err.value) == (
        f"{tmp_path}: holds finished trials of other code (2 at record version 2; this harness writes version "
        f"{RECORD_VERSION}); use --fresh to redo them, or --out for a new folder"
    )


def test_trials_of_this_version_and_other_configs_do_not_stop_a_run(cfg, tmp_path):
    specs = plan_trials(cfg, video=False)
    _write_trial(tmp_path, cfg, specs[0], RECORD_VERSION)
    other = load_experiment(FLAT, [*SMALL, "trial.duration_s=3"])
    _write_trial(tmp_path, other, specs[1], 2, with_field=False)  # another config: check_same_experiment's business
    check_record_versions(cfg, tmp_path, specs)


def test_trials_on_another_recipe_stop_a_run(cfg, tmp_path):
    specs = plan_trials(cfg, video=False)
    _write_trial(tmp_path, cfg, specs[0], RECORD_VERSION, recipe="a" * 64)
    _write_trial(tmp_path, cfg, specs[1], RECORD_VERSION)  # recorded no recipe: nothing to compare
    check_recipe(cfg, tmp_path, specs, {0: "a" * 64})
    with pytest.raises(HarnessError, match=r"1 finished trial\(s\) ran on world recipe aaaaaaaaaaaa\.\.\., this world builds as bbbbbbbbbbbb"):
        check_recipe(cfg, tmp_path, specs, {0: "b" * 64})


def test_provenance_line_names_versions_and_recipes(cfg):
    specs = plan_trials(cfg, video=False)
    rows = [
        {"trial_id": specs[0].trial_id, "record_version": "", "config_hash": config_hash(cfg, specs[0], 2), "recipe_sha256": ""},
        {"trial_id": specs[1].trial_id, "record_version": "3", "recipe_sha256": "c" * 64},
        {"trial_id": "XX_p09_r09", "record_version": "", "config_hash": "?", "recipe_sha256": ""},
        {"trial_id": specs[2].trial_id, "record_version": "", "config_hash": "of another config", "recipe_sha256": ""},
    ]
    assert provenance_line(rows, cfg) == (
        "Trial records: record version 2 (1 trials), 3 (1 trials), unknown (2 trials); "
        "world recipe cccccccccccc... (1 trials), not recorded (3 trials)."
    )


def _snapshot(folder: Path) -> dict:
    return {str(p.relative_to(folder)): (p.read_bytes() if p.is_file() else None, p.stat().st_mtime_ns) for p in folder.rglob("*")}


def _harness(args: list[str], cwd: Path) -> subprocess.CompletedProcess:
    env = dict(os.environ, HARNESS_CACHE_DIR=str(cwd / "cache"))
    return subprocess.run([sys.executable, "-m", "harness", *args], capture_output=True, text=True, cwd=cwd, env=env, timeout=300)


def test_run_into_a_folder_of_older_trials_is_one_line_exit_2_and_touches_nothing(cfg, tmp_path):
    folder = tmp_path / "old"
    folder.mkdir()
    (folder / "config.resolved.yaml").write_text(dump_resolved(cfg))
    for spec in plan_trials(cfg, video=False):
        _write_trial(folder, cfg, spec, RECORD_VERSION - 1, with_field=False)
    before = _snapshot(folder)
    proc = _harness(["run", str(FLAT), "--out", str(folder), *[a for s in SMALL for a in ("--set", s)]], tmp_path)
    err = proc.stderr.strip()
    assert proc.returncode == 2, err
    assert err.splitlines() == [
        f"harness: {folder}: holds finished trials of other code (4 at record version {RECORD_VERSION - 1}; this harness "
        f"writes version {RECORD_VERSION}); use --fresh to redo them, or --out for a new folder"
    ]
    assert _snapshot(folder) == before


def test_reproduce_of_an_older_folder_names_its_commit(cfg, tmp_path):
    folder = tmp_path / "old"
    folder.mkdir()
    (folder / "config.resolved.yaml").write_text(dump_resolved(cfg))
    spec = plan_trials(cfg, video=False)[0]
    (folder / "trials.csv").write_text(f"trial_id,controller,pose,repeat,config_hash\n{spec.trial_id},NC,0,0,{config_hash(cfg, spec, 2)}\n")
    (folder / "manifest.json").write_text(json.dumps({"git_commit": "1234abcd"}))
    proc = _harness(["reproduce", str(folder)], tmp_path)
    assert proc.returncode == 2, proc.stderr
    assert proc.stderr.strip().splitlines() == [
        f"harness: {folder}: its trials are at record version 2, this harness writes {RECORD_VERSION}; check it with "
        "the code of commit 1234abcd (the commit its manifest records)"
    ]


@pytest.mark.parametrize(
    "args, expected",
    [
        (["reproduce", "{tmp}/nowhere"], "{tmp}/nowhere: not a results folder"),
        (["reproduce", "{tmp}", "--trials", "0"], "--trials 0: must be >= 1"),
    ],
)
def test_reproduce_bad_input_is_one_line_exit_2(args, expected, tmp_path):
    proc = _harness([a.format(tmp=tmp_path) for a in args], tmp_path)
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("harness: ") and expected.format(tmp=tmp_path) in lines[0]
