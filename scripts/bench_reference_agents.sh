#!/usr/bin/env bash
# The floating hand's figures (--robot free-hand); scripts/bench_moma.sh runs them with the arm.
# Oracle and baseline on the test split, all four tracks, sim clock, mrgnc rules.
# Results land in benchmarks/results/; `pcrgn report` turns them into benchmarks/report/.
set -euo pipefail
cd "$(dirname "$0")/.."
out=benchmarks/results
mkdir -p "$out"
for agent in oracle baseline; do
  for track in easy normal grasp search; do
    pcrgn eval --robot free-hand --agent "$agent" --track "$track" --split test --clock sim --workers "${WORKERS:-2}" \
      --out "$out/${agent}_${track}.json"
  done
done
pcrgn report "$out"/*.json --out benchmarks/report
