"""World builders: config + seed -> `WorldRecipe` (cached) -> bodies in the caller's client.

`world_recipe` is the expensive, deterministic part (rock generation and settling in a private
client); `build_world` only adds bodies to the trial client the caller owns, which already has
its gravity and time step: the ground (top surface at z = 0, with a visual box so renderers draw
it), then the rocks or pegs.
"""

from __future__ import annotations

import hashlib
import logging
import os
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Optional, Union

import numpy as np
from harness.sim.quiet import bullet_client

from harness.config.schema import FlatWorld, PegArrayWorld, RockPileWorld
from harness.worlds import cache
from harness.worlds.bodies import add_ground, add_pegs, add_rock, add_static_rock_tiles
from harness.worlds.files import write_obj
from harness.worlds.pegs import sample_peg_positions
from harness.worlds.pile import ProgressCallback, drop_poses, generate_rocks, settle_pile
from harness.worlds.recipe import RECIPE_FORMAT_VERSION, WorldRecipe, empty_pegs, empty_rocks

logger = logging.getLogger(__name__)

WorldCfg = Union[FlatWorld, PegArrayWorld, RockPileWorld]

GROUND_VISUAL_MARGIN_M = 2.0
"""The ground's visual box reaches this far beyond world.extent_m [m]."""


@dataclass
class World:
    """One world built in one client. `obstacle_ids` are the rocks or pegs (empty for flat), in
    recipe order."""

    config: WorldCfg
    seed: int
    recipe: WorldRecipe
    ground_id: int
    obstacle_ids: list[int]
    info: dict
    """{"cache": "hit"|"miss"|"off", "key", "rocks", "pegs", "dropped_rocks", "settle_sim_s",
    "settle_wall_s" (0 on a hit), "recipe_wall_s", "build_wall_s"}; times in [s]."""
    visual_dir: Optional[Path] = None
    """Folder of the rocks' OBJ visuals (the cache entry, or a temporary folder without cache)."""
    _visual_tmp: Optional[tempfile.TemporaryDirectory] = field(default=None, repr=False, compare=False)


def default_cache_dir() -> Path:
    """$HARNESS_CACHE_DIR, else $XDG_CACHE_HOME/harness, else ~/.cache/harness (not created)."""
    explicit = os.environ.get("HARNESS_CACHE_DIR")
    if explicit:
        return Path(explicit).expanduser()
    xdg = os.environ.get("XDG_CACHE_HOME")
    if xdg:
        return Path(xdg).expanduser() / "harness"
    return Path.home() / ".cache" / "harness"


def world_recipe(
    cfg: WorldCfg, seed: int, cache_dir: Optional[Path], *, progress: Optional[ProgressCallback] = None
) -> tuple[WorldRecipe, dict]:
    """The recipe of (cfg, seed), from `cache_dir` when a valid entry exists, else built (and
    stored when cache_dir is not None). `seed` is the world's effective seed; `cfg.seed` is not
    read (the caller resolves it). progress: receives `SettleProgress` reports while a rock pile
    settles (None = INFO log lines; see `settle_pile`). Returns (recipe, info), info as in
    `World.info` minus build_wall_s. Raises WorldBuildError for impossible worlds."""
    start = time.perf_counter()
    key = cache.world_key(cfg, seed)
    if cache_dir is None:
        recipe, settle_wall_s = _fresh_recipe(cfg, seed, key, progress)
        return recipe, _info("off", cfg, recipe, settle_wall_s, start)
    with cache.build_lock(Path(cache_dir), key):
        entry = cache.load(Path(cache_dir), key)
        if entry is not None:
            return entry[0], _info("hit", cfg, entry[0], 0.0, start)
        recipe, settle_wall_s = _fresh_recipe(cfg, seed, key, progress)
        cache.store(Path(cache_dir), recipe, cfg.model_dump(mode="json"), settle_wall_s)
    return recipe, _info("miss", cfg, recipe, settle_wall_s, start)


def build_world(client: bullet_client.BulletClient, cfg: WorldCfg, seed: int, cache_dir: Optional[Path]) -> World:
    """Add the world of (cfg, seed) to `client` (a BulletClient the caller owns, gravity and time
    step already set): ground, then obstacles. Rock visuals are OBJ files in the world's cache
    entry (a temporary folder when cache_dir is None)."""
    start = time.perf_counter()
    recipe, info = world_recipe(cfg, seed, cache_dir)
    visual_tmp = None
    visual_dir = None
    ground_id = add_ground(client, recipe.ground_friction, cfg.extent_m + GROUND_VISUAL_MARGIN_M)
    if recipe.kind == "rock_pile":
        if cache_dir is None:
            visual_tmp = tempfile.TemporaryDirectory(prefix="harness-world-")
            visual_dir = Path(visual_tmp.name)
        else:
            visual_dir = cache.entry_dir(Path(cache_dir), recipe.key)
        obstacle_ids = _add_rocks(client, recipe, visual_dir)
    elif recipe.kind == "peg_array":
        obstacle_ids = add_pegs(
            client, recipe.peg_positions, recipe.peg_diameter_m, recipe.peg_height_m, recipe.obstacle_friction
        )
    else:
        obstacle_ids = []
    info["build_wall_s"] = time.perf_counter() - start
    logger.info(
        "world %s seed %d: %d obstacles, cache %s, %.3f s",
        recipe.kind,
        seed,
        len(obstacle_ids),
        info["cache"],
        info["build_wall_s"],
    )
    return World(cfg, seed, recipe, ground_id, obstacle_ids, info, visual_dir, visual_tmp)


def rock_obj_path(folder: Path, recipe: WorldRecipe, index: int) -> Path:
    """Distinct OBJ path per rock geometry: PyBullet caches visual meshes by file path."""
    sha = hashlib.sha256(recipe.rock_vertices[index].tobytes())
    sha.update(recipe.rock_faces[index].tobytes())
    return folder / f"rock_{index:03d}_{sha.hexdigest()[:12]}.obj"


def _add_rocks(client: bullet_client.BulletClient, recipe: WorldRecipe, visual_dir: Path) -> list[int]:
    """Frozen rocks as static tiles (`add_static_rock_tiles`), loose ones one body each."""
    visual_dir.mkdir(parents=True, exist_ok=True)
    objs = []
    for i in range(recipe.n_rocks):
        objs.append(rock_obj_path(visual_dir, recipe, i))
        write_obj(objs[-1], recipe.rock_vertices[i], recipe.rock_faces[i])
    if recipe.rock_static:
        return add_static_rock_tiles(
            client, objs, recipe.rock_positions, recipe.rock_orientations, recipe.obstacle_friction, recipe.rock_colors
        )
    return [
        add_rock(
            client,
            recipe.rock_vertices[i],
            recipe.rock_masses[i],
            recipe.rock_inertia[i],
            recipe.rock_positions[i],
            recipe.rock_orientations[i],
            recipe.obstacle_friction,
            static=False,
            visual_obj=objs[i],
            color=recipe.rock_colors[i],
        )
        for i in range(recipe.n_rocks)
    ]


def _fresh_recipe(
    cfg: WorldCfg, seed: int, key: str, progress: Optional[ProgressCallback]
) -> tuple[WorldRecipe, float]:
    """(recipe built from scratch, settle wall time [s])."""
    base = {
        "format_version": RECIPE_FORMAT_VERSION,
        "seed": int(seed),
        "key": key,
        "ground_friction": cfg.ground_friction,
    }
    if isinstance(cfg, RockPileWorld):
        return _rock_pile_recipe(cfg, seed, base, progress)
    if isinstance(cfg, PegArrayWorld):
        positions = sample_peg_positions(cfg, np.random.default_rng(seed))
        pegs = {"peg_positions": positions, "peg_diameter_m": cfg.diameter_m, "peg_height_m": cfg.height_m}
        recipe = WorldRecipe(
            kind="peg_array", obstacle_friction=cfg.friction, settle_sim_s=0.0, **base, **empty_rocks(), **pegs
        )
        return recipe, 0.0
    if isinstance(cfg, FlatWorld):
        recipe = WorldRecipe(
            kind="flat", obstacle_friction=0.0, settle_sim_s=0.0, **base, **empty_rocks(), **empty_pegs()
        )
        return recipe, 0.0
    raise TypeError(f"unknown world config {type(cfg).__name__}")


def _rock_pile_recipe(
    cfg: RockPileWorld, seed: int, base: dict, progress: Optional[ProgressCallback]
) -> tuple[WorldRecipe, float]:
    rng = np.random.default_rng(seed)
    rocks = generate_rocks(cfg, rng)
    positions, orientations = drop_poses(cfg, rocks.bounding_radii, rng)
    pile = settle_pile(cfg, rocks, positions, orientations, seed, progress)
    kept = np.flatnonzero(pile.keep)
    recipe = WorldRecipe(
        kind="rock_pile",
        obstacle_friction=cfg.friction,
        rock_vertices=[rocks.vertices[i] for i in kept],
        rock_faces=[rocks.faces[i] for i in kept],
        rock_positions=pile.positions[kept],
        rock_orientations=pile.orientations[kept],
        rock_masses=rocks.masses[kept],
        rock_inertia=rocks.inertia[kept],
        rock_colors=rocks.colors[kept],
        rock_source_index=kept.astype(np.int64),
        rock_static=cfg.freeze,
        settle_sim_s=pile.settle_sim_s,
        **base,
        **empty_pegs(),
    )
    return recipe, pile.settle_wall_s


def _info(cache_state: str, cfg: WorldCfg, recipe: WorldRecipe, settle_wall_s: float, start: float) -> dict:
    dropped = cfg.rocks - recipe.n_rocks if isinstance(cfg, RockPileWorld) else 0
    return {
        "cache": cache_state,
        "key": recipe.key,
        "rocks": recipe.n_rocks,
        "pegs": recipe.n_pegs,
        "dropped_rocks": dropped,
        "settle_sim_s": recipe.settle_sim_s,
        "settle_wall_s": settle_wall_s,
        "recipe_wall_s": time.perf_counter() - start,
    }
