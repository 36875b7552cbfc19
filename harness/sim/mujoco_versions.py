"""The MuJoCo versions the MuJoCo model (`harness.sim.mjcf`) runs on: light (no MuJoCo, no
PyBullet), for the plan's check of a config before anything is built."""

from __future__ import annotations

SUPPORTED_MUJOCO = ((3, 3, 7), (5, 0, 0))
"""The MuJoCo versions this model runs on, [first, last). The model's servo was measured on
3.3.7, which keeps a force-clamped actuator's damping in its implicit step (3.4.0 gives the
default pile's NC trial bit for bit the same). MuJoCo 3.5.0 stopped that (its changelog calls it
a bug, commit b4668294): there the servo as compiled is unstable (on 3.17.0 and 4.2.0 the same
trial's first physics step gives the head's joint 51 rad/s against 2.7, and MuJoCo resets the
simulation at 1.79 s and 1.32 s), so from 3.5 on `mujoco_engine.MujocoEngine.step` writes 3.3's
integration out (`harness.sim.clamped.clamped_damping`). MuJoCo 5 has not been tried (docs/MODEL.md,
"MuJoCo versions"; `benchmarks/mujoco_versions.py` measures them)."""
PIN = "mujoco>=4.2,<4.3"
"""The extra's MuJoCo (pyproject.toml), the version the figures are measured with."""


def unsupported_mujoco(version: str) -> str | None:
    """Why this model cannot run on MuJoCo `version` (None when it can)."""
    try:
        number = tuple(int(part) for part in version.split(".")[:3])
    except ValueError:
        return f"engine: mujoco {version}: not a version this model knows"
    first, last = SUPPORTED_MUJOCO
    if first <= number < last:
        return None
    why = "not tried with this model" if number >= last else "older than the version the model was measured with"
    return f"engine: mujoco {version} is not supported ({why}): pip install '{PIN}'"
