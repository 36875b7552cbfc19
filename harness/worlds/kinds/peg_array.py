"""The paper's planar environment: static vertical pegs at random, well-spaced positions."""

from __future__ import annotations

import numpy as np

from harness.worlds.bodies import add_pegs
from harness.worlds.kind import WorldKind, check_start_inside, register
from harness.worlds.pegs import check_packing, peg_count, sample_peg_positions
from harness.worlds.recipe import WorldRecipe


@register
class PegArray(WorldKind):
    type = "peg_array"
    blocked_start = "redraw"

    def recipe(self, cfg, seed, base, progress=None):
        positions = sample_peg_positions(cfg, np.random.default_rng(seed))
        recipe = WorldRecipe(
            kind=self.type, obstacle_friction=cfg.friction, settle_sim_s=0.0, **base,
            peg_positions=positions, peg_diameter_m=cfg.diameter_m, peg_height_m=cfg.height_m,
        )  # fmt: skip
        return recipe, 0.0

    def add_obstacles(self, client, recipe, visual_dir):
        return add_pegs(client, recipe.peg_positions, recipe.peg_diameter_m, recipe.peg_height_m, recipe.obstacle_friction)

    def describe(self, recipe):
        return f"{recipe.n_pegs} pegs"

    def describe_config(self, cfg):
        return f"{peg_count(cfg)} pegs"

    def check(self, cfg):
        check_packing(cfg)
        check_start_inside(cfg, "peg array")
