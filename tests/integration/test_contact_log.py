"""The trial loop's contact sample on real PyBullet contacts: ground, obstacles, self-collision."""

from __future__ import annotations

import numpy as np
import pytest

from harness.config.schema import ExperimentConfig
from harness.sim.metrics import read_contacts
from harness.sim.scene import build_scene

pytestmark = pytest.mark.sim


@pytest.fixture
def flat_scene(tmp_path):
    scene = build_scene(ExperimentConfig(), 0, tmp_path)
    yield scene
    scene.client.disconnect()


def settle(scene, q, z, steps=60):
    c, snake = scene.client, scene.snake
    snake.reset_joints(q)
    c.resetBasePositionAndOrientation(snake.body_id, (0.0, 0.0, z), (0.0, 0.0, 0.0, 1.0))
    c.setJointMotorControlArray(snake.body_id, snake.joint_indices, c.POSITION_CONTROL, targetPositions=list(q), forces=[7.0] * len(q))
    for _ in range(steps):
        c.stepSimulation()
    return read_contacts(c.getContactPoints(bodyA=snake.body_id), snake.body_id, scene.world.ground_id)


def test_straight_robot_lies_on_the_ground_with_every_link(flat_scene):
    n_ground, n_obstacle, pairs = settle(flat_scene, np.zeros(16), z=0.0265)
    assert (n_ground, n_obstacle, pairs) == (17, 0, {})


def test_a_coiled_robot_touches_itself(flat_scene):
    """Lateral joints bent to 1.5 rad: the body curls into a tight coil; non-adjacent capsules
    press on each other (adjacent ones meet at their joints and never count)."""
    q = np.zeros(16)
    q[0::2] = 1.5
    n_ground, n_obstacle, pairs = settle(flat_scene, q, z=0.0265, steps=5)
    touching = [(a, b) for a, bits in pairs.items() for b in range(17) if bits >> b & 1]
    assert len(touching) >= 5 and all(b - a > 1 for a, b in touching)
    assert n_obstacle == 0 and n_ground > 0
