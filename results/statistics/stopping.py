"""Coverage of intervals from runs that stop on their width (`--until-halfwidth`): a simulation study.

    python results/statistics/stopping.py            # writes results/statistics/stopping_table.md (minutes)
    python results/statistics/stopping.py --quick    # 200 replicates per cell, a smoke run

A run stopped on the width reads its data to decide its size, so its final interval is not the
interval of a fixed design; if rounds that happen to see little spread stop early, the interval
undercovers. This study runs the rule of `harness/experiment/precision.py` itself (`decide`:
grow to the size the round's variance components predict, by at least one and at most
doubling, up to the cap) on paired differences drawn from the model of `coverage.py` (fitted to
the committed confirmation: DS - NC and PDC - NC), with the summaries' interval (the percentile
bootstrap, two-stage on one pile, three-stage over piles; RESAMPLES resamples), and counts how
often the final interval covers its target: the pile's mean with one pile, the mean over piles
with several. Each replicate draws a population of the cap's size once; a round uses its first
K piles and P poses. Targets H are chosen so that most runs must grow: 0.7 of the start's
expected half-width when poses are added (about twice the poses), 0.8 when piles are (about
1.6 times the piles, within the cap of 8).
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(HERE))
from coverage import components, observed  # noqa: E402

from harness.config.schema import ExperimentConfig  # noqa: E402
from harness.experiment.intervals import percentile  # noqa: E402
from harness.experiment.precision import PointRound, Target, decide, predicted_halfwidth  # noqa: E402
from harness.experiment.stats import VarianceComponents, variance_components  # noqa: E402

REPLICATES = 2000
RESAMPLES = 1000
SEED = 47
REPEATS = 4
# (comparison, level, start piles, start poses, cap)
DESIGNS = [
    ("DS", "poses", 1, 5, 20), ("PDC", "poses", 1, 5, 20),
    ("DS", "piles", 4, 5, 8), ("PDC", "piles", 4, 5, 8),
]  # fmt: skip


def _config(piles: int, poses: int) -> ExperimentConfig:
    return ExperimentConfig.model_validate(
        {"world": {"type": "rock_pile"}, "controllers": ["NC", "DS"], "trial": {"piles": piles, "poses": poses, "repeats": REPEATS}}
    )


def _draw(comp: dict, k: int, p: int, rng: np.random.Generator) -> tuple[np.ndarray, float]:
    a = rng.normal(0.0, comp["s_pile"], k)
    b = comp["s_pose"] * rng.choice(comp["pose_pool"], size=(k, p))
    e = comp["s_pair"] * rng.choice(comp["pair_pool"], size=(k, p, REPEATS))
    return a[:, None, None] + b[:, :, None] + e, float(a[0])


def replicate(comp: dict, level: str, k0: int, p0: int, cap: int, halfwidth: float, rng: np.random.Generator) -> dict:
    k_max, p_max = (k0, cap) if level == "poses" else (cap, p0)
    d, first_pile = _draw(comp, k_max, p_max, rng)
    truth = first_pile if k0 == 1 else 0.0
    target = Target(halfwidth, level, cap)  # type: ignore[arg-type]
    k, p = k0, p0
    boot = np.random.default_rng(rng.integers(2**63))
    while True:
        sample = d[:k, :p]
        low, high = percentile(sample, boot, RESAMPLES)
        comps = variance_components([[sample[i, j] for j in range(p)] for i in range(k)])
        decision = decide([PointRound("", {"d": (high - low) / 2}, {"d": comps})], _config(k, p), target)
        if decision.stop:
            return {"covered": low <= truth <= high, "size": k if level == "piles" else p, "reason": decision.reason, "width": high - low}
        k, p = (k, decision.size) if level == "poses" else (decision.size, p)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="200 replicates per cell (writes stopping_table.quick.md)")
    args = parser.parse_args()
    replicates = 200 if args.quick else REPLICATES
    started = time.time()
    rows = []
    for i, (controller, level, k0, p0, cap) in enumerate(DESIGNS):
        comp = components(observed(controller))
        vc = VarianceComponents(k0, float(p0), float(REPEATS), comp["s_pile"], comp["s_pose"], comp["s_pair"])
        start_hw = predicted_halfwidth(vc, k0, p0, REPEATS, "percentile")
        halfwidth = round((0.7 if level == "poses" else 0.8) * start_hw, 3)
        rng = np.random.default_rng(SEED + i)
        results = [replicate(comp, level, k0, p0, cap, halfwidth, rng) for _ in range(replicates)]
        covered = sum(r["covered"] for r in results) / replicates
        reached = sum(r["reason"] == "reached" for r in results) / replicates
        sizes = np.array([r["size"] for r in results])
        by_reason = {
            reason: (sum(r["covered"] for r in results if r["reason"] == reason), sum(r["reason"] == reason for r in results))
            for reason in ("reached", "cap")
        }
        rows.append((controller, level, k0, p0, cap, halfwidth, start_hw, covered, reached, sizes, by_reason))
        print(f"{controller} {level} start {k0}x{p0}, cap {cap}, H {halfwidth}: coverage {covered:.3f}, reached {reached:.2f}, "
              f"mean size {sizes.mean():.1f}", flush=True)  # fmt: skip
    se = math.sqrt(0.95 * 0.05 / replicates)
    out = [
        "# Coverage of intervals from runs stopped on their width (generated)",
        "",
        f"Written by `stopping.py` ({replicates} replicates per cell, {RESAMPLES} bootstrap resamples per interval, seed {SEED}, "
        f"{(time.time() - started) / 60:.0f} min; standard error of a 95 % coverage {100 * se:.1f} %). The rule: "
        "`harness/experiment/precision.py` (`decide`); the model: `coverage.py`, fitted to the committed confirmation; "
        f"{REPEATS} repeats per pose; the interval: the percentile bootstrap (two-stage on one pile, three-stage over piles).",
        "",
        "| difference | level added | start (piles x poses) | cap | target half-width H | start's expected half-width | "
        "coverage | stopped at H | mean final size | coverage when stopped at H / at the cap |",
        "|---|---|---|---:|---:|---:|---:|---:|---:|---|",
    ]
    for controller, level, k0, p0, cap, h, start_hw, covered, reached, sizes, by_reason in rows:
        parts = [f"{100 * c / n:.1f} % of {n}" if n else "none" for c, n in (by_reason["reached"], by_reason["cap"])]
        out.append(
            f"| {controller} - NC | {level} | {k0} x {p0} | {cap} | {h:.3f} | {start_hw:.3f} | {100 * covered:.1f} % | "
            f"{100 * reached:.0f} % | {sizes.mean():.1f} | {' / '.join(parts)} |"
        )
    out.append("")
    target = HERE / ("stopping_table.quick.md" if args.quick else "stopping_table.md")
    target.write_text("\n".join(out), encoding="utf-8")
    print(f"wrote {target}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
