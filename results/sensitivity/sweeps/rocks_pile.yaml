# Sensitivity study, confound "rock size", rock pile: today's rocks (radius 0.06-0.14 m on a
# 10.5 m pile, 28.6 rocks per m^2) against rocks of half the size (0.03-0.07 m), the paper's
# "small bumps", on a 5.25 m pile with four times the rocks per m^2 (the same ground covered, the
# same two layers in rock diameters). NC against DS, PDC and NDC joining, 3 poses x 2 repeats x 60 s.
name: rocks_pile
base: ../../../configs/rock_pile.yaml
set:
  trial.poses: 3
  trial.repeats: 2
  trial.duration_s: 60.0
  controllers: [NC, NDC, PDC, DS]
  video.enabled: false
zip:
  world.radius_m: [[0.06, 0.14], [0.03, 0.07]]
  world.region_m: [[10.5, 10.5], [5.25, 5.25]]
  world.rocks: [3150, 3150]
