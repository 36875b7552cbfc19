"""The simulation layer: scene assembly, one trial, its typed time series and metrics, calibration."""
