"""The compiled law (`harness.control.compiled`, what trials run) against the oracle of its
equations (`tests/oracle.py`), on hand-built torques, for every filter, every reading of the
paper's open choices, static and travelling windows, planes with different window counts and a
disabled plane: window ids and modes identical at every step, amplitudes, rates, absitions,
region absitions and set-points equal to a relative 1e-9 (the oracle sums in another order and
takes `math.exp`)."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

from harness.control.compiled import CompiledLaw

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from oracle import NC, NDC, PDC, Law  # noqa: E402
from unit.test_compiled_law import OPTIONS, SHAPES, make, torques  # noqa: E402

CLOSE = {"rtol": 1e-9, "atol": 1e-12}


def compare(params, steps, seed, scale=1.0) -> set[int]:
    """Run both; returns the modes the windows visited."""
    fast, oracle = CompiledLaw.of(params), Law(params)
    state = fast.init()
    visited: set[int] = set()
    same_state(fast, state, oracle, "at t = 0", visited)
    for k, tau in enumerate(torques(steps, params.n_joints, seed, scale)):
        state, theta = fast.step(state, tau)
        want = oracle.step(tau)
        np.testing.assert_allclose(theta, want, err_msg=f"set-points at step {k}", **CLOSE)
        same_state(fast, state, oracle, f"at step {k}", visited)
    return visited


def same_state(fast, state, oracle, k: str, visited: set) -> None:
    """The compiled state's windows are the oracle's, id by id."""
    for p, plane in enumerate(oracle.planes):
        if not plane.p.enabled:
            continue
        view = state.plane(p, fast.slots[p])
        alive = view.window_id >= 0
        ids = view.window_id[alive].tolist()
        assert sorted(ids) == sorted(plane.windows), f"window ids {k}, plane {p}"
        assert view.next_id == plane.next_id
        for name, key in (("amp", "amp"), ("amp_rate", "rate"), ("absition", "absition")):
            np.testing.assert_allclose(
                getattr(view, name)[alive], [plane.windows[i][key] for i in ids], err_msg=f"{name} {k}, plane {p}", **CLOSE
            )
        assert view.mode[alive].tolist() == [plane.windows[i]["mode"] for i in ids], f"modes {k}, plane {p}"
        if plane.region_absition is not None:
            assert view.region_mode.tolist() == plane.region_mode
            np.testing.assert_allclose(view.region_absition, plane.region_absition, **CLOSE)
        visited.update(view.mode[alive].tolist())


@pytest.mark.parametrize("filter_name", ["NC", "PDC", "NDC", "DS"])
@pytest.mark.parametrize("option", sorted(OPTIONS))
def test_the_compiled_law_is_the_oracle_on_the_robot(filter_name, option):
    visited = compare(make(filter_name, option, "robot"), 600, seed=7)
    if filter_name == "DS":
        assert visited == {NC, PDC, NDC}, "the torques must drive DS through every mode"


@pytest.mark.parametrize("shape", sorted(set(SHAPES) - {"robot"}))
@pytest.mark.parametrize("option", ["default", "all"])
def test_the_compiled_law_is_the_oracle_on_other_shapes(shape, option):
    compare(make("DS", option, shape), 400, seed=11)


def test_the_oracle_is_not_the_law_when_an_equation_changes():
    # the check can fail: a stiffer admittance in the oracle alone breaks the agreement
    params = make("DS", "default", "robot")
    stiff = params.lateral.__class__(**{**params.lateral.__dict__, "stiffness": params.lateral.stiffness * 1.01})
    oracle = Law(params)
    oracle.planes[0].p = stiff
    fast = CompiledLaw.of(params)
    state = fast.init()
    differs = False
    for tau in torques(60, params.n_joints, 3):
        state, theta = fast.step(state, tau)
        differs |= not np.allclose(theta, oracle.step(tau), **CLOSE)
    assert differs
