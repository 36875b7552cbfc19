"""Typed, strict experiment configuration."""

from harness.config.load import dump_resolved, load_experiment
from harness.config.schema import ExperimentConfig

__all__ = ["ExperimentConfig", "dump_resolved", "load_experiment"]
