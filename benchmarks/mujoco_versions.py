"""The MuJoCo model on other MuJoCo versions: does the default pile's trial still run, and how
fast would the engine step it (docs/MODEL.md, "MuJoCo versions"; RESULTS.md, figure 7).

    python benchmarks/mujoco_versions.py --python /tmp/mj4/bin/python --python /tmp/mj3.17/bin/python

Each `--python` is an interpreter with some MuJoCo and numpy installed (nothing of the harness):
`python3 -m venv /tmp/mj4 && /tmp/mj4/bin/pip install mujoco==4.2.0`. This interpreter (the
harness's, on a supported MuJoCo) runs the default pile's trial (NC, pose 0, repeat 0, 30 s, no
video), then lays and settles the same robot in a fresh scene, and writes the trial's MJCF (its
sha256 checked against the trial's), the settled state and the trial's set-points as the
engine's controls. Every interpreter, this one first, then replays the controls from the settled
state three times and reports:

- the largest joint speed after the first physics step, and whether the final joint angles
  equal the trial's to the bit;
- when MuJoCo first found the simulation unstable (NaN, infinite or huge accelerations), if it did;
- the physics step's cost (min and median of 3), the largest joint speed and the mean number of
  contacts, for three models: `clamped`, the model; `unclamped`, its actuators not force-limited
  (`forcelimited="false"`: not a model, only a way to time an engine on which the model is
  unstable, on the same pile and controls); `back_emf`, the model with the motor's back-EMF
  added as joint damping, torque limit over speed limit (7 / 2.2 = 3.2 N m s/rad), which
  MuJoCo integrates implicitly at any force: a candidate for a model that runs on MuJoCo 3.5
  and later (docs/MODEL.md, "MuJoCo versions"), replayed open loop on the model's controls;
  `emulated` (MuJoCo 3.5 and later only), the model with 3.3's integration of a clamped actuator
  written out: before each physics step, every actuator whose force the step will clamp (its
  force follows from the state) gets kv added to its joint's damping and kv qd as an applied
  force, so the implicit step has 3.3's derivative and the same force.
- how far each variant's final joint angles and base position are from the trial's.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import subprocess
import sys
import tempfile
from datetime import datetime, timezone
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

from harness.config.load import load_experiment  # noqa: E402
from harness.sim import mjcf  # noqa: E402
from harness.sim.calibration import friction_offsets  # noqa: E402
from harness.sim.scene import GROUND_VISUAL_MARGIN_M, build_scene, lay_snake, start_pose  # noqa: E402
from harness.sim.trial import settle_robot  # noqa: E402
from replay import Setup, harness_trial  # noqa: E402

REPLAY = r'''
import json, sys, time
import numpy as np, mujoco
folder = sys.argv[1]
s = np.load(folder + "/state.npz")
xml = open(folder + "/model.xml").read()
out = {"version": mujoco.__version__}
old_integration = tuple(int(v) for v in mujoco.__version__.split(".")[:2]) < (3, 5)
for variant, text, extra in (
    ("clamped", xml, 0.0),
    ("unclamped", xml.replace('forcelimited="true"', 'forcelimited="false"'), 0.0),
    ("back_emf", xml, float(s["back_emf"])),
    ("emulated", xml, 0.0),
):
    if variant == "emulated" and old_integration:
        continue  # 3.3 and 3.4 integrate that way already
    m = mujoco.MjModel.from_xml_string(text)
    m.dof_damping[6:] += extra
    kp, kv, limit = m.actuator_gainprm[:, 0].copy(), -m.actuator_biasprm[:, 2].copy(), m.actuator_forcerange[:, 1].copy()
    dofs = m.jnt_dofadr[m.actuator_trnid[:, 0]]
    qadr = m.jnt_qposadr[m.actuator_trnid[:, 0]]
    damping = m.dof_damping[dofs].copy()
    times = []
    for rep in range(3):
        d = mujoco.MjData(m)
        d.qpos[:] = s["qpos"]; d.qvel[:] = s["qvel"]
        mujoco.mj_forward(m, d)
        contacts, first, unstable, top = 0, None, None, 0.0
        begin = time.perf_counter()
        for row in s["ctrl"]:
            d.ctrl[:] = row
            for _ in range(int(s["substeps"])):
                before = d.time
                if variant == "emulated":  # 3.3's implicit step: a clamped actuator keeps its damping's derivative
                    qd = d.qvel[dofs]
                    clamped = np.abs(kp * (d.ctrl - d.qpos[qadr]) - kv * qd) > limit
                    m.dof_damping[dofs] = damping + np.where(clamped, kv, 0.0)
                    d.qfrc_applied[dofs] = np.where(clamped, kv * qd, 0.0)  # the same force: only the derivative added
                mujoco.mj_step(m, d)
                contacts += d.ncon
                top = max(top, float(np.abs(d.qvel[6:]).max()))
                if first is None:
                    first = float(np.abs(d.qvel[6:]).max())
                if unstable is None and d.warning[mujoco.mjtWarning.mjWARN_BADQACC].number:
                    unstable = float(before + m.opt.timestep)  # MuJoCo has reset the time to 0
        times.append((time.perf_counter() - begin) / (len(s["ctrl"]) * int(s["substeps"])))
    n = s["q_final"].shape[0]
    out[variant] = {
        "first_step_joint_speed": first,
        "identical": bool(np.array_equal(d.qpos[7:7 + n], s["q_final"])),
        "final_q_deviation": float(np.abs(d.qpos[7:7 + n] - s["q_final"]).max()),
        "base_xy": d.qpos[:2].tolist(),
        "unstable_at_s": unstable,
        "step_us_min": min(times) * 1e6,
        "step_us_median": sorted(times)[1] * 1e6,
        "contacts": contacts / (len(s["ctrl"]) * int(s["substeps"])),
        "top_joint_speed": float(top),
    }
print(json.dumps(out))
'''


def dump(folder: Path, cache_dir: Path, duration_s: float) -> None:
    """The trial's model, settled state, controls and final joint angles, into `folder`."""
    cfg = load_experiment(ROOT / "configs" / "rock_pile.yaml", ["engine=mujoco", "video.enabled=false"])
    offsets = friction_offsets(cfg, cache_dir)
    setup = Setup(cfg, "NC", 0, 0, (float(offsets["lateral"]), float(offsets["dorsal"])), cache_dir)
    _, result = harness_trial(setup, duration_s)
    scene = build_scene(cfg, setup.seeds.world, cache_dir)
    try:
        e = scene.engine
        n = e.n_joints
        xml, _ = mjcf.model_xml(cfg, scene.world.recipe, cfg.world.extent_m + GROUND_VISUAL_MARGIN_M)
        if hashlib.sha256(xml.encode()).hexdigest() != e.xml_sha256:
            raise SystemExit("mujoco_versions: the regenerated MJCF is not the trial's")
        start = start_pose(cfg, setup.seeds)
        lay_snake(cfg, e, start.jittered, np.zeros(n), start.pose_rng)
        settle_robot(cfg, scene, np.zeros(n), setup.dt)
        setpoints = result.timeseries.setpoint
        ctrl = setpoints[1:] + (setpoints[1:] - setpoints[:-1]) / setup.dt * e._ctrl_shift
        (folder / "model.xml").write_text(xml)
        back_emf = cfg.snake.torque_limit_nm / cfg.snake.speed_limit_rad_s
        np.savez(folder / "state.npz", qpos=e.data.qpos, qvel=e.data.qvel, ctrl=ctrl, substeps=cfg.trial.substeps, q_final=result.timeseries.q[-1], back_emf=back_emf)
    finally:
        scene.close()


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--python", action="append", default=[], help="an interpreter with another MuJoCo (repeatable)")
    parser.add_argument("--duration", type=float, default=30.0)
    parser.add_argument("--cache-dir", type=Path, default=Path(os.environ.get("HARNESS_CACHE_DIR", Path.home() / ".cache" / "harness")))
    args = parser.parse_args(argv)
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        dump(Path(tmp), args.cache_dir, args.duration)
        for python in [sys.executable, *args.python]:
            done = subprocess.run([python, "-c", REPLAY, tmp], capture_output=True, text=True)
            if done.returncode != 0:
                raise SystemExit(f"mujoco_versions: {python} failed: {done.stderr.strip().splitlines()[-1:]}")
            rows.append(json.loads(done.stdout.strip().splitlines()[-1]))
    print(f"# The MuJoCo model on other MuJoCo versions\n\nWritten by `benchmarks/mujoco_versions.py` on {datetime.now(timezone.utc).date()}.")
    print(f"Default pile, NC, pose 0, {args.duration:g} s replayed from the settled state; load {os.getloadavg()[0]:.2f} at the end.\n")
    reference = np.array(rows[0]["clamped"]["base_xy"])  # this interpreter's replay of the model: the trial itself
    print("| mujoco | model | first step, largest joint speed [rad/s] | largest joint speed [rad/s] | the trial to the bit | final q from the trial's [rad] | final base from the trial's [m] | unstable at [s] | step [us] (min / median) | contacts a step |")
    print("| --- | --- | ---: | ---: | --- | ---: | ---: | ---: | ---: | ---: |")
    for r in rows:
        for variant in ("clamped", "unclamped", "back_emf", "emulated"):
            if variant not in r:
                continue
            v = r[variant]
            unstable = "-" if v["unstable_at_s"] is None else f"{v['unstable_at_s']:.2f}"
            cost = "-" if v["unstable_at_s"] is not None else f"{v['step_us_min']:.0f} / {v['step_us_median']:.0f}"
            top = "-" if v["unstable_at_s"] is not None else f"{v['top_joint_speed']:.2f}"
            same = ("yes" if v["identical"] else "no") if variant == "clamped" else ""
            dq = "-" if v["unstable_at_s"] is not None else f"{v['final_q_deviation']:.3g}"
            dx = "-" if v["unstable_at_s"] is not None else f"{float(np.hypot(*(np.array(v['base_xy']) - reference))):.3f}"
            print(f"| {r['version']} | {variant} | {v['first_step_joint_speed']:.1f} | {top} | {same} | {dq} | {dx} | {unstable} | {cost} | {v['contacts']:.2f} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
