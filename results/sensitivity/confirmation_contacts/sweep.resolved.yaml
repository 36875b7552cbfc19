# harness resolved sweep: the sweep file as run, and the id of every point.
name: confirmation
file: /work/rerun/results/sensitivity/sweeps/confirmation.yaml
base: /work/rerun/configs/rock_pile.yaml
set:
  controllers: [NC, NDC, PDC, DS]
  trial.poses: 5
  trial.repeats: 4
  trial.duration_s: 120.0
  video.enabled: false
grid:
  world.seed: [7001, 7002]
zip: {}
keys: [world.seed]
points:
- id: seed=7001__84cc2e
  values: {world.seed: 7001}
- id: seed=7002__5387fa
  values: {world.seed: 7002}
