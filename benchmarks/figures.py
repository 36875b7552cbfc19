"""The measurements behind `benchmarks/bench.py` (run that script; see README.md).

Figures, all on the default rock pile (configs/rock_pile.yaml):

1. trial loop overhead: `run_trial` (controller DS) against a raw PyBullet loop on the same
   world, snake, pose and number of physics steps (settle included on both sides), world
   building excluded from both (also shown included);
2. cost of one video frame: `VideoRecorder.capture` against one bare draw;
3. batch throughput: `harness run` with 1 worker against as many workers as cores, on trials
   as long as a study's (3) and on 5 s trials (3b, where the command's fixed costs show);
4. peak RSS per trial of a long-lived process against the runner's recycled workers;
5. real-time factor of a default trial with and without video.

Every timed figure is a median over several runs, run in rotating order so that load from
other processes spreads over all of them. Writes benchmarks/RESULTS.md and prints the table.
"""

from __future__ import annotations

import argparse
import contextlib
import cProfile
import dataclasses
import datetime as dt
import itertools
import json
import math
import multiprocessing as mp
import os
import platform
import pstats
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from importlib import metadata
from pathlib import Path
from typing import Any, Callable, Iterator, Sequence

import numpy as np
import psutil

from harness.experiment.batch import RECYCLE_EVERY, execute_trial
from harness.experiment.plan import plan_trials
from harness.core.seeds import TrialSeeds, trial_seeds, world_seed
from harness.config.load import dump_resolved, load_experiment
from harness.config.schema import ExperimentConfig
from harness.control.build import controller_params
from harness.experiment.render import FollowCamera, FrameRenderer, draw_overlay, frame_source
from harness.worlds.build import GROUND_VISUAL_MARGIN_M
from harness.experiment.video import VideoObserver, VideoRecorder
from harness.sim import trial as trial_module
from harness.sim.calibration import friction_offsets
from harness.core.bullet import pybullet
from harness.sim.scene import Scene, build_scene, draw_pose, jitter_pose, lay_snake
from harness.sim.trial import TrialResult
from harness.worlds import world_recipe

BENCH_DIR = Path(__file__).resolve().parent
REPO = BENCH_DIR.parent
CONFIG = REPO / "configs" / "rock_pile.yaml"
RESULTS = BENCH_DIR / "RESULTS.md"
CONTROLLER = "DS"
MIB = 1024.0 * 1024.0

TARGET_LOOP_RATIO = 1.10
TARGET_FRAME_RATIO = 1.10
TARGET_BATCH_SPEEDUP = 1.8
TARGET_MEMORY_RATIO = 1.10
TARGET_SETTLE_S = 120.0
TARGET_FRAME_MS = 25.0
TARGET_VIDEO_RTF = 0.40
BUSY_CORES = 0.25
FRAME_STEP_M = 0.01
"""How far the camera's target moves between two timed frames of figure 2 [m]: 10 cm/s at 10 fps,
about three times the fastest robot of the study (2.1 body lengths per minute). The OpenGL
renderer keeps its choice of triangles while the camera stays within a few cm, so a still camera
would time it without ever choosing again."""
CAPTURE_GAP_S = 0.025
"""Untimed pause after each timed draw and `VideoRecorder.capture` of figure 2 [s]: the physics a
trial runs between two frames at 10 fps (0.1 s simulated at about 4x real time, figure 1), during
which the encoder thread encodes the frame before. Back to back, the timed loop would wait on the
encoder instead (a VP8 frame of a moving camera costs about as much as its render). The bare draw
pauses alike, so that both sides start each frame from the same state (rasterizer threads
asleep, caches cold); `bare, back to back` shows the draw without the pauses."""
BACK_TO_BACK = "bare, back to back"
"""Figure 2's bare draw without pauses: the renderer's frame time as frame benchmarks take it,
the target's figure (the trial's rhythm is `bare`)."""
PACED = ("bare", "capture")
"""The calls of figure 2 timed with CAPTURE_GAP_S after each (and every `capture <format>`)."""
"""Other processes using more than this many cores make the figures unreliable (noted in the report)."""


@dataclass(frozen=True)
class Plan:
    """Sizes of one benchmark run."""

    name: str
    runs: int  # repeats of every single-process timing (medians over these)
    loop_s: float  # simulated seconds of figure 1 and of the profile
    frames: int  # frames per timing round of figure 2
    batch_overrides: tuple[str, ...]  # figure 3: trials like a study's (the target)
    batch_runs: int
    short_batch_overrides: tuple[str, ...]  # figure 3b: short trials, where the fixed costs show
    short_batch_runs: int
    side_by_side_runs: int  # figure 3c: rounds of one loop alone against one per core at once
    memory_overrides: tuple[str, ...]  # must plan >= 40 trials
    rtf_s: float | None  # simulated seconds of figure 5; None = the config's duration
    rtf_runs: int


FULL = Plan(
    name="full",
    runs=7,
    loop_s=20.0,
    frames=60,
    batch_overrides=("trial.duration_s=60", "trial.poses=2", "trial.repeats=1", "controllers=[NC, DS]"),
    batch_runs=5,  # pairs of 1- and 2-worker batches: on a shared host one batch of 60 s trials varies by 10-25 %
    short_batch_overrides=("trial.duration_s=5", "trial.poses=2", "trial.repeats=2", "controllers=[NC, DS]"),
    short_batch_runs=3,
    side_by_side_runs=5,
    memory_overrides=("trial.duration_s=2", "trial.poses=5", "trial.repeats=2"),
    rtf_s=None,
    rtf_runs=3,
)
QUICK = Plan(
    name="quick",
    runs=3,
    loop_s=10.0,
    frames=30,
    batch_overrides=("trial.duration_s=30", "trial.poses=2", "trial.repeats=1", "controllers=[NC, DS]"),
    batch_runs=1,
    short_batch_overrides=("trial.duration_s=5", "trial.poses=2", "trial.repeats=2", "controllers=[NC, DS]"),
    short_batch_runs=2,
    side_by_side_runs=2,
    memory_overrides=("trial.duration_s=1", "trial.poses=5", "trial.repeats=2"),
    rtf_s=30.0,
    rtf_runs=2,
)


# ------------------------------------------------------------------------------- helpers ---
@dataclass
class Context:
    """The scene every figure shares: config, caches, offsets, and the trial's identity."""

    cfg: ExperimentConfig
    cache_dir: Path
    work_dir: Path
    offsets: dict
    cores: int
    pose: int = 0
    repeat: int = 0
    world_build: dict = field(default_factory=dict)
    overrides: tuple[str, ...] = ()
    """The first world build of the run: cache state, wall time [s], load average at its start."""

    def seeds(self) -> TrialSeeds:
        return trial_seeds(self.cfg.seed, self.cfg.world.seed, self.pose, self.repeat)

    def offset_pair(self) -> tuple[float, float]:
        return float(self.offsets["lateral"]), float(self.offsets["dorsal"])

    def scratch(self) -> Path:
        return Path(tempfile.mkdtemp(dir=self.work_dir))


def rotated(items: Sequence[Any], k: int) -> list[Any]:
    """items rotated left by k (the order of variants changes from run to run)."""
    k %= len(items)
    return list(items[k:]) + list(items[:k])


def median(values: Sequence[float]) -> float:
    return float(statistics.median(values))


def spread(values: Sequence[float]) -> str:
    return f"{min(values):.3g}-{max(values):.3g}"


def say(text: str) -> None:
    print(text, flush=True)


def load_average() -> float:
    return os.getloadavg()[0]


def steal_seconds() -> float:
    """CPU time the hypervisor gave to other guests, summed over this machine's CPUs [s]."""
    return float(getattr(psutil.cpu_times(), "steal", 0.0))


def other_cpu(seconds: float = 1.0) -> float:
    """CPU used by other processes over `seconds` while this one sleeps [cores]."""
    return psutil.cpu_percent(interval=seconds) / 100.0 * (os.cpu_count() or 1)


def settle_steps(cfg: ExperimentConfig) -> int:
    """Control steps of the settle phase, exactly as `run_trial` counts them."""
    return int(round(cfg.trial.settle_s * cfg.trial.control_rate_hz))


# ----------------------------------------------------------------------- figure 1: loop ---
@dataclass(frozen=True)
class TrialTiming:
    total_s: float
    build_s: float
    cpu_total_s: float = math.nan  # the same, in this process's CPU time (`time.process_time`)
    cpu_build_s: float = math.nan

    @property
    def loop_s(self) -> float:
        return self.total_s - self.build_s

    @property
    def loop_cpu_s(self) -> float:
        return self.cpu_total_s - self.cpu_build_s


@dataclass(frozen=True)
class Commands:
    """Per control step: slew-limited target positions and feed-forward velocities."""

    positions: list[list[float]]
    velocities: list[list[float]]


@contextlib.contextmanager
def timed_scene_builds() -> Iterator[list[tuple[float, float]]]:
    """Times every `build_scene` that `run_trial` makes (wall, CPU) [s] (the harness is not modified)."""
    original = trial_module.build_scene
    durations: list[tuple[float, float]] = []

    def timed(*args: Any, **kwargs: Any) -> Scene:
        start, cpu = time.perf_counter(), time.process_time()
        scene = original(*args, **kwargs)
        durations.append((time.perf_counter() - start, time.process_time() - cpu))
        return scene

    trial_module.build_scene = timed
    try:
        yield durations
    finally:
        trial_module.build_scene = original


def harness_trial(ctx: Context, duration_s: float, video_dir: Path | None = None) -> tuple[TrialTiming, TrialResult]:
    seeds = ctx.seeds()
    with timed_scene_builds() as builds:
        start, cpu = time.perf_counter(), time.process_time()
        observer = None
        if video_dir is not None:
            centre = ctx.cfg.world.start_region.center_m
            observer = VideoObserver(ctx.cfg.video, video_dir, overview_target=(centre[0], centre[1], 0.0))
        result = trial_module.run_trial(
            ctx.cfg, CONTROLLER, ctx.pose, seeds, ctx.offset_pair(), ctx.cache_dir, observer=observer, duration_s=duration_s
        )
        total, cpu_total = time.perf_counter() - start, time.process_time() - cpu
    if result.status != "ok":
        say(f"  warning: harness trial {result.status}: {result.reason}")
    return TrialTiming(total, builds[0][0], cpu_total, builds[0][1]), result


def slew_limited(targets: np.ndarray, max_step: float, limit: float, dt_s: float) -> Commands:
    """What `Snake.command` would send for these targets, from rest at zero."""
    sent = np.zeros_like(targets)
    previous = np.zeros(targets.shape[1])
    for k, target in enumerate(targets):
        sent[k] = np.clip(previous + np.clip(target - previous, -max_step, max_step), -limit, limit)
        previous = sent[k]
    velocities = np.diff(sent, axis=0, prepend=np.zeros((1, targets.shape[1]))) / dt_s
    return Commands(sent.tolist(), velocities.tolist())


def serpenoid_commands(ctx: Context, control_steps: int) -> Commands:
    """Zero during the settle, then the open-loop serpenoid at A0 of each plane (no compliance)."""
    cfg = ctx.cfg
    dt_s = 1.0 / cfg.trial.control_rate_hz
    params = controller_params(cfg.snake, cfg.controller, CONTROLLER, dt_s, ctx.offset_pair())
    settle = settle_steps(cfg)
    theta = np.zeros((settle + control_steps, params.n_joints))
    t = (np.arange(control_steps) + 1) * dt_s  # set-points for t + dt, as the harness sends them
    for plane, joints in ((params.lateral, params.lateral_joints), (params.dorsal, params.dorsal_joints)):
        if plane.enabled:
            wave = plane.offset + plane.a0 * np.sin(plane.eta * plane.s[None, :] - plane.omega * t[:, None] + plane.phase)
            theta[settle:, joints] = np.clip(wave, -plane.joint_limit, plane.joint_limit)
    return slew_limited(theta, cfg.snake.speed_limit_rad_s * dt_s, cfg.snake.joint_limit_rad, dt_s)


def replay_commands(ctx: Context, setpoints: np.ndarray) -> Commands:
    """The exact commands a harness trial sent (its logged set-points), settle included."""
    dt_s = 1.0 / ctx.cfg.trial.control_rate_hz
    rest = np.zeros((settle_steps(ctx.cfg), setpoints.shape[1]))
    sent = np.vstack([rest, setpoints[1:]])
    previous = np.vstack([rest, setpoints[:-1]])
    return Commands(sent.tolist(), ((sent - previous) / dt_s).tolist())


def step_raw(client: Any, snake: Any, cfg: ExperimentConfig, commands: Commands) -> None:
    """The baseline: one joint-state read (what any controller needs) and one batched motor command
    per control step, then the physics substeps."""
    body, joints = snake.body_id, snake.joint_indices
    n = len(joints)
    forces = [cfg.snake.torque_limit_nm] * n
    kp = [cfg.snake.actuator.position_gain] * n
    kd = [cfg.snake.actuator.velocity_gain] * n
    read, send, step = client.getJointStates, client.setJointMotorControlArray, client.stepSimulation
    substeps = range(cfg.trial.substeps)
    for positions, velocities in zip(commands.positions, commands.velocities):
        read(body, joints)
        send(
            body, joints, pybullet.POSITION_CONTROL, targetPositions=positions, targetVelocities=velocities,
            forces=forces, positionGains=kp, velocityGains=kd,
        )
        for _ in substeps:
            step()


def lay_like_harness(ctx: Context, scene: Scene) -> None:
    """The pose `run_trial` lays the snake in (same generators, same order)."""
    seeds = ctx.seeds()
    pose_rng, repeat_rng = seeds.pose_rng(), seeds.repeat_rng()
    pose = jitter_pose(draw_pose(ctx.cfg, pose_rng), ctx.cfg, repeat_rng)
    lay_snake(ctx.cfg, scene.engine, pose, np.zeros(scene.snake.n_joints), pose_rng)


def raw_trial(ctx: Context, commands: Commands) -> tuple[TrialTiming, np.ndarray]:
    """Build, lay, step with `commands`, disconnect; returns the timing and the final centroid."""
    start, cpu = time.perf_counter(), time.process_time()
    scene = build_scene(ctx.cfg, ctx.seeds().world, ctx.cache_dir)
    built, cpu_built = time.perf_counter(), time.process_time()
    try:
        lay_like_harness(ctx, scene)
        step_raw(scene.client, scene.snake, ctx.cfg, commands)
        q, qd, _ = scene.snake.joint_lists()
        centroid = np.array(scene.snake.motion(q, qd).centroid)  # as the trial logs it (the chain's kinematics)
    finally:
        scene.client.disconnect()
    return TrialTiming(time.perf_counter() - start, built - start, time.process_time() - cpu, cpu_built - cpu), centroid


@dataclass
class LoopFigure:
    harness: list[TrialTiming] = field(default_factory=list)
    serpenoid: list[TrialTiming] = field(default_factory=list)
    replay: list[TrialTiming] = field(default_factory=list)
    physics_steps: int = 0
    control_steps: int = 0
    replay_identical: bool = False
    replay_deviation_m: float = 0.0

    def ratio(self, baseline: list[TrialTiming], include_build: bool = False, cpu: bool = False) -> float:
        """Median over runs of harness / baseline within the same run (both ran minutes apart at
        most, so a slow spell of the machine affects both sides of a pair); `cpu`: of the loops'
        CPU time in this process instead of wall time."""
        if cpu:
            pick = lambda t: t.loop_cpu_s  # noqa: E731
        else:
            pick = (lambda t: t.total_s) if include_build else (lambda t: t.loop_s)
        return median([pick(h) / pick(b) for h, b in zip(self.harness, baseline)])

    def overhead_us_per_control_step(self) -> float:
        extra = median([h.loop_s - r.loop_s for h, r in zip(self.harness, self.replay)])
        return 1e6 * extra / self.control_steps


def figure_loop(ctx: Context, plan: Plan) -> LoopFigure:
    say(f"[1] trial loop: run_trial vs raw loop, {plan.loop_s:g} s simulated, {plan.runs} runs (load {load_average():.2f})")
    fig = LoopFigure()
    # a short trial first loads the compiled law and kinematics (numba's code cache, once per
    # process, about 1.5 s: start-up, which figure 3 counts, not loop)
    harness_trial(ctx, 0.1)
    timing, result = harness_trial(ctx, plan.loop_s)
    fig.harness.append(timing)
    setpoints = result.timeseries.setpoint
    fig.control_steps = len(setpoints) - 1
    settle = settle_steps(ctx.cfg)
    fig.physics_steps = (settle + fig.control_steps) * ctx.cfg.trial.substeps
    replay = replay_commands(ctx, setpoints)
    serpenoid = serpenoid_commands(ctx, fig.control_steps)
    timing, centroid = raw_trial(ctx, replay)
    fig.replay.append(timing)
    deviation = float(np.max(np.abs(centroid - result.timeseries.centroid[-1])))
    fig.replay_identical, fig.replay_deviation_m = deviation == 0.0, deviation
    fig.serpenoid.append(raw_trial(ctx, serpenoid)[0])
    variants: list[Callable[[], None]] = [
        lambda: fig.harness.append(harness_trial(ctx, plan.loop_s)[0]),
        lambda: fig.serpenoid.append(raw_trial(ctx, serpenoid)[0]),
        lambda: fig.replay.append(raw_trial(ctx, replay)[0]),
    ]
    for run in range(1, plan.runs):
        for measure in rotated(variants, run):
            measure()
    say(
        f"    harness loop {median([t.loop_s for t in fig.harness]):.3f} s, raw serpenoid "
        f"{median([t.loop_s for t in fig.serpenoid]):.3f} s, raw replay {median([t.loop_s for t in fig.replay]):.3f} s, "
        f"ratio {fig.ratio(fig.serpenoid):.3f} / {fig.ratio(fig.replay):.3f}"
    )
    return fig


# --------------------------------------------------------------------- profile of figure 1 ---
def _named_forwarder(name: str, target: Callable[..., Any]) -> Callable[..., Any]:
    """A Python function named `pybullet.<name>` that calls target: cProfile cannot see builtins
    called through BulletClient's functools.partial, so they would vanish into their caller."""

    def forward(*args: Any, **kwargs: Any) -> Any:
        return target(*args, **kwargs)

    forward.__code__ = forward.__code__.replace(co_name=f"pybullet.{name}")
    return forward


class NamedCallClient:
    """Forwards to a BulletClient through one named function per PyBullet call (profiling only)."""

    def __init__(self, client: Any) -> None:
        self._client = client
        self._calls: dict[str, Any] = {}

    def __getattr__(self, name: str) -> Any:
        if name not in self._calls:
            attribute = getattr(self._client, name)
            self._calls[name] = _named_forwarder(name, attribute) if callable(attribute) else attribute
        return self._calls[name]


@dataclass
class ProfileFigure:
    total_s: float
    top: list[tuple[str, int, float, float]]  # function, calls, tottime [s], cumtime [s]
    groups: dict[str, float]  # share of the profiled time by kind of work [s]


def _label(key: tuple[str, int, str]) -> str:
    filename, line, name = key
    if name.startswith("pybullet."):
        return name
    path = Path(filename)
    for root in (REPO, Path(np.__file__).parent.parent):
        with contextlib.suppress(ValueError):
            return f"{path.relative_to(root)}:{line}({name})"
    return f"{path.name}:{line}({name})" if filename != "~" else name


def _cumtime(stats: dict, file_suffix: str, name: str) -> float:
    return sum(v[3] for k, v in stats.items() if k[0].endswith(file_suffix) and k[2] == name)


def figure_profile(ctx: Context, plan: Plan) -> ProfileFigure:
    """cProfile of one harness trial loop (the scene is built before profiling starts)."""
    say(f"[1p] cProfile of the harness trial loop ({plan.loop_s:g} s simulated)")
    scene = build_scene(ctx.cfg, ctx.seeds().world, ctx.cache_dir)
    client = NamedCallClient(scene.client)
    scene.client, scene.snake.client = client, client
    original = trial_module.build_scene
    trial_module.build_scene = lambda *args, **kwargs: scene
    profiler = cProfile.Profile()
    try:
        profiler.enable()
        trial_module.run_trial(ctx.cfg, CONTROLLER, ctx.pose, ctx.seeds(), ctx.offset_pair(), ctx.cache_dir, duration_s=plan.loop_s)
    finally:
        profiler.disable()
        trial_module.build_scene = original
    stats = pstats.Stats(profiler).stats  # type: ignore[attr-defined]
    total = _cumtime(stats, "sim/trial.py", "run_trial")
    ranked = sorted(stats.items(), key=lambda kv: kv[1][2], reverse=True)[:10]
    top = [(_label(k), int(v[1]), float(v[2]), float(v[3])) for k, v in ranked]
    physics = sum(v[2] for k, v in stats.items() if k[2] == "pybullet.stepSimulation")
    groups = {
        "physics (stepSimulation)": physics,
        "robot reads (getJointStates, base pose and velocity)": sum(
            v[2] for k, v in stats.items()
            if k[2] in ("pybullet.getJointStates", "pybullet.getBasePositionAndOrientation", "pybullet.getBaseVelocity")
        ),
        "motor command (Snake.send)": _cumtime(stats, "robot/snake.py", "send"),
        "stability check (stability_problem)": _cumtime(stats, "sim/metrics.py", "stability_problem"),
        # cProfile sees no frame inside a numba call: the compiled step counts as its caller's own time
        "loop body (the compiled step: kinematics, sensor, log row, law, slew; bookkeeping)": sum(
            v[2] for k, v in stats.items() if k[0].endswith("sim/trial.py") and k[2] in ("run_trial", "_control_loop")
        ),
    }
    groups["rest (laying the snake, scoring, disconnect)"] = total - sum(groups.values())
    return ProfileFigure(total, top, groups)


# ---------------------------------------------------------------------- figure 2: frames ---
@dataclass
class FrameFigure:
    wall_ms: dict[str, list[float]]
    cpu_ms: dict[str, list[float]]
    renderer: str
    width: int
    height: int
    rocks: int
    format: str
    """The config's video format, timed as `capture <format>` beside the mp4v `capture`."""

    @property
    def encoded(self) -> str:
        return f"capture {self.format}"

    def ms(self, name: str) -> float:
        return median(self.wall_ms[name])

    def ratio_of(self, name: str) -> float:
        """Median over rounds of `name` / bare within the same round."""
        return median([c / b for c, b in zip(self.wall_ms[name], self.wall_ms["bare"])])

    @property
    def ratio(self) -> float:
        """The recorder's own cost: capture with the cheapest encoder (mp4v) / bare."""
        return self.ratio_of("capture")


def time_paced(call: Callable[[], Any], n: int, gap_s: float) -> tuple[float, float]:
    """Mean wall and process CPU time (all threads) per call [ms], with gap_s [s] of untimed
    sleep after every call."""
    wall = cpu = 0.0
    for _ in range(n):
        wall0, cpu0 = time.perf_counter(), time.process_time()
        call()
        wall += time.perf_counter() - wall0
        cpu += time.process_time() - cpu0
        time.sleep(gap_s)
    return 1e3 * wall / n, 1e3 * cpu / n


def time_calls(call: Callable[[], Any], n: int) -> tuple[float, float]:
    """Mean wall and process CPU time (all threads) per call [ms]."""
    wall0, cpu0 = time.perf_counter(), time.process_time()
    for _ in range(n):
        call()
    return 1e3 * (time.perf_counter() - wall0) / n, 1e3 * (time.process_time() - cpu0) / n


def figure_frames(ctx: Context, plan: Plan) -> FrameFigure:
    cfg, video = ctx.cfg, ctx.cfg.video
    say(f"[2] video frame: OpenGL and TinyRenderer, VideoRecorder.capture at {video.width}x{video.height}, {plan.runs} x {plan.frames} frames (load {load_average():.2f})")
    scene = build_scene(cfg, ctx.seeds().world, ctx.cache_dir, video=video)
    client, snake = scene.client, scene.snake
    out_dir = ctx.scratch()
    try:
        lay_like_harness(ctx, scene)
        centroid = snake.centroid()
        centre = cfg.world.start_region.center_m
        overview = (centre[0], centre[1], 0.0)
        camera = FollowCamera(client, video.camera, video.width, video.height, overview)
        view, projection = camera.view(camera.follow(0.0, centroid)), camera.projection
        tiny = FrameRenderer(client, "tiny", video.width, video.height)
        source = frame_source(scene, video, cfg.world.extent_m + GROUND_VISUAL_MARGIN_M)
        lat = np.zeros(3, dtype=np.int8)
        dor = np.zeros(3, dtype=np.int8)
        recorder = VideoRecorder(
            client, video.model_copy(update={"format": "mp4"}), out_dir / "mp4v", scene.renderer, CONTROLLER,
            overview_target=overview, source=source,
        )
        vp8 = VideoRecorder(client, video, out_dir / video.format, scene.renderer, CONTROLLER, overview_target=overview, source=source)
        clock, walk = itertools.count(), itertools.count()
        captured = {id(recorder): 0, id(vp8): 0}

        def walked(k: int) -> np.ndarray:
            """The centroid k frames along a walk of FRAME_STEP_M per frame, back and forth over 2 m."""
            return centroid + [FRAME_STEP_M * abs(k % 400 - 200), 0.0, 0.0]

        def draw() -> None:
            source.render(camera.view(walked(next(walk))), projection)

        def capture(rec: VideoRecorder) -> None:
            captured[id(rec)] += 1
            rec.capture(next(clock) / video.fps, snake, walked(next(walk)), 0.45, lat, dor, scene.world.obstacle_ids, False)

        def drain(timeout_s: float = 10.0) -> None:
            """Wait until both encoder threads have written every frame captured so far."""
            deadline = time.perf_counter() + timeout_s
            while any(rec.frames < captured[id(rec)] for rec in (recorder, vp8)) and time.perf_counter() < deadline:
                time.sleep(0.005)

        calls: dict[str, Callable[[], Any]] = {
            "bare": draw,
            BACK_TO_BACK: draw,
            "tiny": lambda: tiny.render(view, projection),
            "overlay": lambda: draw_overlay(tiny.frame, 12.3, CONTROLLER, 0.45, lat, dor),
            "capture": lambda: capture(recorder),
            f"capture {video.format}": lambda: capture(vp8),
        }
        for call in calls.values():
            time_calls(call, 3)
        drain()
        wall: dict[str, list[float]] = {name: [] for name in calls}
        cpu: dict[str, list[float]] = {name: [] for name in calls}
        for run in range(plan.runs):
            for name in rotated(list(calls), run):
                if name in PACED or name.startswith("capture"):
                    w, c = time_paced(calls[name], plan.frames, CAPTURE_GAP_S)
                else:
                    w, c = time_calls(calls[name], plan.frames)
                wall[name].append(w)
                cpu[name].append(c)
                drain()  # no encoding left over to slow the next variant
        recorder.close()
        vp8.close()
    finally:
        client.disconnect()
        shutil.rmtree(out_dir, ignore_errors=True)
    fig = FrameFigure(wall, cpu, source.name, video.width, video.height, scene.world.recipe.n_rocks, video.format)
    say(
        f"    {fig.renderer} {fig.ms(BACK_TO_BACK):.2f} ms back to back, {fig.ms('bare'):.2f} ms paced, TinyRenderer {fig.ms('tiny'):.2f} ms, capture {fig.ms('capture'):.2f} ms "
        f"(mp4v), ratio {fig.ratio:.3f}; with {fig.format} {fig.ms(fig.encoded):.2f} ms, ratio {fig.ratio_of(fig.encoded):.3f}"
    )
    return fig


# ----------------------------------------------------------------------- figure 3: batch ---
@dataclass
class BatchRun:
    workers: int
    trials: int
    wall_s: float
    busy_s: float  # sum of the trials' own wall times
    failed: int

    @property
    def per_minute(self) -> float:
        return 60.0 * self.trials / self.wall_s


@dataclass
class BatchFigure:
    runs: list[BatchRun]
    overrides: tuple[str, ...]
    worker_import_s: float  # a fresh interpreter importing what a worker needs before its first trial
    trimesh_import_s: float  # of which trimesh (and the scipy it pulls in)
    duration_s: float  # simulated seconds per trial

    def describe(self) -> str:
        return f"{self.runs[0].trials} trials of {self.duration_s:g} s"

    def of(self, workers: int) -> list[BatchRun]:
        return [r for r in self.runs if r.workers == workers]

    def rate(self, workers: int) -> float:
        return median([r.per_minute for r in self.of(workers)])

    def speedup(self, workers: int) -> float:
        """Median over runs of the throughput ratio within the same run."""
        return median([m.per_minute / o.per_minute for m, o in zip(self.of(workers), self.of(1))])


WORKER_MODULES = ("harness.experiment.batch", "harness.sim.trial", "harness.worlds")


def import_seconds(modules: Sequence[str], runs: int = 3) -> float:
    """Median wall time of a fresh interpreter importing `modules`, less a bare interpreter's."""
    def once(names: Sequence[str]) -> float:
        code = "; ".join(f"import {name}" for name in names) or "pass"
        start = time.perf_counter()
        subprocess.run([sys.executable, "-c", code], check=True, capture_output=True)
        return time.perf_counter() - start

    bare = median([once(()) for _ in range(runs)])
    return median([once(modules) for _ in range(runs)]) - bare


def trial_walls(out_dir: Path) -> list[tuple[float, str]]:
    records = [json.loads(p.read_text()) for p in sorted((out_dir / "trials").glob("*/trial.json"))]
    return [(float(r["metrics"]["wall_s"]), str(r["status"])) for r in records]


def one_batch(ctx: Context, cfg: ExperimentConfig, workers: int) -> BatchRun:
    """One batch as a user runs it: `harness run` in a fresh interpreter, timed from its start to
    its exit. So the 1-worker batch pays the harness's imports and numba's set-up at its first
    trial, the 2-worker batch its imports and the start of its fork server, which imports the
    trial code and sets up numba once while the parent imports, then forks the workers."""
    out_dir = ctx.scratch()
    config = out_dir / "config.yaml"
    config.write_text(dump_resolved(cfg), encoding="utf-8")
    command = [
        sys.executable, "-m", "harness", "--cache-dir", str(ctx.cache_dir), "run", str(config), "--out", str(out_dir / "run"),
        "--workers", str(workers), "--no-video", "--no-trial-plots", "--no-report",
    ]  # fmt: skip
    try:
        start = time.perf_counter()
        subprocess.run(command, check=True, capture_output=True)
        wall = time.perf_counter() - start
        walls = trial_walls(out_dir / "run")
    finally:
        shutil.rmtree(out_dir, ignore_errors=True)
    return BatchRun(workers, len(walls), wall, sum(w for w, _ in walls), sum(1 for _, s in walls if s != "ok"))


def figure_batch(ctx: Context, plan: Plan) -> BatchFigure:
    """Figure 3: a batch of trials as long as a study's (the target)."""
    return batch_figure(ctx, "3", plan.batch_overrides, plan.batch_runs)


def figure_short_batch(ctx: Context, plan: Plan) -> BatchFigure:
    """Figure 3b: the same with 5 s trials, where the command's fixed costs weigh heavily."""
    return batch_figure(ctx, "3b", plan.short_batch_overrides, plan.short_batch_runs)


def batch_figure(ctx: Context, name: str, overrides: Sequence[str], batch_runs: int) -> BatchFigure:
    cfg = load_experiment(CONFIG, [*ctx.overrides, *overrides])
    trials = len(plan_trials(cfg, video=False))
    say(f"[{name}] batch throughput: {trials} trials ({', '.join(overrides)}), 1 vs {ctx.cores} workers, {batch_runs} runs (load {load_average():.2f})")
    friction_offsets(cfg, ctx.cache_dir)  # the calibration is cached: warm it outside the timing
    runs: list[BatchRun] = []
    for run in range(batch_runs):
        for workers in rotated([1, ctx.cores], run):
            runs.append(one_batch(ctx, cfg, workers))
    fig = BatchFigure(runs, tuple(overrides), import_seconds(WORKER_MODULES), import_seconds(("trimesh",)), cfg.trial.duration_s)
    say(f"    {fig.rate(1):.1f} trials/min with 1 worker, {fig.rate(ctx.cores):.1f} with {ctx.cores}, speed-up {fig.speedup(ctx.cores):.2f}")
    return fig


# ------------------------------------------------ figure 3c: the machine's ceiling on figure 3 ---
PYTHON_LOOP_ITERATIONS = 10_000_000
"""Iterations of the pure-Python loop of figure 3c (a few seconds; no memory beyond a few objects)."""


def python_loop() -> float:
    """Work that touches no memory to speak of: its own wall time [s]."""
    start = time.perf_counter()
    total = 0
    for i in range(PYTHON_LOOP_ITERATIONS):
        total += i * i
    return time.perf_counter() - start


def _report_seconds(work: Callable[[], float], queue: Any) -> None:
    queue.put(work())


def side_by_side(work: Callable[[], float], n: int) -> list[float]:
    """`work` (returning its own wall time [s]) in `n` forked processes started together."""
    mpctx = mp.get_context("fork")
    queue = mpctx.Queue()
    processes = [mpctx.Process(target=_report_seconds, args=(work, queue)) for _ in range(n)]
    for process in processes:
        process.start()
    seconds = [queue.get() for _ in processes]
    for process in processes:
        process.join()
    if any(process.exitcode != 0 for process in processes):
        raise RuntimeError(f"a side-by-side process failed (exit codes {[p.exitcode for p in processes]})")
    return seconds


@dataclass
class SideBySideFigure:
    """Figure 3c: the same work alone and once per core at the same time, each in its own process."""

    cores: int
    alone: dict[str, list[float]]  # kind -> wall [s] per round
    together: dict[str, list[list[float]]]  # kind -> per round, each process's wall [s]

    def slowdown(self, kind: str) -> float:
        """Median over rounds of (mean wall with `cores` at once) / (wall alone)."""
        return median([statistics.fmean(t) / a for t, a in zip(self.together[kind], self.alone[kind])])

    def ceiling(self) -> float:
        """The speed-up `cores` workers can reach when each trial's physics slows as the raw loop's does."""
        return self.cores / self.slowdown(PHYSICS)


TRIAL = "harness trial loop"
PHYSICS = "raw loop"
PYTHON = "pure Python"


def figure_side_by_side(ctx: Context, plan: Plan) -> SideBySideFigure:
    """Figure 3c: how much slower figure 1's harness trial loop and PyBullet's own stepping (its raw
    serpenoid loop), world build excluded, run when one runs per core, against a loop of pure
    Python that touches no memory."""
    say(f"[3c] side by side: figure 1's trial loop, its raw loop and a pure-Python loop, alone vs {ctx.cores} at once, {plan.side_by_side_runs} rounds (load {load_average():.2f})")
    control_steps = int(round(plan.loop_s * ctx.cfg.trial.control_rate_hz))
    serpenoid = serpenoid_commands(ctx, control_steps)
    works: dict[str, Callable[[], float]] = {
        TRIAL: lambda: harness_trial(ctx, plan.loop_s)[0].loop_s,
        PHYSICS: lambda: raw_trial(ctx, serpenoid)[0].loop_s,
        PYTHON: python_loop,
    }
    harness_trial(ctx, 0.1)  # loads numba's cached code and the world's files before anything forks
    raw_trial(ctx, serpenoid)
    fig = SideBySideFigure(ctx.cores, {k: [] for k in works}, {k: [] for k in works})
    for run in range(plan.side_by_side_runs):
        for kind, work in works.items():
            for n in rotated([1, ctx.cores], run):
                seconds = side_by_side(work, n)
                if n == 1:
                    fig.alone[kind].append(seconds[0])
                else:
                    fig.together[kind].append(seconds)
    say(
        f"    {TRIAL} {fig.slowdown(TRIAL):.2f}x slower with {ctx.cores} at once, {PHYSICS} {fig.slowdown(PHYSICS):.2f}x, "
        f"{PYTHON} {fig.slowdown(PYTHON):.2f}x; "
        f"ceiling on figure 3 {fig.ceiling():.2f}"
    )
    return fig


# ---------------------------------------------------------------------- figure 4: memory ---
_TASKS_RUN = itertools.count(1)


def _peak_rss_reset() -> bool:
    """Reset this process's peak RSS (Linux >= 4.0); False when the kernel does not allow it."""
    try:
        Path("/proc/self/clear_refs").write_text("5")
        return True
    except OSError:
        return False


def _peak_rss() -> int:
    """Peak RSS since the last reset [bytes] (VmHWM), or the current RSS if it is unavailable."""
    with contextlib.suppress(OSError):
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith("VmHWM:"):
                return int(line.split()[1]) * 1024
    return psutil.Process().memory_info().rss


def memory_task(job: tuple) -> dict:
    """Worker side of figure 4: one trial through `execute_trial`, with its peak RSS."""
    cfg_data, spec, out_dir, offsets, cache_dir, index = job
    cfg = ExperimentConfig.model_validate(cfg_data)
    resettable = _peak_rss_reset()
    before = psutil.Process().memory_info().rss
    record = execute_trial(cfg, spec, Path(out_dir) / "trials" / spec.trial_id, offsets, Path(cache_dir), plots=False)
    return {
        "index": index,
        "pid": os.getpid(),
        "task": next(_TASKS_RUN),
        "rss_before": before,
        "rss_after": psutil.Process().memory_info().rss,
        "peak": _peak_rss(),
        "peak_per_trial": resettable,
        "status": record["status"],
    }


def run_pool(jobs: list[tuple], processes: int, maxtasksperchild: int | None) -> list[dict]:
    ctx = mp.get_context("spawn")
    with ctx.Pool(processes=processes, maxtasksperchild=maxtasksperchild) as pool:
        records = list(pool.imap_unordered(memory_task, jobs, chunksize=1))
    return sorted(records, key=lambda r: r["index"])


@dataclass
class MemorySeries:
    label: str
    records: list[dict]
    wall_s: float

    def peak_mib(self, i: int) -> float:
        return self.records[i]["peak"] / MIB

    @property
    def ratio(self) -> float:
        return self.peak_mib(-1) / self.peak_mib(0)

    @property
    def max_mib(self) -> float:
        return max(r["peak"] for r in self.records) / MIB

    def worst_task(self) -> int:
        """Which trial of its worker (1 = the worker's first) had the largest peak."""
        return int(max(self.records, key=lambda r: r["peak"])["task"])

    @property
    def workers(self) -> int:
        return len({r["pid"] for r in self.records})

    def growth_mib_per_trial(self) -> float:
        """Slope of peak RSS over the n-th trial a process runs (least squares) [MiB/trial]."""
        tasks = np.array([r["task"] for r in self.records], dtype=float)
        peaks = np.array([r["peak"] / MIB for r in self.records])
        return float(np.polyfit(tasks, peaks, 1)[0])


def peak_list(series: MemorySeries) -> str:
    return " ".join(f"{r['peak'] / MIB:.0f}" for r in series.records)


@dataclass
class MemoryFigure:
    long_lived: MemorySeries
    recycled: MemorySeries
    trials: int
    overrides: tuple[str, ...]
    per_trial_peak: bool


def figure_memory(ctx: Context, plan: Plan) -> MemoryFigure:
    cfg = load_experiment(CONFIG, [*ctx.overrides, *plan.memory_overrides])
    specs = plan_trials(cfg, video=False)
    say(f"[4] worker memory: {len(specs)} trials ({', '.join(plan.memory_overrides)}), one long-lived process vs recycled every {RECYCLE_EVERY} (load {load_average():.2f})")
    series = []
    for label, processes, recycle in (("long-lived (1 process)", 1, None), (f"recycled ({ctx.cores} workers, maxtasksperchild={RECYCLE_EVERY})", ctx.cores, RECYCLE_EVERY)):
        out_dir = ctx.scratch()
        jobs = [(cfg.model_dump(mode="json"), spec, str(out_dir), ctx.offsets, str(ctx.cache_dir), i) for i, spec in enumerate(specs)]
        start = time.perf_counter()
        records = run_pool(jobs, processes, recycle)
        series.append(MemorySeries(label, records, time.perf_counter() - start))
        shutil.rmtree(out_dir, ignore_errors=True)
    fig = MemoryFigure(series[0], series[1], len(specs), plan.memory_overrides, all(r["peak_per_trial"] for s in series for r in s.records))
    for s in series:
        say(f"    {s.label}: first {s.peak_mib(0):.1f} MiB, last {s.peak_mib(-1):.1f} MiB, max {s.max_mib:.1f} MiB (last/first {s.ratio:.3f})")
    return fig


# ------------------------------------------------------------------------- figure 5: RTF ---
@dataclass
class RtfFigure:
    duration_s: float
    plain: list[tuple[TrialTiming, dict]]
    video: list[tuple[TrialTiming, dict, dict]]

    def rtf(self, video: bool) -> float:
        rows = self.video if video else self.plain
        return median([row[1]["real_time_factor"] for row in rows])

    def loop_rtf(self, video: bool) -> float:
        rows = self.video if video else self.plain
        return median([row[1]["sim_s"] / row[0].loop_s for row in rows])

    def frames(self) -> int:
        return int(self.video[0][2]["frames"])

    def in_trial_ms_per_frame(self) -> float:
        extra = median([row[0].loop_s for row in self.video]) - median([row[0].loop_s for row in self.plain])
        return 1e3 * extra / self.frames()

    def recorder_ms_per_frame(self) -> float:
        return median([float(row[2]["ms_per_frame"]) for row in self.video])


def figure_rtf(ctx: Context, plan: Plan) -> RtfFigure:
    duration = plan.rtf_s if plan.rtf_s is not None else ctx.cfg.trial.duration_s
    say(f"[5] real-time factor: {duration:g} s trial with and without video, {plan.rtf_runs} runs (load {load_average():.2f})")
    fig = RtfFigure(duration, [], [])
    for run in range(plan.rtf_runs):
        for video in rotated([False, True], run):
            video_dir = ctx.scratch() if video else None
            timing, result = harness_trial(ctx, duration, video_dir)
            if video_dir is None:
                fig.plain.append((timing, result.metrics))
            else:
                fig.video.append((timing, result.metrics, result.video or {}))
                shutil.rmtree(video_dir, ignore_errors=True)
    say(f"    RTF {fig.rtf(False):.2f} without video, {fig.rtf(True):.2f} with video ({fig.frames()} frames)")
    return fig


# ----------------------------------------------------------------------------- machine ---
def cpu_model() -> str:
    with contextlib.suppress(OSError):
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    return platform.processor() or "unknown"


def git_commit() -> str:
    try:
        head = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=REPO, capture_output=True, text=True, timeout=5)
        dirty = subprocess.run(["git", "status", "--porcelain", "--", "harness"], cwd=REPO, capture_output=True, text=True, timeout=5)
    except (OSError, subprocess.SubprocessError):
        return "unknown"
    return head.stdout.strip() + (" (harness/ has uncommitted changes)" if dirty.stdout.strip() else "")


def machine() -> dict[str, str]:
    return {
        "date": dt.datetime.now().astimezone().isoformat(timespec="seconds"),
        "cpu": cpu_model(),
        "cores": f"{os.cpu_count()} logical, {psutil.cpu_count(logical=False)} physical",
        "ram": f"{psutil.virtual_memory().total / 2**30:.1f} GiB",
        "python": platform.python_version(),
        "pybullet": metadata.version("pybullet"),
        "numpy": np.__version__,
        "os": platform.platform(),
        "harness commit": git_commit(),
    }


# ----------------------------------------------------------------------------- report ---
@dataclass
class Figures:
    plan: Plan
    ctx: Context
    loop: LoopFigure
    profile: ProfileFigure
    frames: FrameFigure
    batch: BatchFigure
    short_batch: BatchFigure
    side_by_side: SideBySideFigure
    memory: MemoryFigure
    rtf: RtfFigure
    wall_s: float = 0.0
    load: tuple[float, float] = (0.0, 0.0)
    loads: dict[str, float] = field(default_factory=dict)  # cores other processes used as each figure started
    steals: dict[str, float] = field(default_factory=dict)  # CPU stolen by the hypervisor during each figure [cores]


@dataclass(frozen=True)
class Row:
    """One line of the summary: a figure, its two sides, the ratio and the verdict."""

    figure: str
    harness: str
    baseline: str
    ratio: float
    target: str  # "<= 1.10", ">= 1.8" or "info"
    note: str = ""  # info rows: extra figure; missed rows: what dominates
    busy: float = 0.0  # cores other processes used as the figure started

    @property
    def met(self) -> bool | None:
        if self.target.startswith("<="):
            return self.ratio <= float(self.target[2:])
        if self.target.startswith(">="):
            return self.ratio >= float(self.target[2:])
        return None

    @property
    def verdict(self) -> str:
        if self.met is None:
            return self.note or "-"
        if self.met:
            return "met"
        bound = float(self.target[2:])
        return f"MISSED by {100 * abs(self.ratio - bound) / bound:.0f}%"

    def cells(self) -> tuple[str, ...]:
        return (self.figure, self.harness, self.baseline, f"{self.ratio:.3f}", self.target, self.verdict)


SUMMARY_HEADER = ("figure", "harness", "baseline", "ratio", "target", "verdict")


def loop_dominant(fig: Figures) -> str:
    groups = dict(fig.profile.groups)
    physics = groups.pop("physics (stepSimulation)")
    ranked = sorted(groups.items(), key=lambda kv: kv[1], reverse=True)[:3]
    total = fig.profile.total_s
    parts = ", ".join(f"{name} {100 * sec / total:.0f}%" for name, sec in ranked)
    per_step = fig.loop.overhead_us_per_control_step()
    return (
        f"the harness adds {per_step:.0f} us of Python/numpy per control step to identical physics; "
        f"in the profile physics is {100 * physics / total:.0f}% and the largest other shares are {parts}"
    )


def frame_dominant(fig: FrameFigure) -> str:
    parts = {
        "overlay drawing": fig.ms("overlay"),
        "recorder bookkeeping (records, camera, queue)": fig.ms("capture") - fig.ms("bare") - fig.ms("overlay"),
    }
    name, ms = max(parts.items(), key=lambda kv: kv[1])
    return f"{name}: {ms:.2f} ms of the {fig.ms('capture') - fig.ms('bare'):.2f} ms the capture adds to the bare render"


def batch_dominant(fig: BatchFigure, cores: int, machine: SideBySideFigure | None = None) -> str:
    many, one = fig.of(cores), fig.of(1)
    wall = median([r.wall_s for r in many])
    ideal = median([r.busy_s for r in many]) / cores
    serial = median([r.wall_s - r.busy_s for r in one])
    slowdown = median([r.busy_s for r in many]) / median([r.busy_s for r in one])
    return (
        f"with {cores} workers the batch took {wall:.1f} s for {ideal:.1f} s of trial work per worker; the rest is the "
        f"parent's serial work (its imports, cache checks, any wait for the fork server, which imports the trial code and "
        f"sets up numba once before the workers fork from it, the tables and plot at the end) and each worker's slower "
        f"first trial; the 1-worker batch spends {serial:.1f} s outside its trials; each trial took {slowdown:.2f}x its 1-worker time with {cores} running at once"
        + (
            f"; PyBullet's own stepping (figure 3c) ran {machine.slowdown(PHYSICS):.2f}x slower with {cores} at once, which alone "
            f"caps the speed-up at {machine.ceiling():.2f}" if machine is not None else ""
        )
    )


def summary_rows(f: Figures) -> list[Row]:
    rows = _rows(f)
    def busy(row: Row) -> float:
        name = row.figure.split(".")[0]
        return f.loads.get(name, f.loads.get(name[0], 0.0))

    return [dataclasses.replace(row, busy=busy(row)) for row in rows]


def _rows(f: Figures) -> list[Row]:
    loop, frames, batch, short, mem, rtf = f.loop, f.frames, f.batch, f.short_batch, f.memory, f.rtf
    side = f.side_by_side
    cores, build = f.ctx.cores, f.ctx.world_build
    harness_loop = f"{median([t.loop_s for t in loop.harness]):.3f} s"
    return [
        Row("1. trial loop, world build excluded (harness / raw serpenoid loop)", harness_loop,
            f"{median([t.loop_s for t in loop.serpenoid]):.3f} s", loop.ratio(loop.serpenoid), "info",
            "its contacts differ from the harness's, so its physics does; the target is row 1b"),
        Row("1b. same, raw loop replays the harness's own commands (identical physics)", harness_loop,
            f"{median([t.loop_s for t in loop.replay]):.3f} s", loop.ratio(loop.replay), f"<= {TARGET_LOOP_RATIO:.2f}",
            loop_dominant(f)),
        Row("1d. as 1b, in CPU time (this process; another process's load counts less)", f"{median([t.loop_cpu_s for t in loop.harness]):.3f} s",
            f"{median([t.loop_cpu_s for t in loop.replay]):.3f} s", loop.ratio(loop.replay, cpu=True), "info",
            f"wall-clock ratio of the same runs {loop.ratio(loop.replay):.3f}"),
        Row("1c. trial incl. world build (harness / raw serpenoid)", f"{median([t.total_s for t in loop.harness]):.3f} s",
            f"{median([t.total_s for t in loop.serpenoid]):.3f} s", loop.ratio(loop.serpenoid, include_build=True), "info"),
        Row("0. first build of the default pile, empty cache (wall / 120 s)", f"{build.get('recipe_wall_s', math.nan):.1f} s",
            "120 s", build.get("recipe_wall_s", math.nan) / TARGET_SETTLE_S, "<= 1.00",
            f"cache {build.get('cache')}; load average {build.get('load', math.nan):.2f} as it started"),
        Row(f"2. video frame {frames.width}x{frames.height} (recorder capture, mp4v / bare {frames.renderer} draw)", f"{frames.ms('capture'):.2f} ms",
            f"{frames.ms('bare'):.2f} ms", frames.ratio, f"<= {TARGET_FRAME_RATIO:.2f}", frame_dominant(frames)),
        Row(f"2d. same with the config's {frames.format} encoder (capture / bare)", f"{frames.ms(frames.encoded):.2f} ms",
            f"{frames.ms('bare'):.2f} ms", frames.ratio_of(frames.encoded), "info",
            "the encoder thread's share of the cores during the draw; its whole cost to a trial is figure 5"),
        Row(f"2b. {frames.renderer} frame of the {frames.rocks}-rock pile, back to back (ms / {TARGET_FRAME_MS:g} ms)",
            f"{frames.ms(BACK_TO_BACK):.2f} ms", f"{TARGET_FRAME_MS:g} ms", frames.ms(BACK_TO_BACK) / TARGET_FRAME_MS, "<= 1.00",
            "wall time per frame, frames drawn one after another"),
        Row(f"2e. same, {1e3 * CAPTURE_GAP_S:g} ms of pause after each frame (ms / {TARGET_FRAME_MS:g} ms)", f"{frames.ms('bare'):.2f} ms",
            f"{TARGET_FRAME_MS:g} ms", frames.ms("bare") / TARGET_FRAME_MS, "info",
            "a trial's rhythm: the draw starts with the rasterizer's threads asleep"),
        Row("2c. TinyRenderer frame / OpenGL frame, back to back", f"{frames.ms('tiny'):.2f} ms", f"{frames.ms(BACK_TO_BACK):.2f} ms",
            frames.ms("tiny") / frames.ms(BACK_TO_BACK), "info"),
        Row(f"3. batch throughput, {batch.describe()} ({cores} workers / 1 worker)", f"{batch.rate(cores):.1f} trials/min",
            f"{batch.rate(1):.1f} trials/min", batch.speedup(cores), f">= {TARGET_BATCH_SPEEDUP:.1f}", batch_dominant(batch, cores, side)),
        Row(f"3b. same, {short.describe()}", f"{short.rate(cores):.1f} trials/min", f"{short.rate(1):.1f} trials/min",
            short.speedup(cores), "info", batch_dominant(short, cores)),
        Row(f"3c. figure 1's raw loop, {cores} processes at once / alone (wall of each)",
            f"{median([statistics.fmean(t) for t in side.together[PHYSICS]]):.3f} s", f"{median(side.alone[PHYSICS]):.3f} s",
            side.slowdown(PHYSICS), "info", f"caps figure 3 at {cores} / {side.slowdown(PHYSICS):.2f} = {side.ceiling():.2f}"),
        Row(f"3d. figure 1's harness trial loop, {cores} processes at once / alone", f"{median([statistics.fmean(t) for t in side.together[TRIAL]]):.3f} s",
            f"{median(side.alone[TRIAL]):.3f} s", side.slowdown(TRIAL), "info"),
        Row(f"3e. a pure-Python loop, {cores} processes at once / alone", f"{median([statistics.fmean(t) for t in side.together[PYTHON]]):.3f} s",
            f"{median(side.alone[PYTHON]):.3f} s", side.slowdown(PYTHON), "info"),
        Row("4. peak RSS, recycled workers (last / first trial)", f"{mem.recycled.peak_mib(-1):.1f} MiB",
            f"{mem.recycled.peak_mib(0):.1f} MiB", mem.recycled.ratio, f"<= {TARGET_MEMORY_RATIO:.2f}",
            f"growth {mem.recycled.growth_mib_per_trial():.2f} MiB per trial within a worker"),
        Row("4b. peak RSS, recycled workers (largest / first trial)", f"{mem.recycled.max_mib:.1f} MiB",
            f"{mem.recycled.peak_mib(0):.1f} MiB", mem.recycled.max_mib / mem.recycled.peak_mib(0), "info",
            f"the largest is trial {mem.recycled.worst_task()} of its worker (at most {RECYCLE_EVERY})"),
        Row("4c. peak RSS, one long-lived process (last / first trial)", f"{mem.long_lived.peak_mib(-1):.1f} MiB",
            f"{mem.long_lived.peak_mib(0):.1f} MiB", mem.long_lived.ratio, "info",
            f"the leak: {mem.long_lived.growth_mib_per_trial():.2f} MiB per trial"),
        Row(f"5. real-time factor, {rtf.duration_s:g} s trial, build included (video at {f.ctx.cfg.video.fps:g} fps / no video)",
            f"{rtf.rtf(True):.2f}x", f"{rtf.rtf(False):.2f}x", rtf.rtf(True) / rtf.rtf(False), f">= {TARGET_VIDEO_RTF:.2f}",
            f"video costs {rtf.in_trial_ms_per_frame():.1f} ms per frame in the trial"),
    ]


def missed_notes(rows: Sequence[Row]) -> list[str]:
    notes = []
    for row in rows:
        if row.met is False:
            busy = (
                f" Other processes were using {row.busy:.1f} cores when this figure started, so it is not a clean measurement."
                if row.busy > BUSY_CORES else ""
            )
            notes.append(f"{row.figure}: {row.verdict} (ratio {row.ratio:.3f}, target {row.target}); {row.note}.{busy}")
    return notes


def markdown_table(header: Sequence[str], rows: Sequence[Sequence[str]]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "|".join(" --- " for _ in header) + "|"]
    lines += ["| " + " | ".join(str(c) for c in row) + " |" for row in rows]
    return "\n".join(lines)


def text_table(header: Sequence[str], rows: Sequence[Sequence[str]]) -> str:
    widths = [max(len(str(r[i])) for r in [header, *rows]) for i in range(len(header))]
    fmt = lambda row: "  ".join(str(c).ljust(w) for c, w in zip(row, widths))  # noqa: E731
    return "\n".join([fmt(header), fmt(["-" * w for w in widths]), *[fmt(r) for r in rows]])


def details(f: Figures) -> str:
    loop, prof, frames, batch, short, mem, rtf = f.loop, f.profile, f.frames, f.batch, f.short_batch, f.memory, f.rtf
    cfg = f.ctx.cfg
    out: list[str] = []
    out.append("## 1. Trial loop against a raw PyBullet loop\n")
    out.append(
        f"Same world (seed {f.ctx.seeds().world}, {frames.rocks} rocks), snake, pose (pose {f.ctx.pose}, repeat {f.ctx.repeat}) "
        f"and physics steps on both sides: {loop.physics_steps} steps = ({settle_steps(cfg)} settle + {loop.control_steps} control steps) "
        f"x {cfg.trial.substeps} substeps at {cfg.trial.physics_rate_hz:g} Hz ({f.plan.loop_s:g} s simulated, controller {CONTROLLER}). "
        "World building (`build_scene`) is **excluded from both** sides (the harness's build is timed by wrapping "
        "`harness.sim.trial.build_scene` and subtracted); laying the snake, settling, stepping, scoring and disconnecting are included. "
        "Row 1c includes the build on both sides. Ratios are medians of the per-run ratios (the three variants of a run "
        "run back to back), the times in the table medians of the times.\n"
    )
    out.append(
        "Baselines: both read the joints once (`getJointStates`) and send one `setJointMotorControlArray` per control step. "
        "*raw serpenoid* sends the open-loop serpenoid at A0 (slew-limited like the servo, precomputed); *raw replay* sends exactly the set-points the harness logged, so its physics "
        f"is the harness's: final centroid identical to the harness trial's: **{loop.replay_identical}** "
        f"(max deviation {loop.replay_deviation_m:.3g} m). The serpenoid's contacts differ from DS's, so its step cost differs a little too.\n"
    )
    rows = [
        (name, f"{median([t.loop_s for t in ts]):.3f}", spread([t.loop_s for t in ts]), f"{median([t.build_s for t in ts]):.3f}", f"{median([t.total_s for t in ts]):.3f}")
        for name, ts in (("harness run_trial", loop.harness), ("raw serpenoid", loop.serpenoid), ("raw replay", loop.replay))
    ]
    out.append(markdown_table(("variant", "loop s (median)", "loop s (range)", "build s", "total s"), rows))
    out.append(
        f"\nHarness overhead over identical physics: {loop.overhead_us_per_control_step():.0f} us per control step "
        f"({1e6 * median([t.loop_s for t in loop.replay]) / loop.control_steps:.0f} us of raw work per control step).\n"
    )
    out.append("### cProfile of the harness trial loop (top 10 by own time)\n")
    out.append(
        f"One {f.plan.loop_s:g} s trial under cProfile (scene built before profiling; PyBullet calls are routed through named "
        f"forwarders so they appear as `pybullet.*`, otherwise cProfile hides them inside their callers). Profiled total {prof.total_s:.2f} s "
        "(cProfile inflates the many small numpy calls more than the long physics steps).\n"
    )
    out.append(markdown_table(
        ("function", "calls", "own s", "cum s", "own %"),
        [(name, str(calls), f"{tt:.3f}", f"{ct:.3f}", f"{100 * tt / prof.total_s:.1f}") for name, calls, tt, ct in prof.top],
    ))
    out.append("\nProfiled time by kind of work:\n")
    out.append(markdown_table(("kind", "s", "%"), [(k, f"{v:.3f}", f"{100 * v / prof.total_s:.1f}") for k, v in prof.groups.items()]))
    out.append("\n## 2. One video frame\n")
    out.append(
        f"Renderer `{frames.renderer}` (the config's `video.renderer`), {frames.width}x{frames.height}, the rock pile with the snake laid at "
        "the trial's pose, the camera the recorder uses. `bare` = one draw of that renderer into a BGR frame, the camera's target moving "
        f"{100 * FRAME_STEP_M:g} cm from each frame to the next (10 cm/s at 10 fps, faster than any robot here; the OpenGL renderer chooses "
        "its triangles again every few cm, so this includes that choice's share); `tiny` = TinyRenderer on the first view "
        "(`getCameraImage` + RGBA->BGR); `overlay` = `draw_overlay` alone; `capture` = `VideoRecorder.capture` on the same moving target "
        f"(camera, records, render, overlay, hand-over to the encoder thread). `bare` and the captures are each followed by {1e3 * CAPTURE_GAP_S:g} ms "
        "of untimed pause, the physics a trial runs between two frames, in which the encoder thread encodes; `bare, back to back` is "
        "the same draw without the pauses. `capture` writes mp4v (under 1 ms a frame), so it "
        f"times the recorder's own work, the target; `capture {frames.format}` writes the config's format, whose VP8 encoder costs about "
        "as much CPU as the draw and, on 2 cores, takes a share of them while the next frame is drawn (figure 5 has its whole cost to a "
        "trial). CPU = process time over all threads (includes the encoder thread "
        f"for the captures). Medians of {f.plan.runs} rounds of {f.plan.frames} frames.\n"
    )
    out.append(markdown_table(
        ("call", "wall ms/frame", "range", "CPU ms/frame"),
        [(n, f"{frames.ms(n):.3f}", spread(frames.wall_ms[n]), f"{median(frames.cpu_ms[n]):.3f}") for n in frames.wall_ms],
    ))
    out.append(
        f"\nIn a real trial (figure 5): {rtf.in_trial_ms_per_frame():.2f} ms of trial wall time per frame "
        f"(video minus no-video loop time over {rtf.frames()} frames; includes encoder contention), "
        f"recorder's own figure {rtf.recorder_ms_per_frame():.2f} ms/frame.\n"
    )
    out.append("## 3. Batch throughput\n")
    out.append(
        "`harness run CONFIG --out FRESH_DIR --workers N --no-video --no-trial-plots --no-report` in a fresh interpreter; "
        "world and calibration cached beforehand; wall = the whole command, from the interpreter's start to its exit. "
        f"Figure 3 (the target): {batch.describe()}, as long as a study's shortest trials; figure 3b: {short.describe()}, "
        "where the command's fixed costs (imports, fork server, cache checks, tables and plot) weigh heavily.\n"
    )
    for name, fig in (("3", batch), ("3b", short)):
        out.append(f"{name}: the config with {', '.join(fig.overrides)}.\n")
        out.append(markdown_table(
            ("workers", "trials", "wall s", "trials/min", "sum of trial walls s", "failed"),
            [(str(r.workers), str(r.trials), f"{r.wall_s:.2f}", f"{r.per_minute:.1f}", f"{r.busy_s:.2f}", str(r.failed)) for r in fig.runs],
        ))
        out.append("")
    out.append(
        f"\nA fresh interpreter takes {batch.worker_import_s:.2f} s to import what a worker needs before its first trial "
        f"({', '.join(WORKER_MODULES)}; median of 3, less a bare interpreter's start). Trimesh and the scipy modules it "
        f"pulls in ({batch.trimesh_import_s:.2f} s more) are not among them: they are imported only when a pile is generated. "
        "Local workers are forks of a fork server that paid these imports and numba's set-up once (`experiment/warm.py`); "
        "a recycled worker is a new fork.\n"
    )
    out.append("### 3c. The machine's ceiling: the same work alone and side by side\n")
    side = f.side_by_side
    out.append(
        f"Figure 1's harness trial and its raw serpenoid loop ({f.plan.loop_s:g} s simulated, world build excluded) and a loop of pure Python that "
        f"touches no memory ({PYTHON_LOOP_ITERATIONS:,} iterations), each run alone and as {side.cores} processes started together, "
        f"{f.plan.side_by_side_runs} rounds (the order alternates). Each process is a fork of the benchmark and times its own work. "
        "When the raw loop slows down side by side and the pure-Python loop does not, the processes contend for what the cores "
        "share (caches, memory bandwidth), not for the cores; no batch of trials can then run faster in parallel than "
        f"{side.cores} / that slowdown. The harness trial's slowdown beside the raw loop's says how much of a batch's is the harness's.\n"
    )
    out.append(markdown_table(
        ("work", "alone s (median)", "alone s (range)", f"{side.cores} at once s (median of means)", "range (all processes)", "slowdown"),
        [
            (kind, f"{median(side.alone[kind]):.3f}", spread(side.alone[kind]), f"{median([statistics.fmean(t) for t in side.together[kind]]):.3f}",
             spread([x for t in side.together[kind] for x in t]), f"{side.slowdown(kind):.2f}")
            for kind in (TRIAL, PHYSICS, PYTHON)
        ],
    ))
    out.append("\n## 4. Worker memory\n")
    out.append(
        f"{mem.trials} trials ({', '.join(mem.overrides)}) through `execute_trial` (plots off) in spawned processes: one long-lived "
        f"process running them in sequence, and a pool of {f.ctx.cores} workers recycled every {RECYCLE_EVERY} trials (as `run_batch`). "
        + ("Peak RSS per trial = VmHWM after resetting it (`/proc/self/clear_refs`) before the trial." if mem.per_trial_peak else
           "Peak RSS could not be reset per trial: figures are the process's lifetime peak.")
        + "\n"
    )
    for s in (mem.long_lived, mem.recycled):
        out.append(
            f"- {s.label}: {s.workers} process(es), {s.wall_s:.0f} s; first {s.peak_mib(0):.1f} MiB, last {s.peak_mib(-1):.1f} MiB, "
            f"max {s.max_mib:.1f} MiB, last/first {s.ratio:.3f}, slope {s.growth_mib_per_trial():.2f} MiB/trial; "
            f"peaks by trial [MiB]: {peak_list(s)}"
        )
    out.append("\n## 5. Real-time factor\n")
    out.append(
        f"Default rock-pile trial, {rtf.duration_s:g} s simulated (config default {cfg.trial.duration_s:g} s), controller {CONTROLLER}, "
        f"medians of {len(rtf.plain)} runs. RTF = simulated s / trial wall s (as `run_trial` reports it, world build included); "
        "loop RTF excludes the world build.\n"
    )
    out.append(markdown_table(
        ("variant", "RTF", "loop RTF", "wall s"),
        [
            ("no video", f"{rtf.rtf(False):.2f}", f"{rtf.loop_rtf(False):.2f}", f"{median([r[0].total_s for r in rtf.plain]):.2f}"),
            (f"video ({rtf.frames()} frames)", f"{rtf.rtf(True):.2f}", f"{rtf.loop_rtf(True):.2f}", f"{median([r[0].total_s for r in rtf.video]):.2f}"),
        ],
    ))
    return "\n".join(out)


def results_markdown(f: Figures, info: dict[str, str]) -> str:
    rows = summary_rows(f)
    head = [
        "# Benchmark results",
        "",
        f"Written by `benchmarks/bench.py` ({f.plan.name} run, {f.wall_s:.0f} s); rerun it to refresh. See README.md for the figures.",
        "",
        markdown_table(("", ""), list(info.items())),
        "",
        f"Load average (1 min) at start {f.load[0]:.2f}, at end {f.load[1]:.2f}. Cores used by other processes "
        "(sampled for 1 s while the benchmark slept) as each figure started: "
        + ", ".join(f"{name}: {value:.2f}" for name, value in f.loads.items())
        + f" (of {f.ctx.cores}). CPU stolen by the hypervisor (other guests on the host) during each figure, in cores: "
        + ", ".join(f"{name}: {value:.2f}" for name, value in f.steals.items())
        + ". Both slow the figures down; figure 3 suffers most.",
        "",
        "## Summary",
        "",
        markdown_table(SUMMARY_HEADER, [row.cells() for row in rows]),
        "",
    ]
    notes = missed_notes(rows)
    if notes:
        head += ["### Targets missed: by how much, and what dominates", ""] + [f"- {note}" for note in notes] + [""]
    return "\n".join(head) + "\n" + details(f) + "\n" + plugin_section()


PLUGIN_RESULTS = BENCH_DIR / "plugin_results.md"


def plugin_section() -> str:
    """Figure 6, written by `plugin_bench.py` (a plug-in controller's cost), carried over."""
    return "\n" + PLUGIN_RESULTS.read_text(encoding="utf-8") if PLUGIN_RESULTS.exists() else ""


# ------------------------------------------------------------------------------- setup ---
def prepare(cache_dir: Path, work_dir: Path, overrides: Sequence[str] = ()) -> Context:
    cfg = load_experiment(CONFIG, list(overrides))
    say(f"setup: world recipe and calibration into {cache_dir}")
    start = time.perf_counter()
    load = load_average()
    _, info = world_recipe(cfg.world, world_seed(cfg.seed, cfg.world.seed), cache_dir)
    world_s = time.perf_counter() - start
    offsets = friction_offsets(cfg, cache_dir)
    say(f"    {time.perf_counter() - start:.1f} s (world {world_s:.1f} s, cache {info['cache']}, load {load:.2f})")
    build = {"cache": info["cache"], "recipe_wall_s": world_s, "settle_wall_s": info["settle_wall_s"], "load": load, "rocks": info["rocks"]}
    return Context(cfg=cfg, cache_dir=cache_dir, work_dir=work_dir, offsets=offsets, cores=os.cpu_count() or 1, world_build=build,
                   overrides=tuple(overrides))


def parse_args(argv: Sequence[str]) -> argparse.Namespace:
    parser = argparse.ArgumentParser(prog="bench.py", description="Benchmarks of the harness on the default rock pile (see benchmarks/README.md).")
    parser.add_argument("--quick", action="store_true", help="smaller sizes (fewer runs, shorter trials, 30 s RTF trial)")
    parser.add_argument("--cache-dir", type=Path, default=None, help="reuse this world/calibration cache (default: a fresh temporary one)")
    parser.add_argument("--results", type=Path, default=RESULTS, help=f"markdown output (default {RESULTS})")
    parser.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                        help="override a field of the default pile config (a smoke test on a small pile; the committed figures use none)")
    return parser.parse_args(argv)


def run(plan: Plan, cache_dir: Path, work_dir: Path, overrides: Sequence[str] = ()) -> Figures:
    start, load0 = time.perf_counter(), load_average()
    ctx = prepare(cache_dir, work_dir, overrides)
    loads: dict[str, float] = {}
    steals: dict[str, float] = {}

    def measured(name: str, figure: Callable[[Context, Plan], Any]) -> Any:
        loads[name] = other_cpu()
        if loads[name] > BUSY_CORES:
            say(f"    note: other processes use {loads[name]:.1f} cores right now; figure {name} will be slowed")
        steal0, wall0 = steal_seconds(), time.perf_counter()
        result = figure(ctx, plan)
        steals[name] = (steal_seconds() - steal0) / (time.perf_counter() - wall0)
        return result

    figures = Figures(
        plan=plan,
        ctx=ctx,
        loop=measured("1", figure_loop),
        profile=measured("1 (profile)", figure_profile),
        frames=measured("2", figure_frames),
        batch=measured("3", figure_batch),
        short_batch=measured("3b", figure_short_batch),
        side_by_side=measured("3c", figure_side_by_side),
        memory=measured("4", figure_memory),
        rtf=measured("5", figure_rtf),
    )
    figures.wall_s, figures.load = time.perf_counter() - start, (load0, load_average())
    figures.loads, figures.steals = loads, steals
    return figures


def main(argv: Sequence[str]) -> int:
    args = parse_args(argv)
    plan = QUICK if args.quick else FULL
    work_dir = Path(tempfile.mkdtemp(prefix="harness-bench-"))
    cache_dir = args.cache_dir if args.cache_dir is not None else work_dir / "cache"
    try:
        figures = run(plan, cache_dir, work_dir, args.overrides)
    finally:
        shutil.rmtree(work_dir, ignore_errors=True)
    info = machine()
    args.results.write_text(results_markdown(figures, info), encoding="utf-8")
    say("")
    rows = summary_rows(figures)
    say(text_table(SUMMARY_HEADER, [row.cells() for row in rows]))
    for note in missed_notes(rows):
        say(f"  - {note}")
    say("")
    say("trial-loop profile (top 10 by own time):")
    say(text_table(("function", "calls", "own s", "cum s"), [(n, str(c), f"{tt:.3f}", f"{ct:.3f}") for n, c, tt, ct in figures.profile.top]))
    say("")
    say(f"machine: {info['cpu']}, {info['cores']}, {info['ram']}, python {info['python']}, pybullet {info['pybullet']}")
    say(f"wrote {args.results} ({figures.wall_s:.0f} s)")
    return 0

