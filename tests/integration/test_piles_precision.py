"""Designs over several piles, controller variants and runs that stop when precise, end to end
(small piles, seconds of simulated time)."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import pytest

from harness.commands.cli import main
from harness.config.load import load_experiment
from harness.experiment.batch import run_batch
from harness.experiment.plan import TrialSpec, config_hash

pytestmark = pytest.mark.sim
ROOT = Path(__file__).resolve().parents[2]
SMALL = [
    "world.rocks=15", "world.region_m=[1.5, 1.5]", "world.radius_m=[0.05, 0.1]", "world.layers=1.0",
    "trial.duration_s=1.5", "trial.settle_s=0.3", "trial.poses=1", "trial.repeats=2",
    "controller.calibration.duration_s=4.0", "controller.calibration.transient_s=1.0", "video.enabled=false",
]  # fmt: skip
VARIANT = [
    "controllers=[NC, DS, DS_region]",
    "variants={DS_region: {controller: DS, set: {lateral.absition_scope: region, dorsal.absition_scope: region}}}",
    "analysis.pairs=[[DS_region, DS]]",
]


def _sets(items):
    return [arg for item in items for arg in ("--set", item)]


def _rows(path: Path) -> list[dict]:
    with open(path, newline="", encoding="utf-8") as f:
        return list(csv.DictReader(f))


@pytest.fixture(scope="module")
def one_pile(tmp_path_factory, cache_dir):
    out = tmp_path_factory.mktemp("one") / "run"
    cfg = load_experiment(ROOT / "configs" / "rock_pile.yaml", SMALL + VARIANT)
    assert run_batch(cfg, out, workers=2, video=False, cache_dir=cache_dir, plots=False) == 0
    return cfg, out


@pytest.fixture(scope="module")
def two_piles(tmp_path_factory, cache_dir):
    out = tmp_path_factory.mktemp("two") / "run"
    cfg = load_experiment(ROOT / "configs" / "rock_pile.yaml", SMALL + VARIANT + ["trial.piles=2"])
    assert run_batch(cfg, out, workers=2, video=False, cache_dir=cache_dir, plots=False) == 0
    return cfg, out


def test_pile_0_is_the_one_pile_run_and_pile_1_is_another_world(one_pile, two_piles):
    _, one = one_pile
    cfg, two = two_piles
    rows_one = {r["trial_id"]: r for r in _rows(one / "trials.csv")}
    rows_two = {r["trial_id"]: r for r in _rows(two / "trials.csv")}
    assert "pile" not in next(iter(rows_one.values())) and "pile" in next(iter(rows_two.values()))
    assert set(rows_two) == set(rows_one) | {f"{c}_pile01_p00_r0{r}" for c in ("NC", "DS", "DS_region") for r in (0, 1)}
    for trial_id, row in rows_one.items():  # pile 0: the same trials, to the bit
        assert rows_two[trial_id]["config_hash"] == row["config_hash"]
        assert rows_two[trial_id]["velocity_bl_per_min"] == row["velocity_bl_per_min"]
    assert rows_two["NC_pile01_p00_r00"]["world_seed"] != rows_two["NC_p00_r00"]["world_seed"]
    assert rows_two["NC_pile01_p00_r00"]["recipe_sha256"] != rows_two["NC_p00_r00"]["recipe_sha256"]
    manifest = json.loads((two / "manifest.json").read_text())
    piles = manifest["world"]["build"]["piles"]
    assert [p["pile"] for p in piles] == [0, 1] and piles[1]["seed"] == int(rows_two["NC_pile01_p00_r00"]["world_seed"])
    record = json.loads((two / "trials" / "DS_region_pile01_p00_r01" / "trial.json").read_text())
    assert record["pile"] == 1 and record["law"] == "DS" and record["controller"] == "DS_region"
    assert manifest["variants"]["DS_region"]["controller"] == "DS"


def test_a_variant_is_the_trial_of_its_settings(one_pile, cache_dir):
    cfg, out = one_pile
    region = load_experiment(ROOT / "configs" / "rock_pile.yaml", SMALL + [
        "controller.lateral.absition_scope=region", "controller.dorsal.absition_scope=region", "controllers=[DS]"])  # fmt: skip
    spec = TrialSpec("DS_p00_r00", "DS", 0, 0, False)
    rows = {r["trial_id"]: r for r in _rows(out / "trials.csv")}
    assert rows["DS_region_p00_r00"]["config_hash"] == config_hash(region, spec)


def test_the_summary_over_piles(two_piles):
    _, out = two_piles
    text = (out / "summary.md").read_text()
    assert "| controller | pile 0 | pile 1 |" in text
    assert "three-stage bootstrap" in text and "Variance components" in text
    assert "| DS_region - DS | 4 |" in text
    pairs = _rows(out / "pairs.csv")
    assert [(r["controller"], r["reference"], r["paired_n"]) for r in pairs] == [("DS_region", "DS", "4")]


def _precise(out: Path, halfwidth: str, cap: str) -> int:
    return main(["run", str(ROOT / "configs" / "rock_pile.yaml"), "--out", str(out), "--workers", "2", "--no-report",
                 "--no-video", "--no-trial-plots", *_sets(SMALL + ["controllers=[NC, PDC]"]),
                 "--until-halfwidth", halfwidth, "--max-poses", cap])  # fmt: skip


def test_until_halfwidth_stops_at_the_cap_and_resumes(tmp_path, cache_dir, capsys):
    out = tmp_path / "precise"
    assert _precise(out, "0.000001", "2") == 0
    manifest = json.loads((out / "manifest.json").read_text())
    precision = manifest["precision"]
    assert precision["stopped"] == "cap" and precision["level"] == "poses" and precision["cap"] == 2
    assert [r["poses"] for r in precision["rounds"]] == [1, 2]
    assert "at the cap of 2 poses" in precision["why"]
    assert len(_rows(out / "trials.csv")) == 2 * 2 * 2
    assert load_experiment(out / "config.resolved.yaml").trial.poses == 2
    assert "precision: cap:" in capsys.readouterr().out
    before = {p: p.stat().st_mtime_ns for p in out.glob("trials/*/trial.json")}
    assert _precise(out, "0.000001", "2") == 0  # the same command resumes: the same rounds, no trial reruns
    assert {p: p.stat().st_mtime_ns for p in out.glob("trials/*/trial.json")} == before
    assert json.loads((out / "manifest.json").read_text())["precision"]["rounds"] == precision["rounds"]


def test_until_halfwidth_reached_in_the_first_round(tmp_path, cache_dir):
    out = tmp_path / "wide"
    assert _precise(out, "100", "5") == 0
    precision = json.loads((out / "manifest.json").read_text())["precision"]
    assert precision["stopped"] == "reached" and len(precision["rounds"]) == 1


def test_dry_run_plans_from_a_pilot(two_piles, capsys):
    _, pilot = two_piles
    code = main(["run", str(ROOT / "configs" / "rock_pile.yaml"), "--dry-run", "--pilot", str(pilot), *_sets(SMALL + VARIANT + ["trial.piles=4"]),
                 "--until-halfwidth", "0.05"])  # fmt: skip
    out = capsys.readouterr().out
    assert code == 0
    assert "4 pile(s) x 1 poses x 2 repeats x 3 controllers = 24 trials" in out
    for pair in ("DS - NC", "DS_region - NC", "DS_region - DS"):
        assert f"  {pair}: pilot s_pile " in out
    assert "expected half-width" in out and "for 0.05:" in out


SWEEP = f"""
name: precise
base: {ROOT / "configs" / "flat.yaml"}
set:
  controllers: [NC, PDC]
  trial.duration_s: 1.5
  trial.settle_s: 0.3
  trial.poses: 1
  trial.repeats: 2
  video.enabled: false
  controller.calibration.duration_s: 4.0
  controller.calibration.transient_s: 1.0
grid:
  controller.lateral.stiffness: [4.0, 8.0]
"""


def test_a_sweep_grows_every_point_alike_and_stops_at_the_cap(tmp_path, cache_dir, capsys):
    sweep = tmp_path / "precise.yaml"
    sweep.write_text(SWEEP)
    out = tmp_path / "sweep"
    argv = ["sweep", str(sweep), "--out", str(out), "--workers", "2", "--no-report", "--no-trial-plots",
            "--until-halfwidth", "0.000001", "--max-poses", "2"]  # fmt: skip
    assert main(argv) == 0
    precision = json.loads((out / "manifest.json").read_text())["precision"]
    assert precision["stopped"] == "cap" and [r["poses"] for r in precision["rounds"]] == [1, 2]
    assert len(precision["rounds"][-1]["halfwidths"]) == 2  # PDC - NC at both points
    assert all(name.endswith(": PDC - NC") for name in precision["rounds"][-1]["halfwidths"])
    for point in (out / "points").iterdir():
        assert len(_rows(point / "trials.csv")) == 2 * 2 * 2
    assert "precision: cap:" in capsys.readouterr().out
    # planning a sweep from its own folder
    assert main(["sweep", str(sweep), "--out", str(out), "--dry-run", "--until-halfwidth", "0.05"]) == 0
    text = capsys.readouterr().out
    assert text.count("  PDC - NC: pilot s_pile unknown") == 2 and "expected half-width" in text


def test_fresh_starts_over_in_the_first_round_only(tmp_path, cache_dir):
    out = tmp_path / "fresh"
    assert _precise(out, "0.000001", "2") == 0
    argv_fresh = ["run", str(ROOT / "configs" / "rock_pile.yaml"), "--out", str(out), "--workers", "2", "--no-report",
                  "--no-video", "--no-trial-plots", *_sets(SMALL + ["controllers=[NC, PDC]"]),
                  "--until-halfwidth", "0.000001", "--max-poses", "2", "--fresh"]  # fmt: skip
    assert main(argv_fresh) == 0
    # round 2 kept round 1's new trials: every planned trial is there, each run once after --fresh
    assert len(_rows(out / "trials.csv")) == 2 * 2 * 2
    precision = json.loads((out / "manifest.json").read_text())["precision"]
    assert [r["poses"] for r in precision["rounds"]] == [1, 2]
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["trials"]["skipped_finished"] == 4 and manifest["trials"]["to_run"] == 4
