"""The control law without a simulator: admittance, filters, DS switching, windows, planes."""

from __future__ import annotations

import dataclasses
import math
import sys
from pathlib import Path

import numpy as np
import pytest

from harness.config.schema import ControllerConfig, DorsalPlaneConfig, PlaneConfig, SnakeConfig
from harness.control import windows as win
from harness.control.build import controller_params
from harness.control.law import Law
from harness.control.params import FILTER_CODES
from harness.core.names import MODE_NC, MODE_NDC, MODE_PDC

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from lawkit import fields, force_torque, one_plane, step_at  # noqa: E402

DT = 1.0 / 60.0


def make(filter_name="NC", lateral=None, dorsal=None, offsets=(0.0, 0.0)):
    controller = ControllerConfig(
        lateral=PlaneConfig(**(lateral or {})),
        dorsal=DorsalPlaneConfig(**(dorsal or {})),
    )
    return controller_params(SnakeConfig(), controller, filter_name, DT, offsets)


def run_plane(ctl, steps, torque_fn, state=None, t0=0.0):
    """Step the one-plane law `ctl` from t0 [s]; torque_fn(state, t) -> tau (J,) [N m]."""
    state = ctl.init() if state is None else state
    history = []
    for k in range(steps):
        t = t0 + k * DT
        state, _ = step_at(ctl, state, t, torque_fn(state, t))
        history.append(state)
    return state, history


def test_zero_torque_keeps_nominal_amplitude_and_zero_absition():
    params = make("DS")
    ctl = Law.of(params)
    state = ctl.init()
    for _ in range(1200):
        state, theta = ctl.step(state, np.zeros(params.n_joints))
        for p, plane in enumerate((params.lateral, params.dorsal)):
            alive = state.window_id[p] >= 0
            np.testing.assert_allclose(state.amp[p][alive], plane.a0, atol=1e-12)
            np.testing.assert_allclose(state.absition[p][alive], 0.0, atol=1e-12)
            assert np.all(state.mode[p][alive] == MODE_NC)
        assert np.all(np.isfinite(theta))


@pytest.mark.parametrize("travel", [False, True])
def test_constant_force_settles_at_a0_plus_f_over_k_then_relaxes(travel):
    plane = make(lateral={"window_travel": travel, "temporal_frequency_rad_s": 0.3}).lateral
    ctl = one_plane(plane, DT)
    f = 0.9  # N m
    push = lambda state, t: force_torque(ctl, state, t, np.full(plane.slots, f))
    state, _ = run_plane(ctl, 60 * 12, push)
    got = fields(ctl, state)
    alive = got.window_id >= 0
    # windows born during the push have had less time: check the ones alive from the start
    old = alive & (got.window_id <= np.min(got.window_id[alive]) + (0 if travel else 2))
    np.testing.assert_allclose(got.amp[old], plane.a0 + f / plane.stiffness, rtol=1e-3)
    state, _ = run_plane(ctl, 60 * 12, lambda s, t: np.zeros(len(plane.s)), state, t0=12.0)
    got = fields(ctl, state)
    np.testing.assert_allclose(got.amp[got.window_id >= 0], plane.a0, atol=1e-4)


def random_torques(seed, n):
    rng = np.random.default_rng(seed)
    return lambda state, t: rng.normal(0.0, 2.0, n)


@pytest.mark.parametrize("filter_name", ["NC", "PDC", "NDC"])
def test_directional_filters(filter_name):
    plane = make(filter_name).lateral
    ctl = one_plane(plane, DT)
    state = ctl.init()
    rises = falls = 0
    for k in range(3000):
        tau = random_torques(k, len(plane.s))(state, k * DT)
        new, _ = step_at(ctl, state, k * DT, tau)
        before, after = fields(ctl, state), fields(ctl, new)
        same = (after.window_id >= 0) & (after.window_id == before.window_id)
        delta = after.amp[same] - before.amp[same]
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
    ctl = one_plane(plane, DT)
    lower, upper = plane.lower, plane.upper
    force = np.zeros(plane.slots)
    state = ctl.init()
    slot_of = {int(i): k for k, i in enumerate(fields(ctl, state).window_id)}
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
        tau = force_torque(ctl, state, t, force)
        before = fields(ctl, state)
        state, _ = step_at(ctl, state, t, tau)
        after = fields(ctl, state)
        for wid in (0, 1, 2):
            s = slot_of[wid]
            seen[wid].add(int(after.mode[s]))
            if after.mode[s] != before.mode[s]:
                entered.setdefault(wid, []).append((int(before.mode[s]), int(after.mode[s]), float(before.absition[s])))
    # window 0 (pushed to a smaller amplitude): absition fell below the lower threshold -> PDC
    assert entered[0][0][:2] == (MODE_NC, MODE_PDC) and entered[0][0][2] < lower
    # ... and back to NC once the absition returned to zero
    assert entered[0][1][:2] == (MODE_PDC, MODE_NC) and entered[0][1][2] >= 0.0
    assert entered[2][0][:2] == (MODE_NC, MODE_NDC) and entered[2][0][2] > upper
    assert entered[2][1][:2] == (MODE_NDC, MODE_NC) and entered[2][1][2] <= 0.0
    assert seen[1] == {MODE_NC} and 1 not in entered


GRID = np.linspace(-0.6, 1.6, 551)
"""Body coordinates 0.004 apart over [-0.6, 1.6], where live windows lie [s-units]."""


def test_window_count_speed_birth_and_death():
    plane = make(lateral={"windows": 3, "spatial_frequency": 3 * math.pi, "temporal_frequency_rad_s": 2.0}).lateral
    ctl = one_plane(plane, DT)
    # the windows' centres, measured on the law's own weights: the first moment of each window's
    # weight on a fine grid (the bump is symmetric about its centre; its sigmoid edges, 1/m wide,
    # are sampled at m h = 0.6, where the sums of a logistic are exact to ~exp(-2 pi^2 / (m h)),
    # 1e-14)
    probe = one_plane(dataclasses.replace(plane, s=GRID), DT)
    state = ctl.init()
    speed = plane.omega / plane.eta
    length = plane.window_length
    assert length == pytest.approx(1 / 3)
    centres_on_body = []
    tracked = {}
    born = []
    seen_ids = set(fields(ctl, state).window_id[fields(ctl, state).window_id >= 0].tolist())
    for k in range(60 * 20):
        t = k * DT
        state, _ = step_at(ctl, state, t, np.zeros(len(plane.s)))
        got = fields(ctl, state)
        alive = got.window_id >= 0
        w, _ = probe.shapes(state, 0, t)
        centres = (w[alive] @ GRID) / w[alive].sum(axis=1)
        np.testing.assert_allclose(w[alive].sum(axis=1) * (GRID[1] - GRID[0]), length, rtol=1e-9)
        centres_on_body.append(int(np.sum((centres >= 0) & (centres < 1))))
        for wid, c in zip(got.window_id[alive], centres):
            tracked.setdefault(int(wid), []).append((t, c))
        for wid, c, amp in zip(got.window_id[alive], centres, got.amp[alive]):
            if int(wid) not in seen_ids:
                seen_ids.add(int(wid))
                born.append((amp, c - length / 2, c + length / 2))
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
    assert max(c for samples in tracked.values() for _, c in samples) - length / 2 <= 1 + win.margin(plane.slope) + speed * DT
    # weights sum to ~1 along the body at all times
    w, _ = ctl.shapes(state, 0, 20.0)
    np.testing.assert_allclose(w.sum(axis=0), 1.0, atol=0.02)


def test_planes_are_independent():
    params = make("DS")
    ctl = Law.of(params)
    rng = np.random.default_rng(3)
    state_a = ctl.init()
    state_b = ctl.init()
    for _ in range(600):
        tau = np.zeros(params.n_joints)
        tau_dorsal_only = tau.copy()
        tau_dorsal_only[params.dorsal_joints] = rng.normal(0, 3.0, len(params.dorsal_joints))
        state_a, _ = ctl.step(state_a, tau)
        state_b, _ = ctl.step(state_b, tau_dorsal_only)
    for field in ("amp", "amp_rate", "absition", "mode", "window_id"):
        np.testing.assert_array_equal(getattr(state_a, field)[0], getattr(state_b, field)[0])
    assert not np.allclose(state_a.amp[1], state_b.amp[1])
    # and the reverse
    state_c = ctl.init()
    for _ in range(600):
        tau = np.zeros(params.n_joints)
        tau[params.lateral_joints] = rng.normal(0, 3.0, len(params.lateral_joints))
        state_c, _ = ctl.step(state_c, tau)
    for field in ("amp", "absition", "mode"):
        np.testing.assert_array_equal(getattr(state_a, field)[1] * 0, getattr(state_c, field)[1] * 0)
    np.testing.assert_array_equal(state_c.amp[1][state_c.window_id[1] >= 0], 0.0)
    assert not np.allclose(state_c.amp[0], state_a.amp[0])


def test_fig3_demonstration_by_hand_switched_modes():
    """Paper Fig. 3: one window over the whole body, A0 = 1, modes switched by hand.

    Push up 5-10 s, nothing 10-14 s (PDC from 5 s: the rise is held), NC from 14 s (returns to
    A0), NDC from 19 s with a push down 19-24 s (falls, then held until 32 s), NC from 32 s
    (returns to A0)."""
    base = make(lateral={"windows": 1, "window_travel": False, "nominal_amplitude_rad": 1.0, "max_amplitude_rad": 3.0}).lateral
    laws = {name: one_plane(dataclasses.replace(base, filter=FILTER_CODES[name]), DT) for name in ("NC", "PDC", "NDC")}
    schedule = [(0, "NC"), (5, "PDC"), (14, "NC"), (19, "NDC"), (32, "NC")]
    state = laws["NC"].init()
    trace = []
    for k in range(int(45 / DT)):
        t = k * DT
        ctl = laws[[n for start, n in schedule if t >= start][-1]]
        f = 2.0 if 5 <= t < 10 else (-2.0 if 19 <= t < 24 else 0.0)
        tau = force_torque(ctl, state, t, np.array([f])) if f else np.zeros(len(base.s))
        state, _ = step_at(ctl, state, t, tau)
        trace.append((t, float(state.amp[0, 0])))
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
    ctl = one_plane(plane, 0.1)
    state = ctl.init()
    for k in range(2000):
        state, theta = step_at(ctl, state, k * 0.1, np.full(len(plane.s), 5.0))
    amp = fields(ctl, state).amp
    assert np.all(np.isfinite(amp)) and np.all(np.abs(amp) <= plane.max_amp)


def test_disabled_plane_holds_joints_straight():
    params = make(dorsal={"enabled": False})
    ctl = Law.of(params)
    state = ctl.init()
    for _ in range(100):
        state, theta = ctl.step(state, np.ones(params.n_joints))
    np.testing.assert_array_equal(theta[params.dorsal_joints], 0.0)
    assert np.any(theta[params.lateral_joints] != 0.0)
