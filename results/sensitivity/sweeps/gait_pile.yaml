# Sensitivity study, confound "gait size", rock pile: does PDC win by running a bigger gait? NC
# and DS at the lateral amplitude PDC actually runs at (0.80 rad, its median in a pile trial).
# Every trial seed depends on the master seed, pose and repeat only, so NC here pairs pose by pose
# and repeat by repeat with PDC at today's A0 = pi/5 in ../rocks_pile/ (its baseline point); the
# README reports that pairing. 3 poses x 2 repeats x 60 s.
name: gait_pile
base: ../../../configs/rock_pile.yaml
set:
  trial.poses: 3
  trial.repeats: 2
  trial.duration_s: 60.0
  controllers: [NC, DS]
  video.enabled: false
grid:
  controller.lateral.nominal_amplitude_rad: [0.80]
