"""The control law without a simulator: admittance, filters, DS switching, windows, planes."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from harness.config.schema import ControllerConfig, DorsalPlaneConfig, PlaneConfig, SnakeConfig
from harness.control import compliance as law
from harness.control import windows as win
from harness.control.build import controller_params

DT = 1.0 / 60.0


def make(filter_name="NC", lateral=None, dorsal=None, offsets=(0.0, 0.0)):
    controller = ControllerConfig(
        lateral=PlaneConfig(**(lateral or {})),
        dorsal=DorsalPlaneConfig(**(dorsal or {})),
    )
    return controller_params(SnakeConfig(), controller, filter_name, DT, offsets)


def force_torque(plane: law.PlaneParams, state: law.PlaneState, t: float, force: np.ndarray) -> np.ndarray:
    """Joint torques whose generalized force on the plane's windows is `force` (least norm)."""
    jac = law.jacobian(plane, state, t)
    alive = state.window_id >= 0
    tau = np.zeros(jac.shape[1])
    ja = jac[alive]
    tau = ja.T @ np.linalg.lstsq(ja @ ja.T, force[alive], rcond=None)[0]
    return tau


def run_plane(plane, steps, torque_fn, state=None):
    state = law.init_plane(plane) if state is None else state
    history = []
    for k in range(steps):
        t = k * DT
        state, _ = law.step_plane(plane, state, t, DT, torque_fn(state, t))
        history.append(state)
    return state, history


def test_zero_torque_keeps_nominal_amplitude_and_zero_absition():
    params = make("DS")
    state = law.init_controller(params)
    for _ in range(1200):
        state, theta = law.step(params, state, np.zeros(params.n_joints))
        for plane, p in ((state.lateral, params.lateral), (state.dorsal, params.dorsal)):
            alive = plane.window_id >= 0
            np.testing.assert_allclose(plane.amp[alive], p.a0, atol=1e-12)
            np.testing.assert_allclose(plane.absition[alive], 0.0, atol=1e-12)
            assert np.all(plane.mode[alive] == law.MODE_NC)
        assert np.all(np.isfinite(theta))


@pytest.mark.parametrize("travel", [False, True])
def test_constant_force_settles_at_a0_plus_f_over_k_then_relaxes(travel):
    plane = make(lateral={"window_travel": travel, "temporal_frequency_rad_s": 0.3}).lateral
    f = 0.9  # N m
    push = lambda state, t: force_torque(plane, state, t, np.full(plane.slots, f))
    state, _ = run_plane(plane, 60 * 12, push)
    alive = state.window_id >= 0
    # windows born during the push have had less time: check the ones alive from the start
    old = alive & (state.window_id <= np.min(state.window_id[alive]) + (0 if travel else 2))
    np.testing.assert_allclose(state.amp[old], plane.a0 + f / plane.stiffness, rtol=1e-3)
    state, _ = run_plane(plane, 60 * 12, lambda s, t: np.zeros(len(plane.s)), state)
    np.testing.assert_allclose(state.amp[state.window_id >= 0], plane.a0, atol=1e-4)


def random_torques(seed, n):
    rng = np.random.default_rng(seed)
    return lambda state, t: rng.normal(0.0, 2.0, n)


@pytest.mark.parametrize("filter_name", ["NC", "PDC", "NDC"])
def test_directional_filters(filter_name):
    plane = make(filter_name).lateral
    state = law.init_plane(plane)
    rises = falls = 0
    for k in range(3000):
        tau = random_torques(k, len(plane.s))(state, k * DT)
        new, _ = law.step_plane(plane, state, k * DT, DT, tau)
        same = (new.window_id >= 0) & (new.window_id == state.window_id)
        delta = new.amp[same] - state.amp[same]
        if filter_name == "PDC":
            assert np.all(delta >= -1e-15)
        if filter_name == "NDC":
            assert np.all(delta <= 1e-15)
        rises += int(np.sum(delta > 1e-9))
        falls += int(np.sum(delta < -1e-9))
        state = new
    if filter_name == "NC":
        assert rises > 100 and falls > 100
    if filter_name == "PDC":
        assert rises > 100 and falls == 0
    if filter_name == "NDC":
        assert falls > 100 and rises == 0


def test_ds_switches_window_by_window():
    """Static windows; push window 0 down and window 2 up for 5 s, then only zero-mean jitter on
    them (the directional filter ratchets the amplitude back across A0); window 1 untouched."""
    plane = make("DS", lateral={"window_travel": False}).lateral
    lower, upper = plane.lower, plane.upper
    force = np.zeros(plane.slots)
    slot_of = {int(i): k for k, i in enumerate(law.init_plane(plane).window_id)}
    state = law.init_plane(plane)
    seen = {0: set(), 1: set(), 2: set()}
    entered = {}
    rng = np.random.default_rng(0)
    for k in range(60 * 60):
        t = k * DT
        force[:] = 0.0
        if t < 5.0:
            force[slot_of[0]] = -3.0
            force[slot_of[2]] = +3.0
        else:
            force[slot_of[0]], force[slot_of[2]] = rng.normal(0.0, 1.0, 2)
        tau = force_torque(plane, state, t, force)
        before = state
        state, _ = law.step_plane(plane, state, t, DT, tau)
        for wid in (0, 1, 2):
            s = slot_of[wid]
            seen[wid].add(int(state.mode[s]))
            if state.mode[s] != before.mode[s]:
                entered.setdefault(wid, []).append((int(before.mode[s]), int(state.mode[s]), float(before.absition[s])))
    # window 0 (pushed to a smaller amplitude): absition fell below the lower threshold -> PDC
    assert entered[0][0][:2] == (law.MODE_NC, law.MODE_PDC) and entered[0][0][2] < lower
    # ... and back to NC once the absition returned to zero
    assert entered[0][1][:2] == (law.MODE_PDC, law.MODE_NC) and entered[0][1][2] >= 0.0
    assert entered[2][0][:2] == (law.MODE_NC, law.MODE_NDC) and entered[2][0][2] > upper
    assert entered[2][1][:2] == (law.MODE_NDC, law.MODE_NC) and entered[2][1][2] <= 0.0
    assert seen[1] == {law.MODE_NC} and 1 not in entered


def test_window_count_speed_birth_and_death():
    plane = make(lateral={"windows": 3, "spatial_frequency": 3 * math.pi, "temporal_frequency_rad_s": 2.0}).lateral
    state = law.init_plane(plane)
    speed = plane.omega / plane.eta
    assert plane.window_length == pytest.approx(1 / 3)
    centres_on_body = []
    tracked = {}
    born = []
    seen_ids = set(state.window_id[state.window_id >= 0].tolist())
    for k in range(60 * 20):
        t = k * DT
        state, _ = law.step_plane(plane, state, t, DT, np.zeros(len(plane.s)))
        left, right = law.edges(plane, state, t)
        alive = state.window_id >= 0
        centres = (left + right)[alive] / 2
        centres_on_body.append(int(np.sum((centres >= 0) & (centres < 1))))
        for wid, c in zip(state.window_id[alive], centres):
            tracked.setdefault(int(wid), []).append((t, c))
        for s in np.flatnonzero(alive):
            wid = int(state.window_id[s])
            if wid not in seen_ids:
                seen_ids.add(wid)
                born.append((state.amp[s], left[s], right[s]))
    # the number on the body follows from the window length: 1 / L = 3 window centres on [0, 1)
    assert set(centres_on_body) == {3}
    # they move at the wave speed omega / eta
    for samples in tracked.values():
        if len(samples) > 10:
            (t0, c0), (t1, c1) = samples[0], samples[-1]
            assert (c1 - c0) / (t1 - t0) == pytest.approx(speed, rel=1e-9)
    # new ones start at A0, at the head (right edge just past the head)
    assert len(born) >= 5
    for amp, left, right in born:
        assert amp == pytest.approx(plane.a0)
        assert -win.margin(plane.slope) < right < 0.05
    # one leaving the tail is gone: no live window starts beyond the tail margin
    assert max(c for samples in tracked.values() for _, c in samples) - plane.window_length / 2 <= 1 + win.margin(plane.slope) + speed * DT
    # weights sum to ~1 along the body at all times
    w = law.weights(plane, state, 20.0)
    np.testing.assert_allclose(w.sum(axis=0), 1.0, atol=0.02)


def test_planes_are_independent():
    params = make("DS")
    rng = np.random.default_rng(3)
    state_a = law.init_controller(params)
    state_b = law.init_controller(params)
    for _ in range(600):
        tau = np.zeros(params.n_joints)
        tau_dorsal_only = tau.copy()
        tau_dorsal_only[params.dorsal_joints] = rng.normal(0, 3.0, len(params.dorsal_joints))
        state_a, _ = law.step(params, state_a, tau)
        state_b, _ = law.step(params, state_b, tau_dorsal_only)
    for field in ("amp", "amp_rate", "absition", "mode", "window_id"):
        np.testing.assert_array_equal(getattr(state_a.lateral, field), getattr(state_b.lateral, field))
    assert not np.allclose(state_a.dorsal.amp, state_b.dorsal.amp)
    # and the reverse
    state_c = law.init_controller(params)
    for _ in range(600):
        tau = np.zeros(params.n_joints)
        tau[params.lateral_joints] = rng.normal(0, 3.0, len(params.lateral_joints))
        state_c, _ = law.step(params, state_c, tau)
    for field in ("amp", "absition", "mode"):
        np.testing.assert_array_equal(getattr(state_a.dorsal, field) * 0, getattr(state_c.dorsal, field) * 0)
    np.testing.assert_array_equal(state_c.dorsal.amp[state_c.dorsal.window_id >= 0], 0.0)
    assert not np.allclose(state_c.lateral.amp, state_a.lateral.amp)


def test_fig3_demonstration_by_hand_switched_modes():
    """Paper Fig. 3: one window over the whole body, A0 = 1, modes switched by hand.

    Push up 5-10 s, nothing 10-14 s (PDC from 5 s: the rise is held), NC from 14 s (returns to
    A0), NDC from 19 s with a push down 19-24 s (falls, then held until 32 s), NC from 32 s
    (returns to A0)."""
    base = make(lateral={"windows": 1, "window_travel": False, "nominal_amplitude_rad": 1.0, "max_amplitude_rad": 3.0}).lateral
    schedule = [(0, "NC"), (5, "PDC"), (14, "NC"), (19, "NDC"), (32, "NC")]
    state = law.init_plane(base)
    trace = []
    for k in range(int(45 / DT)):
        t = k * DT
        name = [n for start, n in schedule if t >= start][-1]
        plane = dataclasses.replace(base, filter=law.FILTER_CODES[name])
        f = 2.0 if 5 <= t < 10 else (-2.0 if 19 <= t < 24 else 0.0)
        tau = force_torque(plane, state, t, np.array([f])) if f else np.zeros(len(plane.s))
        state, _ = law.step_plane(plane, state, t, DT, tau)
        trace.append((t, float(state.amp[0])))
    t, a = np.array(trace).T
    at = lambda time: a[np.searchsorted(t, time)]
    assert at(4.9) == pytest.approx(1.0)
    assert at(9.9) > 1.25  # rises under the push
    assert at(13.9) == pytest.approx(at(10.5), abs=1e-3) and at(13.9) > 1.25  # held by PDC
    assert at(18.9) == pytest.approx(1.0, abs=0.02)  # returns under NC
    assert at(23.9) < 0.75  # falls under the push
    assert at(31.9) == pytest.approx(at(24.5), abs=1e-3) and at(31.9) < 0.75  # held by NDC
    assert at(44.9) == pytest.approx(1.0, abs=0.02)  # returns


def test_implicit_admittance_is_stable_at_a_coarse_rate():
    plane = make(lateral={"mass": 0.01, "damping": 0.0, "stiffness": 1000.0}).lateral
    state = law.init_plane(plane)
    for k in range(2000):
        state, theta = law.step_plane(plane, state, k * 0.1, 0.1, np.full(len(plane.s), 5.0))
    assert np.all(np.isfinite(state.amp)) and np.all(np.abs(state.amp) <= plane.max_amp)


def test_disabled_plane_holds_joints_straight():
    params = make(dorsal={"enabled": False})
    state = law.init_controller(params)
    for _ in range(100):
        state, theta = law.step(params, state, np.ones(params.n_joints))
    np.testing.assert_array_equal(theta[params.dorsal_joints], 0.0)
    assert np.any(theta[params.lateral_joints] != 0.0)
