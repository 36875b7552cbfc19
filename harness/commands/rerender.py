"""`harness render`: re-render a finished trial's video from its recorded poses, without
re-simulating. The scene is assembled by `harness.sim.scene.build_scene`, as in the trial."""

from __future__ import annotations

import json
import logging
from pathlib import Path
from typing import Any, Sequence

import numpy as np
from pydantic import ValidationError

from harness.config.load import format_validation_error, load_experiment
from harness.config.schema import CameraConfig, VideoConfig
from harness.core.errors import HarnessError
from harness.experiment.prepare import prepare_world
from harness.experiment.render import FollowCamera, FrameSource, frame_source, smooth_targets
from harness.experiment.video import RECORDS_FILE, RENDER_STEM, REQUIRED_RECORDS, _FrameSink, load_frame_records, video_path
from harness.sim.engine import Engine
from harness.sim.scene import build_scene
from harness.worlds import default_cache_dir
from harness.worlds.build import GROUND_VISUAL_MARGIN_M

log = logging.getLogger(__name__)


def render_trial(
    trial_dir: Path,
    camera: CameraConfig | None = None,
    size: tuple[int, int] | None = None,
    out: Path | None = None,
    fmt: str | None = None,
    cache_dir: Path | None = None,
) -> dict:
    """Re-render a finished trial from its records, without re-simulating.

    Reads `trial_dir/trial.json` (controller, world_seed), `trial_dir/frames.npz` and the
    experiment's `config.resolved.yaml` two levels up; rebuilds the world and the snake in a new
    client, poses them as recorded at every frame and draws the recorded overlay. camera:
    default the experiment's video camera (then the recorded, smoothed targets are reused and the
    content matches the original); size: (width, height) [px], default the config's; out: video
    path, default `trial_dir/render.<ext>`; fmt: "mp4", "webm" or "png", default the config's
    (or out's suffix); cache_dir: the world cache to build from (default: the default cache). Returns the summary dict of `VideoRecorder.close` (file relative to
    trial_dir when inside it). Missing inputs raise HarnessError; rendering errors are reported.
    """
    trial_dir = Path(trial_dir)
    if not trial_dir.is_dir():
        raise HarnessError(f"{trial_dir}: no such trial folder")
    trial_json = trial_dir / "trial.json"
    records_path = trial_dir / RECORDS_FILE
    config_path = trial_dir.parent.parent / "config.resolved.yaml"
    required = (
        (trial_json, "trial record"),
        (records_path, "frame records (was the trial recorded with video?)"),
        (config_path, "resolved experiment config"),
    )
    for path, what in required:
        if not path.is_file():
            raise HarnessError(f"{path}: missing {what}")
    try:
        trial = json.loads(trial_json.read_text(encoding="utf-8"))
        controller, world_seed = str(trial["controller"]), int(trial["world_seed"])
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise HarnessError(f"{trial_json}: unreadable trial record ({exc.__class__.__name__}: {exc})") from exc
    try:
        rec = load_frame_records(records_path)
    except (OSError, ValueError, KeyError) as exc:
        raise HarnessError(f"{records_path}: unreadable frame records ({exc.__class__.__name__}: {exc})") from exc
    absent = [key for key in REQUIRED_RECORDS if key not in rec]
    if absent:
        raise HarnessError(f"{records_path}: incomplete frame records (no {', '.join(absent)})")
    cfg = load_experiment(config_path)

    settings = cfg.video.model_dump()
    if camera is not None:
        settings["camera"] = camera.model_dump()
    if size is not None:
        settings["width"], settings["height"] = int(size[0]), int(size[1])
    if fmt is None and out is not None and Path(out).suffix in (".mp4", ".webm"):
        fmt = Path(out).suffix[1:]
    if fmt is not None:
        settings["format"] = fmt
    if "fps" in rec:
        settings["fps"] = float(rec["fps"])
    if "renderer" in rec:  # the recording's renderer, so that the same scene gives the same pixels
        settings["renderer"] = str(rec["renderer"])
    try:
        video_cfg = VideoConfig.model_validate(settings)
    except ValidationError as exc:
        raise HarnessError(f"render: {format_validation_error(exc)}") from exc
    if video_cfg.format == "png" and out is not None and Path(out).suffix.lower() == ".png":
        raise HarnessError(
            f"--out {out}: png frames go into a folder (frame_000000.png, ...); "
            f"name the folder, e.g. --out {Path(out).with_suffix('')}"
        )
    out_path = Path(out) if out is not None else video_path(trial_dir, RENDER_STEM, video_cfg.format)

    cache_dir = cache_dir if cache_dir is not None else default_cache_dir()
    prepare_world(cfg.world, world_seed, cache_dir)

    scene = build_scene(cfg, world_seed, cache_dir, video=video_cfg)
    try:
        source = frame_source(scene, video_cfg, cfg.world.extent_m + GROUND_VISUAL_MARGIN_M)
        return _render_records(
            scene.client, rec, video_cfg, source, controller, scene.engine, scene.world.obstacle_ids, out_path, trial_dir
        )
    finally:
        scene.close()


def _render_records(
    client: Any,
    rec: dict[str, np.ndarray],
    video_cfg: VideoConfig,
    source: FrameSource,
    controller: str,
    engine: Engine,
    obstacle_ids: Sequence[int],
    out_path: Path,
    base: Path,
) -> dict:
    overview_target = rec.get("overview_target", np.zeros(3))
    cam = FollowCamera(client, video_cfg.camera, video_cfg.width, video_cfg.height, overview_target)
    targets = rec["camera_target"]
    recorded_camera = json.loads(str(rec["camera"])) if "camera" in rec else None
    if recorded_camera is not None and recorded_camera.get("smoothing_s") != video_cfg.camera.smoothing_s:
        targets = smooth_targets(rec["t"], rec["centroid"], video_cfg.camera.smoothing_s)
    obstacle_poses = rec.get("obstacle_poses")
    if obstacle_poses is not None and obstacle_poses.shape[1] != len(obstacle_ids):
        log.warning(
            "recorded %d obstacle poses but the rebuilt world has %d obstacles: obstacles stay where built",
            obstacle_poses.shape[1], len(obstacle_ids),
        )
        obstacle_poses = None
    sink = _FrameSink(source, video_cfg, out_path, controller)
    for k in range(len(rec["t"])):
        if sink.error is not None:
            break
        try:
            engine.set_pose(rec["base_position"][k].tolist(), rec["base_orientation"][k].tolist(), rec["joint_angles"][k])
            if obstacle_poses is not None and not np.isnan(obstacle_poses[k]).any():
                for body, pose in zip(obstacle_ids, obstacle_poses[k]):
                    client.resetBasePositionAndOrientation(body, pose[:3].tolist(), pose[3:].tolist())
            view = cam.view(targets[k])
        except Exception as exc:  # noqa: BLE001 - reported like a recording failure
            sink.fail(exc)
            break
        sink.emit(
            view, cam.projection, float(rec["t"][k]), float(rec["displacement_m"][k]),
            rec["lateral_modes"][k], rec["dorsal_modes"][k],
        )
    return sink.result(base)
