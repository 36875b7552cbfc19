#!/usr/bin/env bash
# Reproduces every result under results/paper/ (about 80 min on 2 cores, of which about 15 min
# settle the four 3150-rock piles once; they are cached afterwards).
set -euo pipefail
cd "$(dirname "$0")/../.."
harness run configs/rock_pile.yaml --out results/paper/rock_pile
harness run configs/peg_array.yaml --out results/paper/peg_array
for seed in 101 202 303; do
  harness run configs/rock_pile.yaml --out "results/paper/rock_pile_seed_${seed}" --no-video \
    --set world.seed=${seed} --set "controllers=[NC, DS]" --set trial.poses=3 --set trial.repeats=2
done
# Where the robot went (jams, leaving the obstacle region); needs the trials' time series:
python results/paper/paths.py results/paper/rock_pile results/paper/peg_array results/paper/rock_pile_seed_*
