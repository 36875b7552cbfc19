"""Value tests of the control law: one step of the admittance, the absition, the DS latch, windows.

Planes are built by hand (`PlaneParams`) so every number in a step can be worked out on paper,
and stepped alone through `Law` (tests/lawkit.py: the plane as the lateral plane on joints
0..J-1, the dorsal plane disabled); the expected values are derived in the comments. No
simulator runs.
"""

from __future__ import annotations

import dataclasses
import math
import sys
from pathlib import Path

import numpy as np
import pytest

from harness.config.schema import ControllerConfig, DorsalPlaneConfig, PlaneConfig, SensorConfig, SnakeConfig
from harness.control import law
from harness.control import windows as win
from harness.control.build import controller_params
from harness.control.law import STATE_FIELDS, Law
from harness.control.params import FILTER_CODES, PlaneParams
from harness.core.names import EMPTY_SLOT, MODE_NAMES, MODE_NC, MODE_NDC, MODE_PDC
from harness.robot.sensing import NOISE_BLOCK, TorqueSensor

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from lawkit import fields, jacobian, one_plane, state_of, step_at  # noqa: E402

REL = 1e-12


def plane(**overrides) -> PlaneParams:
    """One static window over the whole body (weight exactly 1 at every joint) and one joint at
    s = 0.5, where the wave sin(pi s - 0 t + 0) is exactly 1: the Jacobian is [[1]]."""
    base = dict(
        s=np.array([0.5]),
        enabled=True,
        a0=0.5,
        offset=0.0,
        eta=math.pi,
        omega=0.0,
        phase=0.0,
        window_length=1.0,
        slope=150.0,
        travel=False,
        mass=0.5,
        damping=4.0,
        stiffness=6.0,
        max_amp=1.5,
        lower=-0.4,
        upper=0.4,
        friction_offset=0.125,
        filter=FILTER_CODES["NC"],
        joint_limit=1.5,
    )
    base.update(overrides)
    return PlaneParams(**base)


def start(p: PlaneParams, dt: float, amp, amp_rate=0.0, absition=0.0, mode=MODE_NC, t: float = 0.0):
    """(the law of plane p alone with control period dt [s], its state at time t with every
    window at these values)."""
    ctl = one_plane(p, dt)
    return ctl, state_of(ctl, t, amp=amp, amp_rate=amp_rate, absition=absition, mode=mode)


# --------------------------------------------------------------------- the integrator ---
def test_one_implicit_step_by_hand():
    # M = 0.5, B = 4, K = 6, dt = 0.1, A = A0 + 0.1 = 0.6, A' = 0.2, F = J tau = 1 * 3 = 3:
    # A'_new = (M A' + dt (F - K (A - A0))) / (M + dt B + dt^2 K)
    #        = (0.1 + 0.1 (3 - 0.6)) / (0.5 + 0.4 + 0.06) = 0.34 / 0.96
    ctl, st = start(plane(offset=0.05), 0.1, amp=0.6, amp_rate=0.2, absition=0.05)
    new, theta = ctl.step(st, np.array([3.0]))
    got = fields(ctl, new)
    rate = 0.34 / 0.96
    amp = 0.6 + 0.1 * rate
    assert got.amp_rate[0] == pytest.approx(rate, rel=REL)
    assert got.amp[0] == pytest.approx(amp, rel=REL)
    # I_new = I + (A_new - A0 - offset) dt = 0.05 + (amp - 0.5 - 0.125) 0.1
    assert got.absition[0] == pytest.approx(0.05 + (amp - 0.625) * 0.1, rel=REL)
    # theta = kappa + A_new * w * sin(...) = 0.05 + amp
    assert theta == pytest.approx([0.05 + amp], rel=REL)
    assert got.mode[0] == MODE_NC and got.window_id[0] == 0 and got.next_id == 1
    assert new.t == 0.1
    # the input state is not modified
    assert (st.amp[0, 0], st.amp_rate[0, 0], st.absition[0, 0], st.t) == (0.6, 0.2, 0.05, 0.0)


def test_the_jacobian_weights_the_torques_by_the_wave():
    # joints at s = 0, 0.5, 1 with phase pi/2: wave = cos(pi s) = 1, 0, -1;
    # F = 2 * 1 + 7 * 0 + (-1) * (-1) = 3, so the step is the one above
    ctl, st = start(plane(s=np.array([0.0, 0.5, 1.0]), phase=math.pi / 2), 0.1, amp=0.6, amp_rate=0.2)
    np.testing.assert_allclose(jacobian(ctl, st, 0.0), [[1.0, 0.0, -1.0]], atol=1e-15)
    new, _ = ctl.step(st, np.array([2.0, 7.0, -1.0]))
    assert fields(ctl, new).amp_rate[0] == pytest.approx(0.34 / 0.96, rel=1e-12)


def test_the_jacobian_wave_travels_with_time():
    # omega = pi/2, phase = pi/2, joint at s = 0.5: sin(pi/2 - (pi/2) t + pi/2) = cos((pi/2) t) at
    # t = 0 is sin(pi) = 0, at t = 1 is sin(pi/2) = 1, at t = 2 is sin(0) = 0, at t = 3 is -1
    ctl, st = start(plane(omega=math.pi / 2, phase=math.pi / 2), 0.1, amp=0.5)
    for t, wave in ((0.0, 0.0), (1.0, 1.0), (2.0, 0.0), (3.0, -1.0)):
        np.testing.assert_allclose(jacobian(ctl, st, t), [[wave]], atol=1e-15)
    # so at t = 1 the step sees F = tau: A'_new = 0.1 * 3 / 0.96 from rest at A0
    new, _ = step_at(ctl, st, 1.0, np.array([3.0]))
    assert fields(ctl, new).amp_rate[0] == pytest.approx(0.3 / 0.96, rel=1e-12)


def test_a_restoring_stiffness_step_by_hand():
    # no force, A = A0 - 0.2, at rest: A'_new = 0.1 * (0 - 6 * (-0.2)) / 0.96 = 0.12 / 0.96 = 0.125
    ctl, st = start(plane(), 0.1, amp=0.3)
    got = fields(ctl, ctl.step(st, np.array([0.0]))[0])
    assert got.amp_rate[0] == pytest.approx(0.125, rel=REL)
    assert got.amp[0] == pytest.approx(0.3125, rel=REL)


def _clamped_both_sides(p):
    """From A = 0.6 at A' = 0.2 with F = 3 (M = 1, B = K = 0: A' 0.5, A 0.65 > 0.62), and from
    A = -0.6 at A' = -1 with no force (-0.7 < -0.62): clamped at +-0.62 with the rate zeroed.
    Returns the negative side's fields."""
    ctl, st = start(p, 0.1, amp=0.6, amp_rate=0.2)
    got = fields(ctl, ctl.step(st, np.array([3.0]))[0])
    assert (got.amp[0], got.amp_rate[0]) == (0.62, 0.0)
    ctl, st = start(p, 0.1, amp=-0.6, amp_rate=-1.0)
    got = fields(ctl, ctl.step(st, np.array([0.0]))[0])
    assert (got.amp[0], got.amp_rate[0]) == (-0.62, 0.0)
    return got


def test_amplitude_clamp_zeroes_the_rate():
    # M = 1, B = K = 0: A'_new = A' + dt F (`_clamped_both_sides`)
    p = plane(mass=1.0, damping=0.0, stiffness=0.0, max_amp=0.62)
    got = _clamped_both_sides(p)
    assert got.absition[0] == pytest.approx((-0.62 - 0.5 - 0.125) * 0.1, rel=REL)
    # inside the clamp the rate is kept
    ctl, st = start(p, 0.1, amp=0.5, amp_rate=0.2)
    got = fields(ctl, ctl.step(st, np.array([0.0]))[0])
    assert (got.amp[0], got.amp_rate[0]) == (pytest.approx(0.52, rel=REL), 0.2)


# ----------------------------------------------------------------------- the absition ---
def test_absition_of_a_held_amplitude_is_amplitude_minus_offset_times_time():
    # K = 0 and no torque: the rate stays 0, so each window holds A0 + d. After T = 8 * 0.25 = 2 s
    # with offset 0.125: I = (d - 0.125) * 2 (exact in binary floating point).
    p = plane(stiffness=0.0, window_length=1.0 / 3.0)  # three static windows
    assert p.slots == 3
    d = np.array([0.25, -0.25, 0.0])
    ctl, st = start(p, 0.25, amp=0.5 + d)
    for k in range(8):
        st, _ = step_at(ctl, st, 0.25 * k, np.zeros(1))
    got = fields(ctl, st)
    np.testing.assert_array_equal(got.amp, 0.5 + d)
    np.testing.assert_array_equal(got.absition, (d - 0.125) * 2.0)  # [0.25, -0.75, -0.25]


def test_each_plane_integrates_its_own_friction_offset():
    # both planes held at A0 (K = 0, no torque), offsets lateral 0.125, dorsal -0.25, dt = 0.25,
    # 8 steps: lateral I = -0.125 * 2 = -0.25, dorsal I = +0.25 * 2 = 0.5 in every live window
    stiff0 = {"stiffness": 0.0, "windows": 1, "window_travel": False}
    controller = ControllerConfig(lateral=PlaneConfig(**stiff0), dorsal=DorsalPlaneConfig(**stiff0))
    params = controller_params(SnakeConfig(modules=4), controller, "NC", 0.25, (0.125, -0.25))
    ctl = Law.of(params)
    assert ctl.slots == (1, 1)
    state = ctl.init()
    for _ in range(8):
        state, theta = ctl.step(state, np.zeros(4))
    assert state.t == 2.0
    np.testing.assert_array_equal(state.absition[:, 0], [-0.25, 0.5])  # (lateral, dorsal)


def test_a_window_born_mid_trial_starts_its_absition_at_zero():
    # travelling windows: L = 0.5, m = 50 (margin 0.1), speed = omega / eta = 0.25 per s.
    # c = floor(1.1 / 0.5) = 2; at t = 0 ids 0..3 have left edges 1, 0.5, 0, -0.5 (slots 0..3).
    # Joints at 0.625, 0.125 and -0.375: the left edges of windows 1, 2, 3 at t = 0.5 (their
    # place does not enter the steps: no torque, K = 0).
    s = np.array([0.625, 0.125, -0.375])
    p = plane(window_length=0.5, slope=50.0, travel=True, omega=math.pi / 4, stiffness=0.0, s=s)
    assert (p.speed, p.c, p.slots) == (0.25, 2, 4)
    ctl = one_plane(p, 0.1)
    got = fields(ctl, ctl.init())
    assert got.window_id.tolist() == [0, 1, 2, 3] and got.next_id == 4
    st = state_of(ctl, absition=0.3, mode=MODE_PDC)
    # t = 0.4: window 0's left edge is 0.25 * 0.4 + 1 = 1.1, exactly 1 + margin: still alive
    edge, _ = step_at(ctl, st, 0.4, np.zeros(3))
    assert fields(ctl, edge).window_id.tolist() == [0, 1, 2, 3]
    # t = 0.5: window 0's left edge is 1.125 > 1 + margin: gone, its slot cleared
    new, _ = step_at(ctl, st, 0.5, np.zeros(3))
    got = fields(ctl, new)
    assert got.window_id.tolist() == [-1, 1, 2, 3]
    assert (got.amp[0], got.amp_rate[0], got.absition[0], got.mode[0]) == (0.0, 0.0, 0.0, 0)
    # windows 1, 2, 3 span [0.625, 1.125], [0.125, 0.625], [-0.375, 0.125]: a joint on an edge
    # between two windows weighs sig(0) - sig(-m L) = 1/2 - sig(-25) in each of them (sig(m L) -
    # sig(0) in the one it ends), a joint a window away sig(-25) - sig(-50) < 1e-10; the empty
    # slot weighs nothing
    w, _ = ctl.shapes(new, 0, 0.5)
    half = 0.5 - math.exp(-25.0) / (1.0 + math.exp(-25.0))
    np.testing.assert_array_equal(w[0], 0.0)
    for slot, joints in ((1, [0]), (2, [0, 1]), (3, [1, 2])):
        np.testing.assert_allclose(w[slot, joints], half, rtol=REL)
        others = [q for q in range(3) if q not in joints]
        assert np.all(np.abs(w[slot, others]) < 1e-10)
    # t = 1.7: window 4's right edge is 0.425 - 1 + 0.5 = -0.075 > -margin: born in slot 0 at A0,
    # rest, absition 0, initial mode; after its first step of dt = 0.1 its absition is
    # (A0 - A0 - offset) dt = -0.0125
    new, _ = step_at(ctl, new, 1.7, np.zeros(3))
    got = fields(ctl, new)
    assert got.window_id.tolist() == [4, 1, 2, 3] and got.next_id == 5
    assert (got.amp[0], got.amp_rate[0], got.mode[0]) == (0.5, 0.0, MODE_NC)
    assert got.absition[0] == pytest.approx(-0.0125, rel=REL)
    assert got.absition[1] == pytest.approx(0.3 - 0.0125 * 2, rel=REL)  # two steps, held at A0


def test_a_window_born_in_a_step_feels_the_torques_of_that_step():
    # the windows of the test above with K = 6 and one joint at the head (s = 0), tau = 1 N m.
    # At t = 1.7 window 4 is born with edges -0.575 and -0.075 and at once weighs the joint
    # w = sig(50 * 0.575) - sig(50 * 0.075); the wave is sin(0 - (pi/4) 1.7); from rest at A0:
    # A'_new = dt F / (M + dt B + dt^2 K) = 0.1 w wave / 0.96
    p = plane(window_length=0.5, slope=50.0, travel=True, omega=math.pi / 4, s=np.array([0.0]))
    ctl = one_plane(p, 0.1)
    st, _ = step_at(ctl, ctl.init(), 0.5, np.zeros(1))  # window 0 dies: slot 0 is free
    new, _ = step_at(ctl, st, 1.7, np.ones(1))
    got = fields(ctl, new)
    assert got.window_id.tolist() == [4, 1, 2, 3]

    def sig(x):
        return 1.0 / (1.0 + math.exp(-x))

    w = sig(50.0 * 0.575) - sig(50.0 * 0.075)
    assert got.amp_rate[0] == pytest.approx(0.1 * w * math.sin(-math.pi / 4 * 1.7) / 0.96, rel=1e-9)
    assert got.amp_rate[0] < 0.0


def test_initial_and_stepped_setpoints_of_both_planes():
    # 4 joints, s = 0, 1/3, 2/3, 1; lateral joints 0 and 2 (s = 0, 2/3), dorsal 1 and 3. One static
    # window per plane (weight 1). Lateral: A0 = pi/5, sin(3 pi s + pi/2) = 1 at s = 0 and s = 2/3.
    # Dorsal: A0 = 0 and offset 0.1: theta = 0.1.
    controller = ControllerConfig(
        lateral=PlaneConfig(windows=1, window_travel=False, phase_rad=math.pi / 2, temporal_frequency_rad_s=0.0),
        dorsal=DorsalPlaneConfig(windows=1, window_travel=False, offset_rad=0.1),
    )
    params = controller_params(SnakeConfig(modules=4), controller, "NC", 0.25)
    ctl = Law.of(params)
    state = ctl.init()
    np.testing.assert_allclose(ctl.setpoints(state), [math.pi / 5, 0.1, math.pi / 5, 0.1], rtol=1e-12)
    state, theta = ctl.step(state, np.zeros(4))
    np.testing.assert_allclose(theta, [math.pi / 5, 0.1, math.pi / 5, 0.1], rtol=1e-12)
    np.testing.assert_array_equal(ctl.setpoints(state), theta)  # a step's set-points are its new state's
    assert state.t == 0.25


PAIR_READINGS = [{}, {"absition_scope": "region"}, {"directional_sense": "curvature"}, {"mode_nominal": "threshold"}]


PAIR_CASES = {
    "same": ({}, {}),
    # the dorsal windows travel at another speed: the planes' windows are born at other steps
    "dorsal_omega": ({}, {"temporal_frequency_rad_s": 1.3}),
    # set-points beyond the joint range: the clip engages
    "joint_limit": ({"joint_limit_rad": 0.3}, {}),
}


@pytest.mark.parametrize("case", list(PAIR_CASES))
@pytest.mark.parametrize("reading", PAIR_READINGS, ids=lambda r: ",".join(f"{k}={v}" for k, v in r.items()) or "defaults")
@pytest.mark.parametrize("modules", [8, 7])
def test_both_planes_together_equal_each_plane_alone(modules, reading, case):
    # `advance` steps both planes in one call on the (2,) records; it must give what each plane
    # gives stepped alone (the other plane disabled), to the bit, travelling windows with empty
    # slots included, under every reading of the law. With 7 modules (4 + 3 joints) the dorsal
    # plane's parameter record is padded to the lateral plane's 4 joints.
    snake_update, dorsal_update = PAIR_CASES[case]
    lateral = PlaneConfig().model_copy(update=reading)
    dorsal = ControllerConfig().dorsal.model_copy(update={**reading, **dorsal_update})
    snake = SnakeConfig(modules=modules).model_copy(update=snake_update)
    params = controller_params(snake, ControllerConfig(lateral=lateral, dorsal=dorsal), "DS", 1.0 / 60.0, (0.02, -0.01))
    both = Law.of(params)
    assert both.record["n_joints"].tolist() == [4, modules - 4]
    alone = (
        Law.of(dataclasses.replace(params, dorsal=dataclasses.replace(params.dorsal, enabled=False))),
        Law.of(dataclasses.replace(params, lateral=dataclasses.replace(params.lateral, enabled=False))),
    )
    joints = (params.lateral_joints, params.dorsal_joints)
    state = both.init()
    states = [law_.init() for law_ in alone]
    rng = np.random.default_rng(8)
    empty_seen = apart = clipped = False
    births_before = tuple(state.next_id)
    for _ in range(240):
        tau = rng.normal(0.0, 2.0, modules)
        state, theta = both.step(state, tau)
        for p in (0, 1):
            states[p], theta_p = alone[p].step(states[p], tau)
            np.testing.assert_array_equal(theta[joints[p]], theta_p[joints[p]])
            np.testing.assert_array_equal(theta_p[joints[1 - p]], 0.0)  # a disabled plane sends 0
            for name in STATE_FIELDS:
                np.testing.assert_array_equal(state.planes[p][name], states[p].planes[p][name], err_msg=name)
        empty_seen |= bool(np.any(state.window_id[0] < 0))
        births = tuple(state.next_id)
        apart |= births[0] - births_before[0] != births[1] - births_before[1]
        births_before = births
        clipped |= bool(np.any(np.abs(theta) == params.lateral.joint_limit))
    assert empty_seen
    assert apart == (case == "dorsal_omega")  # windows born at different steps in the two planes
    assert clipped == (case == "joint_limit")


def test_setpoints_with_a_wave_that_is_not_one():
    # joint at s = 0.5, eta = pi, phase = -pi/3: sin(pi/6) = 1/2; theta = 0.05 + 0.75 / 2
    ctl, st = start(plane(stiffness=0.0, offset=0.05, phase=-math.pi / 3), 0.1, amp=0.75)
    theta = ctl.setpoints(st)
    assert theta == pytest.approx([0.05 + 0.75 * math.sin(math.pi / 6)], rel=REL)
    assert theta[0] == pytest.approx(0.425, rel=1e-12)


def test_an_amplitude_landing_exactly_on_the_clamp_keeps_its_rate():
    # M = 1, B = K = 0, no force, dt = 0.125: A' stays 1, A = 0.5 + 0.125 = 0.625 = max_amp
    p = plane(mass=1.0, damping=0.0, stiffness=0.0, max_amp=0.625)
    ctl, st = start(p, 0.125, amp=0.5, amp_rate=1.0)
    got = fields(ctl, ctl.step(st, np.array([0.0]))[0])
    assert (got.amp[0], got.amp_rate[0]) == (0.625, 1.0)
    ctl, st = start(p, 0.125, amp=-0.5, amp_rate=-1.0)
    got = fields(ctl, ctl.step(st, np.array([0.0]))[0])
    assert (got.amp[0], got.amp_rate[0]) == (-0.625, -1.0)


def test_setpoints_are_for_the_end_of_the_step():
    # held A = 0.75, kappa = 0.05, wave sin(pi * 0.5 - (pi/2) (t + dt) + pi/2); t + dt = 1: sin(pi/2)
    ctl, st = start(plane(stiffness=0.0, omega=math.pi / 2, phase=math.pi / 2, offset=0.05), 0.1, amp=0.75)
    _, theta = step_at(ctl, st, 0.9, np.zeros(1))
    assert theta == pytest.approx([0.8], rel=REL)


def test_setpoints_are_clipped_to_the_joint_range():
    ctl, st = start(plane(stiffness=0.0, offset=0.05, joint_limit=0.7), 0.1, amp=0.75)
    assert ctl.setpoints(st) == pytest.approx([0.7])
    # wave sin(1.5 pi) = -1
    ctl, st = start(plane(stiffness=0.0, offset=-0.05, phase=math.pi, joint_limit=0.7), 0.1, amp=0.75)
    assert ctl.setpoints(st) == pytest.approx([-0.7])
    ctl, st = start(plane(stiffness=0.0, offset=-0.05, phase=math.pi, joint_limit=1.5), 0.1, amp=0.75)
    assert ctl.setpoints(st) == pytest.approx([-0.8], rel=REL)


def test_a_disabled_plane_is_held_straight_and_its_state_frozen():
    ctl, st = start(plane(enabled=False, offset=0.3, s=np.array([0.0, 0.5, 1.0])), 0.1, amp=0.75)
    new, theta = ctl.step(st, np.array([5.0, 5.0, 5.0]))
    assert new.planes.tobytes() == st.planes.tobytes() and new.t == 0.1
    assert theta.shape == (3,) and theta.tolist() == [0.0, 0.0, 0.0]
    straight = ctl.setpoints(st)
    assert straight.shape == (3,) and straight.tolist() == [0.0, 0.0, 0.0]


# ---------------------------------------------------------------------------- DS latch ---
@pytest.mark.parametrize(
    "before, absition, after",
    [
        (MODE_NC, -0.41, MODE_PDC),  # below lower = -0.4
        (MODE_NC, -0.4, MODE_NC),  # at the threshold: not yet
        (MODE_NC, 0.41, MODE_NDC),  # above upper = 0.4
        (MODE_NC, 0.4, MODE_NC),
        (MODE_NC, 0.0, MODE_NC),
        (MODE_PDC, -0.001, MODE_PDC),  # latched until the absition is back at zero
        (MODE_PDC, 0.0, MODE_NC),
        (MODE_PDC, 0.5, MODE_NC),
        (MODE_PDC, -5.0, MODE_PDC),
        (MODE_NDC, 0.001, MODE_NDC),
        (MODE_NDC, 0.0, MODE_NC),
        (MODE_NDC, -0.5, MODE_NC),
        (MODE_NDC, 5.0, MODE_NDC),
    ],
)
def test_ds_latch(before, absition, after):
    # M = 1, B = K = 0, dt = 0.1, A at A0 and at rest: A'_new = 0.1 F before the filter
    p = plane(filter=FILTER_CODES["DS"], mass=1.0, damping=0.0, stiffness=0.0, friction_offset=0.0)
    for force, clipped_by in ((-1.0, MODE_PDC), (1.0, MODE_NDC)):
        ctl, st = start(p, 0.1, amp=0.5, absition=absition, mode=before)
        assert law.next_mode(ctl.record[0], before, absition) == after  # the machine itself
        got = fields(ctl, ctl.step(st, np.array([force]))[0])
        assert got.mode[0] == after
        rate = 0.0 if after == clipped_by else 0.1 * force
        assert got.amp_rate[0] == pytest.approx(rate, rel=REL)
        assert got.amp[0] == pytest.approx(0.5 + 0.1 * rate, rel=REL)
        assert got.absition[0] == pytest.approx(absition + 0.01 * rate, rel=REL, abs=1e-15)


@pytest.mark.parametrize("name, mode", [("NC", MODE_NC), ("PDC", MODE_PDC), ("NDC", MODE_NDC)])
@pytest.mark.parametrize("absition", [-5.0, 0.0, 5.0])
def test_fixed_filters_ignore_the_absition(name, mode, absition):
    ctl, st = start(plane(filter=FILTER_CODES[name]), 0.1, amp=0.5, absition=absition, mode=MODE_NC)
    assert fields(ctl, ctl.step(st, np.array([0.0]))[0]).mode[0] == mode


def test_initial_modes_and_codes():
    assert FILTER_CODES == {"NC": 0, "PDC": 1, "NDC": 2, "DS": 3}
    assert MODE_NAMES == ("NC", "PDC", "NDC")
    assert (MODE_NC, MODE_PDC, MODE_NDC, EMPTY_SLOT) == (0, 1, 2, -1)
    for name, mode in (("NC", 0), ("PDC", 1), ("NDC", 2), ("DS", 0)):
        p = plane(filter=FILTER_CODES[name], window_length=1.0 / 3.0)
        assert p.initial_mode == mode
        ctl = one_plane(p, 0.1)
        st = fields(ctl, ctl.init())
        assert st.mode.tolist() == [mode] * 3
        assert st.window_id.tolist() == [0, 1, 2] and st.next_id == 3
        assert st.amp.tolist() == [0.5] * 3
        assert st.amp_rate.tolist() == [0.0] * 3 and st.absition.tolist() == [0.0] * 3


def test_a_slot_left_empty_at_the_start_holds_zeros():
    # L = 0.5, m = 20 (margin 0.25): slot_count = floor(2 / 0.5) + 1 = 5, but at t = 0 only the
    # ids whose right edge (2 - id) 0.5 + 0.5 > -0.25 are born: 0..3. Slot 4 stays empty. (At
    # t = 1, speed 0.3, window 4's right edge would be 0.3 - 0.5 = -0.2: born too.)
    p = plane(window_length=0.5, slope=20.0, travel=True, omega=0.3 * math.pi, filter=FILTER_CODES["PDC"])
    assert (p.slots, p.c, p.speed) == (5, 2, pytest.approx(0.3))
    ctl = one_plane(p, 0.1)
    st = fields(ctl, ctl.init())
    assert st.window_id.tolist() == [0, 1, 2, 3, EMPTY_SLOT] and st.next_id == 4
    assert st.amp.tolist() == [0.5, 0.5, 0.5, 0.5, 0.0]
    assert st.amp_rate.tolist() == [0.0] * 5 and st.absition.tolist() == [0.0] * 5
    assert st.mode.tolist() == [MODE_PDC] * 4 + [0]


def test_state_records_have_the_documented_dtypes():
    # the state records' fields (law.STATE_FIELDS), in order, with their types, before and after
    # steps; static windows, and travelling ones under PDC (a window dies at t = 0.5)
    for p in (plane(), plane(window_length=0.5, slope=50.0, travel=True, omega=math.pi / 4, filter=FILTER_CODES["PDC"])):
        ctl = one_plane(p, 0.1)
        s = p.slots
        want = {
            "window_id": (np.int64, (s,)), "amp": (np.float64, (s,)), "amp_rate": (np.float64, (s,)),
            "absition": (np.float64, (s,)), "mode": (np.int64, (s,)), "next_id": (np.int64, ()),
            "region_absition": (np.float64, (1,)), "region_mode": (np.int64, (1,)),
        }  # fmt: skip
        assert ctl.dtype.names == STATE_FIELDS == tuple(want)
        st = ctl.init()
        for _ in range(2):
            assert st.planes.shape == (2,) and st.planes.dtype == ctl.dtype
            for name, (kind, shape) in want.items():
                assert (ctl.dtype[name].base, ctl.dtype[name].shape) == (np.dtype(kind), shape), name
            st, _ = step_at(ctl, st, 0.5, np.ones(len(p.s)))


# ---------------------------------------------------------------------------- windows ---
def test_window_counts_by_hand():
    assert win.initial_window_count(1.0 / 3.0) == 3
    assert win.initial_window_count(0.5) == 2
    assert win.initial_window_count(0.4) == 3  # edges 0, 0.4, 0.8
    assert win.initial_window_count(1.0) == 1
    assert win.initial_window_count(2.0) == 1
    assert win.margin(150.0) == pytest.approx(1.0 / 30.0, rel=REL)
    # live left edges in (-L - margin, 1 + margin]: (1 + 1/3 + 1/15) / (1/3) = 4.2 -> 4 + 1
    assert win.slot_count(1.0 / 3.0, 150.0, True) == 5
    assert win.slot_count(1.0 / 3.0, 150.0, False) == 3
    assert win.slot_count(0.5, 50.0, True) == 4  # (1 + 0.5 + 0.2) / 0.5 = 3.4 -> 3 + 1
    assert win.slot_count(0.5, 10.0, True) == 6  # (1 + 0.5 + 1) / 0.5 = 5 -> 5 + 1
    assert win.tail_index(1.0 / 3.0, 150.0) == 3  # (1 + 1/30) * 3 = 3.1
    assert win.tail_index(0.5, 10.0) == 3  # 1.5 / 0.5 = 3
    np.testing.assert_allclose(win.left_edges(np.array([0, 1, 3]), 0.5, 0.2, 0.25, 3), [0.85, 0.6, 0.1], rtol=REL)


def test_sigmoid_and_window_weights_by_hand():
    # law.shape's sigmoids: static windows L = 0.5 (c = 1), window 0 spans [0.5, +inf] and
    # window 1 [-inf, 0.5], so at slope m = 1 a joint at s = 0.5 + x weighs sig(x) in window 0
    # and 1 - sig(x) in window 1. sig(ln 3) = 1 / (1 + 1/3) = 3/4; sig(ln 1.5) = 1 / (1 + 1/1.5)
    # = 0.6 (an argument between 0 and 1). (1e-12: the joints' s = 0.5 + x round x.)
    x = np.array([-math.log(3.0), 0.0, math.log(3.0), 800.0, -800.0, math.log(1.5), -math.log(1.5)])
    ctl = one_plane(plane(window_length=0.5, slope=1.0, s=0.5 + x), 0.1)
    w, _ = ctl.shapes(ctl.init(), 0)
    assert fields(ctl, ctl.init()).window_id.tolist() == [0, 1]
    sig = np.array([0.25, 0.5, 0.75, 1.0, 0.0, 0.6, 0.4])
    np.testing.assert_allclose(w, [sig, 1.0 - sig], rtol=REL, atol=0.0)
    # travelling: slope ln 3, L = 2, speed omega / eta = 1, c = floor((1 + 5 / ln 3) / 2) = 2, so
    # window 2 spans [t, t + 2]. Joint at s = 1: at t = 0 (window [0, 2]) sig(ln 3) - sig(-ln 3)
    # = 0.5; at t = 1 (window [1, 3]) 0.5 - sig(-2 ln 3) = 0.5 - 0.1 = 0.4. The wave is
    # sin(1 s - 1 t + 0): sin(1), then sin(0) = 0. Empty slots weigh nothing.
    p = plane(window_length=2.0, slope=math.log(3.0), travel=True, eta=1.0, omega=1.0, s=np.array([1.0]))
    assert (p.c, p.speed) == (2, 1.0)
    ctl = one_plane(p, 0.1)
    ids = np.full(p.slots, EMPTY_SLOT, dtype=np.int64)
    ids[1] = 2
    w, wave = np.full((p.slots, 1), np.nan), np.full(1, np.nan)
    for t, weight, sine in ((0.0, 0.5, math.sin(1.0)), (1.0, 0.4, 0.0)):
        law.shape(ctl.record[0], ids, t, w, wave)
        assert w[1, 0] == pytest.approx(weight, rel=1e-12)
        assert wave[0] == pytest.approx(sine, rel=1e-12, abs=0.0)
        np.testing.assert_array_equal(np.delete(w, 1, axis=0), 0.0)


def test_static_window_edges_and_weights():
    # L = 1/3, c = n0 - 1 = 2: window id k spans [(2 - k) / 3, (3 - k) / 3], window 0 at the tail;
    # the outer edges of the end windows are at -inf and +inf: joints beyond the body (s = -0.5,
    # 1.5) have full weight in the end windows
    p = plane(window_length=1.0 / 3.0, s=np.array([-0.5, 0.0, 0.5, 1.0, 1.5]))
    assert (p.n0, p.c, p.slots, p.speed) == (3, 2, 3, 0.0)
    ctl = one_plane(p, 0.1)
    st = ctl.init()
    assert fields(ctl, st).window_id.tolist() == [0, 1, 2]
    w, _ = ctl.shapes(st, 0, 7.0)
    # head joints: all in window 2; middle joint: all in window 1; tail joints: all in window 0
    np.testing.assert_allclose(w, [[0, 0, 0, 1, 1], [0, 0, 1, 0, 0], [1, 1, 0, 0, 0]], atol=1e-10)
    # the middle joint, 1/6 inside window 0's edge at 2/3: sigmoid(150 * (0.5 - 2/3)) = sigmoid(-25)
    assert w[0, 2] == pytest.approx(math.exp(-25.0) / (1.0 + math.exp(-25.0)), rel=1e-9)
    # static windows do not move
    np.testing.assert_array_equal(ctl.shapes(st, 0, 0.0)[0], w)


def test_travelling_window_speed_and_tail_index():
    # born while the right edge (3 - id) / 3 + 1/3 > -1/30: ids 0..4, left edges 1, 2/3, 1/3, 0,
    # -1/3. Joints on those edges: each weighs 1/2 - sig(-m L) = 1/2 - sig(-50) in the window it
    # starts and sig(m L) - 1/2 in the one it ends (the same number), nothing elsewhere
    edges = np.array([1.0, 2 / 3, 1 / 3, 0.0, -1 / 3])
    p = plane(window_length=1.0 / 3.0, travel=True, eta=3 * math.pi, omega=2.0, s=edges)
    assert p.speed == pytest.approx(2.0 / (3 * math.pi), rel=REL)
    assert p.c == 3
    assert p.slots == 5
    ctl = one_plane(p, 0.1)
    st = ctl.init()
    got = fields(ctl, st)
    assert got.window_id.tolist() == [0, 1, 2, 3, 4] and got.next_id == 5
    w, _ = ctl.shapes(st, 0)
    half = 0.5 - math.exp(-50.0) / (1.0 + math.exp(-50.0))
    # (1e-14 on a weight whose slope is m / 4 = 37.5 per s-unit: the edges to 3e-16)
    np.testing.assert_allclose(w, half * (np.eye(5) + np.eye(5, k=-1)), rtol=0.0, atol=1e-14)


# ----------------------------------------------------------------------------- sensing ---
def test_sensor_lowpass_by_hand():
    # tc = 0.1 s, dt = 0.05 s: alpha = 1 - exp(-0.5); the first reading primes the filter
    sensor = TorqueSensor.create(SensorConfig(noise_std_nm=0.0, filter_time_constant_s=0.1), 2, 0.05, np.random.default_rng(0))
    alpha = 1.0 - math.exp(-0.5)
    assert sensor.alpha == pytest.approx(alpha, rel=REL)
    np.testing.assert_array_equal(sensor.update(np.array([1.0, -2.0])), [-1.0, 2.0])
    # raw = [-3, 0]: estimate = [-1, 2] + alpha ([-3, 0] - [-1, 2])
    np.testing.assert_allclose(sensor.update(np.array([3.0, 0.0])), [-1.0 - 2 * alpha, 2.0 - 2 * alpha], rtol=REL)


def test_sensor_on_floats_is_the_array_form_to_the_bit():
    # low-pass, noise and bias: the reading computed on Python floats is the array formula
    cfg = SensorConfig(noise_std_nm=0.3, bias_std_nm=0.4, filter_time_constant_s=0.05)
    sensor = TorqueSensor.create(cfg, 5, 1.0 / 60.0, np.random.default_rng(2))
    reference = np.random.default_rng(2)
    bias = reference.normal(0.0, 0.4, 5)
    rng = np.random.default_rng(9)
    estimate = None
    for _ in range(2 * NOISE_BLOCK + 3):
        tau = rng.normal(0.0, 2.0, 5)
        raw = bias - (tau + reference.normal(0.0, 0.3, 5))
        estimate = raw if estimate is None else estimate + (raw - estimate) * sensor.alpha
        got = sensor.update(tuple(tau.tolist()))
        assert isinstance(got, np.ndarray) and got.tobytes() == estimate.tobytes()


def test_a_primed_sensor_filters_from_the_estimate_it_was_given():
    sensor = TorqueSensor(
        noise_std=0.0, bias=np.array([0.5, -0.5]), alpha=0.25, rng=np.random.default_rng(0),
        estimate=np.array([1.0, 2.0]), primed=True,
    )  # fmt: skip
    # raw = bias - tau = [0.5 - 2, -0.5 - 1] = [-1.5, -1.5]; estimate + 0.25 (raw - estimate)
    np.testing.assert_allclose(sensor.update([2.0, 1.0]), [1.0 + 0.25 * -2.5, 2.0 + 0.25 * -3.5], rtol=1e-15)


def test_sensor_bias_then_noise_from_the_trial_generator():
    cfg = SensorConfig(noise_std_nm=0.2, bias_std_nm=0.5, filter_time_constant_s=0.0)
    sensor = TorqueSensor.create(cfg, 3, 0.01, np.random.default_rng(11))
    assert sensor.alpha == 1.0
    reference = np.random.default_rng(11)
    bias = reference.normal(0.0, 0.5, 3)
    np.testing.assert_array_equal(sensor.bias, bias)
    tau = np.array([1.0, 0.0, -2.0])
    first = reference.normal(0.0, 0.2, 3)
    np.testing.assert_array_equal(sensor.update(tau), -(tau + first) + bias)
    second = reference.normal(0.0, 0.2, 3)
    np.testing.assert_array_equal(sensor.update(tau), -(tau + second) + bias)
    # the noise is drawn in blocks of readings: the same numbers as one reading at a time
    # (alpha = 1: the filter's estimate + 1 (raw - estimate) is raw up to its rounding)
    estimate = sensor.estimate.copy()
    for _ in range(3 * NOISE_BLOCK):
        raw = -(tau + reference.normal(0.0, 0.2, 3)) + bias
        estimate = estimate + (raw - estimate)
        np.testing.assert_array_equal(sensor.update(tau), estimate)


def test_sensor_without_noise_or_bias_draws_nothing():
    rng = np.random.default_rng(5)
    sensor = TorqueSensor.create(SensorConfig(noise_std_nm=0.0, bias_std_nm=0.0, filter_time_constant_s=0.0), 2, 0.01, rng)
    np.testing.assert_array_equal(sensor.bias, [0.0, 0.0])
    np.testing.assert_array_equal(sensor.update(np.array([0.5, -0.25])), [-0.5, 0.25])
    assert rng.random() == np.random.default_rng(5).random()



@pytest.mark.parametrize("option", ["curvature_sense", "threshold_nominal"])
def test_absition_of_a_held_amplitude_with_the_law_options(option):
    # the optional law (directional sense by curvature, threshold nominal) integrates the same
    # absition in NC: K = 0, no torque, A0 + d held for 8 * 0.25 s with offset 0.125 -> (d - 0.125) 2
    p = dataclasses.replace(plane(stiffness=0.0, window_length=1.0 / 3.0), **{option: True})
    d = np.array([0.25, -0.25, 0.0])
    ctl, st = start(p, 0.25, amp=0.5 + d)
    for k in range(8):
        st, _ = step_at(ctl, st, 0.25 * k, np.zeros(1))
    got = fields(ctl, st)
    np.testing.assert_array_equal(got.amp, 0.5 + d)
    np.testing.assert_array_equal(got.absition, (d - 0.125) * 2.0)


def test_amplitude_clamp_with_the_law_options():
    # as test_amplitude_clamp_zeroes_the_rate, with an option of the law set
    p = plane(mass=1.0, damping=0.0, stiffness=0.0, max_amp=0.62, threshold_nominal=True)
    _clamped_both_sides(p)
    ctl, st = start(p, 0.1, amp=0.5, amp_rate=0.2)
    got = fields(ctl, ctl.step(st, np.array([0.0]))[0])
    assert (got.amp[0], got.amp_rate[0]) == (pytest.approx(0.52, rel=REL), 0.2)  # inside: rate kept
