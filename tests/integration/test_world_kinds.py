"""The world interface: every registered kind honours it, and a new kind needs no harness edit.

`WallWorld` / `Wall` below are a complete small world kind (a straight wall of pegs), written
the way a new kind is added to the package: a schema class, a kind module registered by its
type tag. Nothing in harness/ is edited for it; the test builds it, lays the robot beside it
and checks the contract.
"""

from __future__ import annotations

from typing import Literal

import numpy as np
import pytest
from pydantic import Field

from harness.config.schema import WorldBase
from harness.worlds import build_world
from harness.worlds.bodies import add_pegs
from harness.worlds.kind import WorldKind, kind_of, register, registered_types
from harness.worlds.recipe import WorldRecipe

pytestmark = pytest.mark.sim


class WallWorld(WorldBase):
    """A straight wall of touching pegs along y at x = `x_m`."""

    type: Literal["wall"] = "wall"
    x_m: float = Field(0.5, description="x of the wall [m]")
    length_m: float = Field(1.0, gt=0, description="length of the wall [m]")


@register
class Wall(WorldKind):
    type = "wall"

    def recipe(self, cfg, seed, base, progress=None):
        ys = np.arange(-cfg.length_m / 2, cfg.length_m / 2 + 1e-9, 0.05)
        positions = np.column_stack([np.full_like(ys, cfg.x_m), ys])
        return WorldRecipe(kind=self.type, obstacle_friction=0.5, settle_sim_s=0.0, peg_positions=positions,
                           peg_diameter_m=0.05, peg_height_m=0.2, **base), 0.0  # fmt: skip

    def add_obstacles(self, client, recipe, visual_dir):
        return add_pegs(client, recipe.peg_positions, recipe.peg_diameter_m, recipe.peg_height_m, recipe.obstacle_friction)

    def describe(self, recipe):
        return f"a wall of {recipe.n_pegs} pegs"


def test_a_new_kind_builds_without_editing_the_harness(clients):
    client = clients()
    world = build_world(client, WallWorld(), seed=3, cache_dir=None)
    assert kind_of(world.config) is kind_of("wall")
    assert world.recipe.n_pegs == 21 and len(world.obstacle_ids) >= 1
    hit = client.rayTest([0.0, 0.0, 0.1], [1.0, 0.0, 0.1])[0]
    assert hit[0] in world.obstacle_ids and hit[3][0] == pytest.approx(0.475, abs=1e-3)


@pytest.mark.parametrize("tag", ["flat", "peg_array", "rock_pile"])
def test_every_package_kind_honours_the_interface(tag, short_config):
    assert tag in registered_types()
    kind = kind_of(tag)
    assert kind.type == tag
    assert kind.blocked_start in ("raise", "redraw")
    cfg = short_config({"flat": "flat", "peg_array": "peg_array", "rock_pile": "rock_pile"}[tag]).world
    kind.check(cfg)
    assert isinstance(kind.moving_obstacles(cfg), bool)
    assert isinstance(kind.describe(WorldRecipe(kind=tag, seed=0, key="k", format_version=1, ground_friction=1.0,
                                                obstacle_friction=0.0, settle_sim_s=0.0)), str)  # fmt: skip


def test_an_unknown_kind_is_a_clear_error():
    from harness.core.errors import WorldBuildError

    with pytest.raises(WorldBuildError, match="world.type: no world kind 'nope'"):
        kind_of("nope")
