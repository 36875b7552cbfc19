#!/usr/bin/env bash
# Reproduces every result under results/paper/ under the frozen contact model (record version 4;
# PROPULSION.md, PREDICTION.md): the two experiments with video, the three extra pile seeds without,
# then the confirmation piles of results/sensitivity/confirmation_contacts/. A few minutes settle
# the six 3150-rock piles once; they are cached afterwards. `harness reproduce
# results/paper/<folder>` checks a folder's first trial without rerunning all of it.
set -euo pipefail
cd "$(dirname "$0")/../.."
harness run configs/rock_pile.yaml --out results/paper/rock_pile
harness run configs/peg_array.yaml --out results/paper/peg_array
for seed in 101 202 303; do
  harness run configs/rock_pile.yaml --out "results/paper/rock_pile_seed_${seed}" --no-video \
    --set world.seed=${seed} --set "controllers=[NC, DS]" --set trial.poses=3 --set trial.repeats=2
done
harness sweep results/sensitivity/sweeps/confirmation.yaml --out results/sensitivity/confirmation_contacts --no-report
# Where the robot went (jams, leaving the obstacle region); needs the trials' time series:
python results/paper/paths.py results/paper/rock_pile results/paper/peg_array results/paper/rock_pile_seed_*
