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
    "reference_not_run.yaml": "reference_controller: must be one of controllers ['NC', 'DS'] (got PDC)",
    "section_not_mapping.yaml": "trial: input should be a valid dictionary",
    "tab_indent.yaml": "line 3: invalid YAML",
    "top_level_list.yaml": "top level must be a mapping",
    "unknown_controller.yaml": "controllers.1: must be one of 'NC', 'NDC', 'PDC' or 'DS' (got 'XYZ')",
    "unknown_top_key.yaml": "controler: unknown key",
    "unknown_video_format.yaml": "video.format: must be one of",
    "unknown_world_type.yaml": "world.type: unknown world type 'lava_lake'",
    "world_file_not_string.yaml": "world.file: must be a path",
    "wrong_type_seed.yaml": "seed: input should be a valid integer (got 'seven')",
    "zero_windows.yaml": "controller.lateral.windows: must be >= 1 (got 0)",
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


def test_strict_types_reject_strings_for_numbers():
    with pytest.raises(ConfigError, match="trial.duration_s"):
        build_experiment({"trial": {"duration_s": "10"}})
