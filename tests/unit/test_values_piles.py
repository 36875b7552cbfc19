"""Value tests of the design over piles and the further pairs: pinned seeds of other piles, and
the exact text and numbers of the tables they add (simulator-free)."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from harness.config.schema import ExperimentConfig
from harness.core.atomic import atomic_write_json
from harness.core.errors import HarnessError
from harness.core.seeds import derived_world_seed, trial_seeds, world_seed
from harness.experiment.plan import TrialSpec, check_recipe, config_hash, trial_id
from harness.experiment.stats import PairedComparison, VarianceComponents
from harness.experiment.tables import components_markdown, forest_rows, further_pairs, pairs_csv_text, pairs_markdown


def test_the_seeds_of_other_piles_are_pinned():
    assert derived_world_seed(2020) == 2934286490 and derived_world_seed(2020, 0) == 2934286490
    assert derived_world_seed(2020, 1) == 302197886 and derived_world_seed(2021, 3) == 485484875
    one = trial_seeds(2020, None, 3, 1, 1)
    assert (one.world, one.pose_key, one.repeat_key) == (302197886, (1, 3, 1), (2, 3, 1, 1))
    assert trial_seeds(2020, None, 3, 1, 0).pose_key == (1, 3)
    assert world_seed(2020, 7, 1) == 302197886 and world_seed(2020, 7, 0) == 7


def _comparison(controller, reference, n, mean, low, high, wins):
    nan = math.nan
    return PairedComparison(controller, reference, n, 5, mean, low, high, wins, nan, nan, nan, nan, nan, 4)


def test_the_further_pairs_table_and_csv_are_exact():
    c = _comparison("DS_region", "DS", 80, 0.0712, 0.0331, 0.1043, 59)
    summary = {"pairs": [c]}
    assert pairs_markdown(summary) == [
        "", "Further pairs (`analysis.pairs`):", "", "| pair | pairs | difference [95 % CI] | wins/pairs |", "|---|---:|---|---:|",
        "| DS_region - DS | 80 | +0.07 [+0.03, +0.10] | 59/80 |",
    ]  # fmt: skip
    assert pairs_markdown({"pairs": []}) == [] and pairs_markdown({}) == []
    lines = pairs_csv_text(summary).splitlines()
    assert lines[0] == "controller,reference,paired_n,diff_mean,diff_ci_low,diff_ci_high,wins,spread_diff,spread_diff_ci_low,spread_diff_ci_high"
    assert lines[1] == "DS_region,DS,80,0.0712,0.0331,0.1043,59,nan,nan,nan"
    assert forest_rows({"controllers": {}, "reference": "NC", "pairs": [c]}, "a: ") == [("a: DS_region - DS", 0.0712, 0.0331, 0.1043)]


def test_the_components_table_is_exact():
    v = VarianceComponents(4, 5.0, 4.0, 0.0, 0.06123, 0.0871)
    summary = {"components": {("DS_region", "NC"): v, ("DS", "NC"): None}}
    lines = components_markdown(summary)
    shares = v.shares()
    assert lines[-2] == f"| DS_region - NC | 4 | 5.0 | 4.0 | 0.000 | 0.061 | 0.087 | {shares[0]:.2f} / {shares[1]:.2f} / {shares[2]:.2f} |"
    assert lines[-1] == "| DS - NC | 0 | | | n/a | n/a | n/a | n/a |"
    assert lines[3] == "| pair | piles | poses per pile | repeats per pose | s pile | s pose | s repeat | share pile / pose / repeat |"
    assert lines[1].startswith("Variance components of the paired differences")
    assert components_markdown({"components": {}}) == [] and components_markdown({}) == []
    undefined = VarianceComponents(1, 2.0, 1.0, math.nan, 0.1, math.nan)
    assert components_markdown({"components": {("a", "b"): undefined}})[-1] == "| a - b | 1 | 2.0 | 1.0 | n/a | 0.100 | n/a | 0.00 / 1.00 / 0.00 |"


def test_further_pairs_name_what_is_missing():
    rows = [{"controller": "NC", "pose": 0, "repeat": 0, "status": "ok", "velocity_bl_per_min": 1.0},
            {"controller": "DS", "pose": 0, "repeat": 0, "status": "ok", "velocity_bl_per_min": 1.5}]  # fmt: skip
    with pytest.raises(HarnessError, match=r"^analysis.pairs: no trials of PDC, XX in the table$"):
        further_pairs(rows, [["PDC", "XX"]], "percentile")
    [c] = further_pairs(rows + [{"controller": "NC", "pose": 1, "repeat": 0, "status": "ok", "velocity_bl_per_min": 1.0},
                                {"controller": "DS", "pose": 1, "repeat": 0, "status": "ok", "velocity_bl_per_min": 1.9}],
                        [["DS", "NC"]], "t")  # fmt: skip
    assert (c.controller, c.reference, c.paired_n) == ("DS", "NC", 2)
    assert math.isclose(c.diff_ci_low, 0.7 - 12.706204736174707 * 0.2, rel_tol=1e-9)  # the t interval: se 0.2


def test_a_recipe_mismatch_names_both_recipes(tmp_path: Path):
    cfg = ExperimentConfig.model_validate({"world": {"type": "rock_pile"}, "trial": {"piles": 2}})
    specs = [TrialSpec(trial_id("NC", 0, 0, k), "NC", 0, 0, False, k) for k in (0, 1)]
    for spec in specs:
        atomic_write_json(tmp_path / "trials" / spec.trial_id / "trial.json",
                          {"status": "ok", "config_hash": config_hash(cfg, spec), "recipe_sha256": "c" * 64})  # fmt: skip
    check_recipe(cfg, tmp_path, specs, {0: "c" * 64, 1: "c" * 64})
    with pytest.raises(HarnessError) as err:
        check_recipe(cfg, tmp_path, specs, {0: "c" * 64, 1: "d" * 64})
    assert str(err.value) == (
        f"{tmp_path}: 1 finished trial(s) ran on world recipe {'c' * 12}..., this world builds as {'d' * 12}...; "
        "use --fresh to redo them, or --out for a new folder"
    )
    with pytest.raises(HarnessError, match="2 finished trial"):
        check_recipe(cfg, tmp_path, specs, {0: "a" * 64, 1: "b" * 64})
    with pytest.raises(HarnessError, match=f"builds as {'a' * 12}, {'b' * 12}[.][.][.];"):
        check_recipe(cfg, tmp_path, specs, {0: "a" * 64, 1: "b" * 64})


def test_the_csvs_and_the_markdown_of_piles_byte_for_byte(tmp_path: Path):
    c = _comparison("DS_region", "DS", 80, 0.0712, 0.0331, 0.1043, 59)
    assert pairs_csv_text({"pairs": [c]}) == (
        "controller,reference,paired_n,diff_mean,diff_ci_low,diff_ci_high,wins,spread_diff,spread_diff_ci_low,spread_diff_ci_high\n"
        "DS_region,DS,80,0.0712,0.0331,0.1043,59,nan,nan,nan\n"
    )
    from harness.experiment.tables import components_csv_text

    v = VarianceComponents(4, 5.0, 4.0, 0.0, 0.06, 0.08)
    shares = v.shares()
    assert components_csv_text({"components": {("DS", "NC"): None, ("DS_region", "NC"): v}}) == (
        "controller,reference,piles,poses_per_pile,repeats_per_pose,s_pile,s_pose,s_repeat,share_pile,share_pose,share_repeat\n"
        "DS,NC,0,,,,,,,,\n"
        f"DS_region,NC,4,5.0,4.0,0.0,0.06,0.08,{shares[0]!r},{shares[1]!r},{shares[2]!r}\n"
    )
    lines = components_markdown({"components": {("DS", "NC"): None, ("a", "b"): VarianceComponents(2, 3.0, 2.0, 0.0, 0.0, 0.0)}})
    assert lines == [
        "",
        "Variance components of the paired differences (method of moments, `stats.VarianceComponents`): the "
        "standard deviation between piles, between poses within a pile and between repeats of a pose, and each "
        "level's share of the variance of the mean difference (the level to add to narrow the interval).",
        "",
        "| pair | piles | poses per pile | repeats per pose | s pile | s pose | s repeat | share pile / pose / repeat |",
        "|---|---:|---:|---:|---:|---:|---:|---|",
        "| DS - NC | 0 | | | n/a | n/a | n/a | n/a |",
        "| a - b | 2 | 3.0 | 2.0 | 0.000 | 0.000 | 0.000 | n/a / n/a / n/a |",
    ]


def test_a_pile_trial_hash_is_pinned_and_the_plan_carries_the_pile():
    from harness.experiment.plan import plan_trials

    cfg = ExperimentConfig.model_validate({"world": {"type": "rock_pile"}, "trial": {"piles": 3}})
    assert config_hash(cfg, TrialSpec(trial_id("NC", 0, 0, 2), "NC", 0, 0, False, 2)) == "0984a872a63d9134"
    specs = plan_trials(cfg, video=False)
    assert sorted({s.pile for s in specs}) == [0, 1, 2]
    assert all(s.trial_id.startswith(f"{s.controller}_pile{s.pile:02d}_") == (s.pile > 0) for s in specs)


def test_trials_csv_reads_the_pile_column_and_defaults_to_pile_0(tmp_path: Path):
    from harness.experiment.tables import read_trials_csv, trials_csv_text

    rows = [{"trial_id": "NC_pile01_p00_r00", "pile": 1, "controller": "NC", "pose": 0, "repeat": 0, "status": "ok", "velocity_bl_per_min": 0.5},
            {"trial_id": "NC_p00_r00", "pile": 0, "controller": "NC", "pose": 0, "repeat": 0, "status": "ok", "velocity_bl_per_min": 0.25}]  # fmt: skip
    (tmp_path / "trials.csv").write_text(trials_csv_text(rows), encoding="utf-8")
    assert [r["pile"] for r in read_trials_csv(tmp_path / "trials.csv")] == [1, 0]
    (tmp_path / "trials.csv").write_text(trials_csv_text(rows[1:]), encoding="utf-8")
    [row] = read_trials_csv(tmp_path / "trials.csv")
    assert "pile" in row and row["pile"] == 0


def test_a_recipe_mismatch_lists_every_recorded_recipe(tmp_path: Path):
    cfg = ExperimentConfig.model_validate({"world": {"type": "rock_pile"}, "trial": {"piles": 2}})
    specs = [TrialSpec(trial_id("NC", 0, 0, k), "NC", 0, 0, False, k) for k in (0, 1)]
    for spec, recipe in zip(specs, ("a" * 64, "b" * 64)):
        atomic_write_json(tmp_path / "trials" / spec.trial_id / "trial.json",
                          {"status": "ok", "config_hash": config_hash(cfg, spec), "recipe_sha256": recipe})  # fmt: skip
    with pytest.raises(HarnessError, match=f"ran on world recipe {'a' * 12}, {'b' * 12}[.][.][.], this world builds as {'c' * 12}[.][.][.];"):
        check_recipe(cfg, tmp_path, specs, {0: "c" * 64, 1: "c" * 64})
