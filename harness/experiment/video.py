"""Video of a trial: frame schedule, streaming encoders, the in-trial recorder, and re-rendering.

- `FrameSchedule`: frame k is due at simulated time t >= k / fps, the first at t = 0.
- `open_frame_writer`: streams BGR frames to `webm` (VP8, plays in browsers), `mp4` (fourcc
  mp4v, plays in desktop players, not in browsers) or `png` (a folder of numbered frames), one
  frame at a time; nothing holds the whole video in memory. A writer writes under a temporary
  name in the same folder (`.video.partial.webm`, `.video.partial/`) and moves it onto the final
  name only in `close`; a writer dropped unclosed (Ctrl-C, a crash) removes its temporary file, so
  a final name never holds half a video.
- `BackgroundWriter`: runs a writer on one worker thread (OpenCV releases the GIL while it
  encodes), so encoding overlaps the simulation instead of adding to the frame's cost.
- `VideoRecorder`: used by the trial loop. Each `capture` renders, draws the overlay, queues the
  frame for encoding, and records the state needed to re-render it (poses, camera target,
  overlay values).
  Rendering and encoding errors never escape: the video is marked failed, rendering stops, and
  recording goes on. `close` writes the records to `frames.npz` (atomically) and finalises.
- `VideoObserver`: the recorder as the trial's observer (built by the caller, handed to the trial).
  Re-rendering a finished trial is `harness.commands.rerender`.

Records in `frames.npz` (n frames; S_lat, S_dor window slots; J joints; K obstacles):
    t (n,) [s], centroid (n, 3) [m], camera_target (n, 3) [m] (after smoothing),
    base_position (n, 3) [m], base_orientation (n, 4) (x, y, z, w), joint_angles (n, J) [rad],
    displacement_m (n,) [m], lateral_modes (n, S_lat), dorsal_modes (n, S_dor) (int8 mode codes,
    -1 = empty slot), and, when obstacles were recorded, obstacle_ids (K,) and
    obstacle_poses (n, K, 7) (position [m] + quaternion; NaN where a frame did not record them).
    Metadata: controller, renderer, width, height, fps, camera (JSON of the CameraConfig),
    overview_target (3,) [m].
"""

from __future__ import annotations

import json
import logging
import multiprocessing as mp
import math
import os
import queue
import shutil
import threading
import time
import contextlib
import weakref
from pathlib import Path
from typing import Any, Iterator, Protocol, Sequence

import cv2
import numpy as np

from harness.config.schema import VideoConfig
from harness.core.atomic import atomic_write_npz
from harness.core.errors import HarnessError
from harness.experiment.render import FollowCamera, FrameRenderer, FrameSource, draw_overlay, frame_source
from harness.worlds.build import GROUND_VISUAL_MARGIN_M
from harness.robot.snake import Snake

log = logging.getLogger(__name__)

FORMAT_EXTENSIONS = {"mp4": ".mp4", "webm": ".webm", "png": ""}
"""File suffix per format; png writes a folder."""
FORMAT_FOURCC = {"mp4": "mp4v", "webm": "VP80"}
RECORDS_FILE = "frames.npz"
REQUIRED_RECORDS = (
    "t", "centroid", "camera_target", "base_position", "base_orientation", "joint_angles",
    "displacement_m", "lateral_modes", "dorsal_modes",
)
"""Arrays every `frames.npz` holds; the others (obstacles, metadata) are optional."""
VIDEO_STEM = "video"
RENDER_STEM = "render"
SCHEDULE_TOLERANCE_S = 1e-6
"""A frame due at k / fps is taken at t >= k / fps - this, absorbing float drift of t [s]."""
PNG_COMPRESSION = 1
"""zlib level of PNG frames (1 = fast) [-]."""


class VideoError(HarnessError):
    """A video cannot be written (encoder missing, folder not writable, ...)."""


# -------------------------------------------------------------------------------- schedule ---
class FrameSchedule:
    """Frame k is due at simulated time t >= k / fps [s]; the first frame at t = 0.

    After a frame is taken at t, the next due frame is the first k with k / fps > t, so a loop
    coarser than the frame period takes one frame per step instead of falling behind.
    """

    def __init__(self, fps: float) -> None:
        if fps <= 0:
            raise ValueError(f"fps must be > 0 (got {fps})")
        self.fps = float(fps)
        self.next_index = 0

    def due(self, t: float) -> bool:
        return t >= self.next_index / self.fps - SCHEDULE_TOLERANCE_S

    def advance(self, t: float) -> None:
        """Mark the frame at t [s] as taken."""
        passed = math.floor((t + SCHEDULE_TOLERANCE_S) * self.fps) + 1
        self.next_index = max(self.next_index + 1, passed)


def expected_frames(duration_s: float, fps: float) -> int:
    """Frames a schedule takes over [0, duration_s] [s] sampled finely: floor(duration * fps) + 1."""
    return int(math.floor(duration_s * fps + SCHEDULE_TOLERANCE_S * fps)) + 1


# --------------------------------------------------------------------------------- writers ---
class FrameWriter(Protocol):
    path: Path
    frames: int

    def write(self, frame: np.ndarray) -> None: ...

    def close(self) -> None: ...

    def discard(self) -> None: ...


def _make_dir(path: Path) -> None:
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise VideoError(f"{path}: cannot create the video folder ({exc.__class__.__name__}: {exc})") from exc


PARTIAL_TAG = ".partial"
"""Marks a video being written: `video.webm` is written as `.video.partial.webm` (the last suffix
still names the container, which is how OpenCV picks it), the png folder `video` as
`.video.partial`."""


def partial_path(path: Path) -> Path:
    """The temporary name a writer uses for `path` until `close`, in the same folder."""
    return path.with_name(f".{path.stem}{PARTIAL_TAG}{path.suffix}")


def _discard(path: Path) -> None:
    """Remove a temporary video file or folder (a writer dropped unclosed)."""
    if path.is_dir():
        shutil.rmtree(path, ignore_errors=True)
    else:
        path.unlink(missing_ok=True)


def _publish(partial: Path, path: Path) -> None:
    """Move a finished temporary file or folder onto its final name (a folder replaces a folder)."""
    if partial.is_dir() and path.is_dir():
        shutil.rmtree(path)
    os.replace(partial, path)


@contextlib.contextmanager
def _opencv_open_quietly(fourcc: str) -> Iterator[None]:
    """Opening a VP8 writer, OpenCV's FFmpeg backend prints "tag 0x30385056/'VP80' is not
    supported with codec id 139 and format 'webm / WebM'" to the process's stderr and then
    writes VP8 in WebM all the same (opencv/opencv#8919, closed as won't fix; OpenCV's log level
    does not reach it). For VP8 only, stderr is pointed at /dev/null while the writer opens; a
    writer that fails to open is still reported (`isOpened`)."""
    if fourcc != FORMAT_FOURCC["webm"]:
        yield
        return
    try:
        saved = os.dup(2)
    except OSError:  # no stderr to silence
        yield
        return
    try:
        with open(os.devnull, "wb") as null:
            os.dup2(null.fileno(), 2)
            try:
                yield
            finally:
                os.dup2(saved, 2)
    finally:
        os.close(saved)


class CvVideoWriter:
    """Streams (height, width, 3) BGR uint8 frames to an OpenCV VideoWriter.

    Writes to `partial_path(path)`; `close` finalises the container and moves it onto `path`
    (only when at least one frame was written). Dropped unclosed, the temporary file is removed.
    """

    def __init__(self, path: Path, fourcc: str, fps: float, width: int, height: int) -> None:
        self.path = path
        self.frames = 0
        self._size = (int(width), int(height))
        _make_dir(path.parent)
        if path.is_dir():
            raise VideoError(
                f"{path}: OpenCV cannot open a {fourcc!r} encoder at {width}x{height} "
                f"(a folder has the video's name)"
            )
        self._partial = partial_path(path)
        with _opencv_open_quietly(fourcc):
            self._writer = cv2.VideoWriter(str(self._partial), cv2.VideoWriter.fourcc(*fourcc), float(fps), self._size)
        self._unpublished = weakref.finalize(self, _discard, self._partial)
        if not self._writer.isOpened():
            self._writer.release()
            self._unpublished()
            raise VideoError(
                f"{path}: OpenCV cannot open a {fourcc!r} encoder at {width}x{height} "
                f"(this OpenCV build lacks the codec, or the folder is not writable)"
            )

    def write(self, frame: np.ndarray) -> None:
        if frame.shape[1::-1] != self._size:
            raise VideoError(
                f"{self.path}: frame is {frame.shape[1]}x{frame.shape[0]}, "
                f"writer expects {self._size[0]}x{self._size[1]}"
            )
        self._writer.write(frame)
        self.frames += 1

    def close(self) -> None:
        """Finalise the container and move it onto `path` (idempotent)."""
        if not self._unpublished.alive:
            return
        self._writer.release()
        if self.frames == 0:
            self._unpublished()
            return
        try:
            _publish(self._partial, self.path)
        except OSError as exc:
            self._unpublished()
            raise VideoError(f"{self.path}: cannot move the finished video into place ({exc})") from exc
        self._unpublished.detach()

    def discard(self) -> None:
        """Stop without publishing: the temporary file is removed, `path` is left untouched."""
        if self._unpublished.alive:
            self._writer.release()
            self._unpublished()


class PngFolderWriter:
    """Writes frame k as `<folder>/frame_<k:06d>.png`, into `partial_path(folder)` until `close`
    renames it (replacing an older folder). Dropped unclosed, the temporary folder is removed."""

    def __init__(self, path: Path) -> None:
        self.path = path
        self.frames = 0
        self._partial = partial_path(path)
        _discard(self._partial)
        _make_dir(self._partial)
        self._unpublished = weakref.finalize(self, _discard, self._partial)
        self._params = [cv2.IMWRITE_PNG_COMPRESSION, PNG_COMPRESSION]

    def write(self, frame: np.ndarray) -> None:
        name = self._partial / f"frame_{self.frames:06d}.png"
        if not cv2.imwrite(str(name), frame, self._params):
            raise VideoError(f"{name}: cv2.imwrite failed")
        self.frames += 1

    def close(self) -> None:
        """Move the folder onto `path` (idempotent)."""
        if not self._unpublished.alive:
            return
        try:
            _publish(self._partial, self.path)
        except OSError as exc:
            self._unpublished()
            raise VideoError(f"{self.path}: cannot move the finished frames into place ({exc})") from exc
        self._unpublished.detach()

    def discard(self) -> None:
        """Stop without publishing: the temporary folder is removed, `path` is left untouched."""
        self._unpublished()


def video_path(directory: Path, stem: str, fmt: str) -> Path:
    """`directory/stem.mp4`, `directory/stem.webm`, or the folder `directory/stem` for png."""
    if fmt not in FORMAT_EXTENSIONS:
        raise VideoError(f"unknown video format {fmt!r} (expected one of {', '.join(FORMAT_EXTENSIONS)})")
    return directory / f"{stem}{FORMAT_EXTENSIONS[fmt]}"


def open_frame_writer(path: Path, fmt: str, fps: float, width: int, height: int) -> FrameWriter:
    """A streaming writer for `fmt` ("webm", "mp4", "png") at fps [1/s], width x height [px]."""
    if fmt == "png":
        return PngFolderWriter(path)
    if fmt in FORMAT_FOURCC:
        return CvVideoWriter(path, FORMAT_FOURCC[fmt], fps, width, height)
    raise VideoError(f"unknown video format {fmt!r} (expected one of {', '.join(FORMAT_EXTENSIONS)})")


ENCODER_QUEUE_DEPTH = 3
"""Frames buffered between the trial loop and the encoder thread [-]."""


def _encode_loop(writer: FrameWriter, work: queue.Queue, free: queue.Queue, errors: list[BaseException]) -> None:
    """Encoder thread: write queued buffers, hand them back, stop at None. Errors are collected."""
    while True:
        buffer = work.get()
        if buffer is None:
            return
        if not errors:
            try:
                writer.write(buffer)
            except Exception as exc:  # noqa: BLE001 - re-raised on the trial's thread
                errors.append(exc)
        free.put(buffer)


class BackgroundWriter:
    """Runs a FrameWriter on one worker thread, so encoding overlaps the simulation.

    OpenCV releases the GIL while it encodes. Frames pass through a ring of `depth`
    preallocated (height, width, 3) buffers: `acquire` returns a free one (waiting while all are
    queued, which bounds memory), the caller draws into it, `submit` queues it. A worker error is
    raised by the next `acquire`, `submit` or `close`. If the writer is dropped unclosed, its
    thread is stopped when it is garbage collected.
    """

    def __init__(self, writer: FrameWriter, width: int, height: int, depth: int = ENCODER_QUEUE_DEPTH) -> None:
        self.path = writer.path
        self._writer = writer
        self._work: queue.Queue = queue.Queue()
        self._free: queue.Queue = queue.Queue()
        for _ in range(max(1, depth)):
            self._free.put(np.zeros((int(height), int(width), 3), dtype=np.uint8))
        self._errors: list[BaseException] = []
        self._thread = threading.Thread(
            target=_encode_loop, args=(writer, self._work, self._free, self._errors),
            name=f"video-encoder-{writer.path.name}", daemon=True,
        )
        self._thread.start()
        self._stop = weakref.finalize(self, self._work.put, None)

    @property
    def frames(self) -> int:
        """Frames encoded so far (exact after close)."""
        return self._writer.frames

    def _raise_pending(self) -> None:
        if self._errors:
            raise self._errors[0]

    def acquire(self) -> np.ndarray:
        self._raise_pending()
        return self._free.get()

    def release(self, buffer: np.ndarray) -> None:
        """Give back a buffer from `acquire` without submitting it."""
        self._free.put(buffer)

    def submit(self, buffer: np.ndarray) -> None:
        self._raise_pending()
        self._work.put(buffer)

    def close(self) -> None:
        """Encode what is queued, stop the thread and finalise the writer."""
        if self._stop.alive:
            self._stop()
            self._thread.join()
            self._writer.close()
        self._raise_pending()

    def discard(self) -> None:
        """Stop the thread and drop the video (nothing under the final name); no-op after close."""
        if self._stop.alive:
            self._stop()
            self._thread.join()
            self._writer.discard()


# ----------------------------------------------------------------------------- frame sink ---
class _FrameSink:
    """Render + overlay + encode (on the encoder thread), with failures latched, never raised."""

    def __init__(self, source: FrameSource | None, cfg: VideoConfig, path: Path, controller: str) -> None:
        self.renderer = source.name if source is not None else None
        self.cfg = cfg
        self.path = path
        self.controller = controller
        self.error: str | None = None
        self.submitted = 0
        self.seconds = 0.0
        self._encoded = 0
        self._writer: BackgroundWriter | None = None
        self._frame_renderer = source
        try:
            if source is None:
                raise RuntimeError("no frame source")
            writer = open_frame_writer(path, cfg.format, cfg.fps, cfg.width, cfg.height)
            self._writer = BackgroundWriter(writer, cfg.width, cfg.height)
        except Exception as exc:  # noqa: BLE001 - reported by result(), never raised
            self.fail(exc)

    @property
    def frames(self) -> int:
        """Frames encoded so far."""
        return self._writer.frames if self._writer is not None else self._encoded

    def fail(self, exc: BaseException) -> None:
        if self.error is None:
            self.error = f"{exc.__class__.__name__}: {exc}"
            log.warning("video %s failed after %d frames: %s", self.path.name, self.submitted, self.error)

    def emit(
        self,
        view: Sequence[float],
        projection: Sequence[float],
        t: float,
        displacement_m: float,
        lateral_modes: np.ndarray,
        dorsal_modes: np.ndarray,
    ) -> None:
        """Render one frame, draw the overlay, queue it for encoding; no-op once failed."""
        if self.error is not None or self._writer is None or self._frame_renderer is None:
            return
        start = time.perf_counter()
        try:
            buffer = self._writer.acquire()
        except Exception as exc:  # noqa: BLE001 - latched, reported by result()
            self.fail(exc)
            return
        try:
            frame = self._frame_renderer.render(view, projection, out=buffer)
            if self.cfg.overlay:
                draw_overlay(frame, t, self.controller, displacement_m, lateral_modes, dorsal_modes)
            self._writer.submit(frame)
        except Exception as exc:  # noqa: BLE001
            self._writer.release(buffer)
            self.fail(exc)
            return
        self.submitted += 1
        self.seconds += time.perf_counter() - start

    def discard(self) -> None:
        """Drop the unfinished video (the trial was interrupted)."""
        if self._writer is not None:
            self._writer.discard()
            self._writer = None

    def result(self, base: Path) -> dict:
        """Finalise the encoder (once); the summary dict of `VideoRecorder.close`."""
        if self._writer is not None:
            try:
                self._writer.close()
            except Exception as exc:  # noqa: BLE001
                self.fail(exc)
            self._encoded = self._writer.frames
            self._writer = None
        if self._frame_renderer is not None:
            try:
                self._frame_renderer.close()
            except Exception as exc:  # noqa: BLE001
                self.fail(exc)
            self._frame_renderer = None
        exists = self.path.exists() and self._encoded > 0
        return {
            "status": "ok" if self.error is None else "failed",
            "file": _relative(self.path, base) if exists else None,
            "frames": self._encoded,
            "error": self.error,
            "renderer": self.renderer,
            "ms_per_frame": round(1000.0 * self.seconds / self.submitted, 3) if self.submitted else None,
        }


def _relative(path: Path, base: Path) -> str:
    try:
        return str(path.resolve().relative_to(base.resolve()))
    except ValueError:
        return str(path)


# -------------------------------------------------------------------------------- records ---
class _FrameRecords:
    """Per-frame state for re-rendering, appended frame by frame (small arrays only)."""

    def __init__(self) -> None:
        self.rows: dict[str, list[np.ndarray]] = {key: [] for key in REQUIRED_RECORDS}
        self.obstacle_ids: list[int] | None = None
        self.obstacle_poses: list[np.ndarray | None] = []

    def __len__(self) -> int:
        return len(self.rows["t"])

    def append(self, **values: np.ndarray) -> None:
        for key, rows in self.rows.items():
            rows.append(values[key])

    def arrays(self) -> dict[str, np.ndarray]:
        out: dict[str, np.ndarray] = {}
        for key, rows in self.rows.items():
            if key.endswith("_modes"):
                out[key] = _stack_padded(rows)
            elif rows:
                out[key] = np.stack([np.asarray(r, dtype=float) for r in rows])
            else:
                out[key] = np.zeros((0,))
        if self.obstacle_ids is not None:
            k = len(self.obstacle_ids)
            poses = np.full((len(self), k, 7), np.nan)
            for i, row in enumerate(self.obstacle_poses):
                if row is not None and row.shape == (k, 7):
                    poses[i] = row
            out["obstacle_ids"] = np.asarray(self.obstacle_ids, dtype=np.int64)
            out["obstacle_poses"] = poses
        return out


def _stack_padded(rows: list[np.ndarray]) -> np.ndarray:
    width = max((len(r) for r in rows), default=0)
    out = np.full((len(rows), width), -1, dtype=np.int8)
    for i, row in enumerate(rows):
        out[i, : len(row)] = row
    return out


# ------------------------------------------------------------------------------- recorder ---
class VideoRecorder:
    """Records a trial's video while it runs (see the module docstring).

    client: the trial's BulletClient; cfg: the video settings; trial_dir: where `video.<ext>`
    and `frames.npz` go; renderer: the value `prepare_renderer` returned; controller: name shown
    in the overlay; overview_target: (x, y, z) [m] the overview camera looks at; source: what
    draws the frames (default: PyBullet's `renderer` on `client`).
    """

    def __init__(
        self,
        client: Any,
        cfg: VideoConfig,
        trial_dir: Path,
        renderer: str,
        controller: str,
        overview_target: Sequence[float] = (0.0, 0.0, 0.0),
        source: FrameSource | None = None,
    ) -> None:
        self._client = client
        self.cfg = cfg
        self.trial_dir = Path(trial_dir)
        self.renderer = renderer
        self.controller = controller
        self.overview_target = np.asarray(overview_target, dtype=float).reshape(3)
        self._schedule = FrameSchedule(cfg.fps)
        self._records = _FrameRecords()
        self._records_error: str | None = None
        self._result: dict | None = None
        self._camera = FollowCamera(client, cfg.camera, cfg.width, cfg.height, self.overview_target)
        try:
            self.trial_dir.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            log.warning("cannot create %s: %s", self.trial_dir, exc)
        if source is None:
            try:
                source = FrameRenderer(client, renderer, cfg.width, cfg.height)
            except Exception as exc:  # noqa: BLE001 - the sink reports the missing source
                log.warning("cannot render with %r: %s", renderer, exc)
        self._sink = _FrameSink(source, cfg, video_path(self.trial_dir, VIDEO_STEM, cfg.format), controller)
        self.renderer = self._sink.renderer or renderer

    @property
    def frames(self) -> int:
        """Frames encoded so far."""
        return self._sink.frames

    def due(self, t: float) -> bool:
        """True when a frame is due at simulated time t [s]."""
        return self._schedule.due(t)

    def capture(
        self,
        t: float,
        snake: Snake,
        centroid: np.ndarray,
        displacement_m: float,
        lateral_modes: np.ndarray,
        dorsal_modes: np.ndarray,
        obstacle_ids: Sequence[int] = (),
        record_obstacles: bool = False,
    ) -> None:
        """Take the frame at simulated time t [s]. Never raises.

        snake: the `Snake`; centroid (3,) [m]: the robot's geometric centre; displacement_m [m]:
        displacement of the centre so far; lateral_modes / dorsal_modes (slots,): mode code per
        window slot (0 NC, 1 PDC, 2 NDC, -1 empty); obstacle_ids with record_obstacles: loose
        bodies whose poses are recorded for re-rendering.
        """
        self._schedule.advance(t)
        lateral = np.asarray(lateral_modes, dtype=np.int8).ravel()
        dorsal = np.asarray(dorsal_modes, dtype=np.int8).ravel()
        try:
            target = self._camera.follow(t, centroid)
        except Exception as exc:  # noqa: BLE001
            self._sink.fail(exc)
            target = np.asarray(centroid, dtype=float).reshape(-1)[:3]
        self._record(
            t, snake, np.asarray(centroid, dtype=float), target, displacement_m, lateral, dorsal,
            obstacle_ids, record_obstacles,
        )
        if self._sink.error is None:
            try:
                view = self._camera.view(target)
            except Exception as exc:  # noqa: BLE001
                self._sink.fail(exc)
                return
            self._sink.emit(view, self._camera.projection, t, displacement_m, lateral, dorsal)

    def _record(
        self,
        t: float,
        snake: Snake,
        centroid: np.ndarray,
        target: np.ndarray,
        displacement_m: float,
        lateral: np.ndarray,
        dorsal: np.ndarray,
        obstacle_ids: Sequence[int],
        record_obstacles: bool,
    ) -> None:
        if self._records_error is not None:
            return
        c = self._client
        try:
            position, orientation = snake.base_pose()
            poses = None
            if record_obstacles and len(obstacle_ids) > 0:
                if self._records.obstacle_ids is None:
                    self._records.obstacle_ids = [int(i) for i in obstacle_ids]
                poses = np.empty((len(self._records.obstacle_ids), 7))
                for i, body in enumerate(self._records.obstacle_ids):
                    pos, orn = c.getBasePositionAndOrientation(body)
                    poses[i, :3] = pos
                    poses[i, 3:] = orn
            self._records.append(
                t=np.float64(t),
                centroid=centroid,
                camera_target=target,
                base_position=np.asarray(position),
                base_orientation=np.asarray(orientation),
                joint_angles=snake.joint_angles(),
                displacement_m=np.float64(displacement_m),
                lateral_modes=lateral,
                dorsal_modes=dorsal,
            )
            self._records.obstacle_poses.append(poses)
        except Exception as exc:  # noqa: BLE001 - the trial goes on without records
            self._records_error = f"{exc.__class__.__name__}: {exc}"
            log.warning("frame records stopped at t = %.3f s: %s", t, self._records_error)

    def _metadata(self) -> dict[str, np.ndarray]:
        return {
            "controller": np.array(self.controller),
            "renderer": np.array(self.renderer),
            "width": np.array(self.cfg.width),
            "height": np.array(self.cfg.height),
            "fps": np.array(self.cfg.fps),
            "camera": np.array(json.dumps(self.cfg.camera.model_dump(mode="json"))),
            "overview_target": self.overview_target,
        }

    def close(self) -> dict:
        """Write `frames.npz`, finalise the video and return its summary (idempotent, never raises).

        {"status": "ok" | "failed", "file": video name relative to trial_dir (the frames
        encoded before a failure, as a complete file) or None, "frames": frames encoded, "error": reason or
        None, "renderer": renderer used, "ms_per_frame": mean wall time a frame costs the trial's
        thread (render + overlay + hand-over; encoding runs on the worker thread) [ms],
        "records": "frames.npz" or None if it could not be written}.
        """
        if self._result is not None:
            return self._result
        records: str | None = None
        if len(self._records) > 0:
            try:
                atomic_write_npz(self.trial_dir / RECORDS_FILE, {**self._records.arrays(), **self._metadata()}, compress=False)
                records = RECORDS_FILE
            except Exception as exc:  # noqa: BLE001
                self._records_error = self._records_error or f"{exc.__class__.__name__}: {exc}"
                log.warning("cannot write %s: %s", self.trial_dir / RECORDS_FILE, exc)
        self._result = {**self._sink.result(self.trial_dir), "records": records}
        return self._result

    def discard(self) -> None:
        """The trial was interrupted: stop encoding and leave no video (a no-op after close)."""
        if self._result is None:
            self._sink.discard()


class VideoObserver:
    """The trial's video as a `harness.sim.trial.TrialObserver`: a `VideoRecorder` made once the
    trial's scene exists. cfg: the video settings; trial_dir: where the video and `frames.npz`
    go; overview_target: (x, y, z) [m] the overview camera looks at."""

    def __init__(self, cfg: VideoConfig, trial_dir: Path, overview_target: Sequence[float] = (0.0, 0.0, 0.0)) -> None:
        self.video = cfg
        self.trial_dir = Path(trial_dir)
        self.overview_target = overview_target
        self._recorder: VideoRecorder | None = None

    def start(self, scene: Any, controller: str) -> None:
        source = None
        try:
            # llvmpipe rasterizes on one thread in a batch worker (the cores are shared), on all in
            # a lone process.
            threads = None if mp.current_process().name == "MainProcess" else 1
            source = frame_source(scene, self.video, scene.world.config.extent_m + GROUND_VISUAL_MARGIN_M, threads)
        except Exception as exc:  # noqa: BLE001 - the recorder falls back to PyBullet's renderer
            if getattr(scene.engine, "name", "pybullet") != "pybullet":  # nothing to fall back to: no video
                log.warning("video: %s; this trial has no video", exc)
                return
            log.warning("video renderer set-up failed (%s); using PyBullet's", exc)
        self._recorder = VideoRecorder(
            scene.client, self.video, self.trial_dir, scene.renderer, controller, self.overview_target, source=source
        )

    def due(self, t: float) -> bool:
        return self._recorder is not None and self._recorder.due(t)

    def capture(self, view: Any) -> None:
        self._recorder.capture(
            view.t, view.snake, view.centroid, view.displacement_m, view.lateral_modes, view.dorsal_modes,
            view.obstacle_ids, view.moving_obstacles,
        )  # fmt: skip

    def close(self) -> dict | None:
        return self._recorder.close() if self._recorder is not None else None

    def discard(self) -> None:
        """Drop an unfinished video (the trial raised or was interrupted); no-op after close."""
        if self._recorder is not None:
            self._recorder.discard()


def load_frame_records(path: Path) -> dict[str, np.ndarray]:
    """Arrays of a `frames.npz` (see the module docstring)."""
    with np.load(path, allow_pickle=False) as data:
        return {key: data[key] for key in data.files}
