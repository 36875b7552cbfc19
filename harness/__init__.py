"""harness: directional compliance for snake robots (Wang et al., ACC 2020) in PyBullet.

The package is layered; each layer imports only from the layers below it (a test checks this):

1. base: `harness.core` (the quiet PyBullet import, clients and renderer set-up, seeds, the one
   atomic writer, errors, shared names, cache paths) and `harness.config` (the typed, strict
   configuration and its YAML loading);
2. model: `harness.robot` (the SEA snake: URDF, body, torque sensing), `harness.control` (the
   control law, a pure numpy step) and `harness.worlds` (flat ground, peg array, rock pile: one
   module per kind);
3. simulation: `harness.sim` (scene assembly, one trial, the time series, the metrics,
   calibration);
4. experiment: `harness.experiment` (planning and running batches and sweeps, executors,
   folder locks, records, tables, statistics, plots, video);
5. commands and the Python API: `harness.commands` (the `harness` command line, preview,
   re-rendering) and `harness.api` (`harness.run`, `harness.run_trial`, `harness.load`, re-exported
   here and imported on first use, so that importing `harness` stays light), and `harness.gym`
   (a Gymnasium environment, the optional extra `gym`).

docs/ARCHITECTURE.md says where each kind of change goes; docs/MODEL.md documents the model.
"""

__all__ = ["Results", "SweepResults", "TrialResult", "load", "run", "run_trial"]


def __getattr__(name: str):
    """`harness.load`, `harness.run`, ...: the API (docs/API.md), imported on first use."""
    if name in __all__:
        from harness import api

        return getattr(api, name)
    raise AttributeError(f"module 'harness' has no attribute {name!r}")
