"""One trial: build the scene, settle the robot, run the controller, log, score.

The loop per control step (period dt = 1 / control_rate, `substeps` physics steps each):
read the joints and the base -> the compiled step (`harness.sim.kernel`: the links' motion by
the chain's kinematics, tau_ext from the sensor, the log row, the controller's step, the
slew-limited command) -> stability check -> observer (video) -> command -> physics substeps.
The controller's step runs before the check (it only computes; a failed step's command is
never sent) and the observer sees the state before it. Logs are preallocated rows at the
control rate, turned into a `TrialSeries` at the end.

Every `CONTACT_SAMPLE_EVERY` control steps the log also reads the robot's contacts from the last
physics step, with one `getContactPoints()` (unfiltered: only that order gives the friction
forces their sign, `metrics.contact_forces`), keeping the robot's points: the links touching the
ground, the links touching an obstacle, the pairs of non-adjacent links touching each other
(self-collision); and the contact forces of the ground and of the obstacles on the robot,
averaged over the physics steps of the control step before the sample (`stepped_forces`).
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
from harness.control.build import controller_params
from harness.control.law import Law
from harness.control.params import ControllerParams
from harness.control.plugins import Sensed, build_plugin, robot_of
from harness.core.names import CONTROLLERS, EMPTY_SLOT
from harness.core.seeds import TrialSeeds
from harness.robot.sensing import TorqueSensor
from harness.robot.snake import slew_limit
from harness.sim import kernel
from harness.sim.engine import Engine
from harness.sim.metrics import score, stability_problem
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
    snake: Any
    """The robot (`Scene.snake`)."""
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
    """{"renderer", "recipe_sha256", "urdf_sha256"}: what the trial ran on; with engine mujoco
    also "engine" and "mjcf_sha256" (the whole model's MJCF text), and no URDF."""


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
    plugin = None
    if controller not in CONTROLLERS:  # a plug-in: the NC law's state layout, never stepped
        plugin = build_plugin(controller, cfg, robot_of(cfg.snake, dt))
    params = controller_params(cfg.snake, cfg.controller, "NC" if plugin is not None else controller, dt, offsets)
    # The robot is laid straight along its heading and the gait starts from there at t = 0 (the
    # servos' speed limit ramps it in). Laying it in the serpenoid's shape instead made the
    # flat-ground speed depend on the wave's phase at t = 0 (0.32 or 0.67 body lengths in 20 s
    # for the same gait), an artefact of the start, not of the controller.
    q0 = np.zeros(params.n_joints)

    video = observer.video if observer is not None else None
    scene = build_scene(cfg, seeds.world, cache_dir, video=video)
    try:
        start = start_pose(cfg, seeds)
        pose = lay_snake(cfg, scene.engine, start.jittered, q0, start.pose_rng)
        sensor = TorqueSensor.create(cfg.snake.sensor, scene.engine.n_joints, dt, start.repeat_rng)
        sent = settle_robot(cfg, scene, q0, dt)
        if observer is not None:
            observer.start(scene, controller)
        status, reason, ts = _control_loop(cfg, scene, params, sensor, sent, duration, dt, wall0, observer, progress, plugin)
        video_summary = observer.close() if observer is not None else None
        metrics = score(ts, cfg, time.perf_counter() - wall0)
        pose_record = {**pose.as_record(), "base_heading": start.base.heading}
        info = {
            "renderer": scene.renderer,
            "recipe_sha256": scene.world.info["recipe_sha256"],
            "urdf_sha256": scene.urdf_sha256,
        }
        if scene.engine.name != "pybullet":  # the model is the engine's own, not the URDF
            info.update(urdf_sha256=None, engine=scene.engine.name, mjcf_sha256=scene.urdf_sha256)
        return TrialResult(status, reason, metrics, pose_record, ts, video_summary, info)
    finally:
        scene.close()


def settle_robot(cfg: ExperimentConfig, scene: Scene, q0: np.ndarray, dt: float) -> list[float]:
    """Hold the straight shape for trial.settle_s so the robot comes to rest; the last set-points
    (slew-limited, `harness.robot.snake.slew_limit`)."""
    engine, snake = scene.engine, cfg.snake
    target = np.asarray(q0, dtype=float)
    sent = target.tolist()
    for _ in range(int(round(cfg.trial.settle_s / dt))):
        now, rates = np.empty_like(target), np.empty_like(target)
        slew_limit(target, np.asarray(sent, dtype=float), snake.speed_limit_rad_s * dt, snake.joint_limit_rad, dt, now, rates)
        sent = now.tolist()
        engine.send(sent, rates.tolist())
        for _ in range(cfg.trial.substeps):
            engine.step()
    return sent


def _control_loop(
    cfg: ExperimentConfig,
    scene: Scene,
    params: ControllerParams,
    sensor: TorqueSensor,
    sent: list[float],
    duration: float,
    dt: float,
    wall0: float,
    observer: TrialObserver | None,
    progress: Callable[[float, float], None] | None,
    plugin=None,
) -> tuple[str, str | None, TrialSeries]:
    """(status, reason, time series up to the last logged step). `plugin`: a plug-in controller
    (`harness.control.plugins`) stepped instead of the compiled law (`plugin_step`)."""
    engine = scene.engine
    n = engine.n_joints
    law = Law.of(params)
    steps = int(round(duration / dt))
    records = kernel.records(cfg.snake, dt, sensor, law.record, law.init().planes, np.array(sent, dtype=float), steps + 1)
    if plugin is not None:  # no law state: every window slot empty
        kernel.empty_law(records.law_state)
    law_log = records.law_log
    ts = TrialSeries.allocate(steps + 1, n, params.lateral.slots, params.dorsal.slots)
    moving = kind_of(cfg.world).moving_obstacles(cfg.world)
    substeps, speed_limit = range(cfg.trial.substeps), cfg.trial.max_link_speed_m_s
    limit = cfg.trial.wall_time_limit_s
    progress_every = max(1, int(round(1.0 / dt)))
    status, reason = "ok", None
    no_noise = np.zeros(n)
    sent_now, rates = records.command[0]["sent"], records.command[0]["rates"]  # views into the command record
    read, send, step_physics, next_noise, engine_failure = engine.read, engine.send, engine.step, sensor.next_noise, engine.failure
    compiled_step = kernel.step if plugin is None else plugin_step(plugin, n)
    clock = time.perf_counter
    law_t = 0.0
    start_centroid = None
    forces = ((0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
    fast_steps = 0
    k = 0
    for k in range(steps + 1):
        t = k * dt
        reading = read()
        noise = next_noise()
        cx, cy, cz, top_speed, farthest, lowest, q_max, qd_max, total = compiled_step(
            k, t, law_t, reading, no_noise if noise is None else noise, *records
        )
        law_t += dt
        if start_centroid is None:
            start_centroid = (cx, cy)
        if k % CONTACT_SAMPLE_EVERY == 0:
            n_ground, n_obstacle, pairs = engine.contacts()
            ts.ground_contacts[k] = n_ground
            ts.obstacle_contacts[k] = n_obstacle
            for link, bits in pairs.items():
                ts.self_contacts[k, link] = bits
            ts.ground_force[k], ts.obstacle_force[k] = engine.forces() if k == 0 else forces
        fast_steps = fast_steps + 1 if top_speed > speed_limit else 0
        problem = stability_problem(q_max, qd_max, total, top_speed, farthest, lowest, cfg, fast_steps * dt) or engine_failure()
        if problem is None and clock() - wall0 > limit:
            problem = f"time limit: wall clock beyond trial.wall_time_limit_s = {limit} s"
        if problem is not None:
            status, reason = "failed", f"at t = {t:.2f} s: {problem}"
            break
        if observer is not None and observer.due(t):
            displacement = math.hypot(cx - start_centroid[0], cy - start_centroid[1])
            before = law_log[k]  # the law's state before this step
            observer.capture(
                StepView(
                    t, scene.snake, np.array((cx, cy, cz)), displacement, _slot_modes(before[0], law.slots[0]),
                    _slot_modes(before[1], law.slots[1]), scene.world.obstacle_ids, moving,
                )
            )  # fmt: skip
        if progress is not None and k % progress_every == 0:
            progress(t, duration)
        if k == steps:
            break
        send(sent_now.tolist(), rates.tolist())
        if (k + 1) % CONTACT_SAMPLE_EVERY == 0:
            forces = stepped_forces(engine, len(substeps))
        else:
            for _ in substeps:
                step_physics()
    ts = _fill(ts, records.log, law_log, law.slots).truncated(k + 1)
    for series in (ts.lateral, ts.dorsal):
        series.mode[series.window_id < 0] = EMPTY_SLOT
    return status, reason, ts


def plugin_step(plugin, n: int) -> Callable:
    """`kernel.step`'s signature for a plug-in controller: the kernel's sensing and log row
    (`kernel.sense`), the plug-in's `step(Sensed)`, then the same slew limit into the command.
    Set-points that are not N finite numbers fail the trial with the plug-in named."""
    name = type(plugin).__qualname__

    def step(k, t, law_t, reading, noise, robot, sensor, law_params, law_state, command, log, law_log):
        out = kernel.sense(k, t, reading, noise, robot, sensor, law_state, command, log, law_log)
        theta = np.asarray(plugin.step(Sensed(reading[kernel.BASE : kernel.BASE + n].copy(), sensor[0]["estimate"].copy(), t)), dtype=float)
        if theta.shape != (n,) or not np.all(np.isfinite(theta)):
            raise ValueError(f"controller {name}: step returned {theta.shape} set-points{'' if theta.shape != (n,) else ' with NaN or inf'}, need {n} finite numbers")
        rb, cmd = robot[0], command[0]
        slew_limit(theta, cmd["sent"].copy(), rb["slew_step"], rb["joint_limit"], rb["dt"], cmd["sent"], cmd["rates"])
        return out

    return step


def stepped_forces(engine: Engine, substeps: int) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
    """Step the physics `substeps` times; the contact forces of the ground and of the obstacles
    on the robot averaged over those steps [N] (`Engine.forces` after each step).

    Set-points change once per control step, so contact forces swing within it: a board pushing
    the robot at a steady 0.05 m/s gave 11.2, 10.4, 9.2 and 8.1 N over the four physics steps of
    every control step (the ground's friction 9.7 N throughout); the last step alone would
    under-read that push by 17 %, the mean balances the friction to the last digit shown."""
    gx = gy = gz = ox = oy = oz = 0.0
    for _ in range(substeps):
        engine.step()
        (a, b, c), (d, e, f) = engine.forces()
        gx, gy, gz, ox, oy, oz = gx + a, gy + b, gz + c, ox + d, oy + e, oz + f
    return (gx / substeps, gy / substeps, gz / substeps), (ox / substeps, oy / substeps, oz / substeps)


def _fill(ts: TrialSeries, log: np.ndarray, law_log: np.ndarray, slots: tuple[int, int]) -> TrialSeries:
    """The time series from the kernel's logs (`harness.sim.kernel`): its rows and the law's state
    records (rows, 2)."""
    ts.t[:] = log["t"]
    ts.centroid[:] = log["centroid"]
    ts.max_link_speed[:] = log["top_speed"]
    ts.q[:] = log["q"]
    ts.tau_ext[:] = log["tau_ext"]
    ts.tau_motor[:] = log["tau_motor"]
    ts.setpoint[:] = log["setpoint"]
    for p, plane in enumerate((ts.lateral, ts.dorsal)):
        s, rows = slots[p], law_log[:, p]
        plane.amp[:] = rows["amp"][:, :s]
        plane.amp_rate[:] = rows["amp_rate"][:, :s]
        plane.absition[:] = rows["absition"][:, :s]
        plane.window_id[:] = rows["window_id"][:, :s]
        plane.mode[:] = rows["mode"][:, :s]
    return ts


def _slot_modes(plane: np.void, slots: int) -> np.ndarray:
    """Mode code per window slot of one plane's state record, EMPTY_SLOT where no window is."""
    return np.where(plane["window_id"][:slots] >= 0, plane["mode"][:slots], EMPTY_SLOT).astype(np.int8)
