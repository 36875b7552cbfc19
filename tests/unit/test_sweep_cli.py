"""`harness sweep` before anything runs: bad sweeps and options are one line and exit 2 with
nothing written, `--dry-run` prints the design, Ray missing names its extra (simulator-free)."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

from harness.commands.cli import main
from harness.experiment.sweep_spec import describe, load_sweep

ROOT = Path(__file__).resolve().parents[2]
FLAT = ROOT / "configs" / "flat.yaml"


def sweep_file(folder: Path, body: str) -> Path:
    path = folder / "sweep.yaml"
    path.write_text(f"base: {FLAT}\n" + body, encoding="utf-8")
    return path


def one_line_error(capsys) -> str:
    err = capsys.readouterr().err.strip()
    assert err.startswith("harness: ") and "\n" not in err and "Traceback" not in err, err
    return err


@pytest.mark.parametrize(
    "body, expected",
    [
        ("grid: {controller.lateral.stiffnes: [1, 2]}\n", "controller.lateral.stiffnes: unknown key"),
        ("grid: {trial.poses: [1, 0]}\n", "trial.poses: must be >= 1 (got 0)"),
        ("grid: {seed: []}\n", "grid.seed: empty list"),
        ("set: {trial.poses: 2}\n", "nothing is swept"),
        ("grid: {seed: [1, 2]}\nrepeat: 3\n", "repeat: unknown key"),
    ],
)
def test_a_bad_sweep_is_one_line_exit_2_and_writes_nothing(tmp_path, capsys, body, expected):
    out = tmp_path / "out"
    assert main(["sweep", str(sweep_file(tmp_path, body)), "--out", str(out)]) == 2
    assert expected in one_line_error(capsys)
    assert not out.exists()


@pytest.mark.parametrize(
    "option, expected",
    [
        (["--shard", "2/2"], "--shard 2/2: need 0 <= I < N"),
        (["--shard", "half"], "--shard half: expected I/N"),
        (["--workers", "0"], "--workers: must be >= 1"),
        (["--ray-address", "10.0.0.1:6379"], "--ray-address: only with --executor ray"),
    ],
)
def test_bad_options_are_one_line_exit_2(tmp_path, capsys, option, expected):
    out = tmp_path / "out"
    assert main(["sweep", str(sweep_file(tmp_path, "grid: {seed: [1, 2]}\n")), "--out", str(out), *option]) == 2
    assert expected in one_line_error(capsys)
    assert not out.exists()


def test_dry_run_prints_the_points_and_runs_nothing(tmp_path, capsys):
    path = sweep_file(tmp_path, "set: {trial.poses: 2, controllers: [NC, DS]}\ngrid: {seed: [1, 2], trial.repeats: [1, 3]}\n")
    out = tmp_path / "out"
    assert main(["sweep", str(path), "--out", str(out), "--dry-run"]) == 0
    printed = capsys.readouterr().out
    assert printed == describe(load_sweep(path))
    assert "4 points, 32 trials" in printed
    assert not out.exists()


def test_without_ray_the_ray_executor_is_one_line_naming_the_extra(monkeypatch, tmp_path, capsys):
    monkeypatch.setitem(sys.modules, "ray", None)  # `import ray` now raises ImportError
    out = tmp_path / "out"
    for argv in (["sweep", str(sweep_file(tmp_path, "grid: {seed: [1, 2]}\n")), "--executor", "ray"],
                 ["run", str(FLAT), "--executor", "ray"]):  # fmt: skip
        assert main([*argv, "--out", str(out)]) == 2
        err = one_line_error(capsys)
        assert "ray extra" in err and "pip install -e '.[ray]'" in err
    assert not out.exists()
