"""The law from Python (`harness.control.law.Law`): `step` is pure, NaN torques pass through the
filters as the oracle's do, the state records carry region fields only under region scope, and
the law is the oracle (tests/oracle.py, `lawkit.compare`) at a joint range below A0 and under
strong torques. The law against the oracle on every filter, reading and plane shape is
tests/unit/test_law_oracle.py."""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import pytest

from harness.config.schema import SnakeConfig
from harness.control import law
from harness.control.law import Law, state_dtype
from harness.core.names import MODE_NC, MODE_NDC, MODE_PDC

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from lawkit import CLOSE, compare, make  # noqa: E402
from oracle import Law as Oracle  # noqa: E402


def test_step_is_pure():
    params = make("DS", "default", "robot")
    fast = Law.of(params)
    state = fast.init()
    before = state.planes.tobytes()
    tau = np.linspace(-1.0, 1.0, params.n_joints)
    tau_copy = tau.copy()
    first = fast.step(state, tau)
    second = fast.step(state, tau)
    assert state.planes.tobytes() == before and state.t == 0.0
    np.testing.assert_array_equal(tau, tau_copy)
    np.testing.assert_array_equal(first[1], second[1])
    assert first[0].planes.tobytes() == second[0].planes.tobytes() != before
    assert not np.shares_memory(first[0].planes, state.planes)


@pytest.mark.parametrize("filter_name", ["DS", "PDC", "NDC"])
def test_the_law_passes_nan_like_the_oracle(filter_name):
    # a NaN torque at joint 4 (lateral): every lateral window's F = J tau is NaN (0 * NaN too),
    # the rate passes every filter (NaN < 0 and NaN > 0 are false), so every lateral amplitude
    # and set-point is NaN; the dorsal plane does not see it
    params = make(filter_name, "default", "robot")
    fast, oracle = Law.of(params), Oracle(params)
    tau = np.zeros(params.n_joints)
    tau[4] = np.nan
    state, theta = fast.step(fast.init(), tau)
    want = np.array(oracle.step(tau))
    np.testing.assert_array_equal(np.isnan(theta), np.isnan(want))
    assert np.all(np.isnan(theta[params.lateral_joints])) and not np.any(np.isnan(theta[params.dorsal_joints]))
    np.testing.assert_allclose(theta[params.dorsal_joints], want[params.dorsal_joints], **CLOSE)
    view = state.plane(0, fast.slots[0])
    alive = view["window_id"] >= 0
    ids = view["window_id"][alive].tolist()
    np.testing.assert_array_equal(np.isnan(view["amp"][alive]), [math.isnan(oracle.planes[0].windows[i]["amp"]) for i in ids])
    assert np.all(np.isnan(view["amp"][alive]))


def test_the_amplitude_filters_pass_nan_and_keep_negative_zero():
    # directional_filter (amplitude sense): PDC drops a rate < 0, NDC a rate > 0, and nothing else
    record = Law.of(make("DS", "default", "robot")).record[0]
    for mode in (MODE_NC, MODE_PDC, MODE_NDC):
        assert math.isnan(law.directional_filter(record, mode, 0.5, math.nan))
        assert math.copysign(1.0, law.directional_filter(record, mode, 0.5, -0.0)) == -1.0
    assert law.directional_filter(record, MODE_PDC, 0.5, -0.25) == 0.0
    assert law.directional_filter(record, MODE_NDC, 0.5, 0.25) == 0.0
    assert law.directional_filter(record, MODE_PDC, 0.5, 0.25) == 0.25
    assert law.directional_filter(record, MODE_NDC, 0.5, -0.25) == -0.25


@pytest.mark.parametrize("option", ["default", "region"])
def test_the_state_has_region_fields_only_under_region_scope(option):
    # records of S slots and R regions (law.state_dtype): R = the plane's regions under region
    # scope, else one padding column marked -1 ("no region"); the law's logged state is these
    params = make("DS", option, "robot")
    fast = Law.of(params)
    regions = (params.lateral.n0, params.dorsal.n0) if option == "region" else (0, 0)
    assert fast.regions == regions
    s, r = max(fast.slots), max(1, *regions)
    assert fast.slot_width == s and fast.dtype == state_dtype(s, r)
    state = fast.init()
    for _ in range(2):
        assert state.planes.shape == (2,) and state.planes.dtype == fast.dtype
        assert state.amp.shape == state.window_id.shape == (2, s) and state.region_mode.shape == (2, r)
        assert state.window_id.dtype == state.mode.dtype == state.region_mode.dtype == np.int64
        assert state.amp.dtype == state.region_absition.dtype == np.float64
        if option == "region":
            assert np.all(state.region_mode >= 0)
        else:
            assert np.all(state.region_mode == -1) and np.all(state.region_absition == 0.0)
        state, _ = fast.step(state, np.full(params.n_joints, 2.0))


@pytest.mark.parametrize("filter_name", ["NDC", "DS"])
@pytest.mark.parametrize("option", ["curvature", "all"])
def test_the_law_is_the_oracle_under_strong_torques(filter_name, option):
    # torques five times the others': amplitudes pressed through zero under the curvature sense
    compare(make(filter_name, option, "robot"), 600, seed=13, scale=5.0)


def test_the_law_clips_like_the_oracle_at_a_small_joint_limit():
    # a joint range of +-0.3 rad, below A0 = pi/5: the set-points are clipped at every step
    params = make("DS", "default", "robot", SnakeConfig(joint_limit_rad=0.3))
    compare(params, 300, seed=5)
    fast = Law.of(params)
    theta = fast.step(fast.init(), np.zeros(params.n_joints))[1]
    assert np.abs(theta).max() == 0.3  # exactly the limit (was approx(0.3) and <= 0.3)
    np.testing.assert_array_equal(np.abs(fast.setpoints(fast.init())).max(), 0.3)
