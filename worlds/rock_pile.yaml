# The paper's 3D environment: a settled pile of random convex rocks, dense enough that the
# robot crawls on and between rocks rather than on the ground (about 80 % cover, up to two
# layers), and wide enough (3.5 m) that it stays in the pile for a two-minute trial.
type: rock_pile
rocks: 350
region_m: [3.5, 3.5]
radius_m: [0.06, 0.14]
irregularity: 0.2
squash: [0.5, 1.0]
layers: 2.0
density_kg_m3: 2600.0
friction: 0.8
ground_friction: 1.0
freeze: true
start_region: {center_m: [0.0, 0.0], size_m: [1.0, 1.0]}
