"""`harness compare`: controllers and runs set side by side across results folders.

Input: run folders and sweep folders (a sweep's points count as runs). Two tables:

- **Within each run**, every controller against the reference controller (default NC): the
  summary's paired comparison (`stats.compare_pair`), the same numbers as the run's summary.md,
  so the runs' effects stand in one table and one forest plot.
- **Across runs**, each controller's velocity in every run against the first run (the baseline;
  with `--by KEY` the runs are ordered by that config key's value and labelled by it). Two runs'
  trials of one controller form pairs only where their trial seeds are the same: the same master
  seed and, for each (pose, repeat), the same world seed (`core.seeds.trial_seeds` derives a
  trial's seeds from these and the pose and repeat). Then the difference is paired, with the
  two-stage bootstrap of `stats.two_stage_bootstrap`. Otherwise the runs are compared unpaired:
  each run's mean is bootstrapped on its own (poses, then repeats within a pose), and the
  interval is that of the difference of the two independent resampled means. `rock_pile` and
  `rock_pile_seed_101` share master seed 2020 but not their pile, so they are unpaired.

Resamples are seeded from the run labels and the controller (`stats.stable_seed`), so a
comparison regenerates exactly.
"""

from __future__ import annotations

import html
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Sequence

import numpy as np
import yaml

from harness.config.schema import ExperimentConfig
from harness.core.atomic import atomic_write_text
from harness.core.errors import HarnessError
from harness.experiment import plots
from harness.experiment.stats import (
    BOOTSTRAP_SEED,
    N_RESAMPLES,
    PairedComparison,
    compare_pair,
    percentile_interval,
    stable_seed,
    two_stage_bootstrap,
)
from harness.experiment.sweep import SWEEP_FILE
from harness.experiment.tables import _controllers, interval_text, read_trials_csv



@dataclass
class Run:
    """One run folder (or one point of a sweep)."""

    label: str
    path: Path
    rows: list[dict]
    master_seed: int | None
    config: dict = field(default_factory=dict)
    """the resolved config as plain data ({} when the folder has none)"""

    def velocities(self, controller: str) -> dict[tuple[int, int, int], float]:
        """{(pile, pose, repeat): velocity} of the controller's finished trials."""
        return {
            (r.get("pile", 0), r["pose"], r["repeat"]): r["velocity_bl_per_min"]
            for r in self.rows
            if r["controller"] == controller and r["status"] == "ok" and math.isfinite(r["velocity_bl_per_min"])
        }

    def world_seeds(self, controller: str) -> dict[tuple[int, int, int], str]:
        return {(r.get("pile", 0), r["pose"], r["repeat"]): str(r.get("world_seed", "")) for r in self.rows if r["controller"] == controller}

    def value(self, key: str):
        """The resolved config's value at a dotted key (KeyError when it has none)."""
        node = self.config
        for part in key.split("."):
            if not isinstance(node, dict) or part not in node:
                raise KeyError(key)
            node = node[part]
        return node


def _read_run(path: Path, label: str) -> Run:
    if not (path / "trials.csv").is_file():
        raise HarnessError(f"{path}: not a results folder (no trials.csv)")
    rows = read_trials_csv(path / "trials.csv")
    if not rows:
        raise HarnessError(f"{path / 'trials.csv'}: no trials")
    resolved = path / "config.resolved.yaml"
    config = (yaml.safe_load(resolved.read_text(encoding="utf-8")) or {}) if resolved.is_file() else {}
    config = _with_defaults(config)
    seed = config.get("seed")
    return Run(label, path, rows, int(seed) if isinstance(seed, int) else None, config)


def _with_defaults(config: dict) -> dict:
    """The resolved config with the schema's defaults for the fields it predates (a folder
    written before `engine` existed ran PyBullet, the default), so --by reads every key; the
    config as read when the schema no longer reads it."""
    try:
        full = ExperimentConfig.model_validate(config).model_dump(mode="json")
    except (ValueError, TypeError):
        return config
    return {**full, **config} if isinstance(config, dict) else config


def read_runs(paths: Sequence[Path]) -> list[Run]:
    """The runs of these folders, in order; a sweep folder gives one run per point. A run is
    labelled by its folder's name, or by its parent folder and name when two runs share a name
    (results/paper/rock_pile and results/engines/rock_pile: paper/rock_pile, engines/rock_pile)."""
    runs = []
    for path in map(Path, paths):
        if not path.is_dir():
            raise HarnessError(f"{path}: no such results folder")
        if (path / SWEEP_FILE).is_file() and (path / "points").is_dir():
            points = sorted(p for p in (path / "points").iterdir() if (p / "trials.csv").is_file())
            if not points:
                raise HarnessError(f"{path}: a sweep folder without finished points")
            runs += [_read_run(p, f"{path.name}/{p.name}") for p in points]
        else:
            runs.append(_read_run(path, path.name))
    labels = [r.label for r in runs]
    if len(set(labels)) != len(labels):
        runs = [Run(f"{r.path.parent.name}/{r.label}", r.path, r.rows, r.master_seed, r.config) if labels.count(r.label) > 1 else r for r in runs]
        labels = [r.label for r in runs]
    if len(set(labels)) != len(labels):
        raise HarnessError(f"compare: two folders share a name ({', '.join(sorted({x for x in labels if labels.count(x) > 1}))}); pass distinct folders")
    return runs


def order_by(runs: list[Run], key: str) -> list[Run]:
    """The runs sorted by a config key's value and labelled `KEY=value`."""
    try:
        values = [run.value(key) for run in runs]
    except KeyError:
        missing = [run.label for run in runs if not _has(run, key)]
        raise HarnessError(f"--by {key}: not in the resolved config of {', '.join(missing)}") from None
    ordered = sorted(zip(values, range(len(runs))), key=lambda vi: (str(type(vi[0])), vi[0]))
    out = []
    for value, i in ordered:
        run = runs[i]
        out.append(Run(f"{key}={value}" if values.count(value) == 1 else f"{key}={value} ({run.label})",
                       run.path, run.rows, run.master_seed, run.config))  # fmt: skip
    return out


def _has(run: Run, key: str) -> bool:
    try:
        run.value(key)
        return True
    except KeyError:
        return False


@dataclass(frozen=True)
class AcrossRuns:
    """One controller in one run against the same controller in the baseline run."""

    controller: str
    run: str
    baseline: str
    paired: bool
    n: int
    """pairs (paired) or the two runs' trial counts summed (unpaired) [-]"""
    n_run: int
    n_baseline: int
    run_mean: float
    baseline_mean: float
    diff_mean: float
    """run minus baseline [BL/min]"""
    diff_ci_low: float
    diff_ci_high: float


def pairable(a: Run, b: Run, controller: str) -> bool:
    """Whether the controller's trials of a and b ran with the same seeds (pairs exist)."""
    if a.master_seed is None or a.master_seed != b.master_seed:
        return False
    sa, sb = a.world_seeds(controller), b.world_seeds(controller)
    common = sa.keys() & sb.keys()
    return bool(common) and all(sa[k] == sb[k] for k in common)


def _by_pose(trials: dict[tuple[int, int, int], float]) -> list[np.ndarray]:
    poses = sorted({k[:2] for k in trials})
    return [np.array([trials[k] for k in sorted(trials) if k[:2] == p]) for p in poses]


def _mean_resamples(trials: dict[tuple[int, int, int], float], seed_text: str) -> np.ndarray:
    """Bootstrap distribution of one run's mean velocity: poses (every (pile, pose) of a run over
    piles), then repeats within a pose."""
    groups = _by_pose(trials)
    seq = np.random.SeedSequence([BOOTSTRAP_SEED, stable_seed(seed_text)])
    pose_seq, repeat_seq = seq.spawn(2)
    means, _ = two_stage_bootstrap(groups, [np.zeros_like(g) for g in groups], np.random.default_rng(pose_seq),
                                   np.random.default_rng(repeat_seq), N_RESAMPLES)  # fmt: skip
    return means


def across_runs(baseline: Run, run: Run, controller: str) -> AcrossRuns:
    """`controller` in `run` against `baseline` (paired where `pairable`, else unpaired)."""
    a, b = baseline.velocities(controller), run.velocities(controller)
    nan = math.nan
    mean_a = float(np.mean(list(a.values()))) if a else nan
    mean_b = float(np.mean(list(b.values()))) if b else nan
    if not a or not b:
        return AcrossRuns(controller, run.label, baseline.label, False, 0, len(b), len(a), mean_b, mean_a, nan, nan, nan)
    if pairable(baseline, run, controller) and a.keys() & b.keys():
        c: PairedComparison = compare_pair(f"{run.label}:{controller}", f"{baseline.label}:{controller}", b, a)
        return AcrossRuns(controller, run.label, baseline.label, True, c.paired_n, len(b), len(a), mean_b, mean_a,
                          c.diff_mean, c.diff_ci_low, c.diff_ci_high)  # fmt: skip
    boot = _mean_resamples(b, f"{run.label}:{controller}") - _mean_resamples(a, f"{baseline.label}:{controller}")
    low, high = percentile_interval(boot)
    return AcrossRuns(controller, run.label, baseline.label, False, len(a) + len(b), len(b), len(a), mean_b, mean_a,
                      mean_b - mean_a, low, high)  # fmt: skip


@dataclass
class Comparison:
    runs: list[Run]
    reference: str
    within: list[tuple[str, PairedComparison]]
    """(run label, controller against the reference) for every run and controller"""
    across: list[AcrossRuns]


def compare_runs(runs: list[Run], reference: str = "NC") -> Comparison:
    within = []
    for run in runs:
        names = _controllers(run.rows)
        ref = run.velocities(reference)
        if not ref:
            continue
        within += [(run.label, compare_pair(name, reference, run.velocities(name), ref)) for name in names if name != reference]
    across = []
    baseline = runs[0]
    controllers = [c for c in _controllers([r for run in runs for r in run.rows])]
    for run in runs[1:]:
        across += [across_runs(baseline, run, name) for name in controllers if name in {r["controller"] for r in run.rows}]
    if not within and len(runs) < 2:
        raise HarnessError(f"compare: nothing to compare (no trials of the reference {reference!r}, and one run)")
    return Comparison(runs, reference, within, across)


# ---------------------------------------------------------------------------------- output ---
def markdown(comp: Comparison) -> str:
    lines = []
    if comp.within:
        lines += [f"Within each run: controller minus {comp.reference}, paired, mean difference [95 % interval] in body lengths per minute, wins/pairs.", "",
                  f"| run | controller | diff vs {comp.reference} [95 % CI] | wins/pairs |", "|---|---|---:|---:|"]  # fmt: skip
        lines += [f"| {label} | {c.controller} | {interval_text(c.diff_mean, c.diff_ci_low, c.diff_ci_high)} | {c.wins}/{c.paired_n} |"
                  for label, c in comp.within]  # fmt: skip
        lines.append("")
    if comp.across:
        lines += [f"Across runs: each controller's velocity against the baseline run {comp.runs[0].label}; paired where the trial seeds match, else unpaired.", "",
                  "| controller | run | baseline mean | run mean | run - baseline [95 % CI] | pairing | n |", "|---|---|---:|---:|---:|---|---:|"]  # fmt: skip
        for a in comp.across:
            pairing = "paired" if a.paired else "unpaired"
            n = f"{a.n}" if a.paired else f"{a.n_run} + {a.n_baseline}"
            lines.append(f"| {a.controller} | {a.run} | {_f(a.baseline_mean)} | {_f(a.run_mean)} | {interval_text(a.diff_mean, a.diff_ci_low, a.diff_ci_high)} | {pairing} | {n} |")
    return "\n".join(lines) + "\n"


def _f(x: float) -> str:
    return "n/a" if not math.isfinite(x) else f"{x:.2f}"


def forest_plot(comp: Comparison, path: Path) -> Path:
    """Every row of both tables as a point with its 95 % interval, one panel per table."""
    within = [(f"{label}  {c.controller}", c.diff_mean, c.diff_ci_low, c.diff_ci_high) for label, c in comp.within]
    across = [(f"{a.run}  {a.controller} ({'paired' if a.paired else 'unpaired'})", a.diff_mean, a.diff_ci_low, a.diff_ci_high)
              for a in comp.across]  # fmt: skip
    plots.forest_plot([(f"controller - {comp.reference}, within each run", within), (f"run - {comp.runs[0].label}, per controller", across)], path)
    return path


def write_comparison(comp: Comparison, out: Path) -> dict[str, Path]:
    """comparison.md, forest.png and index.html in `out`; returns their paths."""
    out = Path(out)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise HarnessError(f"--out {out}: cannot create it ({exc.strerror or exc})") from None
    text = markdown(comp)
    atomic_write_text(out / "comparison.md", text)
    plot = forest_plot(comp, out / "forest.png")
    runs = "".join(f"<li>{html.escape(r.label)}: <code>{html.escape(str(r.path))}</code></li>" for r in comp.runs)
    body = "".join(f"<pre>{html.escape(block)}</pre>" for block in text.split("\n\n") if block.strip())
    page = (
        "<!doctype html><html><head><meta charset='utf-8'><title>harness compare</title>"
        "<link rel='icon' href='data:,'></head><body><h1>harness compare</h1>"
        f"<ul>{runs}</ul><img src='{plot.name}' alt='forest plot of the differences' style='max-width:100%'>{body}</body></html>"
    )
    atomic_write_text(out / "index.html", page)
    return {"markdown": out / "comparison.md", "plot": plot, "page": out / "index.html"}
