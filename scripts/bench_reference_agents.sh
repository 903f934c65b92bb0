#!/usr/bin/env bash
# Oracle and baseline on the test split, all four tracks, sim clock, mrgnc rules.
# Results land in benchmarks/results/; `pcrgn report` turns them into benchmarks/report/.
set -euo pipefail
cd "$(dirname "$0")/.."
out=benchmarks/results
mkdir -p "$out"
for agent in oracle baseline; do
  for track in easy normal grasp search; do
    pcrgn eval --agent "$agent" --track "$track" --split test --clock sim --workers "${WORKERS:-2}" \
      --out "$out/${agent}_${track}.json"
  done
done
pcrgn report "$out"/*.json --out benchmarks/report
