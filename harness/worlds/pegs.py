"""Peg positions of the planar peg array: rejection sampling with a minimum spacing (the paper's
random array), or a hexagonal lattice at a seeded offset and rotation (a diagnostic of peg
spacing against the body's wave)."""

from __future__ import annotations

import math

import numpy as np

from harness.config.schema import PegArrayWorld
from harness.core.errors import WorldBuildError


def peg_count(cfg: PegArrayWorld) -> int:
    """Pegs requested: density [1/m^2] times the region's area [m^2], rounded to nearest [-]. For
    the hexagonal layout, the lattice's density 2 / (sqrt 3 d^2) times the area (the drawn count
    differs by the pegs cut at the region's edges)."""
    density = cfg.density_per_m2 if cfg.layout == "random" else lattice_density(cfg.lattice_spacing_m)
    return int(round(density * cfg.region_m[0] * cfg.region_m[1]))


def lattice_density(spacing_m: float) -> float:
    """Pegs per square metre of a hexagonal lattice of pitch `spacing_m` [1/m^2]."""
    return 2.0 / (math.sqrt(3.0) * spacing_m * spacing_m)


def packing_bound(cfg: PegArrayWorld) -> int:
    """Most pegs that could ever be min_spacing_m apart with centres in the region: discs of
    diameter min_spacing_m in the region grown by one radius, at the hexagonal packing density
    pi / (2 sqrt 3) [-]."""
    s = cfg.min_spacing_m
    return int(2.0 * (cfg.region_m[0] + s) * (cfg.region_m[1] + s) / (math.sqrt(3.0) * s * s))


def check_packing(cfg: PegArrayWorld) -> int:
    """The pegs requested; raises WorldBuildError when more than `packing_bound` are asked for
    (they could never fit, whatever the draws). A lattice always fits."""
    wanted = peg_count(cfg)
    if cfg.layout == "hexagonal":
        return wanted
    bound = packing_bound(cfg)
    if wanted > bound:
        raise WorldBuildError(
            f"world.density_per_m2: {wanted} pegs requested but only {bound} fit with "
            f"min_spacing_m={cfg.min_spacing_m} in region_m={list(cfg.region_m)} even packed hexagonally"
        )
    return wanted


def sample_peg_positions(cfg: PegArrayWorld, rng: np.random.Generator) -> np.ndarray:
    """(n, 2) peg centres [m] of the configured layout (`random_positions` or
    `lattice_positions`)."""
    if cfg.layout == "hexagonal":
        return lattice_positions(cfg, rng)
    return random_positions(cfg, rng)


def lattice_positions(cfg: PegArrayWorld, rng: np.random.Generator) -> np.ndarray:
    """(n, 2) centres [m] of a hexagonal lattice of pitch lattice_spacing_m inside the region_m
    rectangle centred on the origin, rotated by a uniform angle in [0, pi/3) (the lattice's
    symmetry) and shifted by a uniform point of one cell: every heading and offset of the robot
    against the lattice is equally likely. Elementwise IEEE arithmetic and `math`'s cos and sin,
    so the positions do not depend on the machine's BLAS (docs/MODEL.md, "Reproducible builds")."""
    d = float(cfg.lattice_spacing_m)
    angle = float(rng.uniform(0.0, math.pi / 3.0))
    shift_i, shift_j = (float(v) for v in rng.uniform(0.0, 1.0, size=2))
    half_x, half_y = cfg.region_m[0] / 2.0, cfg.region_m[1] / 2.0
    reach = math.hypot(half_x, half_y) + 2.0 * d
    n = int(math.ceil(reach / (d * math.sqrt(3.0) / 2.0))) + 1
    idx = np.arange(-n, n + 1, dtype=np.float64)
    i, j = np.meshgrid(idx + shift_i, idx + shift_j, indexing="ij")
    # lattice basis (d, 0) and (d/2, d sqrt(3)/2)
    x = i * d + j * (d / 2.0)
    y = j * (d * math.sqrt(3.0) / 2.0)
    c, s = math.cos(angle), math.sin(angle)
    xr = x * c - y * s
    yr = x * s + y * c
    inside = (np.abs(xr) <= half_x) & (np.abs(yr) <= half_y)
    return np.stack([xr[inside], yr[inside]], axis=1)


def random_positions(cfg: PegArrayWorld, rng: np.random.Generator) -> np.ndarray:
    """(n, 2) peg centres [m], uniform in the region_m rectangle centred on the origin, no two
    closer than min_spacing_m.

    Candidates are drawn one at a time and rejected when too close to an accepted peg; the
    max_attempts budget counts every candidate. Accepted pegs are binned in square cells of side
    min_spacing_m, so a candidate is compared only with the 3 x 3 cells around it. Raises
    WorldBuildError, before drawing anything when the count exceeds `packing_bound`, and when it
    is not reached within the budget.
    """
    wanted = check_packing(cfg)
    half = np.array(cfg.region_m, dtype=np.float64) / 2.0
    accepted = np.zeros((wanted, 2))
    n_accepted = 0
    spacing = cfg.min_spacing_m
    min_sq = spacing**2
    cells: dict[tuple[int, int], list[int]] = {}
    attempts = 0
    while n_accepted < wanted and attempts < cfg.max_attempts:
        attempts += 1
        candidate = rng.uniform(-half, half)
        x, y = float(candidate[0]), float(candidate[1])
        ci, cj = math.floor(x / spacing), math.floor(y / spacing)
        if _too_close(accepted, cells, ci, cj, x, y, min_sq):
            continue
        accepted[n_accepted] = candidate
        cells.setdefault((ci, cj), []).append(n_accepted)
        n_accepted += 1
    if n_accepted < wanted:
        raise WorldBuildError(
            f"world.density_per_m2: {wanted} pegs requested but only {n_accepted} fit with "
            f"min_spacing_m={cfg.min_spacing_m} in region_m={list(cfg.region_m)} after {attempts} attempts"
        )
    return accepted


def _too_close(
    accepted: np.ndarray, cells: dict[tuple[int, int], list[int]], ci: int, cj: int, x: float, y: float, min_sq: float
) -> bool:
    """Whether an accepted peg in the 3 x 3 cells around cell (ci, cj) is closer than sqrt(min_sq)
    to (x, y)."""
    for i in (ci - 1, ci, ci + 1):
        for j in (cj - 1, cj, cj + 1):
            for k in cells.get((i, j), ()):
                dx = accepted[k, 0] - x
                dy = accepted[k, 1] - y
                if dx * dx + dy * dy < min_sq:
                    return True
    return False
