"""Peg sampling and obstacle tiling, without the simulator."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from harness.config.schema import PegArrayWorld
from harness.core.errors import WorldBuildError
from harness.worlds.pegs import lattice_density, packing_bound, peg_count, sample_peg_positions
from harness.worlds.tiles import MAX_SHAPES_PER_BODY, spatial_tiles


def _min_gap(positions: np.ndarray) -> float:
    d = positions[:, None, :] - positions[None, :, :]
    dist = np.sqrt(np.sum(d**2, axis=2))
    return float(dist[np.triu_indices(len(positions), k=1)].min())


def test_sampled_pegs_keep_the_spacing_the_brute_force_check_sees():
    cfg = PegArrayWorld(region_m=[4.0, 3.0], density_per_m2=40.0, min_spacing_m=0.12, max_attempts=100000)
    positions = sample_peg_positions(cfg, np.random.default_rng(3))
    assert len(positions) == 480
    assert _min_gap(positions) >= cfg.min_spacing_m
    assert np.all(np.abs(positions) <= [2.0, 1.5])


def test_sampling_is_seeded():
    cfg = PegArrayWorld(region_m=[2.0, 2.0], density_per_m2=10.0, min_spacing_m=0.15)
    a = sample_peg_positions(cfg, np.random.default_rng(1))
    b = sample_peg_positions(cfg, np.random.default_rng(1))
    c = sample_peg_positions(cfg, np.random.default_rng(2))
    assert np.array_equal(a, b) and not np.array_equal(a, c)


def test_hexagonal_layout_is_a_lattice_of_the_pitch_filling_the_region():
    cfg = PegArrayWorld(region_m=[6.0, 4.0], layout="hexagonal", lattice_spacing_m=0.3)
    positions = sample_peg_positions(cfg, np.random.default_rng(5))
    assert np.all(np.abs(positions) <= [3.0, 2.0])
    assert _min_gap(positions) == pytest.approx(0.3, rel=1e-9)
    # every peg away from the edges has six neighbours at the pitch
    d = np.sqrt(np.sum((positions[:, None, :] - positions[None, :, :]) ** 2, axis=2))
    interior = np.all(np.abs(positions) <= [2.5, 1.5], axis=1)
    neighbours = np.sum(np.abs(d - 0.3) < 1e-9, axis=1)
    assert interior.sum() > 50 and np.all(neighbours[interior] == 6)
    # the count is the lattice's density over the area, up to the pegs cut at the edges
    assert abs(len(positions) - peg_count(cfg)) <= 0.05 * peg_count(cfg)
    assert peg_count(cfg) == round(lattice_density(0.3) * 24.0)


def test_hexagonal_layout_is_seeded_in_offset_and_rotation():
    cfg = PegArrayWorld(region_m=[2.0, 2.0], layout="hexagonal", lattice_spacing_m=0.25)
    a = sample_peg_positions(cfg, np.random.default_rng(1))
    b = sample_peg_positions(cfg, np.random.default_rng(1))
    c = sample_peg_positions(cfg, np.random.default_rng(2))
    assert np.array_equal(a, b)
    assert len(a) != len(c) or not np.allclose(np.sort(a, axis=0), np.sort(c, axis=0))


@pytest.mark.parametrize(
    "fields, message",
    [
        ({"layout": "hexagonal"}, "lattice_spacing_m: required"),
        ({"layout": "hexagonal", "lattice_spacing_m": 0.04}, "lattice_spacing_m: must exceed diameter_m"),
        ({"lattice_spacing_m": 0.3}, "lattice_spacing_m: only for layout: hexagonal"),
    ],
)
def test_hexagonal_layout_fields_are_checked_at_load(fields, message):
    with pytest.raises(ValueError, match=message):
        PegArrayWorld(**fields)


def test_packing_bound_holds_for_a_hexagonal_lattice_and_rejects_more_at_once():
    cfg = PegArrayWorld(region_m=[2.0, 2.0], density_per_m2=1.0, min_spacing_m=0.2)
    s = cfg.min_spacing_m
    rows = [(x + (s / 2 if r % 2 else 0.0), r * s * np.sqrt(3) / 2) for r in range(40) for x in np.arange(-1.0, 1.0001, s)]
    lattice = np.array([p for p in rows if abs(p[0]) <= 1.0 and p[1] - 1.0 <= 1.0])
    assert len(lattice) <= packing_bound(cfg)
    crowded = PegArrayWorld(region_m=[2.0, 2.0], density_per_m2=packing_bound(cfg) / 4.0 + 1.0, min_spacing_m=0.2)
    rng = np.random.default_rng(0)
    with pytest.raises(WorldBuildError, match=r"^world\.density_per_m2: \d+ pegs requested but only \d+ fit .*hexagonally"):
        sample_peg_positions(crowded, rng)
    assert rng.uniform() == np.random.default_rng(0).uniform()  # nothing was drawn


@pytest.mark.parametrize("n", [0, 1, 15, 16, 17, 4096])
def test_tiles_hold_every_peg_once_and_at_most_sixteen(n):
    positions = np.random.default_rng(n).uniform(-8.0, 8.0, size=(n, 2))
    tiles = spatial_tiles(positions)
    joined = np.concatenate(tiles) if tiles else np.zeros(0, dtype=int)
    assert sorted(joined.tolist()) == list(range(n))
    assert all(1 <= len(t) <= MAX_SHAPES_PER_BODY for t in tiles)
    if n == 4096:
        # neighbours: a tile spans one grid cell of about sqrt(8 / 16 per m^2) = 0.71 m
        assert max(np.ptp(positions[t], axis=0).max() for t in tiles) < 1.0
        assert spatial_tiles(positions)[5].tolist() == tiles[5].tolist()


def test_tiles_of_pegs_on_a_line_and_of_a_dense_cluster():
    line = np.stack([np.linspace(0.0, 5.0, 50), np.zeros(50)], axis=1)
    cluster = np.random.default_rng(0).uniform(0.0, 0.01, size=(40, 2))
    for positions in (line, cluster, np.concatenate([line, cluster])):
        tiles = spatial_tiles(positions)
        assert sorted(itertools.chain.from_iterable(t.tolist() for t in tiles)) == list(range(len(positions)))
        assert all(len(t) <= MAX_SHAPES_PER_BODY for t in tiles)
