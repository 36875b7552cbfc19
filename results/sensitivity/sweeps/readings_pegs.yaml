# Sensitivity study, group "readings", peg array (lateral plane only): today's readings against
# each open reading, one change at a time; NC against DS, 3 poses x 2 repeats x 60 s.
name: readings_pegs
base: ../../../configs/peg_array.yaml
set:
  trial.poses: 3
  trial.repeats: 2
  trial.duration_s: 60.0
  controllers: [NC, DS]
  video.enabled: false
zip:
  controller.lateral.absition_scope: [window, region, window]
  controller.lateral.mode_nominal: [a0, a0, threshold]
