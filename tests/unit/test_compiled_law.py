"""The compiled law (`harness.control.compiled`) against the reference law (`compliance.step`).

Both run the same long sequences of hand-built torques, for every filter, every reading of the
paper's open choices, static and travelling windows, planes with different window counts and a
disabled plane. Window ids and modes must be identical at every step, amplitudes, rates,
absitions and set-points equal to a relative 1e-9 (the two differ only in the last bits of
`exp` and of the order of two sums; module docstring of `compiled.py`)."""

from __future__ import annotations

import numpy as np
import pytest

from harness.config.schema import ControllerConfig, DorsalPlaneConfig, PlaneConfig, SnakeConfig
from harness.control import compliance as law
from harness.control.build import controller_params
from harness.control.compiled import CompiledLaw

DT = 1.0 / 60.0

OPTIONS = {
    "default": {},
    "region": {"absition_scope": "region"},
    "curvature": {"directional_sense": "curvature"},
    "threshold": {"mode_nominal": "threshold"},
    "all": {"absition_scope": "region", "directional_sense": "curvature", "mode_nominal": "threshold"},
}

SHAPES = {
    "robot": ({}, {}),
    "static": ({"window_travel": False}, {"window_travel": False}),
    "uneven": ({"windows": 4, "temporal_frequency_rad_s": 2.5}, {"windows": 2, "phase_rad": 0.7}),
    "dorsal off": ({}, {"enabled": False}),
    "lateral off": ({"enabled": False}, {}),
}


def make(filter_name, option, shape, snake=None):
    lat, dor = SHAPES[shape]
    controller = ControllerConfig(
        lateral=PlaneConfig(**{**OPTIONS[option], **lat}), dorsal=DorsalPlaneConfig(**{**OPTIONS[option], **dor})
    )
    return controller_params(snake or SnakeConfig(), controller, filter_name, DT, (0.02, -0.01))


def torques(steps, n, seed, scale=1.0):
    """Slowly varying torques with bursts, so DS windows leave and re-enter NC [N m]."""
    rng = np.random.default_rng(seed)
    t = np.arange(steps)[:, None] * DT
    slow = 1.5 * np.sin(0.4 * t + rng.uniform(0, 2 * np.pi, n)) + 0.8 * np.sin(1.3 * t + rng.uniform(0, 2 * np.pi, n))
    return 6.0 * scale * (slow + rng.normal(0.0, 0.5, (steps, n)))


def compare(params, steps, seed, scale=1.0):
    """Run both laws; returns the modes the compiled law visited."""
    fast = CompiledLaw.of(params)
    ref_state, state = law.init_controller(params), fast.init()
    got, want = [], []
    for tau in torques(steps, params.n_joints, seed, scale):
        ref_state, ref_theta = law.step(params, ref_state, tau)
        state, theta = fast.step(state, tau)
        planes = [state.plane(p, fast.slots[p]) for p in (0, 1)]
        got.append((state.t, theta, planes))
        want.append((ref_state.t, ref_theta, [ref_state.lateral, ref_state.dorsal]))
    assert [g[0] for g in got] == [w[0] for w in want]
    close = {"rtol": 1e-9, "atol": 1e-12}
    np.testing.assert_allclose(np.array([g[1] for g in got]), np.array([w[1] for w in want]), err_msg="set-points", **close)
    visited = set()
    for p in (0, 1):
        mine, ref = [g[2][p] for g in got], [w[2][p] for w in want]
        for name in ("window_id", "mode"):
            np.testing.assert_array_equal(np.array([getattr(x, name) for x in mine]), np.array([getattr(x, name) for x in ref]), err_msg=name)
        assert [x.next_id for x in mine] == [x.next_id for x in ref]
        for name in ("amp", "amp_rate", "absition"):
            np.testing.assert_allclose(
                np.array([getattr(x, name) for x in mine]), np.array([getattr(x, name) for x in ref]), err_msg=name, **close
            )
        for x, y in ((mine[0], ref[0]), (mine[-1], ref[-1])):  # the reference's types, not only its values
            assert x.mode.dtype == y.mode.dtype and x.window_id.dtype == y.window_id.dtype
            assert (x.region_mode is None) == (y.region_mode is None)
            assert x.region_mode is None or x.region_mode.dtype == y.region_mode.dtype
        if ref[0].region_absition is None:
            assert all(x.region_absition is None for x in mine)
        else:
            np.testing.assert_array_equal(np.array([x.region_mode for x in mine]), np.array([x.region_mode for x in ref]))
            np.testing.assert_allclose(
                np.array([x.region_absition for x in mine]), np.array([x.region_absition for x in ref]), **close
            )
        for x in mine:
            visited.update(x.mode[x.window_id >= 0].tolist())
    return visited


@pytest.mark.parametrize("filter_name", ["NC", "PDC", "NDC", "DS"])
@pytest.mark.parametrize("option", sorted(OPTIONS))
def test_compiled_law_matches_reference_on_the_robot(filter_name, option):
    visited = compare(make(filter_name, option, "robot"), 900, seed=7)
    if filter_name == "DS":
        assert visited == {law.MODE_NC, law.MODE_PDC, law.MODE_NDC}, "the torques must drive DS through every mode"


@pytest.mark.parametrize("shape", sorted(set(SHAPES) - {"robot"}))
@pytest.mark.parametrize("option", ["default", "all"])
def test_compiled_law_matches_reference_on_other_shapes(shape, option):
    compare(make("DS", option, shape), 600, seed=11)


def test_compiled_step_is_pure():
    params = make("DS", "default", "robot")
    fast = CompiledLaw.of(params)
    state = fast.init()
    copies = [np.copy(state.floats), np.copy(state.ints)]
    tau = np.linspace(-1.0, 1.0, params.n_joints)
    tau_copy = tau.copy()
    first = fast.step(state, tau)
    second = fast.step(state, tau)
    for before, after in zip(copies, (state.floats, state.ints)):
        np.testing.assert_array_equal(before, after)
    np.testing.assert_array_equal(tau, tau_copy)
    np.testing.assert_array_equal(first[1], second[1])


def test_compiled_law_passes_nan_like_the_reference():
    params = make("DS", "default", "robot")
    fast = CompiledLaw.of(params)
    tau = np.zeros(params.n_joints)
    tau[4] = np.nan
    ref_state, ref_theta = law.step(params, law.init_controller(params), tau)
    state, theta = fast.step(fast.init(), tau)
    np.testing.assert_array_equal(np.isnan(theta), np.isnan(ref_theta))
    assert np.isnan(theta).any()
    np.testing.assert_array_equal(np.isnan(state.amp[0, : fast.slots[0]]), np.isnan(ref_state.lateral.amp))


@pytest.mark.parametrize("option", ["default", "region"])
def test_compiled_state_has_region_columns_only_under_region_scope(option):
    # rows of S slots and R regions (LawState): R = the plane's regions under region scope, else
    # one padding column; the law's logged state is these arrays
    params = make("DS", option, "robot")
    fast = CompiledLaw.of(params)
    regions = (params.lateral.n0, params.dorsal.n0) if option == "region" else (0, 0)
    assert fast.regions == regions
    s, r = max(fast.slots), max(1, *regions)
    state = fast.init()
    assert state.floats.shape == (2, 3 * s + r) and state.ints.shape == (2, 2 * s + 1 + r)
    assert state.ints.dtype == np.int64 and state.floats.dtype == np.float64


@pytest.mark.parametrize("filter_name", ["NDC", "DS"])
@pytest.mark.parametrize("option", ["curvature", "all"])
def test_compiled_law_matches_reference_under_strong_torques(filter_name, option):
    # torques five times the others': amplitudes pressed through zero under the curvature sense
    compare(make(filter_name, option, "robot"), 600, seed=13, scale=5.0)


def test_compiled_law_clips_like_the_reference_at_a_small_joint_limit():
    # a joint range of +-0.3 rad, below A0 = pi/5: the set-points are clipped at every step
    params = make("DS", "default", "robot", SnakeConfig(joint_limit_rad=0.3))
    compare(params, 300, seed=5)
    theta = CompiledLaw.of(params).step(CompiledLaw.of(params).init(), np.zeros(params.n_joints))[1]
    assert np.abs(theta).max() == pytest.approx(0.3) and np.abs(theta).max() <= 0.3
