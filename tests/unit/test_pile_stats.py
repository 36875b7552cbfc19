"""Pile statistics from a hand-made recipe, without a simulator."""

from __future__ import annotations

import math

import numpy as np
import pytest

from harness.worlds.pile_stats import convex_hull_2d, pile_stats
from harness.worlds.recipe import WorldRecipe

HALF_M = 0.1
"""Half side of the cube rocks [m]."""


def _cube_recipe(positions: list[list[float]], orientations: list[list[float]]) -> WorldRecipe:
    corners = np.array([[x, y, z] for x in (-HALF_M, HALF_M) for y in (-HALF_M, HALF_M) for z in (-HALF_M, HALF_M)])
    n = len(positions)
    return WorldRecipe(
        format_version=2,
        kind="rock_pile",
        seed=0,
        key="rock_pile-test",
        ground_friction=1.0,
        obstacle_friction=0.8,
        rock_vertices=[corners.copy() for _ in range(n)],
        rock_faces=[np.zeros((0, 3), dtype=np.int64) for _ in range(n)],
        rock_positions=np.array(positions, dtype=np.float64),
        rock_orientations=np.array(orientations, dtype=np.float64),
        rock_masses=np.ones(n),
        rock_inertia=np.ones((n, 3)),
        rock_colors=np.ones((n, 4)),
        rock_source_index=np.arange(n, dtype=np.int64),
        rock_static=True,
        settle_sim_s=1.0,
    )


def test_stats_of_three_cubes():
    turn_z = [0.0, 0.0, math.sin(math.pi / 8), math.cos(math.pi / 8)]  # 45 degrees about z
    tilt_x = [math.sin(math.pi / 8), 0.0, 0.0, math.cos(math.pi / 8)]  # 45 degrees about x
    recipe = _cube_recipe(
        positions=[[-0.5, -0.5, HALF_M], [0.5, 0.5, 0.25], [0.5, -0.5, HALF_M * math.sqrt(2)]],
        orientations=[[0.0, 0.0, 0.0, 1.0], turn_z, tilt_x],
    )
    stats = pile_stats(recipe, (2.0, 2.0), grid_m=0.002)
    assert stats.rocks_per_m2 == pytest.approx(3 / 4.0)
    tops = np.array([2 * HALF_M, 0.25 + HALF_M, 2 * HALF_M * math.sqrt(2)])
    assert stats.top_height_median_m == pytest.approx(np.median(tops))
    assert stats.top_height_p10_m == pytest.approx(np.percentile(tops, 10))
    assert stats.top_height_p90_m == pytest.approx(np.percentile(tops, 90))
    # Footprints: two squares of side 0.2 m and the tilted cube's 0.2 x 0.2 sqrt(2) rectangle.
    footprint = 2 * (2 * HALF_M) ** 2 + (2 * HALF_M) * (2 * HALF_M * math.sqrt(2))
    assert stats.ground_covered == pytest.approx(footprint / 4.0, rel=0.02)


def test_ground_outside_the_region_and_overlaps_count_once():
    recipe = _cube_recipe(
        positions=[[0.0, 0.0, HALF_M], [0.0, 0.0, 3 * HALF_M], [0.5, 0.0, HALF_M]],
        orientations=[[0.0, 0.0, 0.0, 1.0]] * 3,
    )
    stats = pile_stats(recipe, (1.0, 1.0), grid_m=0.002)
    # The stacked cubes cover one square; the cube at x = 0.5 has half its footprint outside.
    assert stats.ground_covered == pytest.approx(1.5 * (2 * HALF_M) ** 2, rel=0.02)
    assert stats.rocks_per_m2 == pytest.approx(3.0)


def test_convex_hull_2d_is_counter_clockwise_without_inner_points():
    square = np.array([[0, 0], [1, 0], [1, 1], [0, 1], [0.5, 0.5], [0.5, 0.0]], dtype=np.float64)
    hull = convex_hull_2d(square)
    assert len(hull) == 4 and {tuple(p) for p in hull} == {(0, 0), (1, 0), (1, 1), (0, 1)}
    x, y = hull[:, 0], hull[:, 1]
    assert 0.5 * np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y) == pytest.approx(1.0)
