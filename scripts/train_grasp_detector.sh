#!/usr/bin/env bash
# Rebuild the shipped grasp detector from nothing: the prototypes' grasp labels, the val and train
# pieces, the training run, and the weights shipped into the package with their manifest.
# Resumable at every step: rerun after an interruption (finished labels and pieces are kept).
set -euo pipefail
cd "$(dirname "$0")/.."
data="${DATA:-data}/grasp"
run="${RUN:-runs/grasp_main}"
workers="${WORKERS:-2}"
pcrgn grasp labels --split train --out "$data/grasp_label" --workers "$workers"
pcrgn grasp collect --split val --out "$data" --pieces 1 --objects-per-scene 8 --workers "$workers"
pcrgn grasp collect --split train --out "$data" --pieces "${PIECES:-4}" --min-per-category "${QUOTA:-220}" \
  --workers "$workers"
# A fifth approach for the categories the quota left under 200: pear (the train houses hold only
# 52), then the boxes and the bottle (their approaches are more often unreachable).
for categories in pear sugar_box,mustard_bottle,crackers_box; do
  pcrgn grasp collect --split train --out "$data" --pieces 5 --categories "$categories" \
    --min-per-category "${QUOTA:-220}" --workers "$workers"
done
# The shipped weights: a first run, then a second schedule from its best weights.
pcrgn grasp train --data "$data" --out "${run}_first" --steps 3000 --eval-every 500 --val-limit 60 \
  --threads "${THREADS:-1}"
pcrgn grasp train --data "$data" --out "$run" --steps 5000 --eval-every 500 --val-limit 60 --seed 1 \
  --init "${run}_first/best.pt" --threads "${THREADS:-1}"
pcrgn grasp export --weights "$run/best.pt"
