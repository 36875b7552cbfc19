"""Paired statistics against hand-computed values, and the two-stage bootstrap's structure."""

from __future__ import annotations

import hashlib
import math
import random

import numpy as np
import pytest

from harness.core.errors import HarnessError
from harness.experiment.stats import (
    BOOTSTRAP_SEED,
    METHOD_NOTE,
    N_RESAMPLES,
    PERCENTILES,
    paired_comparisons,
    percentile_interval,
    stable_seed,
    two_stage_bootstrap,
)

FIELDS = [
    "paired_n", "diff_mean", "diff_ci_low", "diff_ci_high", "wins",
    "pose_spread", "spread_diff", "spread_diff_ci_low", "spread_diff_ci_high",
]  # fmt: skip


def _rows(controller: str, velocities: dict, status: str = "ok") -> list[dict]:
    return [
        {"controller": controller, "pose": p, "repeat": r, "status": status, "velocity_bl_per_min": v}
        for (p, r), v in velocities.items()
    ]


# Pose 0 has 3 repeats, pose 1 has 2, pose 2 has 2 of which DS failed one.
NC = {(0, 0): 1.0, (0, 1): 2.0, (0, 2): 3.0, (1, 0): 2.0, (1, 1): 4.0, (2, 0): 0.0, (2, 1): 5.0}
DS = {(0, 0): 2.0, (0, 1): 2.0, (0, 2): 5.0, (1, 0): 1.0, (1, 1): 6.0, (2, 0): 3.0}


def hand_table() -> list[dict]:
    return (
        _rows("NC", NC)
        + _rows("DS", DS)
        + _rows("DS", {(2, 1): 9.0}, status="failed")  # fast but failed: its pair is left out
        + _rows("PDC", {(0, 0): ""}, status="failed")  # no finished trial at all
    )


def by_name(results) -> dict:
    return {r.controller: r for r in results}


def test_hand_computed_pairs_mean_wins_and_spread():
    ds = by_name(paired_comparisons(hand_table()))["DS"]
    # Differences DS - NC: pose 0: 1, 0, 2; pose 1: -1, 2; pose 2: 3 (repeat 1 failed).
    assert ds.paired_n == 6
    assert ds.n_poses == 3
    assert ds.diff_mean == pytest.approx(7 / 6, abs=1e-15)  # every pair weighs the same (not 1.5)
    assert ds.wins == 4  # the tie at pose 0 repeat 1 is no win
    # DS pose means on the pairs: 3, 3.5, 3 -> variance (1/36 + 4/36 + 1/36) / 2 = 1/12.
    assert ds.pose_spread == pytest.approx(math.sqrt(1 / 12), abs=1e-15)
    # NC on the same pairs: 2, 3, 0 -> variance (1/9 + 16/9 + 25/9) / 2 = 7/3.
    assert ds.reference_pose_spread == pytest.approx(math.sqrt(7 / 3), abs=1e-15)
    assert ds.spread_diff == pytest.approx(math.sqrt(1 / 12) - math.sqrt(7 / 3), abs=1e-15)
    assert ds.diff_ci_low <= ds.diff_mean <= ds.diff_ci_high
    assert ds.spread_diff_ci_low <= ds.spread_diff <= ds.spread_diff_ci_high


def test_reference_row_is_zeros_and_its_own_spread():
    nc = by_name(paired_comparisons(hand_table()))["NC"]
    assert nc.paired_n == 7  # all its finished trials, the one DS failed included
    assert (nc.diff_mean, nc.diff_ci_low, nc.diff_ci_high, nc.wins) == (0.0, 0.0, 0.0, 0)
    assert (nc.spread_diff, nc.spread_diff_ci_low, nc.spread_diff_ci_high) == (0.0, 0.0, 0.0)
    # NC pose means over all its trials: 2, 3, 2.5 -> std 0.5.
    assert nc.pose_spread == pytest.approx(0.5, abs=1e-15)


def test_no_pairs_gives_nan_and_zero_counts():
    pdc = by_name(paired_comparisons(hand_table()))["PDC"]
    assert (pdc.paired_n, pdc.n_poses, pdc.wins) == (0, 0, 0)
    for name in FIELDS:
        if name not in ("paired_n", "wins"):
            assert math.isnan(getattr(pdc, name)), name


def test_result_fields_and_order():
    results = paired_comparisons(hand_table())
    assert [r.controller for r in results] == ["NC", "DS", "PDC"]
    assert set(FIELDS) <= set(results[1].as_dict())
    only = paired_comparisons(hand_table(), controllers=["DS"])
    assert [r.controller for r in only] == ["DS"]


def test_one_pose_spread_is_nan_and_interval_from_repeats():
    rows = _rows("NC", {(0, 0): 1.0, (0, 1): 2.0, (0, 2): 4.0}) + _rows("DS", {(0, 0): 2.0, (0, 1): 2.5, (0, 2): 3.0})
    ds = by_name(paired_comparisons(rows))["DS"]
    assert ds.paired_n == 3 and ds.n_poses == 1
    assert ds.diff_mean == pytest.approx((1.0 + 0.5 - 1.0) / 3, abs=1e-15)
    assert math.isnan(ds.pose_spread) and math.isnan(ds.spread_diff)
    assert math.isnan(ds.spread_diff_ci_low) and math.isnan(ds.spread_diff_ci_high)
    assert ds.diff_ci_low < ds.diff_mean < ds.diff_ci_high


def test_equal_differences_collapse_the_interval():
    rows = _rows("NC", NC) + _rows("DS", {pr: v + 0.3 for pr, v in NC.items()})
    ds = by_name(paired_comparisons(rows))["DS"]
    assert ds.diff_mean == pytest.approx(0.3, abs=1e-12)
    assert ds.diff_ci_low == pytest.approx(ds.diff_mean, abs=1e-12)
    assert ds.diff_ci_high == pytest.approx(ds.diff_mean, abs=1e-12)
    # A constant shift changes no pose spread, in any resample.
    assert ds.spread_diff == pytest.approx(0.0, abs=1e-12)
    assert ds.spread_diff_ci_low == pytest.approx(0.0, abs=1e-12)
    assert ds.spread_diff_ci_high == pytest.approx(0.0, abs=1e-12)


def test_deterministic_and_independent_of_row_order():
    first = [r.as_dict() for r in paired_comparisons(hand_table())]
    again = [r.as_dict() for r in paired_comparisons(hand_table())]
    shuffled = hand_table()
    random.Random(3).shuffle(shuffled)
    reordered = {r.controller: r.as_dict() for r in paired_comparisons(shuffled)}
    assert repr(first) == repr(again)  # repr: NaN == NaN, and floats bit for bit
    assert repr(first) == repr([reordered[r["controller"]] for r in first])


def test_seed_is_a_stable_hash_not_python_hash():
    expected = int.from_bytes(hashlib.sha256(b"DS").digest()[:8], "little")
    assert stable_seed("DS") == expected
    assert stable_seed("DS") != stable_seed("NDC")
    results = by_name(paired_comparisons(hand_table() + _rows("NDC", DS)))
    ds, ndc = results["DS"], results["NDC"]
    # Same data under another name: same point estimates, different (seeded) resamples.
    assert ds.diff_mean == ndc.diff_mean
    assert (ds.diff_ci_low, ds.diff_ci_high) != (ndc.diff_ci_low, ndc.diff_ci_high)


def test_one_pose_equals_a_repeats_only_bootstrap():
    controller = np.array([2.0, 2.5, 3.0, 7.0])
    reference = np.array([1.0, 2.0, 4.0, 3.5])
    diff, spread = two_stage_bootstrap(
        [controller], [reference], np.random.default_rng(1), np.random.default_rng(2), n_resamples=5000
    )
    # Independent: resample the 4 pairs with replacement, floor(U * n) from the repeat stream.
    d = controller - reference
    idx = (np.random.default_rng(2).random((5000, d.size)) * d.size).astype(int)
    expected = d[idx].mean(axis=1)
    np.testing.assert_allclose(diff, expected, rtol=0, atol=1e-12)
    np.testing.assert_allclose(percentile_interval(diff), np.percentile(expected, PERCENTILES), atol=1e-12)
    assert np.all(np.isnan(spread))


def test_identical_repeats_equal_a_pose_only_bootstrap():
    # Poses with 1, 2 and 3 repeats; all repeats of a pose identical, in both controllers.
    counts = np.array([1, 2, 3])
    controller_pose = np.array([3.0, 1.0, 5.0])
    reference_pose = np.array([2.0, 3.0, 1.5])
    controller = [np.full(n, v) for n, v in zip(counts, controller_pose)]
    reference = [np.full(n, v) for n, v in zip(counts, reference_pose)]
    diff, spread = two_stage_bootstrap(
        controller, reference, np.random.default_rng(5), np.random.default_rng(6), n_resamples=4000
    )
    # Independent: resample 3 poses with replacement; each pose weighs by its pair count.
    poses = np.random.default_rng(5).integers(0, 3, size=(4000, 3))
    weight = counts[poses]
    d = controller_pose - reference_pose
    expected_diff = (weight * d[poses]).sum(axis=1) / weight.sum(axis=1)
    expected_spread = controller_pose[poses].std(axis=1, ddof=1) - reference_pose[poses].std(axis=1, ddof=1)
    np.testing.assert_allclose(diff, expected_diff, rtol=0, atol=1e-12)
    np.testing.assert_allclose(spread, expected_spread, rtol=0, atol=1e-12)
    # Pair-count weighting is the point estimate's: the pooled mean over the 6 pairs.
    pooled = (counts * d).sum() / counts.sum()
    assert abs(np.mean(expected_diff) - pooled) < abs(np.mean(expected_diff) - d.mean())


def test_default_resample_count_and_note():
    rngs = np.random.default_rng(0), np.random.default_rng(1)
    diff, _ = two_stage_bootstrap([np.array([1.0, 2.0])], [np.array([0.0, 0.0])], *rngs)
    assert diff.shape == (N_RESAMPLES,)
    assert str(N_RESAMPLES) in METHOD_NOTE and str(BOOTSTRAP_SEED) in METHOD_NOTE
    assert "\n" not in METHOD_NOTE


def test_duplicate_trial_and_missing_reference_are_errors():
    with pytest.raises(HarnessError, match="DS pose 0 repeat 0 appears more than once"):
        paired_comparisons(_rows("NC", NC) + _rows("DS", {(0, 0): 1.0}) + _rows("DS", {(0, 0): 2.0}))
    with pytest.raises(HarnessError, match="reference controller 'NC'"):
        paired_comparisons(_rows("DS", DS))
    with pytest.raises(HarnessError, match="controller 'PDC'"):
        paired_comparisons(_rows("NC", NC), controllers=["PDC"])


def test_the_t_interval_is_students_on_the_pose_mean_differences():
    import math as _math

    from scipy import stats as sps

    from harness.experiment.stats import compare_pair

    ref = {(p, r): 1.0 for p in range(4) for r in range(3)}
    ctl = {(p, r): 1.0 + 0.1 * p + 0.01 * r for p in range(4) for r in range(3)}
    t = compare_pair("DS", "NC", ctl, ref, n_resamples=500, interval="t")
    b = compare_pair("DS", "NC", ctl, ref, n_resamples=500)
    means = [0.1 * p + 0.01 for p in range(4)]
    m = sum(means) / 4
    sd = _math.sqrt(sum((x - m) ** 2 for x in means) / 3)
    half = sps.t.ppf(0.975, 3) * sd / 2
    assert (t.diff_ci_low, t.diff_ci_high) == pytest.approx((m - half, m + half))
    assert t.diff_mean == b.diff_mean and t.spread_diff_ci_low == b.spread_diff_ci_low  # only the interval differs
    assert (b.diff_ci_low, b.diff_ci_high) != (t.diff_ci_low, t.diff_ci_high)
    with pytest.raises(Exception, match="analysis.interval"):
        compare_pair("DS", "NC", ctl, ref, interval="bca")


def test_the_interval_key_reaches_the_summary_and_stays_out_of_the_hash(tmp_path):
    from harness.config.schema import ExperimentConfig
    from harness.experiment.plan import TrialSpec, config_hash
    from harness.experiment.tables import summarize

    spec = TrialSpec("NC_p00_r00", "NC", 0, 0, False)
    assert config_hash(ExperimentConfig(), spec) == config_hash(ExperimentConfig(analysis={"interval": "t"}), spec)
    rows = [{"controller": c, "pose": p, "repeat": r, "status": "ok", "velocity_bl_per_min": 1.0 + (0.1 * p if c == "DS" else 0.0) + 0.01 * r}
            for c in ("NC", "DS") for p in range(3) for r in range(2)]  # fmt: skip
    t = summarize(rows, interval="t")["controllers"]["DS"]["paired"]
    b = summarize(rows)["controllers"]["DS"]["paired"]
    assert t.diff_mean == b.diff_mean and t.diff_ci_high > b.diff_ci_high
    from harness.experiment.stats import METHOD_NOTE
    from harness.experiment.tables import T_NOTE, summary_markdown

    assert METHOD_NOTE + T_NOTE + "\n" in summary_markdown(summarize(rows, interval="t"), "x")
    plain = summary_markdown(summarize(rows), "x")
    assert METHOD_NOTE + "\n" in plain and T_NOTE not in plain
