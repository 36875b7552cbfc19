"""What a settled rock pile looks like from above, computed from its `WorldRecipe` (no simulator).

- rocks per m^2: the recipe's rocks over the area of region_m;
- rock-top heights: per rock, the largest z of its hull vertices in the world frame [m];
- ground covered: the fraction of a regular grid of points over region_m (centred on the origin)
  that lie under some rock, i.e. inside the xy convex hull of that rock's world-frame vertices.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from harness.worlds.recipe import WorldRecipe
from harness.worlds.rocks import quaternion_to_matrix

COVER_GRID_M = 0.01
"""Spacing of the grid points that measure the covered ground [m]."""


@dataclass(frozen=True)
class PileStats:
    rocks_per_m2: float
    """Rocks in the recipe per m^2 of region_m [1/m^2]."""
    top_height_median_m: float
    """Median rock-top height above the ground [m]."""
    top_height_p10_m: float
    """10th percentile of the rock-top heights [m]."""
    top_height_p90_m: float
    """90th percentile of the rock-top heights [m]."""
    ground_covered: float
    """Fraction of the region's ground under some rock [-]."""


def pile_stats(recipe: WorldRecipe, region_m: tuple[float, float], grid_m: float = COVER_GRID_M) -> PileStats:
    """Statistics of the rock pile in `recipe` over region_m = (x, y) [m] (centred on the origin)."""
    world = rock_world_vertices(recipe)
    tops = np.array([v[:, 2].max() for v in world]) if world else np.zeros(0)
    p10, median, p90 = np.percentile(tops, [10, 50, 90]) if len(tops) else (0.0, 0.0, 0.0)
    return PileStats(
        rocks_per_m2=recipe.n_rocks / (float(region_m[0]) * float(region_m[1])),
        top_height_median_m=float(median),
        top_height_p10_m=float(p10),
        top_height_p90_m=float(p90),
        ground_covered=ground_covered(world, region_m, grid_m),
    )


def rock_world_vertices(recipe: WorldRecipe) -> list[np.ndarray]:
    """Per rock (n_v, 3) hull vertices in the world frame: R(q) v + p [m]."""
    return [
        np.asarray(vertices) @ quaternion_to_matrix(orientation).T + position
        for vertices, position, orientation in zip(recipe.rock_vertices, recipe.rock_positions, recipe.rock_orientations)
    ]


def ground_covered(world_vertices: list[np.ndarray], region_m: tuple[float, float], grid_m: float) -> float:
    """Fraction of the grid points (spacing grid_m, cell centres over region_m centred on the
    origin) inside the xy convex hull of at least one rock's world-frame vertices [-]."""
    half = np.array(region_m, dtype=np.float64) / 2.0
    counts = np.maximum(np.round(2.0 * half / grid_m).astype(int), 1)
    xs = -half[0] + (np.arange(counts[0]) + 0.5) * (2.0 * half[0] / counts[0])
    ys = -half[1] + (np.arange(counts[1]) + 0.5) * (2.0 * half[1] / counts[1])
    covered = np.zeros((counts[0], counts[1]), dtype=bool)
    for vertices in world_vertices:
        hull = convex_hull_2d(vertices[:, :2])
        lo, hi = hull.min(axis=0), hull.max(axis=0)
        ix = np.flatnonzero((xs >= lo[0]) & (xs <= hi[0]))
        iy = np.flatnonzero((ys >= lo[1]) & (ys <= hi[1]))
        if not len(ix) or not len(iy) or len(hull) < 3:
            continue
        gx, gy = np.meshgrid(xs[ix], ys[iy], indexing="ij")
        inside = np.ones(gx.shape, dtype=bool)
        # Counter-clockwise hull: a point is inside when it is left of (or on) every edge.
        for a, b in zip(hull, np.roll(hull, -1, axis=0)):
            inside &= (b[0] - a[0]) * (gy - a[1]) - (b[1] - a[1]) * (gx - a[0]) >= 0.0
        covered[ix[0] : ix[-1] + 1, iy[0] : iy[-1] + 1] |= inside
    return float(covered.mean())


def convex_hull_2d(points: np.ndarray) -> np.ndarray:
    """(k, 2) counter-clockwise convex hull of (n, 2) points, without collinear points
    (Andrew's monotone chain)."""
    pts = np.unique(np.asarray(points, dtype=np.float64), axis=0)
    if len(pts) < 3:
        return pts

    def half(chain_points: np.ndarray) -> list[np.ndarray]:
        chain: list[np.ndarray] = []
        for p in chain_points:
            while len(chain) >= 2 and _cross(chain[-2], chain[-1], p) <= 0.0:
                chain.pop()
            chain.append(p)
        return chain

    lower, upper = half(pts), half(pts[::-1])
    return np.array(lower[:-1] + upper[:-1])


def _cross(o: np.ndarray, a: np.ndarray, b: np.ndarray) -> float:
    return float((a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0]))
