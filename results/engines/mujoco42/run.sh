#!/bin/sh
# The paper's two experiments on MuJoCo 4.2 (PREDICTION.md, written first), beside the 3.3.7 runs
# of results/engines. From the repository's root, with the mujoco extra (MuJoCo 4.2); resumable.
set -e
harness run configs/rock_pile.yaml --out results/engines/mujoco42/rock_pile --set engine=mujoco --no-video --workers "${WORKERS:-2}" "$@"
harness run configs/peg_array.yaml --out results/engines/mujoco42/peg_array --set engine=mujoco --no-video --workers "${WORKERS:-2}" "$@"
harness compare results/engines/rock_pile results/engines/mujoco42/rock_pile --out results/engines/mujoco42/compare_rock_pile
harness compare results/engines/peg_array results/engines/mujoco42/peg_array --out results/engines/mujoco42/compare_peg_array
python results/engines/mujoco42/judge.py
