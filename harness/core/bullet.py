"""PyBullet for the whole package: the quiet import, a fresh client per trial, renderer set-up.

PyBullet's C library prints "pybullet build time" (stderr) on import and "argv[0]=" (stdout)
on every connect, which would interleave with tables and progress lines. Every module imports
pybullet from here, and connects through `new_client`, which drops that chatter.
"""


from __future__ import annotations

import contextlib
import importlib.util
import logging
import os
import sys
from dataclasses import dataclass
from typing import Any


@contextlib.contextmanager
def _fd_silenced(stream):
    try:
        fd = stream.fileno()
    except (AttributeError, OSError, ValueError):  # stream replaced (pytest capture, notebooks)
        yield
        return
    stream.flush()
    saved = os.dup(fd)
    try:
        with open(os.devnull, "w") as devnull:
            os.dup2(devnull.fileno(), fd)
        yield
    finally:
        os.dup2(saved, fd)
        os.close(saved)


@contextlib.contextmanager
def c_stdout_silenced():
    """Redirect file descriptors 1 and 2 to /dev/null for the duration (C-level prints too)."""
    with _fd_silenced(sys.stdout), _fd_silenced(sys.stderr):
        yield


with c_stdout_silenced():
    import pybullet  # noqa: E402
    from pybullet_utils import bullet_client  # noqa: E402


log = logging.getLogger(__name__)

GRAVITY = (0.0, 0.0, -9.81)


def new_client(physics_rate_hz: float) -> bullet_client.BulletClient:
    """DIRECT client, gravity on, fixed step 1 / rate, deterministic.

    Error reduction (erp, contactERP, frictionERP) is 0.1 instead of PyBullet's 0.2: capsules
    wedged between rock meshes were pushed out of penetration fast enough to produce 3-6 m/s
    link-speed spikes (a robot moving at centimetres per second); at 0.1 the spikes in the same
    trials stayed below 2 m/s (measured on the default pile, poses 1 and 2, 40 s each).

    Cone friction is off (`enableConeFriction=0`): with PyBullet's default cone friction the
    skin's anisotropic friction is not rotation invariant. The same gait on flat ground made
    0.68 body lengths head-first in 20 s at heading 0 but 0.00 at heading pi/4, drifting
    sideways. Without it the robot goes head-first at every heading, 0.87-1.31 body lengths
    (headings 0, pi/8, pi/4, 1, 2 rad): a +-20 % heading dependence remains, a limitation of
    PyBullet's anisotropic friction that the trials share across controllers (every controller
    of a pose starts with the same heading). `tests/integration/test_snake.py` keeps it visible.
    """
    with c_stdout_silenced():
        client = bullet_client.BulletClient(connection_mode=pybullet.DIRECT)
    client.setGravity(*GRAVITY)
    client.setPhysicsEngineParameter(
        fixedTimeStep=1.0 / physics_rate_hz,
        numSubSteps=0,
        numSolverIterations=50,
        deterministicOverlappingPairs=1,
        erp=0.1,
        contactERP=0.1,
        frictionERP=0.1,
        enableConeFriction=0,
    )
    client.setTimeStep(1.0 / physics_rate_hz)
    return client


# ------------------------------------------------------------------------- renderer set-up ---
RENDERER_TINY = "tiny"
RENDERER_EGL = "egl"
RENDERER_AUTO = "auto"
RENDERER_GL = "gl"
EGL_PLUGIN_MODULE = "eglRenderer"
EGL_PLUGIN_POSTFIX = "_eglRendererPlugin"


@dataclass(frozen=True)
class RendererPlan:
    """What `video.renderer` asks for, decided once (`plan_renderer`) and carried out in two
    places: the PyBullet renderer when the client is made (`prepare_renderer`: before any body,
    because the EGL plugin draws only bodies made after it loads), and the frame source once the
    scene is built (`harness.experiment.render.frame_source`). What ran, and why, is recorded in
    trial.json (`video.renderer`) and the log."""

    pybullet: str
    """PyBullet's renderer for the client: "tiny" (CPU TinyRenderer) or "egl" (the EGL plugin)"""
    opengl: bool
    """draw the frames with the harness's OpenGL renderer (`harness.experiment.glrender`)"""
    warn: bool
    """a fallback from what was asked is a warning (the config named it), else an info line"""
    reason: str | None
    """why the OpenGL renderer is not tried although the config allows it, else None"""


def plan_renderer(choice: str, moving_obstacles: bool) -> RendererPlan:
    """The decision table of `video.renderer` (its description in `config/schema.py`):

    auto: the OpenGL renderer (falls back to TinyRenderer, with an info line, when no EGL context
    can be made); gl: the same, the fallback a warning; tiny: PyBullet's TinyRenderer; egl:
    PyBullet's EGL plugin (TinyRenderer, with a warning, when it cannot load). A world whose
    obstacles move (loose rocks) is drawn by PyBullet's renderer under auto and gl, because the
    OpenGL renderer draws obstacles where they were built."""
    if choice not in (RENDERER_AUTO, RENDERER_GL, RENDERER_TINY, RENDERER_EGL):
        raise ValueError(f"unknown video.renderer {choice!r}")
    wants_gl = choice in (RENDERER_AUTO, RENDERER_GL)
    reason = (
        "the OpenGL renderer draws obstacles where they were built, and these can move; using PyBullet's renderer"
        if wants_gl and moving_obstacles else None
    )  # fmt: skip
    pybullet_renderer = RENDERER_EGL if choice == RENDERER_EGL else RENDERER_TINY
    return RendererPlan(pybullet_renderer, wants_gl and not moving_obstacles, choice in (RENDERER_GL, RENDERER_EGL), reason)


def prepare_renderer(client: Any, cfg: Any) -> str:
    """Choose the renderer for `client`: "tiny" (CPU TinyRenderer) or "egl" (the EGL plugin).

    Call it right after the client is created and before any body exists: the EGL plugin only
    draws bodies created after it loads. Any failure to use EGL logs one warning and falls
    back to "tiny".
    """
    if plan_renderer(cfg.renderer, moving_obstacles=False).pybullet != RENDERER_EGL:
        return RENDERER_TINY
    try:
        if client.getNumBodies() > 0:
            raise RuntimeError(
                f"the client already has {client.getNumBodies()} bodies, which the plugin would not draw"
            )
        spec = importlib.util.find_spec(EGL_PLUGIN_MODULE)
        if spec is None or spec.origin is None:
            raise RuntimeError(f"module {EGL_PLUGIN_MODULE!r} is not installed")
        plugin = client.loadPlugin(spec.origin, EGL_PLUGIN_POSTFIX)
        if plugin < 0:
            raise RuntimeError(f"loadPlugin({spec.origin!r}) returned {plugin}")
    except Exception as exc:  # noqa: BLE001 - any failure means: fall back to the CPU renderer
        log.warning("EGL renderer unavailable (%s); using TinyRenderer", exc)
        return RENDERER_TINY
    return RENDERER_EGL


def renderer_flag(renderer: str) -> int:
    """PyBullet's `renderer=` argument for a renderer name from `prepare_renderer`."""
    if renderer == RENDERER_EGL:
        return pybullet.ER_BULLET_HARDWARE_OPENGL
    if renderer == RENDERER_TINY:
        return pybullet.ER_TINY_RENDERER
    raise ValueError(f"unknown renderer {renderer!r} (expected {RENDERER_TINY!r} or {RENDERER_EGL!r})")
