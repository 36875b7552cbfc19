"""The physics engine behind a trial: one interface, two implementations (PyBullet, the default,
here; MuJoCo in `mujoco_engine.py`), chosen by the config's `engine`.

What the trial loop, the settling, the start pose and the contact log ask of an engine:

- `read()`: the kernel's reading (`harness.sim.kernel.BASE`): the base link's centre [m], its
  orientation (x, y, z, w), its linear and angular velocity in the world frame [m/s, rad/s],
  then per joint q [rad], qd [rad/s] and the motor torque [N m] (positive when it drives the
  joint toward larger angles; tau_ext = -tau_motor, `harness.robot.sensing`).
- `send(positions, rates)`: one servo command, set-points [rad] and their feed-forward rates
  [rad/s], held until the next command.
- `step()`: one physics step.
- `contacts()`: the robot's contacts after the last physics step, as `metrics.read_contacts`
  counts them (links on the ground, links on an obstacle, self-contact pairs).
- `forces()`: the contact forces of the ground and of the obstacles on the robot after the last
  physics step, world frame [N] (`metrics.contact_forces`).
- `link_poses()`: the link frames (N + 1, 3) [m] and (N + 1, 4) (x, y, z, w), base first (video).
- `set_pose(position, orientation, q)`: the robot put at a recorded pose, the base's centre [m]
  and orientation (x, y, z, w) as `read` gives them, joint angles [rad] (re-rendering).
- `place(x, y, heading, q0)`, `raise_base(dz)`, `penetrates()`: laying the robot at its start
  (`harness.sim.scene.lay_snake`).
- `failure()`: the engine's own verdict that the simulation broke (None when it did not).
- `close()`.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np

from harness.robot.snake import Snake, heading_quaternion
from harness.sim.metrics import contact_forces, read_contacts

ENGINES = ("pybullet", "mujoco")
PENETRATION_TOLERANCE_M = 0.002
"""The robot interpenetrates something when a contact is deeper than this [m]."""


class Engine(Protocol):
    name: str
    n_joints: int

    def read(self) -> np.ndarray: ...

    def send(self, positions: list[float], rates: list[float]) -> None: ...

    def step(self) -> None: ...

    def contacts(self) -> tuple[int, int, dict[int, int]]: ...

    def forces(self) -> tuple[tuple[float, float, float], tuple[float, float, float]]: ...

    def link_poses(self) -> tuple[np.ndarray, np.ndarray]: ...

    def set_pose(self, position, orientation, q) -> None: ...

    def place(self, x: float, y: float, heading: float, q0: np.ndarray) -> float: ...

    def raise_base(self, dz: float) -> float: ...

    def penetrates(self) -> bool: ...

    def failure(self) -> str | None: ...

    def close(self) -> None: ...


class BulletEngine:
    """PyBullet: the snake of `harness.robot.snake` in a client with its world built
    (`harness.sim.scene.build_scene`)."""

    name = "pybullet"

    def __init__(self, client, snake: Snake, ground_id: int) -> None:
        self.client, self.snake, self.ground = client, snake, ground_id
        self.n_joints = snake.n_joints
        # bound once: a BulletClient attribute lookup builds a partial on every call
        self._contact_points, self.step = client.getContactPoints, client.stepSimulation
        self._joints, self._base_pose, self._base_velocity = client.getJointStates, client.getBasePositionAndOrientation, client.getBaseVelocity
        self._robot, self._joint_indices = snake.body_id, snake.joint_indices
        self.send = snake.send

    def read(self) -> np.ndarray:
        robot = self._robot
        q, qd, _, tau_motor = zip(*self._joints(robot, self._joint_indices))
        pos, orn = self._base_pose(robot)
        lin, ang = self._base_velocity(robot)
        return np.array(pos + orn + lin + ang + q + qd + tau_motor)

    def _points(self) -> list[tuple]:
        robot = self._robot
        return [p for p in self._contact_points() if p[1] == robot or p[2] == robot]

    def contacts(self) -> tuple[int, int, dict[int, int]]:
        return read_contacts(self._points(), self._robot, self.ground)

    def forces(self) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
        return contact_forces(self._points(), self._robot, self.ground)

    def link_poses(self) -> tuple[np.ndarray, np.ndarray]:
        return self.snake.link_poses()

    def set_pose(self, position, orientation, q) -> None:
        self.client.resetBasePositionAndOrientation(self._robot, list(position), list(orientation))
        self.snake.reset_joints(q)

    def place(self, x: float, y: float, heading: float, q0: np.ndarray) -> float:
        """Lay the snake with its centre at (x, y), straight along `heading`, in shape q0, on the
        ground; returns the base's z [m]."""
        client, snake = self.client, self.snake
        orn = heading_quaternion(heading)
        z = snake.cfg.diameter_m / 2 + 0.001
        snake.reset_joints(q0)
        client.resetBasePositionAndOrientation(snake.body_id, (0.0, 0.0, z), orn)
        centre = snake.centroid()
        client.resetBasePositionAndOrientation(snake.body_id, [x - centre[0], y - centre[1], z], orn)
        self._placed = self._base_pose(self._robot)
        return float(z)

    def raise_base(self, dz: float) -> float:
        """Move the base dz [m] above where `place` left it; returns its z."""
        (x, y, z), orn = self._placed
        self.client.resetBasePositionAndOrientation(self._robot, (x, y, z + dz), orn)
        return float(z + dz)

    def penetrates(self) -> bool:
        client, robot = self.client, self._robot
        client.performCollisionDetection()
        for contact in client.getContactPoints(bodyA=robot):
            if contact[8] < -PENETRATION_TOLERANCE_M and (contact[2] != robot or abs(contact[3] - contact[4]) > 1):
                return True
        return False

    def failure(self) -> None:
        """PyBullet gives no verdict of its own (the trial's stability check reads the state)."""
        return None

    def close(self) -> None:
        self.client.disconnect()
