"""The interval methods of the coverage study on hand-made data (no simulator)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import stats as sps

from harness.experiment.intervals import FUNCTIONS, METHODS, signflip, t_interval, top_means


def _data(k: int, p: int, r: int, seed: int = 0, shift: float = 0.0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return shift + rng.normal(0, 0.05, (k, 1, 1)) + rng.normal(0, 0.1, (k, p, 1)) + rng.normal(0, 0.2, (k, p, r))


def test_top_level_is_the_piles_or_else_the_poses():
    d = _data(1, 5, 4)
    assert np.allclose(top_means(d), d[0].mean(axis=1))
    d = _data(3, 5, 4)
    assert np.allclose(top_means(d), d.mean(axis=(1, 2)))


def test_t_interval_is_students_on_the_top_means():
    d = _data(1, 6, 3, seed=2)
    m = d[0].mean(axis=1)
    half = sps.t.ppf(0.975, 5) * m.std(ddof=1) / math.sqrt(6)
    assert t_interval(d) == pytest.approx((m.mean() - half, m.mean() + half))


@pytest.mark.parametrize("method", METHODS)
def test_every_method_is_translation_equivariant_and_holds_the_mean(method):
    d = _data(1, 10, 4, seed=3)
    low, high = FUNCTIONS[method](d, np.random.default_rng(9), 2000)
    low2, high2 = FUNCTIONS[method](d + 0.3, np.random.default_rng(9), 2000)
    assert low <= d.mean() <= high
    assert low2 == pytest.approx(low + 0.3, abs=1e-9) and high2 == pytest.approx(high + 0.3, abs=1e-9)


def test_signflip_cannot_reject_with_five_clusters_and_is_exact_with_ten():
    assert signflip(_data(1, 5, 4)) == (-math.inf, math.inf)
    d = _data(1, 10, 2, seed=4)
    low, high = signflip(d)
    m = top_means(d)
    signs = np.array([[1 if (i >> j) & 1 else -1 for j in range(10)] for i in range(1024)])

    def p_value(mu0):
        x = m - mu0
        return np.mean(np.abs((signs * x).mean(axis=1)) >= abs(x.mean()) - 1e-12)

    assert p_value(low + 1e-6) > 0.05 and p_value(high - 1e-6) > 0.05
    assert p_value(low - 1e-3) <= 0.05 and p_value(high + 1e-3) <= 0.05


def test_the_percentile_bootstrap_with_one_pile_resamples_poses_then_repeats():
    d = np.zeros((1, 4, 3))
    d[0, 0] = 1.0  # one pose of four holds every nonzero pair: a resample's mean is k/4 for k poses drawn
    low, high = FUNCTIONS["percentile"](d, np.random.default_rng(1), 4000)
    assert low == 0.0 and high in (0.5, 0.75)


def test_cluster_bootstraps_are_not_defined_below_three_clusters():
    d = _data(2, 5, 4)
    for method in ("studentized", "bca"):
        low, high = FUNCTIONS[method](d, np.random.default_rng(1), 500)
        assert math.isnan(low) and math.isnan(high)
