"""One interface for worlds: what every world kind provides, and the registry of kinds.

A world kind is one module of `harness.worlds.kinds` holding a `WorldKind` subclass registered
with `@register`. It is found by its schema `type` tag (the config class lives in
`harness.config.schema`, the parameters in `worlds/<type>.yaml`), so adding a kind touches its
module, its schema class and its world file, nothing else:

- `recipe(cfg, seed, base)`: the deterministic geometry of the world (a `WorldRecipe`), built
  from its config and effective seed; `base` holds the fields every recipe shares;
- `add_obstacles(client, recipe, visual_dir)`: the obstacles' bodies in a trial's client;
- `blocked_start`: what to do when the robot's start pose interpenetrates an obstacle:
  `"raise"` it until clear (it then settles onto the obstacles) or `"redraw"` the pose;
- `moving_obstacles(cfg)`: whether obstacles can move during a trial (their poses are then
  recorded with the video so it can be re-rendered);
- `describe(recipe)`: what the world holds, counted as the user thinks of it ("3150 rocks");
  `describe_config(cfg)` the same before it is built ("3150 rocks" asked for);
- `first_build_note(cfg)`: what a build that is not cached will cost, for the note logged before
  it starts ("the first build settles it, about 2 minutes on 2 cores"), or None when it is quick;
- `check(cfg)`: every check of the config that needs no simulation (raise `WorldBuildError`);
  `harness validate` and `harness run` call it before building anything.
"""

from __future__ import annotations

import importlib
import pkgutil
from pathlib import Path
from typing import Any, ClassVar, Optional

from harness.core.errors import WorldBuildError
from harness.worlds.recipe import WorldRecipe

_KINDS: dict[str, "WorldKind"] = {}


class WorldKind:
    """Base class of a world kind (see the module docstring); stateless, one instance per kind."""

    type: ClassVar[str]
    blocked_start: ClassVar[str] = "redraw"
    needs_visual_files: ClassVar[bool] = False
    """True when `add_obstacles` reads mesh files from `visual_dir` (rocks' OBJ visuals)."""

    def recipe(self, cfg: Any, seed: int, base: dict, progress: Any = None) -> tuple[WorldRecipe, float]:
        """(recipe, settle wall time [s]) of (cfg, seed); `base` are the shared recipe fields."""
        raise NotImplementedError(f"world kind {self.type!r} does not build a recipe")

    def add_obstacles(self, client: Any, recipe: WorldRecipe, visual_dir: Optional[Path]) -> list[int]:
        """Body ids of the obstacles added to `client` (empty when there are none)."""
        return []

    def moving_obstacles(self, cfg: Any) -> bool:
        return False

    def describe(self, recipe: WorldRecipe) -> str:
        return "no obstacles"

    def describe_config(self, cfg: Any) -> str:
        return "no obstacles"

    def first_build_note(self, cfg: Any) -> Optional[str]:
        return None

    def dropped(self, cfg: Any, recipe: WorldRecipe) -> int:
        """Obstacles asked for that the built world does not hold (rocks that left the pile)."""
        return 0

    def check(self, cfg: Any) -> None:
        """Raise WorldBuildError when cfg cannot be built; default: nothing to check."""


def check_start_inside(cfg: Any, what: str) -> None:
    """Raise WorldBuildError unless the start region lies within `cfg.region_m` (centred on the
    origin): the kinds whose obstacles cover only region_m (pegs, rocks) exist to start the robot
    among them; a start off them measures flat-ground crawling (e.g. region_m shrunk by `--set`
    while the start region stayed)."""
    region = cfg.start_region
    for axis, name in enumerate("xy"):
        half = cfg.region_m[axis] / 2
        lo = region.center_m[axis] - region.size_m[axis] / 2
        hi = region.center_m[axis] + region.size_m[axis] / 2
        if lo < -half or hi > half:
            raise WorldBuildError(
                f"world.start_region: spans {name} = {lo:.3g}..{hi:.3g} m, outside the {what} "
                f"(region_m {list(cfg.region_m)}: {name} = {-half:.3g}..{half:.3g} m)"
            )


def register(cls: type[WorldKind]) -> type[WorldKind]:
    """Class decorator: make `cls` the kind of its `type` tag."""
    if cls.blocked_start not in ("raise", "redraw"):
        raise ValueError(f"{cls.__name__}.blocked_start must be 'raise' or 'redraw'")
    _KINDS[cls.type] = cls()
    return cls


def _discover() -> None:
    # The kinds register themselves on import; importing every module of the package here (not at
    # the top) is what lets a new kind be a new file and nothing else.
    from harness.worlds import kinds

    for info in pkgutil.iter_modules(kinds.__path__):
        importlib.import_module(f"{kinds.__name__}.{info.name}")


def kind_of(cfg_or_type: Any) -> WorldKind:
    """The kind of a world config (or of a type tag)."""
    tag = cfg_or_type if isinstance(cfg_or_type, str) else cfg_or_type.type
    if tag not in _KINDS:
        _discover()
    try:
        return _KINDS[tag]
    except KeyError:
        raise WorldBuildError(f"world.type: no world kind {tag!r} (known: {', '.join(sorted(_KINDS))})") from None


def registered_types() -> list[str]:
    _discover()
    return sorted(_KINDS)
