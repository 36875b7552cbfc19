"""The confound metrics (amplitudes, torque limit, self-contacts, ground contact) by value, from
hand-made arrays and contact points; and old time series without their fields still load."""

from __future__ import annotations

import math

import numpy as np
import pytest

from harness.config.schema import ExperimentConfig, PlaneConfig
from harness.sim import metrics
from harness.sim.timeseries import OPTIONAL_FIELDS, TrialSeries

ROBOT, GROUND, ROCK = 1, 0, 7


def point(body_a, body_b, link_a, link_b, distance=-0.001):
    """A PyBullet contact point tuple: (flag, bodyA, bodyB, linkA, linkB, posA, posB, normal, distance, ...)."""
    return (0, body_a, body_b, link_a, link_b, (0, 0, 0), (0, 0, 0), (0, 0, 1), distance, 1.0)


def test_read_contacts_classifies_links_and_pairs():
    points = [
        point(ROBOT, GROUND, -1, -1),  # base link (0) on the ground
        point(ROBOT, GROUND, 3, -1),  # link 4 on the ground
        point(ROBOT, GROUND, 3, -1),  # same link, second point
        point(ROCK, ROBOT, -1, 5),  # link 6 on a rock, robot as body B
        point(ROBOT, ROCK, 8, -1, distance=0.002),  # too far apart: not touching
        point(ROBOT, ROBOT, 9, 2),  # links 10 and 3 touch
        point(ROBOT, ROBOT, 2, 14),  # links 3 and 15 touch
        point(ROBOT, ROBOT, 4, 5),  # links 5 and 6 are adjacent: never counted
    ]
    n_ground, n_obstacle, pairs = metrics.read_contacts(points, ROBOT, GROUND)
    assert (n_ground, n_obstacle) == (2, 1)
    assert pairs == {3: (1 << 10) | (1 << 15)}


def test_self_contact_fraction_and_onsets():
    # 6 rows, contacts sampled on rows 0, 2, 4 (the others carry no information)
    sampled = np.array([True, False, True, False, True, False])
    bits = np.zeros((6, 17), dtype=np.int32)
    bits[0, 2] = 1 << 9  # pair (2, 9) at the first sample: an onset
    bits[2, 2] = (1 << 9) | (1 << 12)  # (2, 9) continues, (2, 12) starts
    bits[2, 5] = 1 << 16  # (5, 16) starts
    bits[4, 2] = 1 << 12  # (2, 12) continues, the others ended
    bits[5, 0] = 1 << 3  # not a sample row: ignored
    frac, onsets = metrics.self_contact_statistics(bits, sampled)
    assert frac == 1.0 and onsets == 3
    bits[4, 2] = (1 << 9) | (1 << 12)  # (2, 9) touching at the previous sample too: no onset
    assert metrics.self_contact_statistics(bits, sampled) == (1.0, 3)
    bits[2, 2] = 1 << 12  # now (2, 9) lets go at the second sample and touches again at the third
    assert metrics.self_contact_statistics(bits, sampled) == (1.0, 4)
    bits[0] = 0
    assert metrics.self_contact_statistics(bits, sampled) == (pytest.approx(2 / 3), 3)
    assert all(math.isnan(x) for x in metrics.self_contact_statistics(bits, np.zeros(6, dtype=bool)))


def test_ground_and_obstacle_contact_fractions():
    ground = np.array([4, -1, 0, -1, 17, 0], dtype=np.int8)  # -1: between samples
    obstacle = np.array([2, -1, 5, -1, 0, 0], dtype=np.int8)
    g, o, only = metrics.contact_statistics(ground, obstacle, links=17)
    assert g == pytest.approx((4 + 0 + 17 + 0) / 17 / 4)
    assert o == pytest.approx((2 + 5 + 0 + 0) / 17 / 4)
    assert only == 0.25  # the sample with 5 links on rocks and none on the ground


def test_torque_limit_fraction_uses_only_the_given_joints():
    tau = np.zeros((5, 4))
    tau[0, 0] = 7.0  # lateral joint at the limit
    tau[1, 2] = -6.995  # within the tolerance of -7
    tau[2, 1] = 7.0  # dorsal joint: not counted for the lateral plane
    tau[3, 0] = 6.9  # below
    lateral = np.array([0, 2])
    assert metrics.torque_limit_fraction(tau, lateral, 7.0) == pytest.approx(2 / 5)
    assert metrics.torque_limit_fraction(tau, np.array([1, 3]), 7.0) == pytest.approx(1 / 5)


def test_amplitudes_over_windows_on_the_body():
    plane = PlaneConfig()  # L = 1/3, c = 3, v = 2 / (3 pi)
    t = np.array([0.0, 0.0])
    # at t = 0 ids 1, 2, 3 have centres 5/6, 1/2, 1/6 (on the body); id 0 at 7/6 and id 4 at
    # -1/6 are off it; -1 is an empty slot
    ids = np.array([[0, 1, 2, 3, 4], [-1, 1, 2, 3, 4]])
    use = metrics.on_body(plane, ids, t)
    assert use.tolist() == [[False, True, True, True, False], [False, True, True, True, False]]
    amp = np.array([[9.0, 0.1, 0.2, 0.3, 9.0], [9.0, 0.4, 0.5, 0.6, 9.0]])
    median, p95 = metrics.amplitude_statistics(amp, use)
    assert median == pytest.approx(0.35)
    assert p95 == pytest.approx(np.percentile([0.1, 0.2, 0.3, 0.4, 0.5, 0.6], 95))
    # the windows move: 1.5 s later id 1's centre (5/6 + 1.5 v = 1.152) is past the tail
    later = metrics.on_body(plane, ids[:1], np.array([1.5]))
    assert later.tolist() == [[False, False, True, True, True]]
    assert metrics.on_body(PlaneConfig(window_travel=False), np.array([[0, 1, 2]]), np.array([5.0])).all()


def small_series(rows=8):
    ts = TrialSeries.allocate(rows, 16, 5, 5)
    ts.t[:] = np.arange(rows) / 60.0
    ts.lateral.window_id[:] = [0, 1, 2, 3, 4]
    ts.dorsal.window_id[:] = [0, 1, 2, 3, 4]
    return ts


def test_score_reports_the_confound_metrics():
    ts = small_series()
    ts.lateral.amp[:] = [0.0, 0.7, 0.8, 0.9, 0.0]
    ts.dorsal.amp[:] = [0.0, -0.2, 0.1, 0.0, 0.0]
    ts.tau_motor[2, 0] = -7.0
    ts.ground_contacts[::4] = [17, 0]
    ts.obstacle_contacts[::4] = [0, 3]
    ts.self_contacts[4, 1] = 1 << 5
    m = metrics.score(ts, ExperimentConfig(), wall_s=1.0)
    assert set(metrics.CONFOUND_METRICS) <= m.keys() and set(m) == set(metrics.METRIC_NAMES)
    assert m["lateral_amp_median_rad"] == pytest.approx(0.8)
    assert m["dorsal_abs_amp_median_rad"] == pytest.approx(0.1)
    assert m["lateral_torque_limit_frac"] == pytest.approx(1 / 8) and m["dorsal_torque_limit_frac"] == 0.0
    assert m["ground_contact_frac"] == pytest.approx(0.5) and m["obstacles_only_frac"] == 0.5
    assert m["self_contact_frac"] == 0.5 and m["self_contact_events"] == 1


def test_series_without_the_new_fields_still_load_and_score():
    ts = small_series()
    old = {k: v for k, v in ts.to_arrays().items() if k not in OPTIONAL_FIELDS}
    loaded = TrialSeries.from_arrays(old)
    assert all(getattr(loaded, name) is None for name in OPTIONAL_FIELDS)
    assert set(loaded.truncated(4).to_arrays()) == set(old)
    m = metrics.score(loaded, ExperimentConfig(), wall_s=1.0)
    assert math.isnan(m["lateral_torque_limit_frac"]) and math.isnan(m["self_contact_events"])
    assert m["lateral_amp_median_rad"] == 0.0
    again = TrialSeries.from_arrays(ts.to_arrays())
    for name in OPTIONAL_FIELDS:
        np.testing.assert_array_equal(getattr(again, name), getattr(ts, name))
