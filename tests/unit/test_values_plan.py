"""Value tests of the trial plan and the resume check: ids, order, and the config hash leaf by leaf.

A finished trial is skipped on a rerun when its recorded hash matches, so a config leaf that
changes a result but not the hash would silently keep a stale result. Every leaf of the schema
is perturbed to another valid value and the hash must change, except for the leaves declared
not to change a result.
"""

from __future__ import annotations

import copy
import inspect
import json
import typing

import pytest

from harness.experiment.plan import HASH_EXCLUDE, RECORD_VERSION, TrialSpec, check_same_experiment, config_hash, is_finished, plan_trials, trial_id
from harness.config.load import dump_resolved
from pydantic import BaseModel

from harness.config import schema
from harness.config.schema import ExperimentConfig
from harness.core.errors import HarnessError

NOT_RESULT_AFFECTING_SECTIONS = {"name", "controllers", "reference_controller", "video", "analysis"}
NOT_RESULT_AFFECTING_LEAVES = {("trial", "poses"), ("trial", "repeats"), ("trial", "piles"), ("trial", "wall_time_limit_s")}


def _literal_values(annotation):
    if typing.get_origin(annotation) is typing.Literal:
        return list(typing.get_args(annotation))
    return [v for arg in typing.get_args(annotation) for v in _literal_values(arg)]


# every value a Literal field of the schema allows, and a name
STRING_CHOICES = tuple(
    dict.fromkeys(
        value
        for _, model in inspect.getmembers(schema, inspect.isclass)
        if issubclass(model, BaseModel)
        for field in model.model_fields.values()
        for value in _literal_values(field.annotation)
    )
) + ("other-name",)
SPEC = TrialSpec("NC_p00_r00", "NC", 0, 0, False)


def _leaves(data, path=()):
    """Paths of every leaf of a model dump; list elements are leaves of their own."""
    if isinstance(data, dict):
        for key, value in data.items():
            yield from _leaves(value, path + (key,))
    elif isinstance(data, list):
        for i in range(len(data)):
            yield path + (i,)
    else:
        yield path


def _get(data, path):
    for key in path:
        data = data[key]
    return data


def _candidates(value):
    if isinstance(value, bool):
        return [not value]
    if isinstance(value, int):
        return [value + 1, value - 1, value * 2]
    if isinstance(value, float):
        return [c for c in (value * 1.1, value * 0.9, value + 0.01, value - 0.01, value * 2, value / 2) if c != value]
    if isinstance(value, str):
        return [c for c in STRING_CHOICES if c != value]
    if value is None:
        return [1, 0.05, [-1.0, 1.0], *STRING_CHOICES]
    raise AssertionError(f"unexpected leaf {value!r}")


def _perturbed(base: dict, path: tuple):
    """A valid config differing from base at path only, or None when there is none."""
    for candidate in _candidates(_get(base, path)):
        data = copy.deepcopy(base)
        _get(data, path[:-1])[path[-1]] = candidate
        try:
            cfg = ExperimentConfig.model_validate(data)
        except ValueError:
            continue
        if _get(cfg.model_dump(), path) == candidate:
            return cfg
    if isinstance(path[-1], int):  # a list element without another valid value: drop it
        data = copy.deepcopy(base)
        del _get(data, path[:-1])[path[-1]]
        try:
            return ExperimentConfig.model_validate(data)
        except ValueError:
            return None
    return None


def _result_affecting(path: tuple) -> bool:
    return path[0] not in NOT_RESULT_AFFECTING_SECTIONS and path[:2] not in NOT_RESULT_AFFECTING_LEAVES


@pytest.mark.parametrize("world", ["flat", "peg_array", "rock_pile"])
def test_every_result_affecting_leaf_changes_the_hash_and_no_other_does(world):
    base_cfg = ExperimentConfig.model_validate({"world": {"type": world}})
    base = base_cfg.model_dump()
    reference = config_hash(base_cfg, SPEC)
    changed, unchanged, stuck = set(), set(), set()
    for path in _leaves(base):
        cfg = _perturbed(base, path)
        if cfg is None:
            stuck.add(path)
            continue
        (changed if config_hash(cfg, SPEC) != reference else unchanged).add(path)
    wrong = {p for p in changed if not _result_affecting(p)} | {p for p in unchanged if _result_affecting(p)}
    assert not wrong, f"hash reacts wrongly to {sorted(wrong, key=str)}"
    # the world type can only change from the flat world (the others have fields flat lacks); the
    # peg layout and its lattice pitch only change together (checked below); the flat world has
    # one pile only
    lattice = {("world", "layout"), ("world", "lattice_spacing_m")} if world == "peg_array" else set()
    assert stuck == ({("trial", "piles")} if world == "flat" else {("world", "type")} | lattice)
    if world == "peg_array":
        hexagonal = [
            config_hash(ExperimentConfig.model_validate({"world": {"type": world, "layout": "hexagonal", "lattice_spacing_m": d}}), SPEC)
            for d in (0.3, 0.4)
        ]
        assert len({reference, *hexagonal}) == 3
    # the walk saw every section
    assert {p[0] for p in changed} == {"seed", "engine", "world", "snake", "controller", "trial"}
    assert {p[0] for p in unchanged} == {"name", "controllers", "reference_controller", "video", "trial", "analysis"}
    assert NOT_RESULT_AFFECTING_LEAVES - ({("trial", "piles")} if world == "flat" else set()) <= unchanged and ("video", "camera", "fov_deg") in unchanged
    assert len(changed) > 60


def test_hash_exclusions_are_the_declared_ones():
    assert HASH_EXCLUDE == {
        "name": True, "engine": True, "controllers": True, "variants": True, "reference_controller": True, "video": True,
        "analysis": True, "trial": {"poses", "repeats", "piles", "wall_time_limit_s"},
    }  # fmt: skip


def test_the_engine_enters_the_hash_only_when_it_is_not_pybullet():
    default = ExperimentConfig.model_validate({"world": {"type": "rock_pile"}})
    named = ExperimentConfig.model_validate({"world": {"type": "rock_pile"}, "engine": "pybullet"})
    mujoco = ExperimentConfig.model_validate({"world": {"type": "rock_pile"}, "engine": "mujoco"})
    assert config_hash(named, SPEC) == config_hash(default, SPEC)  # PyBullet trials keep their hashes
    assert config_hash(mujoco, SPEC) != config_hash(default, SPEC)


def test_pile_0_keeps_the_one_pile_hash_and_other_piles_differ():
    one = ExperimentConfig.model_validate({"world": {"type": "rock_pile"}})
    many = ExperimentConfig.model_validate({"world": {"type": "rock_pile"}, "trial": {"piles": 3}})
    assert config_hash(many, SPEC) == config_hash(one, SPEC)
    hashes = {config_hash(many, TrialSpec(trial_id("NC", 0, 0, k), "NC", 0, 0, False, k)) for k in range(3)}
    assert len(hashes) == 3
    ids = [s.trial_id for s in plan_trials(many, video=False)]
    assert ids[0] == "NC_p00_r00" and "NC_pile02_p04_r03" in ids and len(ids) == len(set(ids)) == 3 * 5 * 4 * 4


def test_a_variant_trial_is_the_trial_of_its_settings():
    region = {"lateral": {"absition_scope": "region"}, "dorsal": {"absition_scope": "region"}}
    base = ExperimentConfig.model_validate({
        "controllers": ["NC", "DS", "DS_region"],
        "variants": {"DS_region": {"controller": "DS", "set": {"lateral.absition_scope": "region", "dorsal.absition_scope": "region"}}},
    })  # fmt: skip
    plain = ExperimentConfig.model_validate({"controller": region})
    variant = TrialSpec("DS_region_p00_r00", "DS_region", 0, 0, False)
    assert config_hash(base, variant) == config_hash(plain, TrialSpec("DS_p00_r00", "DS", 0, 0, False))
    assert config_hash(base, variant) != config_hash(base, TrialSpec("DS_p00_r00", "DS", 0, 0, False))
    # the paper's controllers keep the hash of a config without variants
    assert config_hash(base, SPEC) == config_hash(ExperimentConfig(), SPEC)
    run_cfg, law = base.for_controller("DS_region")
    assert law == "DS" and run_cfg.controller.lateral.absition_scope == "region" and run_cfg.variants == {}


def test_hash_covers_the_trial_not_its_id_or_video():
    cfg = ExperimentConfig()
    reference = config_hash(cfg, SPEC)
    assert config_hash(cfg, TrialSpec("NC_p00_r00", "DS", 0, 0, False)) != reference
    assert config_hash(cfg, TrialSpec("NC_p00_r00", "NC", 1, 0, False)) != reference
    assert config_hash(cfg, TrialSpec("NC_p00_r00", "NC", 0, 1, False)) != reference
    assert config_hash(cfg, TrialSpec("renamed", "NC", 0, 0, True)) == reference


def test_hash_value_is_stable():
    # Pinned: a refactor that changes the hash of an unchanged config makes every finished trial
    # of every results folder run again. Change this literal only with RECORD_VERSION or a
    # result-affecting config change.
    assert RECORD_VERSION == 4
    assert config_hash(ExperimentConfig(), SPEC) == "07d2c6685e12780c"


def _write_trial(folder, record):
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "trial.json").write_text(json.dumps(record))


def test_a_changed_hash_makes_a_finished_trial_unfinished(tmp_path):
    cfg = ExperimentConfig()
    old = config_hash(cfg, SPEC)
    _write_trial(tmp_path, {"trial_id": SPEC.trial_id, "config_hash": old, "status": "ok"})
    assert is_finished(tmp_path, old)
    new = config_hash(cfg.model_copy(update={"seed": 1}), SPEC)
    assert new != old
    assert not is_finished(tmp_path, new)


@pytest.mark.parametrize("status, finished", [("ok", True), ("failed", True), ("running", False), (None, False)])
def test_only_ok_or_failed_records_are_finished(tmp_path, status, finished):
    _write_trial(tmp_path, {"config_hash": "h", "status": status})
    assert is_finished(tmp_path, "h") is finished


def test_missing_or_corrupt_record_is_not_finished(tmp_path):
    assert not is_finished(tmp_path / "missing", "h")
    (tmp_path / "trial.json").write_text('{"config_hash": "h", "status": "ok"')
    assert not is_finished(tmp_path, "h")


def test_trial_ids_and_plan_order():
    assert trial_id("PDC", 3, 12) == "PDC_p03_r12"
    cfg = ExperimentConfig.model_validate({"controllers": ["NC", "DS"], "trial": {"poses": 2, "repeats": 2}})
    plan = [(s.trial_id, s.controller, s.pose, s.repeat, s.video) for s in plan_trials(cfg, video=True)]
    assert plan == [
        ("NC_p00_r00", "NC", 0, 0, True),
        ("DS_p00_r00", "DS", 0, 0, True),
        ("NC_p00_r01", "NC", 0, 1, False),
        ("DS_p00_r01", "DS", 0, 1, False),
        ("NC_p01_r00", "NC", 1, 0, True),
        ("DS_p01_r00", "DS", 1, 0, True),
        ("NC_p01_r01", "NC", 1, 1, False),
        ("DS_p01_r01", "DS", 1, 1, False),
    ]
    assert not any(s.video for s in plan_trials(cfg, video=False))
    off = cfg.model_copy(update={"video": cfg.video.model_copy(update={"enabled": False})})
    assert not any(s.video for s in plan_trials(off, video=True))
    every = cfg.model_copy(update={"video": cfg.video.model_copy(update={"which": "all"})})
    assert all(s.video for s in plan_trials(every, video=True))


def _results_folder(tmp_path, cfg):
    (tmp_path / "trials").mkdir()
    (tmp_path / "config.resolved.yaml").write_text(dump_resolved(cfg))


def test_same_experiment_check_allows_batch_size_and_video_changes(tmp_path):
    cfg = ExperimentConfig()
    _results_folder(tmp_path, cfg)
    check_same_experiment(cfg, tmp_path)
    bigger = ExperimentConfig.model_validate({"controllers": ["DS"], "trial": {"poses": 9, "repeats": 9}, "video": {"fps": 5.0}})
    check_same_experiment(bigger, tmp_path)


def test_same_experiment_check_names_the_changed_fields(tmp_path):
    _results_folder(tmp_path, ExperimentConfig())
    with pytest.raises(HarnessError, match=r"holds trials of a different config \(snake.modules changed\)"):
        check_same_experiment(ExperimentConfig.model_validate({"snake": {"modules": 12}}), tmp_path)
    five = {"seed": 3, "snake": {"modules": 12, "diameter_m": 0.06}, "trial": {"duration_s": 10.0, "settle_s": 0.5}}
    with pytest.raises(HarnessError, match=r"\(seed, snake.diameter_m, snake.modules, trial.duration_s and 1 more changed\)"):
        check_same_experiment(ExperimentConfig.model_validate(five), tmp_path)


def test_same_experiment_check_without_earlier_trials(tmp_path):
    (tmp_path / "config.resolved.yaml").write_text(dump_resolved(ExperimentConfig()))
    check_same_experiment(ExperimentConfig.model_validate({"seed": 5}), tmp_path)  # no trials/ folder yet


def test_same_experiment_check_lists_up_to_four_fields(tmp_path):
    _results_folder(tmp_path, ExperimentConfig())
    four = {"seed": 3, "snake": {"modules": 12, "diameter_m": 0.06}, "trial": {"duration_s": 10.0}}
    message = r"\(seed, snake.diameter_m, snake.modules, trial.duration_s changed\); use --fresh to replace them, or --out for a new folder$"
    with pytest.raises(HarnessError, match=message):
        check_same_experiment(ExperimentConfig.model_validate(four), tmp_path)


def test_same_experiment_check_ignores_an_unreadable_earlier_config(tmp_path):
    (tmp_path / "trials").mkdir()
    (tmp_path / "config.resolved.yaml").write_text("snake: {modules: [\n")
    check_same_experiment(ExperimentConfig.model_validate({"seed": 5}), tmp_path)


def test_same_experiment_check_sees_fields_of_one_side_only(tmp_path):
    # flat -> peg array: the type changed, and the peg fields exist on one side only
    _results_folder(tmp_path, ExperimentConfig())
    pegs = ExperimentConfig.model_validate({"world": {"type": "peg_array"}})
    with pytest.raises(HarnessError, match=r"\(world.density_per_m2, world.diameter_m, world.friction, world.height_m and 5 more changed\)"):
        check_same_experiment(pegs, tmp_path)
