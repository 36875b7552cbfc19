"""Off-screen OpenGL renderer of a world and the snake: moderngl on a headless EGL context.

A drop-in for `FrameRenderer` (TinyRenderer) that draws the same pictures several times faster
on a large rock pile: the static world (ground, rocks, pegs) is uploaded once as one indexed
vertex buffer, ordered by CELL_SIZE_M ground cells so that neighbouring bodies lie next to each
other in it; per frame only what may be seen of it is drawn (see "Cost" below), and only the
snake's links are sent, as instances of one cylinder mesh. It works without a GPU (Mesa's
software rasterizer, llvmpipe), and it does not need a PyBullet client.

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

Cost: on Mesa's llvmpipe a frame of the 3150-rock pile is bound by the triangles sent, not by
pixels (an 80x60 frame of the same view costs about 75 % of a 320x240 one; the visible rocks'
triangles cover about 1.4 px each). So the renderer sends as few triangles, with as few outputs
per vertex, as it can without changing a pixel (`TriangleSelection`): only bodies whose bounding
box meets the view, and of those only the triangles that may face the eye (about half; the
rasterizer's own culling still decides the edge-on ones), a choice kept while the camera moves
less than SELECTION_REUSE_M. Rock faces get their normal from the screen-space derivatives of
the position and their colour as a `flat` output; the specular power is a product, not `pow`;
the frame is read back in the framebuffer's own 4-channel layout.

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

import cv2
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

BACK_FACE_MARGIN_M = 1e-4
"""Triangles whose plane the eye lies less than this behind are sent even so, and culled by
the rasterizer (`front_triangles`) [m]: well above the rounding of the test in float32 (about
1e-6 m at 10 m from the origin)."""
SELECTION_REUSE_M = 0.05
"""How far the eye may move before the triangles to send are chosen again [m]
(`TriangleSelection`): a follow camera moves a few mm per frame, and the slack this adds sends
about 1 % more triangles."""
CELL_SIZE_M = 0.5
"""Side of the square ground cells the static world's bodies are ordered by, so that bodies
drawn together lie together in the index buffer [m]."""

_SPECULAR_TERM = (
    "reflected_z * reflected_z" if SPECULAR_EXPONENT == 2.0 else f"pow(reflected_z, {float(SPECULAR_EXPONENT)!r})"
)
"""GLSL of max(r_z, 0)^SPECULAR_EXPONENT for reflected_z >= 0: a product, not `pow`, for the
default exponent (llvmpipe evaluates `pow` through exp2 and log2 on every fragment)."""

_LIGHTING = """
uniform vec3 u_light;
uniform vec3 u_coefficients;
vec4 lit(vec3 n, vec3 base) {
    float cos_light = dot(n, u_light);
    float reflected_z = max(2.0 * cos_light * n.z - u_light.z, 0.0);
    float shade = u_coefficients.x + u_coefficients.y * max(cos_light, 0.0) + u_coefficients.z * SPECULAR_TERM;
    vec3 color = min(floor(base * shade * 255.0) / 255.0, 1.0);
    return vec4(color.bgr, 1.0);
}
""".replace("SPECULAR_TERM", _SPECULAR_TERM)
"""TinyRenderer's light model in GLSL (`shade` in numpy), BGR out for a plain read-back."""

_FLAT_VERTEX_SHADER = """
#version 330
uniform mat4 u_view_projection;
in vec3 in_position;
in vec3 in_color;
out vec3 v_position;
flat out vec3 v_color;
void main() {
    gl_Position = u_view_projection * vec4(in_position, 1.0);
    v_position = in_position;
    v_color = in_color;
}
"""
_FLAT_FRAGMENT_SHADER = (
    """
#version 330
uniform vec3 u_eye;
in vec3 v_position;
flat in vec3 v_color;
out vec4 f_color;
"""
    + _LIGHTING
    + """
void main() {
    // The face's normal is that of the triangle's plane, turned toward the eye.
    vec3 n = normalize(cross(dFdx(v_position), dFdy(v_position)));
    if (dot(n, u_eye - v_position) < 0.0) {
        n = -n;
    }
    f_color = lit(n, v_color);
}
"""
)
_SMOOTH_VERTEX_SHADER = """
#version 330
uniform mat4 u_view_projection;
in vec3 in_position;
in vec3 in_normal;
in vec3 in_color;
out vec3 v_normal;
out vec3 v_color;
void main() {
    gl_Position = u_view_projection * vec4(in_position, 1.0);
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
out vec3 v_normal;
out vec3 v_color;
void main() {
    gl_Position = u_view_projection * (in_model * vec4(in_position, 1.0));
    v_normal = mat3(in_model) * in_normal;
    v_color = in_color;
}
"""
_SMOOTH_FRAGMENT_SHADER = (
    """
#version 330
in vec3 v_normal;
in vec3 v_color;
out vec4 f_color;
"""
    + _LIGHTING
    + """
void main() {
    f_color = lit(normalize(v_normal), v_color);
}
"""
)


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
    """Triangles of one kind of static body, in body order."""

    vertices: np.ndarray
    """(n, 3) world positions [m]."""
    normals: np.ndarray
    """(n, 3) unit normals of smooth parts; ignored (zero) for flat ones."""
    colors: np.ndarray
    """(n, 3) unlit RGB in [0, 1]."""
    triangles: np.ndarray
    """(m, 3) vertex indices into this part, counter-clockwise seen from outside."""
    bodies: np.ndarray
    """(m,) index of the body within this part that each triangle belongs to, non-decreasing."""
    anchors: np.ndarray
    """(b, 2) ground point [x, y] [m] each body stands on (decides its cell), NaN rows for the
    ground itself (a cell of its own)."""
    smooth: bool
    """True: lit by the vertex normals (cylinders); False: flat-shaded, by each face's plane."""


def ground_part(half_size_m: float) -> MeshPart:
    """The ground's top face, a square of half side half_size_m [m] at z = 0."""
    s = float(half_size_m)
    vertices = np.array([[-s, -s, 0.0], [s, -s, 0.0], [s, s, 0.0], [-s, s, 0.0]])
    return MeshPart(
        vertices=vertices,
        normals=np.zeros((4, 3)),
        colors=np.tile(GROUND_RGB, (4, 1)),
        triangles=np.array([[0, 1, 2], [0, 2, 3]]),
        bodies=np.zeros(2, dtype=np.int64),
        anchors=np.full((1, 2), np.nan),
        smooth=False,
    )


def rock_part(recipe: WorldRecipe) -> MeshPart:
    """Every rock's hull at its settled pose, flat-shaded, in its colour."""
    if recipe.n_rocks == 0:
        empty = np.zeros((0, 3))
        return MeshPart(empty, empty, empty, np.zeros((0, 3), np.int64), np.zeros(0, np.int64), np.zeros((0, 2)), False)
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
        bodies=rock_of_face,
        anchors=np.asarray(recipe.rock_positions, dtype=np.float64)[:, :2],
        smooth=False,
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
        bodies=np.repeat(np.arange(n), per_peg),
        anchors=np.asarray(recipe.peg_positions, dtype=np.float64).reshape(n, 2),
        smooth=True,
    )


@dataclass(frozen=True)
class StaticMesh:
    """The static world as one indexed mesh: its bodies (the ground, every rock, every peg) one
    after another, flat-shaded bodies first, each kind ordered by CELL_SIZE_M ground cell."""

    vertices: np.ndarray
    """(n, 9) float32 rows: position [m], normal (zero for flat-shaded bodies), unlit RGB."""
    triangles: np.ndarray
    """(m, 3) uint32 vertex indices, body by body."""
    body_starts: np.ndarray
    """(b + 1,) first triangle of every body, then m."""
    body_low: np.ndarray
    """(b, 3) lower corner of every body's axis-aligned bounding box [m]."""
    body_high: np.ndarray
    """(b, 3) upper corner [m]."""
    body_smooth: np.ndarray
    """(b,) bool: the body is lit by its vertex normals (else flat-shaded); flat bodies first."""
    planes: np.ndarray
    """(m, 4) float32 plane [n, -n . a] of every triangle (a, b, c): n = unit (b - a) x (c - a),
    the outward normal; zero for a degenerate triangle."""

    @property
    def n_flat_triangles(self) -> int:
        """Triangles of the flat-shaded bodies, which come first."""
        return int(self.body_starts[np.count_nonzero(~self.body_smooth)])


def static_mesh(recipe: WorldRecipe, ground_half_size_m: float) -> StaticMesh:
    """Ground, rocks and pegs of the recipe merged into one `StaticMesh`."""
    parts = [ground_part(ground_half_size_m), rock_part(recipe), peg_part(recipe)]
    vertex_offsets = np.cumsum([0] + [len(p.vertices) for p in parts])[:-1]
    body_offsets = np.cumsum([0] + [len(p.anchors) for p in parts])[:-1]
    vertices = np.hstack(
        [np.concatenate([getattr(p, name) for p in parts]) for name in ("vertices", "normals", "colors")]
    ).astype(np.float32)
    triangles = np.concatenate([p.triangles + offset for p, offset in zip(parts, vertex_offsets)])
    body_of_triangle = np.concatenate([p.bodies + offset for p, offset in zip(parts, body_offsets)])
    anchors = np.concatenate([p.anchors for p in parts])
    smooth = np.concatenate([np.full(len(p.anchors), p.smooth) for p in parts])
    ground = np.isnan(anchors[:, 0])
    grid = np.floor(np.nan_to_num(anchors) / CELL_SIZE_M).astype(np.int64)
    grid -= grid[~ground].min(axis=0, initial=0) - 1
    cell = grid[:, 0] * (grid[:, 1].max() + 1) + grid[:, 1]
    cell[ground] = 0
    body_order = np.lexsort((np.arange(len(anchors)), cell, smooth))
    rank = np.empty_like(body_order)
    rank[body_order] = np.arange(len(body_order))
    order = np.argsort(rank[body_of_triangle], kind="stable")
    triangles = triangles[order]
    counts = np.bincount(body_of_triangle, minlength=len(anchors))[body_order]
    body_starts = np.concatenate([[0], np.cumsum(counts)])
    points = vertices[triangles.reshape(-1), :3].astype(np.float64)
    low = np.minimum.reduceat(points, 3 * body_starts[:-1], axis=0)
    high = np.maximum.reduceat(points, 3 * body_starts[:-1], axis=0)
    corners = points.reshape(-1, 3, 3)
    normals = np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0])
    lengths = np.linalg.norm(normals, axis=1, keepdims=True)
    normals = np.divide(normals, lengths, out=np.zeros_like(normals), where=lengths > 0)
    planes = np.column_stack([normals, -np.einsum("ij,ij->i", normals, corners[:, 0])]).astype(np.float32)
    return StaticMesh(vertices, triangles.astype(np.uint32), body_starts, low, high, smooth[body_order], planes)


def frustum_planes(view_projection_matrix: np.ndarray) -> np.ndarray:
    """(6, 4) planes [n, d] of the view frustum of a (4, 4) view-projection matrix, n a unit
    normal pointing inward: a point x is inside when n . x + d >= 0 for all six (that is
    -w <= x, y, z <= w in clip space), and n . x + d is its distance from the plane [m]."""
    m = np.asarray(view_projection_matrix, dtype=np.float64)
    planes = np.concatenate([m[3] + m[:3], m[3] - m[:3]])
    return planes / np.linalg.norm(planes[:, :3], axis=1, keepdims=True)


def visible_bodies(low: np.ndarray, high: np.ndarray, view_projection_matrix: np.ndarray, slack_m: float = 0.0) -> np.ndarray:
    """(b,) bool: bodies whose axis-aligned bounding boxes (b, 3) low..high [m] may intersect the
    view frustum widened by slack_m [m] (a box is out when it lies wholly outside one of the
    frustum's planes, by more than slack_m)."""
    planes = frustum_planes(view_projection_matrix)
    centre, half = (low + high) / 2, (high - low) / 2
    reach = centre @ planes[:, :3].T + planes[:, 3] + half @ np.abs(planes[:, :3]).T
    return (reach >= -slack_m).all(axis=1)


def front_triangles(
    mesh: StaticMesh, visible: np.ndarray, eye: Sequence[float], margin_m: float = BACK_FACE_MARGIN_M
) -> tuple[np.ndarray, int]:
    """The triangles of the visible bodies (b,) bool that may face the eye (3,) [m]: (k, 3)
    uint32 vertex indices in the mesh's order, and how many of them come first from flat-shaded
    bodies.

    A triangle is left out when the eye lies more than margin_m [m] behind its plane: it faces
    away, and the rasterizer's face culling would drop it anyway. Those nearer to edge-on are
    kept and left to that culling, which decides exactly; so the picture is the same as when
    every triangle is sent."""
    bodies = np.flatnonzero(visible)
    starts, ends = mesh.body_starts[bodies], mesh.body_starts[bodies + 1]
    lengths = ends - starts
    picked = np.arange(int(lengths.sum())) + np.repeat(starts - np.cumsum(lengths) + lengths, lengths)
    eye_h = np.append(np.asarray(eye, dtype=np.float64), 1.0).astype(np.float32)
    kept = picked[np.take(mesh.planes, picked, axis=0) @ eye_h >= -margin_m]
    return np.take(mesh.triangles, kept, axis=0), int(np.searchsorted(kept, mesh.n_flat_triangles))


class TriangleSelection:
    """The static triangles a frame may show (`visible_bodies`, then `front_triangles`), chosen
    with a slack of reuse_m [m] so that the same choice serves the frames that follow while the
    camera stays near.

    Every plane the choice tests, the frustum's and each triangle's, is a unit-normal plane, so
    a move of the eye by e [m] changes a point's distance from it by at most e; a turn of the
    view's rotation R by at most r per entry (PyBullet's float32 view matrices of one yaw and
    pitch differ by about 1e-7) moves it by at most 3 r L more, L the distance from the eye of
    the farthest point of the world. The choice is kept while e + 3 r (L + e) <= reuse_m and the
    projection is the same; a frame then draws exactly what a fresh choice would give it, because
    the rasterizer still culls and clips every triangle sent."""

    MAX_TURN = 1e-5
    """Largest change of any entry of the view's rotation for which a choice is kept [-]."""

    def __init__(self, mesh: StaticMesh, reuse_m: float = SELECTION_REUSE_M) -> None:
        self.mesh, self.reuse_m = mesh, float(reuse_m)
        self.triangles = np.zeros((0, 3), dtype=np.uint32)
        """(k, 3) the chosen triangles, flat-shaded bodies' first."""
        self.n_flat = 0
        """How many of them are flat-shaded."""
        self.choices = 0
        """How many times a choice was made (not kept)."""
        self._eye: Optional[np.ndarray] = None
        self._rotation = np.zeros((3, 3))
        self._projection: tuple[float, ...] = ()
        self._reach = 0.0
        pick = np.array([[(k >> axis) & 1 for axis in range(3)] for k in range(8)], dtype=bool)
        self._corners = np.where(pick, mesh.body_high.max(axis=0), mesh.body_low.min(axis=0))
        """(8, 3) corners of the box around the whole world [m]."""

    def update(self, view: Sequence[float], projection: Sequence[float], view_projection_matrix: np.ndarray) -> bool:
        """Choose for this frame's camera, or keep the last choice while it is valid (see the
        class). Returns True when the choice changed."""
        rotation = np.asarray(view, dtype=np.float64).reshape(4, 4).T[:3, :3]
        eye = np.array(_eye(view))
        projection = tuple(float(x) for x in projection)
        if self._eye is not None and projection == self._projection:
            turn = float(np.abs(rotation - self._rotation).max())
            moved = float(np.linalg.norm(eye - self._eye))
            if turn <= self.MAX_TURN and moved + 3.0 * turn * (self._reach + moved) <= self.reuse_m:
                return False
        mesh = self.mesh
        visible = visible_bodies(mesh.body_low, mesh.body_high, view_projection_matrix, self.reuse_m)
        self.triangles, self.n_flat = front_triangles(mesh, visible, eye, BACK_FACE_MARGIN_M + self.reuse_m)
        self._eye, self._rotation, self._projection = eye, rotation, projection
        self._reach = float(np.linalg.norm(self._corners - eye, axis=1).max(initial=0.0))
        self.choices += 1
        return True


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


def egl_problem() -> str | None:
    """Why no headless EGL OpenGL 3.3 context can be made here (None when one can): the check a
    video run makes once before its trials (about 0.2 s with Mesa's llvmpipe)."""
    try:
        import moderngl
    except ImportError as exc:
        return f"moderngl cannot be imported ({exc})"
    try:
        ctx = moderngl.create_context(standalone=True, backend="egl", require=GL_REQUIRED_VERSION)
    except Exception as exc:  # noqa: BLE001 - glcontext raises plain Exceptions for EGL failures
        return str(exc) or exc.__class__.__name__
    ctx.release()
    return None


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
        self._static_vaos: dict[bool, Any] = {}
        self._static_buffers: list[Any] = []
        self._mesh: Optional[StaticMesh] = None
        self._selection: Optional[TriangleSelection] = None
        self._link_vao: Any = None
        self._link_instances: Any = None
        self._links: list[LinkVisual] = []
        self.frame = np.zeros((self.height, self.width, 3), dtype=np.uint8)
        self._rgba = np.zeros((self.height, self.width, 4), dtype=np.uint8)
        """The framebuffer's own 4-channel layout: read back as is and cut to 3 channels, ten
        times faster in Mesa than a 3-channel read-back."""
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
        self._flat_program = self._keep(ctx.program(vertex_shader=_FLAT_VERTEX_SHADER, fragment_shader=_FLAT_FRAGMENT_SHADER))
        self._smooth_program = self._keep(
            ctx.program(vertex_shader=_SMOOTH_VERTEX_SHADER, fragment_shader=_SMOOTH_FRAGMENT_SHADER)
        )
        self._link_program = self._keep(ctx.program(vertex_shader=_LINK_VERTEX_SHADER, fragment_shader=_SMOOTH_FRAGMENT_SHADER))
        for program in (self._flat_program, self._smooth_program, self._link_program):
            program["u_light"].value = tuple(float(v) for v in light_direction())
            program["u_coefficients"].value = (AMBIENT, DIFFUSE, SPECULAR)
        positions, normals = cylinder_mesh()
        self._link_mesh = self._keep(ctx.buffer(np.hstack([positions, normals]).astype("f4").tobytes()))

    def set_world(self, recipe: WorldRecipe, ground_half_size_m: float) -> None:
        """Upload the static world once: the ground square of half side ground_half_size_m [m]
        at z = 0, the recipe's rocks at their settled poses and its pegs. Replaces a world set
        before."""
        mesh = static_mesh(recipe, ground_half_size_m)
        self._release_static()
        vertices = self._keep(self._ctx.buffer(mesh.vertices.tobytes()))
        # Rewritten every frame with the triangles that may be seen (`front_triangles`).
        indices = self._keep(self._ctx.buffer(reserve=max(mesh.triangles.nbytes, 12), dynamic=True))
        self._static_buffers = [vertices, indices]
        formats = {
            False: (self._flat_program, "3f 12x 3f", "in_position", "in_color"),
            True: (self._smooth_program, "3f 3f 3f", "in_position", "in_normal", "in_color"),
        }
        self._static_vaos = {
            smooth: self._keep(
                self._ctx.vertex_array(program, [(vertices, *layout)], index_buffer=indices, index_element_size=4)
            )
            for smooth, (program, *layout) in formats.items()
        }
        self._mesh = mesh
        self._selection = TriangleSelection(mesh)
        log.debug(
            "GLRenderer world %s: %d triangles in %d bodies", recipe.kind, len(mesh.triangles), len(mesh.body_starts) - 1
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
        if self._mesh is not None:
            self._drop([*self._static_vaos.values(), *self._static_buffers])
            self._static_vaos, self._static_buffers, self._mesh, self._selection = {}, [], None, None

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
        self._fbo.use()
        ctx.enable(ctx.DEPTH_TEST | ctx.CULL_FACE)
        ctx.front_face = "cw"
        self._fbo.clear(*BACKGROUND_RGB, 1.0, depth=1.0)
        if self._mesh is not None:
            self._flat_program["u_view_projection"].write(vp)
            self._flat_program["u_eye"].value = _eye(view)
            self._smooth_program["u_view_projection"].write(vp)
            selection = self._selection
            if selection.update(view, projection, matrix) and len(selection.triangles) > 0:
                self._static_buffers[1].write(selection.triangles.tobytes())
            triangles, n_flat = selection.triangles, selection.n_flat
            if n_flat > 0:
                self._static_vaos[False].render(vertices=3 * n_flat)
            if len(triangles) > n_flat:
                self._static_vaos[True].render(first=3 * n_flat, vertices=3 * (len(triangles) - n_flat))
        if link_positions is not None:
            self._draw_links(vp, link_positions, link_orientations)
        source = self._fbo
        if self._resolve is not None:
            ctx.copy_framebuffer(self._resolve, self._fbo)
            source = self._resolve
        source.read_into(self._rgba, components=4, alignment=1)
        cv2.cvtColor(self._rgba, cv2.COLOR_RGBA2RGB, dst=frame)  # drops alpha; the shaders write BGR
        return frame

    def _draw_links(self, vp: bytes, positions: np.ndarray, orientations: Optional[np.ndarray]) -> None:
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
        self._link_vao.render(instances=n)

    # ------------------------------------------------------------------------- teardown ---
    def close(self) -> None:
        """Release every OpenGL object and the context. Safe to call twice."""
        for obj in reversed(self._objects):
            obj.release()
        self._objects.clear()
        self._static_vaos, self._mesh, self._link_vao = {}, None, None
        if getattr(self, "_ctx", None) is not None:
            self._ctx.release()
            self._ctx = None

    def __enter__(self) -> "GLRenderer":
        return self

    def __exit__(self, *exc_info: object) -> None:
        self.close()
