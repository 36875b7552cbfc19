"""The snake in a PyBullet client: spawning, skin, actuation and state readout.

Actuation: PyBullet's implicit position motor per joint (POSITION_CONTROL), one batched
`setJointMotorControlArray` call per control step, with

- target positions = the controller's set-points, slew-limited to the joint speed limit
  (|d theta| <= speed_limit * control period: the servo cannot follow faster);
- target velocities = the slew-limited set-point rate (feed-forward, so the velocity gain damps
  tracking error, not motion);
- forces = the joint torque limit; positionGain / velocityGain from `ActuatorConfig`.

The motor is solved inside the constraint solver, so it is stable at 240 Hz where an explicit
PD torque loop on these light links diverges (docs/MODEL.md, "PyBullet pitfalls"). Joint torques are read back as
`appliedJointMotorTorque` (see `sensing.py` for the sign convention).

Per control step the trial reads the joints (one `getJointStates`) and the base's pose and
velocity, and sends one command; the links' centres and speeds come from the chain's
kinematics (`kinematics.py`), not from `getLinkStates` (which `kinematics()` still reads, for
checks and tools). The PyBullet functions are bound to the client once (a `BulletClient`
attribute lookup builds a new partial on every call) and constant command lists are built once.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import NamedTuple, Sequence

import numpy as np
from numba import njit

from harness.core.bullet import pybullet

from harness.config.schema import SnakeConfig
from harness.robot.kinematics import Chain
from harness.robot.kinematics import motion as chain_motion
from harness.robot.urdf import link_centres


def heading_quaternion(heading: float) -> tuple[float, float, float, float]:
    """Quaternion (x, y, z, w) of a yaw by `heading` [rad]."""
    return (0.0, 0.0, float(np.sin(heading / 2)), float(np.cos(heading / 2)))


@dataclass
class Snake:
    client: object  # a pybullet_utils BulletClient
    cfg: SnakeConfig
    body_id: int
    joint_indices: list[int]
    link_offsets: np.ndarray  # (N+1, 3) link centre in its reported frame [m]
    _api: dict = field(init=False, repr=False, compare=False)  # PyBullet calls bound to the client

    def __post_init__(self) -> None:
        c, n, act = self.client, len(self.joint_indices), self.cfg.actuator
        offsets = np.asarray(self.link_offsets, dtype=float)
        if offsets.shape != (n + 1, 3) or np.any(offsets[0] != 0.0) or np.any(offsets[1:, 1:] != 0.0):
            raise ValueError("link_offsets: (joints + 1, 3), zero for the base, on each link frame's x axis")
        self._api = {
            "joint_states": c.getJointStates,
            "link_states": c.getLinkStates,
            "base_pose": c.getBasePositionAndOrientation,
            "base_velocity": c.getBaseVelocity,
            "send": c.setJointMotorControlArray,
            "forces": [self.cfg.torque_limit_nm] * n,
            "position_gains": [act.position_gain] * n,
            "velocity_gains": [act.velocity_gain] * n,
            "offsets_x": offsets[1:, 0].tolist(),  # (N,) link centre on its frame's x axis [m]
        }
        chain = Chain.of(self.cfg)
        if not np.array_equal(chain.centre_x[1:], offsets[1:, 0]):
            raise ValueError("link_offsets: not the link centres of this robot's URDF")
        self._api["chain"] = (chain.joint_x, chain.lateral, chain.centre_x, chain.com_x)

    @property
    def n_joints(self) -> int:
        return len(self.joint_indices)

    @classmethod
    def spawn(
        cls,
        client,
        cfg: SnakeConfig,
        urdf_path: Path,
        base_position: tuple[float, float, float],
        heading: float,
        q0: np.ndarray | None = None,
    ) -> "Snake":
        flags = client.URDF_USE_INERTIA_FROM_FILE
        if cfg.self_collision:
            flags |= client.URDF_USE_SELF_COLLISION | client.URDF_USE_SELF_COLLISION_EXCLUDE_PARENT
        body = client.loadURDF(
            str(urdf_path), basePosition=base_position, baseOrientation=heading_quaternion(heading), flags=flags
        )
        joints = list(range(client.getNumJoints(body)))
        # getLinkStates reports link frames (at the proximal joint); the base is reported at its
        # centre of mass, which is the centre of link_0.
        offsets = np.zeros((len(joints) + 1, 3))
        offsets[1:, 0] = link_centres(cfg)[1:]
        snake = cls(client=client, cfg=cfg, body_id=body, joint_indices=joints, link_offsets=offsets)
        snake._apply_dynamics()
        if q0 is not None:
            snake.reset_joints(q0)
        return snake

    def _apply_dynamics(self) -> None:
        c, skin = self.client, self.cfg.skin
        for link in [-1] + self.joint_indices:
            c.changeDynamics(
                self.body_id,
                link,
                lateralFriction=skin.friction,
                anisotropicFriction=[skin.along_ratio, 1.0, 1.0],
                rollingFriction=skin.rolling_friction,
                spinningFriction=skin.spinning_friction,
                restitution=skin.restitution,
                contactStiffness=skin.contact_stiffness_n_m,
                contactDamping=skin.contact_damping_n_s_m,
                linearDamping=0.0,
                angularDamping=0.0,
            )
        for j in self.joint_indices:
            c.changeDynamics(self.body_id, j, jointDamping=self.cfg.joint_damping)

    def reset_joints(self, q: np.ndarray) -> None:
        for j, angle in zip(self.joint_indices, q):
            self.client.resetJointState(self.body_id, j, float(angle), 0.0)

    def command(self, target: Sequence[float], previous: Sequence[float], dt: float) -> list[float]:
        """Send set-points (joints,) [rad]; returns the slew-limited set-points actually sent
        (`slew_limit`)."""
        target = np.asarray(target, dtype=float)
        sent, rates = np.empty_like(target), np.empty_like(target)
        slew_limit(target, np.asarray(previous, dtype=float), self.cfg.speed_limit_rad_s * dt, self.cfg.joint_limit_rad, dt, sent, rates)
        sent_list = sent.tolist()
        self.send(sent_list, rates.tolist())
        return sent_list

    def send(self, positions: list[float], velocities: list[float]) -> None:
        """One batched position-motor command: target positions [rad] and feed-forward
        velocities [rad/s] per joint, at the torque limit and the actuator's gains."""
        api = self._api
        api["send"](
            self.body_id,
            self.joint_indices,
            pybullet.POSITION_CONTROL,
            targetPositions=positions,
            targetVelocities=velocities,
            forces=api["forces"],
            positionGains=api["position_gains"],
            velocityGains=api["velocity_gains"],
        )

    def joint_state(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(q [rad], qdot [rad/s], motor torque [N m]), each (joints,): the rows of `joint_array`."""
        return tuple(self.joint_array())

    def joint_array(self) -> np.ndarray:
        """(3, joints): q [rad], qdot [rad/s] and motor torque [N m], one query, one conversion."""
        return np.array(self.joint_lists())

    def joint_lists(self) -> tuple[tuple, tuple, tuple]:
        """q [rad], qdot [rad/s] and motor torque [N m] as tuples of Python floats, one query."""
        q, qd, _, tau = zip(*self._api["joint_states"](self.body_id, self.joint_indices))
        return q, qd, tau

    def base_pose(self) -> tuple[tuple, tuple]:
        """The base's position [m] and orientation (x, y, z, w)."""
        return self._api["base_pose"](self.body_id)

    def joint_angles(self) -> np.ndarray:
        """q (joints,) [rad]."""
        return np.fromiter((s[0] for s in self._api["joint_states"](self.body_id, self.joint_indices)), float, self.n_joints)

    def link_poses(self) -> tuple[np.ndarray, np.ndarray]:
        """Link frame positions (N+1, 3) and orientations (N+1, 4), base first."""
        api = self._api
        pos, orn = api["base_pose"](self.body_id)
        states = api["link_states"](self.body_id, self.joint_indices, computeForwardKinematics=True)
        positions = np.array([pos] + [s[4] for s in states])
        orientations = np.array([orn] + [s[5] for s in states])
        return positions, orientations

    def link_centres_world(self) -> np.ndarray:
        """Centre of every link in the world (N+1, 3) [m]."""
        positions, orientations = self.link_poses()
        return positions + _rotate(orientations, self.link_offsets)

    def centroid(self) -> np.ndarray:
        """Geometric centre of the robot: the mean of its link centres (3,) [m]."""
        return self.link_centres_world().mean(axis=0)

    def kinematics(self) -> tuple[np.ndarray, np.ndarray]:
        """Link centres (N+1, 3) [m] and link centre-of-mass speeds (N+1,) [m/s], one query.

        The same values as `link_centres_world` and the norms of the links' velocities."""
        centres, speeds = self._link_centres_and_speeds()
        return np.array(centres).reshape(-1, 3), np.array(speeds)

    def _link_centres_and_speeds(self) -> tuple[list, list]:
        """(x0, y0, z0, x1, ...) link centres [m] and link speeds [m/s] as Python floats."""
        api, body = self._api, self.body_id
        pos, _ = api["base_pose"](body)
        (vx, vy, vz), _ = api["base_velocity"](body)
        states = api["link_states"](body, self.joint_indices, computeLinkVelocity=1, computeForwardKinematics=1)
        centres = [*pos]  # the base is reported at its centre (offset 0)
        speeds = [math.sqrt(vx * vx + vy * vy + vz * vz)]
        sqrt = math.sqrt
        for ox, state in zip(api["offsets_x"], states):
            # position + rotate(quaternion, (ox, 0, 0)): `_rotate`'s operations with the zero
            # components of the offset dropped (each dropped term is an exact +-0), so the same values
            px, py, pz = state[4]
            a0, a1, a2, w = state[5]
            t1 = 2.0 * (a2 * ox)
            t2 = 2.0 * (0.0 - a1 * ox)
            centres += (px + (ox + (a1 * t2 - a2 * t1)), py + (w * t1 - a0 * t2), pz + (w * t2 + a0 * t1))
            vx, vy, vz = state[6]
            speeds.append(sqrt(vx * vx + vy * vy + vz * vz))
        return centres, speeds

    def motion(self, q: Sequence[float], qd: Sequence[float]) -> "Motion":
        """What the trial needs of the links at every control step: the centroid (the mean of
        the link centres), the fastest link, the link centre farthest from the world's z axis
        and the lowest one, from the base's pose and velocity (two queries) and the joints'
        q [rad], qd [rad/s] (as read by `joint_lists`), by the chain's kinematics
        (`harness.robot.kinematics`; the same as `kinematics` to rounding)."""
        api, body = self._api, self.body_id
        pos, orn = api["base_pose"](body)
        lin, ang = api["base_velocity"](body)
        x, y, z, top, farthest, lowest, total = chain_motion(np.array(pos + orn + lin + ang + tuple(q) + tuple(qd)), *api["chain"])
        return Motion((x, y, z), top, farthest, lowest, total)


def slew_limit(target, previous, step, limit, dt, sent, rates):  # pragma: no cover (compiled)
    """sent = clip(previous + clip(target - previous, -step, step), -limit, limit) and rates =
    (sent - previous) / dt, element by element, in np.clip's operations and order (maximum,
    then minimum; a NaN passes through). step = speed limit x dt [rad], limit the joint range [rad]."""
    low = -step
    for i in range(target.size):
        before = previous[i]
        delta = target[i] - before
        if delta < low:
            delta = low
        if delta > step:
            delta = step
        x = before + delta
        if x < -limit:
            x = -limit
        if x > limit:
            x = limit
        sent[i] = x
        rates[i] = (x - before) / dt


slew_limit = njit(cache=True)(slew_limit)  # a call, not a decorator: mutmut skips decorated functions (tests/MUTATION.md)


class Motion(NamedTuple):
    """`Snake.motion`: the links' state at one control step, reduced (Python floats)."""

    centroid: tuple[float, float, float]
    """Mean of the link centres [m]."""
    top_speed: float
    """Fastest link centre-of-mass speed [m/s]."""
    farthest_xy: float
    """Largest planar distance of a link centre from the world's origin [m]."""
    lowest_z: float
    """Lowest link centre [m]."""
    speed_sum: float
    """Sum of the link speeds [m/s]: not finite when some speed is not (`max` skips a NaN)."""


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise cross product of (n, 3) arrays, the same operations in the same order as
    `np.cross` (so bit-identical to it), without its per-call axis handling (~3x faster here)."""
    a0, a1, a2 = a[:, 0:1], a[:, 1:2], a[:, 2:3]
    b0, b1, b2 = b[:, 0:1], b[:, 1:2], b[:, 2:3]
    return np.hstack([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0])


def _rotate(quaternions: np.ndarray, vectors: np.ndarray) -> np.ndarray:
    """Rotate vectors (n, 3) by quaternions (n, 4) in (x, y, z, w) order."""
    xyz, w = quaternions[:, :3], quaternions[:, 3:4]
    t = 2.0 * _cross(xyz, vectors)
    return vectors + w * t + _cross(xyz, t)
