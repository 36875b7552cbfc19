"""The law in the simulator: a wall that blocks one window's bend changes that window only.

Static rig: the snake lies straight on flat ground along +x, its head piece held in place (a
fixed constraint, as if wedged), with a frozen serpenoid (omega = 0, three static windows) as
its target. The head window's largest bend is joint 2, commanded to +0.6 rad, which swings the
tailward links counter-clockwise (toward +y). A wall along +y beside links 3-5 blocks that swing:
the environment pushes joint 2 toward smaller angles, tau_ext < 0 where J > 0, so
F = J tau_ext < 0 and the head window's amplitude must fall below A0 (the documented direction),
while the tail window, beyond the wall, bends freely and stays near A0 and near its value
without the wall (measured: head 0.44 -> 0.16 rad with the wall, tail 0.61 -> 0.67 rad).
"""

from __future__ import annotations

import numpy as np
import pytest

from harness.config.schema import ControllerConfig, DorsalPlaneConfig, PlaneConfig, SnakeConfig
from harness.control.build import controller_params
from harness.control.law import Law
from harness.robot.sensing import TorqueSensor
from harness.robot.snake import Snake
from harness.robot.urdf import write_snake_urdf
from harness.core.bullet import new_client

pytestmark = pytest.mark.sim
DT = 1.0 / 60.0


def _run(tmp_path, with_wall: bool, seconds: float = 4.0):
    snake_cfg = SnakeConfig()
    lateral = PlaneConfig(temporal_frequency_rad_s=0.0, window_travel=False, windows=3)
    params = controller_params(snake_cfg, ControllerConfig(lateral=lateral, dorsal=DorsalPlaneConfig(enabled=False)), "NC", DT)
    law = Law.of(params)
    state = law.init()
    client = new_client(240.0)
    ground = client.createMultiBody(0, client.createCollisionShape(client.GEOM_PLANE))
    client.changeDynamics(ground, -1, lateralFriction=1.0)
    radius = snake_cfg.diameter_m / 2
    snake = Snake.spawn(client, snake_cfg, write_snake_urdf(snake_cfg, tmp_path), (0.0, 0.0, radius + 0.001), 0.0)
    base_pos, base_orn = client.getBasePositionAndOrientation(snake.body_id)
    client.createConstraint(snake.body_id, -1, -1, -1, client.JOINT_FIXED, [0, 0, 0], [0, 0, 0], base_pos, childFrameOrientation=base_orn)
    if with_wall:
        m = snake_cfg.module_length_m
        half = [1.5 * m, 0.05, 0.05]
        centre = [3.5 * m, radius + 0.002 + half[1], half[2]]  # beside links 3-5 (x from 2 m to 5 m)
        client.createMultiBody(0, client.createCollisionShape(client.GEOM_BOX, halfExtents=half), basePosition=centre)
    sensor_cfg = snake_cfg.sensor.model_copy(update={"noise_std_nm": 0.0})
    sensor = TorqueSensor.create(sensor_cfg, snake.n_joints, DT, np.random.default_rng(0))
    sent = np.zeros(snake.n_joints)
    for _ in range(int(seconds / DT)):
        _, _, tau_motor = snake.joint_state()
        state, theta = law.step(state, sensor.update(tau_motor))
        sent = snake.command(theta, sent, DT)
        for _ in range(4):
            client.stepSimulation()
    client.disconnect()
    lateral = state.plane(0, law.slots[0])
    order = np.argsort(-lateral["window_id"])  # static windows: the head window has the largest id
    return lateral["amp"][order], params.lateral.a0


def test_wall_changes_the_window_at_the_contact_only(tmp_path):
    free, a0 = _run(tmp_path, with_wall=False)
    walled, _ = _run(tmp_path, with_wall=True)
    head, tail = 0, 2
    assert walled[head] < a0 - 0.05, (walled, free)
    assert walled[head] < free[head] - 0.05, (walled, free)
    # the far window moves by a fraction of that (ground friction couples the whole body a little)
    assert abs(walled[tail] - free[tail]) < abs(walled[head] - free[head]) / 3, (walled, free)
    assert abs(walled[tail] - a0) < 0.1, (walled, free)
