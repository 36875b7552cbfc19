"""The trials of an experiment, and how a finished trial is recognised (resume), simulator-free.

A trial is (controller, pose, repeat), and in a design over several piles (pile, controller,
pose, repeat). Its `config_hash` covers everything that changes its
result; a trial folder whose `trial.json` carries the same hash and a final status is finished
and skipped on a rerun. `RECORD_VERSION` is part of every hash: bump it whenever the code changes
results (even in the last bits), so that resume never mixes trials of old and new code.
"""

from __future__ import annotations

import importlib.metadata
import importlib.util
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence, TypeVar

from harness.config.load import canonical_hash, load_experiment
from harness.config.schema import ExperimentConfig
from harness.core.atomic import read_json
from harness.core import plugins
from harness.core.errors import HarnessError
from harness.core.names import CONTROLLERS
from harness.sim.mujoco_versions import unsupported_mujoco

RECORD_VERSION = 4
"""The version of the trial records this code writes; records of another version are not
compared with these, and a run refuses a folder that holds them. 3: recipe format 4 (piles
without BLAS) and the planar displacement in Python floats; 4: the contacts per environment
(bare modules on the peg board, the skin at along ratio 0.75 in the pile: docs/MODEL.md,
"Contacts per environment"), the model frozen in results/paper/PROPULSION.md."""
HASH_EXCLUDE = {
    "name": True, "engine": True, "controllers": True, "variants": True, "reference_controller": True, "video": True,
    "analysis": True, "trial": {"poses", "repeats", "piles", "wall_time_limit_s"},
}  # fmt: skip
"""Config fields that do not change a trial's result: names, which trials exist, the reference
and the comparisons of the tables, video, the wall-clock limit. The engine enters the hash apart,
and only when it is not the default (`config_hash`), so PyBullet trials keep their hashes. A variant's trial is hashed from
the config it runs with (`ExperimentConfig.for_controller`), so the variants themselves are
outside."""


@dataclass(frozen=True)
class TrialSpec:
    trial_id: str
    controller: str
    pose: int
    repeat: int
    video: bool
    pile: int = 0


T = TypeVar("T")


@dataclass(frozen=True)
class Shard:
    """The `index`-th of `count` disjoint slices of a planned trial list (`--shard I/N`).

    A shard takes the planned items whose position in the list is `index` modulo `count`: the
    list is deterministic (`plan_trials`, and for a sweep its points in order, each point's
    trials in plan order), so shards of the same config or sweep are disjoint, together hold every
    trial, and differ in size by at most one."""

    index: int
    count: int

    @property
    def label(self) -> str:
        """`shard-I-of-N`, in the names of the shard's manifest and lock."""
        return f"shard-{self.index}-of-{self.count}"

    def select(self, items: Sequence[T]) -> list[T]:
        return [item for position, item in enumerate(items) if position % self.count == self.index]


_SHARD = re.compile(r"^\s*(\d+)\s*/\s*(\d+)\s*$")


def parse_shard(text: str | None) -> Shard | None:
    """`I/N` (0 <= I < N) as a Shard; None for no text and for `0/1` (the whole list)."""
    if text is None:
        return None
    match = _SHARD.match(text)
    if not match:
        raise HarnessError(f"--shard {text}: expected I/N, e.g. 0/2 (the first of two shards)")
    index, count = int(match.group(1)), int(match.group(2))
    if count < 1 or index >= count:
        raise HarnessError(f"--shard {text}: need 0 <= I < N (got I={index}, N={count})")
    return None if count == 1 else Shard(index, count)


def manifest_name(shard: Shard | None) -> str:
    """`manifest.json`, or `manifest.shard-I-of-N.json` for one shard of a run."""
    return "manifest.json" if shard is None else f"manifest.{shard.label}.json"


def trial_id(controller: str, pose: int, repeat: int, pile: int = 0) -> str:
    """`DS_p03_r01`; on a pile other than 0, `DS_pile02_p03_r01`; a plug-in's `module:Class` as
    `module_Class` (a folder name)."""
    name = re.sub(r"[^A-Za-z0-9_-]", "_", controller)
    return f"{name}_p{pose:02d}_r{repeat:02d}" if pile == 0 else f"{name}_pile{pile:02d}_p{pose:02d}_r{repeat:02d}"


def check_plugins(cfg: ExperimentConfig, where: str = "") -> None:
    """Load every plug-in controller of the config, and find the engine's package (one-line
    HarnessError naming it when one cannot be loaded), before anything is built or written."""
    if cfg.engine == "mujoco":
        if importlib.util.find_spec("mujoco") is None:
            raise HarnessError(f"{where}engine: mujoco needs the MuJoCo package, which is not installed: pip install -e '.[mujoco]'")
        reason = unsupported_mujoco(importlib.metadata.version("mujoco"))
        if reason:
            raise HarnessError(f"{where}{reason}")
    for name in cfg.plugins:
        try:
            plugins.version_of(name)
        except HarnessError as exc:
            raise HarnessError(f"{where}controllers: {exc}") from None


def hashed_controller(law: str) -> str:
    """The controller's part of a trial's hash: the paper's name, or a plug-in's name and its
    declared version (`name@version`)."""
    return law if law in CONTROLLERS else f"{law}@{plugins.version_of(law)}"


def config_hash(cfg: ExperimentConfig, spec: TrialSpec, version: int = RECORD_VERSION) -> str:
    """Hash of everything that changes this trial's result (not video, not the batch size), as
    the code of record version `version` computed it. A variant's trial hashes as the trial of
    its paper controller in the config it runs with; the pile enters only when it is not 0."""
    run_cfg, law = cfg.for_controller(spec.controller)
    payload = run_cfg.model_dump(mode="json", exclude=HASH_EXCLUDE)
    keyed = {"v": version, "cfg": payload, "controller": hashed_controller(law), "pose": spec.pose, "repeat": spec.repeat}
    if cfg.engine != "pybullet":
        keyed["engine"] = cfg.engine
    return canonical_hash(keyed if spec.pile == 0 else {**keyed, "pile": spec.pile})


def record_version_of(record: dict, cfg: ExperimentConfig, spec: TrialSpec) -> int | None:
    """The record version a trial record was written at: its `record_version` field, or (records
    written before the field existed) the version whose `config_hash` of this config and trial
    equals the record's; None when no version's does (another config)."""
    version = record.get("record_version")
    if isinstance(version, int):
        return version
    for candidate in range(RECORD_VERSION, 0, -1):
        if record.get("config_hash") == config_hash(cfg, spec, candidate):
            return candidate
    return None


def finished_records(out_dir: Path, specs: Sequence[TrialSpec]) -> list[tuple[TrialSpec, dict]]:
    """(spec, record) of every planned trial whose folder holds a finished `trial.json`."""
    found = []
    for spec in specs:
        record = read_json(Path(out_dir) / "trials" / spec.trial_id / "trial.json")
        if record is not None and record.get("status") in ("ok", "failed"):
            found.append((spec, record))
    return found


def check_record_versions(cfg: ExperimentConfig, out_dir: Path, specs: Sequence[TrialSpec]) -> None:
    """Refuse to run into a folder whose finished trials carry another record version: resume
    would redo them over the old records without a word (their hashes no longer match)."""
    older: dict[int, int] = {}
    for spec, record in finished_records(out_dir, specs):
        version = record_version_of(record, cfg, spec)
        if version is not None and version != RECORD_VERSION:
            older[version] = older.get(version, 0) + 1
    if older:
        counts = ", ".join(f"{n} at record version {v}" for v, n in sorted(older.items()))
        raise HarnessError(
            f"{out_dir}: holds finished trials of other code ({counts}; this harness writes version "
            f"{RECORD_VERSION}); use --fresh to redo them, or --out for a new folder"
        )


def check_recipe(cfg: ExperimentConfig, out_dir: Path, specs: Sequence[TrialSpec], recipes: dict[int, str]) -> None:
    """Refuse to run into a folder whose finished trials of this config ran on another world
    recipe (the same key built differently): resume would mix two worlds in one table.
    recipes: pile -> the content hash its world builds as."""
    other = [
        (spec, record) for spec, record in finished_records(out_dir, specs)
        if record.get("config_hash") == config_hash(cfg, spec)
        and record.get("recipe_sha256") not in (None, recipes[spec.pile])
    ]  # fmt: skip
    if other:
        theirs = sorted({r["recipe_sha256"][:12] for _, r in other})
        ours = sorted({recipes[spec.pile][:12] for spec, _ in other})
        raise HarnessError(
            f"{out_dir}: {len(other)} finished trial(s) ran on world recipe {', '.join(theirs)}..., this world "
            f"builds as {', '.join(ours)}...; use --fresh to redo them, or --out for a new folder"
        )


def plan_trials(cfg: ExperimentConfig, video: bool) -> list[TrialSpec]:
    """Every trial of the experiment, pile by pile, pose-major within a pile so early results
    cover every controller."""
    specs = []
    for pile in range(cfg.trial.piles):
        for pose in range(cfg.trial.poses):
            for repeat in range(cfg.trial.repeats):
                for controller in cfg.controllers:
                    wants_video = video and cfg.video.enabled and (cfg.video.which == "all" or repeat == 0)
                    specs.append(TrialSpec(trial_id(controller, pose, repeat, pile), controller, pose, repeat, wants_video, pile))
    return specs


def is_finished(trial_dir: Path, expected_hash: str) -> bool:
    record = read_json(trial_dir / "trial.json")
    return record is not None and record.get("config_hash") == expected_hash and record.get("status") in ("ok", "failed")


def flatten(data: dict, prefix: str = "") -> dict:
    """{"a.b": leaf} of a nested dict."""
    out = {}
    for key, value in data.items():
        name = f"{prefix}{key}"
        if isinstance(value, dict):
            out.update(flatten(value, name + "."))
        else:
            out[name] = value
    return out


def check_same_experiment(cfg: ExperimentConfig, out_dir: Path) -> None:
    """Refuse to mix trials of different configs in one folder (finished results would be lost).

    Extending a batch (more poses, repeats or controllers) or changing video settings is fine."""
    resolved = out_dir / "config.resolved.yaml"
    if not resolved.exists() or not (out_dir / "trials").is_dir():
        return
    try:
        old = load_experiment(resolved)
    except HarnessError:
        return
    before = flatten(old.model_dump(mode="json", exclude=HASH_EXCLUDE))
    after = flatten(cfg.model_dump(mode="json", exclude=HASH_EXCLUDE))
    changed = sorted(k for k in before.keys() | after.keys() if before.get(k) != after.get(k))
    if changed:
        shown = ", ".join(changed[:4]) + (f" and {len(changed) - 4} more" if len(changed) > 4 else "")
        raise HarnessError(
            f"{out_dir}: holds trials of a different config ({shown} changed); "
            "use --fresh to replace them, or --out for a new folder"
        )
