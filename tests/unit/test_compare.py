"""`harness compare` and the Python API on hand-made and committed folders (no simulator)."""

from __future__ import annotations

import csv
import math
import shutil
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml

import harness
from harness.commands.cli import main
from harness.core.errors import HarnessError
from harness.experiment.compare import across_runs, compare_runs, pairable, read_runs
from harness.experiment.tables import TRIAL_COLUMNS


def _folder(path: Path, velocities: dict[tuple[str, int, int], float], seed: int = 2020, world_seed: int = 11) -> Path:
    """A run folder with only trials.csv and config.resolved.yaml."""
    path.mkdir(parents=True)
    (path / "config.resolved.yaml").write_text(yaml.safe_dump({"seed": seed, "world": {"type": "flat", "seed": world_seed}}))
    with open(path / "trials.csv", "w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=TRIAL_COLUMNS)
        writer.writeheader()
        for (controller, pose, repeat), v in velocities.items():
            row = {c: "" for c in TRIAL_COLUMNS}
            row.update(trial_id=f"{controller}_p{pose:02d}_r{repeat:02d}", controller=controller, pose=pose, repeat=repeat,
                       status="ok", velocity_bl_per_min=v, world_seed=world_seed, world="flat")  # fmt: skip
            writer.writerow(row)
    return path


def _grid(offset: float, rng: np.random.Generator) -> dict:
    return {(c, p, r): float(0.2 + 0.1 * p + offset * (c == "DS") + rng.normal(0, 0.02)) for c in ("NC", "DS") for p in range(4) for r in range(3)}


def test_same_seeds_pair_and_other_world_seeds_do_not(tmp_path):
    rng = np.random.default_rng(1)
    a = _folder(tmp_path / "a", _grid(0.1, rng))
    b = _folder(tmp_path / "b", {k: v + 0.05 for k, v in _grid(0.1, np.random.default_rng(1)).items()})
    c = _folder(tmp_path / "c", _grid(0.1, np.random.default_rng(1)), world_seed=12)
    d = _folder(tmp_path / "d", _grid(0.1, np.random.default_rng(1)), seed=7)
    runs = read_runs([a, b, c, d])
    assert pairable(runs[0], runs[1], "NC") and not pairable(runs[0], runs[2], "NC") and not pairable(runs[0], runs[3], "NC")
    paired = across_runs(runs[0], runs[1], "NC")
    assert paired.paired and paired.n == 12
    assert paired.diff_mean == pytest.approx(0.05) and paired.diff_ci_low == pytest.approx(0.05) and paired.diff_ci_high == pytest.approx(0.05)
    unpaired = across_runs(runs[0], runs[2], "NC")
    assert not unpaired.paired and unpaired.diff_mean == pytest.approx(0.0, abs=1e-12)
    assert unpaired.diff_ci_low < 0 < unpaired.diff_ci_high  # the pose spread (0.1 a pose) enters unpaired
    assert across_runs(runs[0], runs[2], "NC") == unpaired  # seeded: the same interval again


def test_within_each_run_is_the_summarys_paired_comparison(tmp_path):
    a = _folder(tmp_path / "a", _grid(0.1, np.random.default_rng(2)))
    comp = compare_runs(read_runs([a]))
    (label, ds), = comp.within
    frame = harness.load(a).paired()
    row = frame[frame.controller == "DS"].iloc[0]
    assert label == "a" and ds.diff_mean == row.diff_mean and ds.diff_ci_low == row.diff_ci_low and ds.diff_ci_high == row.diff_ci_high
    assert ds.diff_ci_low > 0.05


def test_compare_command_prints_writes_and_refuses_bad_input(tmp_path, capsys):
    a = _folder(tmp_path / "a", _grid(0.1, np.random.default_rng(3)))
    b = _folder(tmp_path / "b", _grid(0.0, np.random.default_rng(4)), world_seed=12)
    assert main(["compare", str(a), str(b), "--out", str(tmp_path / "cmp")]) == 0
    out = capsys.readouterr().out
    assert "| DS | b |" in out and "unpaired" in out
    for name in ("comparison.md", "forest.png", "index.html"):
        assert (tmp_path / "cmp" / name).stat().st_size > 100
    assert main(["compare", str(a), str(tmp_path / "missing"), "--out", str(tmp_path / "never")]) == 2
    assert main(["compare", str(a), str(b), "--by", "trial.nope", "--out", str(tmp_path / "never")]) == 2
    assert "--by trial.nope: not in the resolved config of a, b" in capsys.readouterr().err
    assert not (tmp_path / "never").exists()
    assert main(["compare", str(a), str(b), "--by", "world.seed", "--out", str(tmp_path / "by")]) == 0
    assert "world.seed=12" in capsys.readouterr().out


def test_api_loads_a_committed_folder_and_its_paired_table_matches_the_summary(repo_root, tmp_path):
    folder = tmp_path / "rock_pile"  # as a fresh clone has it: tables only
    shutil.copytree(repo_root / "results" / "paper" / "rock_pile", folder, ignore=shutil.ignore_patterns("trials", "report"))
    r = harness.load(folder)
    assert isinstance(r, harness.Results)
    trials = r.trials
    assert trials.shape[0] == 80 and trials["pose"].dtype == "Int64" and trials["velocity_bl_per_min"].dtype == "float64"
    paired = r.paired().set_index("controller")
    summary = r.summary.set_index("controller")
    assert list(paired.index) == list(summary.index)
    for column in ("paired_n", "diff_mean", "diff_ci_low", "diff_ci_high", "wins"):
        np.testing.assert_allclose(paired[column].to_numpy(float), summary[column].to_numpy(float), rtol=1e-12, err_msg=column)
    with pytest.raises(HarnessError, match="time series of NC_p00_r00 are not in this folder"):
        r.series("NC_p00_r00")
    with pytest.raises(HarnessError, match="no trial 'XX'"):
        r.series("XX")
    assert r.config.name == "rock_pile"


def test_api_loads_a_committed_sweep_with_its_swept_key(repo_root):
    s = harness.load(repo_root / "results" / "sensitivity" / "confirmation")
    assert isinstance(s, harness.SweepResults) and s.keys == ["world.seed"]
    assert set(s.trials["world.seed"]) == {7001, 7002} and len(s.trials) == 160
    paired = s.paired()
    assert set(paired["point_id"]) == set(s.trials["point_id"]) and isinstance(paired, pd.DataFrame)


def test_by_a_key_a_folder_predates_reads_its_default(tmp_path):
    """A folder written before `engine` existed ran PyBullet: --by engine reads the schema's
    default for it and pairs it with a MuJoCo run of the same seeds."""
    rng = np.random.default_rng(3)
    old = _folder(tmp_path / "pybullet_run", _grid(0.0, rng))
    new = _folder(tmp_path / "mujoco_run", _grid(0.05, rng))
    config = yaml.safe_load((new / "config.resolved.yaml").read_text())
    (new / "config.resolved.yaml").write_text(yaml.safe_dump({**config, "engine": "mujoco"}))
    from harness.experiment.compare import order_by

    runs = order_by(read_runs([old, new]), "engine")
    assert [r.label for r in runs] == ["engine=mujoco", "engine=pybullet"]
    assert runs[1].value("seed") == 2020 and runs[1].value("trial.poses") == 5  # defaults filled, values kept
    paired = across_runs(runs[0], runs[1], "NC")
    assert paired.paired and paired.diff_mean == pytest.approx(0.0, abs=0.03)


def test_two_runs_of_one_name_are_labelled_by_their_parents(tmp_path):
    rng = np.random.default_rng(4)
    a = _folder(tmp_path / "paper" / "rock_pile", _grid(0.0, rng))
    b = _folder(tmp_path / "engines" / "rock_pile", _grid(0.0, rng))
    assert [r.label for r in read_runs([a, b])] == ["paper/rock_pile", "engines/rock_pile"]
    c = _folder(tmp_path / "x" / "paper" / "rock_pile", _grid(0.0, rng))
    with pytest.raises(HarnessError, match="two folders share a name"):
        read_runs([a, c])
