"""Video pieces that need no simulator: overlay drawing, streaming writers, frame schedule."""

from __future__ import annotations

import gc
import math
import threading
from pathlib import Path

import cv2
import numpy as np
import pytest

from harness.experiment.render import (
    EMPTY_SLOT_BGR,
    MODE_COLORS_BGR,
    OverlayLayout,
    draw_overlay,
    smooth_targets,
    smoothing_gain,
)
from harness.core.atomic import atomic_write_npz
from harness.experiment.video import (
    BackgroundWriter,
    FrameSchedule,
    VideoError,
    expected_frames,
    open_frame_writer,
    partial_path,
    video_path,
)

W, H = 320, 240


def _background() -> np.ndarray:
    rng = np.random.default_rng(7)
    return rng.integers(90, 160, size=(H, W, 3), dtype=np.uint8)


def _decode(path: Path) -> list[np.ndarray]:
    cap = cv2.VideoCapture(str(path))
    frames = []
    while True:
        ok, frame = cap.read()
        if not ok:
            break
        frames.append(frame)
    cap.release()
    return frames


def _synthetic(k: int) -> np.ndarray:
    frame = np.full((H, W, 3), 40, dtype=np.uint8)
    x = 10 + 9 * k
    cv2.rectangle(frame, (x, 60), (x + 40, 140), (30, 120, 220), thickness=-1)
    return frame


def _slot_centre(height: int, row: int, slot: int) -> tuple[int, int]:
    """Pixel (y, x) at the centre of a mode box, from the layout rules of draw_overlay."""
    lay = OverlayLayout.for_height(height)
    row_h = lay.box + lay.gap
    panel_top = height - lay.margin - 2 * row_h - lay.gap
    top = panel_top + lay.gap + row * row_h
    left = lay.margin + int(round(24 * lay.scale)) + slot * (lay.box + lay.gap)
    return top + lay.box // 2, left + lay.box // 2


# --------------------------------------------------------------------------------- overlay ---
def test_overlay_changes_pixels_in_place() -> None:
    frame = _background()
    before = frame.copy()
    out = draw_overlay(frame, 12.3, "DS", 0.42, np.array([0, 1, 2]), np.array([0, -1, 2]))
    assert out is frame
    changed = np.any(frame != before, axis=2)
    assert changed[: OverlayLayout.for_height(H).bar_h].mean() > 0.9  # the top bar
    assert changed.mean() < 0.25  # the scene stays visible


def test_overlay_box_colours_follow_modes() -> None:
    frame = _background()
    draw_overlay(frame, 0.0, "DS", 0.0, np.array([0, 1, 2]), np.array([2, -1, 1]))
    expect = [
        (0, 0, MODE_COLORS_BGR[0]),
        (0, 1, MODE_COLORS_BGR[1]),
        (0, 2, MODE_COLORS_BGR[2]),
        (1, 0, MODE_COLORS_BGR[2]),
        (1, 2, MODE_COLORS_BGR[1]),
    ]
    for row, slot, colour in expect:
        y, x = _slot_centre(H, row, slot)
        assert tuple(int(v) for v in frame[y, x]) == colour, (row, slot)
    y, x = _slot_centre(H, 1, 1)  # empty slot: outline only, dark inside
    assert tuple(int(v) for v in frame[y, x]) != EMPTY_SLOT_BGR
    assert int(frame[y, x].max()) < 60


def test_overlay_differs_by_mode_time_and_displacement() -> None:
    def drawn(t: float, disp: float, lateral: list[int]) -> np.ndarray:
        return draw_overlay(_background(), t, "DS", disp, np.array(lateral), np.array([0, 0, 0]))

    base = drawn(1.0, 0.1, [0, 0, 0])
    for other in (drawn(1.0, 0.1, [0, 1, 0]), drawn(1.0, 0.1, [0, 2, 0]), drawn(1.0, 0.1, [0, -1, 0]),
                  drawn(2.0, 0.1, [0, 0, 0]), drawn(1.0, 0.5, [0, 0, 0])):
        assert np.any(other != base)
    pdc, ndc = drawn(1.0, 0.1, [1, 1, 1]), drawn(1.0, 0.1, [2, 2, 2])
    assert np.any(pdc != ndc)


@pytest.mark.parametrize("size", [(320, 240), (640, 480), (160, 120)])
def test_overlay_fits_any_size(size: tuple[int, int]) -> None:
    w, h = size
    frame = np.zeros((h, w, 3), dtype=np.uint8)
    draw_overlay(frame, 119.9, "NDC", 12.34, np.array([0, 1, 2, -1]), np.array([2, 2, 2]))
    assert frame.any()
    y, x = _slot_centre(h, 0, 1)
    assert tuple(int(v) for v in frame[y, x]) == MODE_COLORS_BGR[1]


# ---------------------------------------------------------------------------------- writers ---
@pytest.mark.parametrize("fmt", ["mp4", "webm"])
def test_video_writer_frame_count_and_size(tmp_path: Path, fmt: str) -> None:
    n = 17
    path = video_path(tmp_path, "video", fmt)
    writer = open_frame_writer(path, fmt, 10.0, W, H)
    for k in range(n):
        writer.write(_synthetic(k))
    writer.close()
    assert path.suffix == f".{fmt}"
    frames = _decode(path)
    assert len(frames) == n
    assert frames[0].shape == (H, W, 3)
    assert np.abs(frames[-1].astype(int) - frames[0].astype(int)).mean() > 1.0


@pytest.mark.parametrize("fmt", ["mp4", "webm"])
def test_opening_a_writer_prints_nothing_and_stderr_comes_back(tmp_path: Path, capfd, fmt: str) -> None:
    # OpenCV's FFmpeg backend prints a harmless tag warning when it opens VP8 in WebM
    writer = open_frame_writer(video_path(tmp_path, "video", fmt), fmt, 10.0, W, H)
    writer.write(_synthetic(0))
    writer.close()
    import os

    os.write(2, b"after\n")
    out, err = capfd.readouterr()
    assert (out, err) == ("", "after\n")


def test_png_writer_writes_numbered_files(tmp_path: Path) -> None:
    path = video_path(tmp_path, "video", "png")
    writer = open_frame_writer(path, "png", 10.0, W, H)
    for k in range(5):
        writer.write(_synthetic(k))
    writer.close()
    files = sorted(path.glob("*.png"))
    assert [f.name for f in files] == [f"frame_{k:06d}.png" for k in range(5)]
    assert np.array_equal(cv2.imread(str(files[3])), _synthetic(3))


def test_writer_rejects_a_wrong_frame_size(tmp_path: Path) -> None:
    writer = open_frame_writer(tmp_path / "v.mp4", "mp4", 10.0, W, H)
    with pytest.raises(VideoError, match="expects 320x240"):
        writer.write(np.zeros((100, 100, 3), dtype=np.uint8))
    writer.close()


def test_unknown_format_and_unopenable_file_raise_clearly(tmp_path: Path) -> None:
    with pytest.raises(VideoError, match="unknown video format"):
        open_frame_writer(tmp_path / "v.avi", "avi", 10.0, W, H)
    blocker = tmp_path / "not_a_dir"
    blocker.write_text("x")
    with pytest.raises(VideoError, match="cannot create the video folder"):
        open_frame_writer(blocker / "v.mp4", "mp4", 10.0, W, H)
    (tmp_path / "taken.mp4").mkdir()
    with pytest.raises(VideoError, match="cannot open a 'mp4v' encoder"):
        open_frame_writer(tmp_path / "taken.mp4", "mp4", 10.0, W, H)


def test_background_writer_streams_all_frames(tmp_path: Path) -> None:
    path = tmp_path / "v.mp4"
    writer = BackgroundWriter(open_frame_writer(path, "mp4", 10.0, W, H), W, H, depth=2)
    for k in range(12):
        buffer = writer.acquire()
        buffer[...] = _synthetic(k)
        writer.submit(buffer)
    writer.close()
    assert writer.frames == 12
    assert len(_decode(path)) == 12


class _FailingWriter:
    def __init__(self, path: Path, fail_at: int) -> None:
        self.path = path
        self.frames = 0
        self.fail_at = fail_at

    def write(self, frame: np.ndarray) -> None:
        if self.frames == self.fail_at:
            raise OSError("disk full")
        self.frames += 1

    def close(self) -> None:
        return None


def test_background_writer_reports_worker_errors(tmp_path: Path) -> None:
    writer = BackgroundWriter(_FailingWriter(tmp_path / "x", fail_at=2), W, H, depth=1)
    with pytest.raises(OSError, match="disk full"):
        for _ in range(10):
            writer.submit(writer.acquire())
        writer.close()
    assert writer.frames == 2


@pytest.mark.parametrize("fmt", ["webm", "mp4", "png"])
def test_video_appears_under_its_name_only_when_closed(tmp_path: Path, fmt: str) -> None:
    path = video_path(tmp_path, "video", fmt)
    writer = open_frame_writer(path, fmt, 10.0, W, H)
    for k in range(6):
        writer.write(_synthetic(k))
    assert not path.exists() and partial_path(path).exists()
    writer.close()
    writer.close()  # idempotent
    assert path.exists() and not partial_path(path).exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == [path.name]
    frames = sorted(path.glob("*.png")) if fmt == "png" else _decode(path)
    assert len(frames) == 6


def test_partial_name_keeps_the_container_suffix(tmp_path: Path) -> None:
    assert partial_path(tmp_path / "video.webm").name == ".video.partial.webm"
    assert partial_path(tmp_path / "video").name == ".video.partial"


@pytest.mark.parametrize("fmt", ["webm", "png"])
def test_interrupted_writer_leaves_no_video(tmp_path: Path, fmt: str) -> None:
    """Ctrl-C mid-video: the writer is dropped unclosed; neither the final nor the temporary name remains."""
    path = video_path(tmp_path, "video", fmt)

    def record() -> None:
        writer = BackgroundWriter(open_frame_writer(path, fmt, 10.0, W, H), W, H)
        for k in range(8):
            buffer = writer.acquire()
            buffer[...] = _synthetic(k)
            writer.submit(buffer)
            if k == 4:
                raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        record()
    gc.collect()
    for _ in range(200):  # the encoder thread drops the writer once it has drained its queue
        if not partial_path(path).exists():
            break
        threading.Event().wait(0.01)
    assert list(tmp_path.iterdir()) == []


def test_discarded_writer_keeps_the_previous_video(tmp_path: Path) -> None:
    path = video_path(tmp_path, "video", "webm")
    first = open_frame_writer(path, "webm", 10.0, W, H)
    for k in range(3):
        first.write(_synthetic(k))
    first.close()
    again = BackgroundWriter(open_frame_writer(path, "webm", 10.0, W, H), W, H)
    for k in range(5):
        buffer = again.acquire()
        buffer[...] = _synthetic(k)
        again.submit(buffer)
    again.discard()
    again.close()  # nothing left to publish
    assert sorted(p.name for p in tmp_path.iterdir()) == ["video.webm"]
    assert len(_decode(path)) == 3


def test_no_frames_no_file(tmp_path: Path) -> None:
    path = video_path(tmp_path, "video", "webm")
    open_frame_writer(path, "webm", 10.0, W, H).close()
    assert list(tmp_path.iterdir()) == []


def test_atomic_npz_leaves_no_temp_file(tmp_path: Path) -> None:
    target = tmp_path / "frames.npz"
    atomic_write_npz(target, {"t": np.arange(3.0)}, compress=False)
    atomic_write_npz(target, {"t": np.arange(4.0)}, compress=False)
    assert [p.name for p in tmp_path.iterdir()] == ["frames.npz"]
    with np.load(target) as data:
        assert data["t"].shape == (4,)


# --------------------------------------------------------------------------------- schedule ---
@pytest.mark.parametrize(
    "duration, fps, dt", [(2.0, 10.0, 1 / 240), (3.0, 10.0, 1 / 60), (1.0, 24.0, 1 / 240), (5.0, 7.0, 1 / 50)]
)
def test_schedule_takes_duration_times_fps_plus_one(duration: float, fps: float, dt: float) -> None:
    schedule = FrameSchedule(fps)
    taken = []
    for k in range(int(round(duration / dt)) + 1):
        t = k * dt
        if schedule.due(t):
            schedule.advance(t)
            taken.append(t)
    assert taken[0] == 0.0
    assert abs(len(taken) - (duration * fps + 1)) <= 1
    assert len(taken) == expected_frames(duration, fps)
    # Frame k is taken at the first step with t >= k / fps.
    for k, t in enumerate(taken):
        assert k / fps - 1e-6 <= t < k / fps + dt + 1e-9


def test_schedule_coarser_than_frame_period_does_not_fall_behind() -> None:
    schedule = FrameSchedule(30.0)
    taken = 0
    for k in range(11):
        t = k * 0.1
        if schedule.due(t):
            schedule.advance(t)
            taken += 1
    assert taken == 11
    assert not schedule.due(1.0 + 0.01)


# ---------------------------------------------------------------------------------- camera ---
def test_smoothing_is_a_first_order_low_pass() -> None:
    assert smoothing_gain(0.1, 0.0) == 1.0
    assert smoothing_gain(1.0, 1.0) == pytest.approx(1 - math.exp(-1))
    times = np.arange(0.0, 5.01, 0.1)
    centroids = np.zeros((len(times), 3))
    centroids[1:, 0] = 1.0  # unit step after the first frame
    targets = smooth_targets(times, centroids, 1.0)
    assert targets[0, 0] == 0.0
    # The step is seen from the second frame on, and each update covers the interval before it:
    # one time constant later (frame 10) the target covers 1 - 1/e of the step.
    assert targets[10, 0] == pytest.approx(1 - math.exp(-1.0), abs=1e-9)
    assert np.all(np.diff(targets[:, 0]) >= 0)
    assert np.array_equal(smooth_targets(times, centroids, 0.0), centroids)


@pytest.mark.parametrize(
    "choice, moving, pybullet_renderer, opengl, warn, has_reason",
    [
        ("auto", False, "tiny", True, False, False),
        ("auto", True, "tiny", False, False, True),
        ("gl", False, "tiny", True, True, False),
        ("gl", True, "tiny", False, True, True),
        ("tiny", False, "tiny", False, False, False),
        ("tiny", True, "tiny", False, False, False),
        ("egl", False, "egl", False, True, False),
        ("egl", True, "egl", False, True, False),
    ],
)
def test_the_renderer_is_decided_in_one_table(choice, moving, pybullet_renderer, opengl, warn, has_reason):
    from harness.core.bullet import plan_renderer

    plan = plan_renderer(choice, moving)
    assert (plan.pybullet, plan.opengl, plan.warn, plan.reason is not None) == (pybullet_renderer, opengl, warn, has_reason)


def test_an_unknown_renderer_is_refused():
    from harness.core.bullet import plan_renderer

    with pytest.raises(ValueError, match="unknown video.renderer"):
        plan_renderer("vulkan", False)
