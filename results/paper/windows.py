"""When DS's detector fires: the lateral windows of a results folder's DS trials, from their time series.

    python results/paper/windows.py results/paper/rock_pile     # needs trials/*/timeseries.npz

Per travelling lateral window of every DS trial (a window id, from the control step it first
appears in a slot to the last): its life [s], whether its absition fell below the lower DS
threshold (-2 A0 unless the config sets `absition_thresholds_rad_s`), how long after its birth
it first did, how much of its life was left then, and its lowest absition. Windows alive at the
trial's start or end are left out (their lives are cut). The committed results do not include
time series; this runs on a fresh rerun's folder (`results/paper/run_all.sh`).
"""

from __future__ import annotations

import argparse
import math
import statistics
from pathlib import Path

import numpy as np
import yaml


def lower_threshold(folder: Path) -> float:
    """The lateral plane's lower DS threshold [rad s], from the folder's resolved config."""
    cfg = yaml.safe_load((folder / "config.resolved.yaml").read_text())
    lateral = cfg["controller"]["lateral"]
    thresholds = lateral.get("absition_thresholds_rad_s")
    return float(thresholds[0]) if thresholds else -2.0 * float(lateral["nominal_amplitude_rad"])


def windows_of(path: Path, lower: float) -> list[dict]:
    """One dict per complete lateral window of one trial's time series."""
    z = np.load(path)
    t, ids, absition = z["t"], z["lateral_window_id"], z["lateral_absition"]
    out = []
    for window in np.unique(ids[ids >= 0]):
        steps, slots = np.nonzero(ids == window)
        first, last = int(steps.min()), int(steps.max())
        if first == 0 or last == len(t) - 1:
            continue  # alive at the start or the end: life cut
        values = absition[steps, slots]
        order = np.argsort(steps)
        values, times = values[order], t[steps[order]]
        life = float(t[last] - t[first])
        below = np.nonzero(values < lower)[0]
        crossed = len(below) > 0
        out.append({
            "life_s": life,
            "crossed": crossed,
            "after_birth_s": float(times[below[0]] - t[first]) if crossed else math.nan,
            "left_s": float(t[last] - times[below[0]]) if crossed else math.nan,
            "lowest": float(values.min()),
        })  # fmt: skip
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("folders", nargs="+", type=Path)
    args = parser.parse_args()
    for folder in args.folders:
        lower = lower_threshold(folder)
        windows = []
        for path in sorted((folder / "trials").glob("DS_*/timeseries.npz")):
            windows += windows_of(path, lower)
        if not windows:
            print(f"{folder}: no DS time series")
            continue
        crossed = [w for w in windows if w["crossed"]]
        print(f"{folder}: {len(windows)} complete lateral windows of DS, lower threshold {lower:.2f} rad s")
        print(f"  life: median {statistics.median(w['life_s'] for w in windows):.1f} s")
        print(f"  crossed the lower threshold: {len(crossed)} ({100 * len(crossed) / len(windows):.0f} %)")
        if crossed:
            print(f"  first crossing: median {statistics.median(w['after_birth_s'] for w in crossed):.1f} s after birth, "
                  f"{statistics.median(w['left_s'] for w in crossed):.1f} s of life left")  # fmt: skip
        print(f"  lowest absition of the median window: {statistics.median(w['lowest'] for w in windows):.2f} rad s")


if __name__ == "__main__":
    main()
