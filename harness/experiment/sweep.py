"""`harness sweep`: every trial of every point of a sweep through one executor, and its tables.

Layout of a sweep folder (results/<sweep>/ or --out):

    sweep.resolved.yaml     the sweep as resolved: file, base path, set, grid, zip, swept keys,
                            and every point's id and values
    manifest.json           git commit, versions, host, times, counts, executor
                            (manifest.shard-I-of-N.json for one shard)
    points.csv              one row per point and controller: point_id, one column per swept key,
                            controller, mean, std, pose_spread, trials ok/failed, and the paired
                            comparison with the reference controller (tables.PAIRED_COLUMNS)
    trials.csv              every trial of every point: point_id, the swept keys, then the
                            columns of a run's trials.csv
    summary.md              the points table, the method note, and where the paired interval of
                            each controller against the reference lies wholly above zero
    sweep_diff.png          for one swept key a line plot, for two a heat map, of the paired
                            difference controller - reference per point (a panel per controller)
    points/<point_id>/      a normal run folder of the point (`harness table`, `harness render`)

All (point, trial) jobs of the sweep (or of its shard: the I-th of N slices of the list of every
point's planned trials, points in order) go to one executor, so the workers stay busy across
point boundaries. Resume is per trial, by its config hash, as in `harness run`. The sweep tables
are built from the points' `trials.csv`, so `harness table DIR` rebuilds them from whatever
trials are there (a sweep folder is recognised by its `sweep.resolved.yaml`).
"""

from __future__ import annotations

import csv
import io
import json
import logging
import math
from pathlib import Path
from typing import Any

import yaml

from harness.config.load import load_experiment
from harness.core.atomic import atomic_write_text
from harness.core.errors import HarnessError
from harness.experiment.batch import PointRun, run_points
from harness.experiment.lock import folder_exclusive
from harness.experiment.plan import Shard
from harness.experiment.plots import FOREST_FILE, forest_plot, sweep_plot
from harness.experiment.stats import METHOD_NOTE, PILES_METHOD_NOTE
from harness.experiment.sweep_spec import Sweep
from harness.experiment.tables import (
    PAIRED_COLUMNS,
    PILES_T_NOTE,
    T_NOTE,
    trial_columns,
    paired_cells,
    paired_markdown_cells,
    write_tables,
)

log = logging.getLogger(__name__)

SWEEP_FILE = "sweep.resolved.yaml"
POINT_COLUMNS = ["controller", "mean", "std", "pose_spread", "n_ok", "n_failed"]
"""points.csv columns after point_id and the swept keys, before the PAIRED_COLUMNS."""
PLOT_FILE = "sweep_diff.png"


def point_dir(out_dir: Path, point_id: str) -> Path:
    return Path(out_dir) / "points" / point_id


def resolved_sweep(sweep: Sweep) -> dict:
    """What sweep.resolved.yaml holds."""
    return {
        "name": sweep.name,
        "file": str(sweep.path.resolve()),
        "base": str(sweep.base.resolve()),
        "set": sweep.fixed,
        "grid": sweep.grid,
        "zip": sweep.zipped,
        "keys": list(sweep.keys),
        "points": [{"id": p.point_id, "values": p.values} for p in sweep.points],
    }


def resolved_sweep_text(sweep: Sweep) -> str:
    body = yaml.safe_dump(resolved_sweep(sweep), sort_keys=False, default_flow_style=None, width=100)
    return "# harness resolved sweep: the sweep file as run, and the id of every point.\n" + body


def read_resolved_sweep(out_dir: Path) -> dict:
    path = Path(out_dir) / SWEEP_FILE
    try:
        data = yaml.safe_load(path.read_text(encoding="utf-8"))
    except (OSError, yaml.YAMLError) as exc:
        raise HarnessError(f"{path}: cannot read the resolved sweep ({exc})") from exc
    if not isinstance(data, dict) or not isinstance(data.get("points"), list) or not isinstance(data.get("keys"), list):
        raise HarnessError(f"{path}: not a resolved sweep (needs keys and points)")
    return data


# ------------------------------------------------------------------------------------ run ---
def run_sweep(
    sweep: Sweep,
    out_dir: Path,
    workers: int | None = None,
    video: bool = True,
    fresh: bool = False,
    cache_dir: Path | None = None,
    plots: bool = True,
    executor: str = "local",
    ray_address: str | None = None,
    shard: Shard | None = None,
    executor_instance=None,
) -> int:
    """Run every trial of every point (or of one shard) into out_dir, then write the point and
    sweep tables: `batch.run_points` over the points, with the sweep's resolved file and
    manifest. `executor_instance`, when given, is used (and left open) instead of making one
    from `executor`. Returns 0 when every trial in the tables is ok, else 1."""
    out_dir = Path(out_dir)
    points = [PointRun(point.point_id, point.config, point_dir(out_dir, point.point_id)) for point in sweep.points]

    def manifest(common: dict, planned: int, skipped: int, to_run: int) -> dict:
        return {
            "sweep": sweep.name, **common, "points": len(sweep.points),
            "trials": {"planned": planned, "skipped_finished": skipped, "to_run": to_run},
        }  # fmt: skip

    def tables() -> dict:
        with folder_exclusive(out_dir):
            return write_sweep_tables(out_dir)

    return run_points(
        points, out_dir, tables, top_manifest=manifest,
        before_jobs=lambda: atomic_write_text(out_dir / SWEEP_FILE, resolved_sweep_text(sweep)),
        workers=workers, video=video, fresh=fresh, cache_dir=cache_dir, plots=plots, executor=executor,
        ray_address=ray_address, shard=shard, executor_instance=executor_instance,
    )  # fmt: skip


# --------------------------------------------------------------------------------- tables ---
def value_cell(value: Any) -> str:
    """A swept value as a table cell: numbers as Python writes them, text as is, else JSON."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (int, float, str)):
        return repr(value) if isinstance(value, float) else str(value)
    return json.dumps(value, separators=(",", ":"))


def _csv_text(header: list[str], rows: list[list]) -> str:
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(header)
    writer.writerows(rows)
    return buffer.getvalue()


def _cell(value: Any) -> str:
    if value is None:
        return ""
    if isinstance(value, float):
        return repr(value) if math.isfinite(value) else str(value)
    return str(value)


def _two(value: float) -> str:
    return f"{value:.2f}" if math.isfinite(value) else "n/a"


def excludes_zero_above(comparison) -> bool:
    return comparison is not None and math.isfinite(comparison.diff_ci_low) and comparison.diff_ci_low > 0


def write_sweep_tables(out_dir: Path, plot: bool = True) -> dict:
    """Rebuild every point's tables (from its trial records, or its trials.csv alone), then the
    sweep's points.csv, trials.csv, summary.md and plot. Points without any trial yet are left
    out. Returns {"markdown", "counts", "point_counts", "failed"}."""
    out_dir = Path(out_dir)
    resolved = read_resolved_sweep(out_dir)
    keys = [str(k) for k in resolved["keys"]]
    point_rows, trial_rows, failed, point_counts = [], [], [], {}
    for point in resolved["points"]:
        point_id, values = str(point["id"]), point.get("values") or {}
        folder = point_dir(out_dir, point_id)
        if not (folder / "trials").is_dir() and not (folder / "trials.csv").exists():
            continue
        config_path = folder / "config.resolved.yaml"
        cfg = load_experiment(config_path) if config_path.exists() else None
        try:
            table = write_tables(folder, cfg, plot=plot)
        except HarnessError:  # a point folder with no finished trial yet
            continue
        point_counts[point_id] = table["counts"]
        failed += [(f"{point_id}/{trial}", reason) for trial, reason in table["failed"]]
        key_cells = [value_cell(values.get(key)) for key in keys]
        with open(folder / "trials.csv", newline="", encoding="utf-8") as f:
            for row in csv.DictReader(f):
                trial_rows.append((point_id, key_cells, row))
        summary = table["summary"]
        for name, s in summary["controllers"].items():
            comparison = s["paired"]
            point_rows.append(
                {"point_id": point_id, "values": values, "controller": name, "summary": s, "comparison": comparison,
                 "reference": summary["reference"], "interval": summary["interval"], "level": summary["level"],
                 "pairs": summary["pairs"] if name == next(iter(summary["controllers"])) else []}
            )  # fmt: skip
    if not point_rows:
        raise HarnessError(f"{out_dir}: no point of the sweep has trials yet")

    points_csv = _csv_text(
        ["point_id"] + keys + POINT_COLUMNS + PAIRED_COLUMNS,
        [
            [r["point_id"]] + [value_cell(r["values"].get(k)) for k in keys]
            + [r["controller"]] + [_cell(r["summary"][c]) for c in POINT_COLUMNS[1:]]
            + [_cell(v) for v in paired_cells(r["comparison"]).values()]
            for r in point_rows
        ],
    )  # fmt: skip
    atomic_write_text(out_dir / "points.csv", points_csv)
    columns = trial_columns([row for _, _, row in trial_rows])
    atomic_write_text(
        out_dir / "trials.csv",
        _csv_text(["point_id"] + keys + columns, [[pid] + cells + [row.get(k, "") for k in columns] for pid, cells, row in trial_rows]),
    )
    markdown = sweep_markdown(str(resolved.get("name") or out_dir.name), keys, point_rows, len(resolved["points"]))
    atomic_write_text(out_dir / "summary.md", markdown)
    if plot:
        forest_plot(
            [("controller - reference, paired, per point", [
                (f"{r['point_id']}  {r['controller']}", r["comparison"].diff_mean, r["comparison"].diff_ci_low, r["comparison"].diff_ci_high)
                for r in point_rows if r["comparison"] is not None and r["controller"] != r["reference"]
            ])],
            out_dir / FOREST_FILE, str(resolved.get("name") or out_dir.name),
        )  # fmt: skip
    if plot and 1 <= len(keys) <= 2:
        sweep_plot(
            [
                {"values": r["values"], "controller": r["controller"], "reference": r["reference"],
                 "diff_mean": r["comparison"].diff_mean, "diff_ci_low": r["comparison"].diff_ci_low,
                 "diff_ci_high": r["comparison"].diff_ci_high}
                for r in point_rows if r["comparison"] is not None and r["controller"] != r["reference"]
            ],
            keys, out_dir / PLOT_FILE, str(resolved.get("name") or out_dir.name),
        )  # fmt: skip
    counts = {
        "in_table": sum(c["in_table"] for c in point_counts.values()),
        "ok": sum(c["ok"] for c in point_counts.values()),
        "failed": sum(c["failed"] for c in point_counts.values()),
        "points_with_trials": len(point_counts),
    }
    return {"markdown": markdown, "counts": counts, "point_counts": point_counts, "failed": failed}


def sweep_markdown(title: str, keys: list[str], point_rows: list[dict], n_points: int) -> str:
    """The points table, the method note, and one sentence per controller on where its paired
    interval against the reference lies wholly above zero."""
    references = sorted({r["reference"] for r in point_rows})
    reference_text = " / ".join(references)
    lines = [
        f"### {title}: sweep over {', '.join(keys)}",
        "",
        "Velocity of the geometric centre [body lengths / min] per point and controller: mean and "
        "std over the point's trials, pose spread = std of the pose means; paired with the reference "
        f"controller ({reference_text}): mean difference with its 95 % interval, wins/pairs, and the pose "
        "spread difference with its 95 % interval.",
        "",
        "| point | " + " | ".join(keys) + " | controller | mean | std | pose spread | ok/failed | diff vs reference [95 % CI] | wins/pairs | spread diff [95 % CI] |",
        "|---|" + "---:|" * len(keys) + "---|" + "---:|" * 7,
    ]
    for r in point_rows:
        s = r["summary"]
        cells = [r["point_id"]] + [value_cell(r["values"].get(k)) for k in keys] + [r["controller"]]
        cells += [_two(s["mean"]), _two(s["std"]), _two(s["pose_spread"]), f"{s['n_ok']}/{s['n_failed']}"]
        cells += paired_markdown_cells(r["comparison"])
        lines.append("| " + " | ".join(cells) + " |")
    further = [(r["point_id"], c) for r in point_rows for c in r.get("pairs", [])]
    if further:
        lines += ["", "Further pairs (`analysis.pairs`):", "", "| point | pair | difference [95 % CI] | wins/pairs |", "|---|---|---|---:|"]
        lines += [f"| {pid} | {c.controller} - {c.reference} | {paired_markdown_cells(c)[0]} | {c.wins}/{c.paired_n} |" for pid, c in further]
    intervals = {r["interval"] for r in point_rows}
    levels = {r.get("level", "pose") for r in point_rows}
    note, t_note = (PILES_METHOD_NOTE, PILES_T_NOTE) if levels == {"pile"} else (METHOD_NOTE, T_NOTE)
    if len(levels) > 1:
        note += " Some points are designs over several piles: their summary.md says how their intervals are made."
    lines += ["", note + (t_note if intervals == {"t"} else "" if intervals == {"percentile"} else
                          " Points differ in their interval method (`analysis.interval`): each point's summary.md says which."), ""]  # fmt: skip
    controllers = []
    for r in point_rows:
        if r["controller"] != r["reference"] and r["controller"] not in controllers:
            controllers.append(r["controller"])
    controllers.sort(key=lambda c: (c != "DS", c))
    if not controllers:
        lines.append("Only the reference controller was run: there is no paired difference to report.")
    for name in controllers:
        mine = [r for r in point_rows if r["controller"] == name]
        above = [r["point_id"] for r in mine if excludes_zero_above(r["comparison"])]
        compared = f"{len(mine)} point{'s' if len(mine) != 1 else ''} with trials, of {n_points}"
        if above:
            lines.append(
                f"{name} - reference: the 95 % interval of the paired difference lies wholly above zero at "
                f"{len(above)} of {compared}: {', '.join(above)}."
            )
        else:
            lines.append(
                f"{name} - reference: the 95 % interval of the paired difference lies wholly above zero at none of the {compared}."
            )
    return "\n".join(lines) + "\n"


def rebuild_tables(results: Path, plot: bool = True) -> str:
    """`harness table DIR`: a sweep folder's tables (and its points'), or a run folder's, from
    whatever trials are there, under the folder's flock. Returns the Markdown summary."""
    results = Path(results)
    if not results.is_dir():
        raise HarnessError(f"{results}: no such results folder")
    with folder_exclusive(results):
        if (results / SWEEP_FILE).exists():
            return write_sweep_tables(results, plot=plot)["markdown"]
        resolved = results / "config.resolved.yaml"
        cfg = load_experiment(resolved) if resolved.exists() else None
        return write_tables(results, cfg, plot=plot)["markdown"]
