"""How a large pile is cut into settling strips, and how the second phase's drop poses are raised
clear of the settled rocks, without a simulator."""

from __future__ import annotations

import numpy as np
import pytest

from harness.config.schema import RockPileWorld
from harness.worlds.patches import raised_clear, strips
from harness.worlds.pile import DROP_CLEARANCE_M

DEFAULT_PILE = dict(rocks=3150, region_m=[10.5, 10.5], radius_m=[0.06, 0.14], layers=2.0)


def _xs(cfg: RockPileWorld, n: int = 500) -> np.ndarray:
    rng = np.random.default_rng(0)
    half = cfg.region_m[0] / 2
    return np.column_stack([rng.uniform(-half, half, n), rng.uniform(-half, half, n), rng.uniform(0, 1, n)])


def test_default_pile_settles_in_four_strips_of_equal_width():
    cfg = RockPileWorld(**DEFAULT_PILE)
    positions = _xs(cfg)
    count, index = strips(cfg, positions)
    assert count == 4
    width = cfg.region_m[0] / 4
    expected = np.floor((positions[:, 0] + cfg.region_m[0] / 2) / width)
    assert np.array_equal(index, expected)
    assert set(index.tolist()) == {0, 1, 2, 3}


@pytest.mark.parametrize(
    "overrides, count",
    [
        ({}, 4),
        ({"settle_patch_rocks": 3150}, 2),
        ({"settle_patch_rocks": 800}, 8),
        ({"settle_patch_rocks": 7000}, 1),  # round(0.45) = 0: one client, no patches
        ({"settle_patch_rocks": 100}, 8),  # capped: no strip narrower than 4 diameters (1.12 m)
        ({"rocks": 150, "region_m": [2.0, 2.0]}, 1),
    ],
)
def test_strip_count_follows_the_rocks_per_patch_and_the_minimum_width(overrides, count):
    cfg = RockPileWorld(**{**DEFAULT_PILE, **overrides})
    got, index = strips(cfg, _xs(cfg))
    assert got == count
    assert index.min() >= 0 and index.max() <= count - 1
    if count > 1:
        assert cfg.region_m[0] / count >= 4 * 2 * cfg.radius_m[1]


def test_rocks_at_the_region_edge_belong_to_the_outer_strips():
    cfg = RockPileWorld(**DEFAULT_PILE)
    edge = np.array([[-5.25, 0.0, 0.1], [5.25, 0.0, 0.1], [0.0, 0.0, 0.1]])
    assert strips(cfg, edge)[1].tolist() == [0, 3, 2]


def _min_gap(points: np.ndarray, radii: np.ndarray, others: np.ndarray, other_radii: np.ndarray) -> float:
    gaps = np.linalg.norm(points[:, None, :] - others[None, :, :], axis=2) - radii[:, None] - other_radii[None, :]
    return float(gaps.min())


def test_raised_drops_clear_the_settled_rocks_and_each_other():
    rng = np.random.default_rng(3)
    settled = np.column_stack([rng.uniform(-1, 1, 80), rng.uniform(-1, 1, 80), rng.uniform(0.05, 0.2, 80)])
    settled_r = rng.uniform(0.05, 0.12, 80)
    drop = np.column_stack([rng.uniform(-1, 1, 40), rng.uniform(-1, 1, 40), rng.uniform(0.05, 0.3, 40)])
    drop_r = rng.uniform(0.05, 0.12, 40)
    out = raised_clear(drop, drop_r, settled, settled_r)
    assert np.array_equal(out[:, :2], drop[:, :2]), "rocks only move straight up"
    assert np.all(out[:, 2] >= drop[:, 2])
    assert _min_gap(out, drop_r, settled, settled_r) >= DROP_CLEARANCE_M - 1e-9
    for i in range(len(out)):
        rest = np.delete(np.arange(len(out)), i)
        assert _min_gap(out[i : i + 1], drop_r[i : i + 1], out[rest], drop_r[rest]) >= DROP_CLEARANCE_M - 1e-9


def test_a_drop_already_clear_is_not_moved():
    settled = np.array([[0.0, 0.0, 0.1]])
    drop = np.array([[1.0, 0.0, 0.1], [0.0, 0.0, 0.5]])
    out = raised_clear(drop, np.array([0.1, 0.1]), settled, np.array([0.1]))
    assert out.tobytes() == drop.tobytes()


def test_a_drop_onto_a_settled_rock_lands_just_above_it():
    settled = np.array([[0.0, 0.0, 0.1]])
    out = raised_clear(np.array([[0.0, 0.0, 0.15]]), np.array([0.1]), settled, np.array([0.1]))
    assert out[0, 2] == pytest.approx(0.1 + 0.2 + DROP_CLEARANCE_M, abs=1e-8)
