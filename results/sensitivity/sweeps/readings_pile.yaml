# Sensitivity study, group "readings", rock pile: today's readings against each open reading,
# one change at a time (the rows of the zip); NC against DS, 3 poses x 2 repeats x 60 s.
name: readings_pile
base: ../../../configs/rock_pile.yaml
set:
  trial.poses: 3
  trial.repeats: 2
  trial.duration_s: 60.0
  controllers: [NC, DS]
  video.enabled: false
zip:
  controller.lateral.absition_scope: [window, region, window, window]
  controller.dorsal.absition_scope: [window, region, window, window]
  controller.lateral.mode_nominal: [a0, a0, threshold, a0]
  controller.dorsal.mode_nominal: [a0, a0, threshold, a0]
  controller.dorsal.directional_sense: [amplitude, amplitude, amplitude, curvature]
