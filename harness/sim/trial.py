"""One trial: build the scene, settle the robot, run the controller, log, score.

The loop per control step (period dt = 1 / control_rate, `substeps` physics steps each):
read joints -> tau_ext (sensor) -> log -> controller step -> command -> physics substeps ->
stability check. Logs are preallocated arrays at the control rate.
"""

from __future__ import annotations

import logging
import math
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from harness.batch.seeds import TrialSeeds
from harness.config.schema import ExperimentConfig
from harness.control import compliance as law
from harness.control.build import controller_params
from harness.robot.sensing import TorqueSensor
from harness.sim.scene import build_scene, draw_pose, jitter_pose, lay_snake

log = logging.getLogger(__name__)

PYBULLET_JOINT_SPEED_CLAMP = 100.0
"""PyBullet clamps joint speeds at 100 rad/s; a joint near it means the simulation blew up."""
JOINT_SPEED_FAILURE = 0.9 * PYBULLET_JOINT_SPEED_CLAMP


class TrialUnstable(Exception):
    """The simulation left the physically meaningful regime; the message is the reason."""


@dataclass
class TrialResult:
    status: str  # "ok" or "failed"
    reason: str | None
    metrics: dict
    pose: dict
    timeseries: dict[str, np.ndarray]
    video: dict | None = None
    info: dict = field(default_factory=dict)


LAUNCH_HARD_FACTOR = 4.0
JOINT_LIMIT_TOLERANCE_RAD = 0.2
"""A joint this far beyond its range went through its mechanical stop: the solver gave way."""


def check_stability(
    q: np.ndarray, qd: np.ndarray, centres: np.ndarray, speeds: np.ndarray, cfg: ExperimentConfig, fast_for_s: float = 0.0
) -> str | None:
    """Reason the state is unstable, or None. Reused by tests and the trial loop.

    `fast_for_s`: how long the fastest link has been above max_link_speed_m_s without a break.
    Single-step contact impulses between capsules and rock meshes reach ~5 m/s for one control
    step without moving the robot (its centroid moves < 1 mm then); a link launched away stays
    fast, so the test is speed over the limit for launch_window_s, or 4x the limit at once.
    """
    if not (np.all(np.isfinite(q)) and np.all(np.isfinite(qd)) and np.all(np.isfinite(centres))):
        return "NaN in the robot's state"
    beyond = float(np.max(np.abs(q))) - cfg.snake.joint_limit_rad
    if beyond > JOINT_LIMIT_TOLERANCE_RAD:
        return f"joint through its limit by {beyond:.2f} rad (> {JOINT_LIMIT_TOLERANCE_RAD} rad)"
    fastest = float(np.max(np.abs(qd)))
    if fastest >= JOINT_SPEED_FAILURE:
        return f"joint speed at PyBullet's clamp ({fastest:.1f} rad/s)"
    top = float(np.max(speeds))
    limit = cfg.trial.max_link_speed_m_s
    if top > LAUNCH_HARD_FACTOR * limit:
        return f"link launched at {top:.2f} m/s (> {LAUNCH_HARD_FACTOR:g} x trial.max_link_speed_m_s = {limit})"
    if top > limit and fast_for_s >= cfg.trial.launch_window_s - 1e-9:
        return f"link launched: above trial.max_link_speed_m_s = {limit} m/s for {fast_for_s:.2f} s"
    if float(np.max(np.linalg.norm(centres[:, :2], axis=1))) > cfg.world.extent_m or float(np.min(centres[:, 2])) < -1.0:
        return f"robot out of the world (beyond world.extent_m = {cfg.world.extent_m} m)"
    return None


def _plane_slots(params: law.ControllerParams) -> tuple[int, int]:
    return params.lateral.slots, params.dorsal.slots


def run_trial(
    cfg: ExperimentConfig,
    controller: str,
    pose_index: int,
    seeds: TrialSeeds,
    offsets: tuple[float, float],
    cache_dir: Path | None,
    video_dir: Path | None = None,
    duration_s: float | None = None,
) -> TrialResult:
    """Run one trial. `video_dir` set = record video there. Raises only on setup errors."""
    wall0 = time.perf_counter()
    duration = cfg.trial.duration_s if duration_s is None else duration_s
    dt = 1.0 / cfg.trial.control_rate_hz
    substeps = cfg.trial.substeps
    pose_rng, repeat_rng = seeds.pose_rng(), seeds.repeat_rng()
    params = controller_params(cfg.snake, cfg.controller, controller, dt, offsets)
    state = law.init_controller(params)
    # The robot is laid straight along its heading and the gait starts from there at t = 0 (the
    # servos' speed limit ramps it in). Laying it in the serpenoid's shape instead made the
    # flat-ground speed depend on the wave's phase at t = 0 (0.32 or 0.67 body lengths in 20 s
    # for the same gait), an artefact of the start, not of the controller.
    q0 = np.zeros(params.n_joints)

    scene = build_scene(cfg, seeds.world, cache_dir, video=video_dir is not None)
    client, snake = scene.client, scene.snake
    try:
        base_pose = draw_pose(cfg, pose_rng)
        pose = lay_snake(cfg, client, snake, jitter_pose(base_pose, cfg, repeat_rng), q0, pose_rng)
        sensor = TorqueSensor.create(cfg.snake.sensor, snake.n_joints, dt, repeat_rng)

        sent = q0.copy()
        for _ in range(int(round(cfg.trial.settle_s / dt))):
            sent = snake.command(q0, sent, dt)
            for _ in range(substeps):
                client.stepSimulation()

        steps = int(round(duration / dt))
        n, (slots_lat, slots_dor) = snake.n_joints, _plane_slots(params)
        ts = {
            "t": np.zeros(steps + 1),
            "centroid": np.zeros((steps + 1, 3)),
            "q": np.zeros((steps + 1, n)),
            "tau_ext": np.zeros((steps + 1, n)),
            "setpoint": np.zeros((steps + 1, n)),
            "max_link_speed": np.zeros(steps + 1),
        }
        for plane, slots in (("lateral", slots_lat), ("dorsal", slots_dor)):
            ts[f"{plane}_amp"] = np.zeros((steps + 1, slots))
            ts[f"{plane}_amp_rate"] = np.zeros((steps + 1, slots))
            ts[f"{plane}_absition"] = np.zeros((steps + 1, slots))
            ts[f"{plane}_mode"] = np.zeros((steps + 1, slots), dtype=np.int8)
            ts[f"{plane}_window_id"] = np.zeros((steps + 1, slots), dtype=np.int64)

        recorder = None
        if video_dir is not None:
            from harness.outputs.video import VideoRecorder

            centre = cfg.world.start_region.center_m
            recorder = VideoRecorder(client, cfg.video, video_dir, scene.renderer, controller, overview_target=(centre[0], centre[1], 0.0))

        status, reason = "ok", None
        start_centroid = None
        fast_steps = 0
        k = 0
        limit = cfg.trial.wall_time_limit_s
        for k in range(steps + 1):
            t = k * dt
            q, qd, tau_motor = snake.joint_state()
            centres, speeds = snake.kinematics()
            centroid = centres.mean(axis=0)
            tau_ext = sensor.update(tau_motor)
            if start_centroid is None:
                start_centroid = centroid.copy()
            ts["t"][k] = t
            ts["centroid"][k] = centroid
            ts["q"][k] = q
            ts["tau_ext"][k] = tau_ext
            ts["setpoint"][k] = sent
            ts["max_link_speed"][k] = speeds.max()
            for plane in ("lateral", "dorsal"):
                ps = getattr(state, plane)
                ts[f"{plane}_amp"][k] = ps.amp
                ts[f"{plane}_amp_rate"][k] = ps.amp_rate
                ts[f"{plane}_absition"][k] = ps.absition
                ts[f"{plane}_mode"][k] = np.where(ps.window_id >= 0, ps.mode, -1)
                ts[f"{plane}_window_id"][k] = ps.window_id
            fast_steps = fast_steps + 1 if speeds.max() > cfg.trial.max_link_speed_m_s else 0
            problem = check_stability(q, qd, centres, speeds, cfg, fast_steps * dt)
            if problem is None and time.perf_counter() - wall0 > limit:
                problem = f"time limit: wall clock beyond trial.wall_time_limit_s = {limit} s"
            if problem is not None:
                status, reason = "failed", f"at t = {t:.2f} s: {problem}"
                break
            if recorder is not None and recorder.due(t):
                disp = float(np.linalg.norm(centroid[:2] - start_centroid[:2]))
                lat_modes = np.where(state.lateral.window_id >= 0, state.lateral.mode, -1)
                dor_modes = np.where(state.dorsal.window_id >= 0, state.dorsal.mode, -1)
                loose = cfg.world.type == "rock_pile" and not getattr(cfg.world, "freeze", True)
                recorder.capture(t, snake, centroid, disp, lat_modes, dor_modes, scene.world.obstacle_ids, loose)
            if k == steps:
                break
            state, theta = law.step(params, state, tau_ext)
            sent = snake.command(theta, sent, dt)
            for _ in range(substeps):
                client.stepSimulation()

        last = k + 1
        ts = {key: value[:last] for key, value in ts.items()}
        video = recorder.close() if recorder is not None else None
        wall = time.perf_counter() - wall0
        metrics = score(ts, cfg, params, wall)
        return TrialResult(status, reason, metrics, {**pose.as_record(), "base_heading": base_pose.heading}, ts, video, {"renderer": scene.renderer})
    finally:
        client.disconnect()


def score(ts: dict[str, np.ndarray], cfg: ExperimentConfig, params: law.ControllerParams, wall_s: float) -> dict:
    """Metrics of a (possibly shortened) trial from its time series."""
    t, centroid = ts["t"], ts["centroid"]
    elapsed = float(t[-1] - t[0]) if len(t) > 1 else 0.0
    body = cfg.snake.length_m
    displacement = float(np.linalg.norm(centroid[-1, :2] - centroid[0, :2]))
    per_second = max(1, int(round(cfg.trial.control_rate_hz)))
    path_points = centroid[::per_second, :2]
    if len(path_points) == 0 or not np.array_equal(path_points[-1], centroid[-1, :2]):
        path_points = np.vstack([path_points, centroid[-1:, :2]])
    path = float(np.sum(np.linalg.norm(np.diff(path_points, axis=0), axis=1)))
    metrics = {
        "sim_s": elapsed,
        "displacement_m": displacement,
        "displacement_bl": displacement / body,
        "velocity_bl_per_min": displacement / body / (elapsed / 60.0) if elapsed > 0 else 0.0,
        "path_length_m": path,
        "wall_s": wall_s,
        "real_time_factor": elapsed / wall_s if wall_s > 0 else math.nan,
    }
    for plane in ("lateral", "dorsal"):
        metrics.update(mode_statistics(ts[f"{plane}_mode"], ts[f"{plane}_window_id"], plane))
    return metrics


def mode_statistics(mode: np.ndarray, window_id: np.ndarray, plane: str) -> dict:
    """Fraction of window-time in each mode, and mode switches (same window, mode changed)."""
    alive = window_id >= 0
    total = int(alive.sum())
    out = {}
    for code, name in enumerate(law.MODE_NAMES):
        out[f"{plane}_frac_{name.lower()}"] = float(((mode == code) & alive).sum() / total) if total else 0.0
    same = (window_id[1:] == window_id[:-1]) & alive[1:] & alive[:-1]
    out[f"{plane}_switches"] = int(((mode[1:] != mode[:-1]) & same).sum())
    return out
