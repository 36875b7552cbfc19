"""Designs over several piles, simulator-free: seeds, the three-stage bootstrap, the variance
components and the tables' pile column."""

from __future__ import annotations

import math

import numpy as np
import pytest

from harness.core.seeds import derived_world_seed, trial_seeds, world_seed
from harness.experiment.stats import (
    compare_pair, pair_components, paired_comparisons, three_stage_bootstrap, variance_components,
)  # fmt: skip
from harness.experiment.tables import TRIAL_COLUMNS, summarize, summary_markdown, trial_columns, trials_csv_text


def test_pile_0_keeps_the_one_pile_seeds_and_others_are_new():
    one = trial_seeds(2020, None, 3, 1)
    assert trial_seeds(2020, None, 3, 1, 0) == one
    other = trial_seeds(2020, None, 3, 1, 2)
    assert other.world == derived_world_seed(2020, 2) != one.world
    assert other.pose_key == (1, 3, 2) and other.repeat_key == (2, 3, 1, 2)
    assert len({world_seed(2020, None, k) for k in range(8)}) == 8
    # a pinned world pins pile 0 only
    assert world_seed(2020, 7001, 0) == 7001 and world_seed(2020, 7001, 1) == derived_world_seed(2020, 1)
    draws = [trial_seeds(2020, None, 0, 0, k).pose_rng().random() for k in range(3)]
    assert len(set(draws)) == 3


def _rngs(seed=0):
    return [np.random.default_rng(s) for s in np.random.SeedSequence(seed).spawn(3)]


def _nested(d):
    """(K, P, R) differences as nested (controller, reference) cells with a zero reference."""
    return [[(np.asarray(d[k][i], float), np.zeros(len(d[k][i]))) for i in range(len(d[k]))] for k in range(len(d))]


def test_three_stage_bootstrap_equal_differences_give_a_point():
    d = np.full((3, 4, 2), 0.25)
    diff, spread = three_stage_bootstrap(_nested(d), _rngs(), 500)
    assert np.allclose(diff, 0.25) and np.allclose(spread, 0.0)


def test_three_stage_bootstrap_one_pose_one_repeat_is_the_bootstrap_of_pile_means():
    values = np.array([0.1, 0.5, -0.2, 0.9])
    diff, _ = three_stage_bootstrap(_nested(values[:, None, None]), _rngs(1), 4000)
    piles = _rngs(1)[0].integers(0, 4, size=(4000, 4))
    assert np.allclose(diff, values[piles].mean(axis=1))


def test_three_stage_bootstrap_resamples_piles_first():
    # two piles far apart, poses within a pile nearly equal: the spread of the resampled mean is
    # the piles' (about 0.5 / sqrt(2)), not the poses' (tiny)
    d = np.array([[[0.0, 0.01], [0.01, 0.0]], [[1.0, 1.01], [1.01, 1.0]]])
    diff, _ = three_stage_bootstrap(_nested(d), _rngs(2), 4000)
    assert 0.3 < diff.std() < 0.42
    assert set(np.round(diff, 1)) <= {0.0, 0.5, 1.0}


def test_three_stage_bootstrap_unbalanced_cells():
    nested = [[(np.array([1.0, 2.0, 3.0]), np.zeros(3))], [(np.array([5.0]), np.zeros(1)), (np.array([7.0, 9.0]), np.zeros(2))]]
    diff, spread = three_stage_bootstrap(nested, _rngs(3), 3000)
    assert np.all(np.isfinite(diff)) and np.all(np.isfinite(spread))
    assert diff.min() >= 1.0 and diff.max() <= 9.0
    # the point estimate weighs every pair the same: (1 + 2 + 3 + 5 + 7 + 9) / 6
    assert abs(np.median(diff) - 4.5) < 1.5


def test_variance_components_balanced_match_the_moment_equations():
    rng = np.random.default_rng(4)
    d = rng.normal(size=(4, 5, 3)) * 0.2 + rng.normal(size=(4, 5, 1)) * 0.1 + rng.normal(size=(4, 1, 1)) * 0.3
    v = variance_components([[d[k, i] for i in range(5)] for k in range(4)])
    pose_means, pile_means = d.mean(axis=2), d.mean(axis=(1, 2))
    s_rep2 = np.sum((d - pose_means[..., None]) ** 2) / (4 * 5 * 2)
    s_pose2 = max(0.0, np.sum((pose_means - pile_means[:, None]) ** 2) / (4 * 4) - s_rep2 / 3)
    s_pile2 = max(0.0, pile_means.var(ddof=1) - s_pose2 / 5 - s_rep2 / 15)
    assert math.isclose(v.s_repeat, math.sqrt(s_rep2)) and math.isclose(v.s_pose, math.sqrt(s_pose2))
    assert math.isclose(v.s_pile, math.sqrt(s_pile2))
    shares = v.shares()
    assert math.isclose(sum(shares), 1.0)
    parts = [s_pile2 / 4, s_pose2 / 20, s_rep2 / 60]
    assert np.allclose(shares, np.array(parts) / sum(parts))


def test_variance_components_one_pile_has_no_pile_level():
    v = variance_components([[np.array([0.1, 0.2]), np.array([0.4, 0.3])]])
    assert math.isnan(v.s_pile) and v.s_pose > 0 and v.s_repeat > 0


def _rows(piles=2, poses=3, repeats=2, shift=0.1, pile_effect=0.4, seed=5):
    rng = np.random.default_rng(seed)
    rows = []
    for k in range(piles):
        for p in range(poses):
            for r in range(repeats):
                base = 1.0 + rng.normal() * 0.2
                for name, extra in (("NC", 0.0), ("DS", shift + pile_effect * k + rng.normal() * 0.05)):
                    rows.append({"trial_id": f"{name}_{k}_{p}_{r}", "controller": name, "pile": k, "pose": p, "repeat": r,
                                 "status": "ok", "velocity_bl_per_min": base + extra})  # fmt: skip
    return rows


def test_several_piles_widen_the_interval_to_the_pile_spread():
    rows = _rows(piles=4)
    [_, ds] = paired_comparisons(rows, "NC", ["NC", "DS"])
    assert ds.n_piles == 4 and ds.paired_n == 24 and ds.n_poses == 12
    # the same trials read as one pile (pile dropped) give a much narrower interval
    flat = [{**r, "pile": 0, "pose": r["pose"] + 10 * r["pile"]} for r in rows]
    [_, one] = paired_comparisons(flat, "NC", ["NC", "DS"])
    assert one.n_piles == 1
    assert (ds.diff_ci_high - ds.diff_ci_low) > 1.5 * (one.diff_ci_high - one.diff_ci_low)
    assert math.isclose(ds.diff_mean, one.diff_mean)
    comp = pair_components({(r["pile"], r["pose"], r["repeat"]): r["velocity_bl_per_min"] for r in rows if r["controller"] == "DS"},
                           {(r["pile"], r["pose"], r["repeat"]): r["velocity_bl_per_min"] for r in rows if r["controller"] == "NC"})  # fmt: skip
    assert comp.s_pile > comp.s_pose and comp.shares()[0] > 0.5


def test_t_interval_over_piles_uses_piles_minus_one_degrees_of_freedom():
    rows = _rows(piles=3)
    trials = {}
    for r in rows:
        trials.setdefault(r["controller"], {})[(r["pile"], r["pose"], r["repeat"])] = r["velocity_bl_per_min"]
    c = compare_pair("DS", "NC", trials["DS"], trials["NC"], n_resamples=200, interval="t")
    means = np.array([np.mean([trials["DS"][key] - trials["NC"][key] for key in trials["DS"] if key[0] == k]) for k in range(3)])
    from scipy import stats

    half = stats.t.ppf(0.975, 2) * means.std(ddof=1) / math.sqrt(3)
    assert math.isclose(c.diff_ci_low, means.mean() - half) and math.isclose(c.diff_ci_high, means.mean() + half)


def test_one_pile_keys_with_and_without_the_pile_are_the_same_comparison():
    rows = _rows(piles=1)
    two = {(r["pose"], r["repeat"]): r["velocity_bl_per_min"] for r in rows if r["controller"] == "DS"}
    ref = {(r["pose"], r["repeat"]): r["velocity_bl_per_min"] for r in rows if r["controller"] == "NC"}
    three = {(0, *k): v for k, v in two.items()}
    ref3 = {(0, *k): v for k, v in ref.items()}
    assert compare_pair("DS", "NC", two, ref, n_resamples=300) == compare_pair("DS", "NC", three, ref3, n_resamples=300)


def test_summary_over_piles_reports_piles_components_and_further_pairs():
    rows = _rows()
    for r in list(rows):
        if r["controller"] == "DS":
            rows.append({**r, "controller": "DS_region", "trial_id": r["trial_id"] + "x", "velocity_bl_per_min": r["velocity_bl_per_min"] + 0.05})
    summary = summarize(rows, "NC", "percentile", [["DS_region", "DS"]])
    assert summary["level"] == "pile" and summary["poses"] == [0, 1]
    assert [(c.controller, c.reference) for c in summary["pairs"]] == [("DS_region", "DS")]
    assert math.isclose(summary["pairs"][0].diff_mean, 0.05)
    assert set(summary["components"]) == {("DS", "NC"), ("DS_region", "NC"), ("DS_region", "DS")}
    # DS - NC carries the pile effect 0.4 per pile; DS_region - DS is the constant 0.05: no spread at all
    assert summary["components"][("DS", "NC")].s_pile > 0.2 and summary["components"][("DS_region", "DS")].s_pile < 1e-9
    text = summary_markdown(summary, "t")
    assert "| controller | pile 0 | pile 1 |" in text and "three-stage bootstrap" in text
    assert "| DS_region - DS | 12 |" in text and "Variance components" in text
    one = summarize([r for r in rows if r["pile"] == 0], "NC")
    assert one["level"] == "pose" and one["components"] == {} and "Variance components" not in summary_markdown(one, "t")


def test_the_pile_column_appears_only_over_several_piles():
    assert trial_columns([{"pile": 0}, {"pile": 0}]) == TRIAL_COLUMNS
    columns = trial_columns([{"pile": 0}, {"pile": 1}])
    assert columns[columns.index("world_seed") + 1] == "pile" and len(columns) == len(TRIAL_COLUMNS) + 1
    assert trials_csv_text([{"pile": 0, "trial_id": "a"}]).splitlines()[0].split(",") == TRIAL_COLUMNS


@pytest.mark.parametrize("bad", [[["DS"]], [["DS", "DS"]]])
def test_a_further_pair_is_two_different_names(bad):
    from harness.config.schema import AnalysisConfig

    with pytest.raises(ValueError):
        AnalysisConfig(pairs=bad)
