"""95 % intervals for the mean of nested paired differences: the methods the coverage study
compares (`results/statistics/coverage.py`, `results/statistics/COVERAGE.md`).

Data: `d` of shape (K, P, R), K piles x P poses x R repeats of paired differences (controller
minus reference, balanced). The statistic is the mean of all pairs (every pair weighs the same,
as the summary's `diff_mean`). The *top level* is the piles when K > 1 and the poses when K = 1:
the interval is for the mean over the pose population of that one pile when K = 1, and for the
mean over the pile population when K > 1 (an interval over one pile says nothing about other
piles).

Methods (`METHODS`):
- `percentile`: the summary's method, a multi-stage percentile bootstrap: piles with replacement
  (when K > 1), then poses within each drawn pile, then repeats within each drawn pose
  (`stats.two_stage_bootstrap` is this with K = 1);
- `t`: Student's t on the top-level means, n - 1 degrees of freedom (n = K or P);
- `studentized`: bootstrap-t over the top-level clusters: t* = (m* - m) / se*, se from the
  resampled cluster means; resamples whose clusters are all one (se* = 0) are dropped; not
  defined (NaN) with fewer than 3 clusters;
- `bca`: the bias-corrected and accelerated percentile interval of the top-level cluster
  bootstrap (acceleration from the jackknife over the clusters; Efron 1987); not defined (NaN)
  with fewer than 3 clusters;
- `signflip`: the randomization interval: every mu0 whose exact sign-flip test of the top-level
  means minus mu0 is not rejected at 5 % (two-sided, all 2^n sign patterns). With n <= 5 no
  pattern count can reject at 5 % (the smallest two-sided p is 2 / 2^n >= 1/16), so the interval
  is the whole line (returned as (-inf, inf)).
"""

from __future__ import annotations

import itertools
import math
from statistics import NormalDist
from typing import Callable

import numpy as np
from scipy import stats as sps

LEVEL = 0.95
METHODS = ("percentile", "t", "studentized", "bca", "signflip")


def top_means(d: np.ndarray) -> np.ndarray:
    """The top-level cluster means: per pile (K > 1) or per pose of the one pile (K = 1)."""
    return d.mean(axis=(1, 2)) if d.shape[0] > 1 else d[0].mean(axis=1)


def percentile(d: np.ndarray, rng: np.random.Generator, resamples: int) -> tuple[float, float]:
    k, p, r = d.shape
    piles = rng.integers(0, k, size=(resamples, k)) if k > 1 else np.zeros((resamples, 1), dtype=np.intp)
    poses = rng.integers(0, p, size=(resamples, piles.shape[1], p))
    repeats = rng.integers(0, r, size=(resamples, piles.shape[1], p, r))
    drawn = d[piles[:, :, None, None], poses[:, :, :, None], repeats]
    means = drawn.mean(axis=(1, 2, 3))
    low, high = np.percentile(means, [100 * (1 - LEVEL) / 2, 100 * (1 + LEVEL) / 2])
    return float(low), float(high)


def t_interval(d: np.ndarray, rng=None, resamples: int = 0) -> tuple[float, float]:
    m = top_means(d)
    n = m.size
    half = sps.t.ppf((1 + LEVEL) / 2, n - 1) * m.std(ddof=1) / math.sqrt(n)
    return float(m.mean() - half), float(m.mean() + half)


MIN_CLUSTERS = 3
"""Fewest top-level clusters for the cluster bootstraps (`studentized`, `bca`): with two, half the
resamples repeat one cluster and the rest are the sample itself or its mirror."""


def studentized(d: np.ndarray, rng: np.random.Generator, resamples: int) -> tuple[float, float]:
    m = top_means(d)
    n = m.size
    if n < MIN_CLUSTERS:
        return math.nan, math.nan
    mean, se = m.mean(), m.std(ddof=1) / math.sqrt(n)
    drawn = m[rng.integers(0, n, size=(resamples, n))]
    se_star = drawn.std(axis=1, ddof=1) / math.sqrt(n)
    keep = se_star > 0
    t_star = (drawn.mean(axis=1)[keep] - mean) / se_star[keep]
    lo_q, hi_q = np.percentile(t_star, [100 * (1 - LEVEL) / 2, 100 * (1 + LEVEL) / 2])
    return float(mean - hi_q * se), float(mean - lo_q * se)


def bca(d: np.ndarray, rng: np.random.Generator, resamples: int) -> tuple[float, float]:
    m = top_means(d)
    n = m.size
    if n < MIN_CLUSTERS:
        return math.nan, math.nan
    mean = m.mean()
    boot = m[rng.integers(0, n, size=(resamples, n))].mean(axis=1)
    normal = NormalDist()
    below = np.mean(boot < mean) + 0.5 * np.mean(boot == mean)
    z0 = normal.inv_cdf(min(max(below, 1.0 / resamples), 1 - 1.0 / resamples))
    jack = (m.sum() - m) / (n - 1)
    dev = jack.mean() - jack
    denominator = 6.0 * (np.sum(dev**2) ** 1.5)
    a = float(np.sum(dev**3) / denominator) if denominator > 0 else 0.0
    out = []
    for alpha in ((1 - LEVEL) / 2, (1 + LEVEL) / 2):
        z = normal.inv_cdf(alpha)
        adjusted = normal.cdf(z0 + (z0 + z) / (1 - a * (z0 + z)))
        out.append(float(np.percentile(boot, 100 * adjusted)))
    return out[0], out[1]


def _signs(n: int) -> np.ndarray:
    return np.array(list(itertools.product((1.0, -1.0), repeat=n)))  # (2^n, n)


def signflip(d: np.ndarray, rng=None, resamples: int = 0) -> tuple[float, float]:
    m = top_means(d)
    n = m.size
    if 2.0 / 2**n > 1 - LEVEL:
        return -math.inf, math.inf
    signs = _signs(n)

    def accepted(mu0: float) -> bool:
        x = m - mu0
        observed = abs(x.mean())
        flipped = np.abs((signs * x).mean(axis=1))
        return np.mean(flipped >= observed - 1e-12) > 1 - LEVEL

    centre = float(m.mean())
    span = float(m.max() - m.min()) + 1e-9
    bounds = []
    for direction in (-1.0, 1.0):
        inside, outside = centre, centre + direction * span
        while accepted(outside):
            outside += direction * span
        for _ in range(50):
            mid = 0.5 * (inside + outside)
            inside, outside = (mid, outside) if accepted(mid) else (inside, mid)
        bounds.append(inside)
    return bounds[0], bounds[1]


FUNCTIONS: dict[str, Callable[[np.ndarray, np.random.Generator, int], tuple[float, float]]] = {
    "percentile": percentile, "t": t_interval, "studentized": studentized, "bca": bca, "signflip": signflip,
}  # fmt: skip
