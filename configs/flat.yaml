# Flat ground: a quick check that the gait propels the robot (and the calibration's setting).
name: flat
seed: 1
controllers: [NC, DS]
world:
  file: worlds/flat.yaml
trial:
  duration_s: 20.0
  poses: 1
  repeats: 1
