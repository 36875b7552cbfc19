"""World builders: flat ground, the planar peg array and the settled rock pile.

`world_recipe(cfg, seed, cache_dir)` computes (or loads from the cache) the deterministic
geometry and poses of a world; `build_world(client, cfg, seed, cache_dir)` adds it to a trial's
PyBullet client.
"""

from harness.worlds.build import World, build_world, default_cache_dir, world_recipe
from harness.worlds.recipe import WorldRecipe
from harness.worlds.rocks import make_rock

__all__ = ["World", "WorldRecipe", "build_world", "default_cache_dir", "make_rock", "world_recipe"]
