"""Bit-identity check of a refactor: short trials of every world and controller, their time series
written at one commit and compared at another (nothing is committed).

    python benchmarks/bit_identity.py record OUT         # run the trials with the code on PYTHONPATH
    python benchmarks/bit_identity.py compare A B        # exit 0 when every array is equal bit for bit

To check a change against its parent commit:

    git worktree add /tmp/parent HEAD~1
    PYTHONPATH=/tmp/parent python benchmarks/bit_identity.py record /tmp/bits-parent
    python benchmarks/bit_identity.py record /tmp/bits-new
    python benchmarks/bit_identity.py compare /tmp/bits-parent /tmp/bits-new

Each trial is pose 0, repeat 0 (its jitter and sensor noise on) of the world's shipped experiment,
cut to DURATION_S simulated seconds, run in this process through `harness.api.run_trial` (the
same seeds, world, calibration and control loop as a batch's trial); the pile is the shipped
one (built once, about a minute, then cached). Compared: every array of the time series and
every metric except the wall-clock ones.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
CONFIGS = {"flat": "configs/flat.yaml", "peg_array": "configs/peg_array.yaml", "rock_pile": "configs/rock_pile.yaml"}
CONTROLLERS = ("NC", "NDC", "PDC", "DS")
PLANES = ("lateral", "dorsal")
VARIANTS = {
    "DS_region": tuple(f"controller.{p}.absition_scope=region" for p in PLANES),
    "DS_options": tuple(f"controller.{p}.{k}" for p in PLANES for k in ("directional_sense=curvature", "mode_nominal=threshold")),
}
"""DS is also run with the other readings of the paper's open choices (the region scope; the
curvature sense with the threshold nominal), which take the law's other branches."""
DURATION_S = 10.0
WALL_CLOCK = {"wall_s", "real_time_factor"}


def record(out: Path) -> int:
    from harness.api import run_trial  # the code on PYTHONPATH

    out.mkdir(parents=True, exist_ok=True)
    for world, config in CONFIGS.items():
        for controller, extra in [(c, ()) for c in CONTROLLERS] + list(VARIANTS.items()):
            law = "DS" if controller in VARIANTS else controller
            overrides = [f"trial.duration_s={DURATION_S}", "video.enabled=false", "controllers=[NC, NDC, PDC, DS]", *extra]
            result = run_trial(ROOT / config, law, pose=0, repeat=0, set=overrides)
            np.savez(out / f"{world}_{controller}.npz", **result.series.to_arrays())
            metrics = {k: v for k, v in result.metrics.items() if k not in WALL_CLOCK}
            (out / f"{world}_{controller}.json").write_text(json.dumps({"status": result.status, "metrics": metrics}, sort_keys=True, default=str))
            print(f"{world} {controller}: {result.status}, {metrics.get('velocity_bl_per_min')}", flush=True)
    return 0


def compare(a: Path, b: Path) -> int:
    names = sorted(p.stem for p in a.glob("*.npz"))
    if not names or names != sorted(p.stem for p in b.glob("*.npz")):
        print(f"the two folders hold different trials: {names} / {sorted(p.stem for p in b.glob('*.npz'))}")
        return 1
    differ = 0
    for name in names:
        with np.load(a / f"{name}.npz") as x, np.load(b / f"{name}.npz") as y:
            bad = [k for k in x.files if k not in y.files or x[k].shape != y[k].shape or x[k].tobytes() != y[k].tobytes()]
            bad += [k for k in y.files if k not in x.files]
        meta_equal = (a / f"{name}.json").read_text() == (b / f"{name}.json").read_text()
        if bad or not meta_equal:
            differ += 1
            print(f"{name}: DIFFERS in {bad or ''}{'' if meta_equal else ' metrics'}")
        else:
            print(f"{name}: identical ({len(x.files)} arrays)")
    print(f"{len(names) - differ} of {len(names)} trials identical bit for bit")
    return 1 if differ else 0


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    rec = sub.add_parser("record")
    rec.add_argument("out", type=Path)
    cmp_ = sub.add_parser("compare")
    cmp_.add_argument("a", type=Path)
    cmp_.add_argument("b", type=Path)
    args = parser.parse_args()
    return record(args.out) if args.command == "record" else compare(args.a, args.b)


if __name__ == "__main__":
    sys.exit(main())
