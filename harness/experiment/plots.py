"""Plots to set beside the paper's: Fig. 5 (velocity per pose and controller) and Fig. 6
(absitions of every window in both planes over time, thresholds, mode periods shaded)."""

from __future__ import annotations

import io
import math
import textwrap
from pathlib import Path

import numpy as np

from harness.core.atomic import atomic_write_bytes
from harness.core.names import MODE_NDC, MODE_PDC
from harness.sim.timeseries import TrialSeries

MODE_COLOURS = {MODE_PDC: "#2ca02c", MODE_NDC: "#d62728"}  # PDC green, NDC red (NC unshaded)


def pyplot():
    """matplotlib.pyplot on the Agg backend (imported on first use)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def save_png(fig, path: Path) -> None:
    """Write the figure as a PNG, atomically."""
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=110)
    atomic_write_bytes(path, buffer.getvalue())


TITLE_CHARS_PER_INCH = 11
"""Characters of a 9 pt title that fit in one inch of figure width, with a margin (a 9 pt
DejaVu Sans character is about 0.07 in wide) [1/in]."""


FOREST_FILE = "forest.png"
"""The forest plot of a run or sweep folder, beside its summary.md."""


def forest_plot(panels: list[tuple[str, list[tuple[str, float, float, float]]]], path: Path, title: str = "") -> None:
    """Differences with their 95 % intervals, one row each: panels of (title, [(label, mean, low,
    high)]) [body lengths per minute]. A row whose interval excludes zero is drawn red, the others
    grey; a row without an interval (too few pairs) is its mean alone."""
    plt = pyplot()
    panels = [panel for panel in panels if panel[1]]
    if not panels:
        return
    heights = [max(1.5, 0.3 * len(rows) + 0.9) for _, rows in panels]
    fig, axes = plt.subplots(len(panels), 1, figsize=(8.0, sum(heights)), gridspec_kw={"height_ratios": heights}, squeeze=False)
    for ax, (panel_title, rows) in zip(axes[:, 0], panels):
        y = np.arange(len(rows))[::-1]
        for yi, (_, mean, low, high) in zip(y, rows):
            bounded = math.isfinite(low) and math.isfinite(high)
            if bounded:
                ax.plot([low, high], [yi, yi], color="black", lw=1.5)
            clear = bounded and (low > 0 or high < 0)
            ax.plot([mean], [yi], "o", color="tab:red" if clear else "tab:gray")
        ax.axvline(0.0, color="0.5", lw=0.8, ls="--")
        ax.set_yticks(y, [r[0] for r in rows], fontsize=8)
        ax.set_title(panel_title, fontsize=9)
        ax.set_xlabel("difference [body lengths / min] with its 95 % interval", fontsize=8)
    if title:
        fig.suptitle(title, fontsize=9)
    fig.tight_layout()
    save_png(fig, path)
    plt.close(fig)


def velocity_plot(rows: list[dict], summary: dict, path: Path, title: str) -> None:
    """Paper Fig. 5 (see `velocity_figure`) saved as a PNG at path."""
    plt = pyplot()
    fig = velocity_figure(rows, summary, title)
    save_png(fig, path)
    plt.close(fig)


def velocity_figure(rows: list[dict], summary: dict, title: str):
    """Paper Fig. 5: per controller, a black bar per pose (mean of its repeats) and a red bar for
    the mean over all trials; error bars are the standard deviation over the trials of the bar
    (drawn where a bar has 2 or more trials). The title is wrapped to the figure's width."""
    plt = pyplot()
    poses = summary["poses"]
    level = summary.get("level", "pose")
    names = list(summary["controllers"])
    fig_width = max(3.6, 1.6 + 1.4 * len(names) * (len(poses) + 1) / 6)
    fig, ax = plt.subplots(figsize=(fig_width, 3.6))
    width = 0.8 / (len(poses) + 1)
    for i, name in enumerate(names):
        s = summary["controllers"][name]
        for j, p in enumerate(poses):
            ax.bar(
                i + (j - len(poses) / 2) * width, s["per_pose"][p], width * 0.9, color="black",
                yerr=_trial_std(rows, name, p, level), capsize=3, ecolor="grey",
            )  # fmt: skip
        ax.bar(
            i + (len(poses) / 2) * width, s["mean"], width * 0.9, color="#d62728",
            yerr=s["std"] if math.isfinite(s["std"]) else None, capsize=3,
        )  # fmt: skip
    ax.set_xticks(range(len(names)), names)
    ax.set_ylabel("velocity [body lengths / min]")
    chars = max(20, int(fig_width * TITLE_CHARS_PER_INCH))
    heading = "\n".join(
        textwrap.wrap(title, chars, break_on_hyphens=False)
        + textwrap.wrap(f"black = mean per {level}, red = all trials; error bars +- std over trials", chars)
    )
    fig.suptitle(heading, fontsize=9)  # centred on the figure, not on the axes beside the label
    ax.axhline(0, color="grey", lw=0.5)
    fig.tight_layout()
    return fig


def _trial_std(rows: list[dict], controller: str, pose, level: str = "pose") -> float | None:
    """Standard deviation (ddof 1) of the ok trials' velocities of (controller, pose), or of
    (controller, pile) with level "pile", None for fewer than 2 trials."""
    v = [
        float(r["velocity_bl_per_min"]) for r in rows
        if r["controller"] == controller and r.get(level, 0) == pose and r["status"] == "ok"
    ]  # fmt: skip
    return float(np.std(v, ddof=1)) if len(v) >= 2 else None


def _shade_modes(ax, t: np.ndarray, mode: np.ndarray) -> None:
    """Shade the time spans during which any window of the plane is in PDC or NDC."""
    for code, colour in MODE_COLOURS.items():
        active = (mode == code).any(axis=1)
        if not active.any():
            continue
        edges = np.flatnonzero(np.diff(np.concatenate([[0], active.astype(int), [0]])))
        for start, stop in zip(edges[::2], edges[1::2]):
            ax.axvspan(t[start], t[min(stop, len(t) - 1)], color=colour, alpha=0.15, lw=0)


def absition_plot(ts: TrialSeries, cfg, controller: str, path: Path, title: str = "") -> None:
    """Paper Fig. 6: absition of each window (followed by id) in the dorsal and lateral plane."""
    plt = pyplot()
    fig, axes = plt.subplots(2, 1, figsize=(8, 5), sharex=True)
    t = ts.t
    for ax, plane in zip(axes, ("dorsal", "lateral")):
        plane_cfg = getattr(cfg.controller, plane)
        series_of = ts.plane(plane)
        ids, absition, mode = series_of.window_id, series_of.absition, series_of.mode
        for wid in np.unique(ids[ids >= 0]):
            rows, cols = np.nonzero(ids == wid)
            series = np.full(len(t), np.nan)
            series[rows] = absition[rows, cols]
            ax.plot(t, series, lw=0.8, color=f"C{int(wid) % 10}")
        if plane_cfg.enabled and (plane_cfg.absition_thresholds_rad_s is not None or plane_cfg.nominal_amplitude_rad > 0):
            lower, upper = plane_cfg.thresholds()
            for value in (lower, upper):
                ax.axhline(value, color="black", ls="-.", lw=0.8)
        _shade_modes(ax, t, mode)
        ax.set_ylabel(f"{plane} absition [rad s]")
        ax.grid(alpha=0.3)
    axes[-1].set_xlabel("time [s]")
    axes[0].set_title(f"{title} ({controller}); shaded: PDC green, NDC red; one colour per window", fontsize=9)
    fig.tight_layout()
    save_png(fig, path)
    plt.close(fig)


def _excludes_zero(low: float, high: float) -> bool:
    return math.isfinite(low) and math.isfinite(high) and (low > 0 or high < 0)


def _axis_values(points: list[dict], key: str) -> list:
    """The distinct values of a swept key, in order of first appearance."""
    out: list = []
    for p in points:
        value = p["values"].get(key)
        if value not in out:
            out.append(value)
    return out


def _label(value) -> str:
    if isinstance(value, float) and value.is_integer():
        return str(int(value))
    return str(value)


def sweep_plot(points: list[dict], keys: list[str], path: Path, title: str) -> None:
    """The paired difference controller - reference per point of a sweep, one panel per
    controller: for one swept key a line with the 95 % intervals as error bars (filled markers:
    the interval excludes zero), for two a heat map of the mean difference (a star: the interval
    excludes zero). `points`: dicts with values {key: value}, controller, reference, diff_mean,
    diff_ci_low, diff_ci_high [BL/min]."""
    plt = pyplot()
    controllers = list(dict.fromkeys(p["controller"] for p in points))
    if not controllers:
        return
    reference = points[0]["reference"]
    fig, axes = plt.subplots(1, len(controllers), figsize=(5.2 * len(controllers), 4.2), squeeze=False)
    for ax, name in zip(axes[0], controllers):
        mine = [p for p in points if p["controller"] == name]
        if len(keys) == 1:
            _sweep_line(ax, mine, keys[0])
        else:
            _sweep_heat(fig, ax, mine, keys[0], keys[1])
        ax.set_title(f"{name} - {reference} [BL/min]", fontsize=9)
    fig.suptitle(f"{title}: paired difference per point\n(95 % intervals; marked: the interval excludes 0)", fontsize=9)
    fig.tight_layout()
    save_png(fig, path)
    plt.close(fig)


def _sweep_line(ax, points: list[dict], key: str) -> None:
    values = _axis_values(points, key)
    numeric = all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in values)
    order = sorted(values) if numeric else values
    x_of = {v: (float(v) if numeric else i) for i, v in enumerate(order)}
    points = sorted(points, key=lambda p: x_of[p["values"].get(key)])
    x = np.array([x_of[p["values"].get(key)] for p in points])
    y = np.array([p["diff_mean"] for p in points])
    low = np.array([p["diff_ci_low"] for p in points])
    high = np.array([p["diff_ci_high"] for p in points])
    ax.plot(x, y, color="C0", lw=1)
    ax.errorbar(x, y, yerr=[np.nan_to_num(y - low), np.nan_to_num(high - y)], fmt="none", ecolor="C0", capsize=3)
    marked = np.array([_excludes_zero(lo, hi) for lo, hi in zip(low, high)], dtype=bool)
    ax.scatter(x[marked], y[marked], color="C0", zorder=3, label="interval excludes 0")
    ax.scatter(x[~marked], y[~marked], facecolor="white", edgecolor="C0", zorder=3, label="interval holds 0")
    ax.axhline(0, color="grey", lw=0.6)
    if not numeric:
        ax.set_xticks(range(len(order)), [_label(v) for v in order])
    ax.set_xlabel(key, fontsize=8)
    ax.legend(fontsize=7)


def _sweep_heat(fig, ax, points: list[dict], row_key: str, col_key: str) -> None:
    rows, cols = _axis_values(points, row_key), _axis_values(points, col_key)
    grid = np.full((len(rows), len(cols)), np.nan)
    marks = []
    for p in points:
        i, j = rows.index(p["values"].get(row_key)), cols.index(p["values"].get(col_key))
        grid[i, j] = p["diff_mean"]
        marks.append((i, j, p["diff_mean"], _excludes_zero(p["diff_ci_low"], p["diff_ci_high"])))
    finite = grid[np.isfinite(grid)]
    limit = float(np.abs(finite).max()) if finite.size and np.abs(finite).max() > 0 else 1.0
    image = ax.imshow(grid, cmap="RdBu_r", vmin=-limit, vmax=limit, aspect="auto", origin="lower")
    fig.colorbar(image, ax=ax, shrink=0.85)
    for i, j, value, marked in marks:
        text = "n/a" if not math.isfinite(value) else f"{value:+.2f}" + (" *" if marked else "")
        ax.text(j, i, text, ha="center", va="center", fontsize=8, fontweight="bold" if marked else "normal")
    ax.set_xticks(range(len(cols)), [_label(v) for v in cols])
    ax.set_yticks(range(len(rows)), [_label(v) for v in rows])
    ax.set_xlabel(col_key, fontsize=8)
    ax.set_ylabel(row_key, fontsize=8)
