"""Flat ground: the ground plane only (calibration, sanity checks)."""

from __future__ import annotations

from harness.worlds.kind import WorldKind, register
from harness.worlds.recipe import WorldRecipe


@register
class Flat(WorldKind):
    type = "flat"

    def recipe(self, cfg, seed, base, progress=None):
        return WorldRecipe(kind=self.type, obstacle_friction=0.0, settle_sim_s=0.0, **base), 0.0
