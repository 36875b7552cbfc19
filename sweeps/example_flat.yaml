# A small example sweep on flat ground: the lateral gait's temporal frequency x its stiffness,
# 3 poses x 2 repeats of NC and DS at every point, 10 s trials (48 trials).
# On flat ground nothing pushes the body, so DS stays in NC and its paired difference is 0 at
# every point: the example shows the machinery (measured 13 minutes on a busy 2-core machine).
#   harness sweep sweeps/example_flat.yaml --dry-run     # the points and trial counts
#   harness sweep sweeps/example_flat.yaml --no-video    # results/example_flat/
name: example_flat
base: ../configs/flat.yaml
set:
  controllers: [NC, DS]
  trial.duration_s: 10
  trial.poses: 3
  trial.repeats: 2
grid:
  controller.lateral.temporal_frequency_rad_s: [1.5, 2.5]
  controller.lateral.stiffness: [4.0, 8.0]
