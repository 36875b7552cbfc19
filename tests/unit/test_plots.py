"""The Fig. 5 plot: the title fits the figure, error bars wherever a bar has 2 or more trials."""

from __future__ import annotations

from harness.experiment.plots import velocity_figure
from harness.experiment.tables import summarize


def _rows(per_controller: dict[str, list[float]], poses: int = 1) -> list[dict]:
    return [
        dict(controller=c, pose=k % poses, repeat=k // poses, status="ok", velocity_bl_per_min=v)
        for c, values in per_controller.items()
        for k, v in enumerate(values)
    ]


def _errorbars(ax) -> int:
    return sum(1 for c in ax.containers if getattr(c, "errorbar", None) is not None)


def test_one_pose_two_controllers_title_fits_and_bars_have_errors():
    import matplotlib.pyplot as plt

    rows = _rows({"NC": [1.0, 1.4], "DS": [2.0, 2.3]})
    fig = velocity_figure(rows, summarize(rows), "rock_pile_two_controllers_one_pose_experiment")
    fig.canvas.draw()
    ax = fig.axes[0]
    title = fig._suptitle.get_window_extent(fig.canvas.get_renderer())
    frame = fig.bbox
    assert frame.x0 <= title.x0 and title.x1 <= frame.x1 and title.y1 <= frame.y1
    assert _errorbars(ax) == 4  # per-pose (2 trials each) and all-trial bars of both controllers
    plt.close(fig)


def test_single_trials_have_no_error_bars():
    import matplotlib.pyplot as plt

    rows = _rows({"NC": [1.0], "DS": [2.0]})
    fig = velocity_figure(rows, summarize(rows), "x")
    assert _errorbars(fig.axes[0]) == 0
    plt.close(fig)
