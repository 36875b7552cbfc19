# Sensitivity study, group "dorsal plane", rock pile: today's nearly rigid dorsal admittance
# against softer gains and lower thresholds; NC against DS, 3 poses x 2 repeats x 60 s.
# Today's values (the baseline point) are in ../readings_pile/ and, with all four controllers, in
# ../rocks_pile/: trials are deterministic, so running that point again here would only repeat its records.
name: dorsal_pile
base: ../../../configs/rock_pile.yaml
set:
  trial.poses: 3
  trial.repeats: 2
  trial.duration_s: 60.0
  controllers: [NC, DS]
  video.enabled: false
zip:
  controller.dorsal.damping: [4.0, 4.0]
  controller.dorsal.stiffness: [6.0, 6.0]
  controller.dorsal.absition_thresholds_rad_s: [[-0.4, 0.4], [-0.2, 0.2]]
