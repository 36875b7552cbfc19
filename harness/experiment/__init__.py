"""Experiment design and analysis without the simulator: sweep files and paired statistics."""
