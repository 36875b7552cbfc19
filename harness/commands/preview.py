"""`harness preview`: a picture of a world (and the snake at its first initial pose)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

import cv2

from harness.config.schema import ExperimentConfig
from harness.core.errors import HarnessError
from harness.core.seeds import trial_seeds, world_seed
from harness.sim.scene import build_scene, lay_snake, start_pose


def preview(cfg: ExperimentConfig, out: Path, size: tuple[int, int], seed: int | None, cache_dir: Path | None, with_snake: bool) -> Path:
    """Render the world from an oblique overview camera with the CPU renderer; returns out."""
    wseed = seed if seed is not None else world_seed(cfg.seed, cfg.world.seed)
    scene = build_scene(cfg, wseed, cache_dir)
    client = scene.client
    try:
        region = getattr(cfg.world, "region_m", None) or [2.0, 2.0]
        centre = list(cfg.world.start_region.center_m) + [0.0]
        if with_snake:
            q0 = np.zeros(cfg.snake.modules)  # laid straight, as in a trial
            start = start_pose(cfg, trial_seeds(cfg.seed, cfg.world.seed, 0, 0))
            pose = lay_snake(cfg, client, scene.snake, start.jittered, q0, start.pose_rng)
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
        tmp = out.with_name(f".{out.stem}.tmp{out.suffix or '.png'}")
        if not cv2.imwrite(str(tmp), cv2.cvtColor(image, cv2.COLOR_RGB2BGR)):
            raise HarnessError(f"--out {out}: cannot write a PNG there")
        tmp.replace(out)
        return out
    finally:
        client.disconnect()
