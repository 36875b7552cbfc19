#!/usr/bin/env bash
# Reproduces every result under results/paper/ (about 50 min on 2 cores).
set -euo pipefail
cd "$(dirname "$0")/../.."
harness run configs/rock_pile.yaml --out results/paper/rock_pile
harness run configs/peg_array.yaml --out results/paper/peg_array
for seed in 101 202 303; do
  harness run configs/rock_pile.yaml --out "results/paper/rock_pile_seed_${seed}" --no-video \
    --set world.seed=${seed} --set "controllers=[NC, DS]" --set trial.poses=3 --set trial.repeats=2
done
