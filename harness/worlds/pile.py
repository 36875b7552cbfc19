"""The rock pile: random rocks, non-overlapping drop poses, settling in a private client.

Everything is a function of (config, seed): one `numpy.random.Generator` draws, in this order,
the rocks' shapes, their colours, then their drop poses. Settling runs in a private DIRECT
client (gravity -9.81 m/s^2, 240 Hz, sleeping disabled) that is disconnected afterwards; the
same PyBullet commands in the same order make it deterministic.

Rocks that end the settle far outside the drop region (centre outside region_m scaled by
`ESCAPE_REGION_SCALE` about the origin, in x or y) or below the ground are dropped from the
recipe, deterministically, with a warning; `WorldRecipe.rock_source_index` records which rocks
remain. A rock outside that limit but touching a kept rock is kept too, so dropping a rock never
removes another rock's support. Rocks just outside the region (rolled off the pile's edge) are
kept.
"""

from __future__ import annotations

import logging
import math
import time
from dataclasses import dataclass

import numpy as np
from harness.core.bullet import pybullet
from harness.core.bullet import bullet_client, c_stdout_silenced

from harness.config.schema import RockPileWorld
from harness.core.errors import WorldBuildError
from harness.worlds.bodies import add_ground, add_rock
from harness.worlds.rocks import make_rock, principal_frame, random_quaternion

logger = logging.getLogger(__name__)

SETTLE_RATE_HZ = 240.0
"""Physics rate of the private settling client [Hz]."""
SETTLE_CHECK_EVERY = 24
"""Rock speeds are checked every this many steps (0.1 s) [-]."""
SETTLE_MIN_S = 0.5
"""Never declare the pile settled before this simulated time [s]."""
SETTLE_HOLD_S = 0.5
"""Every rock must stay below settle_speed_m_s at every check over this long [s]: a pile caught
slowing through the threshold would otherwise still creep by millimetres once rebuilt loose."""
DROP_CLEARANCE_M = 0.005
"""Gap between the ground and the lowest possible drop pose, and between rocks' bounding spheres [m]."""
PLACE_ATTEMPTS = 2000
"""Drop-pose candidates per rock before the pile is declared too dense [-]."""
ESCAPE_REGION_SCALE = 1.5
"""A rock whose centre ends outside region_m scaled by this factor is dropped [-]."""
GRAVITY_M_S2 = -9.81


@dataclass
class LooseRocks:
    """Rocks before settling: body-frame geometry and physical properties (see WorldRecipe)."""

    vertices: list[np.ndarray]
    faces: list[np.ndarray]
    masses: np.ndarray
    inertia: np.ndarray
    colors: np.ndarray
    bounding_radii: np.ndarray
    """(n,) largest vertex distance from the centre of mass [m]."""


@dataclass
class SettledPile:
    positions: np.ndarray
    orientations: np.ndarray
    keep: np.ndarray
    """(n,) bool: rock stays in the recipe."""
    settle_sim_s: float
    settle_wall_s: float


def generate_rocks(cfg: RockPileWorld, rng: np.random.Generator) -> LooseRocks:
    """cfg.rocks rocks with log-uniform radii in cfg.radius_m, aligned on their principal axes."""
    vertices, faces, masses, inertia = [], [], [], []
    log_lo, log_hi = math.log(cfg.radius_m[0]), math.log(cfg.radius_m[1])
    for _ in range(cfg.rocks):
        radius = math.exp(rng.uniform(log_lo, log_hi))
        rock = make_rock(rng, radius, cfg.irregularity, (cfg.squash[0], cfg.squash[1]), cfg.subdivisions)
        aligned, moments = principal_frame(rock, cfg.density_kg_m3)
        vertices.append(np.asarray(aligned.vertices, dtype=np.float64))
        faces.append(np.asarray(aligned.faces, dtype=np.int64))
        masses.append(rock.volume * cfg.density_kg_m3)
        inertia.append(moments)
    return LooseRocks(
        vertices=vertices,
        faces=faces,
        masses=np.array(masses, dtype=np.float64),
        inertia=np.array(inertia, dtype=np.float64).reshape(-1, 3),
        colors=rock_colors(rng, cfg.rocks),
        bounding_radii=np.array([np.max(np.linalg.norm(v, axis=1)) for v in vertices]),
    )


def rock_colors(rng: np.random.Generator, n: int) -> np.ndarray:
    """(n, 4) RGBA between a neutral grey and an earthy brown, with varied brightness."""
    grey = np.array([0.55, 0.55, 0.55])
    brown = np.array([0.50, 0.38, 0.26])
    mix = rng.uniform(0.0, 1.0, size=(n, 1))
    brightness = rng.uniform(0.7, 1.25, size=(n, 1))
    rgb = np.clip((grey * (1 - mix) + brown * mix) * brightness, 0.0, 1.0)
    return np.concatenate([rgb, np.ones((n, 1))], axis=1)


def drop_poses(cfg: RockPileWorld, radii: np.ndarray, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Non-overlapping drop poses: (n, 3) positions [m], (n, 4) uniform random quaternions.

    Centres are uniform in region_m (centred on the origin, shrunk by each rock's bounding
    radius) and at heights bounding radius + clearance + U(0, layers * largest diameter); bounding
    spheres do not overlap. Raises WorldBuildError when a rock finds no free spot.
    """
    half = np.array(cfg.region_m, dtype=np.float64) / 2.0
    spread = cfg.layers * 2.0 * cfg.radius_m[1]
    positions = np.zeros((len(radii), 3))
    for i, radius in enumerate(radii):
        positions[i] = _free_spot(i, radius, positions[:i], radii[:i], half, spread, rng, cfg)
    orientations = np.array([random_quaternion(rng) for _ in radii]).reshape(-1, 4)
    return positions, orientations


def _free_spot(
    index: int,
    radius: float,
    placed: np.ndarray,
    placed_radii: np.ndarray,
    half: np.ndarray,
    spread: float,
    rng: np.random.Generator,
    cfg: RockPileWorld,
) -> np.ndarray:
    half_xy = np.maximum(half - radius, 0.0)
    for _ in range(PLACE_ATTEMPTS):
        xy = rng.uniform(-half_xy, half_xy)
        z = radius + DROP_CLEARANCE_M + rng.uniform(0.0, spread)
        candidate = np.array([xy[0], xy[1], z])
        gaps = np.linalg.norm(placed - candidate, axis=1) - placed_radii - radius
        if not len(gaps) or np.min(gaps) >= DROP_CLEARANCE_M:
            return candidate
    raise WorldBuildError(
        f"world.layers: no free drop spot for rock {index + 1} of {cfg.rocks} in region_m="
        f"{list(cfg.region_m)} with heights over layers={cfg.layers} diameters after "
        f"{PLACE_ATTEMPTS} attempts; raise layers or region_m, or lower rocks"
    )


def settle_pile(
    cfg: RockPileWorld, rocks: LooseRocks, positions: np.ndarray, orientations: np.ndarray, seed: int
) -> SettledPile:
    """Drop the rocks in a private DIRECT client and step until every rock's linear speed has been
    below settle_speed_m_s at every check (every SETTLE_CHECK_EVERY steps) for SETTLE_HOLD_S, and
    at least SETTLE_MIN_S has passed, then record the poses. Raises WorldBuildError naming
    world.settle_time_cap_s when the cap is hit first."""
    start = time.perf_counter()
    with c_stdout_silenced():
        client = bullet_client.BulletClient(connection_mode=pybullet.DIRECT)
    try:
        bodies = _load_pile(client, cfg, rocks, positions, orientations)
        steps = _step_until_still(client, bodies, cfg, seed)
        final = [client.getBasePositionAndOrientation(b) for b in bodies]
        touching = _touching_pairs(client, bodies)
    finally:
        client.disconnect()
    settled_pos = np.array([p for p, _ in final], dtype=np.float64).reshape(-1, 3)
    settled_orn = np.array([q for _, q in final], dtype=np.float64).reshape(-1, 4)
    keep = _kept(cfg, settled_pos, touching, seed)
    return SettledPile(
        positions=settled_pos,
        orientations=settled_orn,
        keep=keep,
        settle_sim_s=steps / SETTLE_RATE_HZ,
        settle_wall_s=time.perf_counter() - start,
    )


def _load_pile(
    client: bullet_client.BulletClient,
    cfg: RockPileWorld,
    rocks: LooseRocks,
    positions: np.ndarray,
    orientations: np.ndarray,
) -> list[int]:
    client.setGravity(0, 0, GRAVITY_M_S2)
    client.setTimeStep(1.0 / SETTLE_RATE_HZ)
    client.setPhysicsEngineParameter(deterministicOverlappingPairs=1)
    add_ground(client, cfg.ground_friction, visual_half_size_m=None)
    return [
        add_rock(
            client,
            rocks.vertices[i],
            rocks.masses[i],
            rocks.inertia[i],
            positions[i],
            orientations[i],
            cfg.friction,
            static=False,
        )
        for i in range(len(rocks.vertices))
    ]


def _step_until_still(client: bullet_client.BulletClient, bodies: list[int], cfg: RockPileWorld, seed: int) -> int:
    """Steps taken until the pile is still [-]."""
    max_steps = int(math.ceil(cfg.settle_time_cap_s * SETTLE_RATE_HZ))
    min_steps = int(math.ceil(SETTLE_MIN_S * SETTLE_RATE_HZ))
    hold_checks = max(1, int(round(SETTLE_HOLD_S * SETTLE_RATE_HZ / SETTLE_CHECK_EVERY)))
    top_speed = math.inf
    still_checks = 0
    steps = 0
    while steps < max_steps:
        client.stepSimulation()
        steps += 1
        if steps % SETTLE_CHECK_EVERY == 0:
            top_speed = max(float(np.linalg.norm(client.getBaseVelocity(b)[0])) for b in bodies)
            still_checks = still_checks + 1 if top_speed < cfg.settle_speed_m_s else 0
            if steps >= min_steps and still_checks >= hold_checks:
                return steps
    raise WorldBuildError(
        f"world.settle_time_cap_s: rock pile ({cfg.rocks} rocks, seed {seed}) not still after "
        f"{cfg.settle_time_cap_s} s (every rock below settle_speed_m_s={cfg.settle_speed_m_s} for {SETTLE_HOLD_S} s; "
        f"fastest rock at the last check {top_speed:.3g} m/s); raise the cap"
    )


def _touching_pairs(client: bullet_client.BulletClient, bodies: list[int]) -> list[tuple[int, int]]:
    """(i, j) rock indices, i < j, of every pair of rocks in contact."""
    index = {body: i for i, body in enumerate(bodies)}
    pairs = set()
    for point in client.getContactPoints():
        a, b = index.get(point[1]), index.get(point[2])
        if a is not None and b is not None and a != b:
            pairs.add((min(a, b), max(a, b)))
    return sorted(pairs)


def _kept(cfg: RockPileWorld, positions: np.ndarray, touching: list[tuple[int, int]], seed: int) -> np.ndarray:
    """(n,) bool: rock near the region and above the ground, or touching a kept rock (so no kept
    rock ever loses a support); see the module docstring."""
    limit = ESCAPE_REGION_SCALE * np.array(cfg.region_m) / 2.0
    inside = np.all(np.abs(positions[:, :2]) <= limit, axis=1)
    above = positions[:, 2] > -cfg.radius_m[1]
    keep = inside & above
    changed = True
    while changed:
        changed = False
        for i, j in touching:
            if keep[i] != keep[j] and above[i] and above[j]:
                keep[i] = keep[j] = True
                changed = True
    dropped = np.flatnonzero(~keep)
    if len(dropped):
        logger.warning(
            "rock pile seed %d: dropping %d rock(s) that left the region or the ground: %s",
            seed,
            len(dropped),
            dropped.tolist(),
        )
    return keep
