"""The thrust metrics by hand: contact forces by source from PyBullet-shaped points, impulses,
thrust_obstacle_frac, and the time at the joint stops (no simulator)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from harness.config.schema import ExperimentConfig
from harness.sim import metrics
from harness.sim.timeseries import TrialSeries

ROBOT, GROUND, PEG, ROCK = 3, 0, 7, 8


def point(a, b, normal, n, f1=0.0, d1=(1.0, 0.0, 0.0), f2=0.0, d2=(0.0, 1.0, 0.0), link_a=-1, link_b=-1, distance=0.0):
    """A contact point as `getContactPoints` returns it."""
    return (0, a, b, link_a, link_b, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), normal, distance, n, f1, d1, f2, d2)


def test_contact_forces_by_source_and_pair_order():
    points = [
        point(ROBOT, GROUND, (0.0, 0.0, 1.0), 10.0, f1=2.0, f2=-1.0),  # robot is A: the force on A
        point(GROUND, ROBOT, (0.0, 0.0, -1.0), 4.0, f1=0.5, link_b=3, distance=0.002),  # robot is B: the opposite
        point(PEG, ROBOT, (1.0, 0.0, 0.0), 5.0, f2=3.0, link_b=15),
        point(ROBOT, ROBOT, (0.0, 1.0, 0.0), 9.0, link_a=2, link_b=6),  # internal: cancels
        point(ROCK, PEG, (0.0, 0.0, 1.0), 100.0),  # not the robot's
    ]
    ground, obstacle = metrics.contact_forces(points, ROBOT, GROUND)
    assert ground == (2.0 - 0.5, -1.0, 10.0 + 4.0)
    assert obstacle == (-5.0, -3.0, 0.0)
    assert metrics.contact_forces([], ROBOT, GROUND) == ((0.0, 0.0, 0.0), (0.0, 0.0, 0.0))


def test_impulses_split_along_the_direction():
    forces = np.array([[1.0, 5.0], [-2.0, 0.0], [0.0, 3.0], [0.5, -0.5]])
    push, resist = metrics.impulses(forces, np.array([1.0, 0.0]), 0.25)
    assert (push, resist) == (1.5 * 0.25, 2.0 * 0.25)
    diagonal = np.array([math.sqrt(0.5), math.sqrt(0.5)])
    push, resist = metrics.impulses(forces, diagonal, 1.0)
    assert push == pytest.approx(math.sqrt(0.5) * (6.0 + 3.0)) and resist == pytest.approx(math.sqrt(0.5) * 2.0)


def series(rows: int = 41, travel_m: float = 0.5) -> TrialSeries:
    ts = TrialSeries.allocate(rows, 16, 5, 5)
    ts.t[:] = np.arange(rows) / 60.0
    ts.centroid[:, 0] = np.linspace(0.0, travel_m, rows)
    ts.ground_contacts[::4] = 10
    ts.obstacle_contacts[::4] = 2
    return ts


def test_thrust_metrics_of_a_robot_pushed_by_an_obstacle():
    ts = series()
    sampled = np.flatnonzero(ts.ground_contacts >= 0)  # 11 samples, 4/60 s apart
    ts.obstacle_force[sampled] = [3.0, 1.0, 0.0]
    ts.ground_force[sampled] = [-2.0, 0.0, 35.0]
    ts.ground_force[sampled[::2], 0] = 1.0  # 6 samples where the ground pushes too
    m = metrics.thrust_metrics(ts, ExperimentConfig())
    dt = 4 / 60
    assert m["thrust_obstacle_push_ns"] == pytest.approx(11 * 3.0 * dt) and m["thrust_obstacle_resist_ns"] == 0.0
    assert m["thrust_ground_push_ns"] == pytest.approx(6 * 1.0 * dt)
    assert m["thrust_ground_resist_ns"] == pytest.approx(5 * 2.0 * dt)
    assert m["thrust_obstacle_frac"] == pytest.approx(33.0 / 39.0)


def test_thrust_follows_the_net_displacement_not_the_axes():
    ts = series()
    ts.centroid[:, 0] = -np.linspace(0.0, 0.5, len(ts.t))  # travels toward -x
    sampled = np.flatnonzero(ts.ground_contacts >= 0)
    ts.obstacle_force[sampled] = [3.0, 0.0, 0.0]  # pushes against the travel
    ts.ground_force[sampled] = [-1.0, 0.0, 0.0]
    m = metrics.thrust_metrics(ts, ExperimentConfig())
    assert m["thrust_obstacle_frac"] == 0.0 and m["thrust_obstacle_resist_ns"] == pytest.approx(11 * 3.0 * 4 / 60)


def test_thrust_is_nan_when_the_robot_did_not_move_or_the_forces_were_not_logged():
    cfg = ExperimentConfig()
    still = series(travel_m=0.009 * cfg.snake.length_m)
    still.obstacle_force[::4] = [3.0, 0.0, 0.0]
    assert all(math.isnan(still_value) for key, still_value in metrics.thrust_metrics(still, cfg).items() if key.startswith("thrust"))
    nothing_pushed = series()
    nothing_pushed.obstacle_force[::4] = 0.0
    nothing_pushed.ground_force[::4] = [-1.0, 0.0, 0.0]
    m = metrics.thrust_metrics(nothing_pushed, cfg)
    assert math.isnan(m["thrust_obstacle_frac"]) and m["thrust_ground_resist_ns"] > 0
    old = series()
    old.ground_force = old.obstacle_force = None
    assert math.isnan(metrics.thrust_metrics(old, cfg)["thrust_obstacle_frac"])


def test_joint_stop_fraction():
    q = np.zeros((4, 16))
    q[1, 3] = math.pi / 2 - 0.049
    q[2, 7] = -(math.pi / 2 - 0.06)
    q[3, 0] = -math.pi / 2
    assert metrics.joint_stop_fraction(q, math.pi / 2) == 0.5
    assert math.isnan(metrics.joint_stop_fraction(np.zeros((0, 16)), math.pi / 2))


def test_summary_averages_the_per_trial_thrust_shares():
    from harness.experiment.tables import summarize, summary_markdown

    rows = [
        {"trial_id": f"{c}_p00_r0{r}", "controller": c, "pose": 0, "repeat": r, "status": "ok",
         "velocity_bl_per_min": 1.0, "thrust_obstacle_frac": frac, "joint_stop_frac": stop}
        for c, r, frac, stop in [("NC", 0, "0.25", "0.0"), ("NC", 1, "0.75", "0.5"), ("DS", 0, "", "0.25"), ("DS", 1, "nan", "0.25")]
    ]  # fmt: skip
    summary = summarize(rows)
    assert summary["controllers"]["NC"]["thrust_obstacle_frac"] == 0.5
    assert math.isnan(summary["controllers"]["DS"]["thrust_obstacle_frac"])
    text = summary_markdown(summary, "t")
    assert "| NC | 0.50 | 0.25 |" in text and "| DS | n/a | 0.25 |" in text
    for row in rows:
        row["thrust_obstacle_frac"] = ""
    assert "obstacle thrust share" not in summary_markdown(summarize(rows), "t")


def test_contact_forces_sum_every_component_of_every_direction():
    """Normals and friction directions off the axes, so each component of each term counts."""
    rng = np.random.default_rng(11)

    def unit():
        v = rng.normal(size=3)
        return tuple(v / np.linalg.norm(v))

    points = [point(ROCK, PEG, unit(), 50.0, f1=4.0, d1=unit(), f2=2.0, d2=unit())]  # not the robot's: skipped
    expected_ground, expected_obstacle = np.zeros(3), np.zeros(3)
    for a, b in [(ROBOT, GROUND), (GROUND, ROBOT), (ROBOT, ROCK), (PEG, ROBOT), (ROBOT, GROUND)]:
        normal, d1, d2 = unit(), unit(), unit()
        n, f1, f2 = rng.uniform(1.0, 20.0), rng.uniform(-3.0, 3.0), rng.uniform(-3.0, 3.0)
        points.append(point(a, b, normal, n, f1=f1, d1=d1, f2=f2, d2=d2))
        force = (n * np.array(normal) + f1 * np.array(d1) + f2 * np.array(d2)) * (1.0 if a == ROBOT else -1.0)
        if GROUND in (a, b):
            expected_ground += force
        else:
            expected_obstacle += force
    ground, obstacle = metrics.contact_forces(points, ROBOT, GROUND)
    np.testing.assert_allclose(ground, expected_ground, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(obstacle, expected_obstacle, rtol=1e-12, atol=1e-12)


def test_thrust_takes_the_direction_from_the_first_and_last_centroid_only():
    ts = series()
    ts.t[:] += 5.0  # a series need not start at 0: the samples' spacing is what counts
    rows = len(ts.t)
    ts.centroid[:, 0], ts.centroid[:, 1] = 1.0 + 0.2 * np.sin(np.arange(rows)), -2.0 + 0.1 * np.cos(np.arange(rows))
    ts.centroid[0, :2], ts.centroid[-1, :2] = (1.0, 1.0), (1.3, 1.4)  # net (0.3, 0.4): u = (0.6, 0.8)
    sampled = np.flatnonzero(ts.ground_contacts >= 0)
    ts.ground_contacts[sampled[3]] = 0  # a sample with no ground contact is a sample
    ts.obstacle_force[sampled] = [3.0, -1.0, 9.0]  # along u: 1.0
    ts.ground_force[sampled] = [-2.0, 0.5, 30.0]  # along u: -0.8
    ts.ground_force[sampled[3]] = [1.0, 1.0, 0.0]  # along u: 1.4
    m = metrics.thrust_metrics(ts, ExperimentConfig())
    dt = 4 / 60
    assert m["thrust_obstacle_push_ns"] == pytest.approx(11 * 1.0 * dt) and m["thrust_obstacle_resist_ns"] == 0.0
    assert m["thrust_ground_push_ns"] == pytest.approx(1.4 * dt) and m["thrust_ground_resist_ns"] == pytest.approx(10 * 0.8 * dt)
    assert m["thrust_obstacle_frac"] == pytest.approx(11.0 / 12.4)


def test_thrust_of_a_sideways_travel_and_of_the_shortest_series():
    cfg = ExperimentConfig()
    ts = series()
    ts.centroid[:, 0] = 0.0
    ts.centroid[:, 1] = np.linspace(0.0, 0.4, len(ts.t))  # along +y only
    sampled = np.flatnonzero(ts.ground_contacts >= 0)
    ts.obstacle_force[sampled] = [5.0, 2.0, 0.0]
    assert metrics.thrust_metrics(ts, cfg)["thrust_obstacle_push_ns"] == pytest.approx(11 * 2.0 * 4 / 60)
    two = TrialSeries.allocate(2, 16, 5, 5)  # two rows, both sampled, exactly the shortest displacement
    two.t[:] = (0.0, 0.5)
    two.centroid[1, 0] = metrics.THRUST_MIN_DISPLACEMENT_BL * cfg.snake.length_m
    two.ground_contacts[:] = 3
    two.obstacle_force[:] = [1.0, 0.0, 0.0]
    two.ground_force[:] = [1.0, 0.0, 0.0]
    m = metrics.thrust_metrics(two, cfg)
    assert m["thrust_obstacle_push_ns"] == pytest.approx(2 * 0.5) and m["thrust_obstacle_frac"] == pytest.approx(0.5)


@pytest.mark.parametrize("missing", ["ground_force", "obstacle_force", "ground_contacts"])
def test_thrust_is_nan_without_any_one_of_its_fields_but_the_joint_stops_are_read(missing):
    ts = series()
    ts.obstacle_force[::4] = [3.0, 0.0, 0.0]
    ts.q[5, 2] = math.pi / 2
    setattr(ts, missing, None)
    m = metrics.thrust_metrics(ts, ExperimentConfig())
    assert all(math.isnan(m[key]) for key in m if key.startswith("thrust"))
    assert m["joint_stop_frac"] == pytest.approx(1 / 41)


def test_joint_stop_fraction_at_the_margin_and_of_one_row():
    limit = math.pi / 2
    at_margin = np.zeros((2, 16))
    at_margin[0, 4] = limit - metrics.JOINT_STOP_MARGIN_RAD  # on the margin counts
    assert metrics.joint_stop_fraction(at_margin, limit) == 0.5
    assert metrics.joint_stop_fraction(at_margin[:1], limit) == 1.0


def test_thrust_table_text():
    from harness.experiment.tables import thrust_markdown

    summary = {"controllers": {"NC": {"thrust_obstacle_frac": 0.25, "joint_stop_frac": 0.125}, "DS": {"thrust_obstacle_frac": math.nan, "joint_stop_frac": 0.5}}}
    assert thrust_markdown(summary) == [
        "",
        "Thrust: obstacle share of the propulsive contact impulse along each trial's net displacement "
        "(`thrust_obstacle_frac`, docs/MODEL.md, \"Thrust\"), and the fraction of the time some joint is within "
        "0.05 rad of its stop, each the mean over the controller's trials.",
        "",
        "| controller | obstacle thrust share | time at a joint stop |",
        "|---|---:|---:|",
        "| NC | 0.25 | 0.12 |",
        "| DS | n/a | 0.50 |",
    ]
