"""The paper's open readings as options of the law (`absition_scope`, `directional_sense`,
`mode_nominal`), pinned on hand-built torques like the Fig. 3 demonstration in test_controller."""

from __future__ import annotations

import dataclasses
import sys
from pathlib import Path

import numpy as np
import pytest
from pydantic import ValidationError

from harness.config.schema import ControllerConfig, DorsalPlaneConfig, ExperimentConfig, PlaneConfig, SnakeConfig
from harness.control import law
from harness.control.build import controller_params
from harness.control.law import Law
from harness.control.params import FILTER_CODES
from harness.core.names import MODE_NC, MODE_NDC, MODE_PDC
from harness.experiment.plan import HASH_EXCLUDE, TrialSpec, config_hash

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from lawkit import fields, force_torque, one_plane, step_at  # noqa: E402

DT = 1.0 / 60.0


def make(filter_name="NC", lateral=None, dorsal=None):
    controller = ControllerConfig(lateral=PlaneConfig(**(lateral or {})), dorsal=DorsalPlaneConfig(**(dorsal or {})))
    return controller_params(SnakeConfig(), controller, filter_name, DT, (0.0, 0.0))


def run(ctl, seconds, force_of, state=None, t0=0.0):
    """Step the one-plane law `ctl` for `seconds` with generalized forces force_of(plane's
    fields, t) (slots,) [N m]; returns (final state, [(t after the step, the plane's fields)])."""
    state = ctl.init() if state is None else state
    trace = []
    for k in range(int(round(seconds / DT))):
        t = t0 + k * DT
        force = force_of(fields(ctl, state), t)
        tau = force_torque(ctl, state, t, force) if np.any(force) else np.zeros(ctl.params.n_joints)
        state, _ = step_at(ctl, state, t, tau)
        trace.append((t + DT, fields(ctl, state)))
    return state, trace


def random_run(plane, steps, seed, scale=2.0):
    rng = np.random.default_rng(seed)
    ctl = one_plane(plane, DT)
    state = ctl.init()
    states = []
    for k in range(steps):
        state, theta = step_at(ctl, state, k * DT, rng.normal(0.0, scale, len(plane.s)))
        states.append((fields(ctl, state), theta))
    return states


def assert_same_run(a, b, names=("window_id", "amp", "amp_rate", "absition", "mode")):
    for (sa, ta), (sb, tb) in zip(a, b):
        for name in names:
            np.testing.assert_array_equal(getattr(sa, name), getattr(sb, name), err_msg=name)
        np.testing.assert_array_equal(ta, tb)


def regions_of(ctl, ids, t):
    """law.region_of_windows of the plane: the region of each slot's window at time t (-1 empty)."""
    out = np.empty(ctl.slots[0], dtype=np.int64)
    law.region_of_windows(ctl.record[0], np.asarray(ids, dtype=np.int64), t, out)
    return out.tolist()


# ------------------------------------------------------------------------ absition_scope ---
def test_region_scope_with_static_windows_is_window_scope_to_the_bit():
    """Static windows are the regions: the region absition is the window absition."""
    window = make("DS", lateral={"window_travel": False}).lateral
    region = make("DS", lateral={"window_travel": False, "absition_scope": "region"}).lateral

    def slow_pushes(seed):
        rng = np.random.default_rng(seed)
        return lambda state, t: 3.0 * np.sin([0.2 * t, 0.15 * t + 2.0, 0.1 * t + 4.0]) + rng.normal(0.0, 1.0, 3)

    _, a = run(one_plane(window, DT), 60.0, slow_pushes(1))
    _, b = run(one_plane(region, DT), 60.0, slow_pushes(1))
    a, b = [(s, 0) for _, s in a], [(s, 0) for _, s in b]
    assert_same_run(a, b)
    assert {int(m) for s, _ in a for m in s.mode} == {MODE_NC, MODE_PDC, MODE_NDC}
    assert all(len(s.region_absition) == 0 for s, _ in a[::100])  # window scope: no regions
    # static tile i covers region c - i
    for s, _ in b[::100]:
        np.testing.assert_array_equal(s.region_absition[region.c - s.window_id], s.absition)
        np.testing.assert_array_equal(s.region_mode[region.c - s.window_id], s.mode)


def test_region_amplitudes_and_regions_of_windows_by_value():
    """At t = L / (4 v) the windows are a quarter window tailward of the regions' edges."""
    plane = make(lateral={"absition_scope": "region"}).lateral
    length = plane.window_length
    t = length / 4 / plane.speed
    ctl = one_plane(plane, DT)
    assert (plane.slots, plane.n0, plane.c) == (5, 3, 3)
    ids = np.array([0, 1, 2, 3, 4])  # left edges at t: L/4 + (3 - id) L
    amp = np.array([0.5, 0.1, 0.2, 0.3, 0.4])
    a_r = [law.region_amplitude(ctl.record[0], ids, amp, t, g) for g in range(3)]
    # region 0 [0, L]: id 4 covers [-3L/4, L/4], id 3 [L/4, 5L/4]; and so on tailward
    np.testing.assert_allclose(a_r, [0.4 / 4 + 0.3 * 3 / 4, 0.3 / 4 + 0.2 * 3 / 4, 0.2 / 4 + 0.1 * 3 / 4], rtol=1e-12)
    # centres 15L/4 (clamped to the tail), 11L/4, 7L/4, 3L/4, -L/4 (clamped to the head)
    assert regions_of(ctl, ids, t) == [2, 2, 1, 0, 0]
    assert regions_of(ctl, [-1, 3, -1, -1, -1], t) == [-1, 0, -1, -1, -1]


def test_a_window_centre_exactly_on_a_regions_edge_belongs_to_the_tailward_region():
    """floor(v t / L + 1/2): with v t / L = n + 1/2 exactly, window c + n - g's centre is on the
    edge between regions g and g + 1 and counts in g + 1 (the tailward one)."""
    plane = dataclasses.replace(make(lateral={"absition_scope": "region"}).lateral, omega=1.0, eta=1.0, window_length=0.25)
    ctl = one_plane(plane, DT)
    t = 0.25 * 1.5 / plane.speed  # v t / L = 1.5, exactly
    assert plane.speed * t / plane.window_length == 1.5
    ids = np.full(plane.slots, -1)
    ids[0] = plane.c + 1  # its left edge at (1.5 - 1) L: centre at L, the edge of regions 0 and 1
    assert regions_of(ctl, ids, t)[0] == 1
    assert regions_of(ctl, ids, t - 1e-9)[0] == 0


def test_region_absitions_stay_zero_without_torque():
    params = make("DS", lateral={"absition_scope": "region"}, dorsal={"absition_scope": "region"})
    ctl = Law.of(params)
    assert ctl.regions == (3, 3)
    state = ctl.init()
    for _ in range(60 * 20):
        state, _ = ctl.step(state, np.zeros(params.n_joints))
    assert state.region_absition.shape == state.region_mode.shape == (2, 3)
    np.testing.assert_allclose(state.region_absition, 0.0, atol=1e-12)
    assert np.all(state.region_mode == MODE_NC)
    assert state.region_mode.dtype == np.int64 and state.mode.dtype == np.int64  # as logged (law.state_dtype)


@pytest.mark.parametrize("controller", ["NC", "DS"])
def test_window_scope_carries_no_region_state(controller):
    # the records keep one padding region column, marked "no region" (-1) and never written
    params = make(controller)
    ctl = Law.of(params)
    assert ctl.regions == (0, 0)
    state = ctl.init()
    for _ in range(90):
        state, _ = ctl.step(state, np.full(params.n_joints, 0.3))
    assert state.region_mode.tolist() == [[-1], [-1]] and state.region_absition.tolist() == [[0.0], [0.0]]
    for p in (0, 1):
        plane = state.plane(p, ctl.slots[p])
        assert len(plane["region_absition"]) == 0 and len(plane["region_mode"]) == 0
        assert plane["window_id"].dtype == np.int64


def head_squeeze(ctl, newtons):
    """A generalized force on whichever window has its centre in the head region (a rock pair
    squeezing the head third of the body while the windows travel through it)."""

    def force_of(state, t):
        regions = regions_of(ctl, state.window_id, t)
        return np.array([newtons if r == 0 and i >= 0 else 0.0 for r, i in zip(regions, state.window_id)])

    return force_of


def test_head_squeeze_trips_ds_only_with_region_scope():
    """-3 N m on the head third for 20 s. Each travelling window feels it for L / v = 1.57 s, too
    short for its own absition to reach -2 A0; the head region's absition, never reset,
    integrates about -0.5 rad per second and trips PDC there."""
    window = make("DS").lateral
    region = make("DS", lateral={"absition_scope": "region"}).lateral
    window_ctl, region_ctl = one_plane(window, DT), one_plane(region, DT)
    _, trace_w = run(window_ctl, 20.0, head_squeeze(window_ctl, -3.0))
    assert all(np.all(s.mode[s.window_id >= 0] == MODE_NC) for _, s in trace_w)
    lowest = min(float(np.min(s.absition[s.window_id >= 0])) for _, s in trace_w)
    assert window.lower < lowest < -0.3

    _, trace_r = run(region_ctl, 20.0, head_squeeze(region_ctl, -3.0))
    head = np.array([s.region_absition[0] for _, s in trace_r])
    modes = np.array([s.region_mode for _, s in trace_r])
    first_pdc = int(np.argmax(modes[:, 0] == MODE_PDC))
    assert modes[first_pdc, 0] == MODE_PDC
    assert head[first_pdc - 1] < region.lower <= head[first_pdc - 2]  # latched on the absition before the step
    assert 2.0 < trace_r[first_pdc][0] < 6.0
    assert np.all(modes[:, 1:] == MODE_NC)  # mid-section and tail untouched
    # never reset: across window births the head absition moves by at most one step's increment
    assert np.max(np.abs(np.diff(head))) <= region.max_amp * DT
    # while the head is in PDC, exactly the window whose centre is in the head region is filtered
    for t, s in trace_r[first_pdc : first_pdc + 60]:
        regions = regions_of(region_ctl, s.window_id, t - DT)
        for slot, r in enumerate(regions):
            if r >= 0:
                assert s.mode[slot] == s.region_mode[r]
                assert s.absition[slot] == s.region_absition[r]


# --------------------------------------------------------------------- directional_sense ---
@pytest.mark.parametrize("filter_name", ["PDC", "NDC", "DS"])
def test_curvature_sense_is_amplitude_sense_while_amplitudes_are_positive(filter_name):
    amplitude = make(filter_name).lateral
    curvature = make(filter_name, lateral={"directional_sense": "curvature"}).lateral
    a, b = random_run(amplitude, 1500, seed=2, scale=0.5), random_run(curvature, 1500, seed=2, scale=0.5)
    assert min(float(np.min(s.amp[s.window_id >= 0])) for s, _ in a) > 0.1
    assert_same_run(a, b)


STATIC_DORSAL = {"window_travel": False, "temporal_frequency_rad_s": 0.0}


def two_window_push(plane, first, last, until):
    """A generalized force on the head window (first) and the tail window (last) until `until` [s]."""

    def force_of(state, t):
        force = np.zeros(plane.slots)
        if t < until:
            force[state.window_id == plane.c] = first  # static tile 0 (head) has id c
            force[state.window_id == 0] = last  # tile n0 - 1 (tail)
        return force

    return force_of


def test_the_curvature_sense_at_a_zero_rate_or_a_zero_amplitude():
    """A A' = 0 is neither growth nor shrinkage of |A|: PDC keeps a zero rate (and any rate at
    A = 0), NDC blocks them (none at A = 0); an NDC amplitude leaving A = 0 is not a crossing."""
    p = Law.of(make("NDC", lateral={"directional_sense": "curvature"})).record[0]
    assert law.directional_filter(p, MODE_PDC, 0.3, 0.0) == 0.0 and law.directional_filter(p, MODE_PDC, 0.0, 0.7) == 0.7
    assert law.directional_filter(p, MODE_NDC, 0.3, 0.0) == 0.0 and law.directional_filter(p, MODE_NDC, 0.0, -0.7) == 0.0
    assert law.directional_filter(p, MODE_NDC, 0.3, -0.7) == -0.7  # |A| shrinks: kept
    a, v = law.integrate(p, MODE_NDC, 0.0, 0.6, DT)  # from A = 0: no sign change, no stop
    assert (a, v) == (DT * 0.6, 0.6)
    a, v = law.integrate(p, MODE_NDC, 0.01, -1.2, DT)  # through zero (0.01 - 0.02): stopped at 0
    assert (a, v) == (0.0, 0.0)


def test_dorsal_pdc_by_curvature_bends_either_way_and_holds():
    """Dorsal plane (A0 = 0), PDC: push the head window down (-2 N m) and the tail window up
    (+2 N m) for 4 s, then release for 4 s. By amplitude the head window cannot leave 0; by
    curvature it bends to -F/K and holds its bend as the tail window does."""
    results = {}
    for sense in ("amplitude", "curvature"):
        plane = make("PDC", dorsal={**STATIC_DORSAL, "directional_sense": sense}).dorsal
        _, trace = run(one_plane(plane, DT), 8.0, two_window_push(plane, -2.0, +2.0, until=4.0))
        head, tail = plane.c, 0
        results[sense] = [(t, float(s.amp[s.window_id == head][0]), float(s.amp[s.window_id == tail][0])) for t, s in trace]
    f_over_k = 2.0 / 20.0  # dorsal K = 20 N m/rad
    amp_sense, curv_sense = np.array(results["amplitude"]), np.array(results["curvature"])
    assert np.all(amp_sense[:, 1] == 0.0)  # head: every negative rate filtered out
    assert curv_sense[239, 1] == pytest.approx(-f_over_k, rel=0.02)  # t = 4 s
    assert curv_sense[-1, 1] == curv_sense[239, 1]  # held after the release
    np.testing.assert_array_equal(amp_sense[:, 2], curv_sense[:, 2])  # tail: A >= 0, the same
    assert amp_sense[-1, 2] == amp_sense[239, 2] == pytest.approx(f_over_k, rel=0.02)


def test_dorsal_ndc_by_curvature_unbends_to_zero_and_stops():
    """Bend the head window to -0.1 rad under NC (-2 N m, 4 s), then NDC with +4 N m for 4 s.
    By amplitude NDC holds -0.1 (A may only fall); by curvature |A| shrinks to exactly 0 and
    stays there, though the push alone would bend it to +0.2 rad."""
    finals = {}
    for sense in ("amplitude", "curvature"):
        nc = make("NC", dorsal={**STATIC_DORSAL, "directional_sense": sense}).dorsal
        nc_ctl = one_plane(nc, DT)
        state, _ = run(nc_ctl, 4.0, two_window_push(nc, -2.0, 0.0, until=4.0))
        got = fields(nc_ctl, state)
        bent = float(got.amp[got.window_id == nc.c][0])
        ndc = dataclasses.replace(nc, filter=FILTER_CODES["NDC"])
        state, trace = run(one_plane(ndc, DT), 4.0, two_window_push(ndc, +4.0, 0.0, until=8.0), state, t0=4.0)
        finals[sense] = (bent, [float(s.amp[s.window_id == nc.c][0]) for _, s in trace])
    bent, amp_sense = finals["amplitude"]
    assert bent == pytest.approx(-0.1, rel=0.02)
    assert all(a == bent for a in amp_sense)
    bent, curv_sense = finals["curvature"]
    assert curv_sense[-1] == 0.0 and all(-0.1 < a <= 0.0 for a in curv_sense)
    assert curv_sense[30] > bent + 0.02  # it did unbend


# -------------------------------------------------------------------------- mode_nominal ---
def pdc_episodes(trace, slot):
    """[(start, end)] times of the PDC episodes of one slot."""
    modes = [(t, int(s.mode[slot])) for t, s in trace]
    out, start = [], None
    for t, m in modes:
        if m == MODE_PDC and start is None:
            start = t
        elif m != MODE_PDC and start is not None:
            out.append((start, t))
            start = None
    return out + ([(start, None)] if start is not None else [])


def test_threshold_nominal_bounds_a_pdc_episode():
    """Static windows, DS, a constant -3 N m on the head window for 30 s: the amplitude settles
    at A = A0 - 3/6 = 0.128 rad. Against A0 the absition keeps falling after it crosses the
    lower threshold, so PDC never ends. Against the lower threshold (-1.257 taken as rad) it
    climbs back to 0 in 1.257 / (A + 1.257) = 0.91 s, then NC falls again at 0.5 rad s per
    second for 1.257 / 0.5 = 2.5 s: episodes of 0.91 s every 3.4 s."""
    push = lambda plane: (lambda state, t: np.where(state.window_id == plane.c, -3.0, 0.0))
    fixed = make("DS", lateral={"window_travel": False}).lateral
    thresh = make("DS", lateral={"window_travel": False, "mode_nominal": "threshold"}).lateral
    fixed_ctl = one_plane(fixed, DT)
    slot = int(np.flatnonzero(fields(fixed_ctl, fixed_ctl.init()).window_id == fixed.c)[0])
    _, trace_f = run(fixed_ctl, 30.0, push(fixed))
    _, trace_t = run(one_plane(thresh, DT), 30.0, push(thresh))
    episodes = pdc_episodes(trace_f, slot)
    assert len(episodes) == 1 and episodes[0][1] is None
    assert trace_f[-1][1].absition[slot] < 5 * fixed.lower
    episodes = pdc_episodes(trace_t, slot)
    assert len(episodes) >= 7
    a_held = fixed.a0 - 3.0 / fixed.stiffness
    pdc_s = -thresh.lower / (a_held - thresh.lower)
    nc_s = thresh.lower / (a_held - thresh.a0)
    for (start, end), (next_start, _) in zip(episodes[1:-1], episodes[2:]):
        assert end - start == pytest.approx(pdc_s, abs=2 * DT)
        # the absition leaves PDC up to one step's increment (A - lower) dt above 0, which NC
        # takes (A - lower) / (A0 - A) = 2.8 steps to lose again, plus the latch's step
        assert next_start - end == pytest.approx(nc_s, abs=4 * DT)
    # the other windows never leave NC
    others = [k for k in range(thresh.slots) if k != slot]
    assert all(np.all(s.mode[others] == MODE_NC) for _, s in trace_t)


@pytest.mark.parametrize("filter_name", ["NC", "PDC", "NDC"])
def test_threshold_nominal_changes_nothing_without_ds(filter_name):
    a = random_run(make(filter_name).lateral, 1000, seed=3)
    b = random_run(make(filter_name, lateral={"mode_nominal": "threshold"}).lateral, 1000, seed=3)
    assert_same_run(a, b)


# ------------------------------------------------------------------------ config and hash ---
@pytest.mark.parametrize(
    "field, value", [("absition_scope", "regions"), ("directional_sense", "angle"), ("mode_nominal", "latched")]
)
def test_unknown_option_values_are_rejected(field, value):
    with pytest.raises(ValidationError, match=field):
        PlaneConfig(**{field: value})


@pytest.mark.parametrize(
    "plane, field, value",
    [("lateral", "absition_scope", "region"), ("dorsal", "directional_sense", "curvature"), ("lateral", "mode_nominal", "threshold")],
)
def test_options_enter_the_trial_hash(plane, field, value):
    base = ExperimentConfig()
    changed = base.model_copy(
        update={"controller": base.controller.model_copy(update={plane: getattr(base.controller, plane).model_copy(update={field: value})})}
    )
    spec = TrialSpec("DS_p00_r00", "DS", 0, 0, False)
    assert config_hash(base, spec) != config_hash(changed, spec)
    assert "controller" not in HASH_EXCLUDE
