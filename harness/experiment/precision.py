"""Runs that stop when their intervals are precise (`--until-halfwidth`), and planning from a
pilot (`--dry-run --pilot`), simulator-free.

A precision-targeted run goes in rounds. Each round runs the current design (resuming what is
finished), then reads every compared pair of every point: each controller against the
reference, and the further pairs of `analysis.pairs`. The half-width of a pair is half its 95 %
interval's width, (high - low) / 2. The run stops

- when every half-width is at most the target H ("reached"),
- at the cap (`--max-poses N` or `--max-piles N`; "cap"),
- when poses are added over several piles and the pile level alone keeps some pair above H:
  more poses cannot narrow an interval over piles below what the piles' spread allows
  ("piles dominate"; add piles instead).

Otherwise the level (poses, or piles) grows to the size the round's variance components
predict is needed (`needed_size`), by at least one and at most doubling, and at most to the
cap. The stop looks at the widths only, never at where the intervals lie, so it does not
select on significance (results/statistics/COVERAGE.md checks the coverage of intervals
stopped this way). New poses and piles continue the spawn keys (`core.seeds`), so the trials of
earlier rounds are the first trials of the grown design, and a rerun of the same command
resumes: it repeats the same rounds on finished trials and goes on where it stopped.

The predicted half-width of a design of K piles x P poses x R repeats, from the components
(`stats.VarianceComponents`: s_pile, s_pose, s_repeat) of a pilot or of the round. For the t
interval, Student's quantile over the top-level clusters times the standard error of the mean:

    one pile (the pile is fixed):  t(0.975, P - 1) sqrt((s_pose^2 + s_repeat^2 / R) / P)
    several piles:                 t(0.975, K - 1) sqrt((s_pile^2 + s_pose^2 / P + s_repeat^2 / (P R)) / K)

For the percentile bootstrap, 1.96 times the standard deviation of the resampled mean. Each
stage of the multi-stage bootstrap resamples its level's spread again (with the plug-in factor
1 - 1/n), so lower levels count more than once:

    one pile:      v = (1 - 1/P) (s_pose^2 + s_repeat^2 / R) / P + (1 - 1/R) s_repeat^2 / (P R)
    several piles: v = (1 - 1/K) (s_pile^2 + s_pose^2 / P + s_repeat^2 / (P R)) / K
                       + (1 - 1/P) (s_pose^2 + s_repeat^2 / R) / (K P) + (1 - 1/R) s_repeat^2 / (K P R)

(which is why the interval over piles is conservative: results/statistics/COVERAGE.md).
Components that a design cannot estimate (one repeat: no s_repeat; one pile: no s_pile) count
as 0; the pile level is then unknown, and said so.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable, Literal, Sequence

from scipy import stats as sps

from harness.config.schema import ExperimentConfig
from harness.core.errors import HarnessError
from harness.experiment.stats import PairedComparison, VarianceComponents, _finished_velocities, pair_components
from harness.experiment.tables import summarize

Level = Literal["poses", "piles"]


@dataclass(frozen=True)
class Target:
    halfwidth: float
    """the largest half-width a compared pair may keep [BL/min]"""
    level: Level
    """what a round adds"""
    cap: int
    """the most poses (per pile) or piles the design may grow to"""


def parse_target(halfwidth: float | None, max_poses: int | None, max_piles: int | None) -> Target | None:
    """The target of `--until-halfwidth H` with `--max-poses N` or `--max-piles N` (one-line errors)."""
    if halfwidth is None:
        if max_poses is not None or max_piles is not None:
            raise HarnessError("--max-poses/--max-piles: only with --until-halfwidth H")
        return None
    check_halfwidth(halfwidth)
    if (max_poses is None) == (max_piles is None):
        raise HarnessError("--until-halfwidth: give the cap of the level to add, --max-poses N or --max-piles N (one of them)")
    level: Level = "poses" if max_poses is not None else "piles"
    cap = int(max_poses if max_poses is not None else max_piles)  # type: ignore[arg-type]
    if cap < 1:
        raise HarnessError(f"--max-{level} {cap}: must be >= 1")
    return Target(float(halfwidth), level, cap)


def check_halfwidth(halfwidth: float) -> None:
    """A target half-width is a positive number (one-line error)."""
    if not (math.isfinite(halfwidth) and halfwidth > 0):
        raise HarnessError(f"--until-halfwidth {halfwidth}: must be a positive number [BL/min]")


def size_of(cfg: ExperimentConfig, level: Level) -> int:
    return cfg.trial.poses if level == "poses" else cfg.trial.piles


def resized(cfg: ExperimentConfig, level: Level, size: int) -> ExperimentConfig:
    """cfg with `size` poses (per pile) or piles; validated as any config."""
    key = "poses" if level == "poses" else "piles"
    data = cfg.model_dump(mode="json")
    data["trial"][key] = size
    return ExperimentConfig.model_validate(data)


def check_target(cfg: ExperimentConfig, target: Target, where: str) -> None:
    """The design can grow at the target's level, and compares at least one pair."""
    if target.level == "piles" and cfg.world.type == "flat":
        raise HarnessError(f"--max-piles: {where} runs on flat ground, which has one pile; add poses (--max-poses)")
    if size_of(cfg, target.level) > target.cap:
        raise HarnessError(
            f"--max-{target.level} {target.cap}: {where} already has {size_of(cfg, target.level)} {target.level}"
        )
    if len(cfg.controllers) < 2 and not cfg.analysis.pairs:
        raise HarnessError(f"--until-halfwidth: {where} compares no pair (one controller, no analysis.pairs)")


def compared(summary: dict) -> list[PairedComparison]:
    """Every compared pair of a summary: each controller against the reference, then the
    further pairs."""
    out = [s["paired"] for name, s in summary["controllers"].items() if name != summary["reference"] and s["paired"] is not None]
    return out + list(summary.get("pairs", []))


def halfwidth(c: PairedComparison) -> float:
    """(high - low) / 2 of the difference's interval; inf when undefined."""
    width = c.diff_ci_high - c.diff_ci_low
    return width / 2 if math.isfinite(width) else math.inf


def label(c: PairedComparison) -> str:
    return f"{c.controller} - {c.reference}"


def _zero(x: float) -> float:
    return x if math.isfinite(x) else 0.0


Z95 = 1.959963984540054
"""The standard normal's 97.5 % quantile."""


def predicted_halfwidth(comp: VarianceComponents, piles: int, poses: float, repeats: int, method: str) -> float:
    """The expected half-width of a design (see the module docstring); poses may be inf."""
    s_pile2, s_pose2, s_repeat2 = _zero(comp.s_pile) ** 2, _zero(comp.s_pose) ** 2, _zero(comp.s_repeat) ** 2
    k, p, r = piles, poses, repeats
    n_top = k if k > 1 else p
    if n_top < 2:
        return math.inf
    within = s_pose2 + s_repeat2 / r  # the variance of a pose's mean
    if method == "t":
        var = within / p if k == 1 else (s_pile2 + within / p) / k
        return float(sps.t.ppf(0.975, n_top - 1)) * math.sqrt(var)
    var = (1 - 1 / p) * within / p + (1 - 1 / r) * s_repeat2 / (p * r)
    if k > 1:
        var = (1 - 1 / k) * (s_pile2 + within / p) / k + var / k
    return Z95 * math.sqrt(var)


def pile_floor(comp: VarianceComponents, piles: int, method: str) -> float:
    """The half-width that the pile level alone leaves over `piles` piles, with infinitely many poses."""
    return predicted_halfwidth(comp, piles, math.inf, 1, method)


def needed_size(comp: VarianceComponents, design: tuple[int, int, int], level: Level, target: float, method: str, limit: int = 10_000) -> int | None:
    """The smallest poses (or piles) count from 2, the rest of `design` (piles, poses, repeats)
    kept, whose predicted half-width is at most `target`; None when none up to `limit` is."""
    piles, poses, repeats = design
    for n in range(2, limit + 1):
        k, p = (piles, n) if level == "poses" else (n, poses)
        if predicted_halfwidth(comp, k, p, repeats, method) <= target:
            return n
    return None


@dataclass
class PointRound:
    """What one point's tables say after a round."""

    point: str
    """'' for a run, the point id in a sweep"""
    halfwidths: dict[str, float]
    components: dict[str, VarianceComponents]


def read_point(point: str, rows: list[dict], cfg: ExperimentConfig) -> PointRound:
    """The half-widths and variance components of every compared pair of one point's trials."""
    summary = summarize(rows, cfg.reference, cfg.analysis.interval, cfg.analysis.pairs)
    trials = _finished_velocities(rows)
    pairs = compared(summary)
    comps = {}
    for c in pairs:
        comp = pair_components(trials.get(c.controller, {}), trials.get(c.reference, {}))
        if comp is not None:
            comps[label(c)] = comp
    return PointRound(point, {label(c): halfwidth(c) for c in pairs}, comps)


@dataclass
class Decision:
    stop: bool
    reason: str
    """reached, cap, piles dominate, or continue"""
    size: int
    """the next round's size (the current one when stopping)"""
    widest: tuple[str, str, float]
    """(point, pair, half-width) of the widest compared pair"""
    text: str


def decide(points: Sequence[PointRound], cfg: ExperimentConfig, target: Target) -> Decision:
    """Stop, or the next size (see the module docstring). `cfg`: the round's design (of any
    point: every point of a sweep grows alike)."""
    current = size_of(cfg, target.level)
    entries = [(p.point, name, hw) for p in points for name, hw in p.halfwidths.items()]
    if not entries:
        raise HarnessError("--until-halfwidth: no compared pair has trials (every trial failed?)")
    widest = max(entries, key=lambda e: e[2])
    where = f"{widest[0]}: " if widest[0] else ""
    above = [e for e in entries if not e[2] <= target.halfwidth]
    if not above:
        return Decision(True, "reached", current, widest, f"every half-width is at most {target.halfwidth:g} (widest {where}{widest[1]} {widest[2]:.3f})")
    if current >= target.cap:
        return Decision(True, "cap", current, widest, f"at the cap of {target.cap} {target.level}: {where}{widest[1]} has half-width {widest[2]:.3f} > {target.halfwidth:g}")
    design = (cfg.trial.piles, cfg.trial.poses, cfg.trial.repeats)
    method = cfg.analysis.interval
    needs = []
    for point, name, _ in above:
        comp = next(p for p in points if p.point == point).components.get(name)
        if comp is None:
            needs.append(current + 1)
            continue
        if target.level == "poses" and cfg.trial.piles > 1 and pile_floor(comp, cfg.trial.piles, method) > target.halfwidth:
            floor = pile_floor(comp, cfg.trial.piles, method)
            return Decision(
                True, "piles dominate", current, widest,
                f"{point + ': ' if point else ''}{name}: the pile level alone leaves a half-width of {floor:.3f} > "
                f"{target.halfwidth:g} over {cfg.trial.piles} piles, so adding poses cannot reach it; add piles (--max-piles)",
            )  # fmt: skip
        need = needed_size(comp, design, target.level, target.halfwidth, method)
        needs.append(target.cap if need is None else need)
    size = min(max(max(needs), current + 1), 2 * current, target.cap)
    return Decision(False, "continue", size, widest, f"{where}{widest[1]} has half-width {widest[2]:.3f} > {target.halfwidth:g}: {size} {target.level} next")


@dataclass
class Log:
    """The precision block of the manifest."""

    target: Target
    rounds: list[dict] = field(default_factory=list)
    reason: str = ""
    """how the run stopped: reached, cap, piles dominate (`Decision.reason`)"""
    why: str = ""
    """the sentence that says it (`Decision.text`)"""

    def as_dict(self) -> dict:
        return {
            "target_halfwidth": self.target.halfwidth, "level": self.target.level, "cap": self.target.cap,
            "rounds": self.rounds, "stopped": self.reason, "why": self.why,
        }  # fmt: skip


def run_until(
    design: object,
    target: Target,
    run_round: Callable[[object], int],
    read_round: Callable[[object], tuple[ExperimentConfig, list[PointRound]]],
    grow: Callable[[object, int], object],
    log: Callable[[str], None] = print,
) -> tuple[int, Log, object]:
    """The rounds: run `design` (a config or a sweep), read it, decide, grow it, until a stop.
    Returns (the last round's exit code, the log, the last design)."""
    record = Log(target)
    while True:
        code = run_round(design)
        cfg, points = read_round(design)
        decision = decide(points, cfg, target)
        record.rounds.append({
            "size": size_of(cfg, target.level), "piles": cfg.trial.piles, "poses": cfg.trial.poses, "repeats": cfg.trial.repeats,
            "halfwidths": {(f"{p.point}: " if p.point else "") + name: hw for p in points for name, hw in p.halfwidths.items()},
        })  # fmt: skip
        log(f"precision round {len(record.rounds)} ({size_of(cfg, target.level)} {target.level}): {decision.text}")
        if decision.stop:
            record.reason, record.why = decision.reason, decision.text
            return code, record, design
        design = grow(design, decision.size)
