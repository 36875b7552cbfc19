"""Grouping static obstacles (pegs, frozen rocks) into tiles: one PyBullet body per tile.

PyBullet updates every body's bounding box at every step, static or not, so thousands of static
bodies cost more than the robot: 3136 pegs as separate bodies took 657 us per step against 48 us
with none (0.19 us per body per step), and the same pegs in tiles of 16 took 118 us. A tile is
one static body holding up to MAX_SHAPES_PER_BODY neighbouring shapes as a compound.
"""

from __future__ import annotations

import math

import numpy as np

MAX_SHAPES_PER_BODY = 16
"""PyBullet's limit on the shapes of one compound collision or visual shape array:
createCollisionShapeArray drops the rest without an error (measured: 64 pegs asked, 16 hit by
rays)."""
SHAPES_PER_CELL = 8.0
"""Mean shapes per grid cell when grouping into tiles [-]."""


def spatial_tiles(xy: np.ndarray, max_per_tile: int = MAX_SHAPES_PER_BODY) -> list[np.ndarray]:
    """Indices into (n, 2) positions `xy` [m] grouping neighbours into tiles of at most
    `max_per_tile`; every index is in exactly one tile, in a fixed order.

    Positions go into square grid cells holding SHAPES_PER_CELL on average, and a cell with more
    than `max_per_tile` is split along x.
    """
    xy = np.asarray(xy, dtype=np.float64)
    n = len(xy)
    if n == 0:
        return []
    low = xy.min(axis=0)
    extent = np.maximum(xy.max(axis=0) - low, 1e-9)
    if n > SHAPES_PER_CELL:
        cell = math.sqrt(float(extent[0] * extent[1]) * SHAPES_PER_CELL / n)
    else:
        cell = float(extent.max()) + 1.0
    ij = np.floor((xy - low) / cell).astype(np.int64)
    order = np.lexsort((xy[:, 0], ij[:, 0], ij[:, 1]))
    sorted_ij = ij[order]
    starts = np.flatnonzero(np.any(sorted_ij[1:] != sorted_ij[:-1], axis=1)) + 1
    tiles: list[np.ndarray] = []
    for cell_idx in np.split(order, starts):
        tiles.extend(np.array_split(cell_idx, -(-len(cell_idx) // max_per_tile)))
    return tiles
