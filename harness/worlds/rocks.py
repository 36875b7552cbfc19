"""Random convex rocks (docs/MODEL.md, "Rocks and the pile"), simulator-free.

A rock is a trimesh icosphere whose vertices are displaced along their normals, squashed once or
twice along randomly rotated axes, then replaced by its convex hull and recentred on its centre of
mass. Every random choice comes from the `numpy.random.Generator` passed in, so the same generator
state gives bitwise-identical vertices.
"""

from __future__ import annotations

import logging
from typing import TYPE_CHECKING

import numpy as np

from harness.core.errors import WorldBuildError

if TYPE_CHECKING:
    import trimesh

logger = logging.getLogger(__name__)

MAX_ROCK_TRIES = 10


def _trimesh():
    """trimesh (and the scipy it pulls in) only when rocks are made: a batch worker that loads a
    cached world never needs it, and importing it cost ~0.7 s per spawned worker."""
    import trimesh

    return trimesh
"""Fresh draws allowed before a rock that is not a valid convex solid is an error [-]."""


def random_rotation(rng: np.random.Generator) -> np.ndarray:
    """Uniformly distributed rotation matrix (3, 3), from a uniform unit quaternion (Shoemake)."""
    return quaternion_to_matrix(random_quaternion(rng))


def random_quaternion(rng: np.random.Generator) -> np.ndarray:
    """Uniformly distributed unit quaternion (4,), PyBullet's order [x, y, z, w]."""
    u1, u2, u3 = rng.uniform(0.0, 1.0, size=3)
    a, b = np.sqrt(1.0 - u1), np.sqrt(u1)
    return np.array(
        [a * np.sin(2 * np.pi * u2), a * np.cos(2 * np.pi * u2), b * np.sin(2 * np.pi * u3), b * np.cos(2 * np.pi * u3)]
    )


def quaternion_to_matrix(quat_xyzw: np.ndarray) -> np.ndarray:
    """Rotation matrix (3, 3) of a unit quaternion [x, y, z, w]."""
    x, y, z, w = np.asarray(quat_xyzw, dtype=np.float64) / np.linalg.norm(quat_xyzw)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def _check_arguments(radius: float, irregularity: float, squash_range: tuple[float, float], subdivisions: int) -> None:
    if not radius > 0:
        raise ValueError(f"radius: must be > 0 [m] (got {radius})")
    if not 0 <= irregularity < 1:
        raise ValueError(f"irregularity: must be in [0, 1) (got {irregularity})")
    lo, hi = squash_range
    if not 0 < lo <= hi:
        raise ValueError(f"squash_range: need 0 < min <= max (got [{lo}, {hi}])")
    if subdivisions < 1:
        raise ValueError(f"subdivisions: must be >= 1 (got {subdivisions})")


def _draw_points(
    rng: np.random.Generator, radius: float, irregularity: float, squash_range: tuple[float, float], subdivisions: int
) -> np.ndarray:
    """Displaced, rotated and squashed icosphere vertices (n, 3) [m]."""
    sphere = _trimesh().creation.icosphere(subdivisions=subdivisions, radius=radius)
    points = np.array(sphere.vertices, dtype=np.float64)
    normals = points / np.linalg.norm(points, axis=1, keepdims=True)
    offsets = rng.uniform(-irregularity, irregularity, size=len(points)) * radius
    points = points + normals * offsets[:, None]
    n_squashes = int(rng.integers(1, 3))
    for _ in range(n_squashes):
        rotation = random_rotation(rng)
        factors = rng.uniform(squash_range[0], squash_range[1], size=3)
        points = (points @ rotation.T) * factors
    return points


def _hull(points: np.ndarray) -> trimesh.Trimesh | None:
    """Convex hull recentred on its centre of mass, or None when it is not a valid solid."""
    try:
        hull = _trimesh().convex.convex_hull(points)
    except Exception as exc:  # qhull raises several types on degenerate input
        logger.debug("convex hull failed: %s", exc)
        return None
    if not (hull.is_watertight and hull.is_convex and hull.is_winding_consistent and hull.volume > 0):
        return None
    hull.apply_translation(-hull.center_mass)
    return hull


def make_rock(
    rng: np.random.Generator,
    radius: float,
    irregularity: float,
    squash_range: tuple[float, float],
    subdivisions: int,
) -> trimesh.Trimesh:
    """A random convex rock, centred on its centre of mass (uniform density).

    radius: icosphere radius before displacement and squashing [m].
    irregularity: vertices move along their normals by U(-irregularity, +irregularity) * radius [-].
    squash_range: (min, max) axis scale factor; each of the one or two squashes scales the three
        axes of a random rotation of the rock by factors drawn uniformly in this range [-].
    subdivisions: icosphere subdivisions (2 gives 162 template vertices) [-].

    Returns a convex, watertight, consistently wound trimesh (faces outward). A draw that does not
    give a valid solid is redrawn from the same generator (deterministic), up to MAX_ROCK_TRIES.
    """
    _check_arguments(radius, irregularity, squash_range, subdivisions)
    for _ in range(MAX_ROCK_TRIES):
        hull = _hull(_draw_points(rng, radius, irregularity, squash_range, subdivisions))
        if hull is not None:
            return hull
    raise WorldBuildError(
        f"rock: no valid convex rock in {MAX_ROCK_TRIES} draws with radius={radius}, "
        f"irregularity={irregularity}, squash={list(squash_range)}, subdivisions={subdivisions}"
    )


def principal_frame(rock: trimesh.Trimesh, density: float) -> tuple[trimesh.Trimesh, np.ndarray]:
    """The rock rotated so its principal axes of inertia are its local axes.

    density: [kg/m^3]. Returns (rotated rock, principal moments (3,) [kg m^2]). With the body
    frame on the principal axes, PyBullet's inertial frame equals the body frame, so the pose it
    reports is the pose of the vertices, and `localInertiaDiagonal` is the exact inertia.
    """
    moments, axes = np.linalg.eigh(np.asarray(rock.moment_inertia, dtype=np.float64))
    if np.linalg.det(axes) < 0:
        axes[:, 2] = -axes[:, 2]
    vertices = np.asarray(rock.vertices, dtype=np.float64) @ axes
    aligned = _trimesh().Trimesh(vertices=vertices, faces=np.asarray(rock.faces), process=False)
    return aligned, moments * density
