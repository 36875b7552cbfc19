"""Helpers for the tests of the control law (`harness.control.law.Law`).

One plane built by hand is stepped through `Law` as the lateral plane on joints 0..J-1 (so tau
and theta are the plane's own (J,) vectors), the dorsal plane disabled and without joints
(`one_plane`); its state is row 0 of the law's records. And what tests/unit/test_law.py and
tests/unit/test_law_oracle.py share: the robot's configurations and torques (`make`, `torques`)
and the run of `Law` beside the oracle of its equations (tests/oracle.py, `compare`).

Nothing here computes the law: states are set and read through the records' fields, steps are
`Law.step`, weights and waves are `Law.shapes`; only `jacobian` multiplies the two (the law's
step 2), to build torques of a given generalized force (`force_torque`).
"""

from __future__ import annotations

import dataclasses
from types import SimpleNamespace

import numpy as np

from harness.config.schema import ControllerConfig, DorsalPlaneConfig, PlaneConfig, SnakeConfig
from harness.control.build import controller_params
from harness.control.law import Law, LawState
from harness.control.params import ControllerParams, PlaneParams
from oracle import Law as Oracle  # tests/oracle.py, beside this file

DT = 1.0 / 60.0


# ------------------------------------------------------------------------ one plane ---
def one_plane(p: PlaneParams, dt: float) -> Law:
    """The law of plane p alone: p as the lateral plane on joints 0..J-1, control period dt [s];
    the dorsal plane disabled, with no joints (its set-points never reach theta)."""
    n = len(p.s)
    dorsal = dataclasses.replace(p, enabled=False, s=np.zeros(0))
    params = ControllerParams(p, dorsal, np.arange(n), np.zeros(0, dtype=np.int64), n, dt)
    return Law.of(params)


def state_of(law: Law, t: float = 0.0, **values) -> LawState:
    """law.init() at time t [s] with the plane's window fields (amp, amp_rate, absition, mode)
    set to these values, broadcast over every one of its slots."""
    planes = law.init().planes.copy()
    n = law.slots[0]
    for name, value in values.items():
        planes[name][0, :n] = value
    return LawState(t, planes)


def step_at(law: Law, state: LawState, t: float, tau) -> tuple[LawState, np.ndarray]:
    """One step of the law from `state` taken at time t [s] (the law's dt), torques tau (J,) [N m]."""
    return law.step(LawState(t, state.planes), np.asarray(tau, dtype=float))


def fields(law: Law, state: LawState) -> SimpleNamespace:
    """The plane's fields over its slots (copies): window_id, amp, amp_rate, absition, mode,
    next_id, region_absition and region_mode (the regions it has)."""
    return SimpleNamespace(**state.plane(0, law.slots[0]))


def jacobian(law: Law, state: LawState, t: float) -> np.ndarray:
    """J[j, i] = w[j, i] wave_i (the law's step 2) of the plane at time t, shape (slots, J), from
    the law's own weights and wave (`Law.shapes`) for the state's windows as they are."""
    w, wave = law.shapes(state, 0, t)
    return w * wave[None, :]


def force_torque(law: Law, state: LawState, t: float, force: np.ndarray) -> np.ndarray:
    """Joint torques (J,) [N m] whose generalized force J tau on the plane's live windows at time
    t is `force` (slots,) [N m] (least norm)."""
    alive = state.window_id[0, : law.slots[0]] >= 0
    ja = jacobian(law, state, t)[alive]
    return ja.T @ np.linalg.lstsq(ja @ ja.T, np.asarray(force)[alive], rcond=None)[0]


# ---------------------------------------------------------------- robot configurations ---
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


def make(filter_name: str, option: str, shape: str, snake: SnakeConfig | None = None) -> ControllerParams:
    """The robot's controller under one reading (`OPTIONS`) and plane shape (`SHAPES`), friction
    offsets (0.02, -0.01) rad, dt = 1/60 s."""
    lat, dor = SHAPES[shape]
    controller = ControllerConfig(
        lateral=PlaneConfig(**{**OPTIONS[option], **lat}), dorsal=DorsalPlaneConfig(**{**OPTIONS[option], **dor})
    )
    return controller_params(snake or SnakeConfig(), controller, filter_name, DT, (0.02, -0.01))


def torques(steps: int, n: int, seed: int, scale: float = 1.0) -> np.ndarray:
    """Slowly varying torques with bursts, so DS windows leave and re-enter NC (steps, n) [N m]."""
    rng = np.random.default_rng(seed)
    t = np.arange(steps)[:, None] * DT
    slow = 1.5 * np.sin(0.4 * t + rng.uniform(0, 2 * np.pi, n)) + 0.8 * np.sin(1.3 * t + rng.uniform(0, 2 * np.pi, n))
    return 6.0 * scale * (slow + rng.normal(0.0, 0.5, (steps, n)))


# ------------------------------------------------------------------- against the oracle ---
CLOSE = {"rtol": 1e-9, "atol": 1e-12}
"""The oracle sums in another order and takes `math.exp` on other arguments' roundings."""


def compare(params: ControllerParams, steps: int, seed: int, scale: float = 1.0) -> set[int]:
    """Run `Law` and the oracle side by side on `torques`: set-points and every live window's
    state equal at every step (`same_state`); returns the modes the windows visited."""
    fast, oracle = Law.of(params), Oracle(params)
    state = fast.init()
    visited: set[int] = set()
    same_state(fast, state, oracle, "at t = 0", visited)
    for k, tau in enumerate(torques(steps, params.n_joints, seed, scale)):
        state, theta = fast.step(state, tau)
        want = oracle.step(tau)
        np.testing.assert_allclose(theta, want, err_msg=f"set-points at step {k}", **CLOSE)
        same_state(fast, state, oracle, f"at step {k}", visited)
    return visited


def same_state(fast: Law, state: LawState, oracle: Oracle, k: str, visited: set) -> None:
    """The law's state's windows are the oracle's, id by id: ids and modes identical, amplitudes,
    rates, absitions and region absitions to `CLOSE`."""
    for p, plane in enumerate(oracle.planes):
        if not plane.p.enabled:
            continue
        view = state.plane(p, fast.slots[p])
        alive = view["window_id"] >= 0
        ids = view["window_id"][alive].tolist()
        assert sorted(ids) == sorted(plane.windows), f"window ids {k}, plane {p}"
        assert view["next_id"] == plane.next_id
        for name, key in (("amp", "amp"), ("amp_rate", "rate"), ("absition", "absition")):
            np.testing.assert_allclose(
                view[name][alive], [plane.windows[i][key] for i in ids], err_msg=f"{name} {k}, plane {p}", **CLOSE
            )
        assert view["mode"][alive].tolist() == [plane.windows[i]["mode"] for i in ids], f"modes {k}, plane {p}"
        if plane.region_absition is not None:
            assert view["region_mode"].tolist() == plane.region_mode
            np.testing.assert_allclose(view["region_absition"], plane.region_absition, **CLOSE)
        else:
            assert len(view["region_mode"]) == 0 and len(view["region_absition"]) == 0
        visited.update(view["mode"][alive].tolist())
