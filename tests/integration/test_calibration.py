"""Friction-offset calibration: measured on flat ground with NC, cached, recorded, overridable."""

from __future__ import annotations

from pathlib import Path

import pytest

import harness.sim.calibration as calibration
from harness.config.load import load_experiment

pytestmark = pytest.mark.sim
ROOT = Path(__file__).resolve().parents[2]
SHORT = ["controller.calibration.duration_s=4.0", "controller.calibration.transient_s=1.0"]


def test_offsets_are_measured_once_then_cached(tmp_path, monkeypatch):
    cfg = load_experiment(ROOT / "configs" / "rock_pile.yaml", SHORT)
    first = calibration.friction_offsets(cfg, tmp_path)
    assert first["source"] == {"lateral": "calibration", "dorsal": "calibration"}
    assert abs(first["lateral"]) < 0.1 and abs(first["dorsal"]) < 0.1
    assert first["calibration"]["flat_velocity_bl_per_min"] > 0.5
    files = list((tmp_path / "calibration").glob("*.json"))
    assert len(files) == 1

    def must_not_run(*args, **kwargs):
        raise AssertionError("calibration ran again despite a valid cache entry")

    monkeypatch.setattr(calibration, "measure_offsets", must_not_run)
    assert calibration.friction_offsets(cfg, tmp_path)["lateral"] == first["lateral"]
    # the thresholds do not change the calibration (same key); the gait does
    other = load_experiment(ROOT / "configs" / "rock_pile.yaml", SHORT + ["controller.lateral.absition_thresholds_rad_s=[-1, 1]"])
    assert calibration.calibration_key(other) == calibration.calibration_key(cfg)
    faster = load_experiment(ROOT / "configs" / "rock_pile.yaml", SHORT + ["controller.lateral.temporal_frequency_rad_s=1.5"])
    assert calibration.calibration_key(faster) != calibration.calibration_key(cfg)


def test_corrupt_cache_entry_is_measured_again(tmp_path, monkeypatch):
    cfg = load_experiment(ROOT / "configs" / "rock_pile.yaml", SHORT)
    path = tmp_path / "calibration" / f"{calibration.calibration_key(cfg)}.json"
    path.parent.mkdir(parents=True)
    path.write_text('{"key": "trunc')
    calls = []
    monkeypatch.setattr(calibration, "measure_offsets", lambda cfg, cache: calls.append(1) or {"lateral": 0.01, "dorsal": -0.02, "flat_velocity_bl_per_min": 1.0})
    result = calibration.friction_offsets(cfg, tmp_path)
    assert calls == [1] and result["lateral"] == 0.01 and result["dorsal"] == -0.02
    assert calibration.friction_offsets(cfg, tmp_path)["dorsal"] == -0.02 and calls == [1]


def test_explicit_offsets_skip_the_calibration(tmp_path, monkeypatch):
    cfg = load_experiment(ROOT / "configs" / "peg_array.yaml", ["controller.lateral.friction_offset_rad=0.05"])
    monkeypatch.setattr(calibration, "measure_offsets", lambda *a: (_ for _ in ()).throw(AssertionError("ran")))
    result = calibration.friction_offsets(cfg, tmp_path)
    assert result["lateral"] == 0.05 and result["source"] == {"lateral": "config", "dorsal": "plane disabled"}
