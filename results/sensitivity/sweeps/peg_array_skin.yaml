# The study's peg-array base as it ran (the skin model): configs/peg_array.yaml before the
# bare-module contacts of the propulsion work (docs/MODEL.md, "Contacts per environment").
# The paper's planar experiment: random peg array, lateral plane only (dorsal joints held
# straight), three windows, A0 = pi/5, the four controllers, five poses, four repeats, 120 s.
name: peg_array
seed: 2020
controllers: [NC, NDC, PDC, DS]
world:
  file: ../../../worlds/peg_array.yaml
  density_per_m2: 16.0   # the world file's density when the study ran (now 12: PROPULSION.md)
controller:
  lateral:
    nominal_amplitude_rad: 0.6283185307179586   # pi/5
    windows: 3
  dorsal:
    enabled: false
trial:
  duration_s: 120.0
  poses: 5
  repeats: 4
