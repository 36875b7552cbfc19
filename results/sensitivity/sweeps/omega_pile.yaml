# Sensitivity study, group "time scales", rock pile: omega of both planes (the window length
# stays half a wavelength: it does not depend on omega); NC against DS, 3 poses x 2 repeats x 60 s.
# Today's values (the baseline point) are in ../readings_pile/ and, with all four controllers, in
# ../rocks_pile/: trials are deterministic, so running that point again here would only repeat its records.
name: omega_pile
base: ../../../configs/rock_pile.yaml
set:
  trial.poses: 3
  trial.repeats: 2
  trial.duration_s: 60.0
  controllers: [NC, DS]
  video.enabled: false
zip:
  controller.lateral.temporal_frequency_rad_s: [1.0, 0.5]
  controller.dorsal.temporal_frequency_rad_s: [1.0, 0.5]
