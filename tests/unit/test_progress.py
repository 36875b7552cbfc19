"""Progress of long steps: the terminal line, the periodic log lines, the note before a first
world build, and the trial progress of `harness run` with one worker."""

from __future__ import annotations

import io
import logging
from types import SimpleNamespace

from harness.config.schema import PegArrayWorld, RockPileWorld
from harness.experiment import progress as progress_mod
from harness.experiment.batch import Progress
from harness.experiment.prepare import build_note, is_cached, prepare_world
from harness.experiment.progress import ProgressLine, settle_text


class _Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_terminal_line_is_rewritten_in_place(monkeypatch):
    monkeypatch.setattr(progress_mod, "TTY_EVERY_S", 0.0)
    stream = _Terminal()
    with ProgressLine("NC_p00_r00", stream=stream) as line:
        line.trial(30.0, 120.0)
        line.trial(60.0, 120.0)
    text = stream.getvalue()
    assert text.count("\r") >= 3 and "\n" not in text
    assert "NC_p00_r00: 0:00 elapsed, 30/120 s simulated (25 %)" in text
    assert "60/120 s simulated (50 %)" in text
    assert text.endswith("\r")  # cleared at the end, the next log line starts clean


def test_log_lines_when_not_a_terminal(monkeypatch, caplog):
    caplog.set_level(logging.INFO)
    stream = io.StringIO()
    monkeypatch.setattr(progress_mod, "LOG_EVERY_S", 0.0)
    with ProgressLine("building the rock pile", stream=stream) as line:
        line.settle(SimpleNamespace(at_rest=1200, total=3150, phase="freezing", eta_s=95.0))
    assert stream.getvalue() == ""
    assert "building the rock pile: 0:00 elapsed, freezing 1200/3150 rocks at rest, about 1:35 left" in caplog.messages


def test_log_lines_are_periodic(monkeypatch, caplog):
    caplog.set_level(logging.INFO)
    clock = [100.0]
    monkeypatch.setattr(progress_mod.time, "monotonic", lambda: clock[0])
    line = ProgressLine("trial", stream=io.StringIO())
    for t in range(120):
        clock[0] += 1.0  # one simulated second per wall second
        line.trial(float(t), 120.0)
    lines = [m for m in caplog.messages if m.startswith("trial:")]
    assert len(lines) == 120 // int(progress_mod.LOG_EVERY_S)


def test_settle_text_of_any_report():
    assert settle_text("settled") == "settled"
    assert settle_text(SimpleNamespace(at_rest=3, total=9, phase="verifying", eta_s=None)) == "verifying 3/9 rocks at rest"


def test_note_before_a_first_build_counts_rocks_and_pegs(tmp_path):
    pile = RockPileWorld(rocks=3150, region_m=[10.5, 10.5])
    note = build_note(pile, 7, tmp_path)
    assert note.startswith("building the rock pile (3150 rocks, seed 7): the first build settles it, about 2 minutes on 2 cores")
    assert f"later runs read it from {tmp_path / 'worlds'}" in note
    small = build_note(RockPileWorld(rocks=60, region_m=[1.5, 1.5]), 7, None)
    assert small == "building the rock pile (60 rocks, seed 7): the first build settles it, under a minute on 2 cores"
    assert build_note(PegArrayWorld(region_m=[2.0, 2.0], density_per_m2=4.0), 1, None) == "building the peg array (16 pegs, seed 1)"


def test_prepare_world_notes_a_build_once(tmp_path, caplog):
    caplog.set_level(logging.INFO)
    pegs = PegArrayWorld(region_m=[2.0, 2.0], density_per_m2=4.0, min_spacing_m=0.3)
    assert not is_cached(pegs, 3, tmp_path)
    recipe, info = prepare_world(pegs, 3, tmp_path)
    assert info["cache"] == "miss" and recipe.n_pegs == 16
    assert any(m.startswith("building the peg array (16 pegs, seed 3)") for m in caplog.messages)
    assert any(m.startswith("peg array seed 3: 16 pegs, built in") for m in caplog.messages)
    caplog.clear()
    assert is_cached(pegs, 3, tmp_path)
    _, info = prepare_world(pegs, 3, tmp_path)
    assert info["cache"] == "hit" and not caplog.messages


def test_serial_run_reports_trial_progress(monkeypatch, caplog):
    caplog.set_level(logging.INFO)
    monkeypatch.setattr(progress_mod, "LOG_EVERY_S", 0.0)
    batch = Progress(total=2, initial=0)
    report = batch.trial("DS_p00_r01")
    report(12.0, 20.0)
    batch.close()
    assert any(m.startswith("DS_p00_r01: ") and m.endswith("12/20 s simulated (60 %)") for m in caplog.messages)
