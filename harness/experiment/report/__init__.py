"""The results report: static HTML pages of a run or sweep folder (see `build`)."""

from harness.experiment.report.build import is_sweep_folder, write_report, write_run_report, write_sweep_report

__all__ = ["is_sweep_folder", "write_report", "write_run_report", "write_sweep_report"]
