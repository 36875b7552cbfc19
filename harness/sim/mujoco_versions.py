"""The MuJoCo versions the MuJoCo model (`harness.sim.mjcf`) runs on: light (no MuJoCo, no
PyBullet), for the plan's check of a config before anything is built."""

from __future__ import annotations

SUPPORTED_MUJOCO = ((3, 3, 7), (3, 5, 0))
"""The MuJoCo versions this model runs on, [first, last): 3.3.7 (every figure's) and 3.4.0 (the
default pile's NC trial bit for bit the same). MuJoCo 3.5.0 stopped the implicit damping of a
force-clamped actuator (its changelog calls the old behaviour a bug, commit b4668294); the
model's servo relies on it: on MuJoCo 3.17.0 and 4.2.0 the same trial's first physics step gives
the head's joint 51 rad/s (2.7 on 3.3.7) and MuJoCo resets the simulation at 1.79 s and 1.32 s (the two)
(docs/MODEL.md, "MuJoCo versions"; `benchmarks/mujoco_versions.py` measures it)."""


def unsupported_mujoco(version: str) -> str | None:
    """Why this model cannot run on MuJoCo `version` (None when it can)."""
    try:
        number = tuple(int(part) for part in version.split(".")[:3])
    except ValueError:
        return f"engine: mujoco {version}: not a version this model knows"
    first, last = SUPPORTED_MUJOCO
    if first <= number < last:
        return None
    why = (
        "its servo needs the implicit damping of a force-clamped actuator, which MuJoCo 3.5 removed (the trials become unstable)"
        if number >= last
        else "older than the version the model was measured with"
    )
    return f"engine: mujoco {version} is not supported ({why}): pip install 'mujoco>=3.3.7,<3.4'"
