"""What a trial's numbers are: scoring, mode statistics and the stability check, simulator-free.

Every number that reaches `trial.json`, `trials.csv` and the tables is computed here from plain
arrays and the config, so each can be tested by value without PyBullet.
"""

from __future__ import annotations

import math

import numpy as np

from harness.config.schema import ExperimentConfig
from harness.core.names import MODE_NAMES, PLANES
from harness.sim.timeseries import TrialSeries

PYBULLET_JOINT_SPEED_CLAMP = 100.0
"""PyBullet clamps joint speeds at 100 rad/s; a joint near it means the simulation blew up."""
JOINT_SPEED_FAILURE = 0.9 * PYBULLET_JOINT_SPEED_CLAMP
LAUNCH_HARD_FACTOR = 4.0
JOINT_LIMIT_TOLERANCE_RAD = 0.2
"""A joint this far beyond its range went through its mechanical stop: the solver gave way."""

TRIAL_METRICS = (
    "sim_s", "displacement_m", "displacement_bl", "velocity_bl_per_min", "path_length_m", "wall_s", "real_time_factor",
)  # fmt: skip
"""Metrics of every trial (see `score`); the per-plane mode statistics follow (`mode_metric_names`)."""


def mode_metric_names(plane: str) -> list[str]:
    return [f"{plane}_frac_{name.lower()}" for name in MODE_NAMES] + [f"{plane}_switches"]


METRIC_NAMES = TRIAL_METRICS + tuple(name for plane in PLANES for name in mode_metric_names(plane))


def check_stability(
    q: np.ndarray, qd: np.ndarray, centres: np.ndarray, speeds: np.ndarray, cfg: ExperimentConfig, fast_for_s: float = 0.0
) -> str | None:
    """Reason the state is unstable, or None. Reused by tests and the trial loop.

    `fast_for_s`: how long the fastest link has been above max_link_speed_m_s without a break.
    Single-step contact impulses between capsules and rock meshes reach ~5 m/s for one control
    step without moving the robot (its centroid moves < 1 mm then); a link launched away stays
    fast, so the test is speed over the limit for launch_window_s, or 4x the limit at once.
    """
    # One reduction per array (this runs at every control step): a NaN anywhere propagates into
    # the maxima and the sum, which are then not finite.
    qmax = float(np.abs(q).max())
    fastest = float(np.abs(qd).max())
    if not (math.isfinite(qmax) and math.isfinite(fastest) and math.isfinite(float(centres.sum()))):
        return "NaN in the robot's state"
    beyond = qmax - cfg.snake.joint_limit_rad
    if beyond > JOINT_LIMIT_TOLERANCE_RAD:
        return f"joint through its limit by {beyond:.2f} rad (> {JOINT_LIMIT_TOLERANCE_RAD} rad)"
    if fastest >= JOINT_SPEED_FAILURE:
        return f"joint speed at PyBullet's clamp ({fastest:.1f} rad/s)"
    top = float(speeds.max())
    limit = cfg.trial.max_link_speed_m_s
    if top > LAUNCH_HARD_FACTOR * limit:
        return f"link launched at {top:.2f} m/s (> {LAUNCH_HARD_FACTOR:g} x trial.max_link_speed_m_s = {limit})"
    if top > limit and fast_for_s >= cfg.trial.launch_window_s - 1e-9:
        return f"link launched: above trial.max_link_speed_m_s = {limit} m/s for {fast_for_s:.2f} s"
    xy = centres[:, :2]
    farthest = math.sqrt(float((xy * xy).sum(axis=1).max()))
    if farthest > cfg.world.extent_m or float(centres[:, 2].min()) < -1.0:
        return f"robot out of the world (beyond world.extent_m = {cfg.world.extent_m} m)"
    return None


def score(ts: TrialSeries, cfg: ExperimentConfig, wall_s: float) -> dict:
    """Metrics of a (possibly shortened) trial from its time series.

    displacement: planar (x, y) distance of the geometric centre from its start; velocity in body
    lengths (`snake.length_m`, head and tail pieces included) per minute of simulated time; path
    length: the centre's planar path sampled once per simulated second, plus the last point.
    """
    t, centroid = ts.t, ts.centroid
    elapsed = float(t[-1] - t[0]) if len(t) > 1 else 0.0
    body = cfg.snake.length_m
    displacement = float(np.linalg.norm(centroid[-1, :2] - centroid[0, :2]))
    per_second = max(1, int(round(cfg.trial.control_rate_hz)))
    path_points = centroid[::per_second, :2]
    if len(path_points) == 0 or not np.array_equal(path_points[-1], centroid[-1, :2]):
        path_points = np.vstack([path_points, centroid[-1:, :2]])
    path = float(np.sum(np.linalg.norm(np.diff(path_points, axis=0), axis=1)))
    metrics = {
        "sim_s": elapsed,
        "displacement_m": displacement,
        "displacement_bl": displacement / body,
        "velocity_bl_per_min": displacement / body / (elapsed / 60.0) if elapsed > 0 else 0.0,
        "path_length_m": path,
        "wall_s": wall_s,
        "real_time_factor": elapsed / wall_s if wall_s > 0 else math.nan,
    }
    for plane in PLANES:
        series = ts.plane(plane)
        metrics.update(mode_statistics(series.mode, series.window_id, plane))
    return metrics


def mode_statistics(mode: np.ndarray, window_id: np.ndarray, plane: str) -> dict:
    """Fraction of window-time in each mode, and mode switches (same window, mode changed)."""
    alive = window_id >= 0
    total = int(alive.sum())
    out = {}
    for code, name in zip(range(len(MODE_NAMES)), mode_metric_names(plane)):
        out[name] = float(((mode == code) & alive).sum() / total) if total else 0.0
    same = (window_id[1:] == window_id[:-1]) & alive[1:] & alive[:-1]
    out[f"{plane}_switches"] = int(((mode[1:] != mode[:-1]) & same).sum())
    return out
