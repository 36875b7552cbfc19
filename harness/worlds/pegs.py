"""Peg positions of the planar peg array: rejection sampling with a minimum spacing."""

from __future__ import annotations

import numpy as np

from harness.config.schema import PegArrayWorld
from harness.errors import WorldBuildError


def peg_count(cfg: PegArrayWorld) -> int:
    """Pegs requested: density [1/m^2] times the region's area [m^2], rounded to nearest [-]."""
    return int(round(cfg.density_per_m2 * cfg.region_m[0] * cfg.region_m[1]))


def sample_peg_positions(cfg: PegArrayWorld, rng: np.random.Generator) -> np.ndarray:
    """(n, 2) peg centres [m], uniform in the region_m rectangle centred on the origin, no two
    closer than min_spacing_m.

    Candidates are drawn one at a time and rejected when too close to an accepted peg; the
    max_attempts budget counts every candidate. Raises WorldBuildError when the requested count is
    not reached within it.
    """
    wanted = peg_count(cfg)
    half = np.array(cfg.region_m, dtype=np.float64) / 2.0
    accepted = np.zeros((wanted, 2))
    n_accepted = 0
    min_sq = cfg.min_spacing_m**2
    attempts = 0
    while n_accepted < wanted and attempts < cfg.max_attempts:
        attempts += 1
        candidate = rng.uniform(-half, half)
        if n_accepted and np.min(np.sum((accepted[:n_accepted] - candidate) ** 2, axis=1)) < min_sq:
            continue
        accepted[n_accepted] = candidate
        n_accepted += 1
    if n_accepted < wanted:
        raise WorldBuildError(
            f"world.density_per_m2: {wanted} pegs requested but only {n_accepted} fit with "
            f"min_spacing_m={cfg.min_spacing_m} in region_m={list(cfg.region_m)} after {attempts} attempts"
        )
    return accepted
