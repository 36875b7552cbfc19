"""The thrust metric on real PyBullet contacts: a straight robot on flat ground pushed along its
axis by one moving obstacle, a flat-faced peg (a board whose face meets the tail's round end, so
the push stays on the axis; a round peg meeting a round end pushes it sideways off the line). The
obstacle is the only thing that pushes, the ground only resists, so thrust_obstacle_frac is 1,
and at a steady speed the obstacle's impulse balances the ground's sliding friction."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from harness.config.load import load_experiment
from harness.sim.metrics import thrust_metrics
from harness.sim.scene import build_scene
from harness.sim.timeseries import TrialSeries
from harness.sim.trial import CONTACT_SAMPLE_EVERY, stepped_forces

pytestmark = pytest.mark.sim

ROOT = Path(__file__).resolve().parents[2]
PUSH_SPEED_M_S = 0.05
PUSH_S = 6.0
GAP_M = 0.005
"""Between the obstacle and the tail end at the start [m]."""
BOARD_HALF_M = (0.01, 0.1, 0.04)
"""Half extents of the flat-faced peg [m]."""


def test_a_robot_pushed_by_one_peg_is_propelled_by_the_obstacle(tmp_path):
    cfg = load_experiment(ROOT / "configs" / "flat.yaml")
    scene = build_scene(cfg, 0, tmp_path)
    c, snake = scene.client, scene.snake
    try:
        z = cfg.snake.diameter_m / 2 + 0.0005
        snake.reset_joints(np.zeros(snake.n_joints))
        c.resetBasePositionAndOrientation(snake.body_id, (0.0, 0.0, z), (0.0, 0.0, 0.0, 1.0))
        centres = snake.link_centres_world()
        axis = centres[0, :2] - centres[-1, :2]
        axis /= np.linalg.norm(axis)  # tail to head: -x at heading 0
        tail_end = float(c.getAABB(snake.body_id, snake.joint_indices[-1])[1][0])
        start = np.array([tail_end + BOARD_HALF_M[0] + GAP_M, 0.0])
        z = BOARD_HALF_M[2] + 0.01
        peg = c.createMultiBody(50.0, c.createCollisionShape(c.GEOM_BOX, halfExtents=BOARD_HALF_M), basePosition=(float(start[0]), 0.0, z))
        c.changeDynamics(peg, -1, lateralFriction=0.0)
        hold = c.createConstraint(peg, -1, -1, -1, c.JOINT_FIXED, (0, 0, 0), (0, 0, 0), (float(start[0]), 0.0, z))
        dt = 1.0 / cfg.trial.control_rate_hz
        steps = int(PUSH_S / dt)
        ts = TrialSeries.allocate(steps, snake.n_joints, 1, 1)
        for k in range(steps):
            ahead = start + axis * PUSH_SPEED_M_S * k * dt
            c.changeConstraint(hold, (float(ahead[0]), float(ahead[1]), z), maxForce=5000.0)
            snake.send([0.0] * snake.n_joints, [0.0] * snake.n_joints)
            # as the trial loop samples: the mean over the physics steps of one control step
            forces = stepped_forces(scene.engine, cfg.trial.substeps)
            ts.t[k] = (k + 1) * dt
            ts.centroid[k] = snake.centroid()
            if k % CONTACT_SAMPLE_EVERY == 0:
                ts.ground_contacts[k], ts.obstacle_contacts[k] = 17, 1
                ts.ground_force[k], ts.obstacle_force[k] = forces
    finally:
        c.disconnect()
    travel = ts.centroid[-1, :2] - ts.centroid[0, :2]
    assert np.dot(travel, axis) > 0.8 * PUSH_SPEED_M_S * PUSH_S  # pushed head first
    m = thrust_metrics(ts, cfg)
    assert m["thrust_obstacle_frac"] > 0.97
    assert m["thrust_obstacle_resist_ns"] < 0.02 * m["thrust_obstacle_push_ns"]
    # momentum balance at a steady speed: what the obstacle gave, the ground took (the robot's
    # own momentum at the end, 3.66 kg x 0.05 m/s, is 0.3 % of either)
    assert m["thrust_ground_resist_ns"] == pytest.approx(m["thrust_obstacle_push_ns"], rel=0.03)
    # the ground's pull is sliding friction along the body, mu = skin x along ratio x ground
    skin = cfg.snake.skin
    mu = skin.friction * skin.along_ratio * cfg.world.ground_friction
    sliding_s = PUSH_S - GAP_M / PUSH_SPEED_M_S
    assert m["thrust_ground_resist_ns"] == pytest.approx(mu * cfg.snake.mass_kg * 9.81 * sliding_s, rel=0.15)
