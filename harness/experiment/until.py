"""`harness run/sweep --until-halfwidth H`: the rounds of `precision.run_until` over a run or a
sweep, and the planning of `--dry-run --pilot` (precision.py has the rules)."""

from __future__ import annotations

import dataclasses
import logging
from pathlib import Path

from harness.config.schema import ExperimentConfig
from harness.core.atomic import atomic_write_json, read_json
from harness.core.errors import HarnessError
from harness.experiment.batch import run_batch
from harness.experiment.plan import manifest_name
from harness.experiment.precision import (
    Target, check_target, needed_size, pile_floor, predicted_halfwidth, read_point, resized, run_until,
)  # fmt: skip
from harness.experiment.stats import _finished_velocities, pair_components
from harness.experiment.sweep import point_dir, read_resolved_sweep, run_sweep
from harness.experiment.sweep_spec import Sweep
from harness.experiment.tables import read_trials_csv

log = logging.getLogger(__name__)


def _point_rows(folder: Path) -> list[dict]:
    path = folder / "trials.csv"
    if not path.exists():
        raise HarnessError(f"{folder}: no trials.csv after the round (no trial finished?)")
    return read_trials_csv(path)


def _first_round_only_fresh(run, options: dict):
    """A round runner that passes `--fresh` to the first round only: later rounds add to it."""
    rounds = []

    def run_round(design) -> int:
        this = dict(options, fresh=options.get("fresh", False) and not rounds)
        rounds.append(design)
        return run(design, this)

    return run_round


def _write_precision(manifest_path: Path, record) -> None:
    manifest = read_json(manifest_path) or {}
    manifest["precision"] = record.as_dict()
    atomic_write_json(manifest_path, manifest)


def run_batch_until(cfg: ExperimentConfig, out_dir: Path, target: Target, **kwargs) -> int:
    """run_batch in rounds until the target half-width (precision.py); the manifest's
    `precision` says why it stopped."""
    if kwargs.get("shard") is not None:
        raise HarnessError("--until-halfwidth: not with --shard (each round reads every trial)")
    check_target(cfg, target, cfg.name or "the config")
    out_dir = Path(out_dir)
    code, record, _ = run_until(
        cfg, target,
        run_round=_first_round_only_fresh(lambda c, options: run_batch(c, out_dir, **options), kwargs),
        read_round=lambda c: (c, [read_point("", _point_rows(out_dir), c)]),
        grow=lambda c, n: resized(c, target.level, n),
        log=log.info,
    )  # fmt: skip
    _write_precision(out_dir / manifest_name(None), record)
    print(f"precision: {record.reason}: {record.why}")
    return code


def run_sweep_until(sweep: Sweep, out_dir: Path, target: Target, **kwargs) -> int:
    """run_sweep in rounds; every point grows alike, and the widest pair of any point decides."""
    if kwargs.get("shard") is not None:
        raise HarnessError("--until-halfwidth: not with --shard (each round reads every trial)")
    key = f"trial.{target.level}"
    if key in sweep.keys:
        raise HarnessError(f"--max-{target.level}: {sweep.path} sweeps {key}; the rounds cannot grow a swept key")
    for point in sweep.points:
        check_target(point.config, target, f"{sweep.path} point {point.point_id}")
    out_dir = Path(out_dir)

    def read_round(s: Sweep):
        points = [read_point(p.point_id, _point_rows(point_dir(out_dir, p.point_id)), p.config) for p in s.points]
        return s.points[0].config, points

    def grow(s: Sweep, n: int) -> Sweep:
        points = [dataclasses.replace(p, config=resized(p.config, target.level, n)) for p in s.points]
        return dataclasses.replace(s, points=points)

    run_round = _first_round_only_fresh(lambda s, options: run_sweep(s, out_dir, **options), kwargs)
    code, record, _ = run_until(sweep, target, run_round, read_round, grow, log=log.info)
    _write_precision(out_dir / manifest_name(None), record)
    print(f"precision: {record.reason}: {record.why}")
    return code


# ------------------------------------------------------------------------------- planning ---
def pilot_rows(pilot: Path, point_id: str | None = None) -> list[dict]:
    """The trials of a pilot: a run folder's trials.csv; in a sweep folder, the point with the
    same id, else (a sweep over world.seed alone) every point as one pile of a design over
    piles, else the sweep's first point."""
    pilot = Path(pilot)
    if (pilot / "points").is_dir():
        folders = sorted(p for p in (pilot / "points").iterdir() if (p / "trials.csv").exists())
        if not folders:
            raise HarnessError(f"--pilot {pilot}: a sweep folder without any point's trials.csv")
        same = [f for f in folders if f.name == point_id]
        if not same and [str(k) for k in read_resolved_sweep(pilot)["keys"]] == ["world.seed"]:
            return [{**row, "pile": k} for k, folder in enumerate(folders) for row in read_trials_csv(folder / "trials.csv")]
        pilot = (same or folders)[0]
    if not (pilot / "trials.csv").exists():
        raise HarnessError(f"--pilot {pilot}: no trials.csv (give a run folder, or a sweep folder)")
    return read_trials_csv(pilot / "trials.csv")


def plan_lines(cfg: ExperimentConfig, rows: list[dict], target_halfwidth: float | None, source: str) -> list[str]:
    """What `--dry-run --pilot` prints for one design: per compared pair of the config that the
    pilot has, the pilot's variance components, the planned design's expected half-width and,
    with a target, the poses (piles kept) and piles (poses kept) it needs."""
    k, p, r, method = cfg.trial.piles, cfg.trial.poses, cfg.trial.repeats, cfg.analysis.interval
    trials = _finished_velocities(rows)
    wanted = [(c, cfg.reference) for c in cfg.controllers if c != cfg.reference] + [tuple(x) for x in cfg.analysis.pairs]
    lines = [f"  planned: {k} pile(s) x {p} poses x {r} repeats x {len(cfg.controllers)} controllers = {k * p * r * len(cfg.controllers)} trials; interval {method}; pilot {source}"]
    found = 0
    for a, b in wanted:
        comp = pair_components(trials.get(a, {}), trials.get(b, {}))
        if comp is None:
            lines.append(f"  {a} - {b}: the pilot has no pairs of it")
            continue
        found += 1
        expected = predicted_halfwidth(comp, k, p, r, method)
        s_pile = "unknown (one pile in the pilot; counted as 0)" if comp.piles < 2 else f"{comp.s_pile:.3f}"
        line = f"  {a} - {b}: pilot s_pile {s_pile}, s_pose {comp.s_pose:.3f}, s_repeat {comp.s_repeat:.3f}; expected half-width {expected:.3f}"
        if target_halfwidth is not None:
            poses = needed_size(comp, (k, p, r), "poses", target_halfwidth, method)
            piles = needed_size(comp, (k, p, r), "piles", target_halfwidth, method)
            floor = pile_floor(comp, k, method) if k > 1 else 0.0
            poses_text = "unreachable by poses (the pile level alone leaves %.3f)" % floor if poses is None else f"{poses} poses"
            piles_text = "unreachable" if piles is None else f"{piles} piles"
            line += f"; for {target_halfwidth:g}: {poses_text} at {k} pile(s), or {piles_text} of {p} poses"
        lines.append(line)
    if not found:
        raise HarnessError(f"--pilot {source}: holds no pair that the config compares ({', '.join(f'{a} - {b}' for a, b in wanted)})")
    return lines


def plan_text(cfg: ExperimentConfig, pilot: Path, target_halfwidth: float | None) -> str:
    return "\n".join([f"{cfg.name}:"] + plan_lines(cfg, pilot_rows(pilot), target_halfwidth, str(pilot))) + "\n"


def sweep_plan_text(sweep: Sweep, pilot: Path, target_halfwidth: float | None) -> str:
    lines = []
    for point in sweep.points:
        lines.append(f"{point.point_id}:")
        lines += plan_lines(point.config, pilot_rows(pilot, point.point_id), target_halfwidth, str(pilot))
    return "\n".join(lines) + "\n"

