#!/usr/bin/env bash
# The floating hand's figures (--robot free-hand); scripts/bench_moma.sh runs them with the arm.
# The paper's two grasp claims, on the same data and the same budget (3,000 steps from scratch):
# quality-graspness against plain graspness (labels), FPS on the segmented target against GSNet's
# random sampling of the whole scene (input). Scored on the val pieces (with the paper's Figure 4
# for the most cluttered ones), then once on the test split's grasp track. Resumable: rerun after
# an interruption (training resumes; finished evaluations are kept).
set -euo pipefail
cd "$(dirname "$0")/.."
data="${DATA:-data}/grasp"
runs="${RUNS:-runs}/ablation"
for variant in quality:target plain:target quality:scene; do
  label="${variant%%:*}" input="${variant##*:}"
  pcrgn grasp train --data "$data" --out "$runs/${label}_$input" --steps 3000 --eval-every 500 --val-limit 60 \
    --threads "${THREADS:-1}" --seed 0 --label "$label" --input "$input"
done
nets="learned@$runs/quality_target/best.pt,learned@$runs/plain_target/best.pt,learned@$runs/quality_scene/best.pt"
pcrgn grasp eval --data "$data" --split val --detectors "learned,$nets" --limit 121 \
  --out studies/grasp_ablation/pieces_val.json --picture benchmarks/report/grasp_ablation_val.png
for run in quality_target plain_target quality_scene; do
  pcrgn eval --robot free-hand --agent pcrgn --track grasp --split test --clock sim --workers 1 \
    --detector "learned@$runs/$run/best.pt" --out "studies/grasp_ablation/test/grasp_$run.json"
done
