"""The rounds of a precision-targeted run, simulator-free: the target, the predicted half-width,
the stop rules and the growth of the design (harness/experiment/precision.py)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from harness.config.schema import ExperimentConfig
from harness.core.errors import HarnessError
from harness.experiment.precision import (
    PointRound, Target, check_target, decide, needed_size, parse_target, pile_floor, predicted_halfwidth,
    read_point, resized, run_until,
)  # fmt: skip
from harness.experiment.stats import VarianceComponents

PILE = {"world": {"type": "rock_pile"}}


def comp(s_pile=math.nan, s_pose=0.05, s_repeat=0.1, piles=1):
    return VarianceComponents(piles, 5.0, 4.0, s_pile, s_pose, s_repeat)


@pytest.mark.parametrize(
    "args, message",
    [
        ((0.0, 5, None), "must be a positive number"),
        ((float("nan"), 5, None), "must be a positive number"),
        ((0.05, None, None), "--max-poses N or --max-piles N"),
        ((0.05, 5, 5), "--max-poses N or --max-piles N"),
        ((None, 5, None), "only with --until-halfwidth"),
        ((0.05, 0, None), "must be >= 1"),
    ],
)
def test_bad_targets_are_one_line_errors(args, message):
    with pytest.raises(HarnessError, match=message):
        parse_target(*args)


def test_a_target_names_its_level():
    assert parse_target(None, None, None) is None
    assert parse_target(0.05, None, 8) == Target(0.05, "piles", 8)
    assert parse_target(0.1, 10, None) == Target(0.1, "poses", 10)


def test_predicted_halfwidth_one_pile_and_over_piles():
    c = comp(s_pile=0.2)
    one = predicted_halfwidth(c, 1, 5, 4, "percentile")
    assert math.isclose(one, 1.959963984540054 * math.sqrt(0.8 * (0.05**2 + 0.1**2 / 4) / 5 + 0.75 * 0.1**2 / 20))
    many = predicted_halfwidth(c, 4, 5, 4, "t")
    from scipy import stats

    assert math.isclose(many, stats.t.ppf(0.975, 3) * math.sqrt(0.2**2 / 4 + 0.05**2 / 20 + 0.1**2 / 80))
    boot = predicted_halfwidth(c, 4, 5, 4, "percentile")
    v = 0.75 * (0.2**2 + 0.05**2 / 5 + 0.1**2 / 20) / 4 + (0.8 * (0.05**2 + 0.1**2 / 4) / 5 + 0.75 * 0.1**2 / 20) / 4
    assert math.isclose(boot, 1.959963984540054 * math.sqrt(v))
    # one pile ignores the pile level (the pile is fixed); unknown levels count as 0
    assert predicted_halfwidth(comp(s_pile=5.0), 1, 5, 4, "t") == predicted_halfwidth(comp(), 1, 5, 4, "t")
    assert predicted_halfwidth(comp(), 1, 1, 4, "t") == math.inf
    assert math.isclose(pile_floor(c, 4, "t"), stats.t.ppf(0.975, 3) * 0.2 / 2)


def test_the_percentile_prediction_matches_the_bootstrap():
    from harness.experiment.intervals import percentile

    rng = np.random.default_rng(1)
    for k, p, r, s_pile, s_pose, s_rep in [(1, 5, 4, 0.0, 0.05, 0.12), (4, 5, 4, 0.03, 0.05, 0.12)]:
        widths = []
        for _ in range(200):
            d = rng.normal(0, s_pile, (k, 1, 1)) + rng.normal(0, s_pose, (k, p, 1)) + rng.normal(0, s_rep, (k, p, r))
            low, high = percentile(d, rng, 1000)
            widths.append((high - low) / 2)
        expected = predicted_halfwidth(VarianceComponents(k, p, r, s_pile, s_pose, s_rep), k, p, r, "percentile")
        assert abs(np.mean(widths) / expected - 1) < 0.08


def test_needed_size_is_the_smallest_that_reaches_the_target():
    c = comp(s_pile=0.1)
    n = needed_size(c, (4, 5, 4), "piles", 0.05, "percentile")
    assert predicted_halfwidth(c, n, 5, 4, "percentile") <= 0.05 < predicted_halfwidth(c, n - 1, 5, 4, "percentile")
    # over 4 piles the pile level alone leaves more than 0.05: no pose count reaches it
    assert pile_floor(c, 4, "percentile") > 0.05
    assert needed_size(c, (4, 5, 4), "poses", 0.05, "percentile", limit=200) is None


def _cfg(**trial):
    return ExperimentConfig.model_validate({**PILE, "controllers": ["NC", "DS"], "trial": trial})


def test_decide_reached_cap_and_growth():
    cfg = _cfg(poses=5, repeats=4)
    target = Target(0.05, "poses", 12)
    ok = decide([PointRound("", {"DS - NC": 0.04}, {"DS - NC": comp()})], cfg, target)
    assert ok.stop and ok.reason == "reached"
    wide = decide([PointRound("", {"DS - NC": 0.09}, {"DS - NC": comp(s_pose=0.1, s_repeat=0.2)})], cfg, target)
    assert not wide.stop and wide.reason == "continue"
    assert 6 <= wide.size <= 10  # grows by at least one, at most doubling
    capped = decide([PointRound("", {"DS - NC": 0.09}, {"DS - NC": comp()})], _cfg(poses=12), target)
    assert capped.stop and capped.reason == "cap" and "0.090 > 0.05" in capped.text
    # an undefined interval is never narrow enough
    assert not decide([PointRound("", {"DS - NC": math.inf}, {})], cfg, target).stop


def test_decide_says_when_the_piles_dominate():
    cfg = _cfg(poses=5, repeats=4, piles=3)
    d = decide([PointRound("", {"DS - NC": 0.2}, {"DS - NC": comp(s_pile=0.3, piles=3)})], cfg, Target(0.05, "poses", 20))
    assert d.stop and d.reason == "piles dominate" and "add piles" in d.text
    grow = decide([PointRound("", {"DS - NC": 0.2}, {"DS - NC": comp(s_pile=0.3, piles=3)})], cfg, Target(0.05, "piles", 8))
    assert not grow.stop and grow.size == 6


def test_the_widest_pair_of_any_point_decides():
    cfg = _cfg(poses=5)
    points = [PointRound("a", {"DS - NC": 0.01}, {"DS - NC": comp()}), PointRound("b", {"DS - NC": 0.2}, {"DS - NC": comp()})]
    d = decide(points, cfg, Target(0.05, "poses", 40))
    assert not d.stop and d.widest == ("b", "DS - NC", 0.2)


def test_check_target_refuses_what_cannot_grow():
    with pytest.raises(HarnessError, match="one pile"):
        check_target(ExperimentConfig(), Target(0.05, "piles", 4), "x")
    with pytest.raises(HarnessError, match="already has 6 poses"):
        check_target(_cfg(poses=6), Target(0.05, "poses", 5), "x")
    with pytest.raises(HarnessError, match="compares no pair"):
        check_target(ExperimentConfig.model_validate({**PILE, "controllers": ["NC"]}), Target(0.05, "poses", 9), "x")


def test_resized_changes_one_level():
    cfg = _cfg(poses=5, piles=2)
    assert resized(cfg, "poses", 7).trial.poses == 7 and resized(cfg, "piles", 4).trial.piles == 4
    assert resized(cfg, "piles", 4).trial.poses == 5


def _rows(n_poses, spread, seed=0):
    rng = np.random.default_rng(seed)
    rows = []
    for p in range(n_poses):
        for r in range(4):
            v = 1.0 + rng.normal() * 0.3
            rows += [
                {"trial_id": f"NC{p}{r}", "controller": "NC", "pose": p, "repeat": r, "pile": 0, "status": "ok", "velocity_bl_per_min": v},
                {"trial_id": f"DS{p}{r}", "controller": "DS", "pose": p, "repeat": r, "pile": 0, "status": "ok",
                 "velocity_bl_per_min": v + 0.1 + rng.normal() * spread},
            ]  # fmt: skip
    return rows


def test_run_until_grows_until_reached_and_logs_every_round():
    ran, lines = [], []
    target = Target(0.05, "poses", 40)

    def read(cfg):
        return cfg, [read_point("", _rows(cfg.trial.poses, 0.2), cfg)]

    code, log, last = run_until(
        _cfg(poses=3), target, run_round=lambda c: ran.append(c.trial.poses) or 0, read_round=read,
        grow=lambda c, n: resized(c, "poses", n), log=lines.append,
    )  # fmt: skip
    assert code == 0 and log.reason in ("reached", "cap")
    assert ran == sorted(ran) and len(set(ran)) == len(ran) and ran[0] == 3
    assert all(b <= 2 * a for a, b in zip(ran, ran[1:]))
    assert len(lines) == len(log.rounds) == len(ran)
    assert last.trial.poses == ran[-1]
    if log.reason == "reached":
        assert max(log.rounds[-1]["halfwidths"].values()) <= 0.05
    assert log.as_dict()["rounds"][0]["poses"] == 3


def test_read_point_halfwidths_are_half_the_summary_intervals():
    cfg = _cfg(poses=4)
    point = read_point("", _rows(4, 0.2), cfg)
    from harness.experiment.tables import summarize

    ds = summarize(_rows(4, 0.2), "NC")["controllers"]["DS"]["paired"]
    assert point.halfwidths == {"DS - NC": (ds.diff_ci_high - ds.diff_ci_low) / 2}
    assert point.components["DS - NC"].s_repeat > 0
