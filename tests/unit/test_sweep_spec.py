"""Sweep files: strict validation with the point named, stable point ids, counts."""

from __future__ import annotations

import hashlib
import re
import shutil
from pathlib import Path

import pytest

from harness.config.load import parse_override
from harness.core.errors import ConfigError, HarnessError
from harness.experiment.sweep_spec import (
    ID_HASH_CHARS,
    ID_TEXT_CHARS,
    describe,
    load_sweep,
    override_text,
    point_id,
    short_keys,
)

ROOT = Path(__file__).resolve().parents[2]
FLAT = ROOT / "configs" / "flat.yaml"
BAD = ROOT / "tests" / "fixtures" / "bad_configs"

DESIGN = f"""
name: omega_gains
base: {FLAT}
set: {{trial.poses: 3, trial.repeats: 2, "controllers": [NC, DS]}}
grid:
  controller.lateral.temporal_frequency_rad_s: [0.5, 1.0, 2.0]
  controller.lateral.stiffness: [4.0, 6.0]
zip:
  world.seed: [101, 202]
  world.ground_friction: [1.0, 0.5]
"""


def write(folder: Path, text: str, name: str = "sweep.yaml") -> Path:
    path = folder / name
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text, encoding="utf-8")
    return path


def error_of(path: Path) -> str:
    with pytest.raises(ConfigError) as info:
        load_sweep(path)
    text = str(info.value)
    assert "\n" not in text and isinstance(info.value, HarnessError)
    return text


def test_grid_times_zip_points_counts_and_values(tmp_path):
    sweep = load_sweep(write(tmp_path, DESIGN))
    assert sweep.name == "omega_gains"
    assert sweep.base == FLAT
    assert sweep.keys == (
        "controller.lateral.temporal_frequency_rad_s", "controller.lateral.stiffness", "world.seed", "world.ground_friction",
    )  # fmt: skip
    assert len(sweep.points) == 3 * 2 * 2
    assert sweep.trials == 12 * 3 * 2 * 2  # points x poses x repeats x controllers
    first, second, last = sweep.points[0], sweep.points[1], sweep.points[-1]
    assert first.values == {
        "controller.lateral.temporal_frequency_rad_s": 0.5, "controller.lateral.stiffness": 4.0,
        "world.seed": 101, "world.ground_friction": 1.0,
    }  # fmt: skip
    assert second.values["world.seed"] == 202 and second.values["controller.lateral.stiffness"] == 4.0  # zip fastest
    assert last.values["controller.lateral.temporal_frequency_rad_s"] == 2.0  # first grid key slowest
    cfg = last.config
    assert cfg.name == "omega_gains"
    assert cfg.controllers == ["NC", "DS"] and cfg.trial.poses == 3 and cfg.trial.repeats == 2
    assert cfg.controller.lateral.temporal_frequency_rad_s == 2.0 and cfg.controller.lateral.stiffness == 6.0
    assert cfg.world.seed == 202 and cfg.world.ground_friction == 0.5
    assert cfg.world.start_region.size_m == [0.2, 0.2]  # the rest comes from the base's world file
    assert len({p.point_id for p in sweep.points}) == 12


def test_trial_count_per_point_follows_its_config(tmp_path):
    text = f"base: {FLAT}\nset: {{trial.repeats: 2}}\ngrid: {{trial.poses: [1, 3], controllers: [[NC], [NC, DS, PDC]]}}\n"
    sweep = load_sweep(write(tmp_path, text))
    assert [p.trials for p in sweep.points] == [2, 6, 6, 18]
    assert sweep.trials == 32
    shown = describe(sweep)
    assert "4 points, 32 trials" in shown
    for p in sweep.points:
        assert p.point_id in shown
    assert "18 (3 x 2 x 3)" in shown


def test_default_name_is_the_file_stem(tmp_path):
    sweep = load_sweep(write(tmp_path, f"base: {FLAT}\ngrid: {{seed: [1, 2]}}\n", "friction sweep.yaml"))
    assert sweep.name == "friction_sweep"
    assert {p.config.name for p in sweep.points} == {"friction_sweep"}


def test_base_is_relative_to_the_sweep_folder_not_the_cwd(tmp_path, monkeypatch):
    shutil.copy(FLAT, write(tmp_path, "", "configs/flat.yaml"))
    shutil.copy(ROOT / "worlds" / "flat.yaml", write(tmp_path, "", "worlds/flat.yaml"))
    path = write(tmp_path / "sweeps", "base: ../configs/flat.yaml\ngrid: {seed: [1, 2]}\n")
    monkeypatch.chdir(write(tmp_path, "", "elsewhere/x").parent)
    assert load_sweep(path).base == tmp_path / "sweeps" / ".." / "configs" / "flat.yaml"
    # A path that exists from the cwd only is not taken.
    monkeypatch.chdir(ROOT)
    other = write(tmp_path / "sweeps", "base: configs/flat.yaml\ngrid: {seed: [1, 2]}\n", "cwd.yaml")
    assert error_of(other) == (
        f"{other}: base: no such file 'configs/flat.yaml' (relative to the sweep file's folder {other.parent})"
    )


def test_a_bad_value_at_one_point_names_the_point(tmp_path):
    text = f"base: {FLAT}\ngrid: {{controller.lateral.stiffness: [4.0, -1]}}\nzip: {{world.seed: [101]}}\n"
    path = write(tmp_path, text)
    assert error_of(path) == (
        f"{path}: grid point controller.lateral.stiffness=-1, world.seed=101: "
        "controller.lateral.stiffness: must be >= 0.0 (got -1)"
    )


BAD_SWEEPS = {
    "unknown top key": (f"base: {FLAT}\ngrids: {{seed: [1]}}\n", "grids: unknown key (expected name, base, set, grid, zip)"),
    "grid value not a list": (f"base: {FLAT}\ngrid: {{seed: 3}}\n", "grid.seed: must be a list of values (got '3')"),
    "empty grid list": (f"base: {FLAT}\ngrid: {{seed: []}}\n", "grid.seed: empty list"),
    "empty zip list": (f"base: {FLAT}\nzip: {{seed: []}}\n", "zip.seed: empty list"),
    "grid not a mapping": (f"base: {FLAT}\ngrid: [seed, 1]\n", "grid: must be a mapping of dotted keys (got list)"),
    "nothing swept": (f"base: {FLAT}\nset: {{seed: 1}}\n", "grid: nothing is swept (give a grid or a zip)"),
    "zip lengths": (
        f"base: {FLAT}\nzip: {{world.seed: [1, 2], world.ground_friction: [1.0, 0.5, 0.2]}}\n",
        "zip: lists differ in length (world.seed has 2, world.ground_friction has 3)",
    ),
    "key in grid and zip": (f"base: {FLAT}\ngrid: {{seed: [1, 2]}}\nzip: {{seed: [3]}}\n", "seed: in both grid and zip"),
    "key in set and grid": (f"base: {FLAT}\nset: {{seed: 1}}\ngrid: {{seed: [1, 2]}}\n", "seed: in both set and grid"),
    "key inside a set section": (
        f"base: {FLAT}\nset: {{controller.lateral: {{stiffness: 3.0}}}}\ngrid: {{controller.lateral.stiffness: [4.0]}}\n",
        "grid.controller.lateral.stiffness: overlaps set.controller.lateral",
    ),
    "duplicate grid value": (
        f"base: {FLAT}\ngrid: {{trial.duration_s: [1, 2, 1.0]}}\n", "grid.trial.duration_s: values 0 and 2 are the same (1)"
    ),
    "duplicate zip row": (f"base: {FLAT}\nzip: {{seed: [1, 1], trial.poses: [2, 2]}}\n", "zip: rows 0 and 1 are the same"),
    "malformed key": (f"base: {FLAT}\ngrid: {{trial..poses: [1]}}\n", "grid: 'trial..poses': keys are dotted config fields"),
    "name swept": (f"base: {FLAT}\ngrid: {{name: [a, b]}}\n", "grid.name: the points are named by the sweep's top-level name"),
    "bad sweep name": (f"name: a b\nbase: {FLAT}\ngrid: {{seed: [1]}}\n", "name: string should match pattern"),
    "missing base key": ("grid: {seed: [1]}\n", "base: required field is missing"),
    "missing base file": ("base: nowhere.yaml\ngrid: {seed: [1]}\n", "base: no such file 'nowhere.yaml'"),
    "invalid base": (
        f"base: {BAD / 'negative_length.yaml'}\ngrid: {{seed: [1]}}\n",
        f"base: {BAD / 'negative_length.yaml'}: snake.module_length_m: must be > 0",
    ),
    "unknown key in set": (f"base: {FLAT}\nset: {{trial.posess: 3}}\ngrid: {{seed: [1]}}\n", "set: trial.posess: unknown key"),
    "bad value in set": (f"base: {FLAT}\nset: {{trial.poses: 0}}\ngrid: {{seed: [1]}}\n", "set: trial.poses: must be >= 1 (got 0)"),
    "unknown config key in grid": (
        f"base: {FLAT}\ngrid: {{controller.lateral.stifness: [4.0]}}\n",
        "grid point controller.lateral.stifness=4.0: controller.lateral.stifness: unknown key",
    ),
    "key unknown to this world": (
        f"base: {FLAT}\ngrid: {{world.rocks: [100]}}\n",
        "grid point world.rocks=100: world.rocks: unknown key",
    ),
    "bad value at the last point": (
        f"base: {FLAT}\ngrid: {{controller.calibration.duration_s: [20.0, 5.0]}}\n"
        "zip: {controller.calibration.transient_s: [1.0, 6.0]}\n",
        "grid point controller.calibration.duration_s=5.0, controller.calibration.transient_s=6.0: "
        "controller.calibration.transient_s: must be < duration_s (got 6.0 >= 5.0)",
    ),
}


@pytest.mark.parametrize("case", sorted(BAD_SWEEPS))
def test_bad_sweep_is_one_line_naming_file_and_field(case, tmp_path):
    text, expected = BAD_SWEEPS[case]
    path = write(tmp_path, text)
    message = error_of(path)
    assert message.startswith(f"{path}: ")
    assert expected in message


def test_point_ids_survive_adding_a_grid_value(tmp_path):
    before = load_sweep(write(tmp_path, DESIGN, "a.yaml"))
    after = load_sweep(write(tmp_path, DESIGN.replace("stiffness: [4.0, 6.0]", "stiffness: [4.0, 5.0, 6.0]"), "b.yaml"))
    old = {p.point_id: p.values for p in before.points}
    new = {p.point_id: p.values for p in after.points}
    assert len(new) == 18
    assert all(new[pid] == values for pid, values in old.items())


def test_point_id_format_and_hash():
    values = {"controller.lateral.temporal_frequency_rad_s": 0.5, "controller.lateral.stiffness": 4.0}
    digest = hashlib.sha256(
        b'{"controller.lateral.stiffness":4.0,"controller.lateral.temporal_frequency_rad_s":0.5}'
    ).hexdigest()[:6]
    assert point_id(values) == f"temporal_frequency_rad_s=0.5__stiffness=4__{digest}"
    assert point_id({"trial.poses": 1}) == point_id({"trial.poses": 1.0})  # numbers hash as floats
    assert point_id({"a": [1, 2]}) != point_id({"a": [1, 3]})


def test_point_ids_are_short_safe_and_unique_for_long_values():
    long_a = {"world.file": "worlds/" + "x" * 200 + "a.yaml", "world.seed": 1}
    long_b = {"world.file": "worlds/" + "x" * 200 + "b.yaml", "world.seed": 1}
    odd = {"note": "a b/c:d__e", "controllers": ["NC", "DS"], "flag": True, "missing": None}
    for values in (long_a, long_b, odd):
        pid = point_id(values)
        assert re.fullmatch(r"[A-Za-z0-9._=-]+(_[A-Za-z0-9._=-]+)*__[0-9a-f]{6}", pid), pid
        assert len(pid) <= ID_TEXT_CHARS + 2 + ID_HASH_CHARS
    assert point_id(long_a) != point_id(long_b)
    assert point_id(odd).startswith("note=a_b_c_d_e__controllers=NC_DS__flag=true__missing=null__")


def test_short_keys_disambiguate_shared_tails():
    keys = ["controller.lateral.stiffness", "controller.dorsal.stiffness", "world.seed"]
    assert short_keys(keys) == {
        "controller.lateral.stiffness": "lateral.stiffness",
        "controller.dorsal.stiffness": "dorsal.stiffness",
        "world.seed": "seed",
    }


def test_loading_is_deterministic(tmp_path):
    path = write(tmp_path, DESIGN)
    one, two = load_sweep(path), load_sweep(path)
    assert [p.point_id for p in one.points] == [p.point_id for p in two.points]
    assert [p.config.model_dump() for p in one.points] == [p.config.model_dump() for p in two.points]
    assert describe(one) == describe(two)


@pytest.mark.parametrize(
    "value", [0.5, 1e-05, -1, 3150, "NC", "yes", "1.0", None, True, [-0.4, 0.4], ["NC", "DS"], {"a": 1, "b": [1, 2]}]
)
def test_values_go_through_the_set_syntax_unchanged(value):
    parts, parsed = parse_override(override_text("controller.lateral.x", value))
    assert parts == ["controller", "lateral", "x"]
    assert parsed == value and type(parsed) is type(value)
