"""What the OpenGL renderer chooses to send, without OpenGL: the frustum test of bodies, the
back-face test of triangles, and the reuse of a choice while the camera moves little.

The rule under test: every triangle the rasterizer would draw is sent (the picture cannot
change); the ones left out face away or lie outside the view.
"""

from __future__ import annotations

import numpy as np
import pybullet
import pytest

from harness.experiment.glrender import (
    BACK_FACE_MARGIN_M,
    TriangleSelection,
    frustum_planes,
    front_triangles,
    static_mesh,
    view_projection,
    visible_bodies,
)
from harness.worlds.recipe import WorldRecipe

WIDTH, HEIGHT = 320, 240
CUBE_VERTICES = np.array([[x, y, z] for x in (-0.5, 0.5) for y in (-0.5, 0.5) for z in (-0.5, 0.5)]) * 0.1
# 12 triangles, counter-clockwise seen from outside, two per face: -x, +x, -y, +y, -z, +z
CUBE_FACES = np.array(
    [[0, 1, 3], [0, 3, 2], [4, 6, 7], [4, 7, 5], [0, 4, 5], [0, 5, 1],
     [2, 3, 7], [2, 7, 6], [0, 2, 6], [0, 6, 4], [1, 5, 7], [1, 7, 3]]
)  # fmt: skip


def _recipe(positions: np.ndarray) -> WorldRecipe:
    """Cubes of 0.1 m at positions (n, 3) [m], unrotated, as a rock pile's recipe."""
    n = len(positions)
    return WorldRecipe(
        format_version=0, kind="rock_pile", seed=0, key="test", ground_friction=1.0, obstacle_friction=1.0,
        settle_sim_s=0.0, rock_vertices=[CUBE_VERTICES] * n, rock_faces=[CUBE_FACES] * n,
        rock_positions=np.asarray(positions, dtype=float), rock_orientations=np.tile([0.0, 0.0, 0.0, 1.0], (n, 1)),
        rock_masses=np.ones(n), rock_inertia=np.ones((n, 3)), rock_colors=np.tile([0.5, 0.4, 0.3, 1.0], (n, 1)),
        rock_source_index=np.arange(n),
    )  # fmt: skip


def _camera(target, yaw: float = 30.0, pitch: float = -35.0, distance: float = 1.6):
    view = pybullet.computeViewMatrixFromYawPitchRoll(list(map(float, target)), distance, yaw, pitch, 0.0, 2)
    projection = pybullet.computeProjectionMatrixFOV(60.0, WIDTH / HEIGHT, 0.02, 16.0)
    return view, projection, view_projection(view, projection, WIDTH, HEIGHT)


def _eye(view) -> np.ndarray:
    v = np.asarray(view, dtype=float).reshape(4, 4).T
    return -v[:3, :3].T @ v[:3, 3]


def _drawn(mesh, matrix, eye) -> set[tuple[int, int, int]]:
    """Triangles the rasterizer would draw: front-facing (eye strictly in front of the plane)
    with a vertex inside the frustum. A subset of what it is sent is enough for the rule."""
    points = mesh.vertices[mesh.triangles.astype(np.int64), :3].astype(float)  # (m, 3, 3)
    clip = np.concatenate([points, np.ones(points.shape[:2] + (1,))], axis=2) @ matrix.T
    w = clip[..., 3:]
    inside = ((np.abs(clip[..., :3]) <= w) & (w > 0)).all(axis=2).any(axis=1)
    normals = np.cross(points[:, 1] - points[:, 0], points[:, 2] - points[:, 0])
    front = np.einsum("ij,ij->i", normals, eye - points[:, 0]) > 1e-9
    return {tuple(t) for t in mesh.triangles[inside & front]}


def _rows(triangles: np.ndarray) -> set[tuple[int, int, int]]:
    return {tuple(t) for t in triangles}


@pytest.fixture(scope="module")
def grid_mesh():
    xs = np.arange(-2.0, 2.01, 0.25)
    positions = np.array([[x, y, 0.05 + 0.1 * ((i + j) % 3)] for i, x in enumerate(xs) for j, y in enumerate(xs)])
    return static_mesh(_recipe(positions), 3.0)


def test_frustum_planes_are_unit_and_hold_the_view_axis_inside() -> None:
    view, projection, matrix = _camera((0.3, -0.2, 0.0))
    planes = frustum_planes(matrix)
    assert np.allclose(np.linalg.norm(planes[:, :3], axis=1), 1.0)
    eye = _eye(view)
    ahead = eye + 0.5 * (np.array([0.3, -0.2, 0.0]) - eye)  # halfway to the target
    assert (planes[:, :3] @ ahead + planes[:, 3] > 0).all()
    assert (planes[:, :3] @ (2 * eye - ahead) + planes[:, 3] < 0).any()  # behind the camera


def test_visible_bodies_keeps_boxes_in_view_and_drops_those_behind() -> None:
    view, _, matrix = _camera((0.0, 0.0, 0.0))
    eye = _eye(view)
    low = np.array([[-0.05, -0.05, 0.0], 2 * eye - [0.05, 0.05, 0.05], [-50.0, -0.05, 0.0]])
    high = np.array([[0.05, 0.05, 0.1], 2 * eye + [0.05, 0.05, 0.05], [50.0, 0.05, 0.1]])
    assert visible_bodies(low, high, matrix).tolist() == [True, False, True]  # the long box crosses the view


def test_visible_bodies_slack_widens_the_frustum_by_that_distance() -> None:
    _, _, matrix = _camera((0.0, 0.0, 0.0))
    plane = frustum_planes(matrix)[0]
    outside = -plane[:3] * (plane[3] + 0.03)  # a point 0.03 m outside the first plane
    box_low, box_high = outside[None, :] - 1e-4, outside[None, :] + 1e-4
    assert not visible_bodies(box_low, box_high, matrix)[0]
    assert visible_bodies(box_low, box_high, matrix, slack_m=0.035)[0]


def test_front_triangles_of_a_cube_are_the_faces_toward_the_eye() -> None:
    mesh = static_mesh(_recipe(np.array([[0.0, 0.0, 0.05]])), 1.0)
    everything = np.ones(len(mesh.body_starts) - 1, dtype=bool)
    triangles, n_flat = front_triangles(mesh, everything, (2.0, 0.0, 0.05))
    vertices = mesh.vertices[:, :3].astype(float)
    centres = vertices[triangles.astype(np.int64)].mean(axis=1)
    # the ground's two triangles (eye above it) and the cube's +x face
    assert len(triangles) == 4 and n_flat == 4
    assert np.sum(np.isclose(centres[:, 0], 0.05, atol=1e-6)) == 2
    assert np.sum(np.isclose(centres[:, 2], 0.0, atol=1e-6)) == 2


def test_front_triangles_keeps_the_nearly_edge_on_for_the_rasterizer() -> None:
    mesh = static_mesh(_recipe(np.array([[0.0, 0.0, 0.05]])), 1.0)
    everything = np.ones(len(mesh.body_starts) - 1, dtype=bool)
    # the eye just behind the plane of the +z face (z = 0.1): within the margin it is still sent
    eye = (0.0, 0.0, 0.1 - 0.5 * BACK_FACE_MARGIN_M)
    centres = mesh.vertices[front_triangles(mesh, everything, eye)[0].astype(np.int64), :3].mean(axis=1)
    assert np.sum(np.isclose(centres[:, 2], 0.1, atol=1e-6)) == 2


def test_smooth_bodies_come_after_the_flat_ones() -> None:
    recipe = _recipe(np.array([[0.0, 0.0, 0.05]]))
    recipe.peg_positions, recipe.peg_diameter_m, recipe.peg_height_m = np.array([[0.5, 0.0]]), 0.05, 0.3
    mesh = static_mesh(recipe, 1.0)
    assert mesh.body_smooth.tolist() == [False, False, True]
    triangles, n_flat = front_triangles(mesh, np.ones(3, dtype=bool), (2.0, 0.3, 1.0))
    assert 0 < n_flat < len(triangles)
    assert (triangles[:n_flat].astype(np.int64) < mesh.triangles[: mesh.n_flat_triangles].max() + 1).all()


def test_a_fresh_choice_sends_every_triangle_the_rasterizer_draws(grid_mesh) -> None:
    for target, yaw in (((0.0, 0.0, 0.0), 30.0), ((1.2, -0.7, 0.0), 150.0), ((-1.9, 1.9, 0.0), -80.0)):
        view, projection, matrix = _camera(target, yaw=yaw)
        selection = TriangleSelection(grid_mesh, reuse_m=0.0)
        selection.update(view, projection, matrix)
        sent = _rows(selection.triangles)
        drawn = _drawn(grid_mesh, matrix, _eye(view))
        assert drawn and drawn <= sent
        assert len(sent) < 0.5 * len(grid_mesh.triangles), "the choice left out nothing: culling does not work"


def test_a_kept_choice_still_sends_every_triangle_drawn_after_the_camera_moved(grid_mesh) -> None:
    selection = TriangleSelection(grid_mesh, reuse_m=0.05)
    path = [(-1.0 + 0.004 * k, 0.3 - 0.002 * k, 0.0) for k in range(60)]  # 4.5 mm per frame
    for target in path:
        view, projection, matrix = _camera(target)
        selection.update(view, projection, matrix)
        assert _drawn(grid_mesh, matrix, _eye(view)) <= _rows(selection.triangles)
    assert 4 <= selection.choices <= 8  # 0.27 m in steps of 4.5 mm: a new choice every 0.05 m


def test_a_turned_or_reprojected_camera_chooses_again(grid_mesh) -> None:
    selection = TriangleSelection(grid_mesh)
    view, projection, matrix = _camera((0.0, 0.0, 0.0))
    assert selection.update(view, projection, matrix)
    assert not selection.update(view, projection, matrix)
    view2, projection2, matrix2 = _camera((0.0, 0.0, 0.0), yaw=31.0)
    assert selection.update(view2, projection2, matrix2)
    wide = pybullet.computeProjectionMatrixFOV(70.0, WIDTH / HEIGHT, 0.02, 16.0)
    assert selection.update(view2, wide, view_projection(view2, wide, WIDTH, HEIGHT))
    assert selection.choices == 3
