"""Numbers quoted in results/paper/README.md, computed from the committed trials.csv files
through the Python API (`harness.load`, docs/API.md).

    python results/paper/analyze.py            # prints every table of the README's evidence
"""

from __future__ import annotations

import math
from pathlib import Path

import pandas as pd

import harness

HERE = Path(__file__).resolve().parent
ORDER = ["NC", "NDC", "PDC", "DS"]


def fmt(x: float) -> str:
    return "n/a" if x is None or (isinstance(x, float) and math.isnan(x)) else f"{x:.2f}"


def ok_trials(folder: Path) -> tuple[pd.DataFrame, pd.DataFrame]:
    """(every trial, the finished ones) of a results folder, controllers in the paper's order."""
    trials = harness.load(folder).trials
    return trials, trials[trials.status == "ok"]


def controllers(trials: pd.DataFrame) -> list[str]:
    return [c for c in ORDER if c in set(trials.controller)]


def per_controller(trials: pd.DataFrame, ok: pd.DataFrame) -> None:
    print("| controller | mean | std | worst pose | best pose | lat PDC | lat NDC | dor PDC | dor NDC | switches/trial (lat, dor) | failed |")
    print("|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    for c in controllers(trials):
        mine = ok[ok.controller == c]
        v = mine.velocity_bl_per_min
        pose_means = mine.groupby("pose").velocity_bl_per_min.mean()
        frac = mine[["lateral_frac_pdc", "lateral_frac_ndc", "dorsal_frac_pdc", "dorsal_frac_ndc"]].mean()
        failed = int(((trials.controller == c) & (trials.status != "ok")).sum())
        print(
            f"| {c} | {fmt(v.mean())} | {fmt(v.std() if len(v) > 1 else math.nan)} | "
            f"{fmt(pose_means.min())} | {fmt(pose_means.max())} | {frac.lateral_frac_pdc:.1%} | {frac.lateral_frac_ndc:.1%} | "
            f"{frac.dorsal_frac_pdc:.1%} | {frac.dorsal_frac_ndc:.1%} | {mine.lateral_switches.mean():.1f}, {mine.dorsal_switches.mean():.1f} | {failed} |"
        )


def pose_ranking(trials: pd.DataFrame, ok: pd.DataFrame) -> None:
    names = controllers(trials)
    means = ok.pivot_table(index="pose", columns="controller", values="velocity_bl_per_min", aggfunc="mean")
    print("| pose | " + " | ".join(names) + " | best |")
    print("|---|" + "---:|" * len(names) + "---|")
    for pose in sorted(set(trials.pose)):
        row = {c: means.at[pose, c] if pose in means.index and c in means.columns else math.nan for c in names}
        best = max(row, key=lambda k: row[k] if not math.isnan(row[k]) else -1)
        print(f"| {pose} | " + " | ".join(fmt(row[c]) for c in names) + f" | {best} |")


def extremes(trials: pd.DataFrame, ok: pd.DataFrame) -> None:
    for c in controllers(trials):
        mine = ok[ok.controller == c].sort_values("velocity_bl_per_min", kind="stable")
        lo, hi = mine.iloc[0], mine.iloc[-1]
        print(f"- {c}: slowest {lo.trial_id} ({fmt(lo.velocity_bl_per_min)} BL/min), fastest {hi.trial_id} ({fmt(hi.velocity_bl_per_min)} BL/min)")


def main() -> None:
    for name in ("rock_pile", "peg_array"):
        folder = HERE / name
        if not (folder / "trials.csv").exists():
            continue
        trials, ok = ok_trials(folder)
        print(f"\n## {name}: per controller\n")
        per_controller(trials, ok)
        print(f"\n## {name}: pose means\n")
        pose_ranking(trials, ok)
        print(f"\n## {name}: trials worth watching\n")
        extremes(trials, ok)
    seeds = [f for f in sorted(HERE.glob("rock_pile_seed_*")) if (f / "trials.csv").exists()]
    if seeds:
        print("\n## rock pile, other seeds: NC against DS\n")
        print("| pile seed | NC mean | DS mean | DS - NC | poses where DS > NC |")
        print("|---|---:|---:|---:|---:|")
        for folder in seeds:
            _, ok = ok_trials(folder)
            m = ok.groupby("controller").velocity_bl_per_min.mean()
            pose_means = ok.pivot_table(index="pose", columns="controller", values="velocity_bl_per_min", aggfunc="mean")
            wins = int((pose_means["DS"] > pose_means["NC"]).sum())
            print(f"| {folder.name.split('_')[-1]} | {fmt(m['NC'])} | {fmt(m['DS'])} | {m['DS'] - m['NC']:+.2f} | {wins} of {len(pose_means)} |")


if __name__ == "__main__":
    main()
