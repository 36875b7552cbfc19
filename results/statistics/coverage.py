"""Coverage of the 95 % intervals at the sizes the project uses: a simulation study.

    python results/statistics/coverage.py            # writes results/statistics/COVERAGE.md (about 10-20 min)
    python results/statistics/coverage.py --quick    # 200 replicates per cell, a smoke run

The model is fitted to the committed declared confirmation (`results/sensitivity/confirmation/`:
two piles, 5 poses x 4 repeats, each of NC, NDC, PDC and DS), for the paired differences DS - NC
and PDC - NC:

    d[k, p, r] = mu + a[k] + b[k, p] + e[k, p, r]

a pile effect a ~ N(0, s_pile^2); a pose effect b and a pair effect e drawn from the observed
standardized residuals of their level (pooled over both piles, so their tails are the observed
tails), scaled to s_pose and s_pair. The components by the method of moments:
s_pair^2 = sum of squared pair residuals / (K P (R - 1)); s_pose^2 = sum of squared pose
residuals / (K (P - 1)) - s_pair^2 / R; s_pile^2 = variance of the pile means - s_pose^2 / P -
s_pair^2 / (P R), each floored at 0.

What an interval is for: with one pile, the mean over that pile's poses (mu + a[k]); with
several, the mean over piles (mu). Every method is translation-equivariant (shifting all the
differences by c shifts the interval by c), so coverage does not depend on mu: the study runs
mu = 0 and checks mu = 0.10 on one design (the same draws, shifted: the same coverage).

Designs: poses P in {3, 5, 10}, repeats R in {2, 4}, piles K in {1, 2, 4}; REPLICATES replicates
per cell (standard error of a 95 % coverage about 0.5 % at 2000), each interval's bootstrap with
RESAMPLES resamples (the summaries use 10000; fewer here to keep the run to minutes, which
widens each bootstrap quantile's own noise a little, not its coverage). Also: the committed
confirmation resampled as a population (subsets of each pile's poses and repeats, the truth the
pile's full mean), for the designs it can support.

The default is then chosen by the rule written in COVERAGE.md before the table existed: among
the methods with at least 94 % coverage at P = 5, R = 4, one pile, the narrowest (mean width).
"""

from __future__ import annotations

import argparse
import csv
import itertools
import math
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
sys.path.insert(0, str(ROOT))
from harness.experiment.intervals import FUNCTIONS, METHODS  # noqa: E402

SOURCE = ROOT / "results" / "sensitivity" / "confirmation" / "trials.csv"
REPLICATES = 2000
RESAMPLES = 1000
POSES, REPEATS, PILES = (3, 5, 10), (2, 4), (1, 2, 4)
COMPARISONS = ("DS", "PDC")
SEED = 31


def observed(controller: str) -> np.ndarray:
    """(K, P, R) differences controller - NC of the committed confirmation, piles by seed."""
    rows = list(csv.DictReader(open(SOURCE, newline="", encoding="utf-8")))
    seeds = sorted({r["world.seed"] for r in rows}, key=int)
    poses = sorted({int(r["pose"]) for r in rows})
    repeats = sorted({int(r["repeat"]) for r in rows})
    v = {(r["world.seed"], r["controller"], int(r["pose"]), int(r["repeat"])): float(r["velocity_bl_per_min"]) for r in rows if r["status"] == "ok"}
    return np.array([[[v[(s, controller, p, r)] - v[(s, "NC", p, r)] for r in repeats] for p in poses] for s in seeds])


def components(d: np.ndarray) -> dict:
    """Method-of-moments variance components and the standardized residual pools of a (K, P, R) array."""
    k, p, r = d.shape
    pose_means = d.mean(axis=2)
    pile_means = d.mean(axis=(1, 2))
    pair_res = d - pose_means[:, :, None]
    pose_res = pose_means - pile_means[:, None]
    s_pair2 = float(np.sum(pair_res**2) / (k * p * (r - 1)))
    s_pose2 = max(0.0, float(np.sum(pose_res**2) / (k * (p - 1))) - s_pair2 / r)
    s_pile2 = max(0.0, float(np.var(pile_means, ddof=1)) - s_pose2 / p - s_pair2 / (p * r)) if k > 1 else 0.0
    pair_pool = (pair_res * math.sqrt(r / (r - 1))).ravel()
    pose_pool = (pose_res * math.sqrt(p / (p - 1))).ravel()
    return {
        "s_pile": math.sqrt(s_pile2), "s_pose": math.sqrt(s_pose2), "s_pair": math.sqrt(s_pair2),
        "pair_pool": pair_pool / pair_pool.std(), "pose_pool": pose_pool / pose_pool.std() if pose_pool.std() > 0 else pose_pool,
        "mean": float(d.mean()),
    }  # fmt: skip


def simulate(comp: dict, design: tuple[int, int, int], rng: np.random.Generator, mu: float = 0.0) -> tuple[np.ndarray, float]:
    """One replicate (K, P, R) and its target: mu + a (one pile) or mu (several)."""
    k, p, r = design
    a = rng.normal(0.0, comp["s_pile"], k)
    b = comp["s_pose"] * rng.choice(comp["pose_pool"], size=(k, p))
    e = comp["s_pair"] * rng.choice(comp["pair_pool"], size=(k, p, r))
    d = mu + a[:, None, None] + b[:, :, None] + e
    return d, (mu + a[0] if k == 1 else mu)


def cell(comp: dict, design: tuple[int, int, int], replicates: int, seed: int, mu: float = 0.0) -> dict:
    """Coverage and mean width of every method over `replicates` replicates of one design."""
    rng = np.random.default_rng(seed)
    hits = {m: 0 for m in METHODS}
    widths: dict[str, list[float]] = {m: [] for m in METHODS}
    for _ in range(replicates):
        d, target = simulate(comp, design, rng, mu)
        boot_rng = np.random.default_rng(rng.integers(2**63))
        for method in METHODS:
            low, high = FUNCTIONS[method](d, boot_rng, RESAMPLES)
            hits[method] += low <= target <= high
            widths[method].append(high - low)
    return _rates(hits, widths, replicates)


def _rates(hits: dict, widths: dict, replicates: int) -> dict:
    """{method: (coverage, mean width)}; (NaN, NaN) for a method not defined at the design."""
    out = {}
    for m in METHODS:
        w = np.array(widths[m])
        out[m] = (math.nan, math.nan) if np.all(np.isnan(w)) else (hits[m] / replicates, float(np.mean(w)))
    return out


def population(d: np.ndarray, n_poses: int, n_repeats: int, replicates: int, seed: int) -> dict:
    """The committed trials as the population: per replicate one pile, n_poses of its poses and
    n_repeats of each pose's repeats without replacement; the truth is that pile's full mean."""
    rng = np.random.default_rng(seed)
    k, p, r = d.shape
    hits = {m: 0 for m in METHODS}
    widths: dict[str, list[float]] = {m: [] for m in METHODS}
    for _ in range(replicates):
        pile = int(rng.integers(k))
        poses = rng.choice(p, n_poses, replace=False)
        sample = np.array([d[pile, q, rng.choice(r, n_repeats, replace=False)] for q in poses])[None]
        boot_rng = np.random.default_rng(rng.integers(2**63))
        for method in METHODS:
            low, high = FUNCTIONS[method](sample, boot_rng, RESAMPLES)
            hits[method] += low <= d[pile].mean() <= high
            widths[method].append(high - low)
    return _rates(hits, widths, replicates)


def _fmt(coverage: float, width: float) -> str:
    if math.isnan(coverage):
        return "n/a"
    w = "inf" if not math.isfinite(width) else f"{width:.3f}"
    return f"{100 * coverage:.1f} % / {w}"


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="200 replicates per cell (a smoke run; writes COVERAGE.quick.md)")
    args = parser.parse_args()
    replicates = 200 if args.quick else REPLICATES
    started = time.time()
    lines_fit, rows_sim, rows_pop = [], [], []
    for controller in COMPARISONS:
        d = observed(controller)
        comp = components(d)
        lines_fit.append(f"| {controller} - NC | {comp['mean']:+.3f} | {comp['s_pile']:.3f} | {comp['s_pose']:.3f} | {comp['s_pair']:.3f} |")
        for i, (k, p, r) in enumerate(itertools.product(PILES, POSES, REPEATS)):
            result = cell(comp, (k, p, r), replicates, SEED + 1000 * COMPARISONS.index(controller) + i)
            rows_sim.append((controller, k, p, r, result))
            print(f"{controller} K={k} P={p} R={r}: " + ", ".join(f"{m} {_fmt(*result[m])}" for m in METHODS), flush=True)
        for p, r in ((3, 2), (3, 4), (5, 2), (4, 3)):
            rows_pop.append((controller, p, r, population(d, p, r, replicates, SEED + 7 + p * 10 + r)))
    # the translation check: mu = 0.10 on one design, the same draws
    comp = components(observed("DS"))
    shifted = cell(comp, (1, 5, 4), replicates // 4, SEED, mu=0.10)
    plain = cell(comp, (1, 5, 4), replicates // 4, SEED, mu=0.0)
    invariant = all(abs(shifted[m][0] - plain[m][0]) < 1e-12 for m in METHODS)

    header = "| comparison | piles | poses | repeats | " + " | ".join(METHODS) + " |"
    rule = "|---|---:|---:|---:|" + "---|" * len(METHODS)
    out = [
        "# Coverage of the 95 % intervals (generated)",
        "",
        f"Written by `coverage.py` ({replicates} replicates per cell, {RESAMPLES} bootstrap resamples per interval, seed {SEED}, "
        f"{(time.time() - started) / 60:.0f} min). Each cell: coverage of the target / mean width [body lengths per minute]. "
        "The model, the target of an interval and the methods: `coverage.py` and `harness/experiment/intervals.py`.",
        "",
        "## The fitted model (the committed confirmation, 2 piles x 5 poses x 4 repeats)",
        "",
        "| difference | mean | s_pile | s_pose | s_pair |",
        "|---|---:|---:|---:|---:|",
        *lines_fit,
        "",
        "## Simulated designs",
        "",
        header,
        rule,
        *[f"| {c} - NC | {k} | {p} | {r} | " + " | ".join(_fmt(*res[m]) for m in METHODS) + " |" for c, k, p, r, res in rows_sim],
        "",
        "## The committed confirmation resampled as a population (one pile; truth: the pile's mean over its 5 x 4 trials)",
        "",
        "| comparison | poses | repeats | " + " | ".join(METHODS) + " |",
        "|---|---:|---:|" + "---|" * len(METHODS),
        *[f"| {c} - NC | {p} | {r} | " + " | ".join(_fmt(*res[m]) for m in METHODS) + " |" for c, p, r, res in rows_pop],
        "",
        f"Translation check (DS - NC, 1 pile, 5 x 4, {replicates // 4} replicates, mu = 0 and 0.10 on the same draws): "
        + ("the same coverage for every method." if invariant else "coverage DIFFERS: " + ", ".join(f"{m} {plain[m][0]:.3f} vs {shifted[m][0]:.3f}" for m in METHODS)),
        "",
    ]
    target = HERE / ("COVERAGE.quick.md" if args.quick else "coverage_table.md")
    target.write_text("\n".join(out), encoding="utf-8")
    print(f"wrote {target}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
