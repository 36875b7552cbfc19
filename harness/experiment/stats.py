"""Paired statistics of every controller against a reference controller (default NC).

Every controller faces the same (pose, repeat) with the same seeds (common random numbers), so
trial (controller, p, r) and trial (reference, p, r) form a pair. A pair counts when both trials
finished with status "ok" and a finite velocity; a failed trial removes its pair only.

Per controller, on its pairs with the reference:

    d_pr = v_controller(p, r) - v_reference(p, r)              [body lengths / min]
    diff_mean = sum_pr d_pr / paired_n                          every pair weighs the same
    wins = #{pr : d_pr > 0}                                     strictly faster
    pose_spread = std_p(mean_r v_controller(p, r)), ddof=1      sensitivity to initial pose
    spread_diff = pose_spread - reference_pose_spread           both on the same pairs

The intervals come from a two-stage bootstrap (see `two_stage_bootstrap`): repeats of one pose
share the pose, so they are not independent; poses are resampled first, then repeats within
each drawn pose. The statistic of a resample is the mean of all pair differences it contains,
so a pose weighs by its number of pairs, as it does in `diff_mean`. Resamples come from a
`numpy.random.Generator` seeded by `BOOTSTRAP_SEED` and a SHA-256 hash of the two controller
names, so the same rows give the same floats in every process.
"""

from __future__ import annotations

import hashlib
import math
from dataclasses import asdict, dataclass
from typing import Iterable, Sequence

import numpy as np
from scipy import stats as sps

from harness.core.errors import HarnessError

N_RESAMPLES = 10_000
"""Bootstrap resamples per controller [-]."""
PERCENTILES = (2.5, 97.5)
"""Percentile interval of the bootstrap distribution: a 95 % interval [%]."""
BOOTSTRAP_SEED = 20200
"""Fixed part of every bootstrap seed; the controller names make up the rest."""

METHOD_NOTE = (
    "Differences are paired: every controller starts from the same initial poses and repeats, "
    "with the same seeds, as the reference controller, so each (pose, repeat) where both trials "
    "finished ok is one pair; the difference is the controller's velocity minus the reference's, "
    "and wins counts the pairs where the controller is strictly faster. Pose spread is the "
    "standard deviation (ddof 1) of a controller's per-pose mean velocities on those pairs. The "
    f"95 % intervals are percentile intervals of a two-stage bootstrap with {N_RESAMPLES} "
    "resamples: poses are drawn with replacement, then repeats with replacement within each "
    "drawn pose, because repeats of one pose are not independent; a resample's statistic is the "
    "mean of its pair differences (every pair weighs the same, as in the mean difference), and "
    "both controllers' spreads are taken on the same resampled poses and repeats. The resamples "
    f"are drawn from numpy's default generator seeded with {BOOTSTRAP_SEED} and a SHA-256 hash "
    "of the two controller names, so the table regenerates exactly."
)


@dataclass(frozen=True)
class PairedComparison:
    """One controller against the reference. NaN where a number is undefined (no pairs, or
    fewer than 2 poses for a spread); velocities in body lengths per minute."""

    controller: str
    reference: str
    paired_n: int
    """pairs where both trials finished ok [-]"""
    n_poses: int
    """poses with at least one pair [-]"""
    diff_mean: float
    """mean over pairs of controller minus reference velocity [BL/min]"""
    diff_ci_low: float
    diff_ci_high: float
    wins: int
    """pairs where the controller is strictly faster [-]"""
    pose_spread: float
    """std (ddof 1) of the controller's per-pose mean velocities on the pairs [BL/min]"""
    reference_pose_spread: float
    """the same for the reference, on the same pairs [BL/min]"""
    spread_diff: float
    """pose_spread - reference_pose_spread [BL/min]"""
    spread_diff_ci_low: float
    spread_diff_ci_high: float

    def as_dict(self) -> dict:
        return asdict(self)


def stable_seed(text: str) -> int:
    """First 8 bytes of SHA-256 of `text` as an int: the same in every process (hash() is not)."""
    return int.from_bytes(hashlib.sha256(text.encode("utf-8")).digest()[:8], "little")


def bootstrap_generators(controller: str, reference: str) -> tuple[np.random.Generator, np.random.Generator]:
    """(pose_rng, repeat_rng) of one comparison: two independent streams of one seed sequence."""
    seed = np.random.SeedSequence([BOOTSTRAP_SEED, stable_seed(controller), stable_seed(reference)])
    pose_seq, repeat_seq = seed.spawn(2)
    return np.random.default_rng(pose_seq), np.random.default_rng(repeat_seq)


def _padded(groups: Sequence[np.ndarray], width: int) -> np.ndarray:
    out = np.zeros((len(groups), width))
    for i, group in enumerate(groups):
        out[i, : group.size] = group
    return out


def two_stage_bootstrap(
    controller_by_pose: Sequence[np.ndarray],
    reference_by_pose: Sequence[np.ndarray],
    pose_rng: np.random.Generator,
    repeat_rng: np.random.Generator,
    n_resamples: int = N_RESAMPLES,
) -> tuple[np.ndarray, np.ndarray]:
    """Bootstrap distributions of the paired mean difference and of the pose-spread difference.

    `controller_by_pose[i]`, `reference_by_pose[i]`: (n_i,) velocities of pose i's pairs, in the
    same repeat order; P = number of poses, every n_i >= 1.

    Stage 1, poses: `pose_rng.integers(0, P, size=(B, P))`, P poses with replacement.
    Stage 2, repeats: in each drawn pose i, n_i repeats with replacement, index floor(U * n_i)
    with U = `repeat_rng.random((B, P, max n_i))` (only the first n_i of the row are used).

    Returns (diff, spread_diff), each (B,):
      diff = sum of the resample's pair differences / its number of pairs (every pair weighs
        the same, so a pose weighs by its pair count, as in the point estimate);
      spread_diff = std (ddof 1) over the P drawn poses of the controller's per-pose mean
        minus the same for the reference, on the same draws; NaN when P < 2.
    Memory: a few float arrays of B x P x max n_i.
    """
    counts = np.array([len(g) for g in controller_by_pose], dtype=np.intp)  # (P,)
    if counts.size == 0 or counts.min() < 1:
        raise ValueError("two_stage_bootstrap: every pose needs at least one pair")
    if [len(g) for g in reference_by_pose] != counts.tolist():
        raise ValueError("two_stage_bootstrap: controller and reference poses differ in pair counts")
    n_poses, width = counts.size, int(counts.max())
    # Pose i's pairs fill row i from the left; column `width` and the padding hold 0.
    v_controller = _padded([np.asarray(g, dtype=float) for g in controller_by_pose], width + 1)  # (P, N+1)
    v_reference = _padded([np.asarray(g, dtype=float) for g in reference_by_pose], width + 1)  # (P, N+1)
    in_pose = np.arange(width + 1) < counts[:, None]  # (P, N+1)
    point = float((v_controller - v_reference)[in_pose].mean())
    # Centred on the point estimate, so equal differences give every resample `point` (to rounding).
    centred = np.where(in_pose, v_controller - v_reference - point, 0.0)  # (P, N+1)

    pose_idx = pose_rng.integers(0, n_poses, size=(n_resamples, n_poses))  # (B, P)
    drawn_n = counts[pose_idx]  # (B, P)
    repeat_idx = (repeat_rng.random((n_resamples, n_poses, width)) * drawn_n[..., None]).astype(np.intp)  # (B, P, N)
    # Slots past a drawn pose's n_i point at the zero column, so plain sums skip them.
    repeat_idx[np.arange(width) >= drawn_n[..., None]] = width
    flat_idx = pose_idx[..., None] * (width + 1) + repeat_idx  # (B, P, N) into the raveled (P, N+1)

    def slot_sums(values: np.ndarray) -> np.ndarray:  # (B, P): sum over the repeats drawn in each slot
        return values.ravel()[flat_idx].sum(axis=2)

    diff = point + slot_sums(centred).sum(axis=1) / drawn_n.sum(axis=1)
    if n_poses < 2:
        return diff, np.full(n_resamples, math.nan)
    spread_controller = (slot_sums(v_controller) / drawn_n).std(axis=1, ddof=1)
    spread_reference = (slot_sums(v_reference) / drawn_n).std(axis=1, ddof=1)
    spread_diff = spread_controller - spread_reference
    return diff, spread_diff


def percentile_interval(samples: np.ndarray) -> tuple[float, float]:
    """The `PERCENTILES` of a bootstrap distribution (NaN when it holds NaN)."""
    if samples.size == 0 or not np.all(np.isfinite(samples)):
        return math.nan, math.nan
    low, high = np.percentile(samples, PERCENTILES)
    return float(low), float(high)


def _finished_velocities(rows: Iterable[dict]) -> dict[str, dict[tuple[int, int], float]]:
    """controller -> {(pose, repeat): velocity} of its trials with status ok and a finite velocity.

    Controllers appear in the order of their first row, also when none of their trials is ok."""
    out: dict[str, dict[tuple[int, int], float]] = {}
    seen: set[tuple[str, int, int]] = set()
    for row in rows:
        controller, pose, repeat = str(row["controller"]), int(row["pose"]), int(row["repeat"])
        if (controller, pose, repeat) in seen:
            raise HarnessError(f"trial rows: {controller} pose {pose} repeat {repeat} appears more than once")
        seen.add((controller, pose, repeat))
        trials = out.setdefault(controller, {})
        raw = row["velocity_bl_per_min"]
        if row["status"] != "ok" or raw in (None, ""):
            continue
        velocity = float(raw)
        if math.isfinite(velocity):
            trials[(pose, repeat)] = velocity
    return out


def _spread(pose_means: np.ndarray) -> float:
    return float(pose_means.std(ddof=1)) if pose_means.size >= 2 else math.nan


INTERVALS = ("percentile", "t")
"""The interval methods of the difference (`analysis.interval`; results/statistics/COVERAGE.md)."""


def t_pose_interval(controller_by_pose: Sequence[np.ndarray], reference_by_pose: Sequence[np.ndarray]) -> tuple[float, float]:
    """Student's t interval (95 %) of the mean of the per-pose mean differences, poses - 1 degrees
    of freedom; NaN with fewer than 2 poses. With as many pairs in every pose its centre is
    `diff_mean`; otherwise it is the unweighted mean of the pose means."""
    means = np.array([float(np.mean(c - r)) for c, r in zip(controller_by_pose, reference_by_pose)])
    if means.size < 2:
        return math.nan, math.nan
    half = float(sps.t.ppf(0.975, means.size - 1)) * float(means.std(ddof=1)) / math.sqrt(means.size)
    return float(means.mean()) - half, float(means.mean()) + half


def compare_pair(
    controller: str, reference: str, controller_trials: dict, reference_trials: dict, n_resamples: int = N_RESAMPLES,
    interval: str = "percentile",
) -> PairedComparison:
    """`controller` against `reference`, each given as {(pose, repeat): velocity} of finished trials.
    `interval`: the difference's interval (`INTERVALS`); the spread difference's stays the
    bootstrap's."""
    if interval not in INTERVALS:
        raise HarnessError(f"analysis.interval: {interval!r} is not one of {', '.join(INTERVALS)}")
    pairs = sorted(controller_trials.keys() & reference_trials.keys())
    if not pairs:
        nan = math.nan
        return PairedComparison(controller, reference, 0, 0, nan, nan, nan, 0, nan, nan, nan, nan, nan)
    poses = sorted({pose for pose, _ in pairs})
    by_pose = {pose: [pr for pr in pairs if pr[0] == pose] for pose in poses}
    controller_by_pose = [np.array([controller_trials[pr] for pr in by_pose[p]]) for p in poses]
    reference_by_pose = [np.array([reference_trials[pr] for pr in by_pose[p]]) for p in poses]

    diffs = np.concatenate(controller_by_pose) - np.concatenate(reference_by_pose)  # (paired_n,)
    pose_spread = _spread(np.array([v.mean() for v in controller_by_pose]))
    reference_spread = _spread(np.array([v.mean() for v in reference_by_pose]))
    pose_rng, repeat_rng = bootstrap_generators(controller, reference)
    boot_diff, boot_spread = two_stage_bootstrap(
        controller_by_pose, reference_by_pose, pose_rng, repeat_rng, n_resamples
    )
    diff_low, diff_high = percentile_interval(boot_diff) if interval == "percentile" else t_pose_interval(controller_by_pose, reference_by_pose)
    spread_low, spread_high = percentile_interval(boot_spread)
    return PairedComparison(
        controller=controller,
        reference=reference,
        paired_n=len(pairs),
        n_poses=len(poses),
        diff_mean=float(diffs.mean()),
        diff_ci_low=diff_low,
        diff_ci_high=diff_high,
        wins=int((diffs > 0).sum()),
        pose_spread=pose_spread,
        reference_pose_spread=reference_spread,
        spread_diff=pose_spread - reference_spread,
        spread_diff_ci_low=spread_low,
        spread_diff_ci_high=spread_high,
    )


def paired_comparisons(
    rows: Iterable[dict], reference: str = "NC", controllers: Sequence[str] | None = None, interval: str = "percentile"
) -> list[PairedComparison]:
    """Every controller against `reference`, from trial rows (dicts with `controller`, `pose`,
    `repeat`, `status` and `velocity_bl_per_min`, e.g. from `trials.csv`).

    `controllers`: which and in which order (default: order of first appearance in the rows).
    The reference's own row compares it with itself: its pairs are its finished trials, the
    differences and their intervals are exactly 0, wins 0, and its pose_spread is its own.
    Row order does not change any number.
    """
    trials = _finished_velocities(rows)
    if reference not in trials:
        raise HarnessError(f"trial rows: no trials of the reference controller {reference!r}")
    names = list(trials) if controllers is None else list(controllers)
    missing = [name for name in names if name not in trials]
    if missing:
        raise HarnessError(f"trial rows: no trials of controller {', '.join(map(repr, missing))}")
    return [compare_pair(name, reference, trials[name], trials[reference], interval=interval) for name in names]
