"""MuJoCo 3.3's integration of a force-clamped actuator, written out (`harness.sim.clamped`), by
hand on plain arrays: simulator-free."""

from __future__ import annotations

import numpy as np

from harness.sim.clamped import clamped_damping


def test_a_clamped_actuator_gets_its_damping_on_the_joint_and_its_force_given_back():
    kp, kv, limit = np.array([180.0, 180.0, 180.0, 100.0]), np.array([2.5, 2.5, 2.5, 1.0]), np.array([7.0, 7.0, 7.0, 3.0])
    dofs = np.array([6, 7, 9, 8])  # dof addresses in any order
    qadr = np.array([7, 8, 10, 9])  # qpos addresses (a free joint before them)
    damping0 = np.array([0.1, 0.2, 0.3, 0.4])
    ctrl = np.array([0.10, 0.01, -0.10, 0.0])
    qpos = np.zeros(11)
    qpos[[7, 8, 10, 9]] = (0.0, 0.0, 0.0, 0.03)
    qvel = np.zeros(10)
    qvel[[6, 7, 9, 8]] = (1.0, 0.5, -2.0, 0.0)
    damping, applied = np.full(10, -9.0), np.full(10, -9.0)
    clamped_damping(kp, kv, limit, dofs, qadr, damping0, ctrl, qpos, qvel, damping, applied)
    # forces kp (ctrl - q) - kv qd: 18 - 2.5 = 15.5 (clamped), 1.8 - 1.25 = 0.55, -18 + 5 = -13 (clamped), -3 exactly at the limit (not clamped)
    np.testing.assert_array_equal(damping[[6, 7, 9, 8]], [0.1 + 2.5, 0.2, 0.3 + 2.5, 0.4])
    np.testing.assert_array_equal(applied[[6, 7, 9, 8]], [2.5 * 1.0, 0.0, 2.5 * -2.0, 0.0])
    assert (damping[:6] == -9.0).all() and (applied[:6] == -9.0).all()  # the free joint's dofs untouched


def test_a_joint_that_leaves_the_limit_gets_its_own_damping_back():
    kp, kv, limit = np.array([180.0]), np.array([2.5]), np.array([7.0])
    dofs, qadr, damping0 = np.array([0]), np.array([0]), np.array([0.1])
    damping, applied = np.zeros(1), np.zeros(1)
    qvel = np.array([1.0])
    clamped_damping(kp, kv, limit, dofs, qadr, damping0, np.array([0.5]), np.zeros(1), qvel, damping, applied)
    assert (damping[0], applied[0]) == (2.6, 2.5)
    clamped_damping(kp, kv, limit, dofs, qadr, damping0, np.array([0.0]), np.zeros(1), qvel, damping, applied)  # force -2.5
    assert (damping[0], applied[0]) == (0.1, 0.0)


def test_the_clamp_is_decided_on_the_error_minus_the_damping():
    kp, kv, limit = np.array([100.0, 100.0]), np.array([2.5, 1.0]), np.array([7.0, 3.0])
    dofs, qadr, damping0 = np.array([0, 1]), np.array([0, 1]), np.array([0.0, 0.0])
    ctrl, qpos, qvel = np.array([0.06, 0.05]), np.array([0.0, 0.03]), np.array([1.0, 0.0])
    damping, applied = np.zeros(2), np.zeros(2)
    clamped_damping(kp, kv, limit, dofs, qadr, damping0, ctrl, qpos, qvel, damping, applied)
    # 6 - 2.5 = 3.5 within 7 (6 + 2.5 would not be); 100 (0.05 - 0.03) = 2 within 3 (100 (0.05 + 0.03) would not be)
    np.testing.assert_array_equal(damping, [0.0, 0.0])
    np.testing.assert_array_equal(applied, [0.0, 0.0])
