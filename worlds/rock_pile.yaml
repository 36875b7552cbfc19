# The paper's 3D environment: a settled pile of random convex rocks.
type: rock_pile
rocks: 60
region_m: [2.5, 2.5]
radius_m: [0.05, 0.12]
irregularity: 0.2
squash: [0.5, 1.0]
density_kg_m3: 2600.0
friction: 0.8
ground_friction: 1.0
freeze: true
start_region: {center_m: [0.0, 0.0], size_m: [1.0, 1.0]}
