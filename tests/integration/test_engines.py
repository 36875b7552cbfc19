"""The two engines against each other (docs/MODEL.md, "MuJoCo"): the servo, flat ground, a push
by one obstacle. Tolerances and why:

- The servo: MuJoCo's position actuator was matched to Bullet's motor on this step response
  (`harness.sim.mjcf.SERVO_DAMPING`, RMS 0.008-0.010 rad); 0.015 rad (5 % of the 0.3 rad step)
  fails the neighbouring gains (5 and above on the floating robot).
- Flat ground: where the friction laws coincide (MuJoCo's pyramidal cone; PyBullet at heading
  0, where its box of friction directions lies on the body's axes) the engines made the same
  10 s within 1 %; 5 % leaves room for MuJoCo's and PyBullet's patch releases. With MuJoCo's
  elliptic cone (the model) the robot is rotation invariant to the bit, where PyBullet's speed
  varies by +-22 % with the heading (`test_snake.py`'s xfail).
- The push: Coulomb's law fixes the ground's sliding friction along the body, mu_along m g, in
  both engines: their impulses agree with it within 15 % and with each other within 5 %.
"""

from __future__ import annotations

import math
import time
from pathlib import Path

import numpy as np
import pytest

from harness.config.load import load_experiment
from harness.control.build import controller_params
from harness.robot.sensing import TorqueSensor
from harness.sim.calibration import friction_offsets
from harness.sim.metrics import thrust_metrics
from harness.sim.scene import build_scene
from harness.sim.servo import step_response
from harness.sim.timeseries import TrialSeries
from harness.sim.trial import CONTACT_SAMPLE_EVERY, _control_loop, settle_robot, stepped_forces

import mujoco  # noqa: E402 (the test extra installs it)

from harness.sim import mjcf  # noqa: E402
from harness.sim.mujoco_engine import MujocoEngine, compile_model  # noqa: E402

pytestmark = pytest.mark.sim

ROOT = Path(__file__).resolve().parents[2]
FLAT = ROOT / "configs" / "flat.yaml"
DT = 1.0 / 60.0


def _step_response(engine: str, joint: int, ground: bool) -> np.ndarray:
    """(q [rad], motor torque [N m]) of `joint` over 120 physics steps after a 0.3 rad set-point
    step, (120, 2) (`harness.sim.servo`)."""
    return step_response(load_experiment(FLAT, [f"engine={engine}"]), joint, ground)


@pytest.mark.parametrize(("joint", "ground"), [(8, False), (7, False), (8, True)])  # lateral 8, dorsal 7
def test_the_mujoco_servo_steps_like_bullets_motor(joint, ground):
    bullet, mj = _step_response("pybullet", joint, ground)[:, 0], _step_response("mujoco", joint, ground)[:, 0]
    assert abs(bullet[-1] - 0.3) < 0.01 and abs(mj[-1] - 0.3) < 0.01  # both reach the set-point
    assert float(np.sqrt(np.mean((bullet - mj) ** 2))) < 0.015


def test_under_load_the_mujoco_servo_sags_by_its_stiffness():
    """A dorsal step on the ground lifts half the robot: Bullet's motor holds the set-point (a
    rigid constraint below the torque limit); MuJoCo's servo, a spring of kp = kv kp_b / h, sags
    by the load over kp (docs/MODEL.md, "MuJoCo")."""
    bullet, mj = _step_response("pybullet", 7, True), _step_response("mujoco", 7, True)
    assert abs(bullet[-1, 0] - 0.3) < 0.005
    kp = mjcf.SERVO_DAMPING * 0.3 * 240.0  # position_gain 0.3 at 240 Hz
    load = abs(mj[-20:, 1].mean())
    assert load > 2.0  # the lift loads the joint
    assert 0.3 - mj[-20:, 0].mean() == pytest.approx(load / kp, rel=0.25)


def _flat_run(engine: str, heading: float, tmp_path: Path, cone: str = "elliptic", seconds: float = 10.0) -> np.ndarray:
    """NC on flat ground from (0, 0) at `heading`, through the trial loop: the centroid's planar
    path (rows, 2) [m]."""
    cfg = load_experiment(FLAT, [f"engine={engine}"])
    offsets = friction_offsets(cfg, tmp_path)
    params = controller_params(cfg.snake, cfg.controller, "NC", DT, (offsets["lateral"], offsets["dorsal"]))
    scene = build_scene(cfg, 0, tmp_path)
    if cone != "elliptic":
        xml, names = mjcf.model_xml(cfg, scene.world.recipe, cfg.world.extent_m + 2.0, cone=cone)
        scene.engine = MujocoEngine(cfg, compile_model(xml), names, "")
    try:
        e, n = scene.engine, scene.engine.n_joints
        e.place(0.0, 0.0, heading, np.zeros(n))
        sensor = TorqueSensor.create(cfg.snake.sensor, n, DT, np.random.default_rng(0))
        sent = settle_robot(cfg, scene, np.zeros(n), DT)
        status, reason, ts = _control_loop(cfg, scene, params, sensor, sent, seconds, DT, time.perf_counter(), None, None)
    finally:
        scene.close()
    assert status == "ok", reason
    return ts.centroid[:, :2]


def _speed_and_direction(path: np.ndarray, heading: float, seconds: float = 10.0) -> tuple[float, float]:
    """(speed [m/s], angle between the travel and the head's direction [rad]); the head is at
    the body frame's -x (`harness.robot.urdf`)."""
    d = path[-1] - path[0]
    head = -np.array([math.cos(heading), math.sin(heading)])
    return float(np.hypot(*d)) / seconds, math.acos(min(1.0, float(np.dot(d, head) / np.hypot(*d))))


def test_flat_ground_engines_agree_where_their_friction_laws_coincide(tmp_path):
    bullet = _speed_and_direction(_flat_run("pybullet", 0.0, tmp_path), 0.0)
    mj = _speed_and_direction(_flat_run("mujoco", 0.0, tmp_path, cone="pyramidal"), 0.0)
    assert bullet[0] > 0.02 and mj[0] > 0.02  # both crawl (2.6 body lengths a minute)
    assert mj[0] == pytest.approx(bullet[0], rel=0.05)
    assert bullet[1] < math.radians(5) and mj[1] < math.radians(5)  # head first
    assert abs(mj[1] - bullet[1]) < math.radians(3)


def test_flat_ground_in_mujoco_does_not_depend_on_the_heading(tmp_path):
    a = _flat_run("mujoco", 0.0, tmp_path, seconds=5.0)
    b = _flat_run("mujoco", math.pi / 4, tmp_path, seconds=5.0)
    turn = np.array([[math.cos(math.pi / 4), -math.sin(math.pi / 4)], [math.sin(math.pi / 4), math.cos(math.pi / 4)]])
    np.testing.assert_allclose((a - a[0]) @ turn.T, b - b[0], atol=1e-4)  # the same path, turned


BOARD_HALF_M = (0.01, 0.1, 0.04)
PUSH_SPEED_M_S = 0.05
PUSH_S = 4.0
GAP_M = 0.005


def _bullet_board(scene, z: float):
    """PyBullet: the robot at heading 0 and a board held by a constraint behind its tail; the
    board's start and a function that moves it."""
    c, snake = scene.client, scene.snake
    scene.engine.place(0.0, 0.0, 0.0, np.zeros(snake.n_joints))
    tail_end = float(c.getAABB(snake.body_id, snake.joint_indices[-1])[1][0])
    start = np.array([tail_end + BOARD_HALF_M[0] + GAP_M, 0.0])
    board = c.createMultiBody(50.0, c.createCollisionShape(c.GEOM_BOX, halfExtents=BOARD_HALF_M), basePosition=(float(start[0]), 0.0, z))
    c.changeDynamics(board, -1, lateralFriction=0.0)
    hold = c.createConstraint(board, -1, -1, -1, c.JOINT_FIXED, (0, 0, 0), (0, 0, 0), (float(start[0]), 0.0, z))

    def move(p):
        c.changeConstraint(hold, (float(p[0]), float(p[1]), z), maxForce=5000.0)

    return start, move


def _mujoco_board(cfg, scene, z: float):
    """MuJoCo: the same, the board a mocap body with a frictionless face, in the model of the
    scene's world (the scene's engine is replaced)."""
    xml, names = mjcf.model_xml(cfg, scene.world.recipe, cfg.world.extent_m + 2.0)
    probe = MujocoEngine(cfg, compile_model(xml), names, "")
    probe.place(0.0, 0.0, 0.0, np.zeros(probe.n_joints))
    m, d = probe.model, probe.data
    tail = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, names.links[-1])
    tail_end = float(d.geom_xpos[tail, 0] + d.geom_xmat[tail].reshape(3, 3)[0, 2] * m.geom_size[tail, 1] + m.geom_size[tail, 0])
    start = np.array([tail_end + BOARD_HALF_M[0] + GAP_M, 0.0])
    board = (
        f'<body name="board" mocap="true" pos="{float(start[0])!r} 0 {float(z)!r}"><geom type="box" size="{mjcf._v(BOARD_HALF_M)}" '
        'contype="1" conaffinity="2" priority="2" friction="0 0 0" condim="3"/></body>'
    )
    scene.engine = e = MujocoEngine(cfg, compile_model(xml.replace("</worldbody>", board + "</worldbody>")), names, "")
    e.place(0.0, 0.0, 0.0, np.zeros(e.n_joints))

    def move(p):
        e.data.mocap_pos[0] = (float(p[0]), float(p[1]), z)

    return start, move


def _pushed(engine: str, tmp_path: Path) -> dict:
    """The straight robot pushed along its axis by a flat-faced board at its tail (frictionless
    face, 0.05 m/s), as `test_thrust.py` does in PyBullet: the thrust metrics of the samples,
    taken as the trial loop takes them, the travel [m] and Coulomb's ground impulse [N s]."""
    cfg = load_experiment(FLAT, [f"engine={engine}"])
    scene = build_scene(cfg, 0, tmp_path)
    z = BOARD_HALF_M[2] + 0.01
    try:
        start, move = _bullet_board(scene, z) if engine == "pybullet" else _mujoco_board(cfg, scene, z)
        e, n = scene.engine, scene.engine.n_joints
        axis = np.array([-1.0, 0.0])  # tail to head at heading 0
        steps = int(PUSH_S / DT)
        ts = TrialSeries.allocate(steps, n, 1, 1)
        for k in range(steps):
            move(start + axis * PUSH_SPEED_M_S * k * DT)
            e.send([0.0] * n, [0.0] * n)
            forces = stepped_forces(e, cfg.trial.substeps)  # as the trial loop samples
            ts.t[k] = (k + 1) * DT
            ts.centroid[k] = scene.snake.link_centres_world().mean(axis=0) if engine == "pybullet" else e.link_centres_world().mean(axis=0)
            if k % CONTACT_SAMPLE_EVERY == 0:
                ts.ground_contacts[k], ts.obstacle_contacts[k] = 17, 1
                ts.ground_force[k], ts.obstacle_force[k] = forces
    finally:
        scene.close()
    metrics = thrust_metrics(ts, cfg)
    metrics["travel_m"] = float(np.dot(ts.centroid[-1, :2] - ts.centroid[0, :2], axis))
    skin = cfg.snake.skin
    mu = skin.friction * skin.along_ratio * cfg.world.ground_friction
    metrics["coulomb_ns"] = mu * cfg.snake.mass_kg * 9.81 * (PUSH_S - GAP_M / PUSH_SPEED_M_S)
    return metrics


def test_a_push_by_one_obstacle_reads_alike_in_both_engines(tmp_path):
    bullet, mj = _pushed("pybullet", tmp_path), _pushed("mujoco", tmp_path)
    for m in (bullet, mj):
        assert m["travel_m"] > 0.8 * PUSH_SPEED_M_S * PUSH_S  # pushed head first
        assert m["thrust_obstacle_frac"] > 0.97
        assert m["thrust_ground_resist_ns"] == pytest.approx(m["coulomb_ns"], rel=0.15)
    assert mj["thrust_ground_resist_ns"] == pytest.approx(bullet["thrust_ground_resist_ns"], rel=0.05)
    assert mj["thrust_obstacle_push_ns"] == pytest.approx(bullet["thrust_obstacle_push_ns"], rel=0.05)


def test_a_mujoco_simulation_that_blows_up_fails_its_trial_instead_of_restarting():
    cfg = load_experiment(FLAT, ["engine=mujoco"])
    scene = build_scene(cfg, 0, None)
    e = scene.engine
    try:
        e.place(0.0, 0.0, 0.0, np.zeros(e.n_joints))
        e.step()
        assert e.failure() is None
        e.data.xfrc_applied[e._links[3], 3:] = 1e14  # a torque on a link far beyond anything the model makes
        e.step()  # MuJoCo warns (to the log), resets its state and steps on
        assert "unstable" in e.failure()
    finally:
        scene.close()


def test_a_mujoco_run_writes_its_tables_and_an_opengl_video(tmp_path):
    import json

    from harness.commands.cli import main

    out = tmp_path / "run"
    code = main([
        "run", str(FLAT), "--out", str(out), "--workers", "1", "--cache-dir", str(tmp_path / "cache"),
        "--set", "engine=mujoco", "--set", "trial.duration_s=1", "--set", "trial.poses=1", "--set", "trial.repeats=1",
        "--set", "controllers=[NC, PDC]",
    ])  # fmt: skip
    assert code == 0
    record = json.loads((out / "trials" / "NC_p00_r00" / "trial.json").read_text())
    assert record["status"] == "ok" and record["engine"] == "mujoco" and record["urdf_sha256"] is None
    assert len(record["mjcf_sha256"]) == 64
    assert record["video"]["status"] == "ok" and record["video"]["renderer"] == "gl" and record["video"]["frames"] >= 10
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["engine"] == "mujoco" and manifest["versions"]["mujoco"] == mujoco.__version__
    assert "PDC" in (out / "summary.md").read_text()
    # the recorded poses re-render through the same OpenGL renderer
    assert main(["render", str(out / "trials" / "NC_p00_r00"), "--out", str(tmp_path / "again.webm"), "--cache-dir", str(tmp_path / "cache")]) == 0
    assert (tmp_path / "again.webm").stat().st_size > 1000


def test_a_mujoco_engine_on_the_shared_model_starts_from_the_joints_own_damping():
    """The model is shared by a process's engines, and the emulation of 3.3's clamped servo
    (MuJoCo 3.5 and later) leaves a clamped joint's kv in its damping after the last step: the
    next engine must start from the damping the model was written with."""
    from harness.sim.mujoco_engine import OLD_CLAMP_INTEGRATION

    cfg = load_experiment(FLAT, ["engine=mujoco"])
    first = build_scene(cfg, 0, None)
    try:
        e = first.engine
        e.place(0.0, 0.0, 0.0, np.zeros(e.n_joints))
        for _ in range(3):
            e.send([1.2] * e.n_joints, [0.0] * e.n_joints)  # far from the joints: every servo at its limit
            e.step()
        model, dofs = e.model, e.model.jnt_dofadr[e.model.actuator_trnid[:, 0]]
        if OLD_CLAMP_INTEGRATION:
            assert e._clamped is None
            return
        assert (model.dof_damping[dofs] > cfg.snake.joint_damping).any()  # the last step's clamped joints
    finally:
        first.close()
    second = build_scene(cfg, 0, None)
    try:
        assert second.engine.model is model  # the same compiled model
        np.testing.assert_array_equal(model.dof_damping[dofs], cfg.snake.joint_damping)
        np.testing.assert_array_equal(second.engine._clamped[5], cfg.snake.joint_damping)
    finally:
        second.close()
