#!/bin/sh
# The paper's two experiments in MuJoCo (PREDICTION.md, written first). From the repository's
# root; resumable (rerun the same lines). About 15 min per experiment on 2 cores.
set -e
harness run configs/rock_pile.yaml --out results/engines/rock_pile --set engine=mujoco --no-video --workers "${WORKERS:-2}" "$@"
harness run configs/peg_array.yaml --out results/engines/peg_array --set engine=mujoco --no-video --workers "${WORKERS:-2}" "$@"
harness compare results/paper/rock_pile results/engines/rock_pile --by engine --out results/engines/compare_rock_pile
harness compare results/paper/peg_array results/engines/peg_array --by engine --out results/engines/compare_peg_array
python results/engines/side_by_side.py
