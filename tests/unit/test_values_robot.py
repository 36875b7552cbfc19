"""Value tests of the robot model behind the centroid: link lengths, masses, centres, rotations.

A stand-in for the PyBullet client reports hand-computed link frames, so the centroid that the
trial scores is checked without a simulator.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from harness.config.schema import SnakeConfig
from harness.core.bullet import pybullet
from harness.robot.snake import Snake, _cross, _rotate, heading_quaternion
from harness.robot.kinematics import Chain, points, reduce
from harness.robot.kinematics import motion as chain_motion
from harness.robot.urdf import link_centres, link_lengths, link_masses, urdf_number

# 3 modules of 0.1 m and 0.2 kg, caps of 0.07 m and 0.03 kg: end links 0.05 + 0.07 = 0.12 m and
# 0.1 + 0.03 = 0.13 kg, inner links one module.
CFG = SnakeConfig(modules=3, module_length_m=0.1, end_cap_length_m=0.07, module_mass_kg=0.2, end_cap_mass_kg=0.03)
YAW_90 = (0.0, 0.0, math.sqrt(0.5), math.sqrt(0.5))
PITCH_90 = (0.0, math.sqrt(0.5), 0.0, math.sqrt(0.5))


def test_link_lengths_masses_and_centres_by_hand():
    assert link_lengths(CFG) == pytest.approx([0.12, 0.1, 0.1, 0.12], rel=1e-12)
    assert link_masses(CFG) == pytest.approx([0.13, 0.2, 0.2, 0.13], rel=1e-12)
    # link_0's frame is at joint_0, so it extends toward -x; the others extend toward +x
    assert link_centres(CFG) == pytest.approx([-0.06, 0.05, 0.05, 0.06], rel=1e-12)
    assert CFG.length_m == pytest.approx(0.44, rel=1e-12)  # 3 * 0.1 + 2 * 0.07
    assert CFG.mass_kg == pytest.approx(0.66, rel=1e-12)  # 3 * 0.2 + 2 * 0.03


def test_link_geometry_without_end_caps():
    cfg = SnakeConfig(modules=2, module_length_m=0.2, end_cap_length_m=0.0, module_mass_kg=1.0, end_cap_mass_kg=0.0)
    assert link_lengths(cfg) == pytest.approx([0.1, 0.2, 0.1], rel=1e-12)
    assert link_masses(cfg) == pytest.approx([0.5, 1.0, 0.5], rel=1e-12)
    assert link_centres(cfg) == pytest.approx([-0.05, 0.1, 0.05], rel=1e-12)


def test_heading_quaternion():
    assert heading_quaternion(math.pi / 2) == pytest.approx(YAW_90, abs=1e-15)
    assert heading_quaternion(0.0) == (0.0, 0.0, 0.0, 1.0)
    assert heading_quaternion(math.pi) == pytest.approx((0.0, 0.0, 1.0, 0.0), abs=1e-15)


def test_rotate_by_hand():
    q = np.array([YAW_90, PITCH_90, YAW_90, (0.0, 0.0, 0.0, 1.0), (1.0, 0.0, 0.0, 0.0)])
    v = np.array([[1.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 2.0, 3.0], [1.0, 2.0, 3.0], [1.0, 2.0, 3.0]])
    expected = [
        [0.0, 1.0, 0.0],  # yaw +90: x -> y
        [0.0, 0.0, -1.0],  # pitch +90 about y: x -> -z
        [-2.0, 0.0, 3.0],  # yaw +90: y -> -x, z kept
        [1.0, 2.0, 3.0],  # identity
        [1.0, -2.0, -3.0],  # 180 about x
    ]
    np.testing.assert_allclose(_rotate(q, v), expected, atol=1e-15)


def test_cross_is_numpy_cross_bit_for_bit():
    rng = np.random.default_rng(4)
    a, b = rng.normal(size=(7, 3)), rng.normal(size=(7, 3))
    np.testing.assert_array_equal(_cross(a, b), np.cross(a, b))
    np.testing.assert_array_equal(_cross(np.array([[1.0, 0.0, 0.0]]), np.array([[0.0, 1.0, 0.0]])), [[0.0, 0.0, 1.0]])


class FakeClient:
    """The few PyBullet client calls `Snake` makes, answering with given link frames."""

    URDF_USE_INERTIA_FROM_FILE = 1
    URDF_USE_SELF_COLLISION = 2
    URDF_USE_SELF_COLLISION_EXCLUDE_PARENT = 4

    def __init__(self, positions, orientations, velocities=None):
        self.positions = [tuple(p) for p in positions]
        self.orientations = [tuple(o) for o in orientations]
        n = len(self.positions)
        self.velocities = [tuple(v) for v in (velocities if velocities is not None else np.zeros((n, 3)))]
        self.calls = []

    def loadURDF(self, path, basePosition, baseOrientation, flags):
        self.calls.append(("loadURDF", flags))
        return 7

    def getNumJoints(self, body):
        return len(self.positions) - 1

    def changeDynamics(self, body, link, **kwargs):
        self.calls.append(("changeDynamics", link, kwargs))

    def resetJointState(self, body, joint, angle, velocity):
        self.calls.append(("resetJointState", joint, angle, velocity))

    def _body(self, body):
        assert body == 7, f"queried body {body!r}, not the robot's (7)"

    def getJointStates(self, body, joints):
        self._body(body)
        # joint j: q = j / 10, qdot = -j, motor torque = 2 j (reaction forces unused)
        return [(j / 10, -float(j), (0.0,) * 6, 2.0 * j) for j in joints]

    def getBasePositionAndOrientation(self, body):
        self._body(body)
        return self.positions[0], self.orientations[0]

    def getBaseVelocity(self, body):
        self._body(body)
        return self.velocities[0], (0.0, 0.0, 0.0)

    def getLinkStates(self, body, joints, computeLinkVelocity=0, computeForwardKinematics=0):
        """As PyBullet: velocities only when asked for; without forward kinematics, link frames
        cached before the last reset (here: the origin)."""
        self._body(body)
        out = []
        for j in joints:
            k = j + 1
            pos, orn = (self.positions[k], self.orientations[k]) if computeForwardKinematics else ((0, 0, 0), (0, 0, 0, 1))
            state = ((0, 0, 0), (0, 0, 0, 1), (0, 0, 0), (0, 0, 0, 1), pos, orn)
            out.append(state + (self.velocities[k], (0, 0, 0)) if computeLinkVelocity else state)
        return out

    def setJointMotorControlArray(self, body, joints, mode, **kwargs):
        self.calls.append(("setJointMotorControlArray", joints, kwargs))
        self.commanded = (body, mode)


def _spawn(client: FakeClient, cfg: SnakeConfig = CFG) -> Snake:
    return Snake.spawn(client, cfg, "snake.urdf", (0.0, 0.0, 0.0), 0.0)


def test_centroid_of_a_straight_snake_turned_90_degrees():
    # Straight along its heading +y from joint_0 at (1, 2, 0.03). PyBullet reports the base at its
    # centre of mass (link_0's centre, 0.06 m behind joint_0) and the other links at their
    # proximal joints, 0.1 m apart. Centres: y = 1.94, 2.05, 2.15, 2.26 -> mean 2.1.
    positions = [(1.0, 1.94, 0.03), (1.0, 2.0, 0.03), (1.0, 2.1, 0.03), (1.0, 2.2, 0.03)]
    snake = _spawn(FakeClient(positions, [YAW_90] * 4))
    np.testing.assert_allclose(snake.link_offsets, [[0, 0, 0], [0.05, 0, 0], [0.05, 0, 0], [0.06, 0, 0]], rtol=1e-12)
    centres = snake.link_centres_world()
    np.testing.assert_allclose(centres[:, 1], [1.94, 2.05, 2.15, 2.26], rtol=1e-12)
    np.testing.assert_allclose(centres[:, [0, 2]], [[1.0, 0.03]] * 4, rtol=1e-12)
    np.testing.assert_allclose(snake.centroid(), [1.0, 2.1, 0.03], rtol=1e-12)
    kin_centres, _ = snake.kinematics()
    np.testing.assert_allclose(kin_centres, centres, rtol=1e-12)


def test_centroid_of_a_bent_snake():
    # heading 0; the tail link turned 90 degrees (joint_2 is lateral): its centre is 0.06 m
    # along +y from its frame at (0.2, 0, 0). Centres x: -0.06, 0.05, 0.15, 0.2; y: 0, 0, 0, 0.06
    # -> centroid (0.34 / 4, 0.06 / 4, 0) = (0.085, 0.015, 0). A pitched middle link (dorsal
    # joint_1, +90 about y) would put its centre 0.05 m below its frame instead.
    identity = (0.0, 0.0, 0.0, 1.0)
    positions = [(-0.06, 0.0, 0.0), (0.0, 0.0, 0.0), (0.1, 0.0, 0.0), (0.2, 0.0, 0.0)]
    snake = _spawn(FakeClient(positions, [identity, identity, identity, YAW_90]))
    np.testing.assert_allclose(snake.centroid(), [0.085, 0.015, 0.0], atol=1e-15)
    snake = _spawn(FakeClient(positions, [identity, identity, PITCH_90, identity]))
    np.testing.assert_allclose(snake.link_centres_world()[2], [0.1, 0.0, -0.05], atol=1e-15)


def test_link_speeds_are_the_norms_of_the_link_velocities():
    positions = [(0.0, 0.0, 0.0)] * 4
    velocities = [(3.0, 4.0, 0.0), (0.0, 0.0, 2.0), (1.0, 2.0, 2.0), (0.0, 0.0, 0.0)]
    snake = _spawn(FakeClient(positions, [(0.0, 0.0, 0.0, 1.0)] * 4, velocities))
    _, speeds = snake.kinematics()
    np.testing.assert_allclose(speeds, [5.0, 2.0, 3.0, 0.0], rtol=1e-12)


def test_spawn_applies_the_skin_to_every_link_and_the_damping_to_every_joint():
    client = FakeClient([(0.0, 0.0, 0.0)] * 4, [(0.0, 0.0, 0.0, 1.0)] * 4)
    _spawn(client, CFG.model_copy(update={"joint_damping": 0.25}))
    assert client.calls[0] == ("loadURDF", 1 | 2 | 4)
    skins = [c for c in client.calls if c[0] == "changeDynamics" and "lateralFriction" in c[2]]
    assert [c[1] for c in skins] == [-1, 0, 1, 2]
    assert skins[0][2]["anisotropicFriction"] == [0.3, 1.0, 1.0]
    assert skins[0][2]["lateralFriction"] == 0.9
    damping = [c for c in client.calls if c[0] == "changeDynamics" and "jointDamping" in c[2]]
    assert [(c[1], c[2]["jointDamping"]) for c in damping] == [(0, 0.25), (1, 0.25), (2, 0.25)]


def test_command_on_floats_is_np_clip_of_the_slew_to_the_bit():
    # the set-points are computed on Python floats in np.clip's operations and order; a NaN passes
    cfg = CFG.model_copy(update={"speed_limit_rad_s": 2.2, "joint_limit_rad": 1.0})
    client = FakeClient([(0.0, 0.0, 0.0)] * 4, [(0.0, 0.0, 0.0, 1.0)] * 4)
    snake = _spawn(client, cfg)
    rng = np.random.default_rng(3)
    dt = 1.0 / 60.0
    step = 2.2 * dt
    for k in range(300):
        target, previous = rng.normal(0.0, 1.0, 3), rng.normal(0.0, 0.7, 3)
        if k % 50 == 0:
            target[k % 3] = np.nan
        expected = np.clip(previous + np.clip(target - previous, -step, step), -1.0, 1.0)
        args = (target, previous) if k % 2 else (target.tolist(), tuple(previous.tolist()))
        sent = snake.command(*args, dt)
        assert np.asarray(sent).tobytes() == expected.tobytes()
        _, _, kwargs = client.calls[-1]
        assert np.asarray(kwargs["targetVelocities"]).tobytes() == ((expected - previous) / dt).tobytes()


def test_command_slew_limits_and_clips_the_setpoints():
    # speed limit 2.2 rad/s at dt = 0.1 s: at most 0.22 rad per step; joint range +-1.0 rad
    cfg = CFG.model_copy(update={"speed_limit_rad_s": 2.2, "joint_limit_rad": 1.0})
    client = FakeClient([(0.0, 0.0, 0.0)] * 4, [(0.0, 0.0, 0.0, 1.0)] * 4)
    snake = _spawn(client, cfg)
    sent = snake.command(np.array([1.0, 0.4, 2.0]), np.array([0.0, 0.5, 0.9]), 0.1)
    np.testing.assert_allclose(sent, [0.22, 0.4, 1.0], rtol=1e-12)
    _, joints, kwargs = client.calls[-1]
    assert joints == [0, 1, 2]
    assert client.commanded == (7, pybullet.POSITION_CONTROL)  # the robot's body, position control
    np.testing.assert_allclose(kwargs["targetPositions"], [0.22, 0.4, 1.0], rtol=1e-12)
    np.testing.assert_allclose(kwargs["targetVelocities"], [2.2, -1.0, 1.0], rtol=1e-9)
    assert kwargs["forces"] == [7.0] * 3
    assert kwargs["positionGains"] == [0.3] * 3 and kwargs["velocityGains"] == [1.0] * 3


def _random_unit_quaternions(rng: np.random.Generator, n: int) -> list:
    q = rng.normal(size=(n, 4))
    return (q / np.linalg.norm(q, axis=1, keepdims=True)).tolist()


def _chain_motion(cfg, base, orn, lin, ang, q, qd):
    return chain_motion(np.array(tuple(base) + tuple(orn) + tuple(lin) + tuple(ang) + tuple(q) + tuple(qd)), *_chain(cfg))


def _chain(cfg):
    chain = Chain.of(cfg)
    return chain.joint_x, chain.lateral, chain.centre_x, chain.com_x


def test_chain_geometry_is_the_urdf():
    chain = Chain.of(CFG)
    np.testing.assert_array_equal(chain.joint_x, [0.0, 0.1, 0.1])
    np.testing.assert_array_equal(chain.lateral, [True, False, True])
    np.testing.assert_allclose(chain.centre_x, [0.0, 0.05, 0.05, 0.06], rtol=1e-15)
    np.testing.assert_allclose(chain.com_x, [-0.06, 0.05, 0.05, 0.06], rtol=1e-15)
    assert urdf_number(1.0 / 3.0) == 0.333333


REST = ((0.0, 0.0, 0.0), (0.0, 0.0, 0.0))


def test_chain_motion_by_hand_straight():
    # base centre of mass at x = 0 (link_0's centre, -0.06 on its frame): link_0's frame at
    # x = 0.06, link centres at 0.11, 0.21, 0.32 (offsets 0.05, 0.05, 0.06 on frames at 0.06,
    # 0.16, 0.26)
    m = _chain_motion(CFG, (0.0, 0.0, 0.03), (0.0, 0.0, 0.0, 1.0), *REST, (0.0,) * 3, (0.0,) * 3)
    assert m[:3] == pytest.approx((0.16, 0.0, 0.03), rel=1e-12)
    assert m[3] == 0.0 and m[6] == 0.0
    assert m[4] == pytest.approx(0.32, rel=1e-12) and m[5] == pytest.approx(0.03, rel=1e-12)


def test_chain_motion_by_hand_bent():
    # joint 0 (lateral, about z) at +90 degrees: the links behind it point along +y from x = 0.06
    m = _chain_motion(CFG, (0.0, 0.0, 0.03), (0.0, 0.0, 0.0, 1.0), *REST, (math.pi / 2, 0.0, 0.0), (0.0,) * 3)
    assert m[:3] == pytest.approx((0.045, (0.05 + 0.15 + 0.26) / 4, 0.03), rel=1e-12)
    assert m[4] == pytest.approx(math.hypot(0.06, 0.26), rel=1e-12)
    # joint 1 (dorsal, about y) at +90 degrees: the links behind it point down from x = 0.16
    m = _chain_motion(CFG, (0.0, 0.0, 0.03), (0.0, 0.0, 0.0, 1.0), *REST, (0.0, math.pi / 2, 0.0), (0.0,) * 3)
    assert m[5] == pytest.approx(0.03 - 0.16, rel=1e-12)
    assert m[:3] == pytest.approx(((0.0 + 0.11 + 0.16 + 0.16) / 4, 0.0, (0.03 * 2 - 0.02 - 0.13) / 4), abs=1e-15)
    # a yawed base (heading 90 degrees) turns the straight robot onto +y
    m = _chain_motion(CFG, (1.0, 2.0, 0.03), YAW_90, *REST, (0.0,) * 3, (0.0,) * 3)
    assert m[:3] == pytest.approx((1.0, 2.16, 0.03), rel=1e-12)


def test_chain_motion_speeds_by_hand():
    straight = ((0.0, 0.0, 0.03), (0.0, 0.0, 0.0, 1.0))
    # joint 0 turning at 2 rad/s: the links behind it swing about x = 0.06, centres of mass at
    # 0.05, 0.15, 0.26 from it
    m = _chain_motion(CFG, *straight, *REST, (0.0,) * 3, (2.0, 0.0, 0.0))
    assert m[3] == pytest.approx(0.52, rel=1e-12) and m[6] == pytest.approx(0.1 + 0.3 + 0.52, rel=1e-12)
    # the base translating: every link at its speed
    m = _chain_motion(CFG, *straight, (0.6, 0.8, 0.0), (0.0, 0.0, 0.0), (0.3, -0.2, 0.1), (0.0,) * 3)
    assert m[3] == pytest.approx(1.0, rel=1e-12) and m[6] == pytest.approx(4.0, rel=1e-12)
    # the base turning about its centre of mass at 1 rad/s: speeds are the distances 0.11, 0.21, 0.32
    m = _chain_motion(CFG, *straight, (0.0, 0.0, 0.0), (0.0, 0.0, 1.0), (0.0,) * 3, (0.0,) * 3)
    assert m[3] == pytest.approx(0.32, rel=1e-12) and m[6] == pytest.approx(0.64, rel=1e-12)


def _quat_matrix(q):
    x, y, z, w = q
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])  # fmt: skip


def _axis_matrix(axis, angle):
    c, s = math.cos(angle), math.sin(angle)
    if axis == "z":
        return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def _transform(rotation, origin):
    out = np.eye(4)
    out[:3, :3], out[:3, 3] = rotation, origin
    return out


def _points(cfg, base, rotation, q):
    """Link centres and centres of mass (N + 1, 3) from 4x4 transforms of the URDF's joints."""
    centres, coms = link_centres(cfg), [urdf_number(c) for c in link_centres(cfg)]
    frame = _transform(rotation, base) @ _transform(np.eye(3), (-coms[0], 0.0, 0.0))  # link_0's frame
    out_centres, out_coms = [np.array(base)], [np.array(base)]
    for k, x in enumerate([0.0] + [cfg.module_length_m] * (cfg.modules - 1)):
        frame = frame @ _transform(_axis_matrix("z" if k % 2 == 0 else "y", q[k]), (x, 0.0, 0.0))
        out_centres.append((frame @ [centres[k + 1], 0.0, 0.0, 1.0])[:3])
        out_coms.append((frame @ [coms[k + 1], 0.0, 0.0, 1.0])[:3])
    return np.array(out_centres), np.array(out_coms)


def test_chain_motion_against_transforms_and_finite_differences():
    # an independent formulation: 4x4 transforms for the centres, central differences in time
    # (the base moving at v, turning at w, the joints at qd) for the centre-of-mass speeds
    cfg = SnakeConfig(modules=6)
    rng = np.random.default_rng(21)
    h = 1e-6
    for _ in range(20):
        base, v, w = rng.normal(0.0, 1.0, 3), rng.normal(0.0, 1.0, 3), rng.normal(0.0, 2.0, 3)
        orn = rng.normal(size=4)
        orn /= np.linalg.norm(orn)
        q, qd = rng.uniform(-1.5, 1.5, cfg.modules), rng.normal(0.0, 2.0, cfg.modules)
        rotation = _quat_matrix(orn)
        centres, _ = _points(cfg, base, rotation, q)

        def coms_at(dt):
            theta = np.linalg.norm(w) * dt
            turn = _axis_angle(w / np.linalg.norm(w), theta)
            return _points(cfg, base + v * dt, turn @ rotation, q + qd * dt)[1]

        speeds = np.linalg.norm((coms_at(h) - coms_at(-h)) / (2 * h), axis=1)
        m = _chain_motion(cfg, base, orn, v, w, q, qd)
        np.testing.assert_allclose(m[:3], centres.mean(axis=0), rtol=1e-12, atol=1e-12)
        assert m[3] == pytest.approx(speeds.max(), rel=1e-6)
        assert m[6] == pytest.approx(speeds.sum(), rel=1e-6)
        assert m[4] == pytest.approx(np.sqrt((centres[:, :2] ** 2).sum(axis=1).max()), rel=1e-12)
        assert m[5] == pytest.approx(centres[:, 2].min(), rel=1e-12, abs=1e-12)


def test_chain_points_against_transforms():
    # every link's centre and centre of mass, base first, as the 4x4 transforms place them
    cfg = SnakeConfig(modules=5)
    rng = np.random.default_rng(22)
    for _ in range(5):
        base, orn = rng.normal(0.0, 1.0, 3), rng.normal(size=4)
        orn /= np.linalg.norm(orn)
        q = rng.uniform(-1.5, 1.5, cfg.modules)
        state = np.concatenate([base, orn, np.zeros(6), q, np.zeros(cfg.modules)])
        centres, coms, speeds = np.full((6, 3), np.nan), np.full((6, 3), np.nan), np.full(6, np.nan)
        points(state, *_chain(cfg), centres, coms, speeds)
        want_centres, want_coms = _points(cfg, base, _quat_matrix(orn), q)
        np.testing.assert_allclose(centres, want_centres, rtol=0, atol=1e-12)
        np.testing.assert_allclose(coms, want_coms, rtol=0, atol=1e-12)
        np.testing.assert_array_equal(speeds, np.zeros(6))  # at rest


def test_chain_reduce_edge_cases():
    # every centre on the world's z axis: farthest 0 (not NaN); a NaN base speed makes the top speed NaN
    centres = np.array([[0.0, 0.0, 0.3], [0.0, 0.0, 0.2], [0.0, 0.0, 0.1]])
    out = reduce(centres, np.array([1.0, 2.0, 3.0]))
    assert out == pytest.approx((0.0, 0.0, 0.2, 3.0, 0.0, 0.1, 6.0), rel=1e-12, abs=1e-15)
    assert math.isnan(reduce(centres, np.array([math.nan, 2.0, 3.0]))[3])
    out = reduce(np.full((3, 3), np.nan), np.array([1.0, 2.0, 3.0]))
    assert math.isnan(out[4]) and out[5] == math.inf  # no centre compared: no distance, no lowest


def _axis_angle(axis, angle):
    k = np.array([[0.0, -axis[2], axis[1]], [axis[2], 0.0, -axis[0]], [-axis[1], axis[0], 0.0]])
    return np.eye(3) + math.sin(angle) * k + (1 - math.cos(angle)) * (k @ k)


def test_chain_motion_passes_nan():
    m = _chain_motion(CFG, (0.0, 0.0, 0.03), (0.0, 0.0, 0.0, 1.0), *REST, (0.0, math.nan, 0.0), (0.0,) * 3)
    assert math.isnan(m[0]) and math.isnan(m[6])


def test_snake_motion_reads_the_base_and_uses_the_joints_given():
    client = FakeClient([(0.0, 0.0, 0.03)] + [(9.0, 9.0, 9.0)] * 3, [(0.0, 0.0, 0.0, 1.0)] * 4, [(0.6, 0.8, 0.0)] * 4)
    snake = _spawn(client)
    m = snake.motion((0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    assert m.centroid == pytest.approx((0.16, 0.0, 0.03), rel=1e-12)  # the link frames given are not read
    assert m.top_speed == pytest.approx(1.0, rel=1e-12) and m.speed_sum == pytest.approx(4.0, rel=1e-12)
    assert m.farthest_xy == pytest.approx(0.32, rel=1e-12) and m.lowest_z == pytest.approx(0.03, rel=1e-12)


def test_joint_lists_and_joint_array_read_q_qdot_and_motor_torque():
    snake = _spawn(FakeClient([(0.0, 0.0, 0.0)] * 4, [(0.0, 0.0, 0.0, 1.0)] * 4))
    q, qd, tau = snake.joint_lists()
    assert (q, qd, tau) == ((0.0, 0.1, 0.2), (0.0, -1.0, -2.0), (0.0, 2.0, 4.0))
    np.testing.assert_array_equal(snake.joint_array(), [q, qd, tau])
