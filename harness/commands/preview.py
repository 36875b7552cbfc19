"""`harness preview`: a picture of a world (and the snake at its first initial pose)."""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np

import cv2

from harness.config.load import load_experiment, read_yaml_mapping, resolve_relative
from harness.config.schema import ExperimentConfig
from harness.core.atomic import atomic_write_bytes
from harness.core.errors import HarnessError
from harness.core.seeds import trial_seeds, world_seed
from harness.experiment.prepare import prepare_world
from harness.sim.scene import build_scene, lay_snake, start_pose

log = logging.getLogger(__name__)


def experiments_of_world(world_path: Path) -> list[tuple[Path, ExperimentConfig]]:
    """The experiment configs in the `configs/` folder beside the world file's folder (and in
    ./configs) whose world.file is this world file, loaded."""
    target = world_path.resolve()
    folders = {(target.parent.parent / "configs").resolve(), (Path.cwd() / "configs").resolve()}
    found = []
    for folder in sorted(folders):
        for path in sorted(folder.glob("*.yaml")):
            try:
                world = read_yaml_mapping(path).get("world")
                if not (isinstance(world, dict) and isinstance(world.get("file"), str)):
                    continue
                if resolve_relative(world["file"], path).resolve() == target:
                    found.append((path, load_experiment(path)))
            except HarnessError:
                continue
    return found


def world_file_note(world_path: Path, cfg: ExperimentConfig, wseed: int, seed_given: bool) -> str:
    """What a preview of a world file shows: which seed, and the command that shows the world an
    experiment built on this file uses."""
    why = "given by --seed" if seed_given else (
        "pinned by world.seed" if cfg.world.seed is not None else f"derived from the default master seed {cfg.seed}"
    )
    text = f"{world_path} alone: world seed {wseed} ({why})"
    others = []
    for path, exp in experiments_of_world(world_path):
        how = "pinned by world.seed" if exp.world.seed is not None else f"derived from its master seed {exp.seed}"
        others.append(f"`harness preview {_shown(path)}` shows {exp.name}'s {exp.world.type.replace('_', ' ')} (world seed {world_seed(exp.seed, exp.world.seed)}, {how})")
    return text + ("; " + "; ".join(others) if others else "")


def _shown(path: Path) -> str:
    try:
        return str(path.relative_to(Path.cwd()))
    except ValueError:
        return str(path)


def preview(
    cfg: ExperimentConfig, out: Path, size: tuple[int, int], seed: int | None, cache_dir: Path | None, with_snake: bool,
    source: Path | None = None,
) -> Path:
    """Render the world from an oblique overview camera with the CPU renderer; returns out.
    source: the world file previewed alone (not with_snake), for the note on its seed."""
    wseed = seed if seed is not None else world_seed(cfg.seed, cfg.world.seed)
    if source is not None and not with_snake:
        log.info("%s", world_file_note(source, cfg, wseed, seed is not None))
    prepare_world(cfg.world, wseed, cache_dir)
    scene = build_scene(cfg, wseed, cache_dir)
    client = scene.client
    try:
        region = getattr(cfg.world, "region_m", None) or [2.0, 2.0]
        centre = list(cfg.world.start_region.center_m) + [0.0]
        if with_snake:
            q0 = np.zeros(cfg.snake.modules)  # laid straight, as in a trial
            start = start_pose(cfg, trial_seeds(cfg.seed, cfg.world.seed, 0, 0))
            pose = lay_snake(cfg, scene.engine, start.jittered, q0, start.pose_rng)
            centre = [pose.x, pose.y, 0.0]
        else:
            client.removeBody(scene.snake.body_id)
        width, height = size
        distance = 0.9 * max(region) + 0.5 if not with_snake else 1.2 + 0.25 * max(region)
        view = client.computeViewMatrixFromYawPitchRoll(centre, distance, 35.0, -45.0, 0.0, 2)
        proj = client.computeProjectionMatrixFOV(55.0, width / height, 0.02, 50.0)
        _, _, rgba, _, _ = client.getCameraImage(
            width, height, view, proj, renderer=client.ER_TINY_RENDERER,
            lightDirection=[0.4, 0.3, 1.0], shadow=1,
        )  # fmt: skip
        image = np.reshape(np.asarray(rgba, dtype=np.uint8), (height, width, 4))[:, :, :3]
        out = Path(out)
        if out.parent and not out.parent.exists():
            raise HarnessError(f"--out {out}: folder {out.parent} does not exist")
        ok, png = cv2.imencode(".png", cv2.cvtColor(image, cv2.COLOR_RGB2BGR))
        if not ok:
            raise HarnessError(f"--out {out}: cannot encode the picture as PNG")
        try:
            atomic_write_bytes(out, png.tobytes())
        except OSError as exc:
            raise HarnessError(f"--out {out}: cannot write the PNG ({exc.strerror or exc})") from exc
        return out
    finally:
        client.disconnect()
