"""The engine figure: PyBullet and MuJoCo side by side on the default pile, and the MuJoCo servo's
gain (writes benchmarks/engines_results.md; RESULTS.md, figure 7).

    python benchmarks/engines.py                  # 30 s trials, 2 rounds
    python benchmarks/engines.py --duration 120 --rounds 3

1. Servo (`harness.sim.mjcf.SERVO_DAMPING`): for each kv of the grid, the MuJoCo robot floating
   without gravity takes a 0.3 rad step at joint 8 (lateral) and at joint 7 (dorsal); the RMS of
   its joint angle against Bullet's motor over 0.5 s; the rule picks the smallest mean.
2. Trials: `run_trial` of the default pile (NC, pose 0, repeat 0, no video) in each engine, in
   one process, alternating: real-time factor (simulated s / trial wall s, world build included)
   of the first trial of the process (MuJoCo compiles the pile's 3150 meshes, about 1.3 s) and of
   the next ones (MuJoCo reuses the compiled model; PyBullet rebuilds its world every trial).
   Target: MuJoCo's real-time factor at least 4x PyBullet's.
3. Loop against a raw replay, in MuJoCo: the harness trial's loop (the trial minus its scene
   build, as `benchmarks/replay.py` times it) against a loop that replays the trial's own
   set-points and rates (`data.ctrl`, then the physics steps) from the same laid and settled
   scene: the physics is the same to the bit (the final joint angles are compared). Target: at
   most 1.15x.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
from datetime import datetime, timezone
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))
import mujoco  # noqa: E402

from harness.config.load import load_experiment  # noqa: E402
from harness.sim import mjcf  # noqa: E402
from harness.sim.calibration import friction_offsets  # noqa: E402
from harness.sim.clamped import clamped_damping  # noqa: E402
from harness.sim.scene import build_scene, lay_snake, start_pose  # noqa: E402
from harness.sim.servo import step_response  # noqa: E402
from harness.sim.trial import settle_robot  # noqa: E402
from replay import Clocks, Setup, harness_trial  # noqa: E402

GRID = (0.1, 0.2, 0.5, 1.0, 2.0, 2.5, 3.0, 3.5, 4.0, 5.0, 8.0, 12.0)
OUT = ROOT / "benchmarks" / "engines_results.md"


def servo_table() -> tuple[list[str], float]:
    configs = {engine: load_experiment(ROOT / "configs" / "flat.yaml", [f"engine={engine}"]) for engine in ("pybullet", "mujoco")}
    ref = {j: step_response(configs["pybullet"], j)[:, 0] for j in (8, 7)}
    rows, best = [], (np.inf, None)
    for kv in GRID:
        rms = [float(np.sqrt(np.mean((step_response(configs["mujoco"], j, servo_damping=kv)[:, 0] - ref[j]) ** 2))) for j in (8, 7)]
        rows.append(f"| {kv:g} | {rms[0]:.4f} | {rms[1]:.4f} | {np.mean(rms):.4f} |")
        best = min(best, (float(np.mean(rms)), kv))
    return rows, best[1]


def raw_replay(setup: Setup, setpoints: np.ndarray) -> tuple[Clocks, np.ndarray]:
    """The MuJoCo physics of the harness trial without the harness: the same scene, laid and
    settled as `run_trial` does it, then row k + 1 of `setpoints` sent at control step k with
    its rate, as `harness.sim.mujoco_engine.MujocoEngine.send` sends them."""
    cfg = setup.cfg
    scene = build_scene(cfg, setup.seeds.world, setup.cache_dir)
    try:
        e = scene.engine
        n = e.n_joints
        start = start_pose(cfg, setup.seeds)
        lay_snake(cfg, e, start.jittered, np.zeros(n), start.pose_rng)
        settle_robot(cfg, scene, np.zeros(n), setup.dt)
        model, data = e.model, e.data
        shift = e._ctrl_shift
        ctrl = (setpoints[1:] + (setpoints[1:] - setpoints[:-1]) / setup.dt * shift).tolist()
        substeps = range(cfg.trial.substeps)
        step = mujoco.mj_step
        clamped = e._clamped  # from MuJoCo 3.5 on, 3.3's integration of a clamped actuator is part of the physics
        begin = Clocks.now()
        for row in ctrl:
            data.ctrl[:] = row
            for _ in substeps:
                if clamped is not None:
                    clamped_damping(*clamped)
                step(model, data)
        loop = Clocks.now() - begin
        return loop, data.qpos[7 : 7 + n].copy()
    finally:
        scene.close()


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=30.0)
    parser.add_argument("--rounds", type=int, default=2)
    parser.add_argument("--cache-dir", type=Path, default=Path(os.environ.get("HARNESS_CACHE_DIR", Path.home() / ".cache" / "harness")))
    args = parser.parse_args(argv)
    lines = [
        "## 7. Two engines: PyBullet and MuJoCo",
        "",
        f"Written by `benchmarks/engines.py` ({args.duration:g} s trials, {args.rounds} rounds, mujoco {mujoco.__version__}, "
        f"on {datetime.now(timezone.utc).date()}, load {os.getloadavg()[0]:.2f} at the start).",
        "",
        "**Servo gain** (`harness.sim.mjcf.SERVO_DAMPING`): RMS of the joint angle against Bullet's motor [rad], "
        "floating robot without gravity, 0.3 rad step, 0.5 s.",
        "",
        "| kv [N m s/rad] | joint 8 (lateral) | joint 7 (dorsal) | mean |",
        "| ---: | ---: | ---: | ---: |",
    ]
    rows, best = servo_table()
    lines += rows
    lines += ["", f"The rule's pick: kv = {best:g}; the model's: {mjcf.SERVO_DAMPING:g} ({'the same' if best == mjcf.SERVO_DAMPING else 'DIFFERENT'}).", ""]
    print("\n".join(lines), flush=True)

    setups = {}
    for engine in ("pybullet", "mujoco"):
        cfg = load_experiment(ROOT / "configs" / "rock_pile.yaml", [f"engine={engine}", "video.enabled=false"])
        offsets = friction_offsets(cfg, args.cache_dir)
        setups[engine] = Setup(cfg, "NC", 0, 0, (float(offsets["lateral"]), float(offsets["dorsal"])), args.cache_dir)
    rtf: dict[str, list[float]] = {"pybullet": [], "mujoco": []}
    first: dict[str, float] = {}
    loops, raws, identical = [], [], True
    for r in range(args.rounds + 1):
        for engine in (("pybullet", "mujoco") if r % 2 == 0 else ("mujoco", "pybullet")):
            setup = setups[engine]
            start = time.perf_counter()
            loop, result = harness_trial(setup, args.duration)
            wall = time.perf_counter() - start
            if engine in first:
                rtf[engine].append(args.duration / wall)
            else:
                first[engine] = args.duration / wall
            if engine == "mujoco" and r > 0:
                setpoints = result.timeseries.setpoint
                raw, q_final = raw_replay(setup, setpoints)
                loop_only = loop - harness_trial(setup, 0.0)[0]
                loops.append(loop_only.wall)
                raws.append(raw.wall)
                identical &= bool(np.array_equal(q_final, result.timeseries.q[-1]))
            print(f"round {r}: {engine} real-time factor {args.duration / wall:.2f}", flush=True)
    pb, mj = statistics.median(rtf["pybullet"]), statistics.median(rtf["mujoco"])
    ratio = statistics.median([a / b for a, b in zip(loops, raws)])
    steps = int(args.duration * setups["mujoco"].cfg.trial.control_rate_hz)
    lines += [
        f"**Trials** of the default pile (NC, pose 0, repeat 0, {args.duration:g} s, no video), real-time factor, world build included:",
        "",
        "| | PyBullet | MuJoCo | MuJoCo / PyBullet | target |",
        "| --- | ---: | ---: | ---: | --- |",
        f"| first trial of a process | {first['pybullet']:.2f} | {first['mujoco']:.2f} | {first['mujoco'] / first['pybullet']:.2f} | info |",
        f"| later trials (median of {args.rounds}) | {pb:.2f} | {mj:.2f} | {mj / pb:.2f} | >= 4: {'met' if mj / pb >= 4 else 'MISSED'} |",
        "",
        f"**MuJoCo loop against a raw replay** of its own set-points (median of {len(loops)}): harness loop "
        f"{statistics.median(loops) / steps * 1e6:.0f} us, raw {statistics.median(raws) / steps * 1e6:.0f} us per control step, "
        f"ratio {ratio:.3f} (target <= 1.15: {'met' if ratio <= 1.15 else 'MISSED'}); the replay's final joint angles "
        f"{'are' if identical else 'are NOT'} the trial's, bit for bit.",
        "",
    ]
    OUT.write_text("\n".join(lines), encoding="utf-8")
    print("\n".join(lines[-12:]))
    return 0


if __name__ == "__main__":
    sys.exit(main())
