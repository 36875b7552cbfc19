"""The snake in PyBullet: the model as loaded, joint limits, the tau_ext sign on static rigs,
flat-ground propulsion from anisotropic friction, and a two-minute rock-pile trial.

Measured figures (flat-ground body lengths, rig torques) are printed (visible with `-s`) and
recorded as test properties (`record_property`, shown in a JUnit report).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pybullet
import pytest

from harness.core.seeds import trial_seeds
from harness.config.schema import ExperimentConfig, SensorConfig, SkinConfig, SnakeConfig
from harness.robot.kinematics import Chain, points
from harness.robot.sensing import TorqueSensor
from harness.robot.snake import Snake
from harness.robot.urdf import write_snake_urdf
from harness.core.bullet import new_client
from harness.sim.metrics import JOINT_SPEED_FAILURE, LAUNCH_HARD_FACTOR, check_stability
from harness.sim.trial import run_trial
from harness.worlds.bodies import add_ground

pytestmark = pytest.mark.sim

ROOT = Path(__file__).resolve().parents[2]
PHYSICS_HZ = 240.0
CONTROL_HZ = 60.0
DT = 1.0 / CONTROL_HZ
SUBSTEPS = int(PHYSICS_HZ / CONTROL_HZ)
LATERAL_JOINT, DORSAL_JOINT = 6, 7
"""Mid-body joints used by the rigs (even = lateral, z axis; odd = dorsal, y axis)."""


# --------------------------------------------------------------------------------- helpers ---
def spawn(client, cfg: SnakeConfig, tmp_path: Path, position=(0.0, 0.0, 0.1), heading: float = 0.0) -> Snake:
    return Snake.spawn(client, cfg, write_snake_urdf(cfg, tmp_path / "urdf"), position, heading)


def pb_link(link: int) -> int:
    """PyBullet link index of URDF link_k (the base is -1, link_{k+1} is joint k's child, index k)."""
    return link - 1


def fix_link(client, snake: Snake, link: int) -> int:
    """Weld URDF link_k to the world where it is now."""
    index = pb_link(link)
    if index < 0:
        pos, orn = client.getBasePositionAndOrientation(snake.body_id)
    else:
        pos, orn = client.getLinkState(snake.body_id, index, computeForwardKinematics=1)[4:6]
    cid = client.createConstraint(
        snake.body_id, index, -1, -1, pybullet.JOINT_FIXED, [0, 0, 0], [0, 0, 0], pos, childFrameOrientation=orn
    )
    client.changeConstraint(cid, maxForce=1e5)
    return cid


def exact_sensor(n: int, tc: float = 0.0) -> TorqueSensor:
    return TorqueSensor.create(SensorConfig(noise_std_nm=0.0, bias_std_nm=0.0, filter_time_constant_s=tc), n, DT, np.random.default_rng(0))


def joint_world_axis(k: int) -> np.ndarray:
    """World axis of joint k for a straight snake at heading 0."""
    return np.array([0.0, 0.0, 1.0]) if k % 2 == 0 else np.array([0.0, 1.0, 0.0])


def report(record_property, name: str, value) -> None:
    print(f"\n[test_snake] {name} = {value}")
    record_property(name, value)


# ----------------------------------------------------------------------- the loaded model ---
@pytest.mark.parametrize("modules", [16, 7])
def test_urdf_loads_with_configured_joints_axes_mass_and_names(clients, tmp_path, modules):
    cfg = SnakeConfig(modules=modules)
    client = clients(gravity=True)
    snake = Snake.spawn(client, cfg, write_snake_urdf(cfg, tmp_path), (0, 0, 0.1), 0.0)
    body = snake.body_id
    assert client.getNumJoints(body) == modules == snake.n_joints
    assert client.getBodyInfo(body)[0].decode() == "link_0"
    total = client.getDynamicsInfo(body, -1)[0]
    for k in range(modules):
        info = client.getJointInfo(body, k)
        assert info[2] == pybullet.JOINT_REVOLUTE, f"joint_{k}"
        assert info[1].decode() == f"joint_{k}"
        assert info[12].decode() == f"link_{k + 1}"
        expected_axis = (0.0, 0.0, 1.0) if k % 2 == 0 else (0.0, 1.0, 0.0)
        assert info[13] == pytest.approx(expected_axis)
        assert (info[8], info[9]) == pytest.approx((-cfg.joint_limit_rad, cfg.joint_limit_rad))
        assert info[10] == pytest.approx(cfg.torque_limit_nm)
        assert info[11] == pytest.approx(cfg.speed_limit_rad_s)
        assert info[16] == k - 1  # serial chain
        total += client.getDynamicsInfo(body, k)[0]
    assert total == pytest.approx(cfg.mass_kg, abs=1e-4)
    if modules == 16:
        assert total == pytest.approx(3.66, abs=1e-3)
    # skin applied to every link: anisotropic friction [along_ratio, 1, 1], lateral friction
    for link in range(-1, modules):
        dyn = client.getDynamicsInfo(body, link)
        assert dyn[1] == pytest.approx(cfg.skin.friction)
    # lying straight, the link centres span the body: first and last are link_0's / link_N's centres
    centres = snake.link_centres_world()
    assert centres.shape == (modules + 1, 3)
    assert np.all(np.diff(centres[:, 0]) > 0)  # head at -x, tail toward +x
    assert centres[:, 1:] == pytest.approx(np.tile([0.0, 0.1], (modules + 1, 1)), abs=1e-6)


# --------------------------------------------------------------------------- joint limits ---
def drive(client, snake: Snake, target: np.ndarray, seconds: float, push=None) -> tuple[np.ndarray, np.ndarray]:
    """Command `target` at the control rate; returns (max |q| per joint over the run, final q)."""
    sent = np.zeros(snake.n_joints)
    peak = np.zeros(snake.n_joints)
    for _ in range(int(round(seconds * CONTROL_HZ))):
        sent = snake.command(target, sent, DT)
        for _ in range(SUBSTEPS):
            if push is not None:
                push()
            client.stepSimulation()
            q, _, _ = snake.joint_state()
            peak = np.maximum(peak, np.abs(q))
    return peak, snake.joint_state()[0]


def test_joint_limits_hold_when_commanded_beyond(clients, tmp_path):
    cfg = SnakeConfig()
    limit = cfg.joint_limit_rad
    # two joints, one per plane, floating in zero gravity
    client = clients(gravity=False)
    snake = spawn(client, cfg, tmp_path, (0, 0, 0.5))
    target = np.zeros(cfg.modules)
    target[14], target[13] = limit + 1.0, -(limit + 1.0)
    peak, final = drive(client, snake, target, 2.0)
    assert peak.max() <= limit + 0.02, peak
    assert np.abs(final[[13, 14]]) == pytest.approx([limit, limit], abs=0.005)
    # every joint beyond its limit, lying on the ground: the body coils into itself
    client = clients(gravity=True)
    add_ground(client, 1.0, None)
    snake = spawn(client, cfg, tmp_path, (0, 0, cfg.diameter_m / 2 + 0.001))
    target = np.array([(limit + 1.0) * (1 if k % 2 == 0 else -1) for k in range(cfg.modules)])
    peak, final = drive(client, snake, target, 3.0)
    print(f"\n[test_snake] all joints commanded beyond: peak overshoot {peak.max() - limit:.4f} rad, final {np.abs(final).max() - limit:.4f} rad")
    assert peak.max() <= limit + 0.05
    assert np.abs(final).max() <= limit + 0.005


@pytest.mark.parametrize("joint", [14, 13])
def test_joint_limit_holds_against_a_push_beyond_the_torque_limit(clients, tmp_path, joint):
    """10 N m on the distal link (motor holds at most 7 N m toward 0): the limit takes the rest."""
    cfg = SnakeConfig()
    client = clients(gravity=False)
    snake = spawn(client, cfg, tmp_path, (0, 0, 0.5))
    fix_link(client, snake, joint)
    moment = (10.0 * joint_world_axis(joint)).tolist()

    def push():
        client.applyExternalTorque(snake.body_id, joint, moment, pybullet.WORLD_FRAME)

    peak, final = drive(client, snake, np.zeros(cfg.modules), 2.0, push)
    assert final[joint] == pytest.approx(cfg.joint_limit_rad, abs=0.005)
    assert peak[joint] <= cfg.joint_limit_rad + 0.02


@pytest.mark.xfail(
    strict=True,
    reason="PyBullet's joint limit does not correct a deep overshoot with split impulse on (the "
    "default): 15 N m on the tail hits the limit at ~50 rad/s and the joint stays 0.18 rad beyond "
    "it; with setPhysicsEngineParameter(useSplitImpulse=0) it recovers",
)
def test_joint_limit_recovers_after_a_hard_impact(clients, tmp_path):
    cfg = SnakeConfig()
    client = clients(gravity=False)
    snake = spawn(client, cfg, tmp_path, (0, 0, 0.5))
    fix_link(client, snake, 14)

    def push():
        client.applyExternalTorque(snake.body_id, 14, [0.0, 0.0, 15.0], pybullet.WORLD_FRAME)

    _, final = drive(client, snake, np.zeros(cfg.modules), 2.0, push)
    print(f"\n[test_snake] 15 N m push on joint 14: final q = {final[14]:.4f} rad (limit {cfg.joint_limit_rad:.4f})")
    assert final[14] <= cfg.joint_limit_rad + 0.02


# ---------------------------------------------------------------- tau_ext sign, static rig ---
def hold_and_push(client, snake: Snake, joint: int, moment: float, mode: str, seconds: float = 2.0) -> np.ndarray:
    """Hold every joint at 0; push link_{joint+1} about joint's axis by `moment` [N m].

    mode "torque": a pure torque on the distal link (world frame); mode "force": a force at 3 cm
    from the joint along the distal link, perpendicular to the body and the axis (r x F = moment).
    Returns tau_ext (noise-free, unfiltered sensor) averaged over the last 0.5 s.
    """
    axis = joint_world_axis(joint)
    sensor = exact_sensor(snake.n_joints)
    sent = np.zeros(snake.n_joints)
    readings = []
    lever = 0.03

    def push():
        if mode == "torque":
            client.applyExternalTorque(snake.body_id, joint, (moment * axis).tolist(), pybullet.WORLD_FRAME)
            return
        state = client.getLinkState(snake.body_id, joint, computeForwardKinematics=1)
        origin = np.array(state[4])  # link_{joint+1}'s frame: at the joint
        body_x = np.array(client.getMatrixFromQuaternion(state[5])).reshape(3, 3)[:, 0]
        force = np.cross(axis, body_x) * (moment / lever)
        client.applyExternalForce(snake.body_id, joint, force.tolist(), (origin + lever * body_x).tolist(), pybullet.WORLD_FRAME)

    steps = int(round(seconds * CONTROL_HZ))
    for k in range(steps):
        sent = snake.command(np.zeros(snake.n_joints), sent, DT)
        for _ in range(SUBSTEPS):
            push()
            client.stepSimulation()
        tau_ext = sensor.update(snake.joint_state()[2])
        if k >= steps - int(0.5 * CONTROL_HZ):
            readings.append(tau_ext.copy())
    return np.mean(readings, axis=0)


@pytest.mark.parametrize("mode", ["torque", "force"])
@pytest.mark.parametrize("joint", [LATERAL_JOINT, DORSAL_JOINT], ids=["lateral", "dorsal"])
def test_tau_ext_sign_on_a_static_rig(clients, tmp_path, record_property, joint, mode):
    """Environment pushes joint k toward larger angles -> tau_ext_k > 0, ~ the applied moment."""
    cfg = SnakeConfig()
    moment = 1.0
    values = {}
    for sign in (+1, -1):
        client = clients(gravity=False)
        snake = spawn(client, cfg, tmp_path, (0, 0, 0.5))
        fix_link(client, snake, joint)  # the proximal link is welded: only joint k carries the push
        tau_ext = hold_and_push(client, snake, joint, sign * moment, mode)
        values[sign] = float(tau_ext[joint])
        others = np.abs(np.delete(tau_ext, joint)).max()
        assert sign * tau_ext[joint] > 0
        assert tau_ext[joint] == pytest.approx(sign * moment, rel=0.05)
        assert others < 0.05, tau_ext
        q = snake.joint_state()[0]
        assert np.abs(q).max() < 0.05  # held near 0
        report(record_property, f"tau_ext_{'lateral' if joint % 2 == 0 else 'dorsal'}_{mode}_{'+' if sign > 0 else '-'}1Nm", round(values[sign], 4))
        report(record_property, f"tau_ext_others_max_{joint}_{mode}_{sign:+d}", round(float(others), 4))
    assert values[+1] == pytest.approx(-values[-1], rel=0.02)


@pytest.mark.parametrize("side", [+1, -1])
def test_tau_ext_from_a_fixed_obstacle(clients, tmp_path, record_property, side):
    """A static box beside the tail blocks lateral joint 14 bent toward `side` * angle.

    Positive lateral angle swings the tailward links counter-clockwise seen from above, i.e. toward
    +y for a snake along +x. With the box on the +y side, the motor pushes toward +angle and the
    box pushes back toward smaller angles: by the convention (tau_ext > 0 = environment pushes
    toward larger angles) tau_ext_14 < 0, and the mirror case gives > 0.
    """
    cfg = SnakeConfig()
    joint = 14
    client = clients(gravity=False)
    snake = spawn(client, cfg, tmp_path, (0, 0, 0.5))
    fix_link(client, snake, joint)
    joint_pos = np.array(client.getLinkState(snake.body_id, joint, computeForwardKinematics=1)[4])
    half = [0.05, 0.02, 0.1]
    gap = 0.01
    centre = joint_pos + np.array([0.12, side * (cfg.diameter_m / 2 + gap + half[1]), 0.0])
    box = client.createMultiBody(0, client.createCollisionShape(pybullet.GEOM_BOX, halfExtents=half), basePosition=centre.tolist())
    sensor = TorqueSensor.create(SensorConfig(noise_std_nm=0.0), snake.n_joints, DT, np.random.default_rng(0))
    target = np.zeros(cfg.modules)
    target[joint] = side * 0.6
    sent = np.zeros(cfg.modules)
    for _ in range(int(2.0 * CONTROL_HZ)):
        sent = snake.command(target, sent, DT)
        for _ in range(SUBSTEPS):
            client.stepSimulation()
        q, _, tau_motor = snake.joint_state()
        tau_ext = sensor.update(tau_motor)
    contacts = client.getContactPoints(bodyA=snake.body_id, bodyB=box)
    assert contacts, "the tail never reached the box"
    assert 0 < side * q[joint] < 0.3  # blocked well short of the 0.6 rad set-point
    assert side * tau_ext[joint] < -1.0
    assert abs(tau_ext[joint]) <= cfg.torque_limit_nm + 0.05
    assert np.abs(np.delete(tau_ext, joint)).max() < 0.1
    report(record_property, f"tau_ext_obstacle_side{side:+d}", round(float(tau_ext[joint]), 4))


def test_zero_motion_in_free_space_reads_zero(clients, tmp_path):
    cfg = SnakeConfig()
    client = clients(gravity=False)
    snake = spawn(client, cfg, tmp_path, (0, 0, 0.5))
    sensor = TorqueSensor.create(cfg.sensor.model_copy(update={"noise_std_nm": 0.0}), snake.n_joints, DT, np.random.default_rng(0))
    sent = np.zeros(cfg.modules)
    worst = 0.0
    for _ in range(int(2.0 * CONTROL_HZ)):
        sent = snake.command(np.zeros(cfg.modules), sent, DT)
        for _ in range(SUBSTEPS):
            client.stepSimulation()
        tau_ext = sensor.update(snake.joint_state()[2])
        worst = max(worst, float(np.abs(tau_ext).max()))
    assert worst < 0.01
    assert np.abs(snake.joint_state()[0]).max() < 1e-6


# ---------------------------------------------------------------- flat-ground locomotion ---
def assert_motion_is_link_states(snake: Snake, q, qd) -> None:
    """The chain's kinematics against PyBullet's getLinkStates: centres of mass and their speeds
    to rounding; the link centres to 1e-6 m, because PyBullet reports link frames in single
    precision (a link frame at y = 0.2 comes out at 0.20000000298)."""
    client, body = snake.client, snake.body_id
    pos, orn = client.getBasePositionAndOrientation(body)
    lin, ang = client.getBaseVelocity(body)
    chain = Chain.of(snake.cfg)
    n = snake.n_joints + 1
    centres, coms, speeds = np.empty((n, 3)), np.empty((n, 3)), np.empty(n)
    state = np.array(pos + orn + lin + ang + tuple(q) + tuple(qd))
    points(state, chain.joint_x, chain.lateral, chain.centre_x, chain.com_x, centres, coms, speeds)
    links = client.getLinkStates(body, snake.joint_indices, computeLinkVelocity=1, computeForwardKinematics=1)
    np.testing.assert_allclose(coms, [pos] + [s[0] for s in links], rtol=0, atol=1e-12)
    np.testing.assert_allclose(speeds, [math.hypot(*lin)] + [math.hypot(*s[6]) for s in links], rtol=1e-9, atol=1e-12)
    bullet_centres, bullet_speeds = snake.kinematics()
    np.testing.assert_allclose(centres, bullet_centres, rtol=0, atol=1e-6)
    m = snake.motion(q, qd)
    np.testing.assert_allclose(m.centroid, centres.mean(axis=0), rtol=0, atol=1e-12)
    assert (m.top_speed, m.speed_sum) == pytest.approx((speeds.max(), speeds.sum()), rel=1e-12)
    assert m.lowest_z == pytest.approx(centres[:, 2].min(), rel=0, abs=1e-12)
    assert m.farthest_xy == pytest.approx(math.sqrt((centres[:, :2] ** 2).sum(axis=1).max()), rel=1e-12)
    np.testing.assert_allclose(speeds, bullet_speeds, rtol=1e-9, atol=1e-12)


def test_motion_is_pybullets_link_states_in_random_states(clients, tmp_path):
    # random joint angles and rates, base pose and velocity set by reset (no physics step)
    cfg = SnakeConfig()
    client = clients()
    snake = spawn(client, cfg, tmp_path)
    rng = np.random.default_rng(5)
    for _ in range(25):
        orn = rng.normal(size=4)
        client.resetBasePositionAndOrientation(snake.body_id, rng.normal(0.0, 2.0, 3).tolist(), (orn / np.linalg.norm(orn)).tolist())
        client.resetBaseVelocity(snake.body_id, rng.normal(0.0, 1.0, 3).tolist(), rng.normal(0.0, 3.0, 3).tolist())
        for j in snake.joint_indices:
            client.resetJointState(snake.body_id, j, float(rng.uniform(-1.5, 1.5)), float(rng.normal(0.0, 3.0)))
        q, qd, _ = snake.joint_lists()
        assert_motion_is_link_states(snake, q, qd)


def flat_ground_run(tmp_path: Path, along_ratio: float, heading: float = 0.0, seconds: float = 20.0) -> dict:
    """Fixed-amplitude lateral serpenoid (no compliance) on flat ground, friction 1.0.

    theta_k = pi/5 sin(3 pi s_k - 2 t) on even (lateral) joints, 0 on odd ones, s_k = k / (N-1),
    60 Hz commands, 4 physics steps each. Returns the centroid's displacement in body lengths,
    total and head-first (along the initial heading, toward the head).
    """
    cfg = SnakeConfig(skin=SkinConfig(along_ratio=along_ratio))
    client = new_client(PHYSICS_HZ)
    try:
        add_ground(client, 1.0, None)
        snake = spawn(client, cfg, tmp_path, (0.0, 0.0, cfg.diameter_m / 2 + 0.001), heading)
        n = snake.n_joints
        s = np.arange(n) / (n - 1)
        lateral = np.arange(n) % 2 == 0
        sent = np.zeros(n)
        start = snake.centroid()
        for k in range(int(round(seconds * CONTROL_HZ))):
            t = k * DT
            theta = np.where(lateral, math.pi / 5 * np.sin(3 * math.pi * s - 2.0 * t), 0.0)
            sent = snake.command(theta, sent, DT)
            for _ in range(SUBSTEPS):
                client.stepSimulation()
            if k % 60 == 0:
                q, qd, _ = snake.joint_state()
                centres, speeds = snake.kinematics()
                assert check_stability(q, qd, centres, speeds, ExperimentConfig()) is None
                assert_motion_is_link_states(snake, q, qd)  # while it moves on the ground
        moved = snake.centroid() - start
    finally:
        client.disconnect()
    head_dir = -np.array([math.cos(heading), math.sin(heading)])  # the head is at the -x end
    return {
        "bl": float(np.linalg.norm(moved[:2]) / cfg.length_m),
        "head_first_bl": float(moved[:2] @ head_dir / cfg.length_m),
    }


@pytest.fixture(scope="module")
def flat_anisotropic(tmp_path_factory) -> dict:
    return flat_ground_run(tmp_path_factory.mktemp("flat"), SkinConfig().along_ratio)


def test_flat_ground_serpenoid_moves_half_a_body_length_and_needs_anisotropy(flat_anisotropic, tmp_path, record_property):
    isotropic = flat_ground_run(tmp_path, 1.0)
    report(record_property, "flat_20s_anisotropic_bl", round(flat_anisotropic["bl"], 4))
    report(record_property, "flat_20s_anisotropic_head_first_bl", round(flat_anisotropic["head_first_bl"], 4))
    report(record_property, "flat_20s_isotropic_bl", round(isotropic["bl"], 4))
    assert flat_anisotropic["bl"] >= 0.5
    assert flat_anisotropic["head_first_bl"] >= 0.45  # head first: the wave runs head to tail
    assert isotropic["bl"] < 0.4 * flat_anisotropic["bl"]


@pytest.mark.xfail(
    strict=True,
    reason="PyBullet's anisotropic friction is not rotation invariant: with cone friction (PyBullet's "
    "default) the same gait made 0.67 body lengths head-first in 20 s at heading 0 but ~0.02 at "
    "heading pi/4; with it off (the harness's setting) the robot goes head first at every heading, "
    "but 0.87 body lengths at heading 0 against 1.31 at pi/4",
)
def test_flat_ground_progress_does_not_depend_on_heading(flat_anisotropic, tmp_path, record_property):
    turned = flat_ground_run(tmp_path, SkinConfig().along_ratio, heading=math.pi / 4)
    report(record_property, "flat_20s_anisotropic_heading_pi4_bl", round(turned["bl"], 4))
    report(record_property, "flat_20s_anisotropic_heading_pi4_head_first_bl", round(turned["head_first_bl"], 4))
    assert turned["head_first_bl"] == pytest.approx(flat_anisotropic["head_first_bl"], rel=0.25)


# ---------------------------------------------------------------------- rock pile trials ---
@pytest.mark.slow
@pytest.mark.parametrize("pose", [0, 1])
def test_two_minute_rock_pile_trial_is_stable(pile_setup, record_property, pose):
    cfg, cache_dir, offsets = pile_setup
    assert cfg.world.type == "rock_pile" and cfg.trial.duration_s == 120.0
    result = run_trial(cfg, "DS", pose, trial_seeds(cfg.seed, cfg.world.seed, pose, 0), offsets, cache_dir)
    ts = result.timeseries.to_arrays()
    report(record_property, f"pile_DS_pose{pose}_displacement_bl", round(result.metrics["displacement_bl"], 4))
    report(record_property, f"pile_DS_pose{pose}_max_link_speed", round(float(ts["max_link_speed"].max()), 3))
    report(record_property, f"pile_DS_pose{pose}_wall_s", round(result.metrics["wall_s"], 1))
    assert result.status == "ok", result.reason
    assert result.reason is None
    assert ts["t"][-1] == pytest.approx(cfg.trial.duration_s)
    assert np.all(np.isfinite(ts["q"])) and np.all(np.isfinite(ts["centroid"])) and np.all(np.isfinite(ts["tau_ext"]))
    # no link launched: never beyond 4x the speed limit, never over it for launch_window_s
    speed, limit = ts["max_link_speed"], cfg.trial.max_link_speed_m_s
    assert speed.max() <= LAUNCH_HARD_FACTOR * limit
    longest, run = 0, 0
    for fast in speed > limit:
        run = run + 1 if fast else 0
        longest = max(longest, run)
    assert longest * DT < cfg.trial.launch_window_s
    report(record_property, f"pile_DS_pose{pose}_samples_over_link_speed_limit", int((speed > limit).sum()))
    overshoot = float(np.abs(ts["q"]).max() - cfg.snake.joint_limit_rad)
    report(record_property, f"pile_DS_pose{pose}_max_joint_overshoot_rad", round(overshoot, 4))
    assert overshoot <= 0.05


# ------------------------------------------------------------------ check_stability rules ---
def _state(n_joints: int = 16):
    q = np.zeros(n_joints)
    qd = np.zeros(n_joints)
    centres = np.column_stack([np.linspace(0.0, 1.1, n_joints + 1), np.zeros(n_joints + 1), np.full(n_joints + 1, 0.03)])
    speeds = np.full(n_joints + 1, 0.2)
    return q, qd, centres, speeds


def test_check_stability_semantics():
    cfg = ExperimentConfig()
    assert check_stability(*_state(), cfg) is None

    for which in ("q", "qd", "centres"):
        q, qd, centres, speeds = _state()
        {"q": q, "qd": qd, "centres": centres}[which].flat[3] = np.nan
        assert "NaN" in check_stability(q, qd, centres, speeds, cfg), which

    q, qd, centres, speeds = _state()
    qd[5] = -95.0
    assert "clamp" in check_stability(q, qd, centres, speeds, cfg)
    qd[5] = 0.99 * JOINT_SPEED_FAILURE
    assert check_stability(q, qd, centres, speeds, cfg) is None  # fast but not at the clamp

    # a link over trial.max_link_speed_m_s: launched only if it stays fast for launch_window_s
    # (single-step contact impulses are tolerated), or at once beyond 4x the limit
    limit, window = cfg.trial.max_link_speed_m_s, cfg.trial.launch_window_s
    q, qd, centres, speeds = _state()
    speeds[7] = limit + 0.1
    assert check_stability(q, qd, centres, speeds, cfg) is None
    assert check_stability(q, qd, centres, speeds, cfg, fast_for_s=0.5 * window) is None
    assert "launched" in check_stability(q, qd, centres, speeds, cfg, fast_for_s=window)
    assert "launched" in check_stability(q, qd, centres, speeds, cfg, fast_for_s=window + DT)
    speeds[7] = limit  # at the limit is not over it
    assert check_stability(q, qd, centres, speeds, cfg, fast_for_s=10 * window) is None
    speeds[7] = LAUNCH_HARD_FACTOR * limit + 0.1
    assert "launched" in check_stability(q, qd, centres, speeds, cfg)
    speeds[7] = LAUNCH_HARD_FACTOR * limit - 0.1
    assert check_stability(q, qd, centres, speeds, cfg) is None

    q, qd, centres, speeds = _state()
    centres[:, 0] += cfg.world.extent_m
    assert "out of the world" in check_stability(q, qd, centres, speeds, cfg)
    q, qd, centres, speeds = _state()
    centres[4, 2] = -1.5  # fell through the ground
    assert "out of the world" in check_stability(q, qd, centres, speeds, cfg)
