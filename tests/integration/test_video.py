"""Video recording and re-rendering with PyBullet: a short snake scene, ~2 s at 10 fps, 320x240."""

from __future__ import annotations

import json
import logging
from pathlib import Path
from typing import Callable, Sequence

import cv2
import numpy as np
import pybullet
import pytest

from harness.config.load import dump_resolved
from harness.config.schema import CameraConfig, ExperimentConfig, FlatWorld, PegArrayWorld, SnakeConfig, VideoConfig
from harness.core.errors import HarnessError
from harness.commands.rerender import render_trial
from harness.core.bullet import prepare_renderer
from harness.experiment.render import FrameRenderer, FollowCamera, smooth_targets
from harness.experiment.video import RECORDS_FILE, VideoRecorder, expected_frames, load_frame_records
from harness.robot.snake import Snake
from harness.robot.urdf import write_snake_urdf
from harness.core.bullet import new_client

pytestmark = pytest.mark.sim

RATE_HZ = 240.0
DURATION_S = 2.0
LATERAL = np.array([0, 1, 2])
DORSAL = np.array([2, -1, 0])


# ---------------------------------------------------------------------------------- helpers ---
def _hand_scene(client, urdf_dir: Path) -> tuple[Snake, list[int]]:
    """Ground plane with a visual box, three boxes, the snake lying flat near the origin."""
    half_t = 0.005
    ground_visual = client.createVisualShape(
        pybullet.GEOM_BOX, halfExtents=[6, 6, half_t], visualFramePosition=[0, 0, -half_t], rgbaColor=[0.6, 0.6, 0.5, 1]
    )
    client.createMultiBody(0, client.createCollisionShape(pybullet.GEOM_PLANE), ground_visual)
    boxes = []
    for i in range(3):
        visual = client.createVisualShape(pybullet.GEOM_BOX, halfExtents=[0.06] * 3, rgbaColor=[0.35, 0.38, 0.45, 1])
        collision = client.createCollisionShape(pybullet.GEOM_BOX, halfExtents=[0.06] * 3)
        boxes.append(client.createMultiBody(0, collision, visual, basePosition=[0.35 * i - 0.35, 0.45, 0.06]))
    cfg = SnakeConfig()
    snake = Snake.spawn(client, cfg, write_snake_urdf(cfg, urdf_dir), (-0.5, 0.0, cfg.diameter_m / 2 + 0.003), 0.0)
    return snake, boxes


def _run(
    client,
    snake: Snake,
    recorder: VideoRecorder,
    duration_s: float = DURATION_S,
    obstacle_ids: Sequence[int] = (),
    record_obstacles: bool = False,
    before_capture: Callable[[float], None] | None = None,
) -> None:
    """Serpenoid position commands on the lateral joints; a frame whenever one is due."""
    dt = 1.0 / RATE_HZ
    s = np.arange(snake.n_joints) / (snake.n_joints - 1)
    lateral = (np.arange(snake.n_joints) % 2 == 0).astype(float)
    start = snake.centroid()
    for k in range(int(round(duration_s / dt)) + 1):
        t = k * dt
        if recorder.due(t):
            if before_capture is not None:
                before_capture(t)
            centroid = snake.centroid()
            disp = float(np.linalg.norm(centroid[:2] - start[:2]))
            modes = LATERAL if k % 2 == 0 else LATERAL[::-1]
            recorder.capture(t, snake, centroid, disp, modes, DORSAL, list(obstacle_ids), record_obstacles)
        q = 0.6 * np.sin(3 * np.pi * s - 4.0 * t) * lateral
        client.setJointMotorControlArray(
            snake.body_id, snake.joint_indices, pybullet.POSITION_CONTROL,
            targetPositions=q.tolist(), forces=[7.0] * snake.n_joints,
        )
        client.stepSimulation()


def _decode(path: Path) -> list[np.ndarray]:
    if path.is_dir():
        return [cv2.imread(str(p)) for p in sorted(path.glob("frame_*.png"))]
    cap = cv2.VideoCapture(str(path))
    frames = []
    while True:
        ok, frame = cap.read()
        if not ok:
            break
        frames.append(frame)
    cap.release()
    return frames


def _orange_pixels(frame: np.ndarray) -> np.ndarray:
    """Mask of the snake's module colour (rgba 0.85 0.35 0.1), shaded, in a BGR frame."""
    b, g, r = (frame[..., i].astype(int) for i in range(3))
    return (r > 110) & (r - b > 70) & (r - g > 40)


def _scene_region(frame: np.ndarray) -> np.ndarray:
    """The frame without the overlay's top bar and bottom rows."""
    h = frame.shape[0]
    return frame[h // 10 : h - h // 6]


@pytest.fixture
def scene(tmp_path: Path):
    client = new_client(RATE_HZ)
    renderer = prepare_renderer(client, VideoConfig())
    snake, boxes = _hand_scene(client, tmp_path / "urdf")
    yield client, renderer, snake, boxes
    client.disconnect()


# ---------------------------------------------------------------------------------- recording ---
def test_default_webm_recording_decodes_with_the_expected_frames(scene, tmp_path: Path) -> None:
    client, renderer, snake, _ = scene
    cfg = VideoConfig()
    trial_dir = tmp_path / "trial"
    rec = VideoRecorder(client, cfg, trial_dir, renderer, "DS", overview_target=(0.0, 0.0, 0.0))
    _run(client, snake, rec)
    result = rec.close()
    assert result["status"] == "ok", result
    assert result["error"] is None and result["renderer"] == "tiny" and result["file"] == "video.webm"
    n = expected_frames(DURATION_S, cfg.fps)
    assert abs(result["frames"] - (DURATION_S * cfg.fps + 1)) <= 1 and result["frames"] == n
    assert result["ms_per_frame"] > 0

    frames = _decode(trial_dir / "video.webm")
    assert abs(len(frames) - n) <= 1
    assert all(f.shape == (cfg.height, cfg.width, 3) for f in frames)
    assert min(float(f.std()) for f in frames) > 10.0
    scene_first, scene_last = _scene_region(frames[0]).astype(int), _scene_region(frames[-1]).astype(int)
    assert np.abs(scene_last - scene_first).mean() > 1.0
    regions = [_scene_region(f).astype(int) for f in frames]
    diffs = [np.abs(b - a).mean() for a, b in zip(regions, regions[1:])]
    assert np.mean(np.array(diffs) > 0.2) > 0.8  # the snake moves in nearly every frame

    # The follow camera keeps the robot in the centre of the image.
    h, w = cfg.height, cfg.width
    centre = slice(h // 4, 3 * h // 4), slice(w // 4, 3 * w // 4)
    assert all(_orange_pixels(f[centre]).sum() > 100 for f in frames)


def test_the_orange_is_the_snake(scene, tmp_path: Path) -> None:
    client, renderer, snake, _ = scene
    cfg = VideoConfig(overlay=False)
    cam = FollowCamera(client, cfg.camera, cfg.width, cfg.height)
    view = cam.view(cam.follow(0.0, snake.centroid()))
    frame_renderer = FrameRenderer(client, renderer, cfg.width, cfg.height)
    with_snake = frame_renderer.render(view, cam.projection).copy()
    client.removeBody(snake.body_id)
    without = frame_renderer.render(view, cam.projection)
    assert _orange_pixels(with_snake).sum() > 300
    assert _orange_pixels(without).sum() == 0


def test_frame_records_hold_what_re_rendering_needs(scene, tmp_path: Path) -> None:
    client, renderer, snake, boxes = scene
    cfg = VideoConfig()
    rec = VideoRecorder(client, cfg, tmp_path / "trial", renderer, "NC", overview_target=(1.0, 2.0, 0.0))
    _run(client, snake, rec, duration_s=1.0, obstacle_ids=boxes, record_obstacles=True)
    result = rec.close()
    assert result["records"] == RECORDS_FILE
    data = load_frame_records(tmp_path / "trial" / RECORDS_FILE)
    n = result["frames"]
    assert data["t"].shape == (n,) and data["t"][0] == 0.0
    assert np.allclose(np.diff(data["t"]), 0.1, atol=1.0 / RATE_HZ)
    assert data["base_position"].shape == (n, 3) and data["base_orientation"].shape == (n, 4)
    assert data["joint_angles"].shape == (n, snake.n_joints)
    assert np.ptp(data["joint_angles"], axis=0).max() > 0.1
    assert data["lateral_modes"].shape == (n, 3) and data["dorsal_modes"].tolist()[0] == DORSAL.tolist()
    assert data["lateral_modes"].dtype == np.int8
    assert data["obstacle_poses"].shape == (n, len(boxes), 7)
    assert data["obstacle_ids"].tolist() == boxes
    assert str(data["controller"]) == "NC" and data["overview_target"].tolist() == [1.0, 2.0, 0.0]
    assert np.allclose(data["camera_target"], smooth_targets(data["t"], data["centroid"], cfg.camera.smoothing_s))
    assert not list((tmp_path / "trial").glob("*.tmp"))


@pytest.mark.parametrize("fmt", ["mp4", "png"])
def test_mp4_and_png_formats(scene, tmp_path: Path, fmt: str) -> None:
    client, renderer, snake, _ = scene
    cfg = VideoConfig(format=fmt)
    trial_dir = tmp_path / "trial"
    rec = VideoRecorder(client, cfg, trial_dir, renderer, "PDC")
    _run(client, snake, rec)
    result = rec.close()
    assert result["status"] == "ok", result
    expected_name = "video.mp4" if fmt == "mp4" else "video"
    assert result["file"] == expected_name
    frames = _decode(trial_dir / expected_name)
    assert abs(len(frames) - expected_frames(DURATION_S, cfg.fps)) <= 1
    assert frames[0].shape == (cfg.height, cfg.width, 3)
    assert min(float(f.std()) for f in frames) > 10.0


def test_overview_camera_looks_at_the_given_point(scene, tmp_path: Path) -> None:
    client, renderer, snake, _ = scene
    follow_cfg = VideoConfig()
    overview_cfg = VideoConfig(camera=CameraConfig(overview=True, overview_distance_m=5.0))
    results = {}
    for name, cfg in (("follow", follow_cfg), ("overview", overview_cfg)):
        rec = VideoRecorder(client, cfg, tmp_path / name, renderer, "DS", overview_target=(0.0, 0.0, 0.0))
        rec.capture(0.0, snake, snake.centroid(), 0.0, LATERAL, DORSAL)
        results[name] = rec.close()
        assert results[name]["status"] == "ok"
    follow = _decode(tmp_path / "follow" / "video.webm")[0]
    overview = _decode(tmp_path / "overview" / "video.webm")[0]
    # Seen from farther away, the snake covers fewer pixels.
    assert 0 < _orange_pixels(overview).sum() < 0.5 * _orange_pixels(follow).sum()


# ---------------------------------------------------------------------------------- failures ---
def test_renderer_failure_is_reported_not_raised(
    scene, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, caplog: pytest.LogCaptureFixture
) -> None:
    client, renderer, snake, _ = scene
    real = client.getCameraImage
    calls = {"n": 0}

    def flaky(*args, **kwargs):
        calls["n"] += 1
        if calls["n"] >= 5:
            raise RuntimeError("renderer exploded")
        return real(*args, **kwargs)

    monkeypatch.setattr(client, "getCameraImage", flaky)
    trial_dir = tmp_path / "trial"
    rec = VideoRecorder(client, VideoConfig(), trial_dir, renderer, "DS")
    with caplog.at_level(logging.WARNING, logger="harness.experiment.video"):
        _run(client, snake, rec)
        result = rec.close()
    assert result["status"] == "failed"
    assert "RuntimeError: renderer exploded" in result["error"]
    assert result["frames"] == 4
    assert calls["n"] == 5  # no rendering after the failure
    assert len([r for r in caplog.records if r.levelno == logging.WARNING]) == 1
    data = load_frame_records(trial_dir / RECORDS_FILE)
    assert len(data["t"]) == expected_frames(DURATION_S, 10.0)  # poses still recorded
    assert len(_decode(trial_dir / "video.webm")) == 4  # the frames before the failure, as a complete file
    assert rec.close() is result


def test_encoder_that_cannot_open_is_reported(scene, tmp_path: Path) -> None:
    client, renderer, snake, _ = scene
    trial_dir = tmp_path / "trial"
    (trial_dir / "video.webm").mkdir(parents=True)  # a folder where the file should go
    rec = VideoRecorder(client, VideoConfig(), trial_dir, renderer, "DS")
    _run(client, snake, rec, duration_s=0.5)
    result = rec.close()
    assert result["status"] == "failed" and result["file"] is None and result["frames"] == 0
    assert "cannot open a 'VP80' encoder" in result["error"]
    assert (trial_dir / RECORDS_FILE).exists()


def test_egl_after_bodies_falls_back_with_one_warning(scene, caplog: pytest.LogCaptureFixture) -> None:
    client = scene[0]
    with caplog.at_level(logging.WARNING, logger="harness.experiment.render"):
        assert prepare_renderer(client, VideoConfig(renderer="egl")) == "tiny"
    warnings = [r for r in caplog.records if r.levelno == logging.WARNING]
    assert len(warnings) == 1 and "already has" in warnings[0].getMessage()


def test_egl_on_a_fresh_client_renders_or_falls_back(tmp_path: Path) -> None:
    client = new_client(RATE_HZ)
    try:
        renderer = prepare_renderer(client, VideoConfig(renderer="egl"))
        assert renderer in ("egl", "tiny")
        snake, _ = _hand_scene(client, tmp_path / "urdf")
        rec = VideoRecorder(client, VideoConfig(renderer="egl"), tmp_path / "trial", renderer, "DS")
        rec.capture(0.0, snake, snake.centroid(), 0.0, LATERAL, DORSAL)
        result = rec.close()
        assert result["status"] == "ok" and result["renderer"] == renderer
        frame = _decode(tmp_path / "trial" / "video.webm")[0]
        assert frame.std() > 10.0 and _orange_pixels(frame).sum() > 100
    finally:
        client.disconnect()


# -------------------------------------------------------------------------------- re-render ---
def _fake_experiment(tmp_path: Path, cfg: ExperimentConfig, world_seed: int) -> Path:
    exp = tmp_path / "exp"
    trial_dir = exp / "trials" / "DS_pose0_rep0"
    trial_dir.mkdir(parents=True)
    (exp / "config.resolved.yaml").write_text(dump_resolved(cfg), encoding="utf-8")
    (trial_dir / "trial.json").write_text(json.dumps({"controller": "DS", "world_seed": world_seed}), encoding="utf-8")
    return trial_dir


def _record_trial(
    cfg: ExperimentConfig, world_seed: int, trial_dir: Path, move_obstacle: bool = False
) -> tuple[dict, list[int]]:
    """Record a trial the way the trial loop does: world from build_world, snake from its URDF."""
    from harness.worlds import build_world, default_cache_dir

    client = new_client(cfg.trial.physics_rate_hz)
    try:
        renderer = prepare_renderer(client, cfg.video)
        world = build_world(client, cfg.world, world_seed, default_cache_dir())
        urdf = write_snake_urdf(cfg.snake, default_cache_dir() / "urdf")
        snake = Snake.spawn(client, cfg.snake, urdf, (0.0, 0.0, cfg.snake.diameter_m / 2 + 0.003), 0.3)
        rec = VideoRecorder(client, cfg.video, trial_dir, renderer, "DS")

        def push_peg(t: float) -> None:
            # A "loose" obstacle: one tile of pegs moves next to the robot, so re-rendering needs
            # its poses.
            centroid = snake.centroid()
            pos = [centroid[0] + 0.15 + 0.1 * t, centroid[1] + 0.1, cfg.world.height_m / 2]
            client.resetBasePositionAndOrientation(world.obstacle_ids[0], pos, [0, 0, 0, 1])

        _run(
            client, snake, rec, obstacle_ids=world.obstacle_ids, record_obstacles=move_obstacle,
            before_capture=push_peg if move_obstacle else None,
        )
        return rec.close(), world.obstacle_ids
    finally:
        client.disconnect()


def _mean_abs_diff(a: list[np.ndarray], b: list[np.ndarray]) -> float:
    return float(np.mean([np.abs(x.astype(int) - y.astype(int)).mean() for x, y in zip(a, b)]))


def test_render_trial_reproduces_the_recording(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("HARNESS_CACHE_DIR", str(tmp_path / "cache"))
    cfg = ExperimentConfig(world=FlatWorld())
    trial_dir = _fake_experiment(tmp_path, cfg, world_seed=11)
    original, _ = _record_trial(cfg, 11, trial_dir)
    assert original["status"] == "ok"

    result = render_trial(trial_dir)
    assert result["status"] == "ok", result
    assert result["file"] == "render.webm" and result["frames"] == original["frames"]
    first, again = _decode(trial_dir / "video.webm"), _decode(trial_dir / "render.webm")
    assert len(again) == len(first)
    assert _mean_abs_diff(first, again) < 0.05  # identical scene and camera: (nearly) identical pixels

    small = render_trial(trial_dir, size=(160, 120), fmt="png", out=tmp_path / "small")
    assert small["status"] == "ok" and small["frames"] == original["frames"]
    pngs = _decode(tmp_path / "small")
    assert len(pngs) == original["frames"] and pngs[0].shape == (120, 160, 3)

    far = render_trial(trial_dir, camera=CameraConfig(distance_m=4.0), out=tmp_path / "far.webm")
    assert far["status"] == "ok" and far["frames"] == original["frames"]
    far_frames = _decode(tmp_path / "far.webm")
    assert len(far_frames) == len(first)
    assert _orange_pixels(far_frames[0]).sum() < 0.5 * _orange_pixels(first[0]).sum()


def test_render_trial_restores_recorded_obstacle_poses(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("HARNESS_CACHE_DIR", str(tmp_path / "cache"))
    # 27 pegs in several static tiles (harness.worlds.tiles); the first tile is moved as a whole.
    world = PegArrayWorld(region_m=[3.0, 3.0], density_per_m2=3.0, min_spacing_m=0.4)
    cfg = ExperimentConfig(world=world)
    trial_dir = _fake_experiment(tmp_path, cfg, world_seed=4)
    original, obstacles = _record_trial(cfg, 4, trial_dir, move_obstacle=True)
    assert original["status"] == "ok" and len(obstacles) > 1
    result = render_trial(trial_dir)
    assert result["status"] == "ok" and result["frames"] == original["frames"]
    first, again = _decode(trial_dir / "video.webm"), _decode(trial_dir / "render.webm")
    assert _mean_abs_diff(first, again) < 0.05  # identical scene and camera: (nearly) identical pixels


def test_render_trial_input_errors(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("HARNESS_CACHE_DIR", str(tmp_path / "cache"))
    with pytest.raises(HarnessError, match="no such trial folder"):
        render_trial(tmp_path / "nope")
    cfg = ExperimentConfig(world=FlatWorld())
    trial_dir = _fake_experiment(tmp_path, cfg, world_seed=0)
    with pytest.raises(HarnessError, match="frames.npz: missing frame records"):
        render_trial(trial_dir)
    np.savez(trial_dir / RECORDS_FILE, t=np.zeros(1))
    with pytest.raises(HarnessError, match="incomplete frame records"):
        render_trial(trial_dir)
    (trial_dir / "trial.json").unlink()
    with pytest.raises(HarnessError, match="trial.json: missing trial record"):
        render_trial(trial_dir)
    (trial_dir / "trial.json").write_text("{}", encoding="utf-8")
    (trial_dir.parent.parent / "config.resolved.yaml").unlink()
    with pytest.raises(HarnessError, match="config.resolved.yaml: missing resolved experiment config") as err:
        render_trial(trial_dir)
    assert "\n" not in str(err.value)


def test_render_cli_uses_the_given_cache_dir(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """`harness render TRIAL --cache-dir DIR` builds the world from DIR, not the default cache."""
    from harness.commands.cli import main
    from harness.config.schema import RockPileWorld
    from harness.worlds.cache import world_key

    default, given = tmp_path / "default-cache", tmp_path / "given-cache"
    monkeypatch.setenv("HARNESS_CACHE_DIR", str(default))
    world = RockPileWorld(rocks=12, region_m=[0.8, 0.8], settle_time_cap_s=20.0)
    cfg = ExperimentConfig(world=world)
    trial_dir = _fake_experiment(tmp_path, cfg, world_seed=5)
    recorded, _ = _record_trial(cfg, 5, trial_dir)
    assert recorded["status"] == "ok"
    key = world_key(world, 5)
    assert (default / "worlds" / key).is_dir() and not given.exists()

    assert main(["--cache-dir", str(given), "render", str(trial_dir), "--format", "png", "--out", str(tmp_path / "frames")]) == 0
    assert (given / "worlds" / key / "recipe.json").is_file(), "the world was not built in --cache-dir"
    assert (given / "urdf").is_dir()


@pytest.mark.parametrize("available", [True, False], ids=["gl", "fallback"])
def test_auto_renderer_is_chosen_and_recorded(tmp_path: Path, monkeypatch: pytest.MonkeyPatch, available: bool) -> None:
    """video.renderer=auto draws with the OpenGL renderer when an EGL context can be made and
    falls back to TinyRenderer otherwise; the renderer used is what the trial records."""
    import os

    from harness.core.seeds import trial_seeds
    from harness.experiment import render as render_module
    from harness.experiment.glrender import RendererUnavailable
    from harness.experiment.video import VideoObserver
    from harness.sim.trial import run_trial

    if not available:
        def unavailable(*args, **kwargs):
            raise RendererUnavailable("no EGL here (test)")

        monkeypatch.setattr(render_module, "GLRenderer", unavailable)
    elif os.environ.get("CI") != "true":
        try:
            render_module.GLRenderer(16, 16).close()
        except RendererUnavailable as exc:
            pytest.skip(f"no EGL context on this machine: {exc}")
    monkeypatch.setenv("HARNESS_CACHE_DIR", str(tmp_path / "cache"))
    cfg = ExperimentConfig(world=FlatWorld(), video=VideoConfig(enabled=True, fps=5.0, renderer="auto"))
    observer = VideoObserver(cfg.video, tmp_path / "trial")
    result = run_trial(cfg, "NC", 0, trial_seeds(cfg.seed, None, 0, 0), (0.0, 0.0), tmp_path / "cache", observer=observer, duration_s=1.0)
    assert result.video["status"] == "ok", result.video
    assert result.video["renderer"] == ("gl" if available else "tiny")
    assert result.video["frames"] == expected_frames(1.0, 5.0)
    with np.load(tmp_path / "trial" / RECORDS_FILE) as records:
        assert str(records["renderer"]) == result.video["renderer"]
