"""The Python API against the command line: `harness.run` writes the folder `harness run` writes,
and `harness.run_trial` gives that trial's numbers in this process."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import harness
from harness.core.errors import HarnessError

pytestmark = pytest.mark.sim
ROOT = Path(__file__).resolve().parents[2]
SET = [
    "trial.duration_s=2",
    "controllers=[NC, DS]",
    "trial.poses=1",
    "trial.repeats=2",
    "trial.settle_s=0.3",
    "controller.calibration.duration_s=4.0",
    "controller.calibration.transient_s=1.0",
]


def test_run_and_run_trial_agree(tmp_path: Path, cache_dir: Path) -> None:
    results = harness.run(ROOT / "configs" / "flat.yaml", set=SET, out=tmp_path / "flat", cache_dir=cache_dir)
    assert isinstance(results, harness.Results) and len(results.trials) == 4
    row = results.trials.set_index("trial_id").loc["DS_p00_r01"]
    one = harness.run_trial(ROOT / "configs" / "flat.yaml", "DS", pose=0, repeat=1, set=SET, cache_dir=cache_dir)
    assert one.status == "ok" and row["status"] == "ok"
    assert one.metrics["displacement_m"] == row["displacement_m"]
    assert one.metrics["velocity_bl_per_min"] == row["velocity_bl_per_min"]
    np.testing.assert_array_equal(one.series.centroid, results.series("DS_p00_r01").centroid)
    assert results.paired().set_index("controller").loc["DS", "paired_n"] == 2
    with pytest.raises(HarnessError, match="controller 'PDC': not among"):
        harness.run_trial(ROOT / "configs" / "flat.yaml", "PDC", set=SET, cache_dir=cache_dir)


def test_another_interval_method_rewrites_only_the_tables(tmp_path: Path, cache_dir: Path) -> None:
    out = tmp_path / "flat"
    harness.run(ROOT / "configs" / "flat.yaml", set=SET, out=out, cache_dir=cache_dir)
    records = {p: p.stat().st_mtime_ns for p in out.glob("trials/*/trial.json")}
    assert "Student's t" not in (out / "summary.md").read_text()
    results = harness.run(ROOT / "configs" / "flat.yaml", set=SET + ["analysis.interval=t"], out=out, cache_dir=cache_dir)
    assert {p: p.stat().st_mtime_ns for p in out.glob("trials/*/trial.json")} == records  # no trial reran
    assert "Student's t intervals on the per-pose mean differences" in (out / "summary.md").read_text()
    assert results.config.analysis.interval == "t"
