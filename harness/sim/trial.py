"""One trial: build the scene, settle the robot, run the controller, log, score.

The loop per control step (period dt = 1 / control_rate, `substeps` physics steps each):
read joints and links -> tau_ext (sensor) -> log -> stability check -> observer (video) ->
controller step -> command -> physics substeps. Logs are a preallocated `TrialSeries` at the
control rate.

Every `CONTACT_SAMPLE_EVERY` control steps the log also reads the robot's contacts from the last
physics step, with one `getContactPoints(bodyA=robot)`: the links touching the ground, the links
touching an obstacle, and the pairs of non-adjacent links touching each other (self-collision).
On the 250-rock test pile (DS and PDC, 10 s) a sample cost 13.5-15 us (median over the trial;
up to 44 us with 10 contact points), the query alone 10 us: sampled at 15 Hz (every 4th step at
60 Hz) contacts add about 3.5 us per control step (11 us in the worst state seen), logging the
motor torques 0.55 us more. A contact shorter than 1/15 s can be missed. The trial knows no files: whatever watches it (the video recorder) is handed in as
a `TrialObserver` by the caller, in the spirit of Gymnasium's `RecordVideo` wrapper.
"""

from __future__ import annotations

import logging
import math
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Optional, Protocol, Sequence

import numpy as np

from harness.config.schema import ExperimentConfig
from harness.control import compliance as law
from harness.control.build import controller_params
from harness.core.names import EMPTY_SLOT
from harness.core.seeds import TrialSeeds
from harness.robot.sensing import TorqueSensor
from harness.robot.snake import Snake
from harness.sim.metrics import motion_problem, read_contacts, score
from harness.sim.scene import Scene, build_scene, lay_snake, start_pose
from harness.sim.timeseries import TrialSeries
from harness.worlds.kind import kind_of

log = logging.getLogger(__name__)

CONTACT_SAMPLE_EVERY = 4
"""Contacts are read at every CONTACT_SAMPLE_EVERY-th control step (module docstring)."""


@dataclass
class StepView:
    """What an observer sees at one control step (before the controller's step)."""

    t: float
    """Simulated time [s]."""
    snake: Snake
    centroid: np.ndarray
    """(3,) geometric centre [m]."""
    displacement_m: float
    """Planar displacement of the centre since t = 0 [m]."""
    lateral_modes: np.ndarray
    """(slots,) mode code per lateral window slot (-1 empty)."""
    dorsal_modes: np.ndarray
    obstacle_ids: Sequence[int]
    moving_obstacles: bool
    """True when obstacles can move (their poses are worth recording)."""


class TrialObserver(Protocol):
    """Watches a trial (e.g. `harness.experiment.video.VideoObserver`). Must never raise."""

    video: Any
    """The video settings when the observer renders (the scene then prepares a renderer), else None."""

    def start(self, scene: Scene, controller: str) -> None: ...

    def due(self, t: float) -> bool: ...

    def capture(self, view: StepView) -> None: ...

    def close(self) -> Optional[dict]: ...


@dataclass
class TrialResult:
    status: str  # "ok" or "failed"
    reason: str | None
    metrics: dict
    pose: dict
    timeseries: TrialSeries
    video: dict | None = None
    info: dict = field(default_factory=dict)


def run_trial(
    cfg: ExperimentConfig,
    controller: str,
    pose_index: int,
    seeds: TrialSeeds,
    offsets: tuple[float, float],
    cache_dir: Path | None,
    observer: TrialObserver | None = None,
    duration_s: float | None = None,
    progress: Callable[[float, float], None] | None = None,
) -> TrialResult:
    """Run one trial; `observer` watches it (video). Raises only on setup errors.

    progress(t, duration) [s], when given, is called about once per simulated second."""
    wall0 = time.perf_counter()
    duration = cfg.trial.duration_s if duration_s is None else duration_s
    dt = 1.0 / cfg.trial.control_rate_hz
    params = controller_params(cfg.snake, cfg.controller, controller, dt, offsets)
    # The robot is laid straight along its heading and the gait starts from there at t = 0 (the
    # servos' speed limit ramps it in). Laying it in the serpenoid's shape instead made the
    # flat-ground speed depend on the wave's phase at t = 0 (0.32 or 0.67 body lengths in 20 s
    # for the same gait), an artefact of the start, not of the controller.
    q0 = np.zeros(params.n_joints)

    video = observer.video if observer is not None else None
    scene = build_scene(cfg, seeds.world, cache_dir, video=video)
    try:
        start = start_pose(cfg, seeds)
        pose = lay_snake(cfg, scene.client, scene.snake, start.jittered, q0, start.pose_rng)
        sensor = TorqueSensor.create(cfg.snake.sensor, scene.snake.n_joints, dt, start.repeat_rng)
        sent = _settle_robot(cfg, scene, q0, dt)
        if observer is not None:
            observer.start(scene, controller)
        status, reason, ts = _control_loop(cfg, scene, params, sensor, sent, duration, dt, wall0, observer, progress)
        video_summary = observer.close() if observer is not None else None
        metrics = score(ts, cfg, time.perf_counter() - wall0)
        pose_record = {**pose.as_record(), "base_heading": start.base.heading}
        return TrialResult(status, reason, metrics, pose_record, ts, video_summary, {"renderer": scene.renderer})
    finally:
        scene.client.disconnect()


def _settle_robot(cfg: ExperimentConfig, scene: Scene, q0: np.ndarray, dt: float) -> list[float]:
    """Hold the straight shape for trial.settle_s so the robot comes to rest; the last set-points."""
    sent = q0.tolist()
    for _ in range(int(round(cfg.trial.settle_s / dt))):
        sent = scene.snake.command(q0, sent, dt)
        for _ in range(cfg.trial.substeps):
            scene.client.stepSimulation()
    return sent


def _control_loop(
    cfg: ExperimentConfig,
    scene: Scene,
    params: law.ControllerParams,
    sensor: TorqueSensor,
    sent: list[float],
    duration: float,
    dt: float,
    wall0: float,
    observer: TrialObserver | None,
    progress: Callable[[float, float], None] | None,
) -> tuple[str, str | None, TrialSeries]:
    """(status, reason, time series up to the last logged step)."""
    client, snake = scene.client, scene.snake
    state = law.init_controller(params)
    steps = int(round(duration / dt))
    ts = TrialSeries.allocate(steps + 1, snake.n_joints, params.lateral.slots, params.dorsal.slots)
    moving = kind_of(cfg.world).moving_obstacles(cfg.world)
    substeps, speed_limit = range(cfg.trial.substeps), cfg.trial.max_link_speed_m_s
    limit = cfg.trial.wall_time_limit_s
    progress_every = max(1, int(round(1.0 / dt)))
    status, reason = "ok", None
    # bound once: a BulletClient attribute lookup builds a partial, a dataclass field is a lookup
    contact_points, step_simulation = client.getContactPoints, client.stepSimulation
    robot, ground = snake.body_id, scene.world.ground_id
    joint_lists, motion, command, update = snake.joint_lists, snake.motion, snake.command, sensor.update
    log_t, log_centroid, log_q, log_tau_ext = ts.t, ts.centroid, ts.q, ts.tau_ext
    log_tau_motor, log_setpoint, log_speed = ts.tau_motor, ts.setpoint, ts.max_link_speed
    lat, dor = ts.lateral, ts.dorsal
    clock = time.perf_counter
    start_centroid = None
    fast_steps = 0
    k = 0
    for k in range(steps + 1):
        t = k * dt
        q, qd, tau_motor = joint_lists()
        m = motion()
        tau_ext = update(tau_motor)
        centroid = m.centroid
        if start_centroid is None:
            start_centroid = centroid
        log_t[k] = t
        log_centroid[k] = centroid
        log_q[k] = q
        log_tau_ext[k] = tau_ext
        log_tau_motor[k] = tau_motor
        log_setpoint[k] = sent
        if k % CONTACT_SAMPLE_EVERY == 0:
            n_ground, n_obstacle, pairs = read_contacts(contact_points(bodyA=robot), robot, ground)
            ts.ground_contacts[k] = n_ground
            ts.obstacle_contacts[k] = n_obstacle
            for link, bits in pairs.items():
                ts.self_contacts[k, link] = bits
        top_speed = m.top_speed
        log_speed[k] = top_speed
        ps = state.lateral
        lat.amp[k], lat.amp_rate[k], lat.absition[k], lat.mode[k], lat.window_id[k] = (
            ps.amp, ps.amp_rate, ps.absition, ps.mode, ps.window_id
        )  # empty slots' modes are marked -1 after the loop
        ps = state.dorsal
        dor.amp[k], dor.amp_rate[k], dor.absition[k], dor.mode[k], dor.window_id[k] = (
            ps.amp, ps.amp_rate, ps.absition, ps.mode, ps.window_id
        )
        fast_steps = fast_steps + 1 if top_speed > speed_limit else 0
        problem = motion_problem(q, qd, m, cfg, fast_steps * dt)
        if problem is None and clock() - wall0 > limit:
            problem = f"time limit: wall clock beyond trial.wall_time_limit_s = {limit} s"
        if problem is not None:
            status, reason = "failed", f"at t = {t:.2f} s: {problem}"
            break
        if observer is not None and observer.due(t):
            displacement = math.hypot(centroid[0] - start_centroid[0], centroid[1] - start_centroid[1])
            observer.capture(
                StepView(
                    t, snake, np.array(centroid), displacement, _slot_modes(state.lateral), _slot_modes(state.dorsal),
                    scene.world.obstacle_ids, moving,
                )
            )  # fmt: skip
        if progress is not None and k % progress_every == 0:
            progress(t, duration)
        if k == steps:
            break
        state, theta = law.step(params, state, tau_ext)
        sent = command(theta, sent, dt)
        for _ in substeps:
            step_simulation()
    ts = ts.truncated(k + 1)
    for series in (ts.lateral, ts.dorsal):
        series.mode[series.window_id < 0] = EMPTY_SLOT
    return status, reason, ts


def _slot_modes(plane: law.PlaneState) -> np.ndarray:
    """Mode code per window slot, EMPTY_SLOT where no window is."""
    return np.where(plane.window_id >= 0, plane.mode, EMPTY_SLOT).astype(np.int8)

