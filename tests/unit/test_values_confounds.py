"""Value tests of the confound metrics (amplitudes on the body, torque limit, contacts).

Hand-made contact points, torques and window ids; every expected number is worked out in the
comments. No simulator runs.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from harness.config.schema import ExperimentConfig, PlaneConfig
from harness.sim.metrics import (
    CONFOUND_METRICS,
    CONTACT_DISTANCE_M,
    TORQUE_LIMIT_TOLERANCE_NM,
    amplitude_statistics,
    confound_metrics,
    contact_statistics,
    on_body,
    read_contacts,
    score,
    self_contact_statistics,
    torque_limit_fraction,
)
from harness.sim.timeseries import TrialSeries

REL = 1e-12
ROBOT, GROUND, ROCK = 1, 0, 5


def point(body_a, body_b, link_a, link_b, distance=0.0):
    """A PyBullet contact point: (flag, bodyA, bodyB, linkA, linkB, posA, posB, normal, distance, force)."""
    return (0, body_a, body_b, link_a, link_b, (0.0,) * 3, (0.0,) * 3, (0.0, 0.0, 1.0), distance, 1.0)


def test_read_contacts_by_hand():
    # PyBullet links -1 (base), 0, 1, ... are the robot's links 0, 1, 2, ... from the head
    points = [
        point(ROBOT, GROUND, -1, -1),  # link 0 on the ground
        point(ROBOT, GROUND, 2, -1, 0.0005),  # link 3 on the ground
        point(ROBOT, GROUND, 2, -1),  # the same link again: counted once
        point(GROUND, ROBOT, -1, 4),  # the robot as body B: link 5 on the ground
        point(ROBOT, ROCK, 3, 0, -0.001),  # link 4 on a rock (penetrating)
        point(ROBOT, GROUND, 6, -1, CONTACT_DISTANCE_M),  # link 7 at exactly 1 mm: touching
        point(ROBOT, GROUND, 7, -1, 0.002),  # link 8 2 mm away: not touching
        point(ROBOT, ROBOT, 0, 3),  # links 1 and 4 touch: bit 4 of pair entry 1
        point(ROBOT, ROBOT, 2, 3),  # links 3 and 4 are adjacent (meet at their joint): left out
        point(ROBOT, ROBOT, 5, -1),  # links 6 and 0, listed high first: bit 6 of entry 0
        point(ROBOT, ROBOT, 1, 3),  # links 2 and 4: bit 4 of entry 2
        point(ROBOT, ROBOT, 1, 5),  # links 2 and 6: bit 6 joins entry 2
    ]
    on_ground, on_obstacle, pairs = read_contacts(points, ROBOT, GROUND)
    assert (on_ground, on_obstacle) == (4, 1)  # links 0, 3, 5, 7; link 4
    assert pairs == {1: 1 << 4, 0: 1 << 6, 2: (1 << 4) | (1 << 6)}


def test_read_contacts_of_no_points():
    assert read_contacts([], ROBOT, GROUND) == (0, 0, {})


def test_on_body_of_travelling_windows():
    # L = 1/2, m = 50 (margin 0.1): c = floor(1.1 / 0.5) = 2; speed = (pi/4) / pi = 0.25.
    # Window id k has its centre at (2 - k) 0.5 + 0.25 + 0.25 t: at t = 0 ids 0..3 at 1.25, 0.75,
    # 0.25, -0.25; at t = 1 at 1.5, 1.0, 0.5, 0.0 (the ends count as on the body).
    plane = PlaneConfig(windows=2, window_slope=50.0, spatial_frequency=math.pi, temporal_frequency_rad_s=math.pi / 4)
    ids = np.array([[0, 1, 2, 3, -1], [0, 1, 2, 3, -1]])
    use = on_body(plane, ids, np.array([0.0, 1.0]))
    assert use.tolist() == [[False, True, True, False, False], [False, True, True, True, False]]


@pytest.mark.parametrize("overrides", [{"window_travel": False}, {"temporal_frequency_rad_s": 0.0}])
def test_static_windows_are_always_on_the_body(overrides):
    ids = np.array([[0, 1, -1], [0, 1, 2]])
    assert on_body(PlaneConfig(**overrides), ids, np.array([0.0, 50.0])).tolist() == [[True, True, False], [True, True, True]]


def test_amplitude_statistics_by_hand():
    amp = np.array([[5.0, 1.0], [2.0, 4.0], [3.0, 9.0]])
    use = np.array([[True, True], [True, True], [True, False]])  # 9 is not used
    # [1, 2, 3, 4, 5]: median 3; 95th percentile (linear) 1 + 0.95 * 4 = 4.8
    median, p95 = amplitude_statistics(amp, use)
    assert median == 3.0
    assert p95 == pytest.approx(4.8, rel=REL)
    assert all(math.isnan(v) for v in amplitude_statistics(amp, np.zeros_like(use)))


def test_torque_limit_fraction_by_hand():
    # limit 7 N m, tolerance 0.01: at the limit when |tau| >= 6.99
    assert TORQUE_LIMIT_TOLERANCE_NM == 0.01
    tau = np.array([[6.99, 0.0], [0.0, -7.0], [6.98, 0.0], [0.0, 0.0]])
    assert torque_limit_fraction(tau, np.array([0]), 7.0) == 0.25  # row 0
    assert torque_limit_fraction(tau, np.array([1]), 7.0) == 0.25  # row 1 (|-7|)
    assert torque_limit_fraction(tau, np.array([0, 1]), 7.0) == 0.5  # rows 0 and 1
    assert torque_limit_fraction(tau, np.array([0]), 6.99) == 0.5  # 6.98 >= 6.98 too
    assert math.isnan(torque_limit_fraction(np.zeros((0, 2)), np.array([0]), 7.0))
    assert torque_limit_fraction(np.array([[-7.5, 0.0]]), np.array([0]), 7.0) == 1.0  # one row


def test_self_contact_statistics_by_hand():
    bits = np.array([[0b100, 0], [0b100, 0], [0b1100, 0b10000], [0, 0]], dtype=np.int32)
    # touching in rows 0, 1, 2: 3/4; onsets: 1 (row 0, the start counts) + 0 + 2 (two new pairs)
    frac, onsets = self_contact_statistics(bits, np.array([True, True, True, True]))
    assert (frac, onsets) == (0.75, 3)
    # sampled rows 0, 2, 3 only: 2/3 touching; row 2 against row 0 still adds 2 new pairs
    frac, onsets = self_contact_statistics(bits, np.array([True, False, True, True]))
    assert frac == pytest.approx(2 / 3, rel=REL) and onsets == 3
    # a pair that stops and starts again is a new onset
    again = np.array([[0b100], [0], [0b100]], dtype=np.int32)
    assert self_contact_statistics(again, np.ones(3, dtype=bool)) == (pytest.approx(2 / 3, rel=REL), 2)
    assert all(math.isnan(v) for v in self_contact_statistics(bits, np.zeros(4, dtype=bool)))


def test_contact_statistics_by_hand():
    # samples where ground >= 0: rows 1, 2, 3; 4 links
    ground = np.array([-1, 3, 0, 2, -1], dtype=np.int8)
    obstacle = np.array([-1, 1, 1, 0, -1], dtype=np.int8)
    g, o, only = contact_statistics(ground, obstacle, 4)
    assert g == pytest.approx((0.75 + 0.0 + 0.5) / 3, rel=REL)
    assert o == pytest.approx((0.25 + 0.25 + 0.0) / 3, rel=REL)
    assert only == pytest.approx(1 / 3, rel=REL)  # row 2: on a rock, not on the ground
    assert all(math.isnan(v) for v in contact_statistics(np.full(3, -1), np.full(3, -1), 4))


def _series(**optional) -> TrialSeries:
    # 3 rows, 2 joints (modules = 2: joint 0 lateral, joint 1 dorsal), one window per plane
    arrays = {
        "t": np.array([0.0, 0.5, 1.0]),
        "centroid": np.zeros((3, 3)),
        "q": np.zeros((3, 2)),
        "tau_ext": np.zeros((3, 2)),
        "setpoint": np.zeros((3, 2)),
        "max_link_speed": np.zeros(3),
        **optional,
    }
    for plane, amp in (("lateral", [0.1, 0.2, 0.3]), ("dorsal", [-0.4, 0.2, -0.1])):
        arrays[f"{plane}_amp"] = np.array(amp)[:, None]
        for key in ("amp_rate", "absition"):
            arrays[f"{plane}_{key}"] = np.zeros((3, 1))
        arrays[f"{plane}_mode"] = np.zeros((3, 1), dtype=np.int8)
        arrays[f"{plane}_window_id"] = np.zeros((3, 1), dtype=np.int64)
    return TrialSeries.from_arrays(arrays)


CFG = ExperimentConfig.model_validate(
    {
        "snake": {"modules": 2},
        "controller": {"lateral": {"windows": 1, "window_travel": False}, "dorsal": {"windows": 1, "window_travel": False}},
    }
)


def test_confound_metrics_of_a_trial_by_hand():
    ts = _series(
        tau_motor=np.array([[7.0, 0.0], [7.0, 0.0], [0.0, -7.0]]),
        self_contacts=np.array([[4, 0, 0], [0, 0, 0], [0, 0, 0]], dtype=np.int32),
        ground_contacts=np.array([2, -1, 0], dtype=np.int8),
        obstacle_contacts=np.array([0, -1, 1], dtype=np.int8),
    )
    m = confound_metrics(ts, CFG)
    assert list(m) == list(CONFOUND_METRICS)
    # lateral amplitudes [0.1, 0.2, 0.3]: median 0.2, p95 0.1 + 0.95 * 2 * 0.1 = 0.29
    assert m["lateral_amp_median_rad"] == pytest.approx(0.2, rel=REL)
    assert m["lateral_amp_p95_rad"] == pytest.approx(0.29, rel=REL)
    # dorsal |amplitudes| [0.4, 0.2, 0.1]: median 0.2, p95 0.2 + 0.9 * 0.2 = 0.38
    assert m["dorsal_abs_amp_median_rad"] == pytest.approx(0.2, rel=REL)
    assert m["dorsal_abs_amp_p95_rad"] == pytest.approx(0.38, rel=REL)
    # joint 0 (lateral) at 7 N m in rows 0, 1; joint 1 (dorsal) in row 2
    assert m["lateral_torque_limit_frac"] == pytest.approx(2 / 3, rel=REL)
    assert m["dorsal_torque_limit_frac"] == pytest.approx(1 / 3, rel=REL)
    # contact samples: rows 0 and 2; 3 links. Self-contact in row 0 only: 1/2, one onset.
    assert (m["self_contact_frac"], m["self_contact_events"]) == (0.5, 1)
    assert m["ground_contact_frac"] == pytest.approx((2 / 3 + 0.0) / 2, rel=REL)
    assert m["obstacle_contact_frac"] == pytest.approx((0.0 + 1 / 3) / 2, rel=REL)
    assert m["obstacles_only_frac"] == 0.5  # row 2: on obstacles, off the ground
    # and score reports them
    assert {k: score(ts, CFG, 1.0)[k] for k in CONFOUND_METRICS} == pytest.approx(m, rel=REL)


def test_confound_metrics_of_a_result_without_the_optional_fields():
    m = confound_metrics(_series(), CFG)
    assert m["lateral_amp_median_rad"] == pytest.approx(0.2, rel=REL)
    for key in CONFOUND_METRICS[4:]:
        assert math.isnan(m[key]), key
    # torques alone: the contact metrics stay undefined
    m = confound_metrics(_series(tau_motor=np.zeros((3, 2))), CFG)
    assert (m["lateral_torque_limit_frac"], m["dorsal_torque_limit_frac"]) == (0.0, 0.0)
    assert all(math.isnan(m[key]) for key in CONFOUND_METRICS[6:])
    # contact counts without the self-contact bits: still undefined, all of them
    partial = _series(ground_contacts=np.array([1, 1, 1], dtype=np.int8), obstacle_contacts=np.zeros(3, dtype=np.int8))
    m = confound_metrics(partial, CFG)
    assert all(math.isnan(m[key]) for key in CONFOUND_METRICS[6:])
