"""How the peg array's density was chosen, with NC alone, before any other controller ran in it.

    python results/paper/choose_pegs.py        # runs the probes (about 4 min), writes peg_density.md

Rule (the issue's "the robot can traverse, but NC jams from some starting poses"): the lowest
density of 8, 12, 16 pegs per m^2 at which NC, from at least one of the experiment's five poses,
ends its 120 s trial jammed (`paths.py`: the geometric centre moves less than 0.1 body lengths
over the last 30 s). Every other parameter is the committed configs/peg_array.yaml; the probes
are its first repeat of NC (the same world, poses and trial seeds as the experiment), without
video, run into a temporary folder.
"""

from __future__ import annotations

import subprocess
import sys
import tempfile
from pathlib import Path

from paths import trial_rows

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
DENSITIES = (8.0, 12.0, 16.0)


def probe(density: float, scratch: Path) -> Path:
    out = scratch / f"density_{density:g}"
    cmd = [
        sys.executable, "-m", "harness", "run", str(ROOT / "configs" / "peg_array.yaml"), "--out", str(out),
        "--no-video", "--no-trial-plots", "--set", "controllers=[NC]", "--set", "trial.repeats=1",
        "--set", f"world.density_per_m2={density}",
    ]  # fmt: skip
    subprocess.run(cmd, check=True, cwd=ROOT)
    return out


def left(row: dict) -> str:
    return "no" if row["left_at_s"] is None else f"at {row['left_at_s']:.0f} s"


def main() -> int:
    lines = [
        "# Peg density, chosen with NC alone",
        "",
        "Written by `python results/paper/choose_pegs.py`; the rule is in that file's docstring.",
        "NC, first repeat of each of the five poses of `configs/peg_array.yaml`, 120 s.",
        "",
        "| pegs per m^2 | pose | velocity [BL/min] | last 30 s [BL/min] | jammed at the end | left the array |",
        "|---:|---:|---:|---:|---|---|",
    ]
    chosen = None
    with tempfile.TemporaryDirectory() as scratch:
        for density in DENSITIES:
            rows = trial_rows(probe(density, Path(scratch)))
            for r in sorted(rows, key=lambda r: r["pose"]):
                lines.append(
                    f"| {density:g} | {r['pose']} | {r['velocity']:.2f} | {r['tail_velocity']:.2f} | "
                    f"{'yes' if r['jammed'] else 'no'} | {left(r)} |"
                )
            if chosen is None and any(r["jammed"] for r in rows):
                chosen = density
    lines += ["", f"Chosen: {chosen:g} pegs per m^2." if chosen else "No density met the rule.", ""]
    (HERE / "peg_density.md").write_text("\n".join(lines))
    print("\n".join(lines))
    return 0 if chosen else 1


if __name__ == "__main__":
    raise SystemExit(main())
