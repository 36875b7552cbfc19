"""The paper's 3D environment: a settled pile of random convex rocks (see `harness.worlds.pile`)."""

from __future__ import annotations

import hashlib
import math
from pathlib import Path

import numpy as np

from harness.worlds.bodies import add_rock, add_static_rock_tiles
from harness.worlds.files import write_obj
from harness.worlds.kind import WorldKind, check_start_inside, register
from harness.worlds.patches import settle_rocks
from harness.worlds.pile import drop_poses, generate_rocks
from harness.worlds.recipe import WorldRecipe


def rock_obj_path(folder: Path, recipe: WorldRecipe, index: int) -> Path:
    """Distinct OBJ path per rock geometry: PyBullet caches visual meshes by file path."""
    sha = hashlib.sha256(recipe.rock_vertices[index].tobytes())
    sha.update(recipe.rock_faces[index].tobytes())
    return folder / f"rock_{index:03d}_{sha.hexdigest()[:12]}.obj"


FIRST_BUILD_WALL_S_PER_ROCK = 0.035
"""Wall time of a first build (generation and settling) per rock on 2 cores [s], for the note
before a build only: the default 3150-rock pile took 103-110 s on a quiet machine (benchmark,
and `harness preview` with an empty cache), 140 s at a load average of 1.4-2.8."""


@register
class RockPile(WorldKind):
    type = "rock_pile"
    blocked_start = "raise"
    needs_visual_files = True

    def recipe(self, cfg, seed, base, progress=None):
        rng = np.random.default_rng(seed)
        rocks = generate_rocks(cfg, rng)
        positions, orientations = drop_poses(cfg, rocks.bounding_radii, rng)
        pile = settle_rocks(cfg, rocks, positions, orientations, seed, progress)
        kept = np.flatnonzero(pile.keep)
        recipe = WorldRecipe(
            kind=self.type,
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
        )
        return recipe, pile.settle_wall_s

    def add_obstacles(self, client, recipe, visual_dir):
        """Frozen rocks as static tiles (`add_static_rock_tiles`), loose ones one body each; the
        rocks' OBJ visuals are written to `visual_dir`."""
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
                client, recipe.rock_vertices[i], recipe.rock_masses[i], recipe.rock_inertia[i],
                recipe.rock_positions[i], recipe.rock_orientations[i], recipe.obstacle_friction,
                static=False, visual_obj=objs[i], color=recipe.rock_colors[i],
            )  # fmt: skip
            for i in range(recipe.n_rocks)
        ]

    def moving_obstacles(self, cfg):
        return not cfg.freeze

    def dropped(self, cfg, recipe):
        return cfg.rocks - recipe.n_rocks

    def describe(self, recipe):
        return f"{recipe.n_rocks} rocks"

    def check(self, cfg):
        check_start_inside(cfg, "rock pile's drop region")

    def describe_config(self, cfg):
        return f"{cfg.rocks} rocks"

    def first_build_note(self, cfg):
        seconds = cfg.rocks * FIRST_BUILD_WALL_S_PER_ROCK
        minutes = max(2, round(seconds / 60))
        about = f"about {minutes} minutes" if seconds >= 90 else "under a minute" if seconds < 60 else "about a minute"
        return f"the first build settles it, {about} on 2 cores"
