"""Config loading and validation: every shipped config is valid, every malformed one is rejected
with one line that names the file and the field, exit code 2 and no traceback."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from harness.commands.cli import main
from harness.config.load import build_experiment, dump_resolved, load_experiment, parse_override
from harness.config.schema import ExperimentConfig
from harness.core.errors import ConfigError

ROOT = Path(__file__).resolve().parents[2]
BAD = ROOT / "tests" / "fixtures" / "bad_configs"

EXPECTED = {
    "anisotropy_out_of_range.yaml": "snake.skin.along_ratio: must be <= 1",
    "bad_yaml_syntax.yaml": "line 4: invalid YAML",
    "bool_as_string.yaml": "snake.self_collision:",
    "calibration_transient_too_long.yaml": "controller.calibration.transient_s: must be < duration_s",
    "dorsal_thresholds_collapse.yaml": "controller.dorsal.absition_thresholds_rad_s: must be given",
    "duplicate_controllers.yaml": "controllers: duplicate names",
    "duplicate_key.yaml": "line 4: invalid YAML: duplicate key 'seed'",
    "empty.yaml": "empty file",
    "float_repeats.yaml": "trial.repeats: input should be a valid integer (got 2.5)",
    "inverted_rock_radius.yaml": "world.radius_m: need 0 < min <= max",
    "inverted_thresholds.yaml": "controller.lateral.absition_thresholds_rad_s: need lower < 0 < upper",
    "missing_world_file.yaml": "world.file: no such file",
    "negative_length.yaml": "snake.module_length_m: must be > 0",
    "no_controllers.yaml": "controllers: list should have at least 1 item",
    "pegs_overlap.yaml": "world.min_spacing_m: must exceed diameter_m",
    "rates_not_divisible.yaml": "trial.control_rate_hz: must divide physics_rate_hz",
    "rate_too_small.yaml": "trial.control_rate_hz: must divide physics_rate_hz into a whole number of physics steps (got 240.0 / 5e-324 = inf)",
    "section_not_mapping.yaml": "trial: expected a mapping of fields, got 5",
    "self_referencing_anchor.yaml": "controllers.1: refers to itself",
    "self_referencing_nested_anchor.yaml": "world.start_region.center_m.1: refers to itself",
    "pegs_do_not_fit.yaml": "world.density_per_m2: 64 pegs requested but only 28 fit",
    "start_outside_world.yaml": "world.start_region: reaches 2.07 m from the origin, beyond extent_m = 2.0 m",
    "start_outside_pile.yaml": "world.start_region: spans x = -0.75..0.75 m, outside the rock pile's drop region",
    "start_outside_pegs.yaml": "world.start_region: spans x = 2.75..3.25 m, outside the peg array",
    "world_file_with_trial.yaml": "trial: an experiment setting in a world file",
    "world_file_with_controllers.yaml": "controllers: an experiment setting in a world file",
    "reference_not_run.yaml": "reference_controller: must be one of controllers ['NC', 'DS'] (got PDC)",
    "tab_indent.yaml": "line 3: invalid YAML",
    "top_level_list.yaml": "top level must be a mapping",
    "unknown_controller.yaml": "controllers: XYZ: not one of NC, NDC, PDC, DS, not a name in variants and not a plug-in",
    "unknown_top_key.yaml": "controler: unknown key",
    "unknown_video_format.yaml": "video.format: must be one of",
    "unknown_world_type.yaml": "world.type: unknown world type 'lava_lake'",
    "world_file_not_string.yaml": "world.file: must be a path",
    "wrong_type_seed.yaml": "seed: input should be a valid integer (got 'seven')",
    "zero_windows.yaml": "controller.lateral.windows: must be >= 1 (got 0)",
    "variant_bad_field.yaml": "variants.DS_x.set: lateral.absition_scop: not a field of controller",
    "variant_bad_value.yaml": "variants.DS_x.set: lateral.absition_scope: input should be 'window' or 'region' (got 'everywhere')",
    "variant_builtin_name.yaml": "variants.PDC: a variant's name is a letter then letters, digits or _, and not one of NC",
    "pair_not_run.yaml": "analysis.pairs.0: PDC not in controllers ['NC', 'DS']",
    "piles_on_flat.yaml": "trial.piles: 3 piles need a world with a seed (rock_pile, peg_array), not flat",
}


def test_every_fixture_has_an_expectation():
    assert {p.name for p in BAD.glob("*.yaml")} == set(EXPECTED)
    assert len(EXPECTED) >= 15


@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_bad_config_is_one_line_exit_2(name, capsys):
    path = BAD / name
    code = main(["validate", "--quiet", str(path)])
    err = capsys.readouterr().err.strip()
    assert code == 2
    assert err.count("\n") == 0, err
    assert err.startswith(f"harness: {path}: ")
    assert EXPECTED[name] in err
    assert "Traceback" not in err


def test_validate_cli_subprocess_has_no_traceback():
    proc = subprocess.run(
        [sys.executable, "-m", "harness", "validate", str(BAD / "zero_windows.yaml")],
        capture_output=True, text=True, cwd=ROOT,
    )  # fmt: skip
    assert proc.returncode == 2
    assert proc.stderr.strip() == f"harness: {BAD / 'zero_windows.yaml'}: controller.lateral.windows: must be >= 1 (got 0)"


def test_missing_config_file(capsys):
    assert main(["validate", "nope/does_not_exist.yaml"]) == 2
    assert "nope/does_not_exist.yaml: no such file" in capsys.readouterr().err


@pytest.mark.parametrize("path", sorted((ROOT / "configs").glob("*.yaml")) + sorted((ROOT / "worlds").glob("*.yaml")))
def test_shipped_configs_are_valid(path, capsys):
    assert main(["validate", "--quiet", str(path)]) == 0


@pytest.mark.parametrize("path", sorted((ROOT / "configs").glob("*.yaml")))
def test_resolved_config_round_trips(path, tmp_path):
    cfg = load_experiment(path)
    text = dump_resolved(cfg)
    resolved = tmp_path / "config.resolved.yaml"
    resolved.write_text(text)
    again = load_experiment(resolved)
    assert again == cfg
    assert "file" not in yaml.safe_load(text)["world"]


def test_world_file_fields_are_overridable_and_set_wins():
    cfg = load_experiment(ROOT / "configs" / "rock_pile.yaml", ["world.rocks=7", "world.seed=11", "trial.duration_s=5", "controllers=[NC, DS]"])
    assert cfg.world.type == "rock_pile" and cfg.world.rocks == 7 and cfg.world.seed == 11
    assert cfg.trial.duration_s == 5.0 and cfg.controllers == ["NC", "DS"]


def test_set_errors_are_one_line():
    with pytest.raises(ConfigError, match="expected KEY=VALUE"):
        parse_override("trial.duration_s")
    with pytest.raises(ConfigError, match="trial.duration_s: must be > 0"):
        load_experiment(ROOT / "configs" / "flat.yaml", ["trial.duration_s=-1"])
    with pytest.raises(ConfigError, match="seed is not a section"):
        load_experiment(ROOT / "configs" / "flat.yaml", ["seed.x=1"])


def test_defaults_have_descriptions_and_units():
    def walk(model):
        for name, field in model.model_fields.items():
            assert field.description, f"{model.__name__}.{name} has no description"
            annotation = field.annotation
            if isinstance(annotation, type) and hasattr(annotation, "model_fields"):
                walk(annotation)

    walk(ExperimentConfig)


def test_world_yaml_runs_as_default_experiment():
    cfg = load_experiment(ROOT / "worlds" / "peg_array.yaml")
    assert cfg.world.type == "peg_array" and cfg.name == "peg_array"


def test_scientific_notation_is_a_number(tmp_path):
    path = tmp_path / "sci.yaml"
    path.write_text("trial:\n  duration_s: 1e2\n  wall_time_limit_s: 1.0e9\n  settle_s: 5E-1\nseed: 10\nname: '1e3'\n")
    cfg = load_experiment(path, ["trial.pose_jitter_m=2e-3", "snake.skin.contact_stiffness_n_m=+3E4"])
    assert cfg.trial.duration_s == 100.0 and cfg.trial.wall_time_limit_s == 1e9 and cfg.trial.settle_s == 0.5
    assert cfg.trial.pose_jitter_m == 0.002 and cfg.snake.skin.contact_stiffness_n_m == 3e4
    assert cfg.seed == 10 and cfg.name == "1e3"  # ints stay ints, quoted text stays text
    assert parse_override("name=e5")[1] == "e5" and parse_override("name=1e")[1] == "1e"
    assert parse_override("x=.5")[1] == 0.5 and parse_override("x=-1.5e+2")[1] == -150.0


def test_scientific_integer_field_says_integer():
    with pytest.raises(ConfigError, match=r"trial\.poses: input should be a valid integer \(got 1000\.0\)"):
        load_experiment(ROOT / "configs" / "flat.yaml", ["trial.poses=1e3"])


def test_set_section_to_scalar_is_plain():
    with pytest.raises(ConfigError) as err:
        load_experiment(ROOT / "configs" / "flat.yaml", ["trial=5"])
    assert str(err.value).endswith(": trial: expected a mapping of fields, got 5")
    assert "TrialConfig" not in str(err.value)


def test_set_value_referring_to_itself():
    with pytest.raises(ConfigError, match=r"--set controllers=&a \[NC, \*a\]: value refers to itself"):
        parse_override("controllers=&a [NC, *a]")


def test_resolved_config_carries_descriptions():
    text = dump_resolved(load_experiment(ROOT / "configs" / "rock_pile.yaml"))
    lines = text.splitlines()
    assert "  duration_s: 120.0  # simulated duration of a trial [s]" in lines
    assert "trial:  # trial design" in lines
    assert "  rocks: 3150  # number of rocks [-]" in lines
    assert "    center_m: [0.0, 0.0]  # [x, y] [m]" in lines
    fields = [line for line in lines if ":" in line and not line.lstrip().startswith("#")]
    assert all("  # " in line for line in fields), [line for line in fields if "  # " not in line]


def test_validate_prints_descriptions(capsys):
    assert main(["validate", str(ROOT / "configs" / "rock_pile.yaml")]) == 0
    out = capsys.readouterr().out
    assert "  duration_s: 120.0  # simulated duration of a trial [s]" in out.splitlines()


def test_strict_types_reject_strings_for_numbers():
    with pytest.raises(ConfigError, match="trial.duration_s"):
        build_experiment({"trial": {"duration_s": "10"}})
