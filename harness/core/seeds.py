"""Every random choice of a run derives from the master seed through `numpy.random.SeedSequence`.

Spawn keys (fixed, documented, so a trial's seeds can be recomputed from its record):

- world:          SeedSequence(seed, spawn_key=(0,))           -> one 32-bit world seed
- initial pose p: SeedSequence(seed, spawn_key=(1, p))         -> position and heading
- repeat r of p:  SeedSequence(seed, spawn_key=(2, p, r))      -> pose jitter and sensor noise

A design over several piles (`trial.piles`) appends the pile k >= 1 to each key: world
(0, k), pose (1, p, k), repeat (2, p, r, k). Pile 0 keeps the keys above, so a one-pile run
and pile 0 of a run over piles are the same trials.

The controller is not in any key: the four controllers face the same pose, jitter and sensor
noise for the same (pose, repeat) (common random numbers), and differ only by their filter.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

WORLD_KEY, POSE_KEY, REPEAT_KEY = 0, 1, 2


@dataclass(frozen=True)
class TrialSeeds:
    master: int
    world: int
    pose_key: tuple[int, ...]
    repeat_key: tuple[int, ...]

    def pose_rng(self) -> np.random.Generator:
        return np.random.default_rng(np.random.SeedSequence(self.master, spawn_key=self.pose_key))

    def repeat_rng(self) -> np.random.Generator:
        return np.random.default_rng(np.random.SeedSequence(self.master, spawn_key=self.repeat_key))

    def as_record(self) -> dict:
        return {
            "master": self.master,
            "world": self.world,
            "pose_spawn_key": list(self.pose_key),
            "repeat_spawn_key": list(self.repeat_key),
        }


def _pile_key(key: tuple[int, ...], pile: int) -> tuple[int, ...]:
    return key if pile == 0 else (*key, pile)


def derived_world_seed(master: int, pile: int = 0) -> int:
    return int(np.random.SeedSequence(master, spawn_key=_pile_key((WORLD_KEY,), pile)).generate_state(1)[0])


def world_seed(master: int, pinned: int | None, pile: int = 0) -> int:
    """world.seed pins the world of pile 0; otherwise, and for every other pile, it derives from
    the master seed."""
    return int(pinned) if pinned is not None and pile == 0 else derived_world_seed(master, pile)


def trial_seeds(master: int, pinned_world: int | None, pose: int, repeat: int, pile: int = 0) -> TrialSeeds:
    return TrialSeeds(
        master=master,
        world=world_seed(master, pinned_world, pile),
        pose_key=_pile_key((POSE_KEY, pose), pile),
        repeat_key=_pile_key((REPEAT_KEY, pose, repeat), pile),
    )
