"""Every random choice of a run derives from the master seed through `numpy.random.SeedSequence`.

Spawn keys (fixed, documented, so a trial's seeds can be recomputed from its record):

- world:          SeedSequence(seed, spawn_key=(0,))           -> one 32-bit world seed
- initial pose p: SeedSequence(seed, spawn_key=(1, p))         -> position and heading
- repeat r of p:  SeedSequence(seed, spawn_key=(2, p, r))      -> pose jitter and sensor noise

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


def derived_world_seed(master: int) -> int:
    return int(np.random.SeedSequence(master, spawn_key=(WORLD_KEY,)).generate_state(1)[0])


def world_seed(master: int, pinned: int | None) -> int:
    """world.seed pins the world; otherwise it derives from the master seed."""
    return int(pinned) if pinned is not None else derived_world_seed(master)


def trial_seeds(master: int, pinned_world: int | None, pose: int, repeat: int) -> TrialSeeds:
    return TrialSeeds(
        master=master,
        world=world_seed(master, pinned_world),
        pose_key=(POSE_KEY, pose),
        repeat_key=(REPEAT_KEY, pose, repeat),
    )
