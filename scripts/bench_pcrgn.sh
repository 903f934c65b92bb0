#!/usr/bin/env bash
# The floating hand's figures (--robot free-hand); scripts/bench_moma.sh runs them with the arm.
# PCRGN (ground-truth masks for now) on the test split, sim clock, and once on the realtime
# clock; then all three agents under the physical rules. Results land in benchmarks/results/.
set -euo pipefail
cd "$(dirname "$0")/.."
out=benchmarks/results
mkdir -p "$out"
w="${WORKERS:-2}"
pcrgn eval --robot free-hand --agent pcrgn --track easy --split test --clock sim --workers "$w" --out "$out/pcrgn_easy.json"
pcrgn eval --robot free-hand --agent pcrgn --track grasp --split test --clock sim --workers "$w" --out "$out/pcrgn_grasp.json"
pcrgn eval --robot free-hand --agent pcrgn --track search --segmentation --split test --clock sim --workers "$w" --out "$out/pcrgn_search_gt_masks.json"
pcrgn eval --robot free-hand --agent oracle --track search --segmentation --split test --clock sim --workers "$w" --out "$out/oracle_search_gt_masks.json"
pcrgn eval --robot free-hand --agent baseline --track search --segmentation --split test --clock sim --workers "$w" --out "$out/baseline_search_gt_masks.json"
# PCRGN's compute time counts on the realtime clock; one worker, so that it is measured alone.
pcrgn eval --robot free-hand --agent pcrgn --track easy --split test --clock realtime --workers 1 --out "$out/pcrgn_easy_realtime.json"
for agent in oracle baseline pcrgn; do
  pcrgn eval --robot free-hand --agent "$agent" --track easy --rules physical --split test --clock sim --workers "$w" \
    --out "$out/${agent}_easy_physical.json"
done
pcrgn report "$out"/*.json --out benchmarks/report
