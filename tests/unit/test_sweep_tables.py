"""Tables of runs and sweeps from trial records (simulator-free): the paired columns against the
reference controller, points.csv and the sweep summary, the same bytes when regenerated, and
shards that split a plan into disjoint slices."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import pytest

from harness.commands.cli import main
from harness.config.load import dump_resolved, load_experiment
from harness.core.errors import ConfigError
from harness.experiment.plan import Shard, config_hash, parse_shard, plan_trials
from harness.experiment.sweep import PLOT_FILE, SWEEP_FILE, point_dir, resolved_sweep_text, write_sweep_tables
from harness.experiment.sweep_spec import load_sweep
from harness.experiment.tables import PAIRED_COLUMNS, write_tables

ROOT = Path(__file__).resolve().parents[2]
FLAT = ROOT / "configs" / "flat.yaml"
WIGGLE = [0.10, -0.10, 0.05, -0.05, 0.02, -0.02]
"""DS minus NC at a point where DS is no better: the paired interval holds zero."""


def write_run(folder: Path, cfg, ds_gain: float) -> None:
    """A finished run folder: config.resolved.yaml and one trial.json per planned trial, DS at
    `ds_gain` + a wiggle above NC in each (pose, repeat)."""
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "config.resolved.yaml").write_text(dump_resolved(cfg))
    for i, spec in enumerate(plan_trials(cfg, video=False)):
        pair = spec.pose * cfg.trial.repeats + spec.repeat
        nc = 1.0 + 0.3 * spec.pose + 0.01 * spec.repeat
        velocity = nc if spec.controller == "NC" else nc + ds_gain + WIGGLE[pair % len(WIGGLE)]
        record = {
            "trial_id": spec.trial_id, "controller": spec.controller, "pose": spec.pose, "repeat": spec.repeat,
            "world": "flat", "world_seed": 1, "status": "ok", "config_hash": config_hash(cfg, spec),
            "metrics": {"velocity_bl_per_min": velocity, "displacement_m": velocity / 60, "sim_s": 60.0, "wall_s": 1.0 + i},
        }  # fmt: skip
        trial = folder / "trials" / spec.trial_id
        trial.mkdir(parents=True)
        (trial / "trial.json").write_text(json.dumps(record))


def snapshot(folder: Path) -> dict:
    return {p.relative_to(folder): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file() and p.suffix in (".csv", ".md")}


@pytest.fixture
def sweep_folder(tmp_path):
    """A 2 x 2 sweep whose point (stiffness 8, omega 2.5) has DS clearly faster than NC."""
    path = tmp_path / "sweep.yaml"
    path.write_text(
        f"name: gains\nbase: {FLAT}\nset: {{trial.poses: 3, trial.repeats: 2, controllers: [NC, DS]}}\n"
        "grid:\n  controller.lateral.temporal_frequency_rad_s: [1.5, 2.5]\n  controller.lateral.stiffness: [4.0, 8.0]\n"
    )
    sweep = load_sweep(path)
    out = tmp_path / "results"
    out.mkdir()
    (out / SWEEP_FILE).write_text(resolved_sweep_text(sweep))
    for point in sweep.points:
        faster = point.values == {"controller.lateral.temporal_frequency_rad_s": 2.5, "controller.lateral.stiffness": 8.0}
        write_run(point_dir(out, point.point_id), point.config, 0.5 if faster else 0.0)
    winner = [p.point_id for p in sweep.points if p.values["controller.lateral.stiffness"] == 8.0 and p.values["controller.lateral.temporal_frequency_rad_s"] == 2.5]
    return sweep, out, winner[0]


def test_run_summary_carries_the_paired_comparison_and_regenerates_to_the_same_bytes(tmp_path):
    cfg = load_experiment(FLAT, ["trial.poses=3", "trial.repeats=2"])
    write_run(tmp_path, cfg, 0.5)
    write_tables(tmp_path, cfg)
    first = snapshot(tmp_path)
    write_tables(tmp_path, cfg)
    assert snapshot(tmp_path) == first
    rows = {r["controller"]: r for r in csv.DictReader(open(tmp_path / "summary.csv"))}
    assert list(next(iter(rows.values())))[-len(PAIRED_COLUMNS):] == PAIRED_COLUMNS
    ds, nc = rows["DS"], rows["NC"]
    assert ds["reference"] == "NC" and int(ds["paired_n"]) == 6 and int(ds["wins"]) == 6
    assert float(ds["diff_mean"]) == pytest.approx(0.5)
    assert 0 < float(ds["diff_ci_low"]) < 0.5 < float(ds["diff_ci_high"])
    assert float(nc["diff_mean"]) == 0.0 and int(nc["wins"]) == 0
    markdown = (tmp_path / "summary.md").read_text()
    assert "| DS |" in markdown and "6/6" in markdown and "two-stage bootstrap" in markdown


def test_the_reference_controller_is_a_config_field_outside_the_trial_hash(tmp_path):
    default = load_experiment(FLAT)
    by_ds = load_experiment(FLAT, ["reference_controller=DS"])
    assert default.reference == "NC" and by_ds.reference == "DS"
    spec = plan_trials(default, video=False)[0]
    assert config_hash(default, spec) == config_hash(by_ds, spec)
    with pytest.raises(ConfigError, match="reference_controller: must be one of controllers"):
        load_experiment(FLAT, ["reference_controller=PDC"])
    cfg = load_experiment(FLAT, ["trial.poses=3", "trial.repeats=2", "reference_controller=DS"])
    write_run(tmp_path, cfg, 0.5)
    write_tables(tmp_path, cfg, plot=False)
    rows = {r["controller"]: r for r in csv.DictReader(open(tmp_path / "summary.csv"))}
    assert rows["NC"]["reference"] == "DS" and float(rows["NC"]["diff_mean"]) == pytest.approx(-0.5)


def test_points_csv_and_summary_name_the_points_above_zero(sweep_folder):
    sweep, out, winner = sweep_folder
    write_sweep_tables(out)
    rows = list(csv.DictReader(open(out / "points.csv")))
    keys = list(sweep.keys)
    assert list(rows[0]) == ["point_id", *keys, "controller", "mean", "std", "pose_spread", "n_ok", "n_failed", *PAIRED_COLUMNS]
    assert len(rows) == 8 and {r["point_id"] for r in rows} == {p.point_id for p in sweep.points}
    ds = {r["point_id"]: r for r in rows if r["controller"] == "DS"}
    assert float(ds[winner]["diff_ci_low"]) > 0 and float(ds[winner]["diff_mean"]) == pytest.approx(0.5)
    assert ds[winner]["controller.lateral.stiffness"] == "8.0"
    for point_id, row in ds.items():
        if point_id != winner:
            assert float(row["diff_ci_low"]) < 0 < float(row["diff_ci_high"])
    trials = list(csv.DictReader(open(out / "trials.csv")))
    assert len(trials) == 4 * 12 and list(trials[0])[: 1 + len(keys)] == ["point_id", *keys]
    summary = (out / "summary.md").read_text()
    assert f"lies wholly above zero at 1 of 4 points with trials, of 4: {winner}." in summary
    assert "two-stage bootstrap" in summary
    assert (out / PLOT_FILE).stat().st_size > 0
    for point in sweep.points:
        assert (point_dir(out, point.point_id) / "summary.csv").is_file()


def test_sweep_tables_regenerate_to_the_same_bytes_also_through_harness_table(sweep_folder, capsys):
    _, out, _ = sweep_folder
    write_sweep_tables(out, plot=False)
    first = snapshot(out)
    (out / "points.csv").unlink()
    assert main(["table", str(out), "--no-plot"]) == 0
    assert "| point |" in capsys.readouterr().out
    assert snapshot(out) == first


def test_a_sweep_with_no_point_above_zero_says_so_in_a_line_plot_sweep(tmp_path):
    path = tmp_path / "sweep.yaml"
    path.write_text(f"base: {FLAT}\nset: {{trial.poses: 2, trial.repeats: 2, controllers: [NC, PDC, DS]}}\ngrid: {{seed: [1, 2, 3]}}\n")
    sweep = load_sweep(path)
    out = tmp_path / "results"
    out.mkdir()
    (out / SWEEP_FILE).write_text(resolved_sweep_text(sweep))
    for point in sweep.points[:2]:  # the third point has no trials yet
        write_run(point_dir(out, point.point_id), point.config, 0.0)
    table = write_sweep_tables(out)
    summary = (out / "summary.md").read_text()
    for name in ("DS", "PDC"):
        assert f"{name} - reference: the 95 % interval of the paired difference lies wholly above zero at none of the 2 points with trials, of 3." in summary
    assert summary.index("DS - reference") < summary.index("PDC - reference")
    assert table["counts"]["points_with_trials"] == 2 and (out / PLOT_FILE).is_file()


def test_shards_are_disjoint_deterministic_and_cover_the_plan():
    items = list(range(17))
    slices = [Shard(i, 3).select(items) for i in range(3)]
    assert sorted(sum(slices, [])) == items
    assert slices[1] == [1, 4, 7, 10, 13, 16] and max(map(len, slices)) - min(map(len, slices)) <= 1
    assert parse_shard("1/3") == Shard(1, 3) and parse_shard("0/1") is None and parse_shard(None) is None


def test_the_sweep_summary_of_designs_over_piles_names_their_method_and_further_pairs():
    import math

    from harness.experiment.stats import PILES_METHOD_NOTE, PairedComparison
    from harness.experiment.sweep import sweep_markdown

    nan = math.nan
    c = PairedComparison("DS_region", "NC", 80, 20, 0.07, 0.03, 0.11, 61, nan, nan, nan, nan, nan, 4)
    further = PairedComparison("DS_region", "DS", 80, 20, 0.07, 0.03, 0.10, 59, nan, nan, nan, nan, nan, 4)
    s = {"mean": 0.15, "std": 0.09, "pose_spread": 0.06, "n_ok": 80, "n_failed": 0}
    rows = [{"point_id": "p1", "values": {"seed": 1}, "controller": "DS_region", "summary": s, "comparison": c,
             "reference": "NC", "interval": "percentile", "level": "pile", "pairs": [further]}]  # fmt: skip
    text = sweep_markdown("t", ["seed"], rows, 1)
    assert PILES_METHOD_NOTE in text
    assert "| p1 | DS_region - DS | +0.07 [+0.03, +0.10] | 59/80 |" in text
    mixed = sweep_markdown("t", ["seed"], rows + [{**rows[0], "point_id": "p2", "level": "pose", "pairs": []}], 2)
    assert "Some points are designs over several piles" in mixed and PILES_METHOD_NOTE not in mixed
