"""PREDICTION.md's predictions judged by the rules written there (writes judged.md here).

    python results/engines/mujoco42/judge.py

A: `../side_by_side.py`'s eight rules on the 4.2.0 runs (against PyBullet's `results/paper`).
B: each controller on 4.2.0 against the same controller on 3.3.7 (`../rock_pile`,
`../peg_array`), paired by seed, as `harness compare` computes it.
"""

from __future__ import annotations

import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[2]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(HERE.parent))

import side_by_side  # noqa: E402

from harness.experiment.compare import across_runs, read_runs  # noqa: E402

EXPERIMENTS = ("rock_pile", "peg_array")


def main() -> int:
    for name in EXPERIMENTS:
        if not (HERE / name / "summary.csv").is_file():
            print(f"{HERE / name}: no summary.csv yet (run.sh)", file=sys.stderr)
            return 1
    side_by_side.RUNS = {name: (ROOT / "results" / "paper" / name, HERE / name) for name in EXPERIMENTS}
    side_by_side.HERE = HERE  # writes side_by_side.md here: the 4.2.0 runs beside PyBullet's
    side_by_side.main()
    lines = ["# MuJoCo 4.2.0 against 3.3.7, the same model", "", "Paired by seed; velocity in body lengths a minute, 95 % intervals (`harness compare`).", ""]
    lines += ["| experiment | controller | 3.3.7 mean | 4.2.0 mean | 4.2.0 - 3.3.7 [95 % CI] | pairs |", "|---|---|---:|---:|---:|---:|"]
    rows = []
    for name in EXPERIMENTS:
        old, new = read_runs([HERE.parent / name, HERE / name])
        for controller in side_by_side.CONTROLLERS:
            a = across_runs(old, new, controller)
            rows.append(a)
            lines.append(
                f"| {name} | {controller} | {a.baseline_mean:.2f} | {a.run_mean:.2f} | {a.diff_mean:+.2f} [{a.diff_ci_low:+.2f}, {a.diff_ci_high:+.2f}] | "
                f"{a.n if a.paired else 'unpaired'} |"
            )
    excluded = [a for a in rows if not a.diff_ci_low <= 0 <= a.diff_ci_high]
    b1 = not excluded and all(a.paired for a in rows)
    b2 = len(excluded) <= 1 and all(abs(a.diff_mean) <= 0.05 for a in rows) and all(a.paired for a in rows)
    lines += ["", "| prediction | held |", "|---|---|"]
    lines += [f"| B1. every interval includes 0 ({len(rows) - len(excluded)} of {len(rows)}) | {'yes' if b1 else 'no'} |"]
    lines += [f"| B2. at most one excludes 0, every \\|mean\\| <= 0.05 | {'yes' if b2 else 'no'} |"]
    (HERE / "judged.md").write_text("\n".join(lines) + "\n", encoding="utf-8")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
