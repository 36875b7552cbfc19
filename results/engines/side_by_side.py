"""The paper's two experiments in both engines, side by side, and PREDICTION.md's predictions
judged by the rules written there (writes side_by_side.md here).

    python results/engines/side_by_side.py

Reads each folder's summary.csv (the paired differences against NC with their 95 % intervals,
the obstacle thrust shares) and trials.csv (DS against NC pair by pair).
"""

from __future__ import annotations

import csv
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
RUNS = {
    "rock_pile": (ROOT / "results" / "paper" / "rock_pile", HERE / "rock_pile"),
    "peg_array": (ROOT / "results" / "paper" / "peg_array", HERE / "peg_array"),
}
CONTROLLERS = ("NC", "NDC", "PDC", "DS")


def summary(folder: Path) -> dict[str, dict]:
    with open(folder / "summary.csv", newline="", encoding="utf-8") as handle:
        return {row["controller"]: {k: (float(v) if k not in ("controller", "reference") and v != "" else v) for k, v in row.items()} for row in csv.DictReader(handle)}


def velocities(folder: Path) -> dict[tuple[str, int, int], float]:
    with open(folder / "trials.csv", newline="", encoding="utf-8") as handle:
        return {(r["controller"], int(r["pose"]), int(r["repeat"])): float(r["velocity_bl_per_min"]) for r in csv.DictReader(handle) if r["status"] == "ok"}


def interval(row: dict) -> str:
    return f"{row['diff_mean']:+.2f} [{row['diff_ci_low']:+.2f}, {row['diff_ci_high']:+.2f}]"


def main() -> int:
    lines = ["# The paper's experiments in PyBullet and MuJoCo", "", "Written by `side_by_side.py` from the folders' tables; velocities in body lengths a minute.", ""]
    verdicts = []
    tables = {}
    for name, (bullet_dir, mujoco_dir) in RUNS.items():
        if not (mujoco_dir / "summary.csv").is_file():
            print(f"{mujoco_dir}: no summary.csv yet (run.sh)", file=sys.stderr)
            return 1
        b, m = summary(bullet_dir), summary(mujoco_dir)
        tables[name] = (b, m)
        lines += [f"## {name}", "", "| controller | PyBullet mean | MuJoCo mean | PyBullet - NC [95 % CI] | MuJoCo - NC [95 % CI] | wins (PyBullet, MuJoCo) | obstacle thrust share (PyBullet, MuJoCo) |", "|---|---:|---:|---:|---:|---:|---:|"]
        for c in CONTROLLERS:
            lines.append(
                f"| {c} | {b[c]['mean']:.2f} | {m[c]['mean']:.2f} | {interval(b[c])} | {interval(m[c])} | {int(b[c]['wins'])}/{int(b[c]['paired_n'])}, "
                f"{int(m[c]['wins'])}/{int(m[c]['paired_n'])} | {b[c]['thrust_obstacle_frac_mean']:.2f}, {m[c]['thrust_obstacle_frac_mean']:.2f} |"
            )
        lines.append("")
    b, m = tables["rock_pile"]
    order = sorted(CONTROLLERS, key=lambda c: -m[c]["mean"])
    verdicts += [
        ("1. pile: PDC - NC > 0, interval above 0", m["PDC"]["diff_ci_low"] > 0),
        ("2. pile: DS - NC interval includes 0", m["DS"]["diff_ci_low"] <= 0 <= m["DS"]["diff_ci_high"]),
        ("3. pile: NDC - NC mean below 0", m["NDC"]["diff_mean"] < 0),
        (f"4. pile: PDC fastest (order {', '.join(order)})", order[0] == "PDC"),
        ("5. pile: every obstacle thrust share above 0.5", all(m[c]["thrust_obstacle_frac_mean"] > 0.5 for c in CONTROLLERS)),
    ]
    b, m = tables["peg_array"]
    v = velocities(RUNS["peg_array"][1])
    same = sum(1 for (c, p, r), x in v.items() if c == "DS" and ("NC", p, r) in v and x == v[("NC", p, r)])
    verdicts += [
        ("6. pegs: every |difference against NC| <= 0.05", all(abs(m[c]["diff_mean"]) <= 0.05 for c in CONTROLLERS)),
        (f"7. pegs: DS equals NC in >= 18 of 20 pairs ({same})", same >= 18),
        (f"8. pegs: NC slower than PyBullet's ({m['NC']['mean']:.2f} against {b['NC']['mean']:.2f})", m["NC"]["mean"] < b["NC"]["mean"]),
    ]
    lines += ["## The predictions (PREDICTION.md)", "", "| prediction | held |", "|---|---|"]
    lines += [f"| {text} | {'yes' if ok else 'no'} |" for text, ok in verdicts]
    (HERE / "side_by_side.md").write_text("\n".join(lines) + "\n", encoding="utf-8")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
