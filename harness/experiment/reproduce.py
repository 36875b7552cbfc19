"""`harness reproduce DIR`: rerun committed trials from scratch and compare them bit for bit.

For a run folder (or every point of a sweep folder) it reads `config.resolved.yaml`, the
manifest and `trials.csv`, then, with the given world cache (or a temporary one that starts
empty; a cache hit is as good as a build here, since its recipe hash is compared):

1. builds the world from the recorded config and seed and compares the recipe's content hash
   with the one the folder recorded (`recipe_sha256` in the manifest's world build or the trial
   records); a folder that recorded none (every folder written before the hash existed) is
   checked by the rerun alone, and the report says that the hash was not recorded;
2. calibrates the friction offsets and compares them with the manifest's;
3. reruns the first K trials of `trials.csv` (plan order) as a batch would (`execute_trial`, no
   video, no plots) and compares every value of their `trials.csv` row that does not depend on
   the machine's speed (`COMPARED`): the cells are Python's shortest round-trip text of each
   float, so equal text is equal bits;
4. where the folder still holds the trial's `timeseries.npz`, finds the first sample at which
   the rerun's time series differs, and names the field.

A folder whose trials carry another record version cannot be checked by this code: the report
names the version and the commit its manifest recorded, at which it can be checked.
"""

from __future__ import annotations

import csv
import logging
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from harness.config.load import load_experiment
from harness.config.schema import ExperimentConfig
from harness.core.atomic import read_json
from harness.core.errors import HarnessError
from harness.core.seeds import world_seed
from harness.experiment.batch import code_provenance, controller_offsets, execute_trial
from harness.experiment.plan import RECORD_VERSION, TrialSpec, record_version_of, trial_id
from harness.experiment.prepare import prepare_world
from harness.experiment.tables import TRIAL_COLUMNS, _fmt, row_from_record
from harness.sim.calibration import friction_offsets

log = logging.getLogger(__name__)

NOT_COMPARED = {
    "trial_id", "world", "controller", "pose", "repeat",
    "wall_s", "real_time_factor", "video_file", "video_frames", "video_status",
    "record_version", "recipe_sha256",
}  # fmt: skip
"""Columns of trials.csv that identify the trial, measure the machine's speed, describe a video
that a reproduction does not record, or record provenance."""
COMPARED = [c for c in TRIAL_COLUMNS if c not in NOT_COMPARED]
"""Columns compared bit for bit: the world seed, every metric, the status and its reason, the
friction offsets, and the config hash (equal hashes: the same trial under the same code)."""


@dataclass
class TrialCheck:
    trial_id: str
    compared: int = 0
    differences: list[tuple[str, str, str]] = field(default_factory=list)
    """(column, committed cell, rerun cell) of every value that differs."""
    divergence: str | None = None
    """Where the time series first differ, or why that is not known."""

    @property
    def matches(self) -> bool:
        return self.compared > 0 and not self.differences


@dataclass
class FolderCheck:
    folder: Path
    lines: list[str] = field(default_factory=list)
    trials: list[TrialCheck] = field(default_factory=list)
    world_matches: bool = True

    @property
    def matches(self) -> bool:
        return self.world_matches and bool(self.trials) and all(t.matches for t in self.trials)


def run_folders(folder: Path) -> list[Path]:
    """The run folders of `folder`: itself, or the points of a sweep folder."""
    folder = Path(folder)
    if (folder / "config.resolved.yaml").is_file():
        return [folder]
    points = folder / "points"
    found = sorted(p for p in points.iterdir() if (p / "config.resolved.yaml").is_file()) if points.is_dir() else []
    if not found:
        raise HarnessError(f"{folder}: not a results folder (no config.resolved.yaml, no points/*/config.resolved.yaml)")
    return found


def reproduce(folder: Path, trials: int = 1, cache_dir: Path | None = None) -> list[FolderCheck]:
    """Check `trials` trials of every run folder of `folder` (see the module docstring);
    cache_dir: the world and calibration cache (None = a temporary, empty one)."""
    if trials < 1:
        raise HarnessError(f"--trials {trials}: must be >= 1")
    return [check_folder(path, trials, cache_dir) for path in run_folders(folder)]


def _committed_rows(folder: Path) -> list[dict]:
    path = folder / "trials.csv"
    try:
        with open(path, newline="", encoding="utf-8") as handle:
            rows = list(csv.DictReader(handle))
    except OSError as exc:
        raise HarnessError(f"{path}: cannot read ({exc.strerror or exc})") from exc
    if not rows or "trial_id" not in rows[0]:
        raise HarnessError(f"{path}: no trials to reproduce")
    return rows


def _spec(row: dict) -> TrialSpec:
    try:
        controller, pose, repeat = row["controller"], int(row["pose"]), int(row["repeat"])
        pile = int(row.get("pile") or 0)
    except (KeyError, ValueError) as exc:
        raise HarnessError(f"trials.csv: row {row.get('trial_id')!r}: no controller, pose and repeat") from exc
    return TrialSpec(trial_id(controller, pose, repeat, pile), controller, pose, repeat, video=False, pile=pile)


def folder_version(folder: Path, cfg: ExperimentConfig, rows: list[dict]) -> int | None:
    """The record version of the folder's trials: the manifest's, else dated by config hash."""
    manifest = read_json(folder / "manifest.json") or {}
    if isinstance(manifest.get("record_version"), int):
        return manifest["record_version"]
    return record_version_of({"config_hash": rows[0].get("config_hash"), "record_version": None}, cfg, _spec(rows[0]))


def recorded_recipe(folder: Path, rows: list[dict]) -> str | None:
    """The recipe content hash the folder recorded (manifest, else trials.csv), or None."""
    manifest = read_json(folder / "manifest.json") or {}
    recorded = ((manifest.get("world") or {}).get("build") or {}).get("recipe_sha256")
    if recorded:
        return recorded
    hashes = {r.get("recipe_sha256") for r in rows if r.get("recipe_sha256")}
    return hashes.pop() if len(hashes) == 1 else None


def check_folder(folder: Path, trials: int, cache_dir: Path | None = None) -> FolderCheck:
    folder = Path(folder)
    cfg = load_experiment(folder / "config.resolved.yaml")
    rows = _committed_rows(folder)
    result = FolderCheck(folder)
    version = folder_version(folder, cfg, rows)
    if version != RECORD_VERSION:
        manifest = read_json(folder / "manifest.json") or {}
        commit = manifest.get("git_commit") or "unknown"
        raise HarnessError(
            f"{folder}: its trials are at record version {version if version is not None else 'unknown'}, this "
            f"harness writes {RECORD_VERSION}; check it with the code of commit {commit} (the commit its manifest records)"
        )
    manifest = read_json(folder / "manifest.json") or {}
    recorded_key = ((manifest.get("world") or {}).get("build") or {}).get("key")
    with tempfile.TemporaryDirectory(prefix="harness-reproduce-") as scratch:
        cache_dir = Path(scratch) / "cache" if cache_dir is None else Path(cache_dir)
        seed = world_seed(cfg.seed, cfg.world.seed)
        _, info = prepare_world(cfg.world, seed, cache_dir)
        result.lines.append(_world_line(info, recorded_key, recorded_recipe(folder, rows), result))
        offsets = friction_offsets(cfg, cache_dir)
        result.lines.append(_offsets_line(manifest.get("friction_offsets") or {}, offsets, result))
        code = code_provenance()
        for row in rows[:trials]:
            spec = _spec(row)
            own = controller_offsets(cfg, spec.controller, offsets, cache_dir)
            record = execute_trial(cfg, spec, Path(scratch) / "trials" / spec.trial_id, own, cache_dir, plots=False, code=code)
            check = compare_row(row, row_from_record(record))
            check.divergence = _divergence(folder / "trials" / spec.trial_id / "timeseries.npz", Path(scratch) / "trials" / spec.trial_id / "timeseries.npz")
            result.trials.append(check)
    return result


def _world_line(info: dict, recorded_key: str | None, recorded_sha: str | None, result: FolderCheck) -> str:
    built = info["recipe_sha256"]
    key_text = ""
    if recorded_key and recorded_key != info["key"]:
        key_text = f"; the folder's world key was {recorded_key}, this code's is {info['key']} (the recipe format changed)"
    if recorded_sha is None:
        return (
            f"world {info['key']}: recipe {built[:16]}... rebuilt from the recorded config and seed; the folder did not "
            f"record a recipe hash, so the rerun below is the check{key_text}"
        )
    if recorded_sha != built:
        result.world_matches = False
        return f"world {info['key']}: recipe {built[:16]}... DIFFERS from the recorded {recorded_sha[:16]}...{key_text}"
    return f"world {info['key']}: recipe {built[:16]}... matches the recorded hash{key_text}"


def _offsets_line(recorded: dict, offsets: dict, result: FolderCheck) -> str:
    pairs = [(plane, recorded.get(plane), offsets[plane]) for plane in ("lateral", "dorsal")]
    if any(old is None for _, old, _ in pairs):
        return "friction offsets: not recorded in the manifest; the trials' rows below carry them"
    differing = [f"{plane} {old!r} -> {new!r}" for plane, old, new in pairs if float(old) != float(new)]
    if differing:
        result.world_matches = False
        return "friction offsets DIFFER: " + ", ".join(differing)
    return "friction offsets: match bit for bit"


def compare_row(committed: dict, rerun: dict) -> TrialCheck:
    """Compare the COMPARED cells present in the committed row with the rerun's cells."""
    check = TrialCheck(committed["trial_id"])
    for column in COMPARED:
        if column not in committed:
            continue
        check.compared += 1
        mine = _fmt(rerun.get(column))
        if committed[column] != mine:
            check.differences.append((column, committed[column], mine))
    return check


def _divergence(committed: Path, rerun: Path) -> str:
    if not committed.is_file():
        return "the folder does not hold this trial's time series (timeseries.npz), so where they diverge is not known"
    with np.load(committed, allow_pickle=False) as old, np.load(rerun, allow_pickle=False) as new:
        t = np.asarray(new["t"])
        first, name = None, None
        for key in sorted(set(old.files) & set(new.files)):
            a, b = np.asarray(old[key]), np.asarray(new[key])
            if a.shape != b.shape:
                length = min(len(a), len(b))
                a, b = a[:length], b[:length]
            if a.shape != b.shape:
                continue
            differs = ~((a == b) | (np.isnan(a) & np.isnan(b))) if a.dtype.kind == "f" else a != b
            rows = np.flatnonzero(differs.reshape(len(a), -1).any(axis=1)) if a.ndim else np.flatnonzero(differs)
            if rows.size and (first is None or rows[0] < first):
                first, name = int(rows[0]), key
        if first is None:
            return "time series identical"
        return f"time series first differ at sample {first} (t = {float(t[min(first, len(t) - 1)]):.3f} s), in {name}"


def report_text(checks: list[FolderCheck]) -> tuple[str, bool]:
    """The report printed by `harness reproduce`, and whether everything matched."""
    lines, ok = [], True
    for check in checks:
        lines.append(f"{check.folder}:")
        lines += [f"  {line}" for line in check.lines]
        for trial in check.trials:
            if trial.matches:
                lines.append(f"  {trial.trial_id}: matches, {trial.compared} values bit for bit")
            else:
                shown = ", ".join(f"{c} {old or '(empty)'} -> {new or '(empty)'}" for c, old, new in trial.differences[:4])
                more = f" and {len(trial.differences) - 4} more" if len(trial.differences) > 4 else ""
                lines.append(f"  {trial.trial_id}: DIFFERS in {len(trial.differences)} of {trial.compared} values: {shown}{more}")
            if trial.divergence and not (trial.matches and trial.divergence.startswith("the folder does not")):
                lines.append(f"    {trial.divergence}")
        ok = ok and check.matches
        matched = sum(t.matches for t in check.trials)
        lines.append(f"  {matched} of {len(check.trials)} trial(s) reproduced bit for bit")
    return "\n".join(lines) + "\n", ok
