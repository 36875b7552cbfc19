"""The `harness` command on bad input: one line `harness: ...: problem`, exit 2 (never 3, the
internal-error code), no traceback, nothing left behind. Every case stops before a simulation."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from harness.commands.cli import _parser, main

ROOT = Path(__file__).resolve().parents[2]
BAD = ROOT / "tests" / "fixtures" / "bad_configs"
ROCKS = str(ROOT / "configs" / "rock_pile.yaml")
FLAT = str(ROOT / "worlds" / "flat.yaml")
PEGS = str(ROOT / "worlds" / "peg_array.yaml")


def _setup_file_as_cache_parent(tmp: Path) -> list[str]:
    (tmp / "a_file").write_text("not a folder\n")
    return ["--cache-dir", str(tmp / "a_file" / "cache"), "preview", FLAT, "--out", str(tmp / "p.png")]


def _setup_out_is_folder(tmp: Path) -> list[str]:
    (tmp / "pictures").mkdir()
    return ["preview", PEGS, "--out", str(tmp / "pictures")]


def _setup_render_png_out(tmp: Path) -> list[str]:
    return ["render", str(tmp / "trials" / "NC_p00_r00"), "--format", "png", "--out", str(tmp / "x.png")]


def _setup_circular_yaml(tmp: Path) -> list[str]:
    return ["validate", str(BAD / "self_referencing_anchor.yaml")]


def _setup_stray_world_key(tmp: Path) -> list[str]:
    return ["validate", str(BAD / "world_file_with_controllers.yaml")]


def _setup_set_section_scalar(tmp: Path) -> list[str]:
    return ["validate", str(ROOT / "configs" / "flat.yaml"), "--set", "trial=5"]


def _setup_pegs_do_not_fit(tmp: Path) -> list[str]:
    return ["run", str(BAD / "pegs_do_not_fit.yaml"), "--out", str(tmp / "never")]


def _setup_start_outside_pile(tmp: Path) -> list[str]:
    return ["run", str(BAD / "start_outside_pile.yaml"), "--out", str(tmp / "never")]


# (name, argv maker, what stderr must say)
CASES = [
    ("cache_dir_unwritable", _setup_file_as_cache_parent, "--cache-dir {tmp}/a_file/cache: cannot create it"),
    ("preview_out_is_folder", _setup_out_is_folder, "--out {tmp}/pictures: is a folder"),
    ("preview_out_not_png", lambda tmp: ["preview", PEGS, "--out", str(tmp / "p.jpg")], "--out {tmp}/p.jpg: the preview is a PNG"),
    ("preview_negative_seed", lambda tmp: ["preview", PEGS, "--seed", "-1", "--out", str(tmp / "p.png")], "--seed -1: must be >= 0"),
    ("render_png_out_named_png", _setup_render_png_out, "--out {tmp}/x.png: png frames go into a folder"),
    ("yaml_anchor_refers_to_itself", _setup_circular_yaml, "self_referencing_anchor.yaml: controllers.1: refers to itself"),
    ("world_file_with_experiment_key", _setup_stray_world_key, "controllers: an experiment setting in a world file"),
    ("set_section_to_scalar", _setup_set_section_scalar, "flat.yaml: trial: expected a mapping of fields, got 5"),
    ("run_pegs_do_not_fit", _setup_pegs_do_not_fit, "pegs_do_not_fit.yaml: world.density_per_m2: 64 pegs requested"),
    ("run_start_outside_pile", _setup_start_outside_pile, "start_outside_pile.yaml: world.start_region: spans x"),
    ("until_without_cap", lambda tmp: ["run", FLAT, "--out", str(tmp / "never"), "--until-halfwidth", "0.05"], "--max-poses N or --max-piles N"),
    ("until_negative", lambda tmp: ["run", FLAT, "--out", str(tmp / "never"), "--until-halfwidth", "-1", "--max-poses", "9"], "--until-halfwidth -1.0: must be a positive number"),
    ("cap_without_until", lambda tmp: ["run", FLAT, "--out", str(tmp / "never"), "--max-poses", "9"], "--max-poses/--max-piles: only with --until-halfwidth"),
    ("until_piles_on_flat", lambda tmp: ["run", FLAT, "--out", str(tmp / "never"), "--until-halfwidth", "0.05", "--max-piles", "4"], "--max-piles: flat runs on flat ground, which has one pile"),
    ("until_with_shard", lambda tmp: ["run", PEGS, "--out", str(tmp / "never"), "--until-halfwidth", "0.05", "--max-poses", "9", "--shard", "0/2"], "--until-halfwidth: not with --shard"),
    ("until_cap_below_design", lambda tmp: ["run", PEGS, "--out", str(tmp / "never"), "--until-halfwidth", "0.05", "--max-poses", "3"], "--max-poses 3: peg_array already has 5 poses"),
    ("pilot_without_dry_run", lambda tmp: ["run", FLAT, "--out", str(tmp / "never"), "--pilot", str(tmp)], "--pilot: only with --dry-run"),
    ("dry_run_no_pilot", lambda tmp: ["run", FLAT, "--out", str(tmp / "never"), "--dry-run", "--until-halfwidth", "0.05"], "has no trials to plan from; give a pilot with --pilot DIR"),
    ("dry_run_pilot_missing", lambda tmp: ["run", FLAT, "--dry-run", "--pilot", str(tmp / "nowhere")], "--pilot {tmp}/nowhere: no such results folder"),
    ("plugin_not_loadable", lambda tmp: ["validate", FLAT, "--set", "controllers=[NC, 'nowhere_ctrl:Wiggle']"], "flat.yaml: controllers: controller nowhere_ctrl:Wiggle: cannot load it (ModuleNotFoundError"),
    ("run_plugin_not_loadable", lambda tmp: ["run", FLAT, "--out", str(tmp / "never"), "--set", "controllers=[NC, 'nowhere_ctrl:Wiggle']"], "controllers: controller nowhere_ctrl:Wiggle: cannot load it"),
    ("dry_run_pilot_no_trials", lambda tmp: ["run", FLAT, "--dry-run", "--pilot", str(tmp)], "--pilot {tmp}: no trials.csv"),
    ("engine_unknown", lambda tmp: ["run", FLAT, "--out", str(tmp / "never"), "--set", "engine=ode"], "engine: must be one of 'pybullet' or 'mujoco' (got 'ode')"),
    ("mujoco_loose_rocks", lambda tmp: ["validate", ROCKS, "--set", "engine=mujoco", "--set", "world.freeze=false"], "world.freeze: false (loose rocks) with engine mujoco: not supported"),
    ("mujoco_pybullet_renderer", lambda tmp: ["run", FLAT, "--out", str(tmp / "never"), "--set", "engine=mujoco", "--set", "video.renderer=tiny"], "video.renderer: tiny is PyBullet's renderer"),
    ("mujoco_velocity_gain", lambda tmp: ["validate", FLAT, "--set", "engine=mujoco", "--set", "snake.actuator.velocity_gain=0.5"], "snake.actuator.velocity_gain: 0.5 with engine mujoco"),
]


@pytest.mark.parametrize("name, make_argv, expected", CASES, ids=[c[0] for c in CASES])
def test_bad_input_is_one_line_exit_2(name, make_argv, expected, tmp_path):
    argv = make_argv(tmp_path)
    env = dict(os.environ, HARNESS_CACHE_DIR=str(tmp_path / "cache"))
    proc = subprocess.run([sys.executable, "-m", "harness", *argv], capture_output=True, text=True, cwd=tmp_path, env=env, timeout=300)
    err = proc.stderr.strip()
    assert proc.returncode in (1, 2), err
    assert proc.returncode == 2, err
    assert "Traceback" not in err and "internal error" not in err
    assert len(err.splitlines()) == 1, err
    assert err.startswith("harness: ")
    assert expected.format(tmp=tmp_path) in err
    left = [p for p in tmp_path.rglob("*") if p.name.startswith(".") or ".tmp" in p.name]
    assert not left, f"left behind: {left}"
    assert not (tmp_path / "never").exists()


def test_debug_is_accepted_after_the_command(capsys):
    args = _parser().parse_args(["validate", FLAT, "--debug"])
    assert args.debug is True
    assert _parser().parse_args(["validate", FLAT]).debug is False
    assert _parser().parse_args(["--debug", "validate", FLAT]).debug is True
    assert main(["validate", "--quiet", FLAT, "--debug"]) == 0


def test_cache_dir_is_accepted_after_the_command(tmp_path):
    args = _parser().parse_args(["preview", FLAT, "--cache-dir", str(tmp_path)])
    assert args.cache_dir == tmp_path
    assert _parser().parse_args(["--cache-dir", str(tmp_path), "preview", FLAT]).cache_dir == tmp_path


def test_validate_runs_the_world_kind_checks(capsys):
    assert main(["validate", "--quiet", PEGS, "--set", "world.density_per_m2=500"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith(f"harness: {PEGS}: world.density_per_m2: 128000 pegs requested but only")
    assert "\n" not in err
