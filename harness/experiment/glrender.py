"""Off-screen OpenGL renderer of a world and the snake: moderngl on a headless EGL context.

A drop-in for `FrameRenderer` (TinyRenderer) that draws the same pictures several times faster
on a large rock pile: the static world (ground, rocks, pegs) is uploaded once as one indexed
vertex buffer, grouped into CELL_SIZE_M ground cells so that cells outside the view are skipped,
and per frame only the snake's links are sent, as instances of one cylinder mesh. It works
without a GPU (Mesa's software rasterizer, llvmpipe), and it does not need a PyBullet client.

Usage, per trial (or per video):

    from harness.experiment.glrender import GLRenderer, RendererUnavailable

    try:
        gl = GLRenderer(width, height, threads=1)   # see "Threads" below
    except RendererUnavailable as exc:              # no moderngl, no EGL, GL < 3.3
        ...                                         # fall back to FrameRenderer (TinyRenderer)
    gl.set_world(recipe, ground_half_size_m)        # once: the WorldRecipe the trial built
    gl.set_snake(snake_cfg)                         # once: link shapes and colours from the URDF
    for each frame:
        positions, orientations = snake.link_poses()             # (n, 3), (n, 4) xyzw
        frame = gl.render(camera.view(target), camera.projection, positions, orientations, out=buffer)
    gl.close()                                      # or use `with GLRenderer(...) as gl:`

- `view`, `projection`: the 16-float column-major matrices of PyBullet's
  `computeViewMatrix*` / `computeProjectionMatrixFOV`, e.g. from `FollowCamera`, so both
  renderers frame the scene identically.
- `ground_half_size_m`: half side of the ground square, the value the trial client's
  `add_ground` was given (the world's extent plus the visual margin of `build_world`).
- Link poses are those `Snake.link_poses()` returns: link_0 (the base) at its centre of mass,
  every other link at its link frame (its proximal joint). Without poses no snake is drawn.
- Frames are (height, width, 3) uint8 BGR with row 0 at the top: the layout of
  `FrameRenderer.render`, ready for OpenCV and the overlay. `out`, when given, must be a
  C-contiguous array of that shape and dtype; the pixels are read back straight into it.
- One renderer per process at a time is the intended use; it owns an OpenGL context, so call
  `close()` (or leave the `with` block) before the process forks or ends a long-lived worker.

Lighting follows TinyRenderer's defaults so pictures compare: a white directional light from
`LIGHT_DIRECTION` with ambient 0.6, diffuse 0.35 and specular 0.05 (exponent 2 on the
reflected light's world z), no shadows, a white background, colour values truncated to 8 bits
(`shade` is the same model in numpy). Rocks are drawn flat-shaded (one normal per hull face, as
their OBJ visuals are), pegs and snake links as cylinders with smooth sides; the ground is the
top face of its visual box, at z = 0. Differences that remain: TinyRenderer takes the specular
term along each mesh's own z axis, and it tessellates cylinders differently (silhouettes of
rocks agree to 99.9 %, of links and pegs to about 97 %).

Threads: llvmpipe rasterizes with `LP_NUM_THREADS` threads, read once per process when the
first context is made. `threads=k` sets it to k: 1 in batch workers that share the cores
(0 rasterizes in the calling thread); `threads=None` keeps a value already in the environment,
else sets one thread per core this process may run on.
"""

from __future__ import annotations

import logging
import math
import os
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from typing import Any, Optional, Sequence

import numpy as np

from harness.config.schema import SnakeConfig
from harness.core.errors import HarnessError
from harness.robot.urdf import snake_urdf
from harness.worlds.bodies import GROUND_COLOR, PEG_COLOR
from harness.worlds.recipe import WorldRecipe

log = logging.getLogger(__name__)

GL_REQUIRED_VERSION = 330
"""Lowest OpenGL version the shaders need (3.3 core)."""
LIGHT_DIRECTION = (-50.0, 30.0, 100.0)
"""Direction toward the light in the world frame (z up), unnormalized: TinyRenderer's default."""
AMBIENT = 0.6
DIFFUSE = 0.35
SPECULAR = 0.05
SPECULAR_EXPONENT = 2.0
"""TinyRenderer's default light coefficients [-]."""
BACKGROUND_RGB = (1.0, 1.0, 1.0)
"""Clear colour, TinyRenderer's white."""
GROUND_RGB = tuple(GROUND_COLOR[:3])
"""The ground's colour, that of the visual box of `add_ground`."""
PEG_RGB = tuple(PEG_COLOR[:3])
"""The pegs' colour, as `add_pegs` gives them."""
CYLINDER_SEGMENTS = 24
"""Sides of the polygon that approximates a cylinder's cross-section [-]."""

CELL_SIZE_M = 0.5
"""Side of the square ground cells the static world is grouped into; cells outside the view
are not drawn [m]."""

_STATIC_VERTEX_SHADER = """
#version 330
uniform mat4 u_view_projection;
in vec3 in_position;
in vec3 in_normal;
in vec3 in_color;
out vec3 v_position;
out vec3 v_normal;
out vec3 v_color;
void main() {
    gl_Position = u_view_projection * vec4(in_position, 1.0);
    v_position = in_position;
    v_normal = in_normal;
    v_color = in_color;
}
"""
_LINK_VERTEX_SHADER = """
#version 330
uniform mat4 u_view_projection;
in vec3 in_position;
in vec3 in_normal;
in mat4 in_model;
in vec3 in_color;
out vec3 v_position;
out vec3 v_normal;
out vec3 v_color;
void main() {
    vec4 world = in_model * vec4(in_position, 1.0);
    gl_Position = u_view_projection * world;
    v_position = world.xyz;
    v_normal = mat3(in_model) * in_normal;
    v_color = in_color;
}
"""
_FRAGMENT_SHADER = """
#version 330
uniform vec3 u_light;
uniform vec4 u_coefficients;
uniform vec3 u_eye;
in vec3 v_position;
in vec3 v_normal;
in vec3 v_color;
out vec4 f_color;
void main() {
    // A zero normal marks a flat-shaded face: its normal is that of the triangle's plane.
    vec3 face = cross(dFdx(v_position), dFdy(v_position));
    vec3 n;
    if (dot(v_normal, v_normal) > 0.0) {
        n = normalize(v_normal);
    } else {
        n = normalize(face);
        if (dot(n, u_eye - v_position) < 0.0) {
            n = -n;
        }
    }
    float cos_light = dot(n, u_light);
    float reflected_z = 2.0 * cos_light * n.z - u_light.z;
    float shade = u_coefficients.x + u_coefficients.y * max(cos_light, 0.0)
        + u_coefficients.z * pow(max(reflected_z, 0.0), u_coefficients.w);
    vec3 color = min(floor(v_color * shade * 255.0) / 255.0, 1.0);
    f_color = vec4(color.bgr, 1.0);
}
"""


class RendererUnavailable(HarnessError):
    """The OpenGL renderer cannot run here (moderngl missing, no EGL display, GL too old)."""


@dataclass(frozen=True)
class LinkVisual:
    """The visual cylinder of one snake link, in the frame `Snake.link_poses()` reports."""

    offset: np.ndarray
    """(4, 4) transform from the reported link frame to the cylinder's frame (axis = local z)."""
    radius_m: float
    length_m: float
    rgb: tuple[float, float, float]


def light_direction() -> np.ndarray:
    """Unit vector (3,) toward the light, world frame."""
    light = np.asarray(LIGHT_DIRECTION, dtype=np.float64)
    return light / np.linalg.norm(light)


def shade(rgb: np.ndarray, normals: np.ndarray) -> np.ndarray:
    """Lit colours (n, 3) in [0, 1], truncated to 8-bit steps, of base colours rgb (n, 3) or (3,)
    on surfaces with unit world normals (n, 3): TinyRenderer's default light model,
    c * (ambient + diffuse * max(n.l, 0) + specular * max(r_z, 0)^exponent), r = 2 (n.l) n - l."""
    light = light_direction()
    normals = np.asarray(normals, dtype=np.float64).reshape(-1, 3)
    cos_light = normals @ light
    reflected_z = 2.0 * cos_light * normals[:, 2] - light[2]
    factor = AMBIENT + DIFFUSE * np.maximum(cos_light, 0.0) + SPECULAR * np.maximum(reflected_z, 0.0) ** SPECULAR_EXPONENT
    lit = np.asarray(rgb, dtype=np.float64) * factor[:, None]
    return np.minimum(np.floor(lit * 255.0) / 255.0, 1.0)


def quaternion_matrices(quaternions: np.ndarray) -> np.ndarray:
    """Rotation matrices (n, 3, 3) of unit quaternions (n, 4) in [x, y, z, w] order."""
    q = np.asarray(quaternions, dtype=np.float64).reshape(-1, 4)
    x, y, z, w = q[:, 0], q[:, 1], q[:, 2], q[:, 3]
    return np.stack(
        [
            np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)], axis=-1),
            np.stack([2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)], axis=-1),
            np.stack([2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)], axis=-1),
        ],
        axis=1,
    )


def _rpy_matrix(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """URDF's fixed-axis rotation Rz(yaw) Ry(pitch) Rx(roll), (3, 3)."""
    cr, sr, cp, sp, cy, sy = math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch), math.cos(yaw), math.sin(yaw)
    rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    return rz @ ry @ rx


def _origin_transform(element: Optional[ET.Element]) -> np.ndarray:
    """(4, 4) transform of a URDF <origin> element (identity when absent)."""
    transform = np.eye(4)
    if element is None:
        return transform
    xyz = [float(v) for v in element.get("xyz", "0 0 0").split()]
    rpy = [float(v) for v in element.get("rpy", "0 0 0").split()]
    transform[:3, :3] = _rpy_matrix(*rpy)
    transform[:3, 3] = xyz
    return transform


def snake_link_visuals(cfg: SnakeConfig) -> list[LinkVisual]:
    """The visual cylinder of every link of the snake's URDF (`snake_urdf(cfg)`), base first.

    PyBullet reports the base at its centre of mass (the inertial frame) and the other links at
    their link frames, so the base's offset goes through its inertial origin.
    """
    robot = ET.fromstring(snake_urdf(cfg))
    materials = {
        m.get("name"): tuple(float(v) for v in m.find("color").get("rgba").split()[:3]) for m in robot.findall("material")
    }
    visuals = []
    for k, link in enumerate(robot.findall("link")):
        visual = link.find("visual")
        cylinder = visual.find("geometry/cylinder")
        if cylinder is None:
            raise ValueError(f"link {link.get('name')}: only cylinder visuals are drawn")
        to_visual = _origin_transform(visual.find("origin"))
        if k == 0:
            to_visual = np.linalg.inv(_origin_transform(link.find("inertial/origin"))) @ to_visual
        material = visual.find("material")
        color = material.find("color")
        rgb = tuple(float(v) for v in color.get("rgba").split()[:3]) if color is not None else materials[material.get("name")]
        visuals.append(
            LinkVisual(
                offset=to_visual, radius_m=float(cylinder.get("radius")), length_m=float(cylinder.get("length")), rgb=rgb
            )
        )
    return visuals


def cylinder_mesh(segments: int = CYLINDER_SEGMENTS, bottom_cap: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """Triangles of a cylinder of radius 1 and length 1 along z, centred at the origin:
    positions (n, 3) and unit normals (n, 3), three rows per triangle, counter-clockwise seen
    from outside; sides smooth, caps flat."""
    angles = np.linspace(0.0, 2.0 * np.pi, segments + 1)
    ring = np.stack([np.cos(angles), np.sin(angles), np.zeros_like(angles)], axis=1)
    a, b = ring[:-1], ring[1:]
    up, down = np.array([0.0, 0.0, 0.5]), np.array([0.0, 0.0, -0.5])
    positions = [
        np.stack([a + down, b + down, b + up], axis=1),
        np.stack([a + down, b + up, a + up], axis=1),
        np.stack([np.broadcast_to(up, a.shape), a + up, b + up], axis=1),
    ]
    normals = [np.stack([a, b, b], axis=1), np.stack([a, b, a], axis=1), np.broadcast_to([0.0, 0.0, 1.0], (segments, 3, 3))]
    if bottom_cap:
        positions.append(np.stack([np.broadcast_to(down, a.shape), b + down, a + down], axis=1))
        normals.append(np.broadcast_to([0.0, 0.0, -1.0], (segments, 3, 3)))
    return np.concatenate(positions).reshape(-1, 3), np.concatenate(normals).reshape(-1, 3)


@dataclass(frozen=True)
class MeshPart:
    """Triangles of one kind of static body. A zero normal marks a flat-shaded vertex (the
    fragment shader then lights the face by its plane's normal)."""

    vertices: np.ndarray
    """(n, 3) world positions [m]."""
    normals: np.ndarray
    """(n, 3) unit normals, or zero rows for flat shading."""
    colors: np.ndarray
    """(n, 3) unlit RGB in [0, 1]."""
    triangles: np.ndarray
    """(m, 3) vertex indices into this part, counter-clockwise seen from outside."""
    anchors: np.ndarray
    """(m, 2) ground point [x, y] [m] each triangle's body stands on (decides its cell), NaN rows
    for the ground itself (a cell of its own)."""


def ground_part(half_size_m: float) -> MeshPart:
    """The ground's top face, a square of half side half_size_m [m] at z = 0."""
    s = float(half_size_m)
    vertices = np.array([[-s, -s, 0.0], [s, -s, 0.0], [s, s, 0.0], [-s, s, 0.0]])
    return MeshPart(
        vertices=vertices,
        normals=np.tile([0.0, 0.0, 1.0], (4, 1)),
        colors=np.tile(GROUND_RGB, (4, 1)),
        triangles=np.array([[0, 1, 2], [0, 2, 3]]),
        anchors=np.full((2, 2), np.nan),
    )


def rock_part(recipe: WorldRecipe) -> MeshPart:
    """Every rock's hull at its settled pose, flat-shaded, in its colour."""
    if recipe.n_rocks == 0:
        return MeshPart(np.zeros((0, 3)), np.zeros((0, 3)), np.zeros((0, 3)), np.zeros((0, 3), np.int64), np.zeros((0, 2)))
    vertex_counts = np.array([len(v) for v in recipe.rock_vertices])
    face_counts = np.array([len(f) for f in recipe.rock_faces])
    rock_of_vertex = np.repeat(np.arange(recipe.n_rocks), vertex_counts)
    rock_of_face = np.repeat(np.arange(recipe.n_rocks), face_counts)
    local = np.concatenate([np.asarray(v, dtype=np.float64) for v in recipe.rock_vertices])
    rotations = quaternion_matrices(recipe.rock_orientations)
    world = np.einsum("nij,nj->ni", rotations[rock_of_vertex], local) + recipe.rock_positions[rock_of_vertex]
    first_vertex = np.concatenate([[0], np.cumsum(vertex_counts)[:-1]])
    faces = np.concatenate([np.asarray(f, dtype=np.int64) for f in recipe.rock_faces]) + first_vertex[rock_of_face, None]
    return MeshPart(
        vertices=world,
        normals=np.zeros_like(world),
        colors=np.asarray(recipe.rock_colors, dtype=np.float64)[rock_of_vertex, :3],
        triangles=faces,
        anchors=np.asarray(recipe.rock_positions, dtype=np.float64)[rock_of_face, :2],
    )


def peg_part(recipe: WorldRecipe) -> MeshPart:
    """Every peg, a cylinder standing on z = 0 with smooth sides (the bottom cap, on the ground,
    is left out)."""
    unit, unit_normals = cylinder_mesh(bottom_cap=False)
    n = recipe.n_pegs
    radius, height = recipe.peg_diameter_m / 2, recipe.peg_height_m
    one = unit * [radius, radius, height] + [0.0, 0.0, height / 2]
    centres = np.column_stack([recipe.peg_positions, np.zeros(n)]).reshape(n, 3)
    vertices = (one[None, :, :] + centres[:, None, :]).reshape(-1, 3)
    per_peg = len(unit) // 3
    return MeshPart(
        vertices=vertices,
        normals=np.tile(unit_normals, (n, 1)),
        colors=np.tile(PEG_RGB, (len(vertices), 1)),
        triangles=np.arange(len(vertices)).reshape(-1, 3),
        anchors=np.repeat(np.asarray(recipe.peg_positions, dtype=np.float64).reshape(n, 2), per_peg, axis=0),
    )


@dataclass(frozen=True)
class StaticMesh:
    """The static world as one indexed mesh, its triangles sorted by ground cell
    (CELL_SIZE_M squares; the ground is a cell of its own)."""

    vertices: np.ndarray
    """(n, 9) float32 rows: position [m], normal (zero = flat), unlit RGB."""
    triangles: np.ndarray
    """(m, 3) uint32 vertex indices, cell by cell."""
    cell_starts: np.ndarray
    """(c + 1,) first triangle of every cell, then m."""
    cell_corners: np.ndarray
    """(c, 8, 4) homogeneous corners of every cell's bounding box [m]."""


def static_mesh(recipe: WorldRecipe, ground_half_size_m: float) -> StaticMesh:
    """Ground, rocks and pegs of the recipe merged into one `StaticMesh`."""
    parts = [ground_part(ground_half_size_m), rock_part(recipe), peg_part(recipe)]
    offsets = np.cumsum([0] + [len(p.vertices) for p in parts])[:-1]
    vertices = np.hstack(
        [np.concatenate([getattr(p, name) for p in parts]) for name in ("vertices", "normals", "colors")]
    ).astype(np.float32)
    triangles = np.concatenate([p.triangles + offset for p, offset in zip(parts, offsets)])
    anchors = np.concatenate([p.anchors for p in parts])
    ground = np.isnan(anchors[:, 0])
    grid = np.floor(np.nan_to_num(anchors) / CELL_SIZE_M).astype(np.int64)
    grid -= grid[~ground].min(axis=0, initial=0) - 1
    keys = grid[:, 0] * (grid[:, 1].max() + 1) + grid[:, 1]
    keys[ground] = 0
    _, cell_of_triangle = np.unique(keys, return_inverse=True)
    order = np.argsort(cell_of_triangle, kind="stable")
    triangles, cell_of_triangle = triangles[order], cell_of_triangle[order]
    n_cells = int(cell_of_triangle[-1]) + 1
    cell_starts = np.searchsorted(cell_of_triangle, np.arange(n_cells + 1))
    points = vertices[triangles.reshape(-1), :3]
    low = np.minimum.reduceat(points, 3 * cell_starts[:-1], axis=0).astype(np.float64)
    high = np.maximum.reduceat(points, 3 * cell_starts[:-1], axis=0).astype(np.float64)
    pick = np.array([[(k >> axis) & 1 for axis in range(3)] for k in range(8)], dtype=bool)
    corners = np.where(pick[None, :, :], high[:, None, :], low[:, None, :])
    corners = np.concatenate([corners, np.ones((n_cells, 8, 1))], axis=2)
    return StaticMesh(vertices, triangles.astype(np.uint32), cell_starts, corners)


def visible_cells(corners: np.ndarray, view_projection_matrix: np.ndarray) -> np.ndarray:
    """(c,) bool: cells whose bounding boxes (c, 8, 4) may intersect the view frustum (a box is
    out when all its corners lie outside one clip plane)."""
    clip = corners @ view_projection_matrix.T
    w = clip[..., 3:4]
    below = (clip[..., :3] < -w).all(axis=1)
    above = (clip[..., :3] > w).all(axis=1)
    return ~(below | above).any(axis=1)


def draw_ranges(visible: np.ndarray, cell_starts: np.ndarray) -> list[tuple[int, int]]:
    """(first index, index count) of every run of consecutive visible cells."""
    cells = np.flatnonzero(visible)
    if len(cells) == 0:
        return []
    breaks = np.flatnonzero(np.diff(cells) > 1)
    run_first = cells[np.concatenate([[0], breaks + 1])]
    run_last = cells[np.concatenate([breaks, [len(cells) - 1]])]
    return [(3 * int(cell_starts[a]), 3 * int(cell_starts[b + 1] - cell_starts[a])) for a, b in zip(run_first, run_last)]


def view_projection(view: Sequence[float], projection: Sequence[float], width: int, height: int) -> np.ndarray:
    """Shift @ Flip_y @ P @ V, (4, 4), of PyBullet's column-major view and projection matrices
    for a width x height [px] frame.

    The flip puts the image's top row first in the framebuffer's memory, so a plain read-back
    gives row 0 = top; it reverses the winding of every triangle on screen (front faces are
    clockwise in window coordinates). The shift moves the picture by half a pixel right and up:
    TinyRenderer samples a pixel at its corner where OpenGL samples at its centre, and with the
    shift both renderers cover the same pixels (rock silhouettes then agree to 99.9 %)."""
    v = np.asarray(view, dtype=np.float64).reshape(4, 4).T
    p = np.asarray(projection, dtype=np.float64).reshape(4, 4).T
    shift = np.eye(4)
    shift[0, 3], shift[1, 3] = 1.0 / width, -1.0 / height
    return shift @ np.diag([1.0, -1.0, 1.0, 1.0]) @ p @ v


def _column_major(matrix: np.ndarray) -> bytes:
    return np.ascontiguousarray(np.asarray(matrix).T, dtype="f4").tobytes()


def _eye(view: Sequence[float]) -> tuple[float, float, float]:
    """Camera position [m] of a column-major view matrix V = [R t]: -R^T t."""
    v = np.asarray(view, dtype=np.float64).reshape(4, 4).T
    return tuple(float(c) for c in -v[:3, :3].T @ v[:3, 3])


def _set_llvmpipe_threads(threads: Optional[int]) -> None:
    if threads is not None:
        if threads < 0:
            raise ValueError(f"threads: must be >= 0 (got {threads})")
        os.environ["LP_NUM_THREADS"] = str(int(threads))
    elif "LP_NUM_THREADS" not in os.environ:
        os.environ["LP_NUM_THREADS"] = str(len(os.sched_getaffinity(0)))


class GLRenderer:
    """Off-screen renderer of width x height [px] frames on its own headless EGL context.

    Raises RendererUnavailable when moderngl cannot be imported or no OpenGL >= 3.3 context can be
    made through EGL. samples > 0 turns on multisampling with that many samples (0 = none, the
    look of TinyRenderer). threads: llvmpipe's rasterizer threads (see the module docstring).
    """

    def __init__(self, width: int, height: int, samples: int = 0, threads: Optional[int] = None) -> None:
        self.width, self.height = int(width), int(height)
        if self.width < 1 or self.height < 1:
            raise ValueError(f"frame size must be positive (got {width} x {height})")
        _set_llvmpipe_threads(threads)
        try:
            import moderngl
        except ImportError as exc:
            raise RendererUnavailable(f"the OpenGL renderer needs moderngl (pip install moderngl): {exc}") from exc
        try:
            self._ctx = moderngl.create_context(standalone=True, backend="egl", require=GL_REQUIRED_VERSION)
        except Exception as exc:  # noqa: BLE001 - glcontext raises plain Exceptions for EGL failures
            raise RendererUnavailable(f"no headless EGL OpenGL {GL_REQUIRED_VERSION // 100}.3 context: {exc}") from exc
        self._objects: list[Any] = []
        self._static_vao: Any = None
        self._static_buffers: list[Any] = []
        self._mesh: Optional[StaticMesh] = None
        self._link_vao: Any = None
        self._link_instances: Any = None
        self._links: list[LinkVisual] = []
        self.frame = np.zeros((self.height, self.width, 3), dtype=np.uint8)
        try:
            self._build_pipeline(int(samples))
        except Exception:
            self.close()
            raise
        log.debug("GLRenderer %dx%d on %s", self.width, self.height, self._ctx.info.get("GL_RENDERER"))

    # ---------------------------------------------------------------------------- setup ---
    def _keep(self, obj: Any) -> Any:
        self._objects.append(obj)
        return obj

    def _build_pipeline(self, samples: int) -> None:
        ctx, size = self._ctx, (self.width, self.height)
        samples = min(max(samples, 0), ctx.max_samples)
        color = self._keep(ctx.renderbuffer(size, components=4, samples=samples))
        depth = self._keep(ctx.depth_renderbuffer(size, samples=samples))
        self._fbo = self._keep(ctx.framebuffer(color_attachments=[color], depth_attachment=depth))
        self._resolve = None
        if samples > 0:
            resolved = self._keep(ctx.renderbuffer(size, components=4))
            self._resolve = self._keep(ctx.framebuffer(color_attachments=[resolved]))
        self._static_program = self._keep(ctx.program(vertex_shader=_STATIC_VERTEX_SHADER, fragment_shader=_FRAGMENT_SHADER))
        self._link_program = self._keep(ctx.program(vertex_shader=_LINK_VERTEX_SHADER, fragment_shader=_FRAGMENT_SHADER))
        for program in (self._static_program, self._link_program):
            program["u_light"].value = tuple(float(v) for v in light_direction())
            program["u_coefficients"].value = (AMBIENT, DIFFUSE, SPECULAR, SPECULAR_EXPONENT)
        positions, normals = cylinder_mesh()
        self._link_mesh = self._keep(ctx.buffer(np.hstack([positions, normals]).astype("f4").tobytes()))

    def set_world(self, recipe: WorldRecipe, ground_half_size_m: float) -> None:
        """Upload the static world once: the ground square of half side ground_half_size_m [m]
        at z = 0, the recipe's rocks at their settled poses and its pegs. Replaces a world set
        before."""
        mesh = static_mesh(recipe, ground_half_size_m)
        self._release_static()
        vertices = self._keep(self._ctx.buffer(mesh.vertices.tobytes()))
        indices = self._keep(self._ctx.buffer(mesh.triangles.tobytes()))
        self._static_buffers = [vertices, indices]
        self._static_vao = self._keep(
            self._ctx.vertex_array(
                self._static_program,
                [(vertices, "3f 3f 3f", "in_position", "in_normal", "in_color")],
                index_buffer=indices,
                index_element_size=4,
            )
        )
        self._mesh = mesh
        log.debug(
            "GLRenderer world %s: %d triangles in %d cells", recipe.kind, len(mesh.triangles), len(mesh.cell_starts) - 1
        )

    def set_snake(self, cfg: SnakeConfig) -> None:
        """Take the snake's link cylinders and colours from its URDF (`snake_link_visuals`)."""
        self._links = snake_link_visuals(cfg)
        scale = np.array([np.diag([v.radius_m, v.radius_m, v.length_m, 1.0]) for v in self._links])
        self._link_offsets = np.array([v.offset for v in self._links]) @ scale
        self._link_data = np.zeros((len(self._links), 19), dtype="f4")
        self._link_data[:, 16:] = [v.rgb for v in self._links]
        self._release_links()
        self._link_instances = self._keep(self._ctx.buffer(reserve=self._link_data.nbytes, dynamic=True))
        self._link_vao = self._keep(
            self._ctx.vertex_array(
                self._link_program,
                [
                    (self._link_mesh, "3f 3f", "in_position", "in_normal"),
                    (self._link_instances, "16f 3f/i", "in_model", "in_color"),
                ],
            )
        )

    def _release_static(self) -> None:
        if self._static_vao is not None:
            self._drop([self._static_vao, *self._static_buffers])
            self._static_vao, self._static_buffers, self._mesh = None, [], None

    def _release_links(self) -> None:
        if self._link_vao is not None:
            self._drop([self._link_vao, self._link_instances])
            self._link_vao = self._link_instances = None

    def _drop(self, objects: list[Any]) -> None:
        for obj in objects:
            obj.release()
            self._objects.remove(obj)

    # ---------------------------------------------------------------------------- frame ---
    def render(
        self,
        view: Sequence[float],
        projection: Sequence[float],
        link_positions: Optional[np.ndarray] = None,
        link_orientations: Optional[np.ndarray] = None,
        out: Optional[np.ndarray] = None,
    ) -> np.ndarray:
        """Draw the world and, when poses are given, the snake; read the frame into out (default
        `self.frame`), (height, width, 3) uint8 BGR, row 0 at the top, and return it.

        view, projection: PyBullet's 16-float column-major matrices. link_positions (n, 3) [m],
        link_orientations (n, 4) [x, y, z, w]: the poses of `Snake.link_poses()`, base first.
        """
        frame = self.frame if out is None else out
        if frame.shape != (self.height, self.width, 3) or frame.dtype != np.uint8 or not frame.flags.c_contiguous:
            raise ValueError(f"out: need a C-contiguous ({self.height}, {self.width}, 3) uint8 array")
        ctx = self._ctx
        matrix = view_projection(view, projection, self.width, self.height)
        vp = _column_major(matrix)
        eye = _eye(view)
        self._fbo.use()
        ctx.enable(ctx.DEPTH_TEST | ctx.CULL_FACE)
        ctx.front_face = "cw"
        self._fbo.clear(*BACKGROUND_RGB, 1.0, depth=1.0)
        if self._static_vao is not None:
            self._static_program["u_view_projection"].write(vp)
            self._static_program["u_eye"].value = eye
            for first, count in draw_ranges(visible_cells(self._mesh.cell_corners, matrix), self._mesh.cell_starts):
                self._static_vao.render(first=first, vertices=count)
        if link_positions is not None:
            self._draw_links(vp, eye, link_positions, link_orientations)
        source = self._fbo
        if self._resolve is not None:
            ctx.copy_framebuffer(self._resolve, self._fbo)
            source = self._resolve
        source.read_into(frame, components=3, alignment=1)
        return frame

    def _draw_links(
        self, vp: bytes, eye: tuple[float, float, float], positions: np.ndarray, orientations: Optional[np.ndarray]
    ) -> None:
        if self._link_vao is None:
            raise ValueError("render: link poses given but no snake set (call set_snake first)")
        n = len(self._links)
        positions = np.asarray(positions, dtype=np.float64)
        if orientations is None or positions.shape != (n, 3) or np.shape(orientations) != (n, 4):
            raise ValueError(f"render: need link positions (n, 3) and orientations (n, 4) for the {n} links")
        poses = np.zeros((n, 4, 4))
        poses[:, :3, :3] = quaternion_matrices(orientations)
        poses[:, :3, 3] = positions
        poses[:, 3, 3] = 1.0
        models = poses @ self._link_offsets
        self._link_data[:, :16] = models.transpose(0, 2, 1).reshape(n, 16)
        self._link_instances.write(self._link_data.tobytes())
        self._link_program["u_view_projection"].write(vp)
        self._link_program["u_eye"].value = eye
        self._link_vao.render(instances=n)

    # ------------------------------------------------------------------------- teardown ---
    def close(self) -> None:
        """Release every OpenGL object and the context. Safe to call twice."""
        for obj in reversed(self._objects):
            obj.release()
        self._objects.clear()
        self._static_vao = self._link_vao = None
        if getattr(self, "_ctx", None) is not None:
            self._ctx.release()
            self._ctx = None

    def __enter__(self) -> "GLRenderer":
        return self

    def __exit__(self, *exc_info: object) -> None:
        self.close()
