"""Value tests of a trial's published numbers: score, mode statistics and the stability rule.

Every expected number below is worked out by hand in the comments; no simulator runs.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from harness.config.schema import ExperimentConfig
from harness.sim.metrics import JOINT_SPEED_FAILURE, check_stability, mode_statistics, score, stability_problem
from harness.sim.timeseries import TrialSeries

REL = 1e-12


def _cfg(**trial) -> ExperimentConfig:
    # body length = modules * module + 2 * end cap = 2 * 0.25 + 2 * 0.125 = 0.75 m
    # (0.5 m without the head and tail pieces)
    return ExperimentConfig.model_validate(
        {
            "snake": {"modules": 2, "module_length_m": 0.25, "end_cap_length_m": 0.125},
            "trial": {"control_rate_hz": 2.0, **trial},
        }
    )


def _series(t: np.ndarray, centroid: np.ndarray) -> dict[str, np.ndarray]:
    """A trial's logged arrays (the keys of timeseries.npz), one window per plane, always NC."""
    n = len(t)
    out = {"t": t, "centroid": centroid, "max_link_speed": np.zeros(n)}
    for key in ("q", "tau_ext", "setpoint"):
        out[key] = np.zeros((n, 2))
    for plane in ("lateral", "dorsal"):
        for key in ("amp", "amp_rate", "absition"):
            out[f"{plane}_{key}"] = np.zeros((n, 1))
        out[f"{plane}_mode"] = np.zeros((n, 1), dtype=np.int8)
        out[f"{plane}_window_id"] = np.zeros((n, 1), dtype=np.int64)
    return out


def _score(arrays: dict[str, np.ndarray], cfg: ExperimentConfig, wall_s: float) -> dict:
    return score(TrialSeries.from_arrays(arrays), cfg, wall_s)


# Control rate 2 Hz: samples every 0.5 s; the path is sampled every 2 samples (once per simulated
# second) plus the end point. The clock starts at 1.0 s so that elapsed = t[-1] - t[0] = 2.5 s.
T = 1.0 + 0.5 * np.arange(6)
CENTROID = np.array(
    [
        [0.0, 0.0, 0.0],  # k = 0: path point
        [1.0, 0.0, 5.0],  # k = 1: between path points (a path through every sample differs)
        [3.0, 0.0, 1.0],  # k = 2: path point
        [9.0, 9.0, 9.0],  # k = 3: between path points
        [3.0, 4.0, 2.0],  # k = 4: path point
        [6.0, 8.0, 7.0],  # k = 5: end point, off the once-per-second grid, appended
    ]
)


START = np.array([2.0, -1.0, 0.5])  # the series starts away from the origin


def test_score_is_planar_in_body_lengths_including_the_end_pieces():
    m = _score(_series(T, CENTROID + START), _cfg(), wall_s=2.0)
    assert m["sim_s"] == 2.5
    # planar |(6, 8)| = 10 m (3-D would be sqrt(100 + 49))
    assert m["displacement_m"] == pytest.approx(10.0, rel=REL)
    # 10 m / 0.75 m (with 0.5 m, without the end pieces, it would be 20)
    assert m["displacement_bl"] == pytest.approx(40.0 / 3.0, rel=REL)
    # 40/3 BL in 2.5 s = 40/3 / (2.5 / 60) = 320 BL/min
    assert m["velocity_bl_per_min"] == pytest.approx(320.0, rel=REL)
    # (0,0) -> (3,0) -> (3,4) -> (6,8): 3 + 4 + 5 (z ignored, k = 1 and 3 skipped)
    assert m["path_length_m"] == pytest.approx(12.0, rel=REL)
    assert m["wall_s"] == 2.0
    assert m["real_time_factor"] == pytest.approx(1.25, rel=REL)


def test_score_path_does_not_double_count_an_end_point_on_the_grid():
    # 5 samples: path points k = 0, 2, 4 and k = 4 is also the end point
    m = _score(_series(T[:5], CENTROID[:5] + START), _cfg(), wall_s=1.0)
    assert m["path_length_m"] == pytest.approx(7.0, rel=REL)  # 3 + 4
    assert m["sim_s"] == 2.0
    assert m["displacement_m"] == pytest.approx(5.0, rel=REL)
    # 5 / 0.75 BL in 2 s = 20/3 * 30 = 200 BL/min
    assert m["velocity_bl_per_min"] == pytest.approx(200.0, rel=REL)


def test_score_path_rate_rounds_the_control_rate():
    # 240 / 92 = 2.6087 Hz divides the physics rate; once per second = round(2.6087) = 3 samples
    # (int() would give 2). Path points k = 0, 3 and the end point k = 5.
    cfg = _cfg(control_rate_hz=240.0 / 92.0)
    t = np.arange(6) / cfg.trial.control_rate_hz
    centroid = np.array([[0, 0, 0], [5, 5, 0], [1, 1, 0], [3, 0, 0], [7, 7, 0], [3, 4, 0]], dtype=float)
    m = _score(_series(t, centroid), cfg, wall_s=1.0)
    assert m["path_length_m"] == pytest.approx(3.0 + 4.0, rel=REL)


def test_score_path_of_a_sub_hertz_control_rate_uses_every_sample():
    # 0.5 Hz: round(0.5) = 0 samples per second, floored at 1 (every sample is a path point)
    cfg = _cfg(control_rate_hz=0.5)
    t = 2.0 * np.arange(3)
    centroid = np.array([[0, 0, 0], [3, 4, 0], [3, 0, 0]], dtype=float)
    m = _score(_series(t, centroid), cfg, wall_s=1.0)
    assert m["path_length_m"] == pytest.approx(9.0, rel=REL)
    assert m["displacement_m"] == pytest.approx(3.0, rel=REL)


def test_score_of_a_trial_shorter_than_a_second():
    # two samples 0.5 s apart (it failed at its second step): 0.75 m = 1 BL in 0.5 s = 120 BL/min;
    # the wall clock took 0.25 s: real-time factor 2
    t = np.array([0.0, 0.5])
    centroid = np.array([[1.0, 1.0, 0.0], [1.45, 1.6, 0.0]])  # (0.45, 0.6): 0.75 m
    m = _score(_series(t, centroid), _cfg(), wall_s=0.25)
    assert m["sim_s"] == 0.5
    assert m["displacement_bl"] == pytest.approx(1.0, rel=REL)
    assert m["velocity_bl_per_min"] == pytest.approx(120.0, rel=REL)
    assert m["path_length_m"] == pytest.approx(0.75, rel=REL)
    assert m["real_time_factor"] == pytest.approx(2.0, rel=REL)


def test_score_of_a_trial_that_failed_at_its_first_sample():
    m = _score(_series(T[:1], CENTROID[:1]), _cfg(), wall_s=0.0)
    assert m["sim_s"] == 0.0
    assert m["displacement_m"] == 0.0
    assert m["velocity_bl_per_min"] == 0.0
    assert m["path_length_m"] == 0.0
    assert math.isnan(m["real_time_factor"])


def test_score_includes_both_planes_mode_statistics():
    arrays = _series(T, CENTROID)
    arrays["dorsal_mode"] = np.array([[0], [0], [1], [1], [2], [2]], dtype=np.int8)
    m = _score(arrays, _cfg(), wall_s=1.0)
    assert (m["lateral_frac_nc"], m["lateral_frac_pdc"], m["lateral_frac_ndc"], m["lateral_switches"]) == (1.0, 0.0, 0.0, 0)
    assert m["dorsal_frac_nc"] == pytest.approx(1 / 3, rel=REL)
    assert m["dorsal_frac_pdc"] == pytest.approx(1 / 3, rel=REL)
    assert m["dorsal_frac_ndc"] == pytest.approx(1 / 3, rel=REL)
    assert m["dorsal_switches"] == 2


# ------------------------------------------------------------------------------- modes ---
# 3 slots, 6 steps; -1 = empty slot. Slot 0 is reused at step 3 (window 0 -> window 3), slot 1
# empties at step 4 and is reused by window 4 at step 5.
WINDOW_ID = np.array(
    [
        [0, 1, -1],
        [0, 1, -1],
        [0, 1, 2],
        [3, 1, 2],
        [3, -1, 2],
        [3, 4, 2],
    ]
)
MODE = np.array(
    [
        [0, 1, -1],
        [1, 1, -1],  # slot 0, window 0: NC -> PDC, a switch (1)
        [1, 2, 0],  # slot 1, window 1: PDC -> NDC, a switch (2)
        [0, 2, 0],  # slot 0: 1 -> 0 but window 0 -> 3: a new window, no switch
        [0, -1, 2],  # slot 2, window 2: NC -> NDC, a switch (3); slot 1 empties: no switch
        [0, 1, 2],  # slot 1: window 4 is born in PDC: no switch
    ]
)
# window-time alive: 2 + 2 + 3 + 3 + 2 + 3 = 15 slot-steps (of 18)
# NC: 1 + 0 + 1 + 2 + 1 + 1 = 6; PDC: 1 + 2 + 1 + 0 + 0 + 1 = 5; NDC: 0 + 0 + 1 + 1 + 1 + 1 = 4


def test_mode_fractions_count_live_windows_only_and_switches_within_a_window():
    out = mode_statistics(MODE, WINDOW_ID, "lateral")
    assert out == {
        "lateral_frac_nc": pytest.approx(6 / 15, rel=REL),
        "lateral_frac_pdc": pytest.approx(5 / 15, rel=REL),
        "lateral_frac_ndc": pytest.approx(4 / 15, rel=REL),
        "lateral_switches": 3,
    }
    assert set(out) == {"lateral_frac_nc", "lateral_frac_pdc", "lateral_frac_ndc", "lateral_switches"}


def test_mode_statistics_ignore_whatever_an_empty_slot_holds():
    # the controller resets an empty slot's mode to 0; garbage there must not count either
    mode = MODE.copy()
    empty = WINDOW_ID < 0
    assert empty.sum() == 3  # (0, 2), (1, 2), (4, 1)
    mode[empty] = np.array([0, 2, 1])  # slot 2 "switches" 0 -> 2 while empty, then "holds" NDC
    out = mode_statistics(mode, WINDOW_ID, "dorsal")
    assert out["dorsal_frac_nc"] == pytest.approx(6 / 15, rel=REL)
    assert out["dorsal_frac_pdc"] == pytest.approx(5 / 15, rel=REL)
    assert out["dorsal_frac_ndc"] == pytest.approx(4 / 15, rel=REL)
    assert out["dorsal_switches"] == 3


def test_mode_statistics_switch_back_and_forth_in_one_window():
    window_id = np.zeros((5, 1), dtype=np.int64)
    mode = np.array([[0], [1], [0], [2], [0]])
    out = mode_statistics(mode, window_id, "lateral")
    assert out["lateral_switches"] == 4
    assert out["lateral_frac_nc"] == pytest.approx(3 / 5, rel=REL)


def test_mode_statistics_without_any_live_window():
    out = mode_statistics(np.full((3, 2), -1), np.full((3, 2), -1), "dorsal")
    assert out == {"dorsal_frac_nc": 0.0, "dorsal_frac_pdc": 0.0, "dorsal_frac_ndc": 0.0, "dorsal_switches": 0}


# --------------------------------------------------------------------------- stability ---
LIMIT = math.pi / 2


def _stable_state(n: int = 4):
    q = np.zeros(n)
    qd = np.zeros(n)
    centres = np.zeros((n + 1, 3))
    speeds = np.zeros(n + 1)
    return q, qd, centres, speeds


def test_a_still_robot_is_stable():
    assert check_stability(*_stable_state(), ExperimentConfig()) is None


@pytest.mark.parametrize("beyond, fails", [(0.3, True), (0.21, True), (0.19, False), (0.1, False), (-0.1, False)])
@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_joint_limit_tolerance(beyond, fails, sign):
    q, qd, centres, speeds = _stable_state()
    q[2] = sign * (LIMIT + beyond)
    reason = check_stability(q, qd, centres, speeds, ExperimentConfig())
    if fails:
        assert reason == f"joint through its limit by {beyond:.2f} rad (> 0.2 rad)"
    else:
        assert reason is None


def test_joint_exactly_at_the_tolerance_passes():
    # limit 0.25, q = 0.45: 0.45 - 0.25 == 0.2 exactly in floating point; the rule is "> 0.2"
    cfg = ExperimentConfig.model_validate({"snake": {"joint_limit_rad": 0.25}})
    q, qd, centres, speeds = _stable_state()
    q[1] = 0.45
    assert float(q[1]) - 0.25 == 0.2
    assert check_stability(q, qd, centres, speeds, cfg) is None
    q[1] = np.nextafter(0.45, 1.0)
    assert check_stability(q, qd, centres, speeds, cfg) is not None


def test_joint_limit_is_the_configured_one():
    cfg = ExperimentConfig.model_validate({"snake": {"joint_limit_rad": 1.0}})
    q, qd, centres, speeds = _stable_state()
    q[0] = 1.25  # 0.25 past 1.0 rad (well inside pi / 2)
    assert check_stability(q, qd, centres, speeds, cfg) == "joint through its limit by 0.25 rad (> 0.2 rad)"
    q[0] = 1.15
    assert check_stability(q, qd, centres, speeds, cfg) is None


def test_joint_speed_clamp():
    assert JOINT_SPEED_FAILURE == 90.0  # 0.9 x PyBullet's 100 rad/s clamp
    q, qd, centres, speeds = _stable_state()
    qd[1] = 89.9
    assert check_stability(q, qd, centres, speeds, ExperimentConfig()) is None
    qd[1] = 90.0
    assert check_stability(q, qd, centres, speeds, ExperimentConfig()) == "joint speed at PyBullet's clamp (90.0 rad/s)"
    qd[1] = -95.0
    assert check_stability(q, qd, centres, speeds, ExperimentConfig()) == "joint speed at PyBullet's clamp (95.0 rad/s)"


@pytest.mark.parametrize("factor, fails", [(3.9, False), (4.0, False), (4.1, True)])
def test_one_step_launch_rule(factor, fails):
    # limit 5 m/s: one step at 3.9 x passes, 4.1 x fails at once (no time above the limit yet)
    q, qd, centres, speeds = _stable_state()
    speeds[3] = factor * 5.0
    reason = check_stability(q, qd, centres, speeds, ExperimentConfig(), fast_for_s=0.0)
    if fails:
        assert reason == f"link launched at {factor * 5.0:.2f} m/s (> 4 x trial.max_link_speed_m_s = 5.0)"
    else:
        assert reason is None


def test_above_the_limit_without_a_duration_is_not_a_launch():
    q, qd, centres, speeds = _stable_state()
    speeds[3] = 19.0  # above 5 m/s, below 4 x 5; fast_for_s defaults to 0: just started
    assert check_stability(q, qd, centres, speeds, ExperimentConfig()) is None


def test_launch_window_rule():
    cfg = ExperimentConfig()  # 5 m/s for 0.1 s
    q, qd, centres, speeds = _stable_state()
    speeds[0] = 5.5
    assert check_stability(q, qd, centres, speeds, cfg, fast_for_s=0.1) == (
        "link launched: above trial.max_link_speed_m_s = 5.0 m/s for 0.10 s"
    )
    # 5 of 6 control steps at 60 Hz: not yet
    assert check_stability(q, qd, centres, speeds, cfg, fast_for_s=5 / 60) is None
    # 6 steps counted as 6 * (1/60), which is 0.1 up to rounding
    assert check_stability(q, qd, centres, speeds, cfg, fast_for_s=6 * (1 / 60)) is not None
    # the window is "at least launch_window_s", with 1e-9 s of slack for the step count's rounding
    assert check_stability(q, qd, centres, speeds, cfg, fast_for_s=0.1 - 1e-9) is not None
    assert check_stability(q, qd, centres, speeds, cfg, fast_for_s=0.1 - 2e-9) is None
    # at the limit, not above it: never launched
    speeds[0] = 5.0
    assert check_stability(q, qd, centres, speeds, cfg, fast_for_s=10.0) is None


def test_launch_rule_uses_the_configured_limit_and_window():
    cfg = ExperimentConfig.model_validate({"trial": {"max_link_speed_m_s": 2.0, "launch_window_s": 0.5}})
    q, qd, centres, speeds = _stable_state()
    speeds[0] = 2.5
    assert check_stability(q, qd, centres, speeds, cfg, fast_for_s=0.4) is None
    assert check_stability(q, qd, centres, speeds, cfg, fast_for_s=0.5) is not None
    speeds[0] = 8.1  # > 4 x 2
    assert check_stability(q, qd, centres, speeds, cfg) == "link launched at 8.10 m/s (> 4 x trial.max_link_speed_m_s = 2.0)"


@pytest.mark.parametrize(
    "centre, fails",
    [
        ((6.0, 8.0, 0.0), False),  # 10 m from the origin: on the edge
        ((6.0, 8.01, 0.0), True),
        ((-10.01, 0.0, 0.0), True),
        ((0.0, 0.0, 50.0), False),  # the extent is planar
        ((0.0, 9.9, -1.0), False),
        ((0.0, 0.0, -1.01), True),  # fell through the ground
    ],
)
def test_out_of_the_world(centre, fails):
    q, qd, centres, speeds = _stable_state()
    centres[2] = centre
    reason = check_stability(q, qd, centres, speeds, ExperimentConfig())
    assert reason == ("robot out of the world (beyond world.extent_m = 10.0 m)" if fails else None)


def test_out_of_the_world_is_per_link():
    # two links 7 m and 8 m from the origin: each inside 10 m (together |.| = sqrt(113) > 10)
    q, qd, centres, speeds = _stable_state()
    centres[0] = (7.0, 0.0, 0.0)
    centres[4] = (0.0, 8.0, 0.0)
    assert check_stability(q, qd, centres, speeds, ExperimentConfig()) is None


@pytest.mark.parametrize("which", ["q", "qd", "centres", "speeds"])
def test_nan_anywhere_is_unstable(which):
    state = dict(zip(("q", "qd", "centres", "speeds"), _stable_state()))
    state[which].flat[1] = np.nan
    assert check_stability(**state, cfg=ExperimentConfig()) == "NaN in the robot's state"


@pytest.mark.parametrize("total", [math.nan, math.inf, -math.inf])
def test_the_scalar_check_takes_any_sum_of_the_state_for_finiteness(total):
    # the trial loop passes the sum of the link speeds and of the centroid's coordinates
    assert stability_problem(0.0, 0.0, total, 0.0, 0.0, 0.0, ExperimentConfig()) == "NaN in the robot's state"
    assert stability_problem(0.0, 0.0, 1e300, 0.0, 0.0, 0.0, ExperimentConfig()) is None


def test_the_scalar_check_is_the_array_check_on_the_arrays_reductions():
    cfg = ExperimentConfig()
    rng = np.random.default_rng(4)
    reasons = set()
    for _ in range(400):
        q = rng.normal(0.0, 1.0, 4)
        qd = rng.normal(0.0, 40.0, 4)
        centres = rng.normal(0.0, 4.0, (5, 3))
        speeds = np.abs(rng.normal(0.0, 2.0, 5))
        fast = float(rng.uniform(0.0, 1.0))
        xy = centres[:, :2]
        scalar = stability_problem(
            max(abs(x) for x in q), max(abs(x) for x in qd), float(speeds.sum() + centres.sum()), float(speeds.max()),
            max(math.hypot(x, y) for x, y in xy), float(centres[:, 2].min()), cfg, fast,
        )  # fmt: skip
        arrays = check_stability(q, qd, centres, speeds, cfg, fast)
        assert scalar == arrays
        reasons.add(None if arrays is None else arrays.split(" ")[0])
    assert len(reasons) >= 4  # several rules were reached


def test_a_fast_link_without_a_duration_is_not_yet_launched():
    # fast_for_s defaults to 0: one fast step is a contact impulse, not a launch
    cfg = ExperimentConfig()
    q, qd, centres, speeds = _stable_state()
    speeds[2] = 1.5 * cfg.trial.max_link_speed_m_s
    assert check_stability(q, qd, centres, speeds, cfg) is None
    assert stability_problem(0.0, 0.0, 0.0, float(speeds[2]), 0.0, 0.0, cfg) is None
