# The paper's planar environment: a random array of vertical pegs. The density was chosen with
# NC alone under the bare-module contacts of configs/peg_array.yaml (results/paper/PROPULSION.md):
# the lowest of 8, 12, 16 and 20 per m^2 at which NC draws at least 0.6 of its thrust from the
# pegs and ends a 120 s trial jammed from at least one of the five poses. The array covers every point the
# robot can reach in 120 s (at most about 7 m at 3 body lengths per minute from a start within
# 0.5 m of the centre), so no trial leaves it for flat ground.
type: peg_array
region_m: [16.0, 16.0]
density_per_m2: 12.0
diameter_m: 0.05
height_m: 0.15
min_spacing_m: 0.12   # narrowest gap 0.07 m: 1.4 body diameters, every gap admits the body
friction: 0.5
max_attempts: 200000
ground_friction: 1.0
extent_m: 12.0
start_region: {center_m: [0.0, 0.0], size_m: [1.0, 1.0]}
