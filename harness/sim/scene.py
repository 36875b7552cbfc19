"""A trial's scene: a fresh client, the world, and the snake laid at its initial pose.

Initial pose (same for every controller and repeat of one pose index; the repeat adds a small
jitter): the robot's geometric centre at a uniform random point of the world's start region,
a uniform random heading, the body straight along it (see `trial.py` for why). If it interpenetrates an
obstacle, the world kind decides (`WorldKind.blocked_start`): "raise" lifts it in 5 mm steps until
clear (on a rock pile it then settles onto the rocks); "redraw" draws the position and heading
again from the same generator (pegs).

`build_scene` is the one place where a scene is assembled: trials, previews and re-rendering
all call it.
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from harness.config.schema import ExperimentConfig
from harness.core.bullet import new_client, prepare_renderer
from harness.core.errors import WorldBuildError
from harness.robot.snake import Snake
from harness.robot.urdf import urdf_sha256, write_snake_urdf
from harness.sim.engine import BulletEngine, Engine
from harness.worlds import World, build_world, default_cache_dir, world_recipe
from harness.worlds.build import GROUND_VISUAL_MARGIN_M
from harness.worlds.kind import kind_of

log = logging.getLogger(__name__)

RAISE_STEP_M = 0.005
MAX_RAISE_M = 1.5
MAX_POSE_DRAWS = 200


@dataclass
class Pose:
    """Where the robot starts: centre [m] (x, y), heading [rad], and the base height found."""

    x: float
    y: float
    heading: float
    z: float = 0.0

    def as_record(self) -> dict:
        return {"x": self.x, "y": self.y, "heading": self.heading, "z": self.z}


def draw_pose(cfg: ExperimentConfig, rng: np.random.Generator) -> Pose:
    region = cfg.world.start_region
    x, y = (np.asarray(region.center_m) + (rng.random(2) - 0.5) * np.asarray(region.size_m)).tolist()
    return Pose(x=float(x), y=float(y), heading=float(rng.uniform(0.0, 2.0 * np.pi)))


def jitter_pose(pose: Pose, cfg: ExperimentConfig, rng: np.random.Generator) -> Pose:
    dx, dy = rng.normal(0.0, cfg.trial.pose_jitter_m, 2)
    dh = rng.normal(0.0, cfg.trial.pose_jitter_rad)
    return Pose(x=pose.x + float(dx), y=pose.y + float(dy), heading=pose.heading + float(dh))


@dataclass
class StartPose:
    """The start of one (pose, repeat): the pose index's draw, its jittered copy, and the two
    generators positioned as a trial leaves them (lay_snake may draw again from pose_rng, the
    sensor noise comes from repeat_rng)."""

    base: Pose
    jittered: Pose
    pose_rng: np.random.Generator
    repeat_rng: np.random.Generator


def start_pose(cfg: ExperimentConfig, seeds) -> StartPose:
    """Draw the start of (pose, repeat) from its seeds, in the order every trial draws it."""
    pose_rng, repeat_rng = seeds.pose_rng(), seeds.repeat_rng()
    base = draw_pose(cfg, pose_rng)
    return StartPose(base, jitter_pose(base, cfg, repeat_rng), pose_rng, repeat_rng)


def lay_snake(cfg: ExperimentConfig, engine: Engine, pose: Pose, q0: np.ndarray, rng: np.random.Generator) -> Pose:
    """Place the snake without interpenetration (see the module docstring)."""
    z = engine.place(pose.x, pose.y, pose.heading, q0)
    if not engine.penetrates():
        return Pose(pose.x, pose.y, pose.heading, z)
    if kind_of(cfg.world).blocked_start == "raise":
        raised = 0.0
        while raised < MAX_RAISE_M:
            raised += RAISE_STEP_M
            z = engine.raise_base(raised)
            if not engine.penetrates():
                return Pose(pose.x, pose.y, pose.heading, z)
        raise WorldBuildError(f"world: the robot cannot be laid clear of the rocks at ({pose.x:.2f}, {pose.y:.2f})")
    for _ in range(MAX_POSE_DRAWS):
        pose = draw_pose(cfg, rng)
        z = engine.place(pose.x, pose.y, pose.heading, q0)
        if not engine.penetrates():
            return Pose(pose.x, pose.y, pose.heading, z)
    raise WorldBuildError(
        f"world.start_region: no collision-free start pose in {MAX_POSE_DRAWS} draws "
        "(obstacles too dense for the robot's starting shape)"
    )


@dataclass
class Scene:
    client: object
    """The PyBullet client (with engine mujoco: a client without bodies, for the video's camera
    matrices)."""
    world: World
    snake: Any
    """The robot: `harness.robot.snake.Snake` in PyBullet, `MujocoBody` in MuJoCo (what observers
    read: `cfg`, `link_poses`, `base_pose`, `joint_angles`)."""
    renderer: str | None
    """"tiny" or "egl" when prepared for video (see `prepare_renderer`), else None."""
    urdf_sha256: str = ""
    """sha256 of the robot's model: its URDF file (`robot.urdf.urdf_sha256`) in PyBullet, the
    whole MJCF text in MuJoCo."""
    engine: Engine | None = None
    """The physics (`harness.sim.engine`)."""

    def close(self) -> None:
        if self.engine is not None and self.engine.name != "pybullet":
            self.engine.close()
        self.client.disconnect()


def urdf_dir(cache_dir: Path | None) -> Path:
    """Where the robot's URDF files go: the cache's `urdf/` (default cache when None)."""
    return Path(cache_dir if cache_dir is not None else default_cache_dir()) / "urdf"


def build_scene(cfg: ExperimentConfig, world_seed: int, cache_dir: Path | None, video=None) -> Scene:
    """Fresh client, renderer (when `video`, the video settings, is given), world, and the snake
    (not yet placed), in the config's engine."""
    if cfg.engine == "mujoco":
        return _mujoco_scene(cfg, world_seed, cache_dir)
    client = new_client(cfg.trial.physics_rate_hz)
    try:
        renderer = prepare_renderer(client, video) if video is not None else None
        world = build_world(client, cfg.world, world_seed, cache_dir)
        urdf = write_snake_urdf(cfg.snake, urdf_dir(cache_dir))
        snake = Snake.spawn(client, cfg.snake, urdf, (0.0, 0.0, 1.0), 0.0)
    except BaseException:
        client.disconnect()
        raise
    return Scene(client, world, snake, renderer, urdf_sha256(cfg.snake), BulletEngine(client, snake, world.ground_id))


def _mujoco_scene(cfg: ExperimentConfig, world_seed: int, cache_dir: Path | None) -> Scene:
    """The MuJoCo scene: the world's recipe (cached, built by PyBullet like every recipe), the
    model of `harness.sim.mjcf`, and a PyBullet client without bodies for the video's camera."""
    from harness.sim.mujoco_engine import MujocoBody, MujocoEngine  # MuJoCo is optional

    start = time.perf_counter()
    recipe, info = world_recipe(cfg.world, world_seed, cache_dir)
    engine = MujocoEngine.build(cfg, recipe, info["recipe_sha256"], cfg.world.extent_m + GROUND_VISUAL_MARGIN_M)
    info["build_wall_s"] = time.perf_counter() - start
    world = World(cfg.world, world_seed, recipe, -1, [], info)
    client = new_client(cfg.trial.physics_rate_hz)
    return Scene(client, world, MujocoBody(engine, cfg.snake), None, engine.xml_sha256, engine)
