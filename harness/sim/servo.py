"""The servo's step response in either engine: the rule that chose the MuJoCo servo's damping
(`harness.sim.mjcf.SERVO_DAMPING`, `benchmarks/engines.py`) and the agreement tests that hold
it to Bullet's motor (`tests/integration/test_engines.py`) run this one function.

The robot starts straight, either floating without gravity 0.5 m above the ground or lying on
it after 1 s at rest, and one joint's set-point steps to `STEP_RAD` (rate 0); every physics step
reads the joint's angle and its motor torque.
"""

from __future__ import annotations

import numpy as np

from harness.config.schema import ExperimentConfig
from harness.sim import kernel
from harness.sim.mjcf import model_xml
from harness.sim.scene import build_scene
from harness.worlds.build import GROUND_VISUAL_MARGIN_M

STEP_RAD = 0.3
"""The set-point step [rad]."""
REST_STEPS = 240
"""Physics steps at rest on the ground before the step (1 s at 240 Hz)."""
FLOAT_HEIGHT_M = 0.5


def step_response(cfg: ExperimentConfig, joint: int, ground: bool = False, servo_damping: float | None = None, steps: int = 120) -> np.ndarray:
    """(q [rad], motor torque [N m]) of `joint` after the step, one row per physics step,
    (steps, 2), in `cfg.engine`'s engine in `cfg`'s world (seed 0). ground: lying on the ground
    (else floating without gravity); servo_damping: MuJoCo only, a model with that kv instead of
    the model's."""
    if servo_damping is not None and cfg.engine != "mujoco":
        raise ValueError("servo_damping: a MuJoCo model's servo gain")
    scene = build_scene(cfg, 0, None)
    e, n = scene.engine, scene.engine.n_joints
    try:
        if cfg.engine == "mujoco" and (not ground or servo_damping is not None):
            # a model of its own: the compiled one is shared by the process's engines
            kv = {} if servo_damping is None else {"servo_damping": servo_damping}
            xml, names = model_xml(cfg, scene.world.recipe, cfg.world.extent_m + GROUND_VISUAL_MARGIN_M, **kv)
            scene.engine = e = type(e).of_xml(cfg, xml, names)
            if not ground:
                e.model.opt.gravity[:] = 0.0
        e.place(0.0, 0.0, 0.0, np.zeros(n))
        if ground:
            for _ in range(REST_STEPS):
                e.send([0.0] * n, [0.0] * n)
                e.step()
        else:
            e.raise_base(FLOAT_HEIGHT_M)
            if cfg.engine == "pybullet":
                scene.client.setGravity(0.0, 0.0, 0.0)
        target = [0.0] * n
        target[joint] = STEP_RAD
        out = np.empty((steps, 2))
        for i in range(steps):
            e.send(target, [0.0] * n)
            e.step()
            reading = e.read()
            out[i] = reading[kernel.BASE + joint], reading[kernel.BASE + 2 * n + joint]
        return out
    finally:
        scene.close()
