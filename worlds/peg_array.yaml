# The paper's planar environment: a random array of vertical pegs.
type: peg_array
region_m: [4.0, 4.0]
density_per_m2: 8.0
diameter_m: 0.05
height_m: 0.15
min_spacing_m: 0.25
friction: 0.5
ground_friction: 1.0
start_region: {center_m: [0.0, 0.0], size_m: [1.0, 1.0]}
