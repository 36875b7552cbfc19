# The paper's 3D experiment (section V): rock pile, both planes, three windows per plane,
# lateral A0 = pi/5, dorsal A0 = 0, four controllers, five initial poses, four trials per pose
# and controller, 120 s each. Everything not written here is a default (harness/config/schema.py).
name: rock_pile
seed: 2020
controllers: [NC, NDC, PDC, DS]
world:
  file: worlds/rock_pile.yaml
snake:
  skin:                  # the protective skin (docs/MODEL.md, "Contacts per environment")
    along_ratio: 0.75    # along / across; unpublished: declared range 0.5-1.0, the middle
controller:
  lateral:
    nominal_amplitude_rad: 0.6283185307179586   # pi/5
    windows: 3
  dorsal:
    nominal_amplitude_rad: 0.0
    windows: 3
    absition_thresholds_rad_s: [-0.4, 0.4]       # see README: 2 x 0.2 rad, the lift of one body radius
trial:
  duration_s: 120.0
  poses: 5
  repeats: 4
video:
  fps: 10.0       # the OpenGL renderer draws the 3150-rock pile in milliseconds (TinyRenderer: ~0.1 s a frame)
