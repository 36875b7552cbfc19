"""The world of an experiment, built (or read from the cache) before anything else runs.

A first build can take minutes (the 3150-rock pile takes about 2-3 minutes on 2 cores), so
`prepare_world` says so before it starts, shows progress while it runs and says what it built
and where it is cached. Commands and the batch call it first; the trials' `build_scene` then
reads the world from the cache.
"""

from __future__ import annotations

import logging
from pathlib import Path
from typing import Any, Optional

from harness.experiment.progress import ProgressLine
from harness.worlds import WorldRecipe, cache, world_recipe
from harness.worlds.kind import kind_of

log = logging.getLogger(__name__)

def is_cached(world_cfg: Any, seed: int, cache_dir: Optional[Path]) -> bool:
    """Whether the cache holds an entry of (world_cfg, seed) (its index file exists)."""
    if cache_dir is None:
        return False
    return (cache.entry_dir(Path(cache_dir), cache.world_key(world_cfg, seed)) / cache.INDEX_NAME).is_file()


def kind_label(world_cfg: Any) -> str:
    """'rock pile', 'peg array', 'flat' (the type tag in words)."""
    return world_cfg.type.replace("_", " ")


def build_note(world_cfg: Any, seed: int, cache_dir: Optional[Path]) -> str:
    """The note logged before a world build that is not cached."""
    kind = kind_of(world_cfg)
    text = f"building the {kind_label(world_cfg)} ({kind.describe_config(world_cfg)}, seed {seed})"
    note = kind.first_build_note(world_cfg)
    if note:
        text += f": {note}"
    if cache_dir is not None:
        text += f"; later runs read it from {cache.entry_dir(Path(cache_dir), cache.world_key(world_cfg, seed))}"
    return text


def prepare_world(world_cfg: Any, seed: int, cache_dir: Optional[Path]) -> tuple[WorldRecipe, dict]:
    """`world_recipe(world_cfg, seed, cache_dir)` with a note before a build that is not cached
    and a progress line while it runs; returns its (recipe, info)."""
    kind = kind_of(world_cfg)
    if is_cached(world_cfg, seed, cache_dir):
        recipe, info = world_recipe(world_cfg, seed, cache_dir)
    else:
        slow = kind.first_build_note(world_cfg) is not None
        (log.info if slow or world_cfg.type != "flat" else log.debug)("%s", build_note(world_cfg, seed, cache_dir))
        with ProgressLine(f"building the {kind_label(world_cfg)}", heartbeat=slow) as line:
            recipe, info = world_recipe(world_cfg, seed, cache_dir, progress=line.settle)
    if info["cache"] != "hit" and world_cfg.type != "flat":
        log.info(
            "%s seed %d: %s, built in %.0f s%s", kind_label(world_cfg), seed, kind.describe(recipe), info["recipe_wall_s"],
            f", cached in {cache.entry_dir(Path(cache_dir), recipe.key)}" if cache_dir is not None else "",
        )  # fmt: skip
    return recipe, info
