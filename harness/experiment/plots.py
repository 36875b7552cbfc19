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
    names = list(summary["controllers"])
    fig_width = max(3.6, 1.6 + 1.4 * len(names) * (len(poses) + 1) / 6)
    fig, ax = plt.subplots(figsize=(fig_width, 3.6))
    width = 0.8 / (len(poses) + 1)
    for i, name in enumerate(names):
        s = summary["controllers"][name]
        for j, p in enumerate(poses):
            ax.bar(
                i + (j - len(poses) / 2) * width, s["per_pose"][p], width * 0.9, color="black",
                yerr=_trial_std(rows, name, p), capsize=3, ecolor="grey",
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
        + textwrap.wrap("black = mean per pose, red = all trials; error bars +- std over trials", chars)
    )
    fig.suptitle(heading, fontsize=9)  # centred on the figure, not on the axes beside the label
    ax.axhline(0, color="grey", lw=0.5)
    fig.tight_layout()
    return fig


def _trial_std(rows: list[dict], controller: str, pose) -> float | None:
    """Standard deviation (ddof 1) of the ok trials' velocities of (controller, pose), None for
    fewer than 2 trials."""
    v = [
        float(r["velocity_bl_per_min"]) for r in rows
        if r["controller"] == controller and r["pose"] == pose and r["status"] == "ok"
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
