"""Off-screen rendering of a trial: renderer choice, the following camera, and the overlay.

Pieces, each usable without the others:

- Which renderer draws is decided once, by `harness.core.bullet.plan_renderer` (the table of
  `video.renderer`), and carried out when the scene is built (`prepare_renderer`: the EGL plugin
  draws only bodies created after it is loaded) and here (`frame_source`).
- `FollowCamera` low-pass filters the robot's geometric centre in simulated time and turns the
  filtered target (or a fixed overview point) into view and projection matrices.
- `FrameRenderer` calls `getCameraImage` into a preallocated BGR buffer (OpenCV's channel order);
  `GLFrames` draws with the OpenGL renderer instead; `frame_source` picks one (`video.renderer`).
- `draw_overlay` writes the trial's time, controller, displacement and window modes on a frame.

Image conventions: frames are (height, width, 3) uint8 BGR arrays, as OpenCV writes them.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass
from typing import Any, Protocol, Sequence

import cv2
import numpy as np

from harness.config.schema import CameraConfig, VideoConfig
from harness.core.bullet import RENDERER_GL, RENDERER_TINY, plan_renderer, pybullet, renderer_flag
from harness.core.names import MODE_NC, MODE_NDC, MODE_PDC
from harness.experiment.glrender import GLRenderer, RendererUnavailable, egl_problem
from harness.worlds.kind import kind_of

log = logging.getLogger(__name__)



NEAR_PLANE_M = 0.02
"""Near clipping plane of the projection [m]."""
FAR_PLANE_MIN_M = 30.0
"""Far clipping plane is at least this far, and at least 10 camera distances [m]."""

MODE_COLORS_BGR: dict[int, tuple[int, int, int]] = {
    MODE_NC: (215, 215, 215),
    MODE_PDC: (60, 200, 60),
    MODE_NDC: (50, 50, 230),
}
"""Fill of a window slot's box by mode code: NC light grey, PDC green, NDC red."""
EMPTY_SLOT_BGR = (80, 80, 80)
"""Outline of an empty window slot (mode code < 0: no window in that slot)."""
PANEL_BGR = (30, 30, 30)
TEXT_BGR = (255, 255, 255)


def smoothing_gain(dt_s: float, time_constant_s: float) -> float:
    """Exact discrete gain of a first-order low-pass over a step dt_s [s], tau [s]: 1 - e^(-dt/tau)."""
    if time_constant_s <= 0.0:
        return 1.0
    return 1.0 - math.exp(-max(dt_s, 0.0) / time_constant_s)


def smooth_targets(times_s: np.ndarray, centroids: np.ndarray, time_constant_s: float) -> np.ndarray:
    """Low-pass targets (n, 3) [m] of centroids (n, 3) [m] sampled at times (n,) [s].

    Same recursion as `FollowCamera.follow`, so re-filtering recorded centroids with the
    recording's time constant reproduces the recorded targets.
    """
    targets = np.empty_like(centroids, dtype=float)
    for k in range(len(times_s)):
        if k == 0:
            targets[k] = centroids[k]
        else:
            gain = smoothing_gain(float(times_s[k] - times_s[k - 1]), time_constant_s)
            targets[k] = targets[k - 1] + gain * (centroids[k] - targets[k - 1])
    return targets


class FollowCamera:
    """A camera on the robot's smoothed geometric centre, or a fixed overview camera.

    Following: target' = (target_lowpass(centroid) with time constant `smoothing_s` in simulated
    time), seen from `distance_m` at `yaw_deg`, `pitch_deg`. Overview (`overview: true`): the
    same angles from `overview_distance_m` on the fixed `overview_target`. The projection is
    perspective with vertical field of view `fov_deg` and aspect width / height.
    """

    def __init__(
        self,
        client: Any,
        camera: CameraConfig,
        width: int,
        height: int,
        overview_target: Sequence[float] = (0.0, 0.0, 0.0),
    ) -> None:
        self._client = client
        self.camera = camera
        self.overview_target = np.asarray(overview_target, dtype=float).reshape(3)
        self._target: np.ndarray | None = None
        self._t_last = 0.0
        distance = camera.overview_distance_m if camera.overview else camera.distance_m
        self._distance = float(distance)
        far = max(FAR_PLANE_MIN_M, 10.0 * self._distance)
        self.projection = client.computeProjectionMatrixFOV(camera.fov_deg, width / height, NEAR_PLANE_M, far)

    def follow(self, t: float, centroid: np.ndarray) -> np.ndarray:
        """Advance the low-pass to simulated time t [s] with the centroid (3,) [m]; returns the
        smoothed target (3,) [m]. The first call snaps the target onto the centroid."""
        centroid = np.asarray(centroid, dtype=float).reshape(3)
        if self._target is None:
            self._target = centroid.copy()
        else:
            gain = smoothing_gain(t - self._t_last, self.camera.smoothing_s)
            self._target += gain * (centroid - self._target)
        self._t_last = t
        return self._target.copy()

    def view(self, follow_target: np.ndarray) -> list[float]:
        """View matrix looking at follow_target (3,) [m], or at the overview target in overview mode."""
        target = self.overview_target if self.camera.overview else follow_target
        return self._client.computeViewMatrixFromYawPitchRoll(
            cameraTargetPosition=[float(v) for v in target],
            distance=self._distance,
            yaw=self.camera.yaw_deg,
            pitch=self.camera.pitch_deg,
            roll=0.0,
            upAxisIndex=2,
        )


class FrameSource(Protocol):
    """What draws a video's frames: `render(view, projection, out)` -> (height, width, 3) BGR
    uint8, with PyBullet's 16-float column-major matrices; `name` is recorded with the video."""

    name: str

    def render(self, view: Sequence[float], projection: Sequence[float], out: np.ndarray | None = None) -> np.ndarray: ...

    def close(self) -> None: ...


class FrameRenderer:
    """`getCameraImage` of width x height [px] into a reused BGR buffer (no per-frame allocation
    on our side; PyBullet returns its own fresh RGBA array). The segmentation mask is skipped."""

    def __init__(self, client: Any, renderer: str, width: int, height: int) -> None:
        self._client = client
        self.name = renderer
        self._flag = renderer_flag(renderer)
        self.width, self.height = int(width), int(height)
        self.frame = np.zeros((self.height, self.width, 3), dtype=np.uint8)

    def render(self, view: Sequence[float], projection: Sequence[float], out: np.ndarray | None = None) -> np.ndarray:
        """Render into out (default `self.frame`), (height, width, 3) BGR uint8, and return it."""
        frame = self.frame if out is None else out
        _, _, rgba, _, _ = self._client.getCameraImage(
            self.width,
            self.height,
            viewMatrix=view,
            projectionMatrix=projection,
            renderer=self._flag,
            flags=pybullet.ER_NO_SEGMENTATION_MASK,
        )
        rgba = np.asarray(rgba, dtype=np.uint8).reshape(self.height, self.width, 4)
        cv2.cvtColor(rgba, cv2.COLOR_RGBA2BGR, dst=frame)
        return frame

    def close(self) -> None:
        """Nothing to release: the client belongs to the caller."""


class GLFrames:
    """The OpenGL renderer (`harness.experiment.glrender`) as a frame source: the static world
    was uploaded once; each frame draws the snake's links at their current poses."""

    name = RENDERER_GL

    def __init__(self, gl: Any, snake: Any) -> None:
        self._gl, self._snake = gl, snake

    def render(self, view: Sequence[float], projection: Sequence[float], out: np.ndarray | None = None) -> np.ndarray:
        positions, orientations = self._snake.link_poses()
        return self._gl.render(view, projection, positions, orientations, out=out)

    def close(self) -> None:
        self._gl.close()


EGL_PACKAGES = "libegl1 libgl1-mesa-dri"
"""The Debian packages that bring a headless EGL context (libglvnd's EGL and Mesa's drivers,
llvmpipe among them)."""
FALLBACK_COST = "about 10x the time a frame (204 against 22 ms a 320 x 240 frame of the 3150-rock pile)"


def check_renderer(videos: Sequence[VideoConfig]) -> str | None:
    """Before a run whose trials record video with these settings: when one of them would use
    the OpenGL renderer and no EGL context can be made here, warn once (the trials fall back to
    PyBullet's TinyRenderer, in worker processes where their own log lines are not seen) and
    return the reason; None when no check is needed or EGL works."""
    if not any(v.enabled and plan_renderer(v.renderer, moving_obstacles=False).opengl for v in videos):
        return None
    problem = egl_problem()
    if problem is not None:
        log.warning(
            "video: no headless EGL context can be made (%s); frames fall back to PyBullet's TinyRenderer, %s. "
            "On Debian or Ubuntu the packages %s bring EGL with Mesa's software renderer",
            problem, FALLBACK_COST, EGL_PACKAGES,
        )  # fmt: skip
    return problem


def frame_source(scene: Any, cfg: VideoConfig, ground_half_size_m: float, threads: int | None = None) -> FrameSource:
    """The frame source `cfg.renderer` asks for, for a built scene (client, world, snake, and
    the PyBullet renderer `prepare_renderer` chose). "auto" and "gl" try the OpenGL renderer
    and fall back to PyBullet's when no EGL context can be made (a warning for "gl").

    The OpenGL renderer draws the world as built, so a world whose obstacles move during a
    trial (loose rocks, `freeze: false`) is drawn by PyBullet's renderer, which sees them
    where they are (a warning for "gl")."""
    plan = plan_renderer(cfg.renderer, kind_of(scene.world.config).moving_obstacles(scene.world.config))
    say = log.warning if plan.warn else log.info
    engine = getattr(scene.engine, "name", "pybullet")
    if plan.reason is not None:
        say(plan.reason)
    elif plan.opengl:
        try:
            gl = GLRenderer(cfg.width, cfg.height, threads=threads)
        except RendererUnavailable as exc:
            if engine != "pybullet":  # PyBullet's renderers see no MuJoCo bodies
                raise RendererUnavailable(f"engine {engine} draws video with the OpenGL renderer only, and it cannot start here: {exc}") from None
            say("OpenGL renderer unavailable (%s); using TinyRenderer", exc)
        else:
            try:
                gl.set_world(scene.world.recipe, ground_half_size_m)
                gl.set_snake(scene.snake.cfg)
            except BaseException:
                gl.close()
                raise
            return GLFrames(gl, scene.snake)
    if engine != "pybullet":
        raise RendererUnavailable(f"engine {engine} draws video with the OpenGL renderer only ({plan.reason or 'not planned'})")
    return FrameRenderer(scene.client, scene.renderer or RENDERER_TINY, cfg.width, cfg.height)


@dataclass(frozen=True)
class OverlayLayout:
    """Sizes of the overlay for one frame size, scaled with the frame height (240 px = 1)."""

    scale: float
    font_scale: float
    thickness: int
    bar_h: int
    box: int
    gap: int
    margin: int

    @classmethod
    def for_height(cls, height: int) -> "OverlayLayout":
        s = max(height / 240.0, 0.5)
        return cls(
            scale=s,
            font_scale=0.42 * s,
            thickness=max(1, int(round(s))),
            bar_h=max(10, int(round(16 * s))),
            box=max(4, int(round(9 * s))),
            gap=max(1, int(round(3 * s))),
            margin=max(2, int(round(4 * s))),
        )


def overlay_text(t: float, controller: str, displacement_m: float) -> str:
    """The overlay's top line: simulated time [s], controller, displacement so far [m]."""
    return f"t {t:6.1f} s   {controller}   d {displacement_m:5.2f} m"


def draw_overlay(
    frame: np.ndarray,
    t: float,
    controller: str,
    displacement_m: float,
    lateral_modes: Sequence[int] | np.ndarray,
    dorsal_modes: Sequence[int] | np.ndarray,
) -> np.ndarray:
    """Draw the overlay in place on frame (H, W, 3) BGR uint8 and return it.

    Top bar: `t [s]  controller  d [m]`. Bottom left, one row per plane ("lat", "dor"): one
    box per window slot, filled by its mode (MODE_COLORS_BGR: NC grey, PDC green, NDC red);
    a slot with a negative mode code holds no window and is drawn as a dark outline.
    """
    height, width = frame.shape[:2]
    lay = OverlayLayout.for_height(height)
    font = cv2.FONT_HERSHEY_SIMPLEX
    cv2.rectangle(frame, (0, 0), (width - 1, lay.bar_h), PANEL_BGR, thickness=-1)
    baseline = lay.bar_h - max(2, int(round(4 * lay.scale)))
    cv2.putText(
        frame, overlay_text(t, controller, displacement_m), (lay.margin, baseline), font,
        lay.font_scale, TEXT_BGR, lay.thickness, cv2.LINE_AA,
    )
    rows = (("lat", np.asarray(lateral_modes).ravel()), ("dor", np.asarray(dorsal_modes).ravel()))
    label_w = int(round(24 * lay.scale))
    n_slots = max(1, max(len(modes) for _, modes in rows))
    row_h = lay.box + lay.gap
    panel_w = lay.margin + label_w + n_slots * (lay.box + lay.gap) + lay.margin
    panel_top = height - lay.margin - 2 * row_h - lay.gap
    cv2.rectangle(frame, (0, panel_top), (min(panel_w, width - 1), height - 1), PANEL_BGR, thickness=-1)
    for r, (label, modes) in enumerate(rows):
        top = panel_top + lay.gap + r * row_h
        cv2.putText(
            frame, label, (lay.margin, top + lay.box - 1), font, 0.8 * lay.font_scale, TEXT_BGR,
            lay.thickness, cv2.LINE_AA,
        )
        for j, mode in enumerate(modes):
            left = lay.margin + label_w + j * (lay.box + lay.gap)
            corner = (left + lay.box - 1, top + lay.box - 1)
            color = MODE_COLORS_BGR.get(int(mode))
            if color is None:
                cv2.rectangle(frame, (left, top), corner, EMPTY_SLOT_BGR, thickness=1)
            else:
                cv2.rectangle(frame, (left, top), corner, color, thickness=-1)
    return frame
