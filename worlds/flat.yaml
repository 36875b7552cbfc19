# Flat ground: calibration, sanity checks, and the friction benchmark.
type: flat
ground_friction: 1.0
start_region: {center_m: [0.0, 0.0], size_m: [0.2, 0.2]}
