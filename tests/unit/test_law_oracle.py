"""The law (`harness.control.law.Law`, what trials run) against the oracle of its equations
(`tests/oracle.py`), on hand-built torques, for every filter, every reading of the paper's open
choices, static and travelling windows, planes with different window counts and a disabled
plane: window ids and modes identical at every step, amplitudes, rates, absitions, region
absitions and set-points equal to a relative 1e-9 (the oracle sums in another order and takes
`math.exp`). The comparison itself is `lawkit.compare`."""

from __future__ import annotations

import dataclasses
import sys
from pathlib import Path

import numpy as np
import pytest

from harness.control.law import Law

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from lawkit import CLOSE, OPTIONS, SHAPES, compare, make, torques  # noqa: E402
from oracle import NC, NDC, PDC  # noqa: E402
from oracle import Law as Oracle  # noqa: E402


@pytest.mark.parametrize("filter_name", ["NC", "PDC", "NDC", "DS"])
@pytest.mark.parametrize("option", sorted(OPTIONS))
def test_the_law_is_the_oracle_on_the_robot(filter_name, option):
    visited = compare(make(filter_name, option, "robot"), 600, seed=7)
    if filter_name == "DS":
        assert visited == {NC, PDC, NDC}, "the torques must drive DS through every mode"


@pytest.mark.parametrize("shape", sorted(set(SHAPES) - {"robot"}))
@pytest.mark.parametrize("option", ["default", "all"])
def test_the_law_is_the_oracle_on_other_shapes(shape, option):
    compare(make("DS", option, shape), 400, seed=11)


def test_the_oracle_is_not_the_law_when_an_equation_changes():
    # the check can fail: a stiffer admittance in the oracle alone breaks the agreement
    params = make("DS", "default", "robot")
    stiff = dataclasses.replace(params.lateral, stiffness=params.lateral.stiffness * 1.01)
    oracle = Oracle(params)
    oracle.planes[0].p = stiff
    fast = Law.of(params)
    state = fast.init()
    differs = False
    for tau in torques(60, params.n_joints, 3):
        state, theta = fast.step(state, tau)
        differs |= not np.allclose(theta, oracle.step(tau), **CLOSE)
    assert differs
