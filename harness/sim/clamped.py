"""MuJoCo 3.3's implicit step of a force-clamped position actuator, written out for MuJoCo 3.5
and later (docs/MODEL.md, "MuJoCo versions"; `harness.sim.mujoco_engine.MujocoEngine.step` calls
it before each physics step): one compiled function over plain arrays, simulator-free."""

from __future__ import annotations

from numba import njit


def clamped_damping(kp, kv, limit, dofs, qadr, damping0, ctrl, qpos, qvel, damping, applied):  # pragma: no cover (compiled)
    """MuJoCo 3.3's implicit step of a force-clamped position actuator, written out for MuJoCo
    3.5 and later, before each physics step: an actuator whose force kp (ctrl - q) - kv qd the
    step will clamp (|force| > limit; the state gives it) has kv added to its joint's damping and
    kv qd applied to its joint, which gives the implicit step the actuator's derivative -kv (as
    3.3 kept it) and leaves the step's forces as they are; every other joint has its own damping
    (damping0) and nothing applied. In place on the model's `dof_damping` and the data's
    `qfrc_applied`."""
    for i in range(kp.size):
        j = dofs[i]
        qd = qvel[j]
        if abs(kp[i] * (ctrl[i] - qpos[qadr[i]]) - kv[i] * qd) > limit[i]:
            damping[j] = damping0[i] + kv[i]
            applied[j] = kv[i] * qd
        else:
            damping[j] = damping0[i]
            applied[j] = 0.0


clamped_damping = njit(cache=True)(clamped_damping)  # a call, not a decorator: mutmut skips decorated functions (tests/MUTATION.md)
