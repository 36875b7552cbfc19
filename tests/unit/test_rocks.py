"""Random convex rocks, without a simulator: determinism, validity, centring, inertia frame."""

from __future__ import annotations

import numpy as np
import pytest

from harness.worlds.rocks import make_rock, principal_frame, quaternion_to_matrix, random_quaternion

RADIUS_M = 0.1
PARAMS = dict(radius=RADIUS_M, irregularity=0.2, squash_range=(0.5, 1.0), subdivisions=2)


def _rock(seed: int, **overrides):
    return make_rock(np.random.default_rng(seed), **{**PARAMS, **overrides})


def test_same_seed_gives_bitwise_identical_rock():
    a, b = _rock(7), _rock(7)
    assert a.vertices.dtype == np.float64
    assert np.asarray(a.vertices).tobytes() == np.asarray(b.vertices).tobytes()
    assert np.array_equal(a.faces, b.faces)


def test_different_seeds_give_different_rocks():
    vertices = [np.asarray(_rock(seed).vertices) for seed in range(5)]
    for i in range(len(vertices)):
        for j in range(i + 1, len(vertices)):
            same_shape = vertices[i].shape == vertices[j].shape
            assert not (same_shape and np.allclose(vertices[i], vertices[j]))


@pytest.mark.parametrize(
    "overrides",
    [
        {},
        {"irregularity": 0.0},
        {"irregularity": 0.6, "squash_range": (0.2, 1.0)},
        {"subdivisions": 1},
        {"subdivisions": 3, "radius": 0.02},
        {"squash_range": (1.0, 1.0)},
    ],
)
def test_rocks_are_convex_watertight_and_centred_for_many_seeds(overrides):
    radius = overrides.get("radius", RADIUS_M)
    for seed in range(40):
        rock = _rock(seed, **overrides)
        assert rock.is_watertight and rock.is_convex and rock.is_winding_consistent
        assert rock.volume > 0
        assert np.linalg.norm(rock.center_mass) < 1e-9 * radius
        # Displacement of at most irregularity * radius, squash factors at most 1: inside the
        # displaced sphere's bound.
        reach = np.max(np.linalg.norm(rock.vertices, axis=1))
        assert reach <= 2.0 * radius * (1 + overrides.get("irregularity", 0.2))


def test_principal_frame_diagonalises_inertia_and_keeps_the_solid():
    rock = _rock(3)
    density = 2600.0
    aligned, moments = principal_frame(rock, density)
    inertia = np.asarray(aligned.moment_inertia) * density
    assert np.allclose(inertia, np.diag(moments), atol=1e-12 * np.max(moments) + 1e-15)
    assert aligned.is_convex and aligned.is_watertight
    assert aligned.volume == pytest.approx(rock.volume, rel=1e-12)
    assert np.linalg.norm(aligned.center_mass) < 1e-9 * RADIUS_M


def test_random_quaternion_is_unit_and_matrix_is_a_rotation():
    rng = np.random.default_rng(0)
    for _ in range(20):
        quat = random_quaternion(rng)
        assert np.linalg.norm(quat) == pytest.approx(1.0)
        rotation = quaternion_to_matrix(quat)
        assert np.allclose(rotation @ rotation.T, np.eye(3), atol=1e-12)
        assert np.linalg.det(rotation) == pytest.approx(1.0)


@pytest.mark.parametrize(
    "overrides",
    [
        {"radius": 0.0},
        {"irregularity": 1.0},
        {"squash_range": (0.0, 1.0)},
        {"squash_range": (0.9, 0.5)},
        {"subdivisions": 0},
    ],
)
def test_invalid_arguments_are_rejected(overrides):
    with pytest.raises(ValueError):
        _rock(0, **overrides)


# ------------------------------------------------------------- rocks made in worker processes ---
def _loose_rocks(monkeypatch, workers: int, mispredict: bool = False):
    from harness.config.schema import RockPileWorld
    from harness.worlds import pile

    monkeypatch.setattr(pile, "ROCK_CHUNK", 8)
    monkeypatch.setattr(pile, "PARALLEL_MIN_ROCKS", 0)
    if mispredict:
        # A prediction that is wrong after every chunk: every later chunk is remade from the true state.
        skip = pile._skip_rock_draws
        monkeypatch.setattr(pile, "_skip_rock_draws", lambda cfg, rng, count: (skip(cfg, rng, count), rng.uniform()))
    rng = np.random.default_rng(5)
    rocks = pile.generate_rocks(RockPileWorld(rocks=30, region_m=[1.0, 1.0]), rng, workers=workers)
    return rocks, rng.bit_generator.state


@pytest.mark.parametrize("workers, mispredict", [(2, False), (3, True)])
def test_rocks_are_bitwise_the_same_for_any_number_of_workers(monkeypatch, workers, mispredict):
    serial, serial_state = _loose_rocks(monkeypatch, 1)
    parallel, parallel_state = _loose_rocks(monkeypatch, workers, mispredict)
    assert parallel_state == serial_state, "the generator must end where the serial code leaves it"
    assert len(parallel.vertices) == len(serial.vertices) == 30
    for a, b in zip(serial.vertices + serial.faces, parallel.vertices + parallel.faces):
        assert a.dtype == b.dtype and a.tobytes() == b.tobytes()
    for name in ("masses", "inertia", "colors", "bounding_radii"):
        assert getattr(serial, name).tobytes() == getattr(parallel, name).tobytes(), name
