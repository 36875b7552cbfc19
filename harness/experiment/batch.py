"""The batch runner behind `harness run`: trials in parallel worker processes, resumable.

Layout of a run folder (results/<experiment>/ or --out):

    config.resolved.yaml      every field explicit; `harness run` accepts it as is
    manifest.json             git commit, versions, host, times, counts, calibration, executor
                              (manifest.shard-I-of-N.json for one shard of the run)
    trials.csv, summary.csv, summary.md, fig5_velocity.png
    trials/<trial_id>/trial.json, timeseries.npz, absition.png, video.webm, frames.npz

Every file is written atomically. A trial whose `trial.json` exists with the same config hash
is finished and skipped on a rerun (resume); `--fresh` deletes the old trials first. Workers are
recycled every `RECYCLE_EVERY` trials: PyBullet keeps memory for every mesh collision shape made
from vertices (4.1 MiB per 350-rock build when rocks were built that way). Frozen rocks are now
read from OBJ files and no longer grow a process (0.0 MiB per build, measured over 8 builds of a
350-rock pile), but loose rocks still use vertices, so workers are still recycled. Each trial owns
its seeds and client, so results do not depend on the number of workers or their order.

Where the trials run is an executor (`executors.py`: this process, local workers, Ray); a
`--shard I/N` runs the I-th of N disjoint slices of the planned trials (`plan.Shard`) into the
same layout, under a per-shard lock of the folder (`lock.py`); whichever shard finishes writes
the tables from whatever trials are there.
"""

from __future__ import annotations

import datetime as dt
import errno
import logging
import os
import platform
import shutil
import subprocess
import sys
import time
import traceback
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

from harness.config.load import dump_resolved
from harness.config.schema import ExperimentConfig, VideoConfig
from harness.core.atomic import atomic_write_json, atomic_write_npz, atomic_write_text, read_json
from harness.core.errors import HarnessError
from harness.core.names import CONTROLLERS
from harness.core.plugins import search_path, use_search_path
from harness.core.seeds import trial_seeds, world_seed
from harness.experiment.executors import TRIAL_PRELOAD, JobFailed, SerialExecutor, current_node, make_executor, start_workers_early
from harness.experiment.lock import FolderLock, folder_exclusive
from harness.experiment.plan import (
    check_plugins,
    RECORD_VERSION, Shard, TrialSpec, check_record_versions, check_recipe, check_same_experiment, config_hash, is_finished,
    manifest_name, plan_trials,
)  # fmt: skip
from harness.experiment.plots import absition_plot
from harness.experiment.prepare import prepare_world
from harness.experiment.progress import ProgressLine
from harness.experiment.render import check_renderer
from harness.experiment.tables import write_tables
from harness.experiment.video import VideoObserver
from harness.robot.urdf import urdf_sha256
from harness.sim.calibration import friction_offsets
from harness.sim.trial import run_trial

log = logging.getLogger(__name__)

RECYCLE_EVERY = 4


# ----------------------------------------------------------------------------- worker side ---
def _run_one(job: tuple, progress=None) -> dict:
    """Worker entry: run one trial, write its folder, return its record. Never raises."""
    cfg_data, spec, out_dir, offsets, cache_dir, plots, code, paths = job
    use_search_path(paths)  # the parent's current directory and PYTHONPATH, where plug-ins live
    cfg = ExperimentConfig.model_validate(cfg_data)
    trial_dir = Path(out_dir) / "trials" / spec.trial_id
    return execute_trial(cfg, spec, trial_dir, offsets, Path(cache_dir) if cache_dir else None, plots, progress, code)


def _record_head(cfg: ExperimentConfig, spec: TrialSpec) -> dict:
    """The fields every trial record starts with, finished or failed: a trial on a pile other
    than 0 has its `pile`, a variant's trial the paper controller it runs (`law`)."""
    law = cfg.for_controller(spec.controller)[1]
    return {
        "trial_id": spec.trial_id,
        "controller": spec.controller,
        "pose": spec.pose,
        "repeat": spec.repeat,
        **({} if spec.pile == 0 else {"pile": spec.pile}),
        **({} if law == spec.controller else {"law": law}),
        "world": cfg.world.type,
        "config_hash": config_hash(cfg, spec),
        "record_version": RECORD_VERSION,
    }


def execute_trial(
    cfg: ExperimentConfig, spec: TrialSpec, trial_dir: Path, offsets: dict, cache_dir: Path | None, plots: bool = True,
    progress=None, code: dict | None = None,
) -> dict:
    """Run one trial into trial_dir (records, time series, plot, video) and return its record.
    A trial that raises is recorded as failed with the exception; the caller goes on.
    progress: `run_trial`'s progress(t, duration) callback. code: `code_provenance()` of the
    parent (None = looked up here)."""
    seeds = trial_seeds(cfg.seed, cfg.world.seed, spec.pose, spec.repeat, spec.pile)
    run_cfg, law = cfg.for_controller(spec.controller)
    started = dt.datetime.now(dt.timezone.utc).isoformat(timespec="seconds")
    record = {
        **_record_head(cfg, spec),
        **(code if code is not None else code_provenance()),
        "world_seed": seeds.world,
        "seeds": seeds.as_record(),
        "friction_offset_rad": {"lateral": offsets["lateral"], "dorsal": offsets["dorsal"]},
        "friction_offset_source": offsets.get("source"),
        "started": started,
        "host": platform.node(),
        "node": current_node(),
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
            run_cfg, law, spec.pose, seeds, (offsets["lateral"], offsets["dorsal"]), cache_dir, observer=observer,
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
    if plots and law in CONTROLLERS:  # a plug-in has no absition to plot
        try:
            absition_plot(result.timeseries, run_cfg, law, trial_dir / "absition.png", title=spec.trial_id)
        except Exception as exc:  # a plot failure must not lose the trial
            plot_error = f"{exc.__class__.__name__}: {exc}"
    record.update(
        recipe_sha256=result.info.get("recipe_sha256"),
        urdf_sha256=result.info.get("urdf_sha256"),
        status=result.status,
        reason=result.reason,
        error=None,
        metrics=result.metrics,
        pose_record=result.pose,
        video=result.video,
        plot_error=plot_error,
        finished=dt.datetime.now(dt.timezone.utc).isoformat(timespec="seconds"),
    )
    if "engine" in result.info:  # engine mujoco (PyBullet's records keep their fields)
        record.update(engine=result.info["engine"], mjcf_sha256=result.info["mjcf_sha256"])
    atomic_write_json(trial_dir / "trial.json", record)
    return record


def record_job_failure(failure: JobFailed) -> dict:
    """The failed record of a job whose worker died (or that raised outside execute_trial),
    written to its trial.json as execute_trial would have."""
    cfg_data, spec, out_dir, *_ = failure.job
    cfg = ExperimentConfig.model_validate(cfg_data)
    record = {
        **_record_head(cfg, spec),
        "status": "failed",
        "reason": failure.reason,
        "error": failure.error,
        "metrics": {},
        "pose_record": None,
        "video": None,
        "finished": dt.datetime.now(dt.timezone.utc).isoformat(timespec="seconds"),
    }
    atomic_write_json(Path(out_dir) / "trials" / spec.trial_id / "trial.json", record)
    return record


# ----------------------------------------------------------------------------- parent side ---
PACKAGE_DIR = Path(__file__).resolve().parents[1]
"""The `harness` package's own directory: the code whose commit a manifest records."""


def git_state(code_dir: Path = PACKAGE_DIR) -> tuple[str | None, bool]:
    """(HEAD of the git repository holding `code_dir`, whether a tracked file under `code_dir`
    differs from it); (None, False) outside a repository. Only the code counts: the tables and
    plots a run writes into the repository's results (or a user's edited config, which every
    output records resolved) do not make the code that ran dirty."""
    try:
        out = subprocess.run(["git", "rev-parse", "HEAD"], cwd=code_dir, capture_output=True, text=True, timeout=5)
        commit = out.stdout.strip() if out.returncode == 0 else None
        status = subprocess.run(
            ["git", "status", "--porcelain", "--untracked-files=no", "--", "."],
            cwd=code_dir, capture_output=True, text=True, timeout=5,
        )  # fmt: skip
        return commit, bool(commit and status.returncode == 0 and status.stdout.strip())
    except (OSError, subprocess.SubprocessError):
        return None, False


def _git_commit(code_dir: Path = PACKAGE_DIR) -> str | None:
    """`git_state` as one string: the commit, with "+dirty" when the code differs from it."""
    commit, dirty = git_state(code_dir)
    return None if commit is None else commit + ("+dirty" if dirty else "")


def code_provenance() -> dict:
    """The code fields of every trial record: {"git_commit", "git_dirty", "record_version"}."""
    commit, dirty = git_state()
    return {"git_commit": commit, "git_dirty": dirty, "record_version": RECORD_VERSION}


RESULT_PACKAGES = (
    "harness", "pybullet", "mujoco", "numpy", "numba", "llvmlite", "scipy", "trimesh",
    "opencv-python-headless", "moderngl", "pydantic", "matplotlib", "pyyaml",
)  # fmt: skip
"""Installed packages whose version can change a result or an output: the physics (pybullet, mujoco),
the compiled law's last bits (numba, llvmlite), the rocks (numpy, scipy's qhull under trimesh),
the videos and pictures (opencv, moderngl, matplotlib), the configs (pydantic, pyyaml)."""


def _versions() -> dict:
    from importlib import metadata

    out = {"python": platform.python_version(), "libc": "-".join(platform.libc_ver()) or None}
    for name in RESULT_PACKAGES:
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = None
    return out


def cpu_model() -> str | None:
    """The CPU's model name (Linux: /proc/cpuinfo), else platform.processor() or None. Recorded
    because OpenBLAS picks its kernels by CPU (see `harness.worlds.rocks`)."""
    try:
        for line in Path("/proc/cpuinfo").read_text(encoding="utf-8", errors="replace").splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or None


def _host() -> dict:
    return {
        "node": platform.node(), "platform": platform.platform(), "machine": platform.machine(),
        "cpu": cpu_model(), "cpus": os.cpu_count(),
    }  # fmt: skip


def _prebuild_world(cfg: ExperimentConfig, cache_dir: Path | None) -> dict:
    """Build (or load) the world recipe of every pile once in the parent so workers hit the
    cache. Pile 0's build info, with `piles` [{pile, seed, recipe_sha256}] when there are several."""
    infos = []
    for pile in range(cfg.trial.piles):
        seed = world_seed(cfg.seed, cfg.world.seed, pile)
        if cfg.trial.piles > 1:
            log.info("pile %d of %d: world seed %d", pile, cfg.trial.piles, seed)
        infos.append((seed, prepare_world(cfg.world, seed, cache_dir)[1]))
    info = dict(infos[0][1])
    if cfg.trial.piles > 1:
        info["piles"] = [{"pile": k, "seed": seed, "recipe_sha256": i.get("recipe_sha256")} for k, (seed, i) in enumerate(infos)]
    return info


def pile_recipes(world_info: dict) -> dict[int, str]:
    """pile -> its world recipe's content hash, from `_prebuild_world`'s info."""
    piles = world_info.get("piles") or [{"pile": 0, "recipe_sha256": world_info.get("recipe_sha256")}]
    return {int(p["pile"]): p["recipe_sha256"] for p in piles}


class Progress:
    """tqdm bar with ETA on a terminal; plain log lines otherwise. `labels`: config hash ->
    the name to show for that trial (a sweep shows point/trial)."""

    def __init__(self, total: int, initial: int, labels: dict[str, str] | None = None):
        self.total, self.done = total, initial
        self.labels = labels or {}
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
        name = self.labels.get(record.get("config_hash"), record["trial_id"])
        text = f"{name} {status}" + (f" {vel:.2f} BL/min" if isinstance(vel, float) else "")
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


def prepare_experiment(cfg: ExperimentConfig, cache_dir: Path | None) -> dict:
    """Build (or load) the worlds and calibrate: {"world_info", "offsets", "offsets_by_controller"}
    (a variant whose parameters change the calibration has offsets of its own). Done before
    anything is written, so an impossible world leaves no results folder behind."""
    world_info = _prebuild_world(cfg, cache_dir)
    offsets = friction_offsets(cfg, cache_dir)
    log.info("friction offsets: lateral %.4f rad (%s), dorsal %.4f rad (%s)", offsets["lateral"], offsets["source"]["lateral"], offsets["dorsal"], offsets["source"]["dorsal"])
    by_controller = {name: controller_offsets(cfg, name, offsets, cache_dir) for name in cfg.controllers}
    return {"world_info": world_info, "offsets": offsets, "offsets_by_controller": by_controller}


def controller_offsets(cfg: ExperimentConfig, name: str, offsets: dict, cache_dir: Path | None) -> dict:
    """The friction offsets a trial of controller `name` runs with: the config's (`offsets`),
    or, for a variant, those of the config it runs with (calibrated, or from the cache)."""
    run_cfg = cfg.for_controller(name)[0]
    return offsets if run_cfg is cfg else friction_offsets(run_cfg, cache_dir)


def now_text() -> str:
    return dt.datetime.now(dt.timezone.utc).isoformat(timespec="seconds")


def common_manifest(started: str, workers: int, shard: Shard | None) -> dict:
    """The manifest fields of every run and sweep: code (commit and trial record version),
    versions, host, times, shard, argv."""
    return {
        "git_commit": _git_commit(),
        "record_version": RECORD_VERSION,
        "versions": _versions(),
        "host": _host(),
        "started": started,
        "finished": None,
        "workers": workers,
        "shard": None if shard is None else {"index": shard.index, "count": shard.count, "rule": "planned position modulo count"},
        "argv": sys.argv,
    }


def run_manifest(cfg: ExperimentConfig, setup: dict, common: dict, planned: int, todo: int) -> dict:
    """The manifest of one run folder (a run, or one point of a sweep)."""
    return {
        "experiment": cfg.name,
        **common,
        "trials": {"planned": planned, "skipped_finished": planned - todo, "to_run": todo},
        "world": {"type": cfg.world.type, "seed": world_seed(cfg.seed, cfg.world.seed), "build": setup["world_info"]},
        "robot": {"urdf_sha256": urdf_sha256(cfg.snake)},
        **({"engine": cfg.engine} if cfg.engine != "pybullet" else {}),
        "friction_offsets": setup["offsets"],
        **({"variants": {
            name: {**v.model_dump(mode="json"), "friction_offsets": setup["offsets_by_controller"][name]}
            for name, v in cfg.variants.items()
        }} if cfg.variants else {}),
    }


def trial_jobs(
    cfg: ExperimentConfig, specs: list[TrialSpec], out_dir: Path, setup: dict, cache_dir: Path | None, plots: bool,
    code: dict,
) -> list[tuple]:
    """The worker jobs (`_run_one`'s argument) of these trials; setup: `prepare_experiment`'s;
    code: `code_provenance()`."""
    cfg_data = cfg.model_dump(mode="json")
    by_controller = setup["offsets_by_controller"]
    cache = str(cache_dir) if cache_dir else None
    paths = search_path()
    return [(cfg_data, spec, str(out_dir), by_controller[spec.controller], cache, plots, code, paths) for spec in specs]


def locked_tables(out_dir: Path, cfg: ExperimentConfig) -> dict:
    """write_tables under the folder's flock, so the last shard to finish writes every trial."""
    try:
        with folder_exclusive(out_dir):
            return write_tables(out_dir, cfg)
    except OSError as exc:
        raise HarnessError(f"{out_dir}: cannot write the tables ({exc.strerror or exc}); trials are kept") from exc


@dataclass(frozen=True)
class PointRun:
    """One experiment of a run or a sweep: its label (a sweep's point id; "" for a run), its
    config and its folder."""

    point_id: str
    cfg: ExperimentConfig
    folder: Path


def run_points(
    points: list[PointRun],
    out_dir: Path,
    tables: Callable[[], dict],
    top_manifest: Callable[[dict, int, int, int], dict] | None = None,
    before_jobs: Callable[[], None] | None = None,
    workers: int | None = None,
    video: bool = True,
    fresh: bool = False,
    retry_failed: bool = False,
    cache_dir: Path | None = None,
    plots: bool = True,
    executor: str = "local",
    ray_address: str | None = None,
    shard: Shard | None = None,
    executor_instance=None,
) -> int:
    """The one path of `harness run` and `harness sweep`: plan every point's trials (or one
    shard's), check the folders, build the worlds and calibrate, then under the lock of
    `out_dir`: write each point's resolved config and manifest, run the unfinished trials on one
    executor, write the tables (`tables()`: {"markdown", "counts", "point_counts", "failed"}) and
    finish the manifests. A run is one point whose folder is `out_dir`, its manifest the run's;
    a sweep (`top_manifest(common, planned, skipped, to_run)`) adds its own manifest in
    `out_dir`. `executor_instance`, when given, is used (and left open). Returns 0 when every
    trial in the tables is ok, else 1."""
    started = now_text()
    out_dir = Path(out_dir)
    workers = max(1, workers or os.cpu_count() or 1)
    for point in points:
        check_plugins(point.cfg, f"{point.point_id}: " if point.point_id else "")
    planned = [(point, spec) for point in points for spec in plan_trials(point.cfg, video)]
    mine = planned if shard is None else shard.select(planned)
    owned = {point.point_id: [spec for owner, spec in mine if owner is point] for point in points}
    if not fresh:
        for point in points:
            check_same_experiment(point.cfg, point.folder)
            check_record_versions(point.cfg, point.folder, owned[point.point_id])
    if executor_instance is None:
        start_workers_early(executor, workers)
    setups = {point.point_id: prepare_experiment(point.cfg, cache_dir) for point in points}
    if not fresh:
        for point in points:
            check_recipe(point.cfg, point.folder, owned[point.point_id], pile_recipes(setups[point.point_id]["world_info"]))
    with FolderLock(out_dir, shard):
        if before_jobs is not None:
            before_jobs()
        common = common_manifest(started, workers, shard)
        code = code_provenance()
        jobs, manifests, labels = [], {}, {}
        for point in points:
            specs = owned[point.point_id]
            prepare_folder(point.cfg, point.folder, fresh, None if shard is None else specs)
            todo = unfinished_trials(point.cfg, specs, point.folder, retry_failed)
            manifests[point.point_id] = run_manifest(point.cfg, setups[point.point_id], common, len(specs), len(todo))
            atomic_write_json(point.folder / manifest_name(shard), manifests[point.point_id])
            jobs += trial_jobs(point.cfg, todo, point.folder, setups[point.point_id], cache_dir, plots, code)
            if point.point_id:
                labels.update({config_hash(point.cfg, spec): f"{point.point_id}/{spec.trial_id}" for spec in todo})
        skipped = len(mine) - len(jobs)
        if skipped:
            log.info("resume: %d of %d trials already finished, %d to run", skipped, len(mine), len(jobs))
        top = top_manifest(common, len(mine), skipped, len(jobs)) if top_manifest is not None else None
        if top is not None:
            top["executor"] = {"kind": executor, "workers": workers, "address": ray_address}
            atomic_write_json(out_dir / manifest_name(shard), top)

        wall0 = time.perf_counter()
        made = None if executor_instance is not None else make_executor_for(executor, workers, ray_address, len(jobs))
        try:
            described = run_jobs(jobs, executor_instance or made, Progress(len(mine), skipped, labels), out_dir)
        finally:
            if made is not None:
                made.close()
        table = tables()
        finished, wall = now_text(), time.perf_counter() - wall0
        for point in points:
            manifest = manifests[point.point_id]
            manifest.update(finished=finished, executor=described if top is None else (described or top["executor"]))
            if top is None:
                manifest["wall_s"] = wall
            manifest["trials"].update(table["point_counts"].get(point.point_id, {}))
            atomic_write_json(point.folder / manifest_name(shard), manifest)
        if top is not None:
            top.update(finished=finished, wall_s=wall, executor=described or top["executor"])
            top["trials"].update(table["counts"])
            atomic_write_json(out_dir / manifest_name(shard), top)
    print(table["markdown"])
    return report_failed(table["failed"])


def run_batch(
    cfg: ExperimentConfig,
    out_dir: Path,
    workers: int | None = None,
    video: bool = True,
    fresh: bool = False,
    retry_failed: bool = False,
    cache_dir: Path | None = None,
    plots: bool = True,
    executor: str = "local",
    ray_address: str | None = None,
    shard: Shard | None = None,
) -> int:
    """Run every trial of cfg (or of one shard) into out_dir: `run_points` with one point.
    Returns the exit code: 0 all ok, 1 some failed."""
    out_dir = Path(out_dir)

    def tables() -> dict:
        table = locked_tables(out_dir, cfg)
        return {**table, "point_counts": {"": table["counts"]}}

    return run_points(
        [PointRun("", cfg, out_dir)], out_dir, tables, workers=workers, video=video, fresh=fresh,
        retry_failed=retry_failed, cache_dir=cache_dir, plots=plots, executor=executor, ray_address=ray_address,
        shard=shard,
    )  # fmt: skip


def report_failed(failed: list[tuple[str, str]]) -> int:
    """List the failed trials on stderr; the exit code (1 when any failed)."""
    if failed:
        print(f"\n{len(failed)} trial(s) failed:", file=sys.stderr)
        for trial, reason in failed:
            print(f"  {trial}: {reason}", file=sys.stderr)
        return 1
    return 0


def prepare_folder(cfg: ExperimentConfig, out_dir: Path, fresh: bool, only: list[TrialSpec] | None = None) -> None:
    """Create out_dir and write the resolved config. With fresh, empty its trials, or with `only`
    (one shard's trials) remove just those trials' folders and leave the other shards' alone."""
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
        if fresh and only is not None:
            log.info("--fresh: removing this shard's %d trial folders in %s", len(only), out_dir / "trials")
            for spec in only:
                shutil.rmtree(out_dir / "trials" / spec.trial_id, ignore_errors=True)
        elif fresh and (out_dir / "trials").exists():
            log.info("--fresh: removing %s", out_dir / "trials")
            shutil.rmtree(out_dir / "trials")
        atomic_write_text(out_dir / "config.resolved.yaml", dump_resolved(cfg))
    except OSError as exc:
        raise HarnessError(f"{out_dir}: cannot write results ({exc.strerror or exc})") from exc


def unfinished_trials(cfg: ExperimentConfig, specs: list[TrialSpec], out_dir: Path, retry_failed: bool) -> list[TrialSpec]:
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


def make_executor_for(kind: str, workers: int, ray_address: str | None, jobs: int):
    """The executor of `jobs` trial jobs; None when there are none (no Ray started for nothing)."""
    return make_executor(kind, workers, ray_address, RECYCLE_EVERY, jobs, TRIAL_PRELOAD) if jobs else None


def _video_settings(jobs: list[tuple]) -> list[VideoConfig]:
    """The distinct video settings of the jobs whose trial records video."""
    seen: dict[str, VideoConfig] = {}
    for job in jobs:
        if job[1].video:
            data = job[0]["video"]
            seen.setdefault(repr(sorted(data.items())), VideoConfig.model_validate(data))
    return list(seen.values())


def run_jobs(jobs: list[tuple], executor, progress: Progress, out_dir: Path) -> dict | None:
    """Run the trial jobs on the executor (the caller closes it); a job whose worker died
    becomes a failed trial record. Returns the executor's description for the manifest."""
    if executor is None:
        progress.close()
        return None
    check_renderer(_video_settings(jobs))
    try:
        if isinstance(executor, SerialExecutor):  # in this process: the trial's own progress shows
            for job in jobs:
                progress.update(_run_one(job, progress.trial(job[1].trial_id)))
        else:
            for result in executor.imap_unordered(_run_one, jobs):
                progress.update(record_job_failure(result) if isinstance(result, JobFailed) else result)
    except OSError as exc:
        if exc.errno == errno.ENOSPC:
            raise HarnessError(f"{out_dir}: disk full; finished trials are kept, rerun to resume") from exc
        raise
    finally:
        progress.close()
    return executor.describe()
