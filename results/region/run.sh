#!/bin/sh
# The region-reading question as a precision-targeted run (README.md here). From the repository's
# root; resumable (rerun the same line). About 1 h per 4 piles on 2 cores.
set -e
harness run configs/rock_pile.yaml --out results/region/run --workers "${WORKERS:-2}" --no-report \
  --set seed=2021 \
  --set "controllers=[NC, DS, DS_region]" \
  --set "variants={DS_region: {controller: DS, set: {lateral.absition_scope: region, dorsal.absition_scope: region}}}" \
  --set "analysis.pairs=[[DS_region, DS]]" \
  --set trial.piles=4 --set trial.poses=5 --set trial.repeats=4 \
  --set video.enabled=false \
  --until-halfwidth 0.05 --max-piles 8 "$@"
