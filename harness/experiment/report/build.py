"""Static HTML report of a results folder: `write_report(folder)` -> `folder/report/index.html`.

A run folder (what `harness run` writes) gets

    report/index.html            summary (Fig. 5 table and plot), failed trials, every trial in a
                                 table sortable by column, manifest, resolved config
    report/trials/<trial_id>.html   one page per trial: video, absition (Fig. 6), window modes,
                                 path over the world, metrics
    report/trials/<trial_id>/    the page's plots (modes.png, path.png, absition.png when the
                                 trial folder has none)
    report/report.css, report/sort.js

A sweep folder (`sweep.resolved.yaml`, `points.csv`, `points/<point_id>/` run folders) gets
`report/index.html` with the points table, the folder's PNG plots and a link to each point's own
report, `points/<point_id>/report/index.html`, written too.

Every link is relative and every file static, so a report works from `file://` and from any
static web server serving the results folder. Plots are redrawn only when older than the files
they are drawn from.
"""

from __future__ import annotations

import csv
import logging
import math
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any, Iterable
from urllib.parse import quote

import jinja2

from harness.config.load import load_experiment
from harness.config.schema import ExperimentConfig
from harness.core.atomic import atomic_write_text, read_json
from harness.core.errors import HarnessError
from harness.core.paths import default_cache_dir
from harness.experiment.compare import compare_runs, read_runs, write_comparison
from harness.experiment.plots import FOREST_FILE, absition_plot
from harness.experiment.report.figures import mode_timeline_plot, path_plot
from harness.experiment.tables import COMPONENTS_FILE, PAIRS_FILE
from harness.sim.timeseries import TrialSeries, load_timeseries
from harness.worlds import WorldRecipe, world_recipe

log = logging.getLogger(__name__)

REPORT_DIR = "report"
INDEX = "index.html"
STATIC_FILES = ("report.css", "sort.js")
SWEEP_FILE = "sweep.resolved.yaml"
POINTS_CSV = "points.csv"
POINTS_DIR = "points"
TRIAL_TABLE_COLUMNS = (
    "trial_id", "controller", "pose", "repeat", "status", "velocity_bl_per_min", "displacement_m",
    "path_length_m", "lateral_frac_nc", "lateral_frac_pdc", "lateral_frac_ndc", "lateral_switches",
    "dorsal_frac_nc", "dorsal_frac_pdc", "dorsal_frac_ndc", "dorsal_switches", "wall_s",
    "real_time_factor", "video_status", "reason",
)  # fmt: skip
"""Columns of trials.csv shown in the report's trial table, in this order (when present)."""
VIDEO_TYPES = {".webm": "video/webm", ".mp4": "video/mp4"}
BROWSER_PLAYABLE = {".webm"}
"""Video files the report's pages can play: OpenCV's mp4v `.mp4` does not play in browsers."""


# ------------------------------------------------------------------------------- helpers ---
def _href(*parts: str) -> str:
    """A relative URL from path parts (each quoted, '/' kept)."""
    return "/".join(quote(p, safe="/=,+-_.~") for p in parts)


def _number(text: Any) -> float | None:
    if isinstance(text, bool):
        return None
    if isinstance(text, (int, float)):
        return float(text)
    try:
        return float(str(text))
    except ValueError:
        return None


def _cell_text(value: Any) -> str:
    """A table cell: integers as they are, other numbers to 4 significant digits, NaN as n/a."""
    if value is None:
        return ""
    number = _number(value)
    if number is None:
        return str(value)
    if not math.isfinite(number):
        return "n/a"
    text = str(value).strip()
    if number.is_integer() and "." not in text and "e" not in text.lower():
        return text
    return f"{number:.4g}"


@dataclass
class Cell:
    text: str
    sort: str
    """The value a click on the column header sorts by (a number when the column is numeric)."""
    href: str | None = None


@dataclass
class Table:
    columns: list[str]
    rows: list[list[Cell]] = field(default_factory=list)
    row_ids: list[str] = field(default_factory=list)

    @property
    def labels(self) -> list[str]:
        """The columns' headers as a reader sees them (`column_label`); the keys stay in `columns`."""
        return [column_label(c) for c in self.columns]


BL = "[BL/min]"
COLUMN_LABELS = {
    "trial_id": "trial", "pose": "pose", "repeat": "repeat", "status": "status",
    "velocity_bl_per_min": f"velocity {BL}", "displacement_m": "displacement [m]", "path_length_m": "path length [m]",
    "lateral_frac_nc": "lateral time in NC [-]", "lateral_frac_pdc": "lateral time in PDC [-]",
    "lateral_frac_ndc": "lateral time in NDC [-]", "lateral_switches": "lateral switches [-]",
    "dorsal_frac_nc": "dorsal time in NC [-]", "dorsal_frac_pdc": "dorsal time in PDC [-]",
    "dorsal_frac_ndc": "dorsal time in NDC [-]", "dorsal_switches": "dorsal switches [-]",
    "wall_s": "wall time [s]", "real_time_factor": "real-time factor [-]", "video_status": "video", "reason": "reason",
    "mean": f"mean {BL}", "std": f"std {BL}", "pose_spread": f"pose spread {BL}", "worst_pose": f"worst pose {BL}",
    "best_pose": f"best pose {BL}", "n_ok": "trials ok", "n_failed": "failed",
    "thrust_obstacle_frac_mean": "obstacle thrust share [-]", "joint_stop_frac_mean": "time at a joint stop [-]",
    "reference": "reference", "paired_n": "pairs", "diff_mean": f"difference to the reference {BL}",
    "diff_ci_low": f"95 % interval, low {BL}", "diff_ci_high": f"95 % interval, high {BL}", "wins": "wins",
    "spread_diff": f"pose spread difference {BL}", "spread_diff_ci_low": f"its 95 % interval, low {BL}",
    "spread_diff_ci_high": f"its 95 % interval, high {BL}",
}  # fmt: skip
"""Human headers with units for the report's tables (the CSV files keep their keys)."""


def column_label(key: str) -> str:
    """A column's header: `COLUMN_LABELS`, `pose N [BL/min]` for a summary's pose columns, else the key."""
    if key in COLUMN_LABELS:
        return COLUMN_LABELS[key]
    if key.startswith("pose_") and key[5:].isdigit():
        return f"pose {key[5:]} {BL}"
    if key.startswith("pile_") and key[5:].isdigit():
        return f"pile {key[5:]} {BL}"
    return key


def _cell(value: Any, href: str | None = None) -> Cell:
    number = _number(value)
    sort = repr(number) if number is not None and math.isfinite(number) else str(value if value is not None else "")
    return Cell(_cell_text(value), sort, href)


def _read_csv(path: Path) -> tuple[list[str], list[dict]]:
    with open(path, newline="", encoding="utf-8") as handle:
        reader = csv.DictReader(handle)
        rows = list(reader)
        return list(reader.fieldnames or []), rows


def _flatten(value: Any, prefix: str = "") -> list[tuple[str, str]]:
    """Nested dicts as (dotted key, text) rows; lists joined by spaces."""
    if isinstance(value, dict):
        out: list[tuple[str, str]] = []
        for key, item in value.items():
            out.extend(_flatten(item, f"{prefix}.{key}" if prefix else str(key)))
        return out
    if isinstance(value, list):
        return [(prefix, " ".join(str(v) for v in value))]
    return [(prefix, "" if value is None else _cell_text(value) if isinstance(value, float) else str(value))]


def _stale(target: Path, *sources: Path) -> bool:
    """True when target is missing or older than any existing source."""
    if not target.exists():
        return True
    mtime = target.stat().st_mtime_ns
    return any(s.exists() and s.stat().st_mtime_ns > mtime for s in sources)


def _environment() -> jinja2.Environment:
    env = jinja2.Environment(
        loader=jinja2.PackageLoader("harness.experiment.report", "templates"),
        autoescape=jinja2.select_autoescape(["html"]),
        undefined=jinja2.StrictUndefined,
        trim_blocks=True,
        lstrip_blocks=True,
    )
    env.filters["cell"] = _cell_text
    return env


def _write_static(report_dir: Path) -> None:
    static = resources.files("harness.experiment.report") / "static"
    for name in STATIC_FILES:
        atomic_write_text(report_dir / name, (static / name).read_text(encoding="utf-8"))


def _render(env: jinja2.Environment, template: str, path: Path, **context: Any) -> None:
    atomic_write_text(path, env.get_template(template).render(**context))


# ---------------------------------------------------------------------------- run report ---
@dataclass
class _Run:
    """What a run folder holds, read once."""

    folder: Path
    name: str
    cfg: ExperimentConfig | None
    config_text: str | None
    manifest: dict | None
    trial_columns: list[str]
    trial_rows: list[dict]
    summary_columns: list[str]
    summary_rows: list[dict]
    summary_md: str | None


def _read_run(folder: Path) -> _Run:
    resolved = folder / "config.resolved.yaml"
    cfg = load_experiment(resolved) if resolved.is_file() else None
    trial_columns, trial_rows = _read_csv(folder / "trials.csv") if (folder / "trials.csv").is_file() else ([], [])
    summary_columns, summary_rows = _read_csv(folder / "summary.csv") if (folder / "summary.csv").is_file() else ([], [])
    manifest = read_json(folder / "manifest.json") if (folder / "manifest.json").is_file() else None
    name = (cfg.name if cfg is not None and cfg.name else None) or (manifest or {}).get("experiment") or folder.name
    return _Run(
        folder, str(name), cfg, resolved.read_text(encoding="utf-8") if resolved.is_file() else None, manifest,
        trial_columns, trial_rows, summary_columns, summary_rows,
        (folder / "summary.md").read_text(encoding="utf-8") if (folder / "summary.md").is_file() else None,
    )  # fmt: skip


def _trial_ids(run: _Run) -> list[str]:
    """Trials in the order of trials.csv, then any trial folder the table does not list."""
    ids = [row["trial_id"] for row in run.trial_rows if row.get("trial_id")]
    on_disk = sorted(p.parent.name for p in (run.folder / "trials").glob("*/trial.json"))
    return ids + [t for t in on_disk if t not in set(ids)]


def _present_trials(run: _Run) -> list[str]:
    """Of `_trial_ids`, the trials whose folder is in the results folder (a committed folder
    holds only its tables: its trials get no page)."""
    return [t for t in _trial_ids(run) if (run.folder / "trials" / t).is_dir()]


def _trial_table(run: _Run, present: set[str]) -> Table:
    """The trials of trials.csv; a trial's id links to its page where its folder is present."""
    columns = [c for c in TRIAL_TABLE_COLUMNS if c in run.trial_columns]
    table = Table(columns)
    for row in run.trial_rows:
        trial_id = row.get("trial_id", "")
        link = _href("trials", f"{trial_id}.html") if trial_id in present else None
        cells = [_cell(row.get(c), link if c == "trial_id" else None) for c in columns]
        table.rows.append(cells)
        table.row_ids.append(trial_id)
    return table


def _summary_table(run: _Run) -> Table:
    table = Table(list(run.summary_columns))
    for row in run.summary_rows:
        table.rows.append([_cell(row.get(c)) for c in run.summary_columns])
    return table


def _csv_table(path: Path) -> Table | None:
    """A table of a CSV the tables wrote (pairs.csv, components.csv); None when it is absent."""
    if not path.is_file():
        return None
    columns, rows = _read_csv(path)
    table = Table(columns)
    for row in rows:
        table.rows.append([_cell(row.get(c)) for c in columns])
    return table


class _Worlds:
    """World recipes by world seed, rebuilt (from the cache) once per report."""

    def __init__(self, cfg: ExperimentConfig | None, cache_dir: Path) -> None:
        self.cfg = cfg
        self.cache_dir = cache_dir
        self._recipes: dict[int, tuple[WorldRecipe | None, str | None]] = {}

    def get(self, seed: int | None) -> tuple[WorldRecipe | None, str | None]:
        """(recipe, None), or (None, why the world is not drawn)."""
        if self.cfg is None:
            return None, "no config.resolved.yaml"
        if seed is None:
            return None, "the trial record has no world seed"
        if seed not in self._recipes:
            try:
                recipe, _ = world_recipe(self.cfg.world, int(seed), self.cache_dir)
                self._recipes[seed] = (recipe, None)
            except Exception as exc:  # noqa: BLE001 - the page says why the world is missing
                log.warning("report: world %s seed %s not drawn: %s", self.cfg.world.type, seed, exc)
                self._recipes[seed] = (None, f"{exc.__class__.__name__}: {exc}")
        return self._recipes[seed]


def _video(trial_dir: Path, record: dict, page_to_trial: str) -> dict | None:
    """The trial's video for the page: {src, type, playable, frames, status, error}, or None."""
    video = record.get("video") or {}
    name = video.get("file")
    if not name or not (trial_dir / name).exists():
        return None
    path = trial_dir / name
    return {
        "src": _href(page_to_trial, name),
        "type": VIDEO_TYPES.get(path.suffix, ""),
        "playable": path.suffix in BROWSER_PLAYABLE,
        "folder": path.is_dir(),
        "frames": video.get("frames"),
        "status": video.get("status"),
        "error": video.get("error"),
        "name": name,
    }


def _trial_figures(run: _Run, trial_id: str, record: dict, out_dir: Path, worlds: _Worlds) -> dict:
    """Plots of one trial (redrawn when stale): {absition, modes, path: href or None, world_note}."""
    trial_dir = run.folder / "trials" / trial_id
    series_path = trial_dir / "timeseries.npz"
    page_to_trial = _href("..", "..", "trials", trial_id)
    figures: dict[str, Any] = {"absition": None, "modes": None, "path": None, "world_note": None}
    if (trial_dir / "absition.png").is_file():
        figures["absition"] = f"{page_to_trial}/absition.png"
    if not series_path.is_file():
        return figures
    series: TrialSeries | None = None

    def loaded() -> TrialSeries:
        nonlocal series
        if series is None:
            series = load_timeseries(series_path)
        return series

    title = f"{trial_id} ({record.get('controller', '')})"
    if figures["absition"] is None and run.cfg is not None:
        target = out_dir / "absition.png"
        if _stale(target, series_path):
            absition_plot(loaded(), run.cfg, str(record.get("controller", "")), target, title=trial_id)
        figures["absition"] = _href(trial_id, "absition.png")
    target = out_dir / "modes.png"
    if _stale(target, series_path):
        ts = loaded()
        mode_timeline_plot(ts.t, {p: ts.plane(p).mode for p in ("lateral", "dorsal")}, target, title=title)
    figures["modes"] = _href(trial_id, "modes.png")
    target = out_dir / "path.png"
    recipe, figures["world_note"] = worlds.get(record.get("world_seed"))
    if _stale(target, series_path, run.folder / "config.resolved.yaml"):
        path_plot(loaded().centroid[:, :2], recipe, target, title=title)
    figures["path"] = _href(trial_id, "path.png")
    return figures


def _trial_page(env: jinja2.Environment, run: _Run, trial_id: str, neighbours: tuple, report_dir: Path, worlds: _Worlds) -> None:
    trial_dir = run.folder / "trials" / trial_id
    record = read_json(trial_dir / "trial.json") or {"trial_id": trial_id, "status": "unknown", "reason": "no trial.json"}
    out_dir = report_dir / "trials" / trial_id
    out_dir.mkdir(parents=True, exist_ok=True)
    page_to_trial = _href("..", "..", "trials", trial_id)
    metrics = record.get("metrics") or {}
    details = {k: record.get(k) for k in ("world", "world_seed", "config_hash", "started", "finished", "host")}
    details.update({f"friction_offset_rad.{k}": v for k, v in (record.get("friction_offset_rad") or {}).items()})
    _render(
        env, "trial.html", report_dir / "trials" / f"{trial_id}.html",
        root="../", title=f"{run.name}: {trial_id}", run_name=run.name, record=record, trial_id=trial_id,
        video=_video(trial_dir, record, page_to_trial), figures=_trial_figures(run, trial_id, record, out_dir, worlds),
        metrics=[(k, _cell_text(v)) for k, v in metrics.items()],
        details=_flatten(details) + _flatten({"pose": record.get("pose_record") or {}}) + _flatten({"seeds": record.get("seeds") or {}}),
        trial_files=[(p.name, f"{page_to_trial}/{_href(p.name)}") for p in sorted(trial_dir.iterdir()) if not p.name.startswith(".")],
        previous=_href(f"{neighbours[0]}.html") if neighbours[0] else None,
        next=_href(f"{neighbours[1]}.html") if neighbours[1] else None,
    )  # fmt: skip


def write_run_report(folder: Path, cache_dir: Path | None = None, sweep_name: str | None = None) -> Path:
    """Write `folder/report/` for a run folder; returns the index page's path. sweep_name: the
    sweep the run is a point of (its index page links back to the sweep's report)."""
    folder = Path(folder)
    run = _read_run(folder)
    if not run.trial_rows and not (folder / "trials").is_dir():
        raise HarnessError(f"{folder}: not a results folder (no trials.csv and no trials/)")
    report_dir = folder / REPORT_DIR
    report_dir.mkdir(parents=True, exist_ok=True)
    _write_static(report_dir)
    env = _environment()
    worlds = _Worlds(run.cfg, Path(cache_dir) if cache_dir is not None else default_cache_dir())
    ids = _present_trials(run)
    absent = [t for t in _trial_ids(run) if t not in set(ids)]
    for i, trial_id in enumerate(ids):
        neighbours = (ids[i - 1] if i > 0 else None, ids[i + 1] if i + 1 < len(ids) else None)
        _trial_page(env, run, trial_id, neighbours, report_dir, worlds)
    failed = [
        {"trial_id": r["trial_id"], "href": _href("trials", f"{r['trial_id']}.html"), "reason": r.get("reason", "")}
        for r in run.trial_rows if r.get("status") != "ok"
    ]  # fmt: skip
    for row in failed:
        if row["trial_id"] not in set(ids):
            row["href"] = None
    manifest = dict(run.manifest or {})
    if isinstance(manifest.get("argv"), list):
        manifest["argv"] = " ".join(str(a) for a in manifest["argv"])
    files = [
        n for n in ("trials.csv", "summary.csv", "summary.md", PAIRS_FILE, COMPONENTS_FILE, "manifest.json", "config.resolved.yaml")
        if (folder / n).is_file()
    ]  # fmt: skip
    comparison = _comparison_page(folder, report_dir)
    index = report_dir / INDEX
    _render(
        env, "run.html", index,
        root="", title=run.name, run_name=run.name, summary=_summary_table(run),
        fig5=_href("..", "fig5_velocity.png") if (folder / "fig5_velocity.png").is_file() else None, comparison=comparison,
        forest=_href("..", FOREST_FILE) if (folder / FOREST_FILE).is_file() else None,
        further=_csv_table(folder / PAIRS_FILE), components=_csv_table(folder / COMPONENTS_FILE),
        trials=_trial_table(run, set(ids)), failed=failed, absent=len(absent), manifest=_flatten(manifest), config_text=run.config_text,
        files=[(n, _href("..", n)) for n in files], counts=_counts(run.trial_rows),
        sweep=(sweep_name, _href("..", "..", "..", REPORT_DIR, INDEX)) if sweep_name is not None else None,
    )  # fmt: skip
    return index


def _comparison_page(folder: Path, report_dir: Path) -> str | None:
    """`harness compare` of the run alone (every controller against NC, with the forest plot)
    in report/compare/; its href from the index, or None when the run has no NC trials or one
    controller only."""
    try:
        comparison = compare_runs(read_runs([folder]))
    except HarnessError:
        return None
    if not comparison.within:
        return None
    write_comparison(comparison, report_dir / "compare")
    return _href("compare", INDEX)


def _counts(rows: Iterable[dict]) -> dict:
    rows = list(rows)
    ok = sum(1 for r in rows if r.get("status") == "ok")
    return {"trials": len(rows), "ok": ok, "failed": len(rows) - ok}


# -------------------------------------------------------------------------- sweep report ---
def is_sweep_folder(folder: Path) -> bool:
    return (Path(folder) / SWEEP_FILE).is_file() or (Path(folder) / POINTS_DIR).is_dir()


def write_sweep_report(folder: Path, cache_dir: Path | None = None) -> Path:
    """Write each point's report, then `folder/report/index.html`; returns the index's path."""
    folder = Path(folder)
    report_dir = folder / REPORT_DIR
    report_dir.mkdir(parents=True, exist_ok=True)
    _write_static(report_dir)
    point_dirs = sorted(p for p in (folder / POINTS_DIR).glob("*") if p.is_dir()) if (folder / POINTS_DIR).is_dir() else []
    reported: set[str] = set()
    notes: dict[str, str] = {}
    for point in point_dirs:
        try:
            write_run_report(point, cache_dir, sweep_name=folder.name)
            reported.add(point.name)
        except HarnessError as exc:
            notes[point.name] = str(exc)
    columns, rows = _read_csv(folder / POINTS_CSV) if (folder / POINTS_CSV).is_file() else (["point_id"], [])
    id_column = "point_id" if "point_id" in columns else columns[0]
    listed = {row.get(id_column, "") for row in rows}
    rows = rows + [{id_column: p.name} for p in point_dirs if p.name not in listed]
    table = Table(list(columns))
    for row in rows:
        pid = row.get(id_column, "")
        href = _href("..", POINTS_DIR, pid, REPORT_DIR, INDEX) if pid in reported else None
        table.rows.append([_cell(row.get(c), href if c == id_column else None) for c in columns])
        table.row_ids.append(pid)
    sweep_text = (folder / SWEEP_FILE).read_text(encoding="utf-8") if (folder / SWEEP_FILE).is_file() else None
    plots = [(p.name, _href("..", p.name)) for p in sorted(folder.glob("*.png"))]
    files = [(n, _href("..", n)) for n in (POINTS_CSV, SWEEP_FILE) if (folder / n).is_file()]
    index = report_dir / INDEX
    _render(
        _environment(), "sweep.html", index, root="", title=f"sweep {folder.name}", run_name=folder.name,
        points=table, plots=plots, sweep_text=sweep_text, files=files, notes=sorted(notes.items()),
    )  # fmt: skip
    return index


def write_report(folder: Path, cache_dir: Path | None = None) -> Path:
    """The report of a run folder or a sweep folder; returns the path of its index.html."""
    folder = Path(folder)
    if not folder.is_dir():
        raise HarnessError(f"{folder}: no such results folder")
    if is_sweep_folder(folder):
        return write_sweep_report(folder, cache_dir)
    return write_run_report(folder, cache_dir)
