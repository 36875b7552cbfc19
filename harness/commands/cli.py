"""The `harness` command: run, sweep, validate, preview, render, table, report, calibrate, reproduce.

User errors print one line, `harness: FILE: FIELD: problem`, and exit 2, without a traceback
(`--debug` shows one). A batch with failed trials exits 1.
"""

from __future__ import annotations

import argparse
import logging
import os
import sys
import webbrowser
from pathlib import Path

from pydantic import ValidationError

from harness.config.load import apply_overrides, dump_resolved, format_validation_error, load_experiment, read_yaml_mapping
from harness.config.schema import CameraConfig
from harness.core.errors import HarnessError
from harness.core.paths import default_cache_dir

log = logging.getLogger("harness")


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="harness", description="Directional-compliance snake robot experiments in PyBullet.")
    parser.add_argument("--debug", action="store_true", help="show tracebacks and debug logs")
    parser.add_argument("--cache-dir", type=Path, default=None, help="world/calibration cache (default: $HARNESS_CACHE_DIR or ~/.cache/harness)")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    run = sub.add_parser("run", help="run an experiment (a batch of trials)", description="Run every trial of an experiment config; resumes by default.")
    run.add_argument("config", type=Path, help="experiment YAML (or a world YAML: default experiment in that world)")
    run.add_argument("--out", type=Path, default=None, help="results folder (default: results/<experiment name>)")
    run.add_argument("--workers", type=int, default=None, help="parallel worker processes (default: one per core)")
    run.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE", help="override a config field, e.g. trial.duration_s=30 (repeatable)")
    run.add_argument("--no-video", action="store_true", help="record no video")
    run.add_argument("--fresh", action="store_true", help="delete this experiment's finished trials and start over")
    run.add_argument("--retry-failed", action="store_true", help="rerun trials recorded as failed")
    run.add_argument("--no-trial-plots", action="store_true", help="skip the per-trial absition plots")
    run.add_argument("--no-report", action="store_true", help="do not write the HTML report (DIR/report/index.html) at the end")
    run.add_argument("--dry-run", action="store_true", help="print the design and trial count, run nothing; with a pilot, the expected half-widths")
    _add_distribution_options(run)

    swp = sub.add_parser("sweep", help="run a sweep over config keys", description="Run every point of a sweep file (base experiment x grid x zip of --set keys), all trials through one pool; resumes by default.")
    swp.add_argument("sweep", type=Path, help="sweep YAML (name, base, set, grid, zip)")
    swp.add_argument("--out", type=Path, default=None, help="results folder (default: results/<sweep name>)")
    swp.add_argument("--workers", type=int, default=None, help="parallel workers (default: one per core; with a Ray address: the cluster's CPUs)")
    swp.add_argument("--no-video", action="store_true", help="record no video")
    swp.add_argument("--fresh", action="store_true", help="delete the sweep's finished trials and start over")
    swp.add_argument("--dry-run", action="store_true", help="print the points and trial counts, run nothing")
    swp.add_argument("--no-report", action="store_true", help="do not write the HTML report (DIR/report/index.html) at the end")
    swp.add_argument("--no-trial-plots", action="store_true", help="skip the per-trial absition plots")
    for command in (run, swp):
        command.add_argument("--until-halfwidth", type=float, default=None, metavar="H", help="run in rounds until every compared pair's 95 %% interval has a half-width <= H [BL/min] (with --max-poses or --max-piles)")
        command.add_argument("--max-poses", type=int, default=None, metavar="N", help="with --until-halfwidth: add poses, up to N per pile")
        command.add_argument("--max-piles", type=int, default=None, metavar="N", help="with --until-halfwidth: add piles, up to N")
        command.add_argument("--pilot", type=Path, default=None, metavar="DIR", help="with --dry-run: a results folder whose trials give the variance components (default: results/<name> when it has trials)")
    _add_distribution_options(swp)

    rep = sub.add_parser(
        "reproduce", help="rerun committed trials from scratch and compare them bit for bit",
        description="Rebuild a results folder's world in an empty cache, rerun its first K trials (of each point of a "
        "sweep folder) and report, trial by trial, whether every value matches bit for bit, and where the time series "
        "first differ when the folder holds them. Exit 0 when all match, 1 when any differ.",
    )  # fmt: skip
    rep.add_argument("results", type=Path, help="a run folder or a sweep folder")
    rep.add_argument("--trials", type=int, default=1, metavar="K", help="trials to rerun per run folder (default 1)")
    rep.add_argument("--empty-cache", action="store_true", help="build the world and calibrate in a temporary empty cache instead of --cache-dir")

    val = sub.add_parser("validate", help="check configs and print the resolved config", description="Load and check configs; exit 0 if all are valid, 2 otherwise.")
    val.add_argument("configs", type=Path, nargs="+", help="experiment or world YAML files")
    val.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE", help="override a field")
    val.add_argument("--quiet", action="store_true", help="do not print the resolved configs")

    pre = sub.add_parser("preview", help="render a picture of a world", description="Render a world (with the snake at its first initial pose for an experiment config) to a PNG.")
    pre.add_argument("config", type=Path, help="world YAML or experiment YAML")
    pre.add_argument("--seed", type=int, default=None, help="world seed (default: the config's)")
    pre.add_argument("--out", type=Path, default=Path("preview.png"), help="output PNG (default: preview.png)")
    pre.add_argument("--size", default="960x720", help="image size WxH (default: 960x720)")
    pre.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE", help="override a field")

    ren = sub.add_parser("render", help="re-render a finished trial's video from its recorded poses", description="Re-render a trial's video without re-simulating it.")
    ren.add_argument("trial_dir", type=Path, help="results/<experiment>/trials/<trial_id>")
    ren.add_argument("--camera", action="append", default=[], metavar="KEY=VALUE", help="camera field override, e.g. distance_m=3 or overview=true (repeatable)")
    ren.add_argument("--size", default=None, help="WxH (default: the original size)")
    ren.add_argument("--format", choices=["mp4", "webm", "png"], default=None, help="output format (default: the original)")
    ren.add_argument("--out", type=Path, default=None, help="output file (default: TRIAL_DIR/render.<ext>)")

    tab = sub.add_parser("table", help="regenerate and print the summary of a results folder", description="Rebuild trials.csv (from trial records, when present), summary.csv/.md and the Fig. 5 plot; for a sweep folder also points.csv, trials.csv, summary.md and the sweep plot.")
    tab.add_argument("results", type=Path, help="a results folder (of a run or a sweep)")
    tab.add_argument("--no-plot", action="store_true", help="do not redraw the Fig. 5 plot")

    rep = sub.add_parser("report", help="write the HTML report of a results or sweep folder", description="Write DIR/report/index.html (and a page per trial; for a sweep, each point's report too): static files, relative links.")
    rep.add_argument("results", type=Path, help="a results folder (harness run) or a sweep folder")
    rep.add_argument("--open", action="store_true", help="open the report in a web browser")

    cmp_ = sub.add_parser(
        "compare", help="set controllers and runs side by side across results folders",
        description="Every controller against the reference within each run, and each controller across runs against the "
        "first (paired where the trial seeds match, else unpaired), with 95 %% intervals; prints the tables and writes "
        "comparison.md, forest.png and index.html to --out.",
    )  # fmt: skip
    cmp_.add_argument("results", type=Path, nargs="+", help="run folders or sweep folders (a sweep's points are runs)")
    cmp_.add_argument("--by", metavar="KEY", help="order and label the runs by this config key (e.g. world.seed); the first is the baseline")
    cmp_.add_argument("--reference", default="NC", help="the reference controller within each run (default NC)")
    cmp_.add_argument("--out", type=Path, default=Path("results") / "compare", help="where to write the page and the plot (default results/compare)")

    cal = sub.add_parser("calibrate", help="measure (and cache) the absition friction offsets", description="Run NC on flat ground and print the friction offsets per plane.")
    cal.add_argument("config", type=Path, help="experiment YAML")
    cal.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE", help="override a field")

    for command in sub.choices.values():  # the global options also after the command (default: the global one)
        command.add_argument("--debug", action="store_true", default=argparse.SUPPRESS, help="show tracebacks and debug logs")
        command.add_argument("--cache-dir", type=Path, default=argparse.SUPPRESS, help="world/calibration cache")
    return parser


def _add_distribution_options(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--executor", choices=["local", "ray"], default="local", help="where trials run: local worker processes (default) or Ray")
    parser.add_argument("--ray-address", default=None, metavar="ADDR", help="an existing Ray cluster (with --executor ray; default: start Ray locally)")
    parser.add_argument("--shard", default=None, metavar="I/N", help="run only the I-th of N disjoint slices of the trials (planned position modulo N)")


def _distribution(args) -> dict:
    """--executor, --ray-address and --shard, checked (one-line errors before anything runs)."""
    from harness.experiment.executors import import_ray  # imports Ray only when called
    from harness.experiment.plan import parse_shard

    if args.workers is not None and args.workers < 1:
        raise HarnessError(f"--workers: must be >= 1 (got {args.workers})")
    if args.ray_address and args.executor != "ray":
        raise HarnessError("--ray-address: only with --executor ray")
    if args.executor == "ray":
        import_ray()
    return {"executor": args.executor, "ray_address": args.ray_address, "shard": parse_shard(args.shard)}


def _start_workers_early(args) -> None:
    """The local workers' fork server, started before this process imports the trial code, so
    that both import at once (`executors.start_workers_early`)."""
    from harness.experiment.executors import start_workers_early  # light: multiprocessing

    start_workers_early(args.executor, args.workers)


def _size(text: str, option: str) -> tuple[int, int]:
    try:
        w, h = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise HarnessError(f"{option} {text}: expected WIDTHxHEIGHT, e.g. 640x480") from None
    if not (16 <= w <= 3840 and 16 <= h <= 2160):
        raise HarnessError(f"{option} {text}: width must be in 16..3840 and height in 16..2160")
    return w, h


def _cache_dir(args) -> Path:
    """The cache folder, created when missing; an unwritable one is a one-line error."""
    path = args.cache_dir if args.cache_dir is not None else default_cache_dir()
    where = f"--cache-dir {path}" if args.cache_dir is not None else f"cache folder {path} (set --cache-dir or $HARNESS_CACHE_DIR)"
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise HarnessError(f"{where}: cannot create it ({exc.strerror or exc})") from exc
    if not path.is_dir() or not os.access(path, os.W_OK | os.X_OK):
        raise HarnessError(f"{where}: not a writable folder")
    return path


def _check_world(cfg, path: Path) -> None:
    """The world checks that need no simulation (e.g. whether the pegs fit, whether the start
    region lies among the obstacles); a failure names the config file."""
    from harness.worlds.kind import kind_of  # imports PyBullet, which only this check needs here

    try:
        kind_of(cfg.world).check(cfg.world)
    except HarnessError as exc:
        raise HarnessError(f"{path}: {exc}") from exc


def _check_plugins(cfg, path: Path) -> None:
    """The config's plug-in controllers load (the check `harness run` makes before it builds
    anything); a failure names the config file."""
    from harness.experiment.plan import check_plugins  # light: the config loader and hashing

    check_plugins(cfg, f"{path}: ")


def cmd_validate(args) -> int:
    bad = 0
    for path in args.configs:
        try:
            cfg = load_experiment(path, args.overrides)
            _check_world(cfg, path)
            _check_plugins(cfg, path)
        except HarnessError as exc:
            print(f"harness: {exc}", file=sys.stderr)
            bad += 1
            continue
        if not args.quiet:
            print(f"# --- {path}")
            print(dump_resolved(cfg))
        else:
            print(f"{path}: ok")
    return 2 if bad else 0


def _target(args):
    """The --until-halfwidth target (precision.Target), or None. With --dry-run, the half-width
    is the planning target and needs no cap."""
    from harness.experiment.precision import check_halfwidth, parse_target  # light: scipy, the tables

    if args.dry_run and args.until_halfwidth is not None and args.max_poses is None and args.max_piles is None:
        check_halfwidth(args.until_halfwidth)  # planning: the target alone, no rounds
        return None
    return parse_target(args.until_halfwidth, args.max_poses, args.max_piles)


def _pilot(args, default: Path) -> Path:
    """The --pilot folder, or the default results folder when it holds trials."""
    if args.pilot is not None:
        if not args.pilot.is_dir():
            raise HarnessError(f"--pilot {args.pilot}: no such results folder")
        return args.pilot
    if (default / "trials.csv").exists():
        return default
    raise HarnessError(f"--dry-run: {default} has no trials to plan from; give a pilot with --pilot DIR")


def cmd_run(args) -> int:
    cfg = load_experiment(args.config, args.overrides)
    _check_world(cfg, args.config)
    _check_plugins(cfg, args.config)
    target = _target(args)
    out = args.out if args.out is not None else Path("results") / cfg.name
    if args.dry_run:
        trial = cfg.trial
        print(f"{cfg.name}: {trial.piles} pile(s) x {trial.poses} poses x {trial.repeats} repeats x {len(cfg.controllers)} controllers = "
              f"{trial.piles * trial.poses * trial.repeats * len(cfg.controllers)} trials of {trial.duration_s:g} s")  # fmt: skip
        if args.pilot is not None or args.until_halfwidth is not None:  # plan from a pilot
            from harness.experiment.until import plan_text

            print(plan_text(cfg, _pilot(args, out), args.until_halfwidth), end="")
        return 0
    if args.pilot is not None:
        raise HarnessError("--pilot: only with --dry-run")
    distribution = _distribution(args)
    _start_workers_early(args)
    from harness.experiment.batch import run_batch  # heavy: PyBullet, OpenCV, matplotlib
    from harness.experiment.until import run_batch_until

    options = dict(
        workers=args.workers, video=not args.no_video, fresh=args.fresh, retry_failed=args.retry_failed,
        cache_dir=_cache_dir(args), plots=not args.no_trial_plots, **distribution,
    )  # fmt: skip
    code = run_batch(cfg, out, **options) if target is None else run_batch_until(cfg, out, target, **options)
    return _finish(args, out, code)


def _finish(args, out: Path, code: int) -> int:
    """Where the results are, and the HTML report (unless --no-report)."""
    print(f"results: {out}")
    if not args.no_report:
        from harness.experiment.report import write_report  # heavy: matplotlib, the world builders

        print(f"report: {write_report(out, _cache_dir(args))}")
    return code


def cmd_sweep(args) -> int:
    from harness.experiment.sweep_spec import describe, load_sweep  # light: the config loader only

    sweep = load_sweep(args.sweep)
    distribution = _distribution(args)
    target = _target(args)
    out = args.out if args.out is not None else Path("results") / sweep.name
    if args.dry_run:
        print(describe(sweep), end="")
        if args.pilot is not None or args.until_halfwidth is not None:  # plan from a pilot
            from harness.experiment.until import sweep_plan_text

            print(sweep_plan_text(sweep, _pilot(args, out), args.until_halfwidth), end="")
        return 0
    if args.pilot is not None:
        raise HarnessError("--pilot: only with --dry-run")
    _start_workers_early(args)
    from harness.experiment.sweep import run_sweep  # heavy: PyBullet, OpenCV, matplotlib
    from harness.experiment.until import run_sweep_until

    options = dict(
        workers=args.workers, video=not args.no_video, fresh=args.fresh, cache_dir=_cache_dir(args),
        plots=not args.no_trial_plots, **distribution,
    )  # fmt: skip
    code = run_sweep(sweep, out, **options) if target is None else run_sweep_until(sweep, out, target, **options)
    return _finish(args, out, code)


def cmd_preview(args) -> int:
    from harness.commands.preview import preview  # heavy: PyBullet and OpenCV

    cfg = load_experiment(args.config, args.overrides)
    _check_world(cfg, args.config)
    if args.seed is not None and args.seed < 0:
        raise HarnessError(f"--seed {args.seed}: must be >= 0")
    if args.out.is_dir():
        raise HarnessError(f"--out {args.out}: is a folder; name the PNG file to write, e.g. {args.out / 'preview.png'}")
    if args.out.suffix.lower() != ".png":
        raise HarnessError(f"--out {args.out}: the preview is a PNG; name a file ending in .png")
    if not args.out.parent.is_dir():
        raise HarnessError(f"--out {args.out}: folder {args.out.parent} does not exist")
    size = _size(args.size, "--size")
    with_snake = "world" in _top_keys(args.config)
    path = preview(cfg, args.out, size, args.seed, _cache_dir(args), with_snake=with_snake, source=args.config)
    print(path)
    return 0


def _top_keys(path: Path) -> set:
    return set(read_yaml_mapping(path))


def cmd_render(args) -> int:
    from harness.commands.rerender import render_trial  # heavy: PyBullet and OpenCV

    if args.format == "png" and args.out is not None and args.out.suffix.lower() == ".png":
        raise HarnessError(
            f"--out {args.out}: png frames go into a folder (frame_000000.png, ...); "
            f"name the folder, e.g. --out {args.out.with_suffix('')}"
        )
    camera = None
    if args.camera:
        resolved = args.trial_dir.parent.parent / "config.resolved.yaml"
        base = load_experiment(resolved).video.camera.model_dump(mode="json") if resolved.exists() else {}
        try:
            camera = CameraConfig.model_validate(apply_overrides(base, args.camera))
        except ValidationError as exc:
            raise HarnessError(f"--camera: {format_validation_error(exc)}") from None
    size = _size(args.size, "--size") if args.size else None
    result = render_trial(args.trial_dir, camera=camera, size=size, out=args.out, fmt=args.format, cache_dir=_cache_dir(args))
    if result.get("status") != "ok":
        raise HarnessError(f"{args.trial_dir}: render failed: {result.get('error')}")
    print(f"{args.trial_dir / result['file']}: {result['frames']} frames")
    return 0


def cmd_table(args) -> int:
    from harness.experiment.sweep import rebuild_tables  # heavy: matplotlib, PyBullet

    print(rebuild_tables(args.results, plot=not args.no_plot))
    return 0


def cmd_report(args) -> int:
    from harness.experiment.report import write_report  # heavy: matplotlib, the world builders

    index = write_report(args.results, _cache_dir(args))
    if args.open:
        webbrowser.open(index.resolve().as_uri())  # without a browser or display it does nothing
    print(f"report: {index}")
    return 0


def cmd_compare(args) -> int:
    from harness.experiment.compare import compare_runs, markdown, order_by, read_runs, write_comparison

    runs = read_runs(args.results)
    if args.by:
        runs = order_by(runs, args.by)
    comparison = compare_runs(runs, args.reference)
    written = write_comparison(comparison, args.out)
    print(markdown(comparison), end="")
    print(f"comparison: {written['page']} (plot {written['plot']})")
    return 0


def cmd_reproduce(args) -> int:
    from harness.experiment.reproduce import report_text, reproduce  # heavy: PyBullet, the world builders

    text, ok = report_text(reproduce(args.results, args.trials, None if args.empty_cache else _cache_dir(args)))
    print(text, end="")
    return 0 if ok else 1


def cmd_calibrate(args) -> int:
    from harness.sim.calibration import friction_offsets  # heavy: PyBullet

    cfg = load_experiment(args.config, args.overrides)
    offsets = friction_offsets(cfg, _cache_dir(args))
    print(f"lateral friction offset: {offsets['lateral']:+.5f} rad ({offsets['source']['lateral']})")
    print(f"dorsal  friction offset: {offsets['dorsal']:+.5f} rad ({offsets['source']['dorsal']})")
    if offsets.get("calibration"):
        print(f"flat-ground NC velocity during calibration: {offsets['calibration']['flat_velocity_bl_per_min']:.2f} BL/min")
    return 0


COMMANDS = {
    "run": cmd_run,
    "sweep": cmd_sweep,
    "validate": cmd_validate,
    "preview": cmd_preview,
    "render": cmd_render,
    "table": cmd_table,
    "report": cmd_report,
    "compare": cmd_compare,
    "calibrate": cmd_calibrate,
    "reproduce": cmd_reproduce,
}


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    logging.basicConfig(
        level=logging.DEBUG if args.debug else logging.INFO,
        format="%(asctime)s %(levelname)s %(name)s: %(message)s" if args.debug else "%(message)s",
        stream=sys.stderr,
    )
    if not args.debug:
        logging.getLogger("trimesh").setLevel(logging.WARNING)
        logging.getLogger("matplotlib").setLevel(logging.WARNING)
    try:
        return COMMANDS[args.command](args)
    except HarnessError as exc:
        if args.debug:
            raise
        print(f"harness: {exc}", file=sys.stderr)
        return exc.exit_code
    except BrokenPipeError:  # output piped into e.g. `head`
        return 0
    except KeyboardInterrupt:
        print("harness: interrupted; finished trials are kept, rerun to resume", file=sys.stderr)
        return 130
    except Exception as exc:  # an internal error: still one line unless --debug
        if args.debug:
            raise
        print(f"harness: internal error: {exc.__class__.__name__}: {exc} (rerun with --debug for a traceback)", file=sys.stderr)
        return 3


if __name__ == "__main__":
    sys.exit(main())
