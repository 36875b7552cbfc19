"""The report's own plots of one trial, from its `timeseries.npz` and its world's recipe.

- `mode_timeline_plot`: per plane, time on x, window slot on y, colour = the window's mode
  (NC grey, PDC green, NDC red, the colours of the absition plot), empty slots blank.
- `path_plot`: the robot's path (the centroid's x, y) over a top view of the world around it:
  rock footprints (convex hull of each rock's posed hull vertices, projected on the ground) and
  pegs as circles.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from scipy.spatial import ConvexHull
from scipy.spatial.transform import Rotation

from harness.core.names import EMPTY_SLOT, MODE_NAMES, MODE_NC, MODE_NDC, MODE_PDC, PLANES
from harness.experiment.plots import MODE_COLOURS, pyplot, save_png
from harness.worlds import WorldRecipe

MODE_COLOURS_ALL = {MODE_NC: "#b8b8b8", MODE_PDC: MODE_COLOURS[MODE_PDC], MODE_NDC: MODE_COLOURS[MODE_NDC]}
"""Fill colour per mode code in the timeline (NC light grey; PDC and NDC as in the absition plot)."""
PATH_MARGIN_M = 0.6
"""The top view shows the path's bounding box grown by this much on every side [m]."""
ROCK_FACE = "#8c7b6b"
PEG_FACE = "#5f6b7a"


def mode_timeline_plot(t: np.ndarray, modes: dict[str, np.ndarray], path: Path, title: str = "") -> None:
    """t (T,) [s]; modes: plane -> (T, slots) int mode codes (-1 empty slot). One row per plane."""
    plt = pyplot()
    from matplotlib.colors import ListedColormap
    from matplotlib.patches import Patch

    planes = [p for p in PLANES if p in modes]
    fig, axes = plt.subplots(len(planes), 1, figsize=(8, 1.0 + 1.1 * len(planes)), sharex=True, squeeze=False)
    codes = sorted(MODE_COLOURS_ALL)
    cmap = ListedColormap([MODE_COLOURS_ALL[c] for c in codes]).with_extremes(bad=(0.0, 0.0, 0.0, 0.0))
    t = np.asarray(t, dtype=float)
    t_end = t[-1] + (t[-1] - t[-2] if len(t) > 1 else 1.0)
    for ax, plane in zip(axes[:, 0], planes):
        mode = np.asarray(modes[plane])
        slots = mode.shape[1] if mode.ndim == 2 else 0
        image = np.ma.masked_equal(mode.T.astype(float), EMPTY_SLOT) if slots else np.ma.masked_all((1, len(t)))
        ax.imshow(
            image, cmap=cmap, vmin=min(codes) - 0.5, vmax=max(codes) + 0.5, aspect="auto",
            interpolation="nearest", origin="lower", extent=(t[0], t_end, -0.5, max(slots, 1) - 0.5),
        )  # fmt: skip
        ax.set_ylabel(f"{plane}\nslot", fontsize=8)
        ax.set_yticks(range(max(slots, 1)))
        ax.tick_params(labelsize=7)
    axes[-1, 0].set_xlabel("time [s]")
    handles = [Patch(color=MODE_COLOURS_ALL[c], label=MODE_NAMES[c]) for c in codes]
    handles.append(Patch(facecolor="white", edgecolor="#999999", label="empty slot"))
    axes[0, 0].legend(handles=handles, ncol=4, fontsize=7, loc="lower right", bbox_to_anchor=(1.0, 1.0), frameon=False)
    axes[0, 0].set_title(f"{title} window modes", fontsize=9, loc="left")
    fig.tight_layout()
    save_png(fig, path)
    plt.close(fig)


def rock_footprints(vertices: list[np.ndarray], positions: np.ndarray, orientations: np.ndarray) -> list[np.ndarray]:
    """Per rock, the (k, 2) polygon [m] of its footprint: the convex hull of its (n_v, 3) hull
    vertices [m] posed at its position (3,) [m] and quaternion (x, y, z, w), projected on the ground."""
    out = []
    for rock, position, orientation in zip(vertices, positions, orientations):
        xy = (Rotation.from_quat(orientation).apply(rock) + position)[:, :2]
        out.append(xy[ConvexHull(xy).vertices])
    return out


def _view_box(xy: np.ndarray, margin_m: float) -> tuple[float, float, float, float]:
    """(x0, x1, y0, y1) [m]: the square around the path's bounding box, grown by margin_m."""
    lo, hi = xy.min(axis=0), xy.max(axis=0)
    centre, half = (lo + hi) / 2, max(float((hi - lo).max()) / 2, 0.05) + margin_m
    return centre[0] - half, centre[0] + half, centre[1] - half, centre[1] + half


def path_plot(centroid_xy: np.ndarray, recipe: WorldRecipe | None, path: Path, title: str = "") -> None:
    """centroid_xy (T, 2) [m]: the path; recipe: the world (None: ground only). Only what lies
    within PATH_MARGIN_M of the path's bounding box is drawn."""
    plt = pyplot()
    from matplotlib.collections import EllipseCollection, PolyCollection

    xy = np.asarray(centroid_xy, dtype=float)
    x0, x1, y0, y1 = _view_box(xy, PATH_MARGIN_M)
    fig, ax = plt.subplots(figsize=(5.2, 5.2))
    ax.set_facecolor("#efeae0")
    if recipe is not None and recipe.n_rocks:
        reach = float(max(np.ptp(v, axis=0).max() for v in recipe.rock_vertices))
        near = np.flatnonzero(
            (recipe.rock_positions[:, 0] > x0 - reach) & (recipe.rock_positions[:, 0] < x1 + reach)
            & (recipe.rock_positions[:, 1] > y0 - reach) & (recipe.rock_positions[:, 1] < y1 + reach)
        )  # fmt: skip
        near = near[np.argsort(recipe.rock_positions[near, 2])]  # higher rocks drawn on top
        polygons = rock_footprints(
            [recipe.rock_vertices[i] for i in near], recipe.rock_positions[near], recipe.rock_orientations[near]
        )
        colours = recipe.rock_colors[near, :3] if len(recipe.rock_colors) == recipe.n_rocks else ROCK_FACE
        ax.add_collection(PolyCollection(polygons, facecolors=colours, edgecolors="#3d342c", linewidths=0.4, alpha=0.9))
    if recipe is not None and len(recipe.peg_positions):
        pegs = recipe.peg_positions
        near = (pegs[:, 0] > x0 - 1) & (pegs[:, 0] < x1 + 1) & (pegs[:, 1] > y0 - 1) & (pegs[:, 1] < y1 + 1)
        d = np.full(int(near.sum()), recipe.peg_diameter_m)
        ax.add_collection(EllipseCollection(
            d, d, np.zeros_like(d), units="xy", offsets=pegs[near], offset_transform=ax.transData,
            facecolors=PEG_FACE, edgecolors="#2b3138", linewidths=0.4,
        ))  # fmt: skip
    ax.plot(xy[:, 0], xy[:, 1], color="#1f4e9c", lw=1.6, label="path of the geometric centre")
    ax.plot(*xy[0], "o", color="#1f4e9c", ms=6, label="start")
    ax.plot(*xy[-1], "X", color="#d62728", ms=8, label="end")
    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.grid(alpha=0.25)
    ax.legend(fontsize=7, loc="upper left", framealpha=0.8)
    ax.set_title(f"{title} path, top view", fontsize=9, loc="left")
    fig.tight_layout()
    save_png(fig, path)
    plt.close(fig)
