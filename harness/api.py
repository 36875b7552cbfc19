"""The Python API: run experiments and trials, and load results as pandas DataFrames.

    import harness
    r = harness.load("results/paper/rock_pile")
    r.trials            # one row per trial: the columns of trials.csv, typed
    r.paired()          # every controller against NC: mean difference, 95 % interval, wins
    r.series("NC_p00_r00")   # the trial's TrialSeries (where the folder holds it)

`run` does what `harness run` does (resume, lock, records, tables) and returns the folder's
`Results`; `run_trial` runs one trial in this process without a results folder. `load` reads a
run folder (`Results`) or a sweep folder (`SweepResults`); a committed folder with only its
tables loads too, and `series` then says that the time series are not there.

This module sits with the command line at the top of the layers: it calls the experiment layer
and never the other way round; `harness/__init__.py` imports it on first use of one of its names. Documented in docs/API.md.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterable, Sequence

import pandas as pd
import yaml

from harness.config.load import apply_overrides, load_experiment
from harness.config.schema import ExperimentConfig
from harness.core.errors import HarnessError
from harness.core.paths import default_cache_dir
from harness.core.seeds import trial_seeds
from harness.experiment.batch import run_batch
from harness.experiment.stats import paired_comparisons
from harness.experiment.sweep import SWEEP_FILE
from harness.experiment.tables import _controllers
from harness.sim.calibration import friction_offsets
from harness.sim.timeseries import load_timeseries
from harness.sim.trial import run_trial as simulate

INT_COLUMNS = ("pile", "pose", "repeat", "world_seed", "record_version", "lateral_switches", "dorsal_switches",
               "self_contact_events", "video_frames")  # fmt: skip
"""trials.csv columns read as (nullable) integers; the text columns are below, every other is a float."""
TEXT_COLUMNS = ("trial_id", "world", "controller", "status", "reason", "video_file", "video_status", "config_hash",
                "recipe_sha256", "point_id")  # fmt: skip


def _typed(frame: pd.DataFrame) -> pd.DataFrame:
    """trials.csv as read with every cell a string: integers as Int64, text as str (empty -> ""),
    every other column as float64 (empty -> NaN)."""
    out = frame.copy()
    for column in out.columns:
        if column in TEXT_COLUMNS:
            out[column] = out[column].fillna("").astype(str)
        elif column in INT_COLUMNS:
            out[column] = pd.to_numeric(out[column], errors="coerce").astype("Int64")
        else:
            out[column] = pd.to_numeric(out[column], errors="coerce").astype("float64")
    return out


def _read_table(path: Path) -> pd.DataFrame:
    return pd.read_csv(path, dtype=str, keep_default_na=False, na_values=[""])


def _rows(frame: pd.DataFrame) -> list[dict]:
    """The frame's rows as the dicts `experiment.stats` takes (NaN velocity where missing)."""
    rows = []
    for record in frame.to_dict("records"):
        velocity = record.get("velocity_bl_per_min")
        rows.append({
            "controller": record["controller"], "pose": int(record["pose"]), "repeat": int(record["repeat"]),
            "pile": int(record["pile"]) if "pile" in record and not pd.isna(record["pile"]) else 0, "status": record["status"],
            "velocity_bl_per_min": float(velocity) if velocity is not None and not pd.isna(velocity) else math.nan,
        })  # fmt: skip
    return rows


def paired_frame(trials: pd.DataFrame, reference: str = "NC", controllers: Sequence[str] | None = None) -> pd.DataFrame:
    """Every controller of `trials` against `reference`: one row per controller with the columns of
    `experiment.stats.PairedComparison` (the summary's paired comparison, the same numbers)."""

    rows = _rows(trials)
    names = list(controllers) if controllers is not None else _controllers(rows)
    return pd.DataFrame([c.as_dict() for c in paired_comparisons(rows, reference, names)])


@dataclass
class TrialResult:
    """One trial run by `run_trial`: its metrics, time series and status."""

    controller: str
    pose: int
    repeat: int
    status: str
    reason: str | None
    metrics: dict
    series: Any
    """the trial's `TrialSeries`"""


class Results:
    """A run folder: `trials`, `summary`, `paired()`, `series(trial_id)`, `config`, `manifest`."""

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        if not (self.path / "trials.csv").is_file():
            raise HarnessError(f"{self.path}: not a results folder (no trials.csv)")
        self._trials: pd.DataFrame | None = None

    def __repr__(self) -> str:
        return f"Results({str(self.path)!r}, {len(self.trials)} trials)"

    @property
    def trials(self) -> pd.DataFrame:
        """One row per trial, the columns of trials.csv typed (`INT_COLUMNS`, `TEXT_COLUMNS`, the
        rest floats)."""
        if self._trials is None:
            self._trials = _typed(_read_table(self.path / "trials.csv"))
        return self._trials

    @property
    def summary(self) -> pd.DataFrame:
        """summary.csv as written by the run (one row per controller)."""
        path = self.path / "summary.csv"
        if not path.is_file():
            raise HarnessError(f"{self.path}: no summary.csv (rebuild it with `harness table {self.path}`)")
        return pd.read_csv(path)

    def paired(self, reference: str = "NC") -> pd.DataFrame:
        """Every controller against `reference` (`paired_frame`)."""
        return paired_frame(self.trials, reference)

    @property
    def config(self) -> ExperimentConfig | None:
        """The resolved config the trials ran with (None when the folder has none)."""
        path = self.path / "config.resolved.yaml"
        return load_experiment(path) if path.is_file() else None

    @property
    def manifest(self) -> dict:
        path = self.path / "manifest.json"
        return json.loads(path.read_text(encoding="utf-8")) if path.is_file() else {}

    def series(self, trial_id: str):
        """The trial's `TrialSeries`, loaded from its timeseries.npz."""

        if trial_id not in set(self.trials["trial_id"]):
            raise HarnessError(f"{self.path}: no trial {trial_id!r} in trials.csv")
        path = self.path / "trials" / trial_id / "timeseries.npz"
        if not path.is_file():
            raise HarnessError(
                f"{self.path}: the time series of {trial_id} are not in this folder (a committed folder keeps "
                f"only its tables; rerun it with `harness run {self.path / 'config.resolved.yaml'} --out {self.path}`)"
            )
        return load_timeseries(path)


class SweepResults:
    """A sweep folder: `points` (points.csv), `trials` (every point's trials with its point id and
    swept values), `point(point_id)` (that point's `Results`) and `paired()` per point."""

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        if not (self.path / "points.csv").is_file():
            raise HarnessError(f"{self.path}: not a sweep folder (no points.csv)")

    def __repr__(self) -> str:
        return f"SweepResults({str(self.path)!r}, {len(self._point_values())} points)"

    @property
    def points(self) -> pd.DataFrame:
        return pd.read_csv(self.path / "points.csv")

    @property
    def keys(self) -> list[str]:
        """The swept config keys, in the sweep file's order."""
        return list(self._resolved().get("keys") or [])

    def point(self, point_id: str) -> Results:
        return Results(self.path / "points" / point_id)

    @property
    def trials(self) -> pd.DataFrame:
        """Every point's trials, with `point_id` and one column per swept key (its value at the point)."""
        frame = _typed(_read_table(self.path / "trials.csv"))
        values = self._point_values()
        for key in self.keys:
            frame[key] = [values.get(pid, {}).get(key) for pid in frame["point_id"]]
        return frame

    def _resolved(self) -> dict:
        """sweep.resolved.yaml: the sweep as run, its swept keys and every point's id and values."""

        path = self.path / SWEEP_FILE
        return (yaml.safe_load(path.read_text(encoding="utf-8")) or {}) if path.is_file() else {}

    def _point_values(self) -> dict[str, dict]:
        return {p["id"]: p.get("values", {}) for p in self._resolved().get("points") or []}

    def paired(self, reference: str = "NC") -> pd.DataFrame:
        """`paired_frame` of every point, with its point id and swept values."""
        frames = []
        trials = self.trials
        for point_id, group in trials.groupby("point_id", sort=True):
            frame = paired_frame(group, reference)
            frame.insert(0, "point_id", point_id)
            for key in self.keys:
                frame[key] = group[key].iloc[0]
            frames.append(frame)
        return pd.concat(frames, ignore_index=True) if frames else pd.DataFrame()


def load(path: str | Path) -> Results | SweepResults:
    """A results folder: `SweepResults` for a sweep folder (points.csv), else `Results`."""
    path = Path(path)
    if not path.is_dir():
        raise HarnessError(f"{path}: no such results folder")
    if (path / "points.csv").is_file():
        return SweepResults(path)
    return Results(path)


def _config(config: str | Path | ExperimentConfig, overrides: Iterable[str]) -> ExperimentConfig:
    if isinstance(config, ExperimentConfig):
        if list(overrides):

            return ExperimentConfig.model_validate(apply_overrides(config.model_dump(mode="json"), list(overrides)))
        return config
    return load_experiment(config, list(overrides))


def run(
    config: str | Path | ExperimentConfig,
    set: Iterable[str] = (),  # noqa: A002 - the command line's --set
    out: str | Path | None = None,
    workers: int = 1,
    video: bool = False,
    cache_dir: str | Path | None = None,
    fresh: bool = False,
) -> Results:
    """Run an experiment as `harness run` does (resumes, locks, writes records and tables) into
    `out` (default results/<name>); returns its `Results`. Trials that fail are in the results
    with status "failed"; bad input raises HarnessError."""

    cfg = _config(config, set)
    folder = Path(out) if out is not None else Path("results") / cfg.name
    run_batch(cfg, folder, workers=workers, video=video, fresh=fresh, cache_dir=_cache(cache_dir), plots=False)
    return Results(folder)


def run_trial(
    config: str | Path | ExperimentConfig,
    controller: str,
    pose: int = 0,
    repeat: int = 0,
    set: Iterable[str] = (),  # noqa: A002 - the command line's --set
    cache_dir: str | Path | None = None,
    pile: int = 0,
) -> TrialResult:
    """One trial in this process, without a results folder: the same seeds, world, calibration
    and metrics as that trial of a run of `config` (a variant's name runs the variant)."""

    cfg = _config(config, set)
    if controller not in cfg.controllers:
        raise HarnessError(f"controller {controller!r}: not among the config's controllers {cfg.controllers}")
    if not (0 <= pose < cfg.trial.poses and 0 <= repeat < cfg.trial.repeats and 0 <= pile < cfg.trial.piles):
        raise HarnessError(
            f"pile {pile}, pose {pose}, repeat {repeat}: the config has {cfg.trial.piles} pile(s), {cfg.trial.poses} poses "
            f"and {cfg.trial.repeats} repeats"
        )
    cache = _cache(cache_dir)
    run_cfg, law = cfg.for_controller(controller)
    offsets = friction_offsets(run_cfg, cache)
    seeds = trial_seeds(cfg.seed, cfg.world.seed, pose, repeat, pile)
    result = simulate(run_cfg, law, pose, seeds, (offsets["lateral"], offsets["dorsal"]), cache)
    return TrialResult(controller, pose, repeat, result.status, result.reason, dict(result.metrics), result.timeseries)


def _cache(cache_dir: str | Path | None) -> Path:
    return Path(cache_dir) if cache_dir is not None else default_cache_dir()
