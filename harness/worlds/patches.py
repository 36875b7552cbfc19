"""Settling a large rock pile in patches, in parallel processes, then checking it whole.

A pile of more than `settle_patch_rocks` rocks is cut along x into an even number of strips of
equal width (2 x round(rocks / settle_patch_rocks), and no strip narrower than
MIN_STRIP_DIAMETERS rock diameters); each rock belongs to the strip its drop position lies in.
The even strips settle first, each alone in its own private client (`pile.settle_in_client`:
freezing, then verification); then the odd strips, each with the settled rocks of the even strips
within NEIGHBOUR_MARGIN_M of it loaded static around it. An odd strip's rock whose drop pose
overlaps a settled rock (bounding spheres, with the drop clearance) is first raised straight up
until it clears every settled rock and every rock raised before it, in index order. Finally the
whole pile is loaded in one client at the settled poses; the rocks within SEAM_BAND_M of a seam,
and every even-strip rock an odd-strip rock came to rest on, are verified at rest as in
`pile.settle_in_client` (loose, no freezing phase: each must stay slower than settle_speed_m_s
at every check for SETTLE_HOLD_S), the others stay static (each was verified at rest, loose, in
its own strip's client with every neighbour it has); then every rock is made dynamic for one
collision pass and the deepest contact of the whole pile checked against PENETRATION_TOL_M.

The strips of a phase are independent, so they run in up to `workers` forked processes; which
rocks form a strip, and every command each client receives, depend only on the config and the
seed, never on the number of workers: the pile is bitwise the same on any machine with the same
PyBullet. Where forking is not possible the strips settle one after another in this process.

Progress: each strip's client reports its rocks at rest into shared memory, and this process
sums them into one `SettleProgress` (every rock of a strip counts as at rest once the strip is
done; the final check reports as "verifying").
"""

from __future__ import annotations

import logging
import multiprocessing
import time
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from dataclasses import replace
from typing import Optional

import numpy as np

from harness.config.schema import RockPileWorld
from harness.worlds.pile import (
    DROP_CLEARANCE_M,
    PROGRESS_EVERY_S,
    PROGRESS_LOG_EVERY_S,
    SETTLE_RATE_HZ,
    FixedRocks,
    LooseRocks,
    ProgressCallback,
    Reporter,
    SettledPile,
    SettleProgress,
    can_fork,
    deliver_progress,
    finish_pile,
    settle_in_client,
    settle_pile,
    usable_cpus,
)

logger = logging.getLogger(__name__)

NEIGHBOUR_MARGIN_M = 1.0
"""Settled rocks whose centre lies within this distance of an odd strip (in x) are loaded static
around it: rocks of the strip that roll out of it land on them, not through them [m]."""
SEAM_BAND_M = 0.5
"""The final check lets the rocks whose centre lies within this distance of a seam between two
strips (in x) move, and every even-strip rock an odd-strip rock came to rest on; all others were
verified at rest in their strip's client with every neighbour they have, and stay static [m]."""
MIN_STRIP_DIAMETERS = 4.0
"""No strip is narrower than this many of the largest rock diameters [-]."""


def strips(cfg: RockPileWorld, positions: np.ndarray) -> tuple[int, np.ndarray]:
    """(number of strips, (n,) strip index of each rock by its drop x); one strip = no patches."""
    wanted = 2 * max(0, round(cfg.rocks / cfg.settle_patch_rocks))
    widest = 2 * int(cfg.region_m[0] / (2 * MIN_STRIP_DIAMETERS * 2.0 * cfg.radius_m[1]))
    count = min(wanted, widest)
    if count < 2:
        return 1, np.zeros(len(positions), dtype=np.int64)
    width = cfg.region_m[0] / count
    index = np.floor((positions[:, 0] + cfg.region_m[0] / 2.0) / width).astype(np.int64)
    return count, np.clip(index, 0, count - 1)


def settle_rocks(
    cfg: RockPileWorld,
    rocks: LooseRocks,
    positions: np.ndarray,
    orientations: np.ndarray,
    seed: int,
    progress: Optional[ProgressCallback] = None,
    workers: Optional[int] = None,
) -> SettledPile:
    """The settled pile: in one client (`pile.settle_pile`) when `strips` gives one strip, else in
    patches (module docstring). workers: processes settling strips at once (None = the CPUs this
    process may use); the pile does not depend on it."""
    count, strip = strips(cfg, positions)
    if count == 1:
        return settle_pile(cfg, rocks, positions, orientations, seed, progress)
    if workers is None:
        workers = usable_cpus()
    start = time.perf_counter()
    total = len(rocks.vertices)
    board = _Board(progress, total, count, start)
    settled_pos, settled_orn = positions.copy(), orientations.copy()
    done = np.zeros(total, dtype=bool)
    touched = np.zeros(total, dtype=bool)
    sim_steps = 0
    neighbours: dict[int, np.ndarray] = {}
    for phase in (0, 1):
        jobs = []
        for s in range(phase, count, 2):
            members = np.flatnonzero(strip == s)
            drop = settled_pos[members].copy()
            fixed = None
            if phase == 1:
                drop = raised_clear(drop, rocks.bounding_radii[members], settled_pos[done], rocks.bounding_radii[done])
                lo = -cfg.region_m[0] / 2.0 + s * cfg.region_m[0] / count
                near = np.flatnonzero(
                    done & (settled_pos[:, 0] >= lo - NEIGHBOUR_MARGIN_M)
                    & (settled_pos[:, 0] <= lo + cfg.region_m[0] / count + NEIGHBOUR_MARGIN_M)
                )  # fmt: skip
                fixed = FixedRocks(rocks.subset(near), settled_pos[near], settled_orn[near])
            else:
                near = np.zeros(0, dtype=np.int64)
            jobs.append((s, members, (cfg, rocks.subset(members), drop, settled_orn[members], fixed, seed)))
            neighbours[s] = near
        results = _run_phase(jobs, workers, board)
        for s, members, _ in jobs:
            positions_s, orientations_s, steps, touched_s = results[s]
            settled_pos[members], settled_orn[members] = positions_s, orientations_s
            touched[neighbours[s][touched_s]] = True
            done[members] = True
        sim_steps += max(results[s][2] for s, _, _ in jobs)
        board.next_phase(sim_steps / SETTLE_RATE_HZ)
        logger.info("rock pile seed %d: strips %s settled (%.0f s elapsed)", seed, [s for s, _, _ in jobs], time.perf_counter() - start)
    seams = -cfg.region_m[0] / 2.0 + cfg.region_m[0] / count * np.arange(1, count)
    near_seam = np.min(np.abs(settled_pos[:, 0, None] - seams[None, :]), axis=1) <= SEAM_BAND_M
    moving = near_seam | touched
    board.resting = total - int(moving.sum())
    reporter = Reporter(board.verifying, int(moving.sum()), start)
    reporter.every = board.every
    final = settle_in_client(
        cfg, rocks, settled_pos, settled_orn, seed, reporter, freeze_first=False, moving=moving
    )  # fmt: skip
    return finish_pile(cfg, final, seed, start, sim_steps=sim_steps + final.steps)


def raised_clear(drop: np.ndarray, radii: np.ndarray, settled: np.ndarray, settled_radii: np.ndarray) -> np.ndarray:
    """Drop positions (n, 3) raised straight up, in index order, until each rock's bounding sphere
    is at least DROP_CLEARANCE_M from every settled rock's and every earlier rock's [m]."""
    out = drop.copy()
    for i in range(len(out)):
        others = np.concatenate([settled, out[:i]])
        reach = radii[i] + np.concatenate([settled_radii, radii[:i]]) + DROP_CLEARANCE_M
        while True:
            overlap = np.linalg.norm(others - out[i], axis=1) < reach
            if not overlap.any():
                break
            gap_xy = np.hypot(others[overlap, 0] - out[i, 0], others[overlap, 1] - out[i, 1])
            lift = others[overlap, 2] + np.sqrt(np.maximum(reach[overlap] ** 2 - gap_xy**2, 0.0))
            out[i, 2] = float(lift.max()) + 1e-9
    return out


# ----------------------------------------------------------------------------- processes ---
_SHARED: Optional[object] = None
"""In a strip worker: the shared array of (rocks at rest, simulated steps) per strip."""


def _init_worker(shared) -> None:
    global _SHARED
    _SHARED = shared


def _settle_strip(strip: int, args: tuple) -> tuple[int, np.ndarray, np.ndarray, int, np.ndarray]:
    """Settle one strip (`pile.settle_in_client`, no final check); reports into `_SHARED`."""
    cfg, rocks, drop, orientations, fixed, seed = args

    def report(p: SettleProgress) -> None:
        # Every rock of the strip has come to rest once by the time the strip verifies.
        _SHARED[2 * strip] = p.at_rest if p.phase == "freezing" else p.total
        _SHARED[2 * strip + 1] = p.sim_s

    reporter = Reporter(report, len(rocks.vertices), time.perf_counter())
    reporter.every = PROGRESS_EVERY_S / 2.0
    result = settle_in_client(cfg, rocks, drop, orientations, seed, reporter, fixed=fixed, check=False)
    return strip, result.positions, result.orientations, result.steps, result.touched_fixed


def _run_phase(jobs: list, workers: int, board: "_Board") -> dict[int, tuple]:
    """Settle the strips of one phase: in forked processes when possible, else here; per strip
    (positions, orientations, steps, indices of the fixed rocks it touches)."""
    results: dict[int, tuple] = {}
    if workers > 1 and len(jobs) > 1 and can_fork():
        shared = multiprocessing.get_context("fork").Array("d", 2 * board.count, lock=False)
        context = multiprocessing.get_context("fork")
        with ProcessPoolExecutor(max_workers=min(workers, len(jobs)), mp_context=context,
                                 initializer=_init_worker, initargs=(shared,)) as pool:  # fmt: skip
            pending: set[Future] = {pool.submit(_settle_strip, s, args) for s, _, args in jobs}
            while pending:
                finished, pending = wait(pending, timeout=PROGRESS_EVERY_S, return_when=FIRST_COMPLETED)
                for future in finished:
                    s, *result = future.result()
                    results[s] = tuple(result)
                    pos = result[0]
                    board.strip_done(s, len(pos))
                for s, members, _ in jobs:
                    if s not in results:
                        board.strip_running(s, int(shared[2 * s]), float(shared[2 * s + 1]))
                board.emit_if_due()
        return results
    global _SHARED
    for s, members, args in jobs:
        _SHARED = _BoardSlot(board, s)
        _, *result = _settle_strip(s, args)
        results[s] = tuple(result)
        pos = result[0]
        board.strip_done(s, len(pos))
    _SHARED = None
    return results


class _BoardSlot:
    """Stands in for the shared array when strips settle in this process: forwards to the board."""

    def __init__(self, board: "_Board", strip: int):
        self.board, self.strip, self.values = board, strip, [0.0, 0.0]

    def __setitem__(self, index: int, value: float) -> None:
        self.values[index % 2] = value
        self.board.strip_running(self.strip, int(self.values[0]), float(self.values[1]))
        self.board.emit_if_due()


class _Board:
    """Sums the strips' progress into `SettleProgress` reports (or log lines) at a wall-clock interval."""

    def __init__(self, callback: Optional[ProgressCallback], total: int, count: int, start: float):
        self.callback, self.total, self.count, self.start = callback, total, count, start
        self.at_rest = [0] * count
        self.sim_s = [0.0] * count
        self.sim_offset = 0.0
        self.resting = 0
        """Rocks that stay static in the final check (counted at rest there) [-]."""
        self.every = PROGRESS_EVERY_S if callback is not None else PROGRESS_LOG_EVERY_S
        self.last = start

    def next_phase(self, sim_s: float) -> None:
        """The even strips are done: the odd strips' simulated time counts on from `sim_s` [s]."""
        self.sim_offset = sim_s
        self.sim_s = [0.0] * self.count

    def strip_running(self, strip: int, at_rest: int, sim_s: float) -> None:
        self.at_rest[strip], self.sim_s[strip] = at_rest, sim_s

    def strip_done(self, strip: int, rocks: int) -> None:
        self.at_rest[strip] = rocks

    def emit_if_due(self) -> None:
        now = time.perf_counter()
        if now - self.last < self.every:
            return
        at_rest = sum(self.at_rest)
        elapsed = now - self.start
        eta = (self.total - at_rest) * elapsed / at_rest if at_rest >= 0.1 * self.total else None
        self._emit(SettleProgress(at_rest, self.total, elapsed, eta, self.sim_offset + max(self.sim_s), "freezing"), now)

    def verifying(self, report: SettleProgress) -> None:
        """The final check's reports, passed on (its times counted from the start of settling)."""
        report = replace(
            report, at_rest=self.resting + report.at_rest, total=self.total, sim_s=self.sim_offset + report.sim_s
        )  # fmt: skip
        self._emit(report, time.perf_counter())

    def _emit(self, report: SettleProgress, now: float) -> None:
        self.last = now
        deliver_progress(self.callback, report, f", {self.count} strips")
