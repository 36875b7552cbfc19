"""The batch runner behind `harness run`: trials in parallel worker processes, resumable.

Layout of a run folder (results/<experiment>/ or --out):

    config.resolved.yaml      every field explicit; `harness run` accepts it as is
    manifest.json             git commit, versions, host, times, counts, calibration
    trials.csv, summary.csv, summary.md, fig5_velocity.png
    trials/<trial_id>/trial.json, timeseries.npz, absition.png, video.mp4, frames.npz

Every file is written atomically. A trial whose `trial.json` exists with the same config hash
is finished and skipped on a rerun (resume); `--fresh` deletes the old trials first. Workers are
recycled every `RECYCLE_EVERY` trials: PyBullet keeps memory for every mesh collision shape made
from vertices (4.1 MiB per 350-rock build when rocks were built that way). Frozen rocks are now
read from OBJ files and no longer grow a process (0.0 MiB per build, measured over 8 builds of a
350-rock pile), but loose rocks still use vertices, so workers are still recycled. Each trial owns
its seeds and client, so results do not depend on the number of workers or their order.
"""

from __future__ import annotations

import datetime as dt
import errno
import logging
import multiprocessing as mp
import os
import platform
import shutil
import subprocess
import sys
import time
import traceback
from dataclasses import dataclass
from pathlib import Path

from harness.batch.seeds import trial_seeds, world_seed
from harness.config.load import canonical_hash, dump_resolved
from harness.config.schema import ExperimentConfig
from harness.errors import HarnessError
from harness.outputs.records import atomic_write_json, atomic_write_npz, atomic_write_text, read_json

log = logging.getLogger(__name__)

RECYCLE_EVERY = 4
RECORD_VERSION = 1
_HASH_EXCLUDE = {"name": True, "controllers": True, "video": True, "trial": {"poses", "repeats", "wall_time_limit_s"}}


@dataclass(frozen=True)
class TrialSpec:
    trial_id: str
    controller: str
    pose: int
    repeat: int
    video: bool


def trial_id(controller: str, pose: int, repeat: int) -> str:
    return f"{controller}_p{pose:02d}_r{repeat:02d}"


def config_hash(cfg: ExperimentConfig, spec: TrialSpec) -> str:
    """Hash of everything that changes this trial's result (not video, not the batch size)."""
    payload = cfg.model_dump(mode="json", exclude=_HASH_EXCLUDE)
    return canonical_hash({"v": RECORD_VERSION, "cfg": payload, "controller": spec.controller, "pose": spec.pose, "repeat": spec.repeat})


def _flatten(data, prefix: str = "") -> dict:
    out = {}
    for key, value in data.items():
        name = f"{prefix}{key}"
        if isinstance(value, dict):
            out.update(_flatten(value, name + "."))
        else:
            out[name] = value
    return out


def check_same_experiment(cfg: ExperimentConfig, out_dir: Path) -> None:
    """Refuse to mix trials of different configs in one folder (finished results would be lost).

    Extending a batch (more poses, repeats or controllers) or changing video settings is fine."""
    from harness.config.load import load_experiment

    resolved = out_dir / "config.resolved.yaml"
    if not resolved.exists() or not (out_dir / "trials").is_dir():
        return
    try:
        old = load_experiment(resolved)
    except HarnessError:
        return
    before = _flatten(old.model_dump(mode="json", exclude=_HASH_EXCLUDE))
    after = _flatten(cfg.model_dump(mode="json", exclude=_HASH_EXCLUDE))
    changed = sorted(k for k in before.keys() | after.keys() if before.get(k) != after.get(k))
    if changed:
        shown = ", ".join(changed[:4]) + (f" and {len(changed) - 4} more" if len(changed) > 4 else "")
        raise HarnessError(
            f"{out_dir}: holds trials of a different config ({shown} changed); "
            "use --fresh to replace them, or --out for a new folder"
        )


def plan_trials(cfg: ExperimentConfig, video: bool) -> list[TrialSpec]:
    """Every trial of the experiment, pose-major so early results cover every controller."""
    specs = []
    for pose in range(cfg.trial.poses):
        for repeat in range(cfg.trial.repeats):
            for controller in cfg.controllers:
                wants_video = video and cfg.video.enabled and (cfg.video.which == "all" or repeat == 0)
                specs.append(TrialSpec(trial_id(controller, pose, repeat), controller, pose, repeat, wants_video))
    return specs


def is_finished(trial_dir: Path, expected_hash: str) -> bool:
    record = read_json(trial_dir / "trial.json")
    return record is not None and record.get("config_hash") == expected_hash and record.get("status") in ("ok", "failed")


# ----------------------------------------------------------------------------- worker side ---
def _run_one(job: tuple) -> dict:
    """Worker entry: run one trial, write its folder, return its record. Never raises."""
    cfg_data, spec, out_dir, offsets, cache_dir, plots = job
    cfg = ExperimentConfig.model_validate(cfg_data)
    trial_dir = Path(out_dir) / "trials" / spec.trial_id
    return execute_trial(cfg, spec, trial_dir, offsets, Path(cache_dir) if cache_dir else None, plots)


def execute_trial(cfg: ExperimentConfig, spec: TrialSpec, trial_dir: Path, offsets: dict, cache_dir: Path | None, plots: bool = True) -> dict:
    from harness.sim.trial import run_trial

    seeds = trial_seeds(cfg.seed, cfg.world.seed, spec.pose, spec.repeat)
    started = dt.datetime.now(dt.timezone.utc).isoformat(timespec="seconds")
    record = {
        "trial_id": spec.trial_id,
        "controller": spec.controller,
        "pose": spec.pose,
        "repeat": spec.repeat,
        "world": cfg.world.type,
        "world_seed": seeds.world,
        "seeds": seeds.as_record(),
        "config_hash": config_hash(cfg, spec),
        "friction_offset_rad": {"lateral": offsets["lateral"], "dorsal": offsets["dorsal"]},
        "friction_offset_source": offsets.get("source"),
        "started": started,
        "host": platform.node(),
        "pid": os.getpid(),
    }
    trial_dir.mkdir(parents=True, exist_ok=True)
    wall0 = time.perf_counter()
    try:
        result = run_trial(
            cfg,
            spec.controller,
            spec.pose,
            seeds,
            (offsets["lateral"], offsets["dorsal"]),
            cache_dir,
            video_dir=trial_dir if spec.video else None,
        )
    except Exception as exc:  # a crashed trial is recorded, the batch goes on
        record.update(
            status="failed",
            reason=f"exception: {exc.__class__.__name__}: {exc}",
            error=traceback.format_exc(),
            metrics={"wall_s": time.perf_counter() - wall0},
            pose_record=None,
            video=None,
        )
        atomic_write_json(trial_dir / "trial.json", record)
        return record
    atomic_write_npz(trial_dir / "timeseries.npz", result.timeseries)
    plot_error = None
    if plots:
        try:
            from harness.outputs.plots import absition_plot

            absition_plot(result.timeseries, cfg, spec.controller, trial_dir / "absition.png", title=spec.trial_id)
        except Exception as exc:  # a plot failure must not lose the trial
            plot_error = f"{exc.__class__.__name__}: {exc}"
    record.update(
        status=result.status,
        reason=result.reason,
        error=None,
        metrics=result.metrics,
        pose_record=result.pose,
        video=result.video,
        plot_error=plot_error,
        finished=dt.datetime.now(dt.timezone.utc).isoformat(timespec="seconds"),
    )
    atomic_write_json(trial_dir / "trial.json", record)
    return record


# ----------------------------------------------------------------------------- parent side ---
def _git_commit() -> str | None:
    try:
        out = subprocess.run(
            ["git", "rev-parse", "HEAD"], cwd=Path(__file__).resolve().parent, capture_output=True, text=True, timeout=5
        )
        commit = out.stdout.strip() if out.returncode == 0 else None
        dirty = subprocess.run(
            ["git", "status", "--porcelain", "--untracked-files=no"],
            cwd=Path(__file__).resolve().parent, capture_output=True, text=True, timeout=5,
        )
        if commit and dirty.returncode == 0 and dirty.stdout.strip():
            commit += "+dirty"
        return commit
    except (OSError, subprocess.SubprocessError):
        return None


def _versions() -> dict:
    from importlib import metadata

    out = {"python": platform.python_version()}
    for name in ("harness", "pybullet", "numpy", "trimesh", "opencv-python-headless", "pydantic", "matplotlib", "pyyaml"):
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = None
    return out


def _host() -> dict:
    return {"node": platform.node(), "platform": platform.platform(), "machine": platform.machine(), "cpus": os.cpu_count()}


def _prebuild_world(cfg: ExperimentConfig, cache_dir: Path | None) -> dict:
    """Build (or load) the world recipe once in the parent so workers hit the cache."""
    from harness.worlds import world_recipe

    _, info = world_recipe(cfg.world, world_seed(cfg.seed, cfg.world.seed), cache_dir)
    return info


class _Progress:
    """tqdm bar with ETA on a terminal; plain log lines otherwise."""

    def __init__(self, total: int, initial: int):
        self.total, self.done = total, initial
        self.bar = None
        if sys.stderr.isatty():
            from tqdm import tqdm

            self.bar = tqdm(total=total, initial=initial, unit="trial", dynamic_ncols=True)
        self.t0 = time.perf_counter()
        self.ran = 0

    def update(self, record: dict) -> None:
        self.done += 1
        self.ran += 1
        status = record.get("status")
        vel = (record.get("metrics") or {}).get("velocity_bl_per_min")
        text = f"{record['trial_id']} {status}" + (f" {vel:.2f} BL/min" if isinstance(vel, float) else "")
        if self.bar is not None:
            self.bar.set_postfix_str(text)
            self.bar.update(1)
        else:
            rate = (time.perf_counter() - self.t0) / self.ran
            eta = rate * (self.total - self.done)
            log.info("[%d/%d] %s (eta %.0f s)", self.done, self.total, text, eta)
            if record.get("status") == "failed":
                log.info("    reason: %s", record.get("reason"))

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


def run_batch(
    cfg: ExperimentConfig,
    out_dir: Path,
    workers: int | None = None,
    video: bool = True,
    fresh: bool = False,
    retry_failed: bool = False,
    cache_dir: Path | None = None,
    plots: bool = True,
) -> int:
    """Run every trial of cfg into out_dir. Returns the exit code: 0 all ok, 1 some failed."""
    from harness.outputs.tables import write_tables
    from harness.sim.calibration import friction_offsets

    started = dt.datetime.now(dt.timezone.utc).isoformat(timespec="seconds")
    out_dir = Path(out_dir)
    workers = max(1, workers or os.cpu_count() or 1)
    if not fresh:
        check_same_experiment(cfg, out_dir)
    # Build the world and calibrate before anything is written: an impossible world leaves no
    # results folder behind.
    world_info = _prebuild_world(cfg, cache_dir)
    offsets = friction_offsets(cfg, cache_dir)
    log.info("friction offsets: lateral %.4f rad (%s), dorsal %.4f rad (%s)", offsets["lateral"], offsets["source"]["lateral"], offsets["dorsal"], offsets["source"]["dorsal"])
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
        if fresh and (out_dir / "trials").exists():
            log.info("--fresh: removing %s", out_dir / "trials")
            shutil.rmtree(out_dir / "trials")
        atomic_write_text(out_dir / "config.resolved.yaml", dump_resolved(cfg))
    except OSError as exc:
        raise HarnessError(f"{out_dir}: cannot write results ({exc.strerror or exc})") from exc

    specs = plan_trials(cfg, video)
    todo = []
    for spec in specs:
        trial_dir = out_dir / "trials" / spec.trial_id
        record = read_json(trial_dir / "trial.json")
        finished = is_finished(trial_dir, config_hash(cfg, spec))
        if finished and retry_failed and record and record.get("status") == "failed":
            finished = False
        if not finished:
            todo.append(spec)
    skipped = len(specs) - len(todo)
    if skipped:
        log.info("resume: %d of %d trials already finished, %d to run", skipped, len(specs), len(todo))
    manifest = {
        "experiment": cfg.name,
        "git_commit": _git_commit(),
        "versions": _versions(),
        "host": _host(),
        "started": started,
        "finished": None,
        "workers": workers,
        "trials": {"planned": len(specs), "skipped_finished": skipped, "to_run": len(todo)},
        "world": {"type": cfg.world.type, "seed": world_seed(cfg.seed, cfg.world.seed), "build": world_info},
        "friction_offsets": offsets,
        "argv": sys.argv,
    }
    atomic_write_json(out_dir / "manifest.json", manifest)

    cfg_data = cfg.model_dump(mode="json")
    jobs = [(cfg_data, spec, str(out_dir), offsets, str(cache_dir) if cache_dir else None, plots) for spec in todo]
    progress = _Progress(len(specs), skipped)
    wall0 = time.perf_counter()
    try:
        if workers == 1 or len(jobs) <= 1:
            for job in jobs:
                progress.update(_run_one(job))
        else:
            ctx = mp.get_context("spawn")
            with ctx.Pool(processes=min(workers, len(jobs)), maxtasksperchild=RECYCLE_EVERY) as pool:
                for record in pool.imap_unordered(_run_one, jobs, chunksize=1):
                    progress.update(record)
    except OSError as exc:
        if exc.errno == errno.ENOSPC:
            raise HarnessError(f"{out_dir}: disk full; finished trials are kept, rerun to resume") from exc
        raise
    finally:
        progress.close()

    try:
        table = write_tables(out_dir, cfg)
    except OSError as exc:
        raise HarnessError(f"{out_dir}: cannot write the tables ({exc.strerror or exc}); trials are kept") from exc
    manifest["finished"] = dt.datetime.now(dt.timezone.utc).isoformat(timespec="seconds")
    manifest["wall_s"] = time.perf_counter() - wall0
    manifest["trials"].update(table["counts"])
    atomic_write_json(out_dir / "manifest.json", manifest)
    print(table["markdown"])
    failed = table["failed"]
    if failed:
        print(f"\n{len(failed)} trial(s) failed:", file=sys.stderr)
        for trial, reason in failed:
            print(f"  {trial}: {reason}", file=sys.stderr)
        return 1
    return 0
