"""The batch runner behind `harness run`: trials in parallel worker processes, resumable.

Layout of a run folder (results/<experiment>/ or --out):

    config.resolved.yaml      every field explicit; `harness run` accepts it as is
    manifest.json             git commit, versions, host, times, counts, calibration
    trials.csv, summary.csv, summary.md, fig5_velocity.png
    trials/<trial_id>/trial.json, timeseries.npz, absition.png, video.webm, frames.npz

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
import signal
import subprocess
import sys
import time
import traceback
from pathlib import Path

from harness.config.load import dump_resolved
from harness.config.schema import ExperimentConfig
from harness.core.atomic import atomic_write_json, atomic_write_npz, atomic_write_text, read_json
from harness.core.errors import HarnessError
from harness.core.seeds import trial_seeds, world_seed
from harness.experiment.plan import TrialSpec, check_same_experiment, config_hash, is_finished, plan_trials
from harness.experiment.plots import absition_plot
from harness.experiment.prepare import prepare_world
from harness.experiment.progress import ProgressLine
from harness.experiment.tables import write_tables
from harness.experiment.video import VideoObserver
from harness.sim.calibration import friction_offsets
from harness.sim.trial import run_trial

log = logging.getLogger(__name__)

RECYCLE_EVERY = 4


# ----------------------------------------------------------------------------- worker side ---
def _ignore_sigint() -> None:
    """Pool initializer: workers ignore Ctrl-C, so only the parent handles it (it terminates the
    pool) and no worker prints its own traceback."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _run_one(job: tuple, progress=None) -> dict:
    """Worker entry: run one trial, write its folder, return its record. Never raises."""
    cfg_data, spec, out_dir, offsets, cache_dir, plots = job
    cfg = ExperimentConfig.model_validate(cfg_data)
    trial_dir = Path(out_dir) / "trials" / spec.trial_id
    return execute_trial(cfg, spec, trial_dir, offsets, Path(cache_dir) if cache_dir else None, plots, progress)


def execute_trial(
    cfg: ExperimentConfig, spec: TrialSpec, trial_dir: Path, offsets: dict, cache_dir: Path | None, plots: bool = True,
    progress=None,
) -> dict:
    """Run one trial into trial_dir (records, time series, plot, video) and return its record.
    A trial that raises is recorded as failed with the exception; the caller goes on.
    progress: `run_trial`'s progress(t, duration) callback."""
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
    observer = None
    try:
        if spec.video:
            centre = cfg.world.start_region.center_m
            observer = VideoObserver(cfg.video, trial_dir, overview_target=(centre[0], centre[1], 0.0))
        result = run_trial(
            cfg, spec.controller, spec.pose, seeds, (offsets["lateral"], offsets["dorsal"]), cache_dir, observer=observer,
            progress=progress,
        )
    except BaseException as exc:
        if observer is not None:  # an unfinished video leaves no file under its final name
            observer.discard()
        if not isinstance(exc, Exception):  # Ctrl-C, SystemExit: stop the batch
            raise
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
    atomic_write_npz(trial_dir / "timeseries.npz", result.timeseries.to_arrays())
    plot_error = None
    if plots:
        try:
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
    _, info = prepare_world(cfg.world, world_seed(cfg.seed, cfg.world.seed), cache_dir)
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

    def trial(self, trial_id: str):
        """run_trial's progress(t, duration) callback for a trial run in this process: the
        bar's postfix on a terminal, a log line every LOG_EVERY_S otherwise."""
        if self.bar is None:
            return ProgressLine(trial_id).trial
        last = [-float("inf")]

        def show(t: float, duration: float) -> None:
            now = time.monotonic()
            if now - last[0] >= 1.0:
                last[0] = now
                self.bar.set_postfix_str(f"{trial_id} {t:.0f}/{duration:.0f} s")

        return show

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
    _prepare_folder(cfg, out_dir, fresh)
    specs = plan_trials(cfg, video)
    todo = _unfinished(cfg, specs, out_dir, retry_failed)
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
    wall0 = time.perf_counter()
    _execute(jobs, workers, _Progress(len(specs), skipped), out_dir)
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


def _prepare_folder(cfg: ExperimentConfig, out_dir: Path, fresh: bool) -> None:
    """Create out_dir (emptying its trials with fresh) and write the resolved config."""
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
        if fresh and (out_dir / "trials").exists():
            log.info("--fresh: removing %s", out_dir / "trials")
            shutil.rmtree(out_dir / "trials")
        atomic_write_text(out_dir / "config.resolved.yaml", dump_resolved(cfg))
    except OSError as exc:
        raise HarnessError(f"{out_dir}: cannot write results ({exc.strerror or exc})") from exc


def _unfinished(cfg: ExperimentConfig, specs: list[TrialSpec], out_dir: Path, retry_failed: bool) -> list[TrialSpec]:
    """The specs whose trial is not finished under this config (resume)."""
    todo = []
    for spec in specs:
        trial_dir = out_dir / "trials" / spec.trial_id
        finished = is_finished(trial_dir, config_hash(cfg, spec))
        if finished and retry_failed:
            record = read_json(trial_dir / "trial.json")
            finished = not (record and record.get("status") == "failed")
        if not finished:
            todo.append(spec)
    return todo


def _execute(jobs: list[tuple], workers: int, progress: "_Progress", out_dir: Path) -> None:
    """Run the jobs, in this process or in a pool of spawned, recycled workers."""
    try:
        if workers == 1 or len(jobs) <= 1:
            for job in jobs:
                progress.update(_run_one(job, progress.trial(job[1].trial_id)))
        else:
            ctx = mp.get_context("spawn")
            pool_args = dict(processes=min(workers, len(jobs)), maxtasksperchild=RECYCLE_EVERY, initializer=_ignore_sigint)
            with ctx.Pool(**pool_args) as pool:
                for record in pool.imap_unordered(_run_one, jobs, chunksize=1):
                    progress.update(record)
    except OSError as exc:
        if exc.errno == errno.ENOSPC:
            raise HarnessError(f"{out_dir}: disk full; finished trials are kept, rerun to resume") from exc
        raise
    finally:
        progress.close()
