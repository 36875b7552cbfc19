"""Value tests of the results tables: the paper's Fig. 5 numbers and the exact CSV and Markdown.

The table is small enough to work out by hand: unequal repeats per pose, one failed trial that
has a velocity (it must not count), a controller with one trial, one with only a failure, and a
controller name outside the paper's four (listed after them).
"""

from __future__ import annotations

import json
import math

import pytest

from harness.config.schema import ExperimentConfig
from harness.core.errors import HarnessError
from harness.experiment.stats import METHOD_NOTE
from harness.experiment.tables import (
    TRIAL_COLUMNS,
    read_trials_csv,
    row_from_record,
    summarize,
    summary_csv_text,
    summary_markdown,
    trials_csv_text,
    write_tables,
)

NAN = math.nan


def _row(controller, pose, repeat, status, velocity):
    return {"trial_id": f"{controller}_p{pose:02d}_r{repeat:02d}", "controller": controller, "pose": pose, "repeat": repeat, "status": status, "velocity_bl_per_min": velocity}


ROWS = [
    _row("ZZ", 1, 0, "ok", 7.0),
    _row("DS", 0, 0, "ok", 4.0),
    _row("NC", 0, 0, "ok", 1.0),
    _row("NC", 0, 1, "ok", 2.0),
    _row("NC", 0, 2, "ok", 3.0),
    _row("NC", 1, 0, "ok", 5.0),
    _row("NC", 1, 1, "failed", 100.0),  # failed late: it has a velocity, which must not count
    _row("AA", 1, 0, "failed", NAN),
]
# NC over its 4 ok trials [1, 2, 3, 5]: mean 11/4 = 2.75; squared deviations 3.0625 + 0.5625 +
# 0.0625 + 5.0625 = 8.75, sample std sqrt(8.75 / 3) = 1.7078... (population: sqrt(8.75 / 4) = 1.479).
# Pose means 2 (3 repeats) and 5 (1 ok repeat): spread = std([2, 5], ddof=1) = sqrt(4.5) = 2.1213...
NC_STD = math.sqrt(8.75 / 3)
NC_SPREAD = math.sqrt(4.5)


def _same(a, b):
    return (math.isnan(a) and math.isnan(b)) or a == pytest.approx(b, rel=1e-12)


def test_summary_by_hand():
    summary = summarize(ROWS)
    assert summary["poses"] == [0, 1]
    assert list(summary["controllers"]) == ["NC", "DS", "AA", "ZZ"]
    expected = {
        "NC": ({0: 2.0, 1: 5.0}, 2.75, NC_STD, NC_SPREAD, 2.0, 5.0, 4, 1),
        "DS": ({0: 4.0, 1: NAN}, 4.0, NAN, NAN, 4.0, 4.0, 1, 0),
        "AA": ({0: NAN, 1: NAN}, NAN, NAN, NAN, NAN, NAN, 0, 1),
        "ZZ": ({0: NAN, 1: 7.0}, 7.0, NAN, NAN, 7.0, 7.0, 1, 0),
    }
    for name, (per_pose, mean, std, spread, worst, best, n_ok, n_failed) in expected.items():
        s = summary["controllers"][name]
        assert list(s["per_pose"]) == [0, 1]
        assert all(_same(s["per_pose"][p], per_pose[p]) for p in (0, 1)), name
        for key, value in (("mean", mean), ("std", std), ("pose_spread", spread), ("worst_pose", worst), ("best_pose", best)):
            assert _same(s[key], value), (name, key, s[key], value)
        assert (s["n_ok"], s["n_failed"]) == (n_ok, n_failed)


def test_pose_spread_is_over_pose_means_not_over_trials():
    # three poses with 1, 2 and 3 repeats: pose means 1, 2, 6 -> spread sqrt(((-2)^2 + (-1)^2 + 3^2) / 2) = sqrt(7)
    rows = [_row("PDC", 0, 0, "ok", 1.0), _row("PDC", 1, 0, "ok", 1.0), _row("PDC", 1, 1, "ok", 3.0)]
    rows += [_row("PDC", 2, r, "ok", v) for r, v in enumerate((5.0, 6.0, 7.0))]
    s = summarize(rows)["controllers"]["PDC"]
    assert s["pose_spread"] == pytest.approx(math.sqrt(7.0), rel=1e-12)
    # trial mean 23/6 (mean of pose means would be 3)
    assert s["mean"] == pytest.approx(23.0 / 6.0, rel=1e-12)
    assert (s["worst_pose"], s["best_pose"]) == (1.0, 6.0)


# Paired with NC on the (pose, repeat) where both finished ok: NC with itself, 4 pairs, all
# differences 0; DS (0, 0): 4 - 1 = 3 on its one pair, ZZ (1, 0): 7 - 5 = 2; one pair, one pose:
# every bootstrap resample is that pair, so the interval is [3, 3] ([2, 2]), and no pose spread
# (fewer than 2 poses). AA has no pair.
PAIRED_HEADER = "reference,paired_n,diff_mean,diff_ci_low,diff_ci_high,wins,spread_diff,spread_diff_ci_low,spread_diff_ci_high"
MEANS_HEADER = "thrust_obstacle_frac_mean,joint_stop_frac_mean"
SUMMARY_CSV = (
    f"controller,pose_0,pose_1,mean,std,pose_spread,worst_pose,best_pose,n_ok,n_failed,{MEANS_HEADER},{PAIRED_HEADER}\n"
    f"NC,2.0,5.0,2.75,{NC_STD!r},{NC_SPREAD!r},2.0,5.0,4,1,nan,nan,NC,4,0.0,0.0,0.0,0,0.0,0.0,0.0\n"
    "DS,4.0,nan,4.0,nan,nan,4.0,4.0,1,0,nan,nan,NC,1,3.0,3.0,3.0,1,nan,nan,nan\n"
    "AA,nan,nan,nan,nan,nan,nan,nan,0,1,nan,nan,NC,0,nan,nan,nan,0,nan,nan,nan\n"
    "ZZ,nan,7.0,7.0,nan,nan,7.0,7.0,1,0,nan,nan,NC,1,2.0,2.0,2.0,1,nan,nan,nan\n"
)
SUMMARY_MD = (
    "### Fig5: velocity of the geometric centre [body lengths / min]\n"
    "\n"
    "Mean over the repeats of each initial pose; mean and standard deviation over all trials; "
    "pose spread = standard deviation of the pose means. Paired with NC: mean difference with its "
    "95 % interval, wins/pairs, and the pose spread difference with its 95 % interval.\n"
    "\n"
    "| controller | pose 0 | pose 1 | mean | std | pose spread | trials ok | failed "
    "| diff vs NC [95 % CI] | wins/pairs | spread diff vs NC [95 % CI] |\n"
    "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n"
    "| NC | 2.00 | 5.00 | 2.75 | 1.71 | 2.12 | 4 | 1 | +0.00 [+0.00, +0.00] | 0/4 | +0.00 [+0.00, +0.00] |\n"
    "| DS | 4.00 | n/a | 4.00 | n/a | n/a | 1 | 0 | +3.00 [+3.00, +3.00] | 1/1 | n/a |\n"
    "| AA | n/a | n/a | n/a | n/a | n/a | 0 | 1 | n/a | 0/0 | n/a |\n"
    "| ZZ | n/a | 7.00 | 7.00 | n/a | n/a | 1 | 0 | +2.00 [+2.00, +2.00] | 1/1 | n/a |\n"
    "\n"
    f"{METHOD_NOTE}\n"
)


def test_summary_csv_and_markdown_text():
    assert NC_STD.__repr__() == "1.707825127659933" and NC_SPREAD.__repr__() == "2.1213203435596424"
    summary = summarize(ROWS)
    assert summary_csv_text(summary) == SUMMARY_CSV
    assert summary_markdown(summary, "Fig5") == SUMMARY_MD


def _record(controller, pose, repeat, status, velocity, reason=None, metrics=None):
    base = {
        "sim_s": 120.0, "displacement_m": 1.5, "velocity_bl_per_min": velocity, "path_length_m": 2.0,
        "wall_s": 30.0, "real_time_factor": 4.0,
        "lateral_frac_nc": 1.0, "lateral_frac_pdc": 0.0, "lateral_frac_ndc": 0.0, "lateral_switches": 0,
        "dorsal_frac_nc": 0.5, "dorsal_frac_pdc": 0.25, "dorsal_frac_ndc": 0.25, "dorsal_switches": 3,
    }  # fmt: skip
    return {
        "trial_id": f"{controller}_p{pose:02d}_r{repeat:02d}",
        "controller": controller,
        "pose": pose,
        "repeat": repeat,
        "world": "flat",
        "world_seed": 12,
        "config_hash": "abc",
        "record_version": 3,
        "recipe_sha256": "beef",
        "status": status,
        "reason": reason,
        "friction_offset_rad": {"lateral": 0.01, "dorsal": -0.02},
        "video": None,
        "metrics": base if metrics is None else metrics,
    }


TRIALS_HEADER = ",".join(TRIAL_COLUMNS) + "\n"
NO_CONFOUNDS = "," * 17  # the 11 confound and 6 thrust columns (amplitudes, torque limit, contacts, thrust), empty here
OK_LINE = f"NC_p00_r00,flat,12,NC,0,0,120.0,1.5,0.75,2.0,ok,,30.0,4.0,1.0,0.0,0.0,0,0.5,0.25,0.25,3{NO_CONFOUNDS},0.01,-0.02,,,,abc,3,beef\n"
# a crashed trial: only its wall time, and a reason with a comma (quoted)
CRASH_LINE = f'DS_p00_r00,flat,12,DS,0,0,,,,,failed,"exception: ValueError: a, b",1.5,,,,,,,,,{NO_CONFOUNDS},0.01,-0.02,,,,abc,3,beef\n'


def test_trials_csv_text_of_an_ok_and_a_crashed_trial():
    assert TRIAL_COLUMNS[:11] == [
        "trial_id", "world", "world_seed", "controller", "pose", "repeat", "duration_s",
        "displacement_m", "velocity_bl_per_min", "path_length_m", "status",
    ]  # fmt: skip
    ok = row_from_record(_record("NC", 0, 0, "ok", 0.75))
    crash = row_from_record(_record("DS", 0, 0, "failed", None, reason="exception: ValueError: a, b", metrics={"wall_s": 1.5}))
    assert trials_csv_text([ok, crash]) == TRIALS_HEADER + OK_LINE + CRASH_LINE


def test_video_columns():
    record = _record("NC", 0, 0, "ok", 0.75)
    record["video"] = {"file": "video.mp4", "frames": 11, "status": "ok"}
    row = row_from_record(record)
    assert (row["video_file"], row["video_frames"], row["video_status"]) == ("video.mp4", 11, "ok")


def test_read_trials_csv_types(tmp_path):
    path = tmp_path / "trials.csv"
    path.write_text(TRIALS_HEADER + OK_LINE + CRASH_LINE)
    ok, crash = read_trials_csv(path)
    assert (ok["pose"], ok["repeat"], ok["velocity_bl_per_min"], ok["displacement_m"], ok["duration_s"]) == (0, 0, 0.75, 1.5, 120.0)
    assert math.isnan(crash["velocity_bl_per_min"]) and math.isnan(crash["duration_s"]) and math.isnan(crash["displacement_m"])
    assert crash["reason"] == "exception: ValueError: a, b"


def _write_records(tmp_path, records):
    for record in records:
        folder = tmp_path / "trials" / record["trial_id"]
        folder.mkdir(parents=True)
        (folder / "trial.json").write_text(json.dumps(record))


def test_write_tables_from_trial_records(tmp_path):
    records = [_record(r["controller"], r["pose"], r["repeat"], r["status"], r["velocity_bl_per_min"]) for r in ROWS]
    for record, row in zip(records, ROWS):
        if row["status"] != "ok":
            record["reason"] = f"at t = 1.00 s: {row['trial_id']}"
        if math.isnan(row["velocity_bl_per_min"]):
            record["metrics"] = {"wall_s": 1.5}
    _write_records(tmp_path, records)
    (tmp_path / "trials" / "0_broken").mkdir()  # listed first
    (tmp_path / "trials" / "0_broken" / "trial.json").write_text('{"trial_id": ')  # half-written: skipped
    (tmp_path / "trials" / "1_no_id").mkdir()
    (tmp_path / "trials" / "1_no_id" / "trial.json").write_text('{"status": "ok"}')  # not a trial record
    out = write_tables(tmp_path, plot=False)
    assert summary_csv_text(out["summary"]) == SUMMARY_CSV  # the summary it tabulated
    provenance = "Trial records: record version 3 (8 trials); world recipe beef... (8 trials).\n"
    assert out["markdown"] == SUMMARY_MD.replace("Fig5", tmp_path.name) + "\n" + provenance
    assert (tmp_path / "summary.md").read_text() == out["markdown"]
    assert (tmp_path / "summary.csv").read_text() == SUMMARY_CSV
    assert out["counts"] == {"in_table": 8, "ok": 6, "failed": 2}
    # trials.csv is sorted by pose, repeat, then controller in the paper's order (others last)
    ids = [line.split(",")[0] for line in (tmp_path / "trials.csv").read_text().splitlines()[1:]]
    assert ids == ["NC_p00_r00", "DS_p00_r00", "NC_p00_r01", "NC_p00_r02", "NC_p01_r00", "AA_p01_r00", "ZZ_p01_r00", "NC_p01_r01"]
    assert sorted(out["failed"]) == [("AA_p01_r00", "at t = 1.00 s: AA_p01_r00"), ("NC_p01_r01", "at t = 1.00 s: NC_p01_r01")]


def test_write_tables_keeps_only_the_planned_trials(tmp_path):
    # trials of a larger earlier batch stay on disk but are not in this experiment's table
    # DS_p00_r00 is listed before the planned NC_p00_r00
    _write_records(tmp_path, [_record("NC", 0, 0, "ok", 0.75), _record("NC", 0, 1, "ok", 9.0), _record("DS", 0, 0, "ok", 9.0)])
    cfg = ExperimentConfig.model_validate({"name": "small", "controllers": ["NC"], "trial": {"poses": 1, "repeats": 1}})
    out = write_tables(tmp_path, cfg, plot=False)
    assert out["counts"] == {"in_table": 1, "ok": 1, "failed": 0}
    assert out["markdown"].splitlines()[0] == "### small: velocity of the geometric centre [body lengths / min]"
    assert [line for line in out["markdown"].splitlines() if line.startswith("| NC")] == [
        "| NC | 0.75 | 0.75 | n/a | n/a | 1 | 0 | +0.00 [+0.00, +0.00] | 0/1 | n/a |"
    ]
    assert (tmp_path / "trials.csv").read_text() == TRIALS_HEADER + OK_LINE


def test_write_tables_from_a_committed_trials_csv(tmp_path):
    (tmp_path / "trials.csv").write_text(TRIALS_HEADER + OK_LINE + CRASH_LINE)
    out = write_tables(tmp_path, plot=False)
    assert out["counts"] == {"in_table": 2, "ok": 1, "failed": 1}
    assert out["failed"] == [("DS_p00_r00", "exception: ValueError: a, b")]
    assert (tmp_path / "summary.csv").read_text() == (
        f"controller,pose_0,mean,std,pose_spread,worst_pose,best_pose,n_ok,n_failed,{MEANS_HEADER},{PAIRED_HEADER}\n"
        "NC,0.75,0.75,nan,nan,0.75,0.75,1,0,nan,nan,NC,1,0.0,0.0,0.0,0,nan,nan,nan\n"
        "DS,nan,nan,nan,nan,nan,nan,0,1,nan,nan,NC,0,nan,nan,nan,0,nan,nan,nan\n"
    )


def test_std_of_two_trials_and_spread_of_two_poses():
    # [1, 3]: sample std sqrt(2); one trial per pose: pose means 1 and 3, spread sqrt(2) too
    s = summarize([_row("NDC", 0, 0, "ok", 1.0), _row("NDC", 1, 0, "ok", 3.0)])["controllers"]["NDC"]
    assert s["std"] == pytest.approx(math.sqrt(2.0), rel=1e-12)
    assert s["pose_spread"] == pytest.approx(math.sqrt(2.0), rel=1e-12)


def test_a_reason_with_line_breaks_round_trips(tmp_path):
    record = _record("DS", 0, 0, "failed", None, reason="exception: OSError: a\r\nb\nc", metrics={"wall_s": 1.5})
    (tmp_path / "trials.csv").write_text(trials_csv_text([row_from_record(record)]), newline="")
    (row,) = read_trials_csv(tmp_path / "trials.csv")
    assert row["reason"] == "exception: OSError: a\r\nb\nc"


def test_write_tables_draws_fig5(tmp_path):
    (tmp_path / "trials.csv").write_text(TRIALS_HEADER + OK_LINE + CRASH_LINE)
    write_tables(tmp_path)
    assert (tmp_path / "fig5_velocity.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_write_tables_draws_the_forest_plot_of_the_paired_differences(tmp_path):
    from harness.experiment.tables import forest_rows

    rows = [_record(c, p, r, "ok", v) for c, base in (("NC", 1.0), ("DS", 1.3)) for p in range(3) for r in range(2)
            for v in [base + 0.1 * p + 0.01 * r]]  # fmt: skip
    (tmp_path / "trials.csv").write_text(trials_csv_text([row_from_record(x) for x in rows]), newline="")
    table = write_tables(tmp_path)
    (label, mean, low, high), = forest_rows(table["summary"])
    assert label == "DS" and mean == pytest.approx(0.3) and low == pytest.approx(0.3) and high == pytest.approx(0.3)
    assert (tmp_path / "forest.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_write_tables_without_anything_to_tabulate(tmp_path):
    with pytest.raises(HarnessError, match=r"no trial records \(trials/\*/trial.json\) and no trials.csv"):
        write_tables(tmp_path, plot=False)


def test_the_reference_is_nc_when_present_else_the_first_in_the_paper_order():
    assert summarize(ROWS)["reference"] == "NC"
    rows = [_row("DS", 0, 0, "ok", 2.0), _row("PDC", 0, 0, "ok", 1.0), _row("NDC", 0, 0, "ok", 0.5)]
    summary = summarize(rows)
    assert summary["reference"] == "NDC"
    assert summary["controllers"]["DS"]["paired"].diff_mean == 1.5  # 2 - 0.5
    assert summarize(rows, "PDC")["controllers"]["DS"]["paired"].diff_mean == 1.0
