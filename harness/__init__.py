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
5. commands: `harness.commands` (the `harness` command line, preview, re-rendering).

docs/ARCHITECTURE.md says where each kind of change goes; docs/MODEL.md documents the model.
"""
