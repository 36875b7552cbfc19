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

Over several piles (`trial.piles`; rows with a `pile`), a pair is (pile, pose, repeat), the
pile is a random factor and the interval is for the mean over the population of piles: the
bootstrap draws piles first, then poses within each drawn pile, then repeats within each drawn
pose (`three_stage_bootstrap`); the t interval is on the per-pile means, piles - 1 degrees of
freedom; the pose spread is over the (pile, pose) cells. `variance_components` splits the
differences' variance into pile, pose and repeat parts.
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

PILES_METHOD_NOTE = (
    "Differences are paired: every controller starts from the same piles, initial poses and repeats, "
    "with the same seeds, as the reference controller, so each (pile, pose, repeat) where both trials "
    "finished ok is one pair; the difference is the controller's velocity minus the reference's, "
    "and wins counts the pairs where the controller is strictly faster. Pose spread is the "
    "standard deviation (ddof 1) of a controller's (pile, pose) mean velocities on those pairs. The "
    f"95 % intervals are for the mean over the population of piles: percentile intervals of a "
    f"three-stage bootstrap with {N_RESAMPLES} resamples: piles are drawn with replacement, then "
    "poses with replacement within each drawn pile, then repeats with replacement within each "
    "drawn pose; a resample's statistic is the mean of its pair differences (every pair weighs the "
    "same, as in the mean difference), and both controllers' spreads are taken on the same "
    f"resampled piles, poses and repeats. The resamples are drawn from numpy's default generator "
    f"seeded with {BOOTSTRAP_SEED}, a SHA-256 hash of the two controller names and the number of "
    "piles, so the table regenerates exactly."
)
"""The method note of a design over several piles."""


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
    n_piles: int = 1
    """piles with at least one pair [-]; above 1, the interval is over piles"""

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


Key = tuple[int, int, int]
"""(pile, pose, repeat) of a trial; pile 0 for rows without one."""


def _finished_velocities(rows: Iterable[dict]) -> dict[str, dict[Key, float]]:
    """controller -> {(pile, pose, repeat): velocity} of its trials with status ok and a finite
    velocity. Controllers appear in the order of their first row, also when none of their trials
    is ok."""
    out: dict[str, dict[Key, float]] = {}
    seen: set[tuple[str, int, int, int]] = set()
    for row in rows:
        controller, pose, repeat = str(row["controller"]), int(row["pose"]), int(row["repeat"])
        pile = int(row.get("pile") or 0)
        if (controller, pile, pose, repeat) in seen:
            where = f"pile {pile} " if pile else ""
            raise HarnessError(f"trial rows: {controller} {where}pose {pose} repeat {repeat} appears more than once")
        seen.add((controller, pile, pose, repeat))
        trials = out.setdefault(controller, {})
        raw = row["velocity_bl_per_min"]
        if row["status"] != "ok" or raw in (None, ""):
            continue
        velocity = float(raw)
        if math.isfinite(velocity):
            trials[(pile, pose, repeat)] = velocity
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


def _keyed(trials: dict) -> dict[Key, float]:
    """{(pile, pose, repeat): v}; {(pose, repeat): v} (one pile) is read as pile 0."""
    return {(key if len(key) == 3 else (0, *key)): v for key, v in trials.items()}


def _nested(controller_trials: dict, reference_trials: dict, pairs: list[Key]) -> list[list[tuple[np.ndarray, np.ndarray]]]:
    """Per pile, per pose: (controller velocities, reference velocities) of its pairs, in repeat order."""
    out = []
    for pile in sorted({k for k, _, _ in pairs}):
        cells = []
        for pose in sorted({p for k, p, _ in pairs if k == pile}):
            keys = [key for key in pairs if key[0] == pile and key[1] == pose]
            cells.append((np.array([controller_trials[key] for key in keys]), np.array([reference_trials[key] for key in keys])))
        out.append(cells)
    return out


def three_stage_bootstrap(
    nested: list[list[tuple[np.ndarray, np.ndarray]]], rngs: Sequence[np.random.Generator], n_resamples: int = N_RESAMPLES
) -> tuple[np.ndarray, np.ndarray]:
    """Bootstrap distributions of the paired mean difference and of the pose-spread difference
    over piles: `nested[k][i]` = (controller, reference) velocities of pile k's pose i, K piles,
    P_k poses in pile k, n_ki pairs in that pose (all >= 1); rngs = (pile, pose, repeat) streams.

    Stage 1, piles: `integers(0, K, (B, K))`. Stage 2, poses: in each drawn pile, P_k poses with
    replacement, floor(U * P_k), U = `random((B, K, max P))`. Stage 3, repeats: in each drawn
    pose, n_ki repeats with replacement, floor(U * n_ki), U = `random((B, K, max P, max n))`.
    A resample's difference is the mean of all its pair differences (every pair weighs the
    same); its spread difference is the std (ddof 1) over its drawn (pile, pose) slots of the
    controller's slot means minus the same for the reference.
    """
    pile_rng, pose_rng, repeat_rng = rngs
    n_piles = len(nested)
    poses = np.array([len(cells) for cells in nested], dtype=np.intp)  # (K,)
    width_p = int(poses.max())
    width_n = max(len(c) for cells in nested for c, _ in cells)
    shape = (n_piles, width_p + 1, width_n + 1)  # pose width_p and repeat width_n are zero padding
    v_c, v_r, counts = np.zeros(shape), np.zeros(shape), np.zeros((n_piles, width_p + 1), dtype=np.intp)
    for k, cells in enumerate(nested):
        for i, (c, r) in enumerate(cells):
            v_c[k, i, : c.size], v_r[k, i, : r.size], counts[k, i] = c, r, c.size
    in_cell = np.arange(width_n + 1) < counts[..., None]
    point = float((v_c - v_r)[in_cell].mean())
    centred = np.where(in_cell, v_c - v_r - point, 0.0)

    pile_idx = pile_rng.integers(0, n_piles, size=(n_resamples, n_piles))  # (B, K)
    drawn_p = poses[pile_idx]  # (B, K)
    pose_idx = (pose_rng.random((n_resamples, n_piles, width_p)) * drawn_p[..., None]).astype(np.intp)  # (B, K, P)
    pose_idx[np.arange(width_p) >= drawn_p[..., None]] = width_p
    drawn_n = counts[pile_idx[..., None], pose_idx]  # (B, K, P)
    repeat_idx = (repeat_rng.random((n_resamples, n_piles, width_p, width_n)) * drawn_n[..., None]).astype(np.intp)
    repeat_idx[np.arange(width_n) >= drawn_n[..., None]] = width_n
    flat = (pile_idx[..., None, None] * (width_p + 1) + pose_idx[..., None]) * (width_n + 1) + repeat_idx  # (B, K, P, N)

    def slot_sums(values: np.ndarray) -> np.ndarray:  # (B, K, P)
        return values.ravel()[flat].sum(axis=3)

    total = drawn_n.sum(axis=(1, 2))
    diff = point + slot_sums(centred).sum(axis=(1, 2)) / total
    used = drawn_n > 0
    slots = used.sum(axis=(1, 2))
    if slots.min() < 2:
        return diff, np.full(n_resamples, math.nan)
    safe_n = np.where(used, drawn_n, 1)

    def slot_spread(values: np.ndarray) -> np.ndarray:
        means = np.where(used, slot_sums(values) / safe_n, 0.0)
        centre = means.sum(axis=(1, 2)) / slots
        return np.sqrt((np.where(used, means - centre[:, None, None], 0.0) ** 2).sum(axis=(1, 2)) / (slots - 1))

    return diff, slot_spread(v_c) - slot_spread(v_r)


def t_pile_interval(nested: list[list[tuple[np.ndarray, np.ndarray]]]) -> tuple[float, float]:
    """Student's t interval (95 %) of the mean of the per-pile mean differences (a pile's mean:
    of all its pairs), piles - 1 degrees of freedom."""
    means = np.array([float(np.mean(np.concatenate([c - r for c, r in cells]))) for cells in nested])
    half = float(sps.t.ppf(0.975, means.size - 1)) * float(means.std(ddof=1)) / math.sqrt(means.size)
    return float(means.mean()) - half, float(means.mean()) + half


@dataclass(frozen=True)
class VarianceComponents:
    """The paired differences' variance split by level (method of moments, floored at 0):
    s_repeat^2 = pooled variance within poses; s_pose^2 = pooled variance of the pose means
    within piles - s_repeat^2 / R; s_pile^2 = variance of the pile means - s_pose^2 / P -
    s_repeat^2 / (P R), with P and R the mean poses per pile and pairs per pose. Each level's
    share of the variance of the overall mean: s_pile^2 / K, s_pose^2 / (K P), s_repeat^2 / (K P R),
    normalised. NaN where a level has no replication."""

    piles: int
    poses_per_pile: float
    repeats_per_pose: float
    s_pile: float
    s_pose: float
    s_repeat: float

    def shares(self) -> tuple[float, float, float]:
        k, p, r = self.piles, self.poses_per_pile, self.repeats_per_pose
        parts = [self.s_pile**2 / k, self.s_pose**2 / (k * p), self.s_repeat**2 / (k * p * r)]
        parts = [0.0 if not math.isfinite(x) else x for x in parts]
        total = sum(parts)
        return tuple(x / total for x in parts) if total > 0 else (math.nan, math.nan, math.nan)  # type: ignore[return-value]


def variance_components(nested: list[list[np.ndarray]]) -> VarianceComponents:
    """`nested[k][i]`: the pair differences of pile k's pose i."""
    pose_means = [[float(np.mean(d)) for d in cells] for cells in nested]
    within = [(d - d.mean()) for cells in nested for d in cells]
    df_repeat = sum(d.size - 1 for d in within)
    s_repeat2 = sum(float(np.sum(w**2)) for w in within) / df_repeat if df_repeat > 0 else math.nan
    r_bar = float(np.mean([d.size for cells in nested for d in cells]))
    df_pose = sum(len(m) - 1 for m in pose_means)
    pose_ss = sum(float(np.sum((np.array(m) - np.mean(m)) ** 2)) for m in pose_means)
    repeat_part = s_repeat2 if math.isfinite(s_repeat2) else 0.0
    s_pose2 = max(0.0, pose_ss / df_pose - repeat_part / r_bar) if df_pose > 0 else math.nan
    p_bar = float(np.mean([len(m) for m in pose_means]))
    pile_means = np.array([np.mean(m) for m in pose_means])
    s_pile2 = math.nan
    if pile_means.size > 1:
        pose_part = s_pose2 if math.isfinite(s_pose2) else 0.0
        s_pile2 = max(0.0, float(pile_means.var(ddof=1)) - pose_part / p_bar - repeat_part / (p_bar * r_bar))
    return VarianceComponents(len(nested), p_bar, r_bar, math.sqrt(s_pile2), math.sqrt(s_pose2), math.sqrt(s_repeat2))


def pair_components(controller_trials: dict, reference_trials: dict) -> VarianceComponents | None:
    """`variance_components` of controller - reference on their pairs ({(pile, pose, repeat): v});
    None without pairs."""
    controller_trials, reference_trials = _keyed(controller_trials), _keyed(reference_trials)
    pairs = sorted(controller_trials.keys() & reference_trials.keys())
    if not pairs:
        return None
    return variance_components([[c - r for c, r in cells] for cells in _nested(controller_trials, reference_trials, pairs)])


def _compare_piles(
    controller: str, reference: str, controller_trials: dict, reference_trials: dict, pairs: list[Key], n_resamples: int,
    interval: str,
) -> PairedComparison:
    nested = _nested(controller_trials, reference_trials, pairs)
    diffs = np.concatenate([c - r for cells in nested for c, r in cells])
    cell_c = np.array([c.mean() for cells in nested for c, _ in cells])
    cell_r = np.array([r.mean() for cells in nested for _, r in cells])
    seed = np.random.SeedSequence([BOOTSTRAP_SEED, stable_seed(controller), stable_seed(reference), len(nested)])
    boot_diff, boot_spread = three_stage_bootstrap(nested, [np.random.default_rng(s) for s in seed.spawn(3)], n_resamples)
    diff_low, diff_high = percentile_interval(boot_diff) if interval == "percentile" else t_pile_interval(nested)
    spread_low, spread_high = percentile_interval(boot_spread)
    pose_spread, reference_spread = _spread(cell_c), _spread(cell_r)
    return PairedComparison(
        controller=controller, reference=reference, paired_n=len(pairs), n_poses=int(cell_c.size),
        diff_mean=float(diffs.mean()), diff_ci_low=diff_low, diff_ci_high=diff_high, wins=int((diffs > 0).sum()),
        pose_spread=pose_spread, reference_pose_spread=reference_spread, spread_diff=pose_spread - reference_spread,
        spread_diff_ci_low=spread_low, spread_diff_ci_high=spread_high, n_piles=len(nested),
    )  # fmt: skip


def compare_pair(
    controller: str, reference: str, controller_trials: dict, reference_trials: dict, n_resamples: int = N_RESAMPLES,
    interval: str = "percentile",
) -> PairedComparison:
    """`controller` against `reference`, each given as {(pile, pose, repeat): velocity} of finished
    trials. `interval`: the difference's interval (`INTERVALS`); the spread difference's stays
    the bootstrap's. Pairs on one pile: the two-stage analysis; on several: the three-stage one
    (`three_stage_bootstrap`, `t_pile_interval`)."""
    if interval not in INTERVALS:
        raise HarnessError(f"analysis.interval: {interval!r} is not one of {', '.join(INTERVALS)}")
    controller_trials, reference_trials = _keyed(controller_trials), _keyed(reference_trials)
    pairs = sorted(controller_trials.keys() & reference_trials.keys())
    if not pairs:
        nan = math.nan
        return PairedComparison(controller, reference, 0, 0, nan, nan, nan, 0, nan, nan, nan, nan, nan, 0)
    if len({pile for pile, _, _ in pairs}) > 1:
        return _compare_piles(controller, reference, controller_trials, reference_trials, pairs, n_resamples, interval)
    controller_trials = {(p, r): v for (_, p, r), v in controller_trials.items()}
    reference_trials = {(p, r): v for (_, p, r), v in reference_trials.items()}
    pairs = [(p, r) for _, p, r in pairs]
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
