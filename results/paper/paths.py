"""Where the robot went: jams and the obstacle region, from a results folder's time series.

    python results/paper/paths.py results/paper/peg_array     # needs trials/*/timeseries.npz

The committed results do not include time series; this runs on a fresh rerun's folder
(`results/paper/run_all.sh`). Per controller it gives the trials that end jammed (the geometric
centre moves less than JAM_BL body lengths over the last TAIL_S of the trial), the mean velocity
over that tail, and how many trials took the centre outside the world's obstacle region (the
peg array's or the rock pile's `region_m`, centred on the origin), where the robot crawls on
bare ground and the score no longer measures the obstacles.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
import yaml

TAIL_S = 30.0
"""Length of the end of a trial examined for a jam [s]."""
JAM_BL = 0.1
"""Jammed: the centre moves less than this over the last TAIL_S [body lengths]."""
ORDER = ("NC", "NDC", "PDC", "DS")


def obstacle_half_extent(folder: Path) -> tuple[float, float] | None:
    """Half of the world's region_m [m], or None for flat ground."""
    world = yaml.safe_load((folder / "config.resolved.yaml").read_text())["world"]
    region = world.get("region_m")
    return None if region is None else (region[0] / 2.0, region[1] / 2.0)


def trial_rows(folder: Path) -> list[dict]:
    """Per finished trial: controller, pose, repeat, velocity over the trial and over its last
    TAIL_S [body lengths / min], jammed, and the time the centre first left the obstacle region
    [s] (None if it never did)."""
    half = obstacle_half_extent(folder)
    rows = []
    for trial in sorted((folder / "trials").iterdir()):
        if not (trial / "trial.json").exists() or not (trial / "timeseries.npz").exists():
            continue  # running, or recorded without its time series
        record = json.loads((trial / "trial.json").read_text())
        if record["status"] != "ok":
            continue
        metrics = record["metrics"]
        bl = metrics["displacement_m"] / metrics["displacement_bl"]  # body length [m]
        ts = np.load(trial / "timeseries.npz")
        t, centre = ts["t"], ts["centroid"][:, :2]
        tail = int(np.searchsorted(t, t[-1] - TAIL_S))
        tail_bl = float(np.linalg.norm(centre[-1] - centre[tail])) / bl
        outside = np.zeros(len(t), dtype=bool) if half is None else np.any(np.abs(centre) > half, axis=1)
        rows.append(
            {
                "trial_id": trial.name,
                "controller": record["controller"],
                "pose": int(record["pose"]),
                "repeat": int(record["repeat"]),
                "velocity": float(metrics["velocity_bl_per_min"]),
                "tail_velocity": tail_bl / (TAIL_S / 60.0),
                "jammed": tail_bl < JAM_BL,
                "left_at_s": float(t[np.argmax(outside)]) if outside.any() else None,
                "outside_frac": float(outside.mean()),
            }
        )
    return rows


def path_table(folder: Path) -> str:
    rows = trial_rows(folder)
    lines = [
        "| controller | trials | jammed at the end | jammed trials | velocity, last 30 s | left the obstacle region | time outside |",
        "|---|---:|---:|---|---:|---:|---:|",
    ]
    for c in ORDER:
        mine = [r for r in rows if r["controller"] == c]
        if not mine:
            continue
        jammed = [f"p{r['pose']} r{r['repeat']}" for r in mine if r["jammed"]]
        left = [r for r in mine if r["left_at_s"] is not None]
        lines.append(
            f"| {c} | {len(mine)} | {len(jammed)} | {', '.join(jammed) or '-'} | "
            f"{np.mean([r['tail_velocity'] for r in mine]):.2f} | {len(left)} | "
            f"{np.mean([r['outside_frac'] for r in mine]):.0%} |"
        )
    return "\n".join(lines)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("folder", type=Path, nargs="+", help="results folder(s) with trials/*/timeseries.npz")
    args = parser.parse_args()
    for folder in args.folder:
        if not (folder / "trials").is_dir() or not (folder / "config.resolved.yaml").exists():
            parser.exit(2, f"paths.py: {folder}: not a results folder with trials/ and config.resolved.yaml\n")
        print(f"{folder}:\n{path_table(folder)}\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
