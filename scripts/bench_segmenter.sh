#!/usr/bin/env bash
# The floating hand's figures (--robot free-hand); scripts/bench_moma.sh runs them with the arm.
# The shipped segmenter on the test split: mask AP and latency (views rendered as the benchmark
# renders them), then PCRGN without ground-truth masks (normal and search tracks) and with the
# learned segmenter on the easy track beside ground truth, in one run. Results land in
# benchmarks/results/.
set -euo pipefail
cd "$(dirname "$0")/.."
out=benchmarks/results
mkdir -p "$out"
w="${WORKERS:-2}"
pcrgn seg eval --split test --out studies/segmenter_test/segmenter_test.json --picture benchmarks/report/segmenter_test.png
pcrgn eval --robot free-hand --agent pcrgn --track easy --split test --clock sim --workers "$w" --out "$out/pcrgn_easy.json"
pcrgn eval --robot free-hand --agent pcrgn --track easy --segmenter learned --split test --clock sim --workers "$w" \
  --out "$out/pcrgn_easy_learned.json"
pcrgn eval --robot free-hand --agent pcrgn --track normal --split test --clock sim --workers "$w" --out "$out/pcrgn_normal.json"
pcrgn eval --robot free-hand --agent pcrgn --track search --split test --clock sim --workers "$w" --out "$out/pcrgn_search.json"
pcrgn eval --robot free-hand --agent oracle --track search --split test --clock sim --workers "$w" --out "$out/oracle_search.json"
# The realtime clock charges the segmenter's inference; one worker, so that it is measured alone.
pcrgn eval --robot free-hand --agent pcrgn --track normal --split test --clock realtime --workers 1 --out "$out/pcrgn_normal_realtime.json"
