"""Results tables: `trials.csv` (one row per trial) and the paper's Fig. 5 as `summary.csv/.md`.

The summary is computed from `trials.csv` alone, so committed tables can be regenerated from a
committed `trials.csv` without the trial folders (`harness table DIR`). Besides the Fig. 5
numbers, every controller is compared pair by pair with the reference controller
(`reference_controller`, default NC; `stats.paired_comparisons`): paired n, mean difference and
its 95 % interval, wins/pairs, pose spread difference and its interval, with the method note
under the Markdown table. The bootstrap is seeded, so regenerating gives the same bytes.
"""

from __future__ import annotations

import csv
import io
import math
from pathlib import Path

import numpy as np

from harness.core.atomic import atomic_write_text, read_json
from harness.core.errors import HarnessError
from harness.core.names import CONTROLLERS
from harness.experiment.plan import plan_trials, record_version_of
from harness.experiment.plots import FOREST_FILE, forest_plot, velocity_plot
from harness.experiment.stats import METHOD_NOTE, PILES_METHOD_NOTE, PairedComparison, _finished_velocities, compare_pair, pair_components, paired_comparisons

TRIAL_COLUMNS = [
    "trial_id", "world", "world_seed", "controller", "pose", "repeat", "duration_s",
    "displacement_m", "velocity_bl_per_min", "path_length_m", "status", "reason", "wall_s",
    "real_time_factor", "lateral_frac_nc", "lateral_frac_pdc", "lateral_frac_ndc", "lateral_switches",
    "dorsal_frac_nc", "dorsal_frac_pdc", "dorsal_frac_ndc", "dorsal_switches",
    "lateral_amp_median_rad", "lateral_amp_p95_rad", "dorsal_abs_amp_median_rad", "dorsal_abs_amp_p95_rad",
    "lateral_torque_limit_frac", "dorsal_torque_limit_frac", "self_contact_frac", "self_contact_events",
    "ground_contact_frac", "obstacle_contact_frac", "obstacles_only_frac",
    "thrust_obstacle_frac", "thrust_ground_push_ns", "thrust_ground_resist_ns",
    "thrust_obstacle_push_ns", "thrust_obstacle_resist_ns", "joint_stop_frac",
    "friction_offset_lateral_rad", "friction_offset_dorsal_rad", "video_file", "video_frames", "video_status",
    "config_hash", "record_version", "recipe_sha256",
]  # fmt: skip
CONTROLLER_ORDER = list(CONTROLLERS)
PAIRED_COLUMNS = [
    "reference", "paired_n", "diff_mean", "diff_ci_low", "diff_ci_high", "wins",
    "spread_diff", "spread_diff_ci_low", "spread_diff_ci_high",
]  # fmt: skip
"""Columns of the paired comparison with the reference, in summary.csv and points.csv."""
PAIRS_FILE = "pairs.csv"
"""The further comparisons of `analysis.pairs` (written only when there are some)."""
COMPONENTS_FILE = "components.csv"
"""The variance components of every comparison over several piles (written only then)."""
COMPONENT_COLUMNS = [
    "controller", "reference", "piles", "poses_per_pile", "repeats_per_pose", "s_pile", "s_pose", "s_repeat",
    "share_pile", "share_pose", "share_repeat",
]  # fmt: skip


def trial_columns(rows: list[dict]) -> list[str]:
    """TRIAL_COLUMNS, with `pile` after `world_seed` when some row is on a pile other than 0
    (one-pile tables keep their columns)."""
    if not any(int(r.get("pile") or 0) for r in rows):
        return TRIAL_COLUMNS
    at = TRIAL_COLUMNS.index("world_seed") + 1
    return TRIAL_COLUMNS[:at] + ["pile"] + TRIAL_COLUMNS[at:]


def row_from_record(record: dict) -> dict:
    metrics = record.get("metrics") or {}
    video = record.get("video") or {}
    offsets = record.get("friction_offset_rad") or {}
    row = {
        "trial_id": record["trial_id"],
        "world": record.get("world"),
        "world_seed": record.get("world_seed"),
        "pile": record.get("pile", 0),
        "controller": record["controller"],
        "pose": record["pose"],
        "repeat": record["repeat"],
        "duration_s": metrics.get("sim_s"),
        "status": record.get("status"),
        "reason": record.get("reason") or "",
        "friction_offset_lateral_rad": offsets.get("lateral"),
        "friction_offset_dorsal_rad": offsets.get("dorsal"),
        "video_file": video.get("file") or "",
        "video_frames": video.get("frames", ""),
        "video_status": video.get("status", ""),
        "config_hash": record.get("config_hash"),
    }
    row["record_version"] = record.get("record_version")
    row["recipe_sha256"] = record.get("recipe_sha256")
    for key in TRIAL_COLUMNS:
        if key not in row:
            row[key] = metrics.get(key, "")
    return row


def provenance_line(rows: list[dict], cfg=None) -> str:
    """What the rows were made by, as one line under the summary: the record versions present
    (a row without one is dated by its config hash when `cfg` is given, `record_version_of`) and
    the world recipes (content hashes) they ran on."""
    by_spec = {s.trial_id: s for s in plan_trials(cfg, video=False)} if cfg is not None else {}
    versions: dict[str, int] = {}
    recipes: dict[str, int] = {}
    for row in rows:
        version = str(row.get("record_version") or "")
        if not version and row["trial_id"] in by_spec:
            found = record_version_of({"config_hash": row.get("config_hash")}, cfg, by_spec[row["trial_id"]])
            version = "" if found is None else str(found)
        versions[version or "unknown"] = versions.get(version or "unknown", 0) + 1
        recipe = str(row.get("recipe_sha256") or "")
        label = f"{recipe[:12]}..." if recipe else "not recorded"
        recipes[label] = recipes.get(label, 0) + 1
    version_text = ", ".join(f"{v} ({n} trials)" for v, n in sorted(versions.items()))
    recipe_text = ", ".join(f"{r} ({n} trials)" for r, n in sorted(recipes.items()))
    return f"Trial records: record version {version_text}; world recipe {recipe_text}."


def collect_records(out_dir: Path, trial_ids: set[str] | None = None) -> list[dict]:
    records = []
    for path in sorted((out_dir / "trials").glob("*/trial.json")):
        record = read_json(path)
        if record is None or "trial_id" not in record:
            continue
        if trial_ids is not None and record["trial_id"] not in trial_ids:
            continue
        records.append(record)
    return records


def _fmt(value) -> str:
    if value is None:
        return ""
    if isinstance(value, float):
        return repr(value) if math.isfinite(value) else str(value)
    return str(value)


def trials_csv_text(rows: list[dict]) -> str:
    columns = trial_columns(rows)
    buffer = io.StringIO()
    writer = csv.DictWriter(buffer, fieldnames=columns, lineterminator="\n")
    writer.writeheader()
    for row in rows:
        writer.writerow({k: _fmt(row.get(k)) for k in columns})
    return buffer.getvalue()


def read_trials_csv(path: Path) -> list[dict]:
    with open(path, newline="", encoding="utf-8") as f:
        rows = list(csv.DictReader(f))
    for row in rows:
        row["pose"] = int(row["pose"])
        row["repeat"] = int(row["repeat"])
        row["pile"] = int(row.get("pile") or 0)
        for key in ("velocity_bl_per_min", "displacement_m", "duration_s"):
            row[key] = float(row[key]) if row.get(key) not in (None, "") else math.nan
    return rows


def _controllers(rows: list[dict]) -> list[str]:
    present = {r["controller"] for r in rows}
    return [c for c in CONTROLLER_ORDER if c in present] + sorted(present - set(CONTROLLER_ORDER))


def default_reference(rows: list[dict]) -> str:
    """NC when the rows hold it, else the first controller in the table's order."""
    names = _controllers(rows)
    return "NC" if "NC" in names else names[0]


def paired_by_controller(rows: list[dict], reference: str, names: list[str], interval: str) -> dict[str, PairedComparison]:
    """controller -> its paired comparison with the reference ({} when the reference has no rows)."""
    if reference not in {r["controller"] for r in rows}:
        return {}
    return {c.controller: c for c in paired_comparisons(rows, reference, names, interval)}


def paired_cells(comparison: PairedComparison | None) -> dict:
    """The PAIRED_COLUMNS of one controller (empty when there is no comparison)."""
    if comparison is None:
        return {key: None for key in PAIRED_COLUMNS}
    return {key: getattr(comparison, key) for key in PAIRED_COLUMNS}


def further_pairs(rows: list[dict], pairs, interval: str) -> list[PairedComparison]:
    """The comparisons of `analysis.pairs` ([controller, reference] each) on the rows' trials."""
    trials = _finished_velocities(rows)
    out = []
    for controller, reference in pairs:
        missing = [n for n in (controller, reference) if n not in trials]
        if missing:
            raise HarnessError(f"analysis.pairs: no trials of {', '.join(missing)} in the table")
        out.append(compare_pair(controller, reference, trials[controller], trials[reference], interval=interval))
    return out


def summarize(rows: list[dict], reference: str | None = None, interval: str = "percentile", pairs=()) -> dict:
    """Fig. 5 as numbers: per controller, mean velocity per pose (per pile, over several piles),
    mean and std over trials, and the paired comparison with `reference` (default:
    `default_reference`), its difference's interval by `interval` (`stats.INTERVALS`); the
    further comparisons `pairs` ([controller, reference] each); over several piles, the
    variance components of every comparison. The pose spread is over (pile, pose) cells."""
    piles = sorted({r.get("pile", 0) for r in rows})
    level = "pile" if len(piles) > 1 else "pose"
    poses = piles if level == "pile" else sorted({r["pose"] for r in rows})
    reference = reference or default_reference(rows)
    names = _controllers(rows)
    paired = paired_by_controller(rows, reference, names, interval)
    summary = {"level": level, "poses": poses, "reference": reference, "interval": interval, "controllers": {},
               "pairs": further_pairs(rows, pairs, interval), "components": {}}  # fmt: skip
    if level == "pile":
        trials = _finished_velocities(rows)
        compared = [(n, reference) for n in names if n != reference and reference in trials] + [tuple(x) for x in pairs]
        summary["components"] = {pair: pair_components(trials.get(pair[0], {}), trials.get(pair[1], {})) for pair in compared}
    for name in names:
        mine = [r for r in rows if r["controller"] == name]
        ok = [r for r in mine if r["status"] == "ok"]
        vel = np.array([float(r["velocity_bl_per_min"]) for r in ok])
        per_pose = {}
        for p in poses:
            v = [float(r["velocity_bl_per_min"]) for r in ok if r.get(level, 0) == p]
            per_pose[p] = float(np.mean(v)) if v else math.nan
        cells: dict = {}
        for r in ok:
            cells.setdefault((r.get("pile", 0), r["pose"]), []).append(float(r["velocity_bl_per_min"]))
        pose_means = np.array([m for m in (float(np.mean(cells[key])) for key in sorted(cells)) if math.isfinite(m)])
        summary["controllers"][name] = {
            "per_pose": per_pose,
            "mean": float(vel.mean()) if vel.size else math.nan,
            "std": float(vel.std(ddof=1)) if vel.size > 1 else math.nan,
            "pose_spread": float(pose_means.std(ddof=1)) if pose_means.size > 1 else math.nan,
            "worst_pose": float(pose_means.min()) if pose_means.size else math.nan,
            "best_pose": float(pose_means.max()) if pose_means.size else math.nan,
            "n_ok": len(ok),
            "n_failed": len(mine) - len(ok),
            "paired": paired.get(name),
            **{key: _mean_of(ok, key) for key in SUMMARY_MEANS},
        }
    return summary


SUMMARY_MEANS = ("thrust_obstacle_frac", "joint_stop_frac")
"""Per-trial metrics whose mean over a controller's ok trials the summary reports (NaN where no
trial has a value: results that predate the metric, or thrust of trials that did not move)."""


def _mean_of(rows: list[dict], key: str) -> float:
    values = [v for v in (_number(r.get(key)) for r in rows) if math.isfinite(v)]
    return float(np.mean(values)) if values else math.nan


def _number(value) -> float:
    """A table cell as a number: NaN for None, "" or text that is not one."""
    try:
        return float(value)
    except (TypeError, ValueError):
        return math.nan


def _num(v: float) -> str:
    return f"{v:.2f}" if math.isfinite(v) else "n/a"


def interval_text(mean: float, low: float, high: float) -> str:
    """`+0.12 [-0.05, +0.30]`, or `n/a` when undefined."""
    if not math.isfinite(mean):
        return "n/a"
    if not (math.isfinite(low) and math.isfinite(high)):
        return f"{mean:+.2f}"
    return f"{mean:+.2f} [{low:+.2f}, {high:+.2f}]"


def paired_markdown_cells(comparison: PairedComparison | None) -> list[str]:
    """difference [CI], wins/pairs, spread difference [CI] of one controller."""
    if comparison is None:
        return ["n/a", "n/a", "n/a"]
    c = comparison
    return [
        interval_text(c.diff_mean, c.diff_ci_low, c.diff_ci_high),
        f"{c.wins}/{c.paired_n}",
        interval_text(c.spread_diff, c.spread_diff_ci_low, c.spread_diff_ci_high),
    ]


def summary_csv_text(summary: dict) -> str:
    poses = summary["poses"]
    header = (
        ["controller"] + [f"{summary.get('level', 'pose')}_{p}" for p in poses] + ["mean", "std", "pose_spread", "worst_pose", "best_pose", "n_ok", "n_failed"]
        + [f"{key}_mean" for key in SUMMARY_MEANS] + PAIRED_COLUMNS
    )  # fmt: skip
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(header)
    for name, s in summary["controllers"].items():
        writer.writerow(
            [name] + [_fmt(s["per_pose"][p]) for p in poses]
            + [_fmt(s[k]) for k in ("mean", "std", "pose_spread", "worst_pose", "best_pose", "n_ok", "n_failed")]
            + [_fmt(s[key]) for key in SUMMARY_MEANS]
            + [_fmt(v) for v in paired_cells(s["paired"]).values()]
        )
    return buffer.getvalue()


T_NOTE = (
    " This table's mean-difference intervals are not those: they are Student's t intervals on the "
    "per-pose mean differences, poses - 1 degrees of freedom (`analysis.interval: t`; the spread "
    "differences keep the bootstrap's), chosen for its coverage at few poses "
    "(results/statistics/COVERAGE.md)."
)
"""Appended to the method note when the tables use the t interval."""
PILES_T_NOTE = (
    " This table's mean-difference intervals are not those: they are Student's t intervals on the "
    "per-pile mean differences, piles - 1 degrees of freedom (`analysis.interval: t`; the spread "
    "differences keep the bootstrap's; results/statistics/COVERAGE.md)."
)
"""The same over several piles."""


def summary_markdown(summary: dict, title: str) -> str:
    poses = summary["poses"]
    reference = summary["reference"]
    level = summary.get("level", "pose")
    over = (
        "Mean over the repeats of each initial pose; mean and standard deviation over all trials; "
        "pose spread = standard deviation of the pose means. "
        if level == "pose" else
        f"Mean over the poses and repeats of each of {len(poses)} piles; mean and standard deviation over all "
        "trials; pose spread = standard deviation of the (pile, pose) means; the intervals are over piles "
        "(piles, then poses, then repeats are resampled). "
    )  # fmt: skip
    lines = [
        f"### {title}: velocity of the geometric centre [body lengths / min]",
        "",
        over + f"Paired with {reference}: mean difference with its 95 % interval, wins/pairs, and the "
        "pose spread difference with its 95 % interval.",
        "",
        "| controller | " + " | ".join(f"{level} {p}" for p in poses)
        + f" | mean | std | pose spread | trials ok | failed | diff vs {reference} [95 % CI] | wins/pairs | spread diff vs {reference} [95 % CI] |",
        "|---|" + "---:|" * (len(poses) + 8),
    ]
    for name, s in summary["controllers"].items():
        cells = [_num(s["per_pose"][p]) for p in poses] + [_num(s["mean"]), _num(s["std"]), _num(s["pose_spread"]), str(s["n_ok"]), str(s["n_failed"])]
        cells += paired_markdown_cells(s["paired"])
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    lines += pairs_markdown(summary)
    note = PILES_METHOD_NOTE if level == "pile" else METHOD_NOTE
    lines += ["", note if summary["interval"] == "percentile" else note + (PILES_T_NOTE if level == "pile" else T_NOTE)]
    lines += components_markdown(summary)
    lines += thrust_markdown(summary)
    return "\n".join(lines) + "\n"


def pairs_markdown(summary: dict) -> list[str]:
    """The further comparisons (`analysis.pairs`), under the main table."""
    if not summary.get("pairs"):
        return []
    lines = ["", "Further pairs (`analysis.pairs`):", "", "| pair | pairs | difference [95 % CI] | wins/pairs |", "|---|---:|---|---:|"]
    for c in summary["pairs"]:
        lines.append(f"| {c.controller} - {c.reference} | {c.paired_n} | {interval_text(c.diff_mean, c.diff_ci_low, c.diff_ci_high)} | {c.wins}/{c.paired_n} |")
    return lines


def components_markdown(summary: dict) -> list[str]:
    """Over several piles: the variance components of every comparison, and each level's share
    of the variance of the mean difference."""
    if not summary.get("components"):
        return []
    lines = [
        "",
        "Variance components of the paired differences (method of moments, `stats.VarianceComponents`): the "
        "standard deviation between piles, between poses within a pile and between repeats of a pose, and each "
        "level's share of the variance of the mean difference (the level to add to narrow the interval).",
        "",
        "| pair | piles | poses per pile | repeats per pose | s pile | s pose | s repeat | share pile / pose / repeat |",
        "|---|---:|---:|---:|---:|---:|---:|---|",
    ]
    for (a, b), v in summary["components"].items():
        if v is None:
            lines.append(f"| {a} - {b} | 0 | | | n/a | n/a | n/a | n/a |")
            continue
        shares = " / ".join("n/a" if not math.isfinite(x) else f"{x:.2f}" for x in v.shares())
        lines.append(
            f"| {a} - {b} | {v.piles} | {v.poses_per_pile:.1f} | {v.repeats_per_pose:.1f} | {_num3(v.s_pile)} | "
            f"{_num3(v.s_pose)} | {_num3(v.s_repeat)} | {shares} |"
        )
    return lines


def _num3(v: float) -> str:
    return f"{v:.3f}" if math.isfinite(v) else "n/a"


def pairs_csv_text(summary: dict) -> str:
    """pairs.csv: one row per further comparison."""
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(["controller"] + PAIRED_COLUMNS)
    for c in summary["pairs"]:
        writer.writerow([c.controller] + [_fmt(v) for v in paired_cells(c).values()])
    return buffer.getvalue()


def components_csv_text(summary: dict) -> str:
    """components.csv: one row per comparison over several piles (`COMPONENT_COLUMNS`)."""
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(COMPONENT_COLUMNS)
    for (a, b), v in summary["components"].items():
        if v is None:
            writer.writerow([a, b, 0] + [""] * (len(COMPONENT_COLUMNS) - 3))
            continue
        writer.writerow([a, b, v.piles] + [_fmt(x) for x in (v.poses_per_pile, v.repeats_per_pose, v.s_pile, v.s_pose, v.s_repeat, *v.shares())])
    return buffer.getvalue()


def thrust_markdown(summary: dict) -> list[str]:
    """What pushed the robot, per controller (nothing when no trial has the thrust metric)."""
    rows = summary["controllers"]
    if not any(math.isfinite(s["thrust_obstacle_frac"]) for s in rows.values()):
        return []
    lines = [
        "",
        "Thrust: obstacle share of the propulsive contact impulse along each trial's net displacement "
        "(`thrust_obstacle_frac`, docs/MODEL.md, \"Thrust\"), and the fraction of the time some joint is within "
        "0.05 rad of its stop, each the mean over the controller's trials.",
        "",
        "| controller | obstacle thrust share | time at a joint stop |",
        "|---|---:|---:|",
    ]
    for name, s in rows.items():
        lines.append(f"| {name} | {_num(s['thrust_obstacle_frac'])} | {_num(s['joint_stop_frac'])} |")
    return lines


def forest_rows(summary: dict, label: str = "") -> list[tuple[str, float, float, float]]:
    """(label, difference, low, high) of every controller but the reference, from `summarize`."""
    rows = []
    for name, s in summary["controllers"].items():
        c = s["paired"]
        if name != summary["reference"] and c is not None:
            rows.append((f"{label}{name}", c.diff_mean, c.diff_ci_low, c.diff_ci_high))
    for c in summary["pairs"]:
        rows.append((f"{label}{c.controller} - {c.reference}", c.diff_mean, c.diff_ci_low, c.diff_ci_high))
    return rows


def write_tables(out_dir: Path, cfg=None, plot: bool = True) -> dict:
    """(Re)write trials.csv from the trial records (or read it when there are none), then the
    summary tables and the Fig. 5 plot. Returns {"markdown", "summary", "counts", "failed"}."""
    out_dir = Path(out_dir)
    trial_ids = None
    if cfg is not None:
        trial_ids = {s.trial_id for s in plan_trials(cfg, video=False)}
    records = collect_records(out_dir, trial_ids) if (out_dir / "trials").is_dir() else []
    csv_path = out_dir / "trials.csv"
    if records:
        rows = [row_from_record(r) for r in records]
        rows.sort(key=lambda r: (r["pile"], r["pose"], r["repeat"], CONTROLLER_ORDER.index(r["controller"]) if r["controller"] in CONTROLLER_ORDER else 99))
        atomic_write_text(csv_path, trials_csv_text(rows))
    if not csv_path.exists():
        raise HarnessError(f"{out_dir}: no trial records (trials/*/trial.json) and no trials.csv")
    rows = read_trials_csv(csv_path)
    summary = summarize(
        rows, cfg.reference if cfg is not None else None, cfg.analysis.interval if cfg is not None else "percentile",
        cfg.analysis.pairs if cfg is not None else (),
    )
    title = cfg.name if cfg is not None and cfg.name else out_dir.name
    markdown = summary_markdown(summary, title) + "\n" + provenance_line(rows, cfg) + "\n"
    atomic_write_text(out_dir / "summary.csv", summary_csv_text(summary))
    atomic_write_text(out_dir / "summary.md", markdown)
    if summary["pairs"]:
        atomic_write_text(out_dir / PAIRS_FILE, pairs_csv_text(summary))
    if summary["components"]:
        atomic_write_text(out_dir / COMPONENTS_FILE, components_csv_text(summary))
    if plot:
        velocity_plot(rows, summary, out_dir / "fig5_velocity.png", title)
        forest_plot([(f"controller - {summary['reference']}, paired", forest_rows(summary))], out_dir / FOREST_FILE, title)
    failed = [(r["trial_id"], r["reason"]) for r in rows if r["status"] != "ok"]
    counts = {"in_table": len(rows), "ok": len(rows) - len(failed), "failed": len(failed)}
    return {"markdown": markdown, "summary": summary, "counts": counts, "failed": failed}
