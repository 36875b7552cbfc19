"""Numbers quoted in results/paper/README.md, computed from the committed trials.csv files.

    python results/paper/analyze.py            # prints every table of the README's evidence
"""

from __future__ import annotations

import csv
import math
import statistics
from pathlib import Path

HERE = Path(__file__).resolve().parent
ORDER = ["NC", "NDC", "PDC", "DS"]


def load(folder: Path) -> list[dict]:
    with open(folder / "trials.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    for r in rows:
        for key, value in r.items():
            try:
                r[key] = float(value) if key not in ("trial_id", "controller", "status", "reason", "world", "video_file", "video_status", "config_hash") else value
            except ValueError:
                pass
    return rows


def fmt(x: float) -> str:
    return "n/a" if x is None or (isinstance(x, float) and math.isnan(x)) else f"{x:.2f}"


def controllers(rows):
    present = {r["controller"] for r in rows}
    return [c for c in ORDER if c in present]


def per_controller(rows: list[dict]) -> None:
    print("| controller | mean | std | worst pose | best pose | lat PDC | lat NDC | dor PDC | dor NDC | switches/trial (lat, dor) | failed |")
    print("|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    for c in controllers(rows):
        mine = [r for r in rows if r["controller"] == c and r["status"] == "ok"]
        v = [r["velocity_bl_per_min"] for r in mine]
        poses = sorted({int(r["pose"]) for r in mine})
        pose_means = [statistics.mean(r["velocity_bl_per_min"] for r in mine if int(r["pose"]) == p) for p in poses]
        frac = {k: statistics.mean(r[k] for r in mine) for k in ("lateral_frac_pdc", "lateral_frac_ndc", "dorsal_frac_pdc", "dorsal_frac_ndc")}
        sw = (statistics.mean(r["lateral_switches"] for r in mine), statistics.mean(r["dorsal_switches"] for r in mine))
        failed = sum(1 for r in rows if r["controller"] == c and r["status"] != "ok")
        print(
            f"| {c} | {fmt(statistics.mean(v))} | {fmt(statistics.stdev(v) if len(v) > 1 else math.nan)} | "
            f"{fmt(min(pose_means))} | {fmt(max(pose_means))} | {frac['lateral_frac_pdc']:.1%} | {frac['lateral_frac_ndc']:.1%} | "
            f"{frac['dorsal_frac_pdc']:.1%} | {frac['dorsal_frac_ndc']:.1%} | {sw[0]:.1f}, {sw[1]:.1f} | {failed} |"
        )


def pose_ranking(rows: list[dict]) -> None:
    poses = sorted({int(r["pose"]) for r in rows})
    print("| pose | " + " | ".join(controllers(rows)) + " | best |")
    print("|---|" + "---:|" * len(controllers(rows)) + "---|")
    for p in poses:
        means = {}
        for c in controllers(rows):
            v = [r["velocity_bl_per_min"] for r in rows if r["controller"] == c and int(r["pose"]) == p and r["status"] == "ok"]
            means[c] = statistics.mean(v) if v else math.nan
        best = max(means, key=lambda k: means[k] if not math.isnan(means[k]) else -1)
        print(f"| {p} | " + " | ".join(fmt(means[c]) for c in controllers(rows)) + f" | {best} |")


def extremes(rows: list[dict]) -> None:
    for c in controllers(rows):
        mine = sorted((r for r in rows if r["controller"] == c and r["status"] == "ok"), key=lambda r: r["velocity_bl_per_min"])
        lo, hi = mine[0], mine[-1]
        print(f"- {c}: slowest {lo['trial_id']} ({fmt(lo['velocity_bl_per_min'])} BL/min), fastest {hi['trial_id']} ({fmt(hi['velocity_bl_per_min'])} BL/min)")


def main() -> None:
    for name in ("rock_pile", "peg_array"):
        folder = HERE / name
        if not (folder / "trials.csv").exists():
            continue
        rows = load(folder)
        print(f"\n## {name}: per controller\n")
        per_controller(rows)
        print(f"\n## {name}: pose means\n")
        pose_ranking(rows)
        print(f"\n## {name}: trials worth watching\n")
        extremes(rows)
    seeds = sorted(HERE.glob("rock_pile_seed_*"))
    if seeds:
        print("\n## rock pile, other seeds: NC against DS\n")
        print("| pile seed | NC mean | DS mean | DS - NC | poses where DS > NC |")
        print("|---|---:|---:|---:|---:|")
        for folder in seeds:
            if not (folder / "trials.csv").exists():
                continue
            rows = load(folder)
            m = {c: statistics.mean(r["velocity_bl_per_min"] for r in rows if r["controller"] == c and r["status"] == "ok") for c in ("NC", "DS")}
            poses = sorted({int(r["pose"]) for r in rows})
            wins = 0
            for p in poses:
                pm = {c: statistics.mean(r["velocity_bl_per_min"] for r in rows if r["controller"] == c and int(r["pose"]) == p and r["status"] == "ok") for c in ("NC", "DS")}
                wins += pm["DS"] > pm["NC"]
            print(f"| {folder.name.split('_')[-1]} | {fmt(m['NC'])} | {fmt(m['DS'])} | {m['DS'] - m['NC']:+.2f} | {wins} of {len(poses)} |")


if __name__ == "__main__":
    main()
